"""The face region S of a head and its blending weights."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from bemap._typing import FloatArray, IndexArray
from bemap.applications.fuse.align import _check_indices
from bemap.errors import LandmarkError, TopologyError
from bemap.mesh.checks import require_disk, require_manifold
from bemap.mesh.core import TriMesh
from bemap.mesh.fill import FilledMesh, fill_holes, loop_lengths
from bemap.mesh.topology import boundary_loops, edge_graph, face_adjacency, submesh
from bemap.operators.geodesic import geodesic_distance
from bemap.operators.geometry import face_normals

__all__ = ["MOUTH_FOLLOW", "FaceRegion", "blend_weights", "face_direction", "face_margin",
           "face_region", "mouth_weights"]


@dataclass(frozen=True)
class FaceRegion:
    """The face region S of a head.

    Attributes
    ----------
    vertices : (k,) int array
        Head indices of S's vertices, increasing (local index i is head vertex vertices[i]).
    faces : (m,) int array
        Head indices of S's faces.
    mesh : TriMesh
        S on its own (local indices).
    filled : FilledMesh
        S with the head's own holes inside it filled: a disk (the first k vertices are S's).
    seam : (b,) int array
        Local indices of S's outer boundary loop, the seam with the rest of the head.
    margin : float or None
        The geodesic margin used (None for a given vertex set).
    """

    vertices: IndexArray
    faces: IndexArray
    mesh: TriMesh
    filled: FilledMesh
    seam: IndexArray
    margin: float | None = None


def _trim_ears(head: TriMesh, faces: IndexArray, head_bnd: np.ndarray) -> IndexArray:
    """The region less its ears: the faces at a rim vertex with no inner neighbour (the
    paper's Definition 3.1 ii; not at the head's own border). A geodesic ball cut out of a
    mesh leaves such triangles at its rim; they are the region's, bemap's own cut, so they
    go back to the rest of the head instead of warning about the user's mesh."""
    while faces.size:   # a loop over trimming passes (each removes the current ears)
        S, verts = submesh(head, faces)
        rim = S.boundary_mask
        E = S.edges
        inner_nb = np.zeros(S.n_vertices, dtype=bool)
        inner_nb[E[:, 0][~rim[E[:, 1]]]] = True
        inner_nb[E[:, 1][~rim[E[:, 0]]]] = True
        ear = rim & ~inner_nb & ~head_bnd[verts]
        if not ear.any():
            break
        drop = ear[S.faces].any(axis=1)
        if drop.all():
            break
        faces = faces[~drop]
    return faces


def _region_from_faces(head: TriMesh, faces: IndexArray, margin: float | None) -> FaceRegion:
    head_bnd = np.zeros(head.n_vertices, dtype=bool)
    for lp in boundary_loops(head):  # over the head's boundary loops
        head_bnd[lp] = True
    faces = _trim_ears(head, np.asarray(faces, dtype=np.int64), head_bnd)
    if faces.size == 0:
        raise TopologyError("the face region is empty; give a larger margin or a larger vertex set")
    S, verts = submesh(head, faces)
    loops = boundary_loops(S)
    if not loops:
        raise TopologyError("the face region is the whole (closed) head; give a smaller margin")
    cut = [lp for lp in loops if not head_bnd[verts[lp]].all()]
    if not cut and len(loops) == 1:   # the region is the whole of an open surface
        cut = loops
    if len(cut) != 1:
        raise TopologyError(f"the face region has {len(cut)} boundary loops of its own (expected "
                            "1, plus the head's holes inside it); it is not a disk: give another "
                            "margin or region")
    holes = [lp for lp in loops if head_bnd[verts[lp]].all()]
    seam_len = loop_lengths(S.vertices, cut)[0]
    if holes and loop_lengths(S.vertices, holes).max() > seam_len:
        raise TopologyError("the face region holds a boundary loop of the head longer than its "
                            "own seam (a face region holds only small holes: eyes, mouth); give "
                            "a smaller margin or another region")
    filled = fill_holes(S, outer_vertex=int(cut[0][0])) if len(loops) > 1 else \
        FilledMesh.unfilled(S, cut[0])
    try:
        require_disk(filled.mesh)
    except TopologyError as exc:
        raise TopologyError(f"the face region is not a disk ({exc}); give another margin or "
                            "region") from None
    return FaceRegion(verts, faces, S, filled, cut[0], margin)


def _outline(mesh: TriMesh, landmarks: IndexArray) -> IndexArray:
    """Indices into `landmarks` of their convex outline, in order around it."""
    from scipy.spatial import ConvexHull

    X = mesh.vertices[landmarks]
    X0 = X - X.mean(0)
    _, _, Vt = np.linalg.svd(X0, full_matrices=False)
    try:
        hull = ConvexHull(X0 @ Vt[:2].T)
    except Exception as exc:  # qhull: flat or too few points
        raise LandmarkError(f"the face landmarks have no convex outline ({exc}); give at least "
                            "3 landmarks around the face") from None
    return np.asarray(hull.vertices, dtype=np.int64)


def _closed_curve(mesh: TriMesh, corners: IndexArray) -> IndexArray:
    """Vertices of the shortest edge paths joining `corners` cyclically."""
    G = edge_graph(mesh)
    _, pred = csgraph.dijkstra(G, indices=corners, return_predecessors=True)
    pieces = []
    for i in range(len(corners)):  # over the outline's corners
        b = corners[(i + 1) % len(corners)]
        path = [b]
        while path[-1] != corners[i]:
            p = pred[i, path[-1]]
            if p < 0:
                raise TopologyError("two face landmarks lie on different components of the head; "
                                    "the head must be one connected surface")
            path.append(p)
        pieces.append(np.array(path))
    return np.unique(np.concatenate(pieces))


def _inside(mesh: TriMesh, P: IndexArray) -> np.ndarray:
    """(n,) mask of the vertices on or inside the closed curve around the landmarks' outline."""
    hull = _outline(mesh, P)
    curve = _closed_curve(mesh, P[hull])
    inner = np.setdiff1d(P, curve)
    if inner.size == 0:
        raise LandmarkError("every face landmark lies on the outline; give landmarks inside the "
                            "face too (eyes, nose, mouth)")
    seed = inner[np.argmin(np.linalg.norm(mesh.vertices[inner] - mesh.vertices[P].mean(0),
                                          axis=1))]
    on = np.zeros(mesh.n_vertices, dtype=bool)
    on[curve] = True
    E = mesh.edges[~(on[mesh.edges[:, 0]] | on[mesh.edges[:, 1]])]
    A = sp.coo_array((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(mesh.n_vertices,) * 2)
    _, comp = csgraph.connected_components(A, directed=False)
    inside = (comp == comp[seed]) & ~on
    if not (~on & ~inside).any():
        raise TopologyError("the outline around the face landmarks does not separate the face "
                            "from the rest of the surface; check the landmarks")
    return inside | on


def face_margin(face: TriMesh, landmarks: IndexArray, *, quantile: float = 0.5) -> float:
    """A margin that makes the head's face region about as large as the scanned face.

    The geodesic distance on the face from the inside of its landmark outline to
    its boundary, at the `quantile` of the boundary vertices (the median), times 0.9.
    On the ICT head with the chy scans the median reaches the chin and the forehead;
    the 10th percentile, tried first, stopped at the lower lip (same seam quality).
    """
    inside = _inside(face, _check_indices(landmarks, face.vertices, "face landmarks"))
    d = geodesic_distance(face, np.flatnonzero(inside))
    b = np.flatnonzero(face.boundary_mask)
    return 0.9 * float(np.quantile(d[b], quantile))


def face_region(head: TriMesh, landmarks: IndexArray, *, margin: float | None = None,
                vertices: IndexArray | None = None) -> FaceRegion:
    """The face region S: inside the landmarks' outline, grown by a geodesic margin.

    Parameters
    ----------
    head : TriMesh
        A manifold, connected head.
    landmarks : (k,) int array
        Face landmark vertices (k >= 3).
    margin : float, optional
        Geodesic margin in head units (default: 15 % of the landmarks' extent).
    vertices : (j,) int array, optional
        The region's vertices, given instead: S is the faces with all three
        corners among them.

    Returns
    -------
    FaceRegion

    Raises
    ------
    TopologyError
        If the region is not a disk (with the head's own holes filled).
    LandmarkError
        Bad landmarks.

    Examples
    --------
    >>> from bemap.applications.broadcast.faces import head_surface
    >>> h = head_surface(points=1500)
    >>> r = face_region(h.mesh, h.landmarks)
    >>> r.filled.mesh.euler_characteristic
    1
    """
    require_manifold(head)
    if vertices is not None:
        keep = np.zeros(head.n_vertices, dtype=bool)
        keep[_check_indices(vertices, head.vertices, "region vertices", min_count=1)] = True
        return _region_from_faces(head, np.flatnonzero(keep[head.faces].all(axis=1)), None)
    P = _check_indices(landmarks, head.vertices, "face landmarks")
    inside = _inside(head, P)
    if margin is None:
        ext = np.linalg.norm(head.vertices[P].max(0) - head.vertices[P].min(0))
        margin = 0.15 * float(ext)
    if margin < 0 or not np.isfinite(margin):
        raise ValueError(f"margin must be a non-negative number, got {margin}")
    d = geodesic_distance(head, np.flatnonzero(inside))
    keep = (d <= margin) | inside
    faces = np.flatnonzero(keep[head.faces].all(axis=1))
    faces = _absorb_islands(head, faces)
    return _region_from_faces(head, faces, float(margin))


def _absorb_islands(head: TriMesh, faces: IndexArray) -> IndexArray:
    """`faces` plus every component of the rest but the largest (the rest of the head)."""
    chosen = np.zeros(head.n_faces, dtype=bool)
    chosen[faces] = True
    # keep S's own component holding most faces, then fill its islands
    if faces.size:
        _, cs = csgraph.connected_components(face_adjacency(head, faces), directed=False)
        main = np.bincount(cs).argmax()
        chosen[:] = False
        chosen[faces[cs == main]] = True
    rest = np.flatnonzero(~chosen)
    if rest.size:
        _, cr = csgraph.connected_components(face_adjacency(head, rest), directed=False)
        biggest = np.bincount(cr).argmax()
        chosen[rest[cr != biggest]] = True
    return np.flatnonzero(chosen)


def blend_weights(region: FaceRegion) -> FloatArray:
    r"""(k,) weights :math:`w = 1 - (d / \max d)^2` on S: 1 on the seam, 0 at the farthest point.

    d is the geodesic distance (fast marching) to the seam on S with its holes filled.

    Examples
    --------
    >>> from bemap.applications.broadcast.faces import head_surface
    >>> h = head_surface(points=1500)
    >>> w = blend_weights(face_region(h.mesh, h.landmarks))
    >>> float(w.min()), float(w.max())
    (0.0, 1.0)
    """
    d = geodesic_distance(region.filled.mesh, region.seam)[: region.mesh.n_vertices]
    d[region.seam] = 0.0
    top = float(d.max())
    if not top > 0:
        raise TopologyError("the face region has no interior; give a larger margin")
    return 1.0 - (d / top) ** 2


def face_direction(head: TriMesh, region: FaceRegion) -> FloatArray:
    """(3,) unit vector: the area-weighted mean normal of S, the way the face looks."""
    n = face_normals(head.vertices, head.faces[region.faces], unit=False).sum(0)
    return n / max(float(np.linalg.norm(n)), 1e-300)


#: the mouth's own motion (`mouth_weights`): whole within this share of the mouth's width
#: of its rim, none beyond this share
MOUTH_FOLLOW = (0.25, 0.9)


def mouth_weights(region: FaceRegion, vertices: FloatArray, moving: int) -> FloatArray | None:
    r"""(k,) weights on S, 1 at the head's mouth opening and 0 from most of its width away,
    or None where S has no hole but the seam near the landmark that moves most.

    The opening is the hole of S (a boundary loop other than the seam) nearest to the
    local vertex `moving` (the landmark that moves most across a broadcast's frames: a
    lip). Within ``MOUTH_FOLLOW[0]`` of the hole's width of its rim (shortest edge paths
    on S, whose upper and lower lips meet only at the corners) the weight is 1; it falls
    as a smoothstep to 0 at ``MOUTH_FOLLOW[1]`` widths, and never reaches the seam.

    Parameters
    ----------
    region : FaceRegion
    vertices : (k, 3) float array
        S's positions (the deformed head's).
    moving : int
        Local index in S of the landmark that moves most.
    """
    mesh = TriMesh(np.asarray(vertices, dtype=np.float64), region.mesh.faces)
    seam = set(np.asarray(region.seam).tolist())
    holes = [loop for loop in boundary_loops(mesh) if not seam.issuperset(loop.tolist())]
    if not holes:
        return None
    V = mesh.vertices
    near = [float(np.linalg.norm(V[loop] - V[moving], axis=1).min()) for loop in holes]
    rim = holes[int(np.argmin(near))]
    R = V[rim]
    width = float(np.sqrt(((R[:, None, :] - R[None, :, :]) ** 2).sum(-1).max()))
    d = csgraph.dijkstra(edge_graph(mesh), indices=rim, min_only=True)
    lo, hi = MOUTH_FOLLOW[0] * width, MOUTH_FOLLOW[1] * width
    hi = min(hi, 0.8 * float(d[region.seam].min()))   # the seam stays the head's
    lo = min(lo, 0.5 * hi)
    t = np.clip((hi - d) / max(hi - lo, 1e-300), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)

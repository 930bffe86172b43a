r"""Morphing through registered surfaces (Section 5.3).

Every surface is registered onto one connectivity (the balanced-map remesh of
the first surface), then each vertex is interpolated in time: the linear
homotopy :math:`H(t) = (1-t) M_0 + t M_1` for two surfaces, a piecewise cubic
Hermite interpolant (SciPy's PCHIP, shape-preserving, no overshoot) through three
or more. The frames are written by `write_frames` (one mesh per frame),
`bemap.io.write_glb` (one animated glTF) and `bemap.viz.render_mp4` (a video).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, MutableMapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.applications.register import (
    Landmarks,
    disk_map_passing_warnings,
    pull_back,
    register_landmarks,
)
from bemap.applications.remesh import points_inside_boundary, remesh
from bemap.errors import ResourceLimitError
from bemap.io import write_mesh
from bemap.mesh.core import TriMesh
from bemap.parameterization import DiskMap

__all__ = ["Morph", "MouthSplit", "build_morph", "interpolate_frames", "open_lips",
           "place_backdrop", "split_mouth", "stale_frames", "write_frames"]


@dataclass(frozen=True)
class Morph:
    """Keyframe surfaces sharing one connectivity.

    Attributes
    ----------
    faces : (m, 3) int array
    keyframes : (K, n, 3) float array
        Vertex positions of each registered surface, the first one first.
    times : (K,) float array
        Keyframe times, increasing (default 0, 1, ..., K - 1).
    info : list of dict
        The registration report of each keyframe after the first.
    opening : (j,) int array
        Faces that are the mouth opening, not face surface (see `build_morph`'s
        `mouth`); empty by default.
    """

    faces: IndexArray
    keyframes: FloatArray
    times: FloatArray
    info: list[dict[str, Any]]
    opening: IndexArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def surface_faces(self) -> IndexArray:
        """The faces that are surface: all but the `opening`."""
        return np.setdiff1d(np.arange(len(self.faces)), self.opening)


#: how far behind the lips the mouth's dark backdrop sits (a fraction of the face's
#: diagonal), and how much wider than the lips' opening it is (a fraction of its size)
MOUTH_DEPTH, MOUTH_MARGIN = 0.012, 0.03

#: the window along the lips (their parameter runs 0 to 4, corner to corner) over which the
#: opening's reach from the midline is taken (`open_lips`)
OPEN_WINDOW = 0.05


@dataclass(frozen=True)
class MouthSplit:
    """A remesh cut along the closed lips' contact line, with a backdrop behind them.

    Attributes
    ----------
    faces : (m + j, 3) int array
        The remesh's faces with the lower (or upper) side of the cut on the copies of
        the path's inner vertices, then the `j` backdrop faces.
    uv : (n + c, 2) float array
        The disk point each surface vertex is carried to on a keyframe: the remesh's own,
        except for the path's vertices and copies (on the upper and lower inner-lip curve
        of the reference's disk) and the remesh vertices between those curves (moved
        onto their side's curve).
    path : (k,) int array
        The cut, corner to corner, as remesh vertices.
    upper, lower : (k,) int array
        The cut's vertices on the upper and the lower lip (the corners in both).
    backdrop : (2k - 2,) int array
        The lips' chains: the vertices the backdrop copies (`upper`, then `lower`'s inner
        ones); the backdrop's own vertices follow the surface's, in that order.
    """

    faces: IndexArray
    uv: FloatArray
    path: IndexArray
    upper: IndexArray
    lower: IndexArray
    backdrop: IndexArray


def _along(P: FloatArray, line: FloatArray) -> tuple[IndexArray, FloatArray, FloatArray]:
    """Nearest points of the polyline `line` (s, 2) to `P` (p, 2): the segment, the
    parameter on it, and the signed side (cross product sign: left of the line > 0)."""
    a, ab = line[:-1], np.diff(line, axis=0)
    t = np.clip(np.einsum("psd,sd->ps", P[:, None] - a[None], ab)
                / np.maximum(np.einsum("sd,sd->s", ab, ab), 1e-300), 0.0, 1.0)
    d = np.linalg.norm(P[:, None] - (a[None] + t[..., None] * ab[None]), axis=2)
    j = d.argmin(axis=1)
    r = P - a[j]
    side = np.sign(ab[j, 0] * r[:, 1] - ab[j, 1] * r[:, 0])
    return j, t[np.arange(len(P)), j], side


def split_mouth(faces: IndexArray, uv: FloatArray, contour_uv: FloatArray) -> MouthSplit:
    """Cut a remesh along the contact line of closed lips, in the disk.

    Parameters
    ----------
    faces : (m, 3) int array
        The remesh's faces (counter-clockwise in the disk).
    uv : (n, 2) float array
        Its vertices' disk points.
    contour_uv : (8, 2) float array
        The reference's inner-lip landmarks in the disk, in order around the mouth, a
        corner first and the other corner fifth (ibug points 60-67).

    Returns
    -------
    MouthSplit
        The cut runs from the remesh vertex nearest one corner to the one nearest the
        other along the remesh's edges, as close to the midline between the upper and
        the lower lip as the edges go (shortest path with distance from it penalised).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    from bemap.mesh.repair import split_along_path

    F = np.asarray(faces, dtype=np.int64)
    U = np.asarray(uv, dtype=np.float64)
    C = np.asarray(contour_uv, dtype=np.float64)
    upper_c, lower_c = C[[0, 1, 2, 3, 4]], C[[0, 7, 6, 5, 4]]
    mid = (upper_c + lower_c) / 2
    n = len(U)
    plane = TriMesh(np.column_stack([U, np.zeros(n)]), F)
    E = plane.edges
    length = np.linalg.norm(U[E[:, 0]] - U[E[:, 1]], axis=1)
    h = float(np.median(length))
    M = (U[E[:, 0]] + U[E[:, 1]]) / 2
    j, t, _ = _along(M, mid)
    off = np.linalg.norm(M - (mid[j] + t[:, None] * (mid[j + 1] - mid[j])), axis=1)
    w = length * (1.0 + 25.0 * (off / h) ** 2)
    G = coo_matrix((np.r_[w, w], (np.r_[E[:, 0], E[:, 1]], np.r_[E[:, 1], E[:, 0]])),
                   shape=(n, n)).tocsr()
    start, end = cKDTree(U).query(mid[[0, -1]])[1]
    _, pred = dijkstra(G, indices=int(start), return_predecessors=True)
    walk = [int(end)]
    while walk[-1] != start:            # a walk along the path, tens of vertices
        walk.append(int(pred[walk[-1]]))
    path = np.array(walk[::-1], dtype=np.int64)
    cut = split_along_path(plane, path)
    inner = path[1:-1]
    copies = n + np.arange(inner.size)
    # which side took the copies: the faces on the path's right; the upper lip is on the
    # left of the midline from corner 0 to corner 4 when the upper landmarks are
    upper_left = _along(upper_c[2:3], mid)[2][0] > 0
    orig_side, copy_side = (upper_c, lower_c) if upper_left else (lower_c, upper_c)
    Q = np.vstack([U, U[inner]])

    def onto(curve: FloatArray, P: FloatArray) -> FloatArray:
        k, s, _ = _along(P, mid)
        return curve[k] + s[:, None] * (curve[k + 1] - curve[k])

    Q[path[[0, -1]]] = mid[[0, -1]]
    Q[inner] = onto(orig_side, U[inner])
    Q[copies] = onto(copy_side, U[inner])
    # the remesh vertices near the cut that are not beyond their own side's lip (the cut
    # zig-zags along the edges, the lips' curves are straight between landmarks): onto it.
    # A vertex is on the originals' side when it is left of the cut (its faces are)
    near = cKDTree(U[path]).query(U, distance_upper_bound=2.5 * h)[0] < np.inf
    near[path] = False
    k_end = _along(U, mid)
    inside = ~(((k_end[0] == 0) & (k_end[1] <= 0)) |
               ((k_end[0] == len(mid) - 2) & (k_end[1] >= 1)))
    b = np.flatnonzero(near & inside)
    left = _along(U[b], U[path])[2] > 0
    own = np.where(left == upper_left, 1, 0)             # 1: the upper lip's side
    sign_up = 1.0 if upper_left else -1.0                # the upper lip: left of the midline
    s_up = _along(U[b], upper_c)[2]
    s_low = _along(U[b], lower_c)[2]
    wrong_up = (own == 1) & (s_up != sign_up)
    wrong_low = (own == 0) & (s_low != -sign_up)
    Q[b[wrong_up]] = onto(upper_c, U[b[wrong_up]])
    Q[b[wrong_low]] = onto(lower_c, U[b[wrong_low]])
    orig_chain = path
    copy_chain = np.r_[path[0], copies, path[-1]]
    up, low = (orig_chain, copy_chain) if upper_left else (copy_chain, orig_chain)
    tris, backdrop = _backdrop_strip(Q, path.size, up, low)
    return MouthSplit(np.vstack([np.asarray(cut.mesh.faces), tris]), Q, path, up, low,
                      backdrop)


def _backdrop_strip(Q: FloatArray, k: int, up: IndexArray, low: IndexArray
                    ) -> tuple[IndexArray, IndexArray]:
    """The backdrop behind a cut of `k` path vertices: triangles of a strip between
    copies of the two lips' chains `up` and `low` (new vertices after the `Q` ones, the
    lips' shared corners once), counter-clockwise as the surface; and the vertices the
    copies are of."""
    base = len(Q)
    bu = base + np.arange(k)
    bl = np.r_[bu[0], base + k + np.arange(k - 2), bu[-1]]
    quads = np.column_stack([bu[:-1], bu[1:], bl[1:], bl[:-1]])
    tris = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tris = tris[(tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) &
                (tris[:, 0] != tris[:, 2])]
    backdrop = np.r_[up, low[1:-1]]
    P = np.vstack([Q, Q[backdrop]])
    e1, e2 = P[tris[:, 1]] - P[tris[:, 0]], P[tris[:, 2]] - P[tris[:, 0]]
    area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    tris[area < 0] = tris[area < 0][:, [0, 2, 1]]    # counter-clockwise, as the surface
    return tris, backdrop


def _lip_sides(U: FloatArray, split: MouthSplit, s: FloatArray, reach: float) -> FloatArray:
    """(n + c,) +1 for the surface vertices on the cut's left (the originals' lip), -1 on
    its right (the copies'), 0 elsewhere: the two pieces of the split surface within
    `reach` of the cut and between the corners (there the slit parts them), told apart by
    the faces they hold (next to a zig-zag cut a point's side of the polyline misleads)."""
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    from bemap.mesh.topology import face_adjacency

    n = len(U) - (split.path.size - 2)
    surface = TriMesh(np.column_stack([U, np.zeros(len(U))]),
                      split.faces[(split.faces < len(U)).all(axis=1)])
    near = (cKDTree(U[split.path]).query(U)[0] < reach) & (s > 0.02) & (s < 3.98)
    near[split.path[[0, -1]]] = False
    sel = np.flatnonzero(near[surface.faces].all(axis=1))
    if sel.size == 0:
        return np.zeros(len(U))
    F = surface.faces[sel]
    # the split surface's pieces near the cut: faces across the slit share no edge
    _, comp = connected_components(face_adjacency(surface, sel), directed=False)
    left = np.unique(comp[np.isin(F, split.path[1:-1]).any(axis=1)])
    right = np.unique(comp[(F >= n).any(axis=1)])
    side = np.where(np.isin(comp, left), 1.0, 0.0) - np.where(np.isin(comp, right), 1.0, 0.0)
    votes = np.zeros(len(U))
    np.add.at(votes, F.ravel(), np.repeat(side, 3))
    count = np.zeros(len(U))
    np.add.at(count, F.ravel(), 1.0)
    own = np.where(count > 0, np.sign(votes) * (np.abs(votes) == count), 0.0)
    own[split.path[1:-1]] = 1.0
    own[n:] = -1.0
    return own


def open_lips(uv: FloatArray, split: MouthSplit, contour_uv: FloatArray, h: FloatArray,
              vertices: FloatArray, lips: FloatArray, view: FloatArray,
              spacing: float) -> FloatArray:
    """Disk points of a keyframe's surface vertices, moved out of its mouth's opening.

    The keyframe's opening is the part of its surface inside its inner-lip landmarks
    (`lips`, seen along the normal of their best plane); `h` (its registered disk map)
    takes it to a region around the reference's closed lips. Across the lips, each side's
    band from the midline to that region's edge plus a margin is squeezed into the margin,
    so the lips' chains land on the opening's edge and nothing of the surface inside it.

    Parameters
    ----------
    uv : (n + c, 2) float array
        The surface vertices' disk points (`MouthSplit.uv`).
    split : MouthSplit
    contour_uv : (8, 2) float array
        The reference's inner-lip landmarks in the disk.
    h : (p, 2) float array
        The keyframe's registered disk map, of `vertices` (p, 3).
    lips : (8, 3) float array
        The keyframe's inner-lip landmark positions.
    view : (3,) float array
        The surface's unit normal at the mouth: the opening is seen along it.
    spacing : float
        The remesh's edge length in the disk.

    Returns
    -------
    (n + c, 2) float array
    """
    from matplotlib.path import Path as Polygon

    C = np.asarray(contour_uv, dtype=np.float64)
    mid = (C[[0, 1, 2, 3, 4]] + C[[0, 7, 6, 5, 4]]) / 2
    centre = lips.mean(axis=0)
    across = lips[4] - lips[0]
    width = float(np.linalg.norm(across))
    e1 = across - np.dot(across, view) * view
    e1 /= np.linalg.norm(e1)
    basis = np.stack([e1, np.cross(view, e1)])
    rel = vertices - centre
    near = np.flatnonzero((np.linalg.norm(rel, axis=1) < width) &
                          (np.abs(rel @ view) < 0.5 * width))
    if near.size == 0:
        return uv
    inside = near[Polygon((lips - centre) @ basis.T).contains_points(rel[near] @ basis.T)]
    if inside.size == 0:
        return uv
    j, t, side = _along(h[inside], mid)
    foot = mid[j] + t[:, None] * (mid[j + 1] - mid[j])
    off = np.linalg.norm(h[inside] - foot, axis=1)
    s_in = np.clip(j + t, 0.0, 4.0)
    # each side's reach along the lips: the largest offset of the opening's points within
    # OPEN_WINDOW of each place (an envelope on a grid of the lips' parameter)
    centres = np.linspace(0.0, 4.0, 161)
    close = np.abs(s_in[None, :] - centres[:, None]) < OPEN_WINDOW          # (161, q)
    reach = np.zeros((2, centres.size))
    for k, sign in enumerate((1.0, -1.0)):           # the two sides of the midline
        pick = close & (side == sign)[None, :]
        reach[k] = np.where(pick, off[None, :], 0.0).max(axis=1)
    U = np.asarray(uv, dtype=np.float64)
    ju, tu, _ = _along(U, mid)
    su = ju + tu
    footu = mid[ju] + tu[:, None] * (mid[ju + 1] - mid[ju])
    d = U - footu
    seg = mid[ju + 1] - mid[ju]
    normal = np.column_stack([-seg[:, 1], seg[:, 0]]) / np.linalg.norm(seg, axis=1)[:, None]
    # each vertex's side is its lip's: left of the cut (the originals) or right (the copies)
    own = _lip_sides(U, split, su, float(reach.max()) + 4.0 * spacing)
    a = np.where(own > 0, np.interp(su, centres, reach[0]), np.interp(su, centres, reach[1]))
    margin = np.maximum(2.0 * spacing, a)
    o_signed = np.einsum("pd,pd->p", d, normal) * own   # offset towards the own side
    o = np.maximum(o_signed, 0.0)
    squeeze = (own != 0) & (o < a + margin) & (su > 0) & (su < 4) & (a > 0)
    o_new = a + o * margin / (a + margin)
    out = U.copy()
    out[squeeze] = footu[squeeze] + (own[squeeze] * o_new[squeeze])[:, None] * normal[squeeze]
    return out


def place_backdrop(X: FloatArray, split: MouthSplit, normal: FloatArray, *, depth: float,
                   margin: float = MOUTH_MARGIN) -> FloatArray:
    """(n + c + 2k - 2, 3): a keyframe's surface vertices `X` and the backdrop's.

    The backdrop is set `depth` behind the lips (against `normal`, the surface's unit
    normal at the mouth, turned outwards: the side the surface's area-weighted normals
    point to, away from its centroid), `margin` wider than the opening along the lips,
    `depth` beyond each lip across them and beyond each corner along them, so that it
    fills the view through even a hairline opening and the folds at the corners."""
    Xb = X[split.backdrop]
    F = split.faces[(split.faces < len(X)).all(axis=1)]
    A = np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])
    outwards = np.einsum("fd,fd->", A, X[F].mean(axis=1) - X.mean(axis=0)) >= 0
    N = -np.asarray(normal, dtype=np.float64) if outwards else np.asarray(normal, float)
    centre = Xb.mean(axis=0)
    flat = (Xb - centre) - np.outer((Xb - centre) @ N, N)
    k = split.upper.size
    along = X[split.upper[-1]] - X[split.upper[0]]
    up = np.cross(N, along)
    up /= max(float(np.linalg.norm(up)), 1e-300)
    if np.dot(X[split.upper].mean(axis=0) - X[split.lower].mean(axis=0), up) < 0:
        up = -up
    widen = np.zeros(len(Xb))
    widen[1:k - 1], widen[k:] = 1.0, -1.0               # upper lip up, lower lip down
    B = Xb + margin * flat + depth * (N + widen[:, None] * up)
    side = along / max(float(np.linalg.norm(along)), 1e-300)
    B[0] -= depth * side                                # and past each corner, where the
    B[k - 1] += depth * side                            # lips fold as the mouth opens
    return np.vstack([X, B])


#: passes of the rim smoothing (`_smooth_chain`) on each keyframe's lips
RIM_SMOOTHING = 4


def _smooth_chain(P: FloatArray, passes: int = RIM_SMOOTHING) -> FloatArray:
    """(k, 3) a lip's rim, corner to corner, smoothed along itself with its corners fixed:
    `passes` of ``p_i <- p_i / 2 + (p_{i-1} + p_{i+1}) / 4``. The rim runs along remesh
    edges that zigzag across the lips' contact line; pulled back onto an open mouth the
    zigzag reads as a saw-toothed edge."""
    P = np.array(P, dtype=np.float64)
    for _ in range(passes):
        P[1:-1] = 0.5 * P[1:-1] + 0.25 * (P[:-2] + P[2:])
    return P


def _keyframe_lips(mesh: TriMesh, lm: Landmarks | None, mouth: IndexArray, h: FloatArray,
                   edge: IndexArray, lips_uv: FloatArray) -> FloatArray:
    """(8, 3) a keyframe's inner-lip landmarks: the reference's own (`lm` None), else the
    keyframe's vertices paired with them; one that is not paired is carried by the
    registered map `h` (which squeezes an open mouth into the closed lips' thin disk
    region, so a landmark's own vertex is the better place)."""
    if lm is None:
        return np.asarray(mesh.vertices)[mouth]
    out = pull_back(h, mesh.faces, edge, mesh.vertices, lips_uv)[0]
    src, tgt = np.asarray(lm.interior_source), np.asarray(lm.interior_target)
    order = np.argsort(tgt, kind="stable")
    at = np.minimum(np.searchsorted(tgt[order], mouth), len(tgt) - 1)
    found = tgt[order][at] == mouth
    out[found] = np.asarray(mesh.vertices)[src[order][at[found]]]
    return out


def _jsonable(x: Any) -> Any:
    """numpy scalars and arrays in a registration's info, as JSON has them."""
    return x.tolist() if isinstance(x, np.ndarray | np.generic) else str(x)


def _onto_rim(uv: FloatArray, rim: IndexArray, h: FloatArray, boundary: IndexArray
              ) -> FloatArray:
    """`uv` with the points `rim` (on the reference's boundary polygon) moved radially onto
    the boundary polygon of the disk map `h`: the remesh's outline on each surface's own
    (a chord point of one polygon lies up to a sagitta inside the other)."""
    out = np.array(uv, dtype=np.float64)
    out[rim] = points_inside_boundary(h, boundary, np.arctan2(out[rim, 1], out[rim, 0]))
    return out


def _register_keyframes(meshes: Sequence[TriMesh], landmarks: Sequence[Landmarks], g: DiskMap,
                        base_uv: FloatArray, rim: IndexArray,
                        kept: MutableMapping[str, dict[str, np.ndarray]],
                        progress: Callable[[str], None] | None
                        ) -> tuple[list[FloatArray], list[dict], list[tuple[Any, Any, TriMesh]]]:
    """`build_morph`'s keyframes after the first: every other surface registered onto the
    first (or its registration taken from `kept`, where a run before kept it) and the
    remesh's vertices (at `base_uv` in g's disk) pulled back onto it; each one's
    registration info; and every keyframe's (disk map, boundary, surface), the first's too.
    The remesh's outline vertices `rim` land on each surface's boundary."""
    frames = []
    infos = []
    pulls = [(g.uv, g.boundary, meshes[0])]    # each keyframe's disk map and surface
    for k, (mesh, lm) in enumerate(zip(meshes[1:], landmarks, strict=True), start=1):
        if f"surface_{k}" in kept:
            step = kept[f"surface_{k}"]
            h, boundary, info = step["h"], step["boundary"], json.loads(str(step["info"]))
            done = "kept from an earlier run"
        else:
            reg = register_landmarks(mesh, meshes[0], lm, g=g)
            h, boundary, info = np.asarray(reg.h), np.asarray(reg.f.boundary), reg.info
            kept[f"surface_{k}"] = {"h": h, "boundary": boundary,
                                    "info": np.array(json.dumps(info, default=_jsonable))}
            done = "registered"
        X, _, _ = pull_back(h, mesh.faces, boundary, mesh.vertices,
                            _onto_rim(base_uv, rim, h, boundary))
        frames.append(X)
        infos.append(info)
        pulls.append((h, boundary, mesh))
        if progress is not None:
            progress(f"surface {k} of {len(meshes) - 1} {done}: landmark residual "
                     f"{100 * info['interior_residual_max']:.3f} % of the diagonal, "
                     f"{info['folds']} folds")
    return frames, infos, pulls


def build_morph(meshes: Sequence[TriMesh], landmarks: Sequence[Landmarks], *,
                n_vertices: int | None = None, times: Sequence[float] | None = None,
                mouth: IndexArray | None = None,
                progress: Callable[[str], None] | None = None,
                steps: MutableMapping[str, dict[str, np.ndarray]] | None = None,
                sealed: Sequence[int] = ()) -> Morph:
    """Carry one connectivity, the remesh of the first surface, onto every surface.

    Every other surface M_k is registered onto M_0 (`register_landmarks`, sharing
    M_0's balanced disk map g), which gives the disk map h_k of M_k aligned with
    g; each vertex of the remesh sits at a known point of g's disk, and its place
    on M_k is found by point location in h_k's image and barycentric coordinates.

    Parameters
    ----------
    meshes : sequence of TriMesh
        Two or more disks; the first is the reference.
    landmarks : sequence of Landmarks
        ``landmarks[i]`` pairs vertices of ``meshes[i + 1]`` (source) with vertices of
        ``meshes[0]`` (target).
    n_vertices : int, optional
        Vertices of the common remesh over the whole disk (default: the first mesh's).
    times : sequence of float, optional
        Keyframe times (default 0, 1, ...).
    mouth : (8,) int array, optional
        The first surface's inner-lip landmark vertices in order around the mouth, a
        corner first and the other fifth (ibug points 60-67). The mouth is then a real
        opening: the remesh is split along the lips' contact line (`split_mouth`, its
        vertices doubled), the upper lip's side follows the upper inner-lip curve of
        every keyframe and the lower the lower, so a closed reference is not stretched
        over an open mouth; a dark backdrop set behind the lips (`place_backdrop`) is
        ``Morph.opening``, drawn by a video and the glb (frame files hold the surface).
    progress : callable, optional
        Called with a line per registered surface.
    steps : mutable mapping of str to dicts of arrays, optional
        Finished steps, kept as they finish and taken from it where there: ``reference``
        (the first surface's disk map: ``uv``, ``boundary``) and ``surface_k`` (the k-th
        registration: ``h``, ``boundary``, ``info`` as JSON), so a run that is stopped
        keeps its registrations for the next (`bemap.applications.broadcast.manifest`
        stores them on disk). The caller answers for it matching these surfaces.
    sealed : sequence of int, optional
        With `mouth`: the surfaces (indices into `meshes`) whose lips meet, as the
        reference's do: their lips are not opened however far apart their inner-lip
        landmarks lie (a bilabial closure scanned with the lips a few mm apart showed the
        backdrop through a slit).

    Returns
    -------
    Morph
        With ``info[k]["mouth_split_vertices"]`` and ``["mouth_backdrop_faces"]`` when
        `mouth` is given.

    Raises
    ------
    ValueError
        Fewer than two meshes, or not one landmark set per other mesh.
    MeshError, LandmarkError
        From the disk maps and registrations.
    """
    if len(meshes) < 2:
        raise ValueError(f"a morph needs at least two surfaces, got {len(meshes)}")
    if len(landmarks) != len(meshes) - 1:
        raise ValueError(f"expected {len(meshes) - 1} landmark sets (one per surface after the "
                         f"first), got {len(landmarks)}")
    T = np.arange(len(meshes), dtype=np.float64) if times is None else np.asarray(times, float)
    if T.shape != (len(meshes),) or (np.diff(T) <= 0).any():
        raise ValueError("times must be increasing, one per surface")
    g: DiskMap
    kept = steps if steps is not None else {}
    if "reference" in kept:
        g = DiskMap(meshes[0], kept["reference"]["uv"], kept["reference"]["boundary"],
                    "balanced")
    else:
        g, _ = disk_map_passing_warnings(meshes[0], "reference surface")
        kept["reference"] = {"uv": np.asarray(g.uv), "boundary": np.asarray(g.boundary)}
    base = remesh(g, n_vertices=n_vertices, rim="circle")   # the surface's own outline
    rim = np.flatnonzero(base.mesh.boundary_mask)
    others, infos, pulls = _register_keyframes(meshes, landmarks, g, base.uv, rim, kept,
                                               progress)
    frames = [np.asarray(base.mesh.vertices), *others]
    F = np.asarray(base.mesh.faces)
    K = np.stack(frames)
    if mouth is None:
        return Morph(F, K, T, infos)
    return _with_mouth(F, K, T, infos, base.uv, base.mesh.edges, g.uv,
                       np.asarray(mouth, dtype=np.int64), pulls, landmarks, progress,
                       frozenset(int(i) for i in sealed))


def _with_mouth(F: IndexArray, K: FloatArray, T: FloatArray, infos: list[dict],
                base_uv: FloatArray, plane: IndexArray, g_uv: FloatArray,
                mouth_ix: IndexArray,
                pulls: list[tuple[Any, IndexArray, TriMesh]],
                landmarks: Sequence[Landmarks], progress: Callable[[str], None] | None,
                sealed: frozenset[int] = frozenset()) -> Morph:
    """`build_morph`'s keyframes `K` with the mouth opened: the remesh (faces `F`, at
    `base_uv` in g's disk, its edges `plane`) split along the reference's lips, each
    keyframe's lips placed on its own inner-lip curve (but the reference's and the
    `sealed` ones', which stay closed), a backdrop behind them."""
    # the reference's inner-lip landmarks in its disk: the closed lips' contact line
    split = split_mouth(F, base_uv, g_uv[mouth_ix])
    n = len(base_uv)
    spacing = float(np.median(np.linalg.norm(base_uv[plane[:, 0]] - base_uv[plane[:, 1]],
                                             axis=1)))
    depth = MOUTH_DEPTH * float(np.linalg.norm(np.ptp(K[0], axis=0)))
    placed = []
    closed = np.vstack([base_uv, base_uv[split.path[1:-1]]])
    lips_uv = g_uv[mouth_ix]
    for k, (X, (h, edge, m), pairs) in enumerate(zip(K, pulls, [None, *landmarks],
                                                      strict=True)):
        ring = np.isin(F, split.path).any(axis=1)
        view = np.cross(X[F[ring, 1]] - X[F[ring, 0]], X[F[ring, 2]] - X[F[ring, 0]]).sum(0)
        view /= np.linalg.norm(view)
        # the reference's lips are closed: its frame is the remesh itself, each copy on its
        # original (no gap along the lips), and so are a sealed keyframe's; an open
        # keyframe's opening is cleared
        if pairs is None or k in sealed:
            W = closed
        else:
            lips = _keyframe_lips(m, pairs, mouth_ix, h, edge, lips_uv)
            W = open_lips(split.uv, split, lips_uv, h, m.vertices, lips, view, spacing)
        moved = np.flatnonzero(np.any(W[:n] != base_uv, axis=1))
        at = pull_back(h, m.faces, edge, m.vertices, np.vstack([W[moved], W[n:]]))[0]
        Y = np.vstack([X, at[moved.size:]])
        Y[moved] = at[:moved.size]
        # the rims smooth, not saw-toothed; a closed keyframe's two rims alike, so they stay
        # together (and a blend towards an open one opens smoothly)
        for chain in (split.upper, split.lower):
            Y[chain] = _smooth_chain(Y[chain])
        placed.append(place_backdrop(Y, split, view, depth=depth))
    m_faces = len(F)
    opening = np.arange(m_faces, len(split.faces))
    for info in infos:
        info["mouth_split_vertices"] = int(split.path.size - 2)
        info["mouth_backdrop_faces"] = int(opening.size)
    if progress is not None:
        progress(f"mouth: the lips split along {split.path.size - 2} vertices of their contact "
                 f"line, a backdrop of {opening.size} faces behind them")
    return Morph(split.faces, np.stack(placed), T, infos, opening)


#: the most memory one interpolated frame sequence may take (k frames x n vertices x 3 x 8 B)
MAX_FRAME_BYTES = 4 * 2**30


def interpolate_frames(morph: Morph, t: FloatArray, *, method: str = "auto") -> FloatArray:
    """(len(t), n, 3) in-between surfaces at times `t`.

    ``method``: "linear" (the linear homotopy between consecutive keyframes), "pchip"
    (piecewise cubic Hermite through all keyframes), or "auto" (linear for two
    keyframes, pchip for more).

    Examples
    --------
    >>> m = Morph(np.array([[0, 1, 2]]), np.stack([np.zeros((3, 3)), np.ones((3, 3))]),
    ...           np.array([0.0, 1.0]), [])
    >>> interpolate_frames(m, np.array([0.25]))[0, 0].tolist()
    [0.25, 0.25, 0.25]
    """
    K = len(morph.times)
    k, n = len(np.atleast_1d(t)), morph.keyframes.shape[1]
    need = k * n * 3 * 8
    if need > MAX_FRAME_BYTES:
        raise ResourceLimitError(f"{k} frames of {n} vertices need {need / 2**30:.1f} GiB, over "
                                 f"the {MAX_FRAME_BYTES // 2**30} GiB limit on one frame "
                                 "sequence: ask for fewer frames or vertices")
    if method == "auto":
        method = "linear" if K == 2 else "pchip"
    t = np.clip(np.asarray(t, dtype=np.float64), morph.times[0], morph.times[-1])
    if method == "linear":
        j = np.clip(np.searchsorted(morph.times, t, side="right") - 1, 0, K - 2)
        s = ((t - morph.times[j]) / (morph.times[j + 1] - morph.times[j]))[:, None, None]
        return (1 - s) * morph.keyframes[j] + s * morph.keyframes[j + 1]
    if method == "pchip":
        from scipy.interpolate import PchipInterpolator

        return np.asarray(PchipInterpolator(morph.times, morph.keyframes, axis=0)(t))
    raise ValueError(f"method must be 'auto', 'linear' or 'pchip', got {method!r}")


def stale_frames(folder: str | os.PathLike[str], keep: list[Path], *, stem: str = "frame"
                 ) -> list[Path]:
    """The frame files of an earlier run in `folder`: bemap's own names (``stem_0000`` and
    a mesh suffix) that are not in `keep`. Nothing else in the folder is touched."""
    pattern = re.compile(rf"{re.escape(stem)}_\d{{4}}\.(ply|obj|off|stl)")
    kept = {Path(p).resolve() for p in keep}
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir()
                  if pattern.fullmatch(p.name) and p.is_file() and p.resolve() not in kept)


def write_frames(folder: str | os.PathLike[str], faces: IndexArray, frames: FloatArray, *,
                 stem: str = "frame", suffix: str = ".ply", double: bool = False) -> list[Path]:
    """Write one mesh file per frame (``stem_0000.ply`` ...), each atomically.

    PLY frames are float32 unless `double` (see `bemap.io.write_mesh`).
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, X in enumerate(frames):  # loop over frames, not elements
        p = out / f"{stem}_{i:04d}{suffix}"
        write_mesh(p, TriMesh(X, faces), double=double)
        paths.append(p)
    return paths

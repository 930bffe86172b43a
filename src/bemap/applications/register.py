r"""Landmark registration of two surfaces through their disk maps (Section 5.2).

With disk maps f: M -> D and g: N -> D, the registration is
:math:`\varphi = g^{-1} \circ h \circ f` where h: D -> D takes the source landmarks
onto the target landmarks: the boundary landmarks exactly (h_B piecewise linear in
arc length between them), the interior ones through the penalized biharmonic
energy (5.2), minimized by the iteration (5.3)

.. math:: h^{(k+1)} = \arg\min_{h_B\ \mathrm{fixed}} \|L_H(h^{(k)}) h\|^2
          + \lambda_k^2 \sum_\ell |h_{P(\ell)} - g(q_\ell)|^2,

with L_H(h) the cotangent Laplacian of the planar map h. A step that folds h is
undone and lambda halved for the rest of the schedule.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from bemap._typing import FloatArray, IndexArray
from bemap.applications.landmarks import landmark_vertices, read_landmark_sets
from bemap.applications.remesh import locate_points, points_inside_boundary
from bemap.errors import LandmarkError, SolverError
from bemap.mesh.checks import require_disk
from bemap.mesh.core import TriMesh
from bemap.mesh.topology import uniform_laplacian
from bemap.metrics.distortion import folded_faces
from bemap.operators.geometry import closest_surface_points, corner_angles, vertex_area_ratios
from bemap.operators.laplacian import assemble_laplacian, cotangent_weights
from bemap.parameterization import DiskMap, balanced_disk_map
from bemap.parameterization.kernels import DiskSystem, to_complex, to_uv
from bemap.solvers.sparse import SPDPattern

__all__ = ["DEFAULT_SCHEDULE", "Landmarks", "Registration", "boundary_landmark_map",
           "pull_back", "read_landmarks", "register_landmarks", "surface_points"]

#: the paper's lambda schedule: 0.2 for 10 steps, 0.4 for 10, ... up to 1.0
DEFAULT_SCHEDULE = tuple(np.repeat([0.2, 0.4, 0.6, 0.8, 1.0], 10).tolist())


@dataclass(frozen=True)
class Landmarks:
    """Corresponding vertices: interior P -> Q and boundary R -> S (0-based indices).

    The interior targets may also be exact surface points, not vertices: with
    `interior_target_faces` (k,) and `interior_target_barycentric` (k, 3), target i is
    the point at those barycentric coordinates in that target face, and
    `interior_target[i]` is only its nearest vertex (for the checks). A landmark
    detected on a scan is a point; snapping it to a vertex moves it by up to half an
    edge, an error the registration would then enforce.
    """

    interior_source: IndexArray
    interior_target: IndexArray
    boundary_source: IndexArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    boundary_target: IndexArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    interior_target_faces: IndexArray | None = None
    interior_target_barycentric: FloatArray | None = None

    def interior_target_values(self, per_vertex: np.ndarray, faces: IndexArray) -> np.ndarray:
        """`per_vertex` values (positions, disk points) at the interior targets, (k, ...)."""
        if self.interior_target_faces is None or self.interior_target_barycentric is None:
            return per_vertex[self.interior_target]
        corners = np.asarray(faces)[self.interior_target_faces]           # (k, 3)
        w = np.asarray(self.interior_target_barycentric)
        return np.einsum("kc,kc...->k...", w, per_vertex[corners])


@dataclass(frozen=True)
class Registration:
    """A source surface placed on a target surface.

    Attributes
    ----------
    mesh : TriMesh
        The source's connectivity with vertices phi(v) on the target surface.
    h : (n, 2) float array
        The disk registration h o f of every source vertex.
    target_faces : (n,) int array
    barycentric : (n, 3) float array
        Where each phi(v) lies on the target.
    f, g : DiskMap
        The disk maps of source and target.
    info : dict
        ``lambdas`` (per accepted step), ``disk_residual`` per step, ``folds``,
        ``rejected_steps``, landmark residuals in 3D.
    """

    mesh: TriMesh
    h: FloatArray
    target_faces: IndexArray
    barycentric: FloatArray
    f: DiskMap
    g: DiskMap
    info: dict[str, Any]


def read_landmarks(path: str | os.PathLike[str], source: TriMesh, target: TriMesh, *,
                   source_name: str | None = None, target_name: str | None = None) -> Landmarks:
    """Corresponding landmarks of two meshes from a landmark file (``docs/formats.md``).

    The two meshes' sets are read by `bemap.io.read_landmark_sets` (keyed by
    `source_name` and `target_name`, the file stems, or the pairs layout); lists of
    the same name are paired entry by entry, and lists whose name starts with
    ``boundary`` are boundary landmarks (points snap to the nearest boundary vertex).
    Interior target landmarks given as ``[x, y, z]`` points are kept as exact surface
    points (the closest point of the target: `Landmarks.interior_target_faces`), not
    snapped to a vertex, which would move them by up to half an edge.

    Raises
    ------
    MeshIOError
        Missing or malformed file.
    LandmarkError
        Out-of-range indices, unequal counts, no list name in common.
    """
    p = Path(path)
    S, T = read_landmark_sets(path, (source_name, target_name))
    sb, tb = require_disk(source), require_disk(target)
    shared = [k for k in S if k in T]
    if not shared:
        raise LandmarkError(f"the landmark sets of {source_name!r} and {target_name!r} in "
                            f"{p.name} share no list name (lists: {sorted(S)[:5]} and "
                            f"{sorted(T)[:5]})")
    parts: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {
        "interior": ([], []), "boundary": ([], [])}
    exact_f: list[np.ndarray] = []   # the interior targets as (face, barycentric)
    exact_w: list[np.ndarray] = []
    any_point = False
    holder = np.empty(target.n_vertices, dtype=np.int64)   # a face holding each vertex
    holder[target.faces.ravel()] = np.repeat(np.arange(target.n_faces), 3)
    for name in shared:
        kind = "boundary" if name.startswith("boundary") else "interior"
        s = landmark_vertices(S[name], source.vertices, f"{name} source landmarks",
                              pool=sb if kind == "boundary" else None)
        t = landmark_vertices(T[name], target.vertices, f"{name} target landmarks",
                              pool=tb if kind == "boundary" else None)
        if s.size != t.size:
            raise LandmarkError(f"expected as many target landmarks as source ones in list "
                                f"{name!r}, found {s.size} for {source_name!r} and {t.size} "
                                f"for {target_name!r}; pair them one to one")
        parts[kind][0].append(s)
        parts[kind][1].append(t)
        if kind == "interior":
            points = isinstance(T[name], list) and bool(T[name]) and \
                all(isinstance(v, list) for v in T[name])
            if points:
                any_point = True
                fi, wi, _ = closest_surface_points(target.vertices, target.faces,
                                                   np.array(T[name], dtype=np.float64))
            else:   # a vertex: a face holding it, all the weight on that corner
                fi = holder[t]
                wi = (target.faces[fi] == t[:, None]).astype(np.float64)
            exact_f.append(np.asarray(fi, dtype=np.int64))
            exact_w.append(wi)

    def cat(xs: list[np.ndarray]) -> IndexArray:
        return np.concatenate(xs).astype(np.int64) if xs else np.zeros(0, dtype=np.int64)

    lm = Landmarks(cat(parts["interior"][0]), cat(parts["interior"][1]),
                   cat(parts["boundary"][0]), cat(parts["boundary"][1]),
                   cat(exact_f) if any_point else None,
                   np.concatenate(exact_w) if any_point else None)
    if lm.interior_source.size + lm.boundary_source.size == 0:
        raise LandmarkError(f"{p.name} holds no landmark pair; give at least one")
    return lm


def _check_landmarks(lm: Landmarks, source: TriMesh, target: TriMesh, sb: IndexArray,
                     tb: IndexArray) -> None:
    for name, idx in (("interior source", lm.interior_source),
                      ("interior target", lm.interior_target),
                      ("boundary source", lm.boundary_source),
                      ("boundary target", lm.boundary_target)):
        u, c = np.unique(idx, return_counts=True)
        if (c > 1).any():
            raise LandmarkError(f"expected distinct {name} landmarks, found repeated vertices "
                                f"{u[c > 1][:5].tolist()}; each vertex may be a landmark once",
                                indices=u[c > 1])
    for name, idx, loop in (("source", lm.boundary_source, sb), ("target", lm.boundary_target, tb)):
        off = ~np.isin(idx, loop)
        if off.any():
            raise LandmarkError(f"expected boundary {name} landmarks on the boundary loop, found "
                                f"{int(off.sum())} off it, first: {idx[off][:5].tolist()}",
                                indices=idx[off])
    if (lm.interior_target_faces is None) != (lm.interior_target_barycentric is None):
        raise LandmarkError("give interior_target_faces and interior_target_barycentric "
                            "together (exact target points), or neither")
    if lm.interior_target_faces is not None and lm.interior_target_barycentric is not None:
        tf = np.asarray(lm.interior_target_faces)
        w = np.asarray(lm.interior_target_barycentric, dtype=np.float64)
        if tf.shape != lm.interior_target.shape or w.shape != (tf.size, 3):
            raise LandmarkError(f"expected one target face and 3 barycentric coordinates per "
                                f"interior landmark ({lm.interior_target.size}), got shapes "
                                f"{tf.shape} and {w.shape}")
        if ((tf < 0) | (tf >= target.n_faces)).any() or not np.isfinite(w).all() or \
                (w < -1e-9).any() or np.abs(w.sum(axis=1) - 1).max(initial=0) > 1e-6:
            raise LandmarkError("exact target points need faces of the target and barycentric "
                                "coordinates that are non-negative and sum to 1")
    if lm.interior_source.size != lm.interior_target.size or \
            lm.boundary_source.size != lm.boundary_target.size:
        raise LandmarkError("expected as many target landmarks as source landmarks")


def _move_boundary_landmarks(lm: Landmarks, sb: IndexArray, tb: IndexArray) -> Landmarks:
    """Interior-listed landmarks that lie on the source boundary cannot be moved by h_I.

    Where the target is on the target boundary too, the pair joins the boundary
    landmarks; otherwise it is dropped from the penalty. Both with a warning.
    """
    import warnings

    on_b = np.isin(lm.interior_source, sb)
    if not on_b.any():
        return lm
    to_b = on_b & np.isin(lm.interior_target, tb)
    drop = on_b & ~to_b
    if to_b.any():
        warnings.warn(f"{int(to_b.sum())} interior landmarks lie on both boundaries (source "
                      f"vertices {lm.interior_source[to_b][:5].tolist()}); they are matched as "
                      "boundary landmarks", UserWarning, stacklevel=3)
    if drop.any():
        warnings.warn(f"{int(drop.sum())} interior landmarks lie on the source boundary but not "
                      f"on the target's (source vertices {lm.interior_source[drop][:5].tolist()});"
                      " the disk registration keeps the boundary on the boundary, so they are "
                      "left out of the matching", UserWarning, stacklevel=3)
    keep = ~on_b
    exact = lm.interior_target_faces is not None and lm.interior_target_barycentric is not None
    return Landmarks(lm.interior_source[keep], lm.interior_target[keep],
                     np.concatenate([lm.boundary_source, lm.interior_source[to_b]]),
                     np.concatenate([lm.boundary_target, lm.interior_target[to_b]]),
                     lm.interior_target_faces[keep] if exact else None,  # type: ignore[index]
                     lm.interior_target_barycentric[keep] if exact else None)  # type: ignore[index]


def boundary_landmark_map(theta: FloatArray, src: FloatArray, tgt: FloatArray) -> FloatArray:
    """Angles of h_B: piecewise linear in arc length, taking angles `src` onto `tgt`.

    Parameters
    ----------
    theta : (b,) float array
        Angles of the source boundary vertices in the disk.
    src, tgt : (r,) float arrays
        Source and target landmark angles (r = 0 gives the identity, r = 1 a rotation).

    Raises
    ------
    LandmarkError
        If the landmarks are not in the same cyclic order on both boundaries
        (h would fold).
    """
    if src.size == 0:
        return theta.copy()
    if src.size == 1:
        return theta + (tgt[0] - src[0])
    order = np.argsort(np.mod(src - src[0], 2 * np.pi))
    a = src[order]
    b = tgt[order]
    a_un = a[0] + np.mod(a - a[0], 2 * np.pi)
    b_un = b[0] + np.mod(b - b[0], 2 * np.pi)
    if (np.diff(b_un) <= 0).any():
        bad = order[np.flatnonzero(np.diff(b_un) <= 0) + 1]
        raise LandmarkError(
            "expected the boundary landmarks in the same cyclic order on both boundaries, found "
            f"landmarks {bad[:5].tolist()} out of order; they would force a fold", indices=bad)
    xa = np.concatenate([a_un, [a_un[0] + 2 * np.pi]])
    xb = np.concatenate([b_un, [b_un[0] + 2 * np.pi]])
    t = a_un[0] + np.mod(theta - a_un[0], 2 * np.pi)
    return np.interp(t, xa, xb)


def _planar_mesh(mesh: TriMesh, uv: FloatArray) -> TriMesh:
    return TriMesh(np.column_stack([uv, np.zeros(len(uv))]), mesh.faces)


def surface_points(g: DiskMap, points: FloatArray) -> tuple[FloatArray, IndexArray, FloatArray]:
    """Map disk points back to the surface of `g`: positions, faces and barycentrics.

    Points outside g's image (beyond the chords of its boundary polygon) are moved
    radially onto the polygon first.
    """
    return pull_back(g.uv, g.mesh.faces, g.boundary, g.mesh.vertices, points)


def pull_back(uv: FloatArray, faces: IndexArray, boundary: IndexArray, vertices: FloatArray,
              points: FloatArray) -> tuple[FloatArray, IndexArray, FloatArray]:
    """Points of a fold-free disk map `uv` carried to `vertices` by barycentric coordinates.

    Returns the positions (k, 3), the faces (k,) and the barycentric coordinates (k, 3).
    Points beyond the boundary polygon are first moved radially onto it.
    """
    P = np.asarray(points, dtype=np.float64).copy()
    tri, bary = locate_points(uv, faces, P)
    miss = np.flatnonzero(tri < 0)
    if miss.size:
        P[miss] = points_inside_boundary(uv, boundary, np.arctan2(P[miss, 1], P[miss, 0]))
        tri2, bary2 = locate_points(uv, faces, P[miss])
        tri[miss], bary[miss] = tri2, bary2
    if (tri < 0).any():
        lost = np.flatnonzero(tri < 0)
        raise LandmarkError(f"{lost.size} registered points fell outside the disk map, "
                            f"first: {lost[:5].tolist()}", indices=lost)
    F = np.asarray(faces)
    X = np.einsum("kc,kcd->kd", bary, np.asarray(vertices)[F[tri]])
    return X, tri, bary


class _LeastSquares:
    """(A^T A + lam^2 S^T S) h_I = -A^T L_IB h_B + lam^2 S^T q on a fixed pattern.

    A = L_II: the interior rows of L_H(h) only (the biharmonic energy of h with its
    boundary fixed). With all rows, as (5.2) is written, the boundary rows pull the
    map away from the landmarks (measured: the landmark residual grew); interior
    rows vanish at h^(k) itself (a planar cotangent Laplacian annihilates its own
    coordinates), so each step moves h only as far as the landmarks ask.
    """

    def __init__(self, mesh: TriMesh, interior: IndexArray, backend: str) -> None:
        n = mesh.n_vertices
        L = uniform_laplacian(mesh)  # the pattern of every L_H(h) below
        A = sp.csr_array(L[interior][:, interior])
        M = sp.coo_array(A.T @ A)
        M.sum_duplicates()
        up = M.row <= M.col
        self.rows, self.cols = M.row[up].astype(np.int64), M.col[up].astype(np.int64)
        self.key = self.rows * len(interior) + self.cols
        self.pattern = SPDPattern(len(interior), self.rows, self.cols, backend=backend)
        self.I = interior
        self.n = n
        self.mesh = mesh

    def solve(self, w: FloatArray, hB: np.ndarray, B: IndexArray, sel: IndexArray,
              q: np.ndarray, lam: float) -> np.ndarray:
        L = assemble_laplacian(self.mesh, w)[self.I]
        A = sp.csr_array(L[:, self.I])
        M = sp.coo_array(A.T @ A)
        M.sum_duplicates()
        up = M.row <= M.col
        key = M.row[up].astype(np.int64) * len(self.I) + M.col[up]
        vals = np.zeros(len(self.key))
        pos = np.minimum(np.searchsorted(self.key, key), len(self.key) - 1)
        if not np.array_equal(self.key[pos], key):
            raise SolverError("registration normal equations left their sparsity pattern")
        vals[pos] = M.data[up]
        diag = np.flatnonzero(self.rows == self.cols)
        extra = np.zeros(len(self.I))
        np.add.at(extra, sel, lam * lam)
        vals[diag] += extra[self.rows[diag]]
        try:
            self.pattern.factor(vals)
        except SolverError:
            # slivers of h can make L_II nearly singular, and its condition number is squared
            # here: retry with a shift of 1e-10 times the median diagonal
            vals[diag] += 1e-10 * float(np.median(np.abs(vals[diag])))
            self.pattern.factor(vals)
        c = L[:, B] @ hB
        out = np.empty(len(self.I), dtype=np.complex128)
        for part in ("real", "imag"):
            rhs = -(A.T @ getattr(c, part))
            np.add.at(rhs, sel, lam * lam * getattr(q, part))
            x = self.pattern.solve(rhs)
            if part == "real":
                out.real = x
            else:
                out.imag = x
        return out


def disk_map_passing_warnings(mesh: TriMesh, which: str, *, backend: str = "auto"
                              ) -> tuple[DiskMap, list[str]]:
    """`balanced_disk_map` whose warnings (beta at a bound, ill-conditioning, folds) are
    passed on: re-issued with `which` named, and returned as lines for a report."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = balanced_disk_map(mesh, backend=backend)
    notes = []
    for w in caught:
        text = f"the {which} disk map: {w.message}"
        notes.append(text)
        warnings.warn(text, w.category, stacklevel=3)
    return m, notes


def register_landmarks(source: TriMesh, target: TriMesh, landmarks: Landmarks, *,
                       f: DiskMap | None = None, g: DiskMap | None = None,
                       schedule: tuple[float, ...] = DEFAULT_SCHEDULE, tol: float = 1e-7,
                       backend: str = "auto") -> Registration:
    """Register `source` onto `target` so that landmarks meet (Section 5.2).

    Parameters
    ----------
    source, target : TriMesh
        Topological disks.
    landmarks : Landmarks
        Interior pairs P -> Q and boundary pairs R -> S (vertex indices).
    f, g : DiskMap, optional
        Disk maps of source and target (default: their balanced maps).
    schedule : tuple of float, optional
        lambda_k per iteration of (5.3) (default: the paper's 0.2 x 10, 0.4 x 10, ... 1.0 x 10).
    tol : float, optional
        Stop once the largest landmark move in the disk is below this.
    backend : str, optional
        Sparse backend.

    Returns
    -------
    Registration

    Raises
    ------
    MeshError
        If a surface is not a disk.
    LandmarkError
        Bad landmarks, or boundary landmarks in a different cyclic order.

    Examples
    --------
    >>> from bemap.shapes import bumpy_cap
    >>> a, b = bumpy_cap(8, rng=1), bumpy_cap(9, rng=2)
    >>> lm = Landmarks(np.array([0]), np.array([0]))   # the two centres
    >>> reg = register_landmarks(a, b, lm)
    >>> reg.info["folds"], reg.mesh.n_vertices == a.n_vertices
    (0, True)
    """

    sb, tb = require_disk(source), require_disk(target)
    given = landmarks
    landmarks = _move_boundary_landmarks(landmarks, sb, tb)
    _check_landmarks(landmarks, source, target, sb, tb)

    passed_on: list[str] = []
    if f is None:
        f, notes = disk_map_passing_warnings(source, "source", backend=backend)
        passed_on += notes
    if g is None:
        g, notes = disk_map_passing_warnings(target, "target", backend=backend)
        passed_on += notes
    gz = to_complex(g.uv)
    q = landmarks.interior_target_values(gz, target.faces)   # the targets in g's disk
    h, hB, system = _initial_harmonic(source, landmarks, to_complex(f.uv), gz, q, sb, backend)
    h, steps = _penalised_steps(source, landmarks, system, h, hB, q, schedule=schedule, tol=tol)
    X, tri, bary = surface_points(g, to_uv(h))
    info = {"warnings": passed_on, **steps,
            **_residuals(source, target, X, h, landmarks, given, sb, tb)}
    return Registration(TriMesh(X, source.faces), to_uv(h), tri, bary, f, g, info)


def _initial_harmonic(source: TriMesh, landmarks: Landmarks, fz: np.ndarray, gz: np.ndarray,
                      q: np.ndarray, sb: IndexArray, backend: str
                      ) -> tuple[np.ndarray, np.ndarray, DiskSystem]:
    """The start of (5.3): the boundary landmarks met by `boundary_landmark_map` (without
    any, f turned onto g by its best rotation) and the interior harmonic in f's disk."""
    if landmarks.boundary_source.size == 0 and landmarks.interior_source.size:
        # no boundary landmarks: first the best rotation of f onto g (a disk automorphism)
        c = np.vdot(fz[landmarks.interior_source], q)
        fz = fz * (c / abs(c) if abs(c) > 0 else 1.0)
    theta = np.angle(fz[sb])
    hb_theta = boundary_landmark_map(theta, np.angle(fz[landmarks.boundary_source]) if
                                     landmarks.boundary_source.size else np.zeros(0),
                                     np.angle(gz[landmarks.boundary_target]) if
                                     landmarks.boundary_target.size else np.zeros(0))
    hB = np.exp(1j * hb_theta)
    system = DiskSystem(source, sb, backend=backend)
    h = fz.copy()
    h[sb] = hB
    h = system.solve_interior(cotangent_weights(_planar_mesh(source, to_uv(fz))), h)
    if folded_faces(source, to_uv(h)).size:
        raise LandmarkError("the boundary landmarks force a fold of the initial harmonic map; "
                            "check that they correspond")
    return h, hB, system


def _penalised_steps(source: TriMesh, landmarks: Landmarks, system: DiskSystem, h: np.ndarray,
                     hB: np.ndarray, q: np.ndarray, *, schedule: tuple[float, ...], tol: float
                     ) -> tuple[np.ndarray, dict[str, Any]]:
    """The iteration (5.3) along `schedule`: a step that folds is rejected and the penalty
    halved for the rest; it stops once the landmarks move less than `tol`."""
    sb = system.B
    pos = np.full(source.n_vertices, -1, dtype=np.int64)
    pos[system.I] = np.arange(system.I.size)
    sel = pos[landmarks.interior_source]
    solver = _LeastSquares(source, system.I, system.backend) if sel.size else None
    lambdas: list[float] = []
    residual = [float(np.abs(h[landmarks.interior_source] - q).max()) if sel.size else 0.0]
    rejected, scale = 0, 1.0
    for lam0 in schedule if solver is not None else ():
        lam = lam0 * scale
        w = cotangent_weights(_planar_mesh(source, to_uv(h)))
        new = h.copy()
        new[system.I] = solver.solve(w, hB, sb, sel, q, lam)  # type: ignore[union-attr]
        if folded_faces(source, to_uv(new)).size:
            rejected += 1
            scale *= 0.5
            if scale < 1e-3:
                break
            continue
        move = float(np.abs(new - h).max())
        h = new
        lambdas.append(lam)
        residual.append(float(np.abs(h[landmarks.interior_source] - q).max()))
        if move < tol:
            break
    return h, {"lambdas": lambdas, "disk_residual": residual, "rejected_steps": rejected,
               "iterations": len(lambdas), "folds": int(folded_faces(source, to_uv(h)).size)}


def _residuals(source: TriMesh, target: TriMesh, X: np.ndarray, h: np.ndarray,
               lm: Landmarks, given: Landmarks, sb: IndexArray, tb: IndexArray
               ) -> dict[str, Any]:
    """The landmark residuals on the target (over its box diagonal) and the distortion of
    the source placed at `X`: angle difference and |log area ratio| per vertex, as
    `bemap.metrics.distortion_summary` measures a map."""
    diag = float(np.linalg.norm(target.vertices.max(0) - target.vertices.min(0)))
    T = target.vertices
    res_i = np.linalg.norm(X[lm.interior_source] - lm.interior_target_values(T, target.faces),
                           axis=1) / diag
    res_b = np.linalg.norm(X[lm.boundary_source] - T[lm.boundary_target], axis=1) / diag
    res_all = np.linalg.norm(X[given.interior_source]
                             - given.interior_target_values(T, target.faces), axis=1) / diag
    unmatched = given.interior_source[np.isin(given.interior_source, sb)
                                      & ~np.isin(given.interior_target, tb)]
    ang = np.degrees(np.abs(corner_angles(source.vertices, source.faces)
                            - corner_angles(X, source.faces)))
    ratios = vertex_area_ratios(source.vertices, source.faces, X)
    return {
        "interior_residual_mean": float(res_i.mean()) if res_i.size else 0.0,
        "interior_residual_max": float(res_i.max()) if res_i.size else 0.0,
        "boundary_residual_max": float(res_b.max()) if res_b.size else 0.0,
        "given_interior_residual_max": float(res_all.max()) if res_all.size else 0.0,
        "unmatched_landmarks": unmatched.tolist(),
        "angle_distortion_mean": float(ang.mean()),
        "log_area_ratio_mean": float(np.abs(np.log(np.maximum(ratios, 1e-300))).mean()),
        "target_diagonal": diag,
    }

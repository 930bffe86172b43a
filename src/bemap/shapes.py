"""Synthetic surfaces bemap generates itself (demo inputs and test oracles).

All are topological disks built from a polar point set in the unit disk,
Delaunay-triangulated in the plane (so the planar mesh is Delaunay) and lifted
by a height function. They are bemap's own data: no external mesh is shipped.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay

from bemap._typing import FloatArray
from bemap.errors import MeshError
from bemap.mesh.checks import require_disk
from bemap.mesh.core import TriMesh

__all__ = ["bumpy_cap", "capsules", "finger", "finger_conformal_uv", "hemisphere", "planar_disk",
           "polar_disk_points", "relief", "rough_disk", "starfish", "tree", "triangulate"]


def polar_disk_points(rings: int, *, jitter: float = 0.0, rng: int | None = 0) -> FloatArray:
    """(n, 2) centre plus ``6k`` points on ring ``k / rings``, k = 1..rings.

    Interior points are jittered by up to ``jitter / rings``; the outer ring stays
    on the unit circle.
    """
    if rings < 2:
        raise ValueError(f"rings must be >= 2, got {rings}")
    k = np.arange(1, rings + 1)
    r = np.repeat(k / rings, 6 * k)
    t = np.concatenate([2 * np.pi * (np.arange(6 * i) + 0.5 * (i % 2)) / (6 * i) for i in k])
    P = np.vstack([[0.0, 0.0], np.column_stack([r * np.cos(t), r * np.sin(t)])])
    if jitter:
        gen = np.random.default_rng(rng)
        inner = np.linalg.norm(P, axis=1) < 1 - 1e-9
        P[inner] += gen.uniform(-jitter, jitter, (int(inner.sum()), 2)) / rings
    return P


def triangulate(P: FloatArray) -> np.ndarray:
    """(m, 3) Delaunay triangles of planar points `P` (k, 2), each counter-clockwise.

    Examples
    --------
    >>> triangulate(np.array([[0., 0.], [1., 0.], [0., 1.]])).shape
    (1, 3)
    """
    F = Delaunay(P).simplices.astype(np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    cw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) < 0
    F[cw] = F[cw][:, [0, 2, 1]]
    return F


def planar_disk(rings: int = 12, *, jitter: float = 0.0, rng: int | None = 0) -> TriMesh:
    """The unit disk itself, z = 0 (a conformal map of it has zero angle distortion).

    Examples
    --------
    >>> planar_disk(rings=4).n_vertices
    61
    """
    P = polar_disk_points(rings, jitter=jitter, rng=rng)
    return TriMesh(np.column_stack([P, np.zeros(len(P))]), triangulate(P))


def hemisphere(rings: int = 12, *, jitter: float = 0.0, rng: int | None = 0) -> TriMesh:
    """Upper unit hemisphere, vertices placed by the equal-area azimuthal projection."""
    P = polar_disk_points(rings, jitter=jitter, rng=rng)
    F = triangulate(P)
    r = np.linalg.norm(P, axis=1)
    # Lambert: planar radius r in [0, 1] -> polar angle phi with r = sqrt(2) sin(phi/2) scaled
    phi = 2.0 * np.arcsin(np.clip(r / np.sqrt(2.0), 0.0, 1.0))
    scale = np.divide(np.sin(phi), r, out=np.ones_like(r), where=r > 0)
    return TriMesh(np.column_stack([P * scale[:, None], np.cos(phi)]), F)


def bumpy_cap(rings: int = 12, *, height: float = 0.6, jitter: float = 0.2,
              rng: int | None = 0) -> TriMesh:
    """A cap with a tall off-centre bump: strongly area-distorted by a conformal map.

    Examples
    --------
    >>> m = bumpy_cap(rings=5)
    >>> m.euler_characteristic
    1
    """
    P = polar_disk_points(rings, jitter=jitter, rng=rng)
    F = triangulate(P)
    x, y = P[:, 0], P[:, 1]
    z = height * np.exp(-((x - 0.25) ** 2 + (y + 0.1) ** 2) / 0.08) + 0.2 * (1 - x * x - y * y)
    return TriMesh(np.column_stack([P, z]), F)


def relief(rings: int = 40, *, rng: int | None = 0) -> TriMesh:
    """bemap's demo surface: a face-like relief (brows, eye sockets, nose, lips, chin).

    A height field over the unit disk made of Gaussian features, so its conformal
    map has strong area distortion at the nose and a balanced map is worth having.
    """
    P = polar_disk_points(rings, jitter=0.25, rng=rng)
    F = triangulate(P)
    x, y = P[:, 0] * 0.8, P[:, 1]

    def g(cx: float, cy: float, sx: float, sy: float) -> FloatArray:
        return np.exp(-(((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2))

    z = (0.35 * (1 - x * x - 0.6 * y * y)          # head curvature
         + 0.55 * g(0.0, -0.05, 0.10, 0.28)         # nose ridge
         + 0.25 * g(0.0, -0.28, 0.14, 0.08)         # nose tip / nostrils
         - 0.18 * g(-0.30, 0.22, 0.14, 0.09)        # eye sockets
         - 0.18 * g(0.30, 0.22, 0.14, 0.09)
         + 0.10 * g(-0.30, 0.38, 0.20, 0.05)        # brows
         + 0.10 * g(0.30, 0.38, 0.20, 0.05)
         + 0.12 * g(0.0, -0.52, 0.22, 0.05)         # lips
         + 0.08 * g(0.0, -0.80, 0.25, 0.10))        # chin
    return TriMesh(np.column_stack([P, z]), F)


def rough_disk(rings: int = 8, *, roughness: float = 0.2, rng: int | None = 0) -> TriMesh:
    """A scan-like disk: strongly jittered points with Gaussian height noise.

    Far from Delaunay in 3D (with ``roughness=0.2`` about 17 % of the edges have
    negative cotangent weights, as on the real face scans), so cotangent-harmonic
    maps of it fold. The test bed of the fold-free default.

    Examples
    --------
    >>> rough_disk(6).n_faces
    216
    """
    P = polar_disk_points(rings, jitter=0.45, rng=rng)
    z = roughness * np.random.default_rng(rng).normal(size=len(P))
    return TriMesh(np.column_stack([P, z]), triangulate(P))


def finger(length: float = 4.0, radius: float = 0.2, *, segments: int = 48) -> TriMesh:
    """A long thin protrusion on a disk: the unit disk with a tube of `radius` standing
    `length` high at its centre, a fillet at its foot and a hemispherical tip.

    A surface of revolution about z, meshed in rings of `segments` vertices spaced along
    the profile as far apart as around it (square cells, a log-polar grid on the flat
    part), closed by a vertex at the tip. Its conformal factor falls off exponentially up
    the tube, the hard case of issue 23: the tip maps to a region of the disk about
    ``exp(-2 pi length / (2 pi radius))`` wide.

    Examples
    --------
    >>> m = finger(2.0, 0.25, segments=24)
    >>> bool(abs(m.vertices[:, 2].max() - 2.25) < 1e-9), m.n_faces == 2 * m.n_vertices - 24 - 2
    (True, True)
    """
    if not (length > 0 and 0 < radius < 0.45 and segments >= 6):
        raise ValueError(f"finger needs length > 0, 0 < radius < 0.45 and segments >= 6, got "
                         f"{length}, {radius}, {segments}")
    r = float(radius)
    # the profile (rho, z) from the rim inwards, finely sampled, then resampled so each
    # step along it is the spacing around it (2 pi rho / segments), at least a floor
    flat = np.linspace(1.0, 2 * r, 400)
    th = np.linspace(0.0, np.pi / 2, 200)
    fillet = np.column_stack([2 * r - r * np.sin(th), r - r * np.cos(th)])
    tube = np.column_stack([np.full(400, r), np.linspace(r, length, 400)])
    tip = np.column_stack([r * np.cos(th), length + r * np.sin(th)])
    prof = np.vstack([np.column_stack([flat, np.zeros_like(flat)]), fillet[1:], tube[1:],
                      tip[1:]])
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(prof, axis=0), axis=1))]
    floor = np.pi * r / segments
    step = np.maximum(2 * np.pi * prof[:, 0] / segments, floor)
    # rings where the accumulated steps land: d(ring)/ds = 1 / step(s)
    count = np.r_[0.0, np.cumsum(np.diff(arc) / step[:-1])]
    rings = int(np.floor(count[-1]))
    at = np.interp(np.arange(rings), count, arc)
    rho, z = np.interp(at, arc, prof[:, 0]), np.interp(at, arc, prof[:, 1])
    rho[0], z[0] = 1.0, 0.0
    j = np.arange(segments)
    ang = 2 * np.pi * (j[None, :] + 0.5 * (np.arange(rings)[:, None] % 2)) / segments
    V = np.column_stack([(rho[:, None] * np.cos(ang)).ravel(), (rho[:, None] * np.sin(ang)).ravel(),
                         np.repeat(z, segments)])
    V = np.vstack([V, [0.0, 0.0, length + r]])
    i = np.arange(rings - 1)[:, None] * segments
    a, b = i + j, i + (j + 1) % segments
    c, d = a + segments, b + segments
    odd = (np.arange(rings - 1) % 2 == 1)[:, None]   # the next ring is turned half a step
    t1 = np.where(odd[..., None], np.stack([a, b, c], -1), np.stack([a, b, d], -1))
    t2 = np.where(odd[..., None], np.stack([b, d, c], -1), np.stack([a, d, c], -1))
    last = (rings - 1) * segments
    cap = np.column_stack([last + j, last + (j + 1) % segments, np.full(segments, len(V) - 1)])
    F = np.vstack([t1.reshape(-1, 3), t2.reshape(-1, 3), cap])
    return TriMesh(V, F)


def finger_conformal_uv(vertices: FloatArray, length: float, radius: float) -> FloatArray:
    """(n, 2) the exact conformal map of `finger`'s surface onto the unit disk, at
    `vertices` (an oracle for the discrete maps).

    A surface of revolution with profile (rho(s), z(s)) from the rim maps conformally to
    the disk by ``w = exp(-sigma(s) + i theta)``, ``sigma(s) = int_0^s dt / rho(t)``: the
    flat part to ``-log rho``, the fillet by quadrature, the tube by ``(z - r) / r`` more, and
    the tip by ``log(sec phi + tan phi)``, infinite at the pole (mapped to 0). Deep in a long
    tube the image radius underflows: ``exp(-length / radius)``.
    """
    V = np.asarray(vertices, dtype=np.float64)
    r, L = float(radius), float(length)
    rho = np.hypot(V[:, 0], V[:, 1])
    z = V[:, 2]
    th = np.linspace(0.0, np.pi / 2, 20001)
    g = 1.0 / (2.0 - np.sin(th))
    fillet = np.r_[0.0, np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(th))]
    sigma = np.empty(len(V))
    flat = (z < 1e-12) & (rho >= 2 * r - 1e-12)
    sigma[flat] = -np.log(rho[flat])
    base = -np.log(2 * r)
    fil = ~flat & (z < r)
    sigma[fil] = base + np.interp(np.arcsin(np.clip((2 * r - rho[fil]) / r, 0, 1)), th, fillet)
    top = base + fillet[-1]
    tube = (z >= r) & (z <= L)
    sigma[tube] = top + (z[tube] - r) / r
    tip = z > L
    phi = np.arcsin(np.clip((z[tip] - L) / r, 0.0, 1.0))
    with np.errstate(divide="ignore"):
        sigma[tip] = top + (L - r) / r + np.log(1.0 / np.cos(phi) + np.tan(phi))
    R = np.exp(-sigma)
    ang = np.arctan2(V[:, 1], V[:, 0])
    return np.column_stack([R * np.cos(ang), R * np.sin(ang)])


def _segment_distances(P: FloatArray, seg: FloatArray) -> FloatArray:
    """(n, k) distances from points `P` (n, 2) to the segments `seg` (k, 2, 2)."""
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    den = np.maximum(np.einsum("kd,kd->k", ab, ab), 1e-300)
    t = np.clip(np.einsum("nkd,kd->nk", P[:, None, :] - a[None], ab) / den, 0.0, 1.0)
    q = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(P[:, None, :] - q, axis=2)


def capsules(segments: FloatArray, radii: FloatArray, *, spacing: float,
             inflate: float = 1.0) -> TriMesh:
    """A disk shaped as a union of capsules (segments thickened by their radii), inflated.

    The planar domain ``{p : min_k (d_k(p) - r_k) <= 0}``, ``d_k`` the distance to
    segment k, is sampled on its boundary every `spacing` and inside on a hexagonal
    lattice of that spacing, Delaunay-triangulated and trimmed to the triangles whose
    centroid lies inside. Each point is then lifted to ``inflate * max_k (r_k^2 -
    d_k^2) / (2 r_k)``: a parabolic cross-section whose slope is `inflate` at the rim.
    The union must be connected and simply connected (a tree of capsules).

    Parameters
    ----------
    segments : (k, 2, 2) float array
        Segment endpoints; a zero-length segment is a round disk.
    radii : (k,) float array
        Their radii, each at least 2 `spacing`.
    spacing : float
        Target edge length.
    inflate : float
        Slope of the lifted surface at the rim (0 keeps it planar).

    Raises
    ------
    ValueError
        When the result is not a single disk (for example capsules that enclose a hole).
    """
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    h = float(spacing)
    if r.shape != (len(seg),) or not (h > 0 and np.all(r >= 2 * h)):
        raise ValueError(f"capsules needs one radius per segment, each >= 2 spacing "
                         f"({2 * h:g}), got radii {r.tolist()}")
    # the boundary: each capsule's rim (two sides, two half circles) every `spacing`,
    # less what lies inside another capsule
    rims = []
    for k, ((a, b), rk) in enumerate(zip(seg, r, strict=True)):
        d = b - a
        length = float(np.hypot(*d))
        u = d / length if length > 0 else np.array([1.0, 0.0])
        nrm = np.array([-u[1], u[0]])
        m = max(int(np.ceil(np.pi * rk / h)), 3)
        th = np.pi * (np.arange(m) + 0.5) / m
        cap = np.cos(th)[:, None] * nrm + np.sin(th)[:, None] * u  # the half circle about b
        pts = [b + rk * cap, a - rk * cap]
        if length > 0:
            s = np.linspace(0.0, 1.0, max(int(np.ceil(length / h)), 1) + 1)[:, None]
            pts += [a + s * d + rk * nrm, a + s * d - rk * nrm]
        rim = np.vstack(pts)
        others = np.delete(np.arange(len(seg)), k)
        if others.size:
            gap = _segment_distances(rim, seg[others]) - r[others]
            rim = rim[gap.min(axis=1) > 0.4 * h]
        rims.append(rim)
    rim = np.vstack(rims)
    lo = np.min(seg.reshape(-1, 2), axis=0) - r.max()
    hi = np.max(seg.reshape(-1, 2), axis=0) + r.max()
    ys = np.arange(lo[1], hi[1] + h, h * np.sqrt(3) / 2)
    xs = np.arange(lo[0], hi[0] + h, h)
    X, Y = np.meshgrid(xs, ys)
    X = X + 0.5 * h * (np.arange(len(ys)) % 2)[:, None]
    lattice = np.column_stack([X.ravel(), Y.ravel()])
    phi = (_segment_distances(lattice, seg) - r).min(axis=1)
    P = np.vstack([rim, lattice[phi < -0.5 * h]])
    F = triangulate(P)
    cen = P[F].mean(axis=1)
    F = F[(_segment_distances(cen, seg) - r).min(axis=1) < 0]
    used = np.unique(F)
    remap = np.full(len(P), -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    P, F = P[used], remap[F]
    d = _segment_distances(P, seg)
    z = inflate * np.max((r ** 2 - d ** 2) / (2 * r), axis=1).clip(min=0.0)
    mesh = TriMesh(np.column_stack([P, z]), F)
    try:
        require_disk(mesh)
    except MeshError as exc:
        raise ValueError(f"the capsules do not make one disk: {exc}") from exc
    return mesh


def starfish(arms: int = 5, length: float = 2.0, radius: float = 0.15, *,
             spacing: float = 0.03, inflate: float = 1.0) -> TriMesh:
    """A starfish: a unit disk with `arms` capsules of `radius` reaching `length` beyond
    its rim, evenly around it (`capsules`). Each arm tip maps to a region of the disk
    about ``exp(-pi length / (2 radius))`` across under a conformal map.

    Examples
    --------
    >>> m = starfish(3, 0.5, 0.2, spacing=0.06)
    >>> m.euler_characteristic
    1
    """
    if arms < 1 or not length > 0:
        raise ValueError(f"starfish needs arms >= 1 and length > 0, got {arms}, {length}")
    ang = 2 * np.pi * np.arange(arms) / arms + np.pi / 2
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    seg = np.concatenate([np.zeros((1, 2, 2)),
                          np.stack([0.5 * u, (1.0 + length) * u], axis=1)])
    return capsules(seg, np.r_[1.0, np.full(arms, radius)], spacing=spacing, inflate=inflate)


def tree(depth: int = 3, *, length: float = 1.0, radius: float = 0.2, shrink: float = 0.75,
         spread: float = 0.6, spacing: float = 0.025, inflate: float = 1.0) -> TriMesh:
    """A branching tree: a trunk of `length` and `radius` that splits into two branches
    `depth` times, each generation `shrink` times as long and as thick, turned by
    ``+-spread`` radians (`capsules`). Its deepest tips are the most crowded part of a
    conformal map: each generation's branch adds its own exponential factor.

    Examples
    --------
    >>> tree(1, radius=0.2, spacing=0.06).euler_characteristic
    1
    """
    if depth < 0:
        raise ValueError(f"tree needs depth >= 0, got {depth}")
    segs, radii = [], []
    tips = [(np.zeros(2), np.pi / 2, float(length), float(radius))]
    for _ in range(depth + 1):
        nxt = []
        for p, a, ln, rr in tips:
            q = p + ln * np.array([np.cos(a), np.sin(a)])
            segs.append([p, q])
            radii.append(rr)
            nxt += [(q, a + s * spread, ln * shrink, rr * shrink) for s in (-1.0, 1.0)]
        tips = nxt
    return capsules(np.array(segs), np.array(radii), spacing=spacing, inflate=inflate)

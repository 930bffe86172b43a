"""bemap's own face set: a parametric face and one mouth shape per viseme class.

A face-like relief over the unit disk (forehead, brows, eye sockets, nose, cheeks,
lips, chin) is deformed by a few articulatory parameters: jaw opening, lip
rounding, lip spreading, lip closure and labiodental contact. Each viseme's
surface is meshed independently, with its own point set and vertex count, so the
broadcast runs the real pipeline (balanced maps, remeshing, registration,
morphing) rather than blending one mesh. Landmarks are the vertices nearest to
fixed facial feature points of the parameter domain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.mesh.core import TriMesh
from bemap.shapes import polar_disk_points, triangulate

__all__ = ["ARTICULATION", "FEATURES", "FaceShape", "builtin_face_set", "face_surface",
           "head_surface"]

#: (jaw, round, spread, press, labio) per viseme class, chosen from articulatory phonetics
ARTICULATION: dict[str, tuple[float, float, float, float, float]] = {
    "neutral": (0.0, 0.0, 0.0, 0.0, 0.0),
    "closed": (0.0, 0.0, 0.0, 1.0, 0.0),        # ㄅㄆㄇ: lips pressed together
    "labiodental": (0.1, 0.0, 0.0, 0.0, 1.0),   # ㄈ: lower lip to the upper teeth
    "rounded": (0.3, 1.0, 0.0, 0.0, 0.0),       # ㄨㄩㄛㄡ: rounded, protruded lips
    "spread": (0.15, 0.0, 1.0, 0.0, 0.0),       # ㄧ and the sibilants: spread lips
    "open": (1.0, 0.0, 0.0, 0.0, 0.0),          # ㄚㄞㄢㄤㄠ: jaw wide open
    "mid": (0.5, 0.0, 0.3, 0.0, 0.0),           # ㄜㄝㄟㄣㄥㄦ
    "alveolar": (0.3, 0.0, 0.2, 0.0, 0.0),      # ㄉㄊㄋㄌ
    "velar": (0.35, 0.2, 0.0, 0.0, 0.0),        # ㄍㄎㄏ and the retroflexes
}

#: facial feature points in the parameter disk: brows, eyes, nose, mouth, chin, cheeks
FEATURES = np.array([
    [-0.375, 0.38], [0.375, 0.38], [-0.375, 0.22], [0.375, 0.22],   # brows, eyes
    [0.0, 0.05], [0.0, -0.28], [-0.15, -0.32], [0.15, -0.32],       # nose bridge, tip, wings
    [-0.34, -0.52], [0.34, -0.52], [0.0, -0.46], [0.0, -0.585],     # mouth corners, lip centres
    [-0.17, -0.49], [0.17, -0.49], [-0.17, -0.56], [0.17, -0.56],   # upper / lower lip sides
    [0.0, -0.8], [-0.55, -0.2], [0.55, -0.2], [0.0, 0.6],           # chin, cheeks, forehead
])


@dataclass(frozen=True)
class FaceShape:
    """One face mesh with its landmark vertices (one per FEATURES row)."""

    viseme: str
    mesh: TriMesh
    landmarks: IndexArray


def _articulate(P: FloatArray, params: tuple[float, ...]) -> FloatArray:
    jaw, rnd, spread, press, labio = params
    x, y = P[:, 0] * 0.8, P[:, 1].copy()

    def g(cx: float, cy: float, sx: float, sy: float) -> FloatArray:
        return np.exp(-(((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2))

    z = (0.35 * (1 - x * x - 0.6 * y * y) + 0.55 * g(0.0, -0.05, 0.10, 0.28)
         + 0.25 * g(0.0, -0.28, 0.14, 0.08) - 0.18 * g(-0.30, 0.22, 0.14, 0.09)
         - 0.18 * g(0.30, 0.22, 0.14, 0.09) + 0.10 * g(-0.30, 0.38, 0.20, 0.05)
         + 0.10 * g(0.30, 0.38, 0.20, 0.05) + 0.08 * g(0.0, -0.8, 0.25, 0.10))
    v = y + 0.52                                   # height above the mouth line
    lips = np.exp(-(x / 0.24) ** 2 - (v / 0.1) ** 2)
    upper = lips * 0.5 * (1 + np.tanh(v / 0.03))
    lower = lips - upper
    z = z + 0.12 * (1 - 0.6 * press) * lips        # the lips themselves
    # jaw: the lower face drops and the lips part
    below = 0.5 * (1 - np.tanh(v / 0.04)) * np.exp(-(x / 0.42) ** 2) * (1 - P[:, 0] ** 2
                                                                        - P[:, 1] ** 2)
    y = y - 0.22 * jaw * below
    z = z - 0.14 * jaw * np.exp(-(x / 0.2) ** 2 - (v / 0.035) ** 2) - 0.03 * jaw * below
    # rounding narrows and protrudes the mouth; spreading widens it
    x = x * (1 - 0.35 * rnd * lips + 0.22 * spread * lips)
    z = z + 0.07 * rnd * lips - 0.02 * spread * lips
    # labiodental: lower lip tucked up and back under the upper teeth
    y = y + 0.03 * labio * lower
    z = z - 0.06 * labio * lower
    return np.column_stack([x, y, z])


def face_surface(viseme: str = "neutral", *, rings: int = 36, rng: int = 0) -> FaceShape:
    """The generated face with the mouth shape of `viseme`, meshed with its own points.

    Raises
    ------
    ValueError
        If `viseme` is not one of `ARTICULATION`.

    Examples
    --------
    >>> f = face_surface("open", rings=12)
    >>> f.mesh.euler_characteristic, f.landmarks.shape
    (1, (20,))
    """
    if viseme not in ARTICULATION:
        raise ValueError(f"unknown viseme {viseme!r}; choose one of {sorted(ARTICULATION)}")
    P = polar_disk_points(rings, jitter=0.3, rng=rng)
    F = triangulate(P)
    X = _articulate(P, ARTICULATION[viseme])
    return FaceShape(viseme, TriMesh(X, F), _distinct_nearest(P, FEATURES))


def _distinct_nearest(P: FloatArray, points: FloatArray) -> IndexArray:
    """A different nearest vertex for each feature point (greedy, closest pairs first)."""
    d = ((P[None, :, :] - points[:, None, :]) ** 2).sum(-1)
    order = np.argsort(d, axis=1)[:, :8]
    out = np.full(len(points), -1, dtype=np.int64)
    taken: set[int] = set()
    for p in np.argsort(d.min(axis=1)):  # loop over the 20 features
        v = next(int(c) for c in order[p] if int(c) not in taken)
        out[p] = v
        taken.add(v)
    return out


def builtin_face_set(*, rings: int = 36) -> dict[str, FaceShape]:
    """One independently meshed face per viseme class (vertex counts differ)."""
    return {name: face_surface(name, rings=rings + 2 * k, rng=100 + k)
            for k, name in enumerate(ARTICULATION)}


def _sphere(points: int, rng: int) -> tuple[FloatArray, IndexArray]:
    """A near-uniform triangulated unit sphere: jittered Fibonacci points, their convex hull."""
    from scipy.spatial import ConvexHull

    k = np.arange(points) + 0.5
    gen = np.random.default_rng(rng)
    phi = np.arccos(1 - 2 * k / points)
    theta = np.pi * (1 + 5 ** 0.5) * k + gen.uniform(-0.2, 0.2, points) / np.sqrt(points)
    S = np.column_stack([np.sin(phi) * np.cos(theta), np.cos(phi), np.sin(phi) * np.sin(theta)])
    F = ConvexHull(S).simplices.astype(np.int64)
    out = (np.cross(S[F[:, 1]] - S[F[:, 0]], S[F[:, 2]] - S[F[:, 0]]) * S[F[:, 0]]).sum(1) < 0
    F[out] = F[out][:, [0, 2, 1]]
    return S, F


def _head_shape(S: FloatArray) -> FloatArray:
    """Sphere points to the head: an ovoid with the face's features raised on its front."""
    x, y, z = S[:, 0], S[:, 1], S[:, 2]
    P = np.column_stack([x, y]) / 0.85
    front = np.clip(z, 0.0, 1.0) ** 2 * np.clip(1 - (P ** 2).sum(1), 0.0, 1.0)
    base = 0.35 * (1 - (0.8 * P[:, 0]) ** 2 - 0.6 * P[:, 1] ** 2)
    bumps = _articulate(P, ARTICULATION["neutral"])[:, 2] - base
    X = np.column_stack([0.82 * x, 1.05 * y, 0.95 * z + 0.18 * np.maximum(z, 0) ** 3])
    X[:, 2] += 0.45 * bumps * front
    return X



def head_surface(*, points: int = 6000, rng: int = 0, neck: bool = True) -> FaceShape:
    """bemap's own head model: an ovoid head, open at the neck, with a face on its front.

    With ``neck=False`` the head is closed (a sphere-like surface, as the scanned
    heads of ``shared/meshes/closed``).

    Its landmarks are the vertices nearest to the face's `FEATURES`, so they pair
    one to one with the landmarks of `face_surface` (the built-in fusion pair).

    Examples
    --------
    >>> h = head_surface(points=1500)
    >>> h.mesh.euler_characteristic, h.landmarks.shape
    (1, (20,))
    """
    from bemap.mesh.repair import remove_unreferenced

    S, F = _sphere(points, rng)
    keep = S[F].mean(axis=1)[:, 1] > (-0.88 if neck else -2.0)   # the neck opening
    mesh = remove_unreferenced(TriMesh(_head_shape(S), F[keep])).mesh
    Sk = S[np.unique(F[keep])]
    P = FEATURES * 0.85
    on_sphere = np.column_stack([P, np.sqrt(1 - (P ** 2).sum(1))])
    return FaceShape("head", mesh, _distinct_nearest(Sk, on_sphere))

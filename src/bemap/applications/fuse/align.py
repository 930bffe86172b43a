"""Step 1 of the fusion: the similarity that carries the face's landmarks onto the head's."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.applications.landmarks import landmark_vertices
from bemap.errors import LandmarkError

__all__ = ["Similarity", "pair_landmarks", "similarity_transform"]


@dataclass(frozen=True)
class Similarity:
    """x -> scale * R x + t.

    Attributes
    ----------
    scale : float
    rotation : (3, 3) float array
        A proper rotation (determinant +1).
    translation : (3,) float array
    """

    scale: float
    rotation: FloatArray
    translation: FloatArray

    def apply(self, points: FloatArray) -> FloatArray:
        """(k, 3) points carried by the transform."""
        return self.scale * np.asarray(points, dtype=np.float64) @ self.rotation.T \
            + self.translation


def similarity_transform(source: FloatArray, target: FloatArray, *,
                         scaling: bool = True) -> Similarity:
    """The similarity that best carries `source` points onto `target` (least squares).

    Parameters
    ----------
    source, target : (k, 3) float arrays
        Corresponding points, k >= 3, not all on one line.
    scaling : bool, optional
        Fit the scale too (default) or keep it at 1 (a rigid motion).

    Returns
    -------
    Similarity

    Raises
    ------
    LandmarkError
        Fewer than 3 pairs, different counts, non-finite points, or points on a line.

    References
    ----------
    S. Umeyama, Least-squares estimation of transformation parameters between two
    point patterns, IEEE TPAMI 13(4), 1991.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.normal(size=(6, 3))
    >>> c, s = np.cos(0.3), np.sin(0.3)
    >>> R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    >>> T = similarity_transform(X, 2.0 * X @ R.T + [1, 2, 3])
    >>> round(T.scale, 12), bool(np.allclose(T.rotation, R))
    (2.0, True)
    """
    A = np.asarray(source, dtype=np.float64)
    B = np.asarray(target, dtype=np.float64)
    if A.ndim != 2 or A.shape[1] != 3 or A.shape != B.shape:
        raise LandmarkError(f"expected two (k, 3) point sets of one size, got {A.shape} and "
                            f"{B.shape}")
    if len(A) < 3:
        raise LandmarkError(f"expected at least 3 landmark pairs for an alignment, got {len(A)}")
    if not (np.isfinite(A).all() and np.isfinite(B).all()):
        raise LandmarkError("landmark positions contain NaN or infinity")
    ma, mb = A.mean(0), B.mean(0)
    A0, B0 = A - ma, B - mb
    sv = np.linalg.svd(A0, compute_uv=False)
    if sv[1] <= 1e-12 * max(sv[0], 1e-300):
        raise LandmarkError("the source landmarks lie on one line (or one point); an alignment "
                            "needs at least 3 points not on a line")
    U, S, Vt = np.linalg.svd(B0.T @ A0)
    D = np.ones(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2] = -1.0
    R = (U * D) @ Vt
    s = float((S * D).sum() / (A0 ** 2).sum()) if scaling else 1.0
    return Similarity(s, R, mb - s * ma @ R.T)


def _check_indices(idx: Any, vertices: FloatArray, what: str, *, min_count: int = 3
                   ) -> IndexArray:
    """Validated, distinct vertex indices (by default at least three: a similarity
    needs them)."""
    if isinstance(idx, np.ndarray):
        idx = idx.tolist()
    return landmark_vertices(idx, vertices, what, unique=True, min_count=min_count)


def pair_landmarks(head: IndexArray, face: IndexArray) -> tuple[IndexArray, IndexArray, str]:
    """Pair two ordered landmark lists; 68 (ibug / Multi-PIE) with 51 drops the 17 jaw points.

    Raises
    ------
    LandmarkError
        If the counts differ otherwise.
    """
    if head.size == face.size:
        return head, face, "paired in order"
    if {head.size, face.size} == {68, 51}:
        note = "68-point layout paired with 51 by dropping the 17 jaw points"
        return (head[17:], face, note) if head.size == 68 else (head, face[17:], note)
    raise LandmarkError(f"the head has {head.size} landmarks and the face {face.size}; give the "
                        "same number in the same order (or the 68-point ibug layout against its "
                        "51 inner points)")

"""The exception hierarchy of bemap (see STYLE.md 2.6).

Every error raised on bad input is a :class:`BemapError`; mesh errors are also
``ValueError`` and solver errors also ``RuntimeError``, so generic handlers work.
Offending elements are attached as attributes so callers can highlight them.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "BatchError",
    "BemapError",
    "CutSurfaceWarning",
    "DegenerateMeshError",
    "FoldoverWarning",
    "InvalidMeshArrayError",
    "LandmarkError",
    "MeshError",
    "MeshIOError",
    "MethodOptionError",
    "MissingExtraError",
    "MultipleBoundariesError",
    "NonManifoldError",
    "NotADiskError",
    "NotWellConditionedError",
    "NotWellConditionedWarning",
    "OrientationError",
    "ResourceLimitError",
    "SolverError",
    "TopologyError",
    "UnreferencedVerticesError",
    "require_extra",
]


def _as_index_array(values: object) -> np.ndarray:
    if values is None:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(values, dtype=np.int64)


class BemapError(Exception):
    """Base class for every exception raised by bemap."""


class MeshError(BemapError, ValueError):
    """The input mesh violates a precondition of the called function."""


class InvalidMeshArrayError(MeshError):
    """Wrong shape or dtype, non-finite coordinates, bad or repeated indices."""

    def __init__(self, message: str, *, vertices: object = None, faces: object = None):
        super().__init__(message)
        self.vertices = _as_index_array(vertices)
        self.faces = _as_index_array(faces)


class UnreferencedVerticesError(MeshError):
    """Some vertices belong to no face."""

    def __init__(self, message: str, *, vertices: object):
        super().__init__(message)
        self.vertices = _as_index_array(vertices)


class NonManifoldError(MeshError):
    """An edge has more than two faces, or a vertex has several face fans."""

    def __init__(self, message: str, *, edges: object = None, vertices: object = None):
        super().__init__(message)
        self.edges = np.zeros((0, 2), dtype=np.int64) if edges is None else np.asarray(edges)
        self.vertices = _as_index_array(vertices)


class OrientationError(MeshError):
    """Neighbouring faces are oriented inconsistently (or the surface is not orientable)."""

    def __init__(self, message: str, *, edges: object = None):
        super().__init__(message)
        self.edges = np.zeros((0, 2), dtype=np.int64) if edges is None else np.asarray(edges)


class DegenerateMeshError(MeshError):
    """Some faces have (near) zero area."""

    def __init__(self, message: str, *, faces: object):
        super().__init__(message)
        self.faces = _as_index_array(faces)


class TopologyError(MeshError):
    """A valid mesh with the wrong topology for the method."""


class NotADiskError(TopologyError):
    """Closed, with handles, or in several components."""

    def __init__(self, message: str, *, components: object = None):
        super().__init__(message)
        self.components = components


class MultipleBoundariesError(NotADiskError):
    """More than one boundary loop."""

    def __init__(self, message: str, *, loops: list[np.ndarray]):
        super().__init__(message)
        self.loops = loops


class NotWellConditionedError(TopologyError):
    """The mesh violates the paper's Definition 3.1 (well-conditioned mesh)."""

    def __init__(self, message: str, *, vertices: object = None):
        super().__init__(message)
        self.vertices = _as_index_array(vertices)


class LandmarkError(BemapError, ValueError):
    """Landmarks that are malformed, out of range, duplicated or would force a fold."""

    def __init__(self, message: str, *, indices: object = None):
        super().__init__(message)
        self.indices = _as_index_array(indices)


class SolverError(BemapError, RuntimeError):
    """A linear or nonlinear solve failed (singular system, NaN, no convergence)."""


class MeshIOError(BemapError, OSError):
    """Unknown format, unreadable or malformed file, or a failed write."""


class MethodOptionError(BemapError, TypeError):
    """An option that the chosen disk-map method does not take."""


class MissingExtraError(BemapError, ImportError):
    """A feature needs an optional dependency that is not installed (``pip install bemap[...]``)."""


def require_extra(module: str, extra: str, feature: str) -> None:
    """Import `module` or raise `MissingExtraError` naming the extra that installs it.

    Examples
    --------
    >>> require_extra("numpy", "core", "arrays")
    >>> try:
    ...     require_extra("no_such_module_xyz", "fuse", "fusion")
    ... except MissingExtraError as exc:
    ...     print(str(exc).split("; ")[1])
    install it with: pip install 'bemap[fuse]'
    """
    import importlib

    try:
        importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(f"{feature} needs {module}, which is not installed; install it "
                                f"with: pip install 'bemap[{extra}]'") from None


class ResourceLimitError(BemapError, ValueError):
    """A request over one of bemap's documented size limits (frames, vertices, memory)."""


class BatchError(BemapError, RuntimeError):
    """A batch cannot run: its scheduler cannot be reached, or its options are invalid."""


class FoldoverWarning(UserWarning):
    """A result is valid but has folded (flipped) faces."""


class NotWellConditionedWarning(UserWarning):
    """The mesh has ears or other features outside the paper's Definition 3.1."""


class CutSurfaceWarning(UserWarning):
    """The mesh is a disk only because it is cut along coincident edges (an exporter's UV
    seams): the map opens it there; `bemap.weld` stitches it first."""


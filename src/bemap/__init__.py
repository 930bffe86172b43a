"""bemap: balanced energy minimization disk maps of triangle meshes.

A bijective map from a simply connected open surface to the unit disk whose
angle distortion is close to a conformal map's and whose area distortion is far
lower, with the balancing coefficient beta* found automatically.

Examples
--------
>>> import bemap
>>> mesh = bemap.shapes.bumpy_cap(rings=6)
>>> result = bemap.balanced_disk_map(mesh)
>>> result.uv.shape == (mesh.n_vertices, 2)
True
"""

from typing import TYPE_CHECKING

from bemap._version import __version__

if TYPE_CHECKING:  # what the names below are, for type checkers and the layer test
    from bemap import examples, shapes
    from bemap.errors import (
        BemapError,
        CutSurfaceWarning,
        DegenerateMeshError,
        FoldoverWarning,
        InvalidMeshArrayError,
        MeshError,
        MeshIOError,
        MultipleBoundariesError,
        NonManifoldError,
        NotADiskError,
        NotWellConditionedError,
        NotWellConditionedWarning,
        OrientationError,
        SolverError,
        TopologyError,
        UnreferencedVerticesError,
    )
    from bemap.io import read_mesh, read_uv, write_map, write_mesh
    from bemap.mesh import (
        FilledMesh,
        TriMesh,
        boundary_loops,
        cut_seam,
        fill_holes,
        is_disk,
        keep_component,
        keep_largest,
        puncture,
        remove_ears,
        remove_unreferenced,
        require_disk,
        require_manifold,
        split_nonmanifold,
        weld,
    )
    from bemap.metrics import (
        angle_distortion,
        area_ratios,
        distortion_summary,
        folded_faces,
        triangle_quality,
    )
    from bemap.operators import cotangent_laplacian
    from bemap.parameterization import (
        METHODS,
        BetaAtBoundWarning,
        DiskMap,
        balanced_disk_map,
        conformal_disk_map,
        equiareal_disk_map,
        parameterize_disk,
    )

#: public name -> the module it lives in, imported on first use (PEP 562), so that
#: ``import bemap`` and the command line's ``--help`` do not pay for SciPy and the maps
_WHERE = {
    "examples": "bemap.examples",
    "shapes": "bemap.shapes",
    "BemapError": "bemap.errors",
    "CutSurfaceWarning": "bemap.errors",
    "DegenerateMeshError": "bemap.errors",
    "FoldoverWarning": "bemap.errors",
    "InvalidMeshArrayError": "bemap.errors",
    "MeshError": "bemap.errors",
    "MeshIOError": "bemap.errors",
    "MultipleBoundariesError": "bemap.errors",
    "NonManifoldError": "bemap.errors",
    "NotADiskError": "bemap.errors",
    "NotWellConditionedError": "bemap.errors",
    "NotWellConditionedWarning": "bemap.errors",
    "OrientationError": "bemap.errors",
    "SolverError": "bemap.errors",
    "TopologyError": "bemap.errors",
    "UnreferencedVerticesError": "bemap.errors",
    "read_mesh": "bemap.io",
    "read_uv": "bemap.io",
    "write_map": "bemap.io",
    "write_mesh": "bemap.io",
    "FilledMesh": "bemap.mesh",
    "TriMesh": "bemap.mesh",
    "boundary_loops": "bemap.mesh",
    "cut_seam": "bemap.mesh",
    "fill_holes": "bemap.mesh",
    "is_disk": "bemap.mesh",
    "keep_component": "bemap.mesh",
    "keep_largest": "bemap.mesh",
    "puncture": "bemap.mesh",
    "remove_ears": "bemap.mesh",
    "remove_unreferenced": "bemap.mesh",
    "require_disk": "bemap.mesh",
    "require_manifold": "bemap.mesh",
    "split_nonmanifold": "bemap.mesh",
    "weld": "bemap.mesh",
    "angle_distortion": "bemap.metrics",
    "area_ratios": "bemap.metrics",
    "distortion_summary": "bemap.metrics",
    "folded_faces": "bemap.metrics",
    "triangle_quality": "bemap.metrics",
    "cotangent_laplacian": "bemap.operators",
    "METHODS": "bemap.parameterization",
    "BetaAtBoundWarning": "bemap.parameterization",
    "DiskMap": "bemap.parameterization",
    "balanced_disk_map": "bemap.parameterization",
    "conformal_disk_map": "bemap.parameterization",
    "equiareal_disk_map": "bemap.parameterization",
    "parameterize_disk": "bemap.parameterization",
}


def __getattr__(name: str) -> object:
    if name not in _WHERE:
        raise AttributeError(f"module 'bemap' has no attribute {name!r}")
    import importlib

    module = importlib.import_module(_WHERE[name])
    value = module if _WHERE[name] == f"bemap.{name}" else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "METHODS",
    "BemapError",
    "BetaAtBoundWarning",
    "CutSurfaceWarning",
    "DegenerateMeshError",
    "DiskMap",
    "FilledMesh",
    "FoldoverWarning",
    "InvalidMeshArrayError",
    "MeshError",
    "MeshIOError",
    "MultipleBoundariesError",
    "NonManifoldError",
    "NotADiskError",
    "NotWellConditionedError",
    "NotWellConditionedWarning",
    "OrientationError",
    "SolverError",
    "TopologyError",
    "TriMesh",
    "UnreferencedVerticesError",
    "__version__",
    "angle_distortion",
    "area_ratios",
    "balanced_disk_map",
    "boundary_loops",
    "conformal_disk_map",
    "cotangent_laplacian",
    "cut_seam",
    "distortion_summary",
    "equiareal_disk_map",
    "examples",
    "fill_holes",
    "folded_faces",
    "is_disk",
    "keep_component",
    "keep_largest",
    "parameterize_disk",
    "puncture",
    "read_mesh",
    "read_uv",
    "remove_ears",
    "remove_unreferenced",
    "require_disk",
    "require_manifold",
    "shapes",
    "split_nonmanifold",
    "triangle_quality",
    "weld",
    "write_map",
    "write_mesh",
]

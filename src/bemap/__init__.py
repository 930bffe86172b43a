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

from bemap import examples, shapes
from bemap._version import __version__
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

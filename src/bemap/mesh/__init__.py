"""Mesh data, topology, checks and explicit repairs."""

from bemap.mesh.checks import (
    WellConditioning,
    find_degenerate_faces,
    is_disk,
    require_disk,
    require_manifold,
    require_well_conditioned,
    well_conditioning,
)
from bemap.mesh.core import TriMesh
from bemap.mesh.fill import FilledMesh, fill_holes, loop_lengths
from bemap.mesh.repair import (
    Repaired,
    cut_seam,
    default_puncture_vertex,
    puncture,
    remove_ears,
    remove_unreferenced,
)
from bemap.mesh.topology import (
    boundary_loops,
    connected_components,
    vertex_adjacency,
    vertex_fan_counts,
)
from bemap.mesh.weld import (
    WELD_TOLERANCE,
    Welded,
    keep_component,
    keep_largest,
    split_nonmanifold,
    weld,
)

__all__ = [
    "WELD_TOLERANCE",
    "FilledMesh",
    "Repaired",
    "TriMesh",
    "Welded",
    "WellConditioning",
    "boundary_loops",
    "connected_components",
    "cut_seam",
    "default_puncture_vertex",
    "fill_holes",
    "find_degenerate_faces",
    "is_disk",
    "keep_component",
    "keep_largest",
    "loop_lengths",
    "puncture",
    "remove_ears",
    "remove_unreferenced",
    "require_disk",
    "require_manifold",
    "require_well_conditioned",
    "split_nonmanifold",
    "vertex_adjacency",
    "vertex_fan_counts",
    "weld",
    "well_conditioning",
]

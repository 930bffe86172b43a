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
from bemap.mesh.repair import Repaired, remove_ears, remove_unreferenced
from bemap.mesh.topology import (
    boundary_loops,
    connected_components,
    vertex_adjacency,
    vertex_fan_counts,
)

__all__ = [
    "Repaired",
    "TriMesh",
    "WellConditioning",
    "boundary_loops",
    "connected_components",
    "find_degenerate_faces",
    "is_disk",
    "remove_ears",
    "remove_unreferenced",
    "require_disk",
    "require_manifold",
    "require_well_conditioned",
    "vertex_adjacency",
    "vertex_fan_counts",
    "well_conditioning",
]

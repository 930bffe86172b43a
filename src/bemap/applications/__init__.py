"""Applications on the disk map (Section 5): remeshing (5.1), landmark registration (5.2)."""

from bemap.applications.register import (
    DEFAULT_SCHEDULE,
    Landmarks,
    Registration,
    boundary_landmark_map,
    read_landmarks,
    register_landmarks,
    surface_points,
)
from bemap.applications.remesh import Remesh, disk_lattice, locate_points, remesh, remesh_quality

__all__ = [
    "DEFAULT_SCHEDULE",
    "Landmarks",
    "Registration",
    "Remesh",
    "boundary_landmark_map",
    "disk_lattice",
    "locate_points",
    "read_landmarks",
    "register_landmarks",
    "remesh",
    "remesh_quality",
    "surface_points",
]

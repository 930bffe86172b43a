"""Applications on the disk map (Section 5): remeshing, registration and morphing."""

from bemap.applications.morph import Morph, build_morph, interpolate_frames, write_frames
from bemap.applications.palette import MATERIALS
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
    "MATERIALS",
    "Landmarks",
    "Morph",
    "Registration",
    "Remesh",
    "boundary_landmark_map",
    "build_morph",
    "disk_lattice",
    "interpolate_frames",
    "locate_points",
    "read_landmarks",
    "register_landmarks",
    "remesh",
    "remesh_quality",
    "surface_points",
    "write_frames",
]

"""Applications on the disk map (Section 5): remeshing (5.1)."""

from bemap.applications.remesh import Remesh, disk_lattice, locate_points, remesh, remesh_quality

__all__ = ["Remesh", "disk_lattice", "locate_points", "remesh", "remesh_quality"]

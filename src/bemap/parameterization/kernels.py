"""The building blocks the disk maps are made of, public for new methods and applications.

A method registered with `register_method`, or an application that solves on a disk
map (registration, remeshing), composes these: the factor-once block systems of a
disk mesh, the complex <-> (n, 2) conversions of a map, the initial map of (2.4)-(2.6)
and the bounded scalar search that finds beta*. They trust their input: validate the
mesh first (`bemap.mesh.require_disk`), as the maps do.

Examples
--------
>>> from bemap.mesh import require_disk
>>> from bemap.shapes import bumpy_cap
>>> mesh = bumpy_cap(4)
>>> system = DiskSystem(mesh, require_disk(mesh))
>>> uv = initial_disk_map(mesh, system)
>>> uv.shape == (mesh.n_vertices, 2) and bool((to_uv(to_complex(uv)) == uv).all())
True
"""

from __future__ import annotations

from bemap.parameterization._engine import initial_disk_map
from bemap.parameterization._system import DiskSystem, to_complex, to_uv
from bemap.parameterization.search import maximise_scalar

__all__ = ["DiskSystem", "initial_disk_map", "maximise_scalar", "to_complex", "to_uv"]

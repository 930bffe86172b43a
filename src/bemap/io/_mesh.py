"""Meshes and maps in and out, by suffix: the formats and what each can carry."""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bemap._typing import FloatArray
from bemap.errors import BemapError, MeshIOError
from bemap.io._atomic import atomic_path
from bemap.io._obj import _fan, _read_obj, _read_obj_uv, _warn_triangulated, _write_obj
from bemap.io._ply import PLY_UV_NAMES, _write_ply, check_header, require_float32
from bemap.io._uvspace import (
    UV_SPACES,
    _csv_header_rows,
    _file_uv_space,
    from_texture_space,
    to_texture_space,
)
from bemap.mesh.core import TriMesh

MESH_SUFFIXES = (".obj", ".ply", ".off", ".stl")
UV_SUFFIXES = (".npy", ".csv")
#: the mesh formats that carry a map (per-vertex texture coordinates)
MAP_MESH_SUFFIXES = (".obj", ".ply")

__all__ = ["MAP_MESH_SUFFIXES", "MESH_SUFFIXES", "UV_SUFFIXES", "read_mesh", "read_uv", "write_map",
           "write_mesh"]


def read_mesh(path: str | os.PathLike[str], *, polygons: str = "triangulate") -> TriMesh:
    """Read a triangle mesh (OBJ, PLY, OFF, STL) into a validated `TriMesh`.

    Parameters
    ----------
    path : str or path-like
    polygons : {"triangulate", "refuse"}, optional
        What to do with faces of more than three corners (Blender's quads, n-gons)
        in OBJ and PLY files: split each into a fan of triangles from its first
        corner, in file order, with a `TriangulatedWarning` that counts them
        (default), or refuse the file.

    Returns
    -------
    TriMesh
        Vertices in file order; faces in file order, a polygon's triangles in its
        place.

    Raises
    ------
    MeshIOError
        Missing or unreadable file, unknown suffix, no triangles, faces of fewer
        than three corners, or polygons with ``polygons="refuse"`` (OFF polygons
        are always refused).
    InvalidMeshArrayError
        NaN coordinates, bad indices (from `TriMesh`).
    """
    if polygons not in ("triangulate", "refuse"):
        raise ValueError(f"polygons must be 'triangulate' or 'refuse', got {polygons!r}")
    p = Path(path)
    suffix = p.suffix.lower()
    if p.is_dir():
        raise MeshIOError(f"cannot read {p}: it is a folder, not a mesh file")
    if suffix not in MESH_SUFFIXES:
        raise MeshIOError(f"cannot read {p.name}: unknown mesh suffix {p.suffix!r}; use one of "
                          f"{', '.join(MESH_SUFFIXES)}")
    if not p.is_file():
        if p.exists():
            raise MeshIOError(f"cannot read {p}: not a regular file (a FIFO or device?); "
                              "name a mesh file")
        raise MeshIOError(f"cannot read {p}: no such file")
    if not os.access(p, os.R_OK):
        raise MeshIOError(f"cannot read {p}: permission denied")
    try:
        if suffix == ".obj":
            return _read_obj(p, polygons=polygons)
        check_header(p)
    except BemapError:
        raise
    except OSError as exc:  # unreadable after all (a race, an I/O error)
        raise MeshIOError(f"cannot read {p}: {exc.strerror or exc}") from None
    import importlib

    reader = importlib.import_module(f"meshio.{suffix[1:]}").read  # raises, never exits
    try:
        with contextlib.redirect_stdout(None), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = reader(str(p))
    except BemapError:
        raise
    except Exception as exc:  # meshio raises many types on malformed files
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MeshIOError(f"cannot read {p.name}: malformed {suffix[1:].upper()} file ({msg})"
                          ) from None
    blocks = [c for c in m.cells if len(c.data)]
    polygonal = {"quad", "polygon"} | {f"polygon{k}" for k in range(5, 64)}
    other = sorted({c.type for c in blocks if c.type != "triangle"})
    if other and (polygons == "refuse" or not set(other) <= polygonal):
        raise MeshIOError(f"cannot read {p.name}: expected triangles only, found {other} cells; "
                          "triangulate the mesh first")
    if not blocks:
        raise MeshIOError(f"cannot read {p.name}: the file holds no triangles")
    parts = []
    for c in blocks:
        data = np.asarray(c.data, dtype=np.int64)
        if data.ndim != 2 or data.shape[1] < 3:
            raise MeshIOError(f"cannot read {p.name}: malformed {suffix[1:].upper()} file (faces "
                              f"of fewer than three corners in its {c.type} cells)")
        parts.append(data if c.type == "triangle" else _fan(data))
    faces = np.concatenate(parts)
    if other:
        _warn_triangulated(p, sum(len(c.data) for c in blocks if c.type != "triangle"),
                           len(faces), stacklevel=3)
    points = np.asarray(m.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise MeshIOError(f"cannot read {p.name}: expected 3D points, got shape {points.shape}")
    return TriMesh(points, faces)




def _write_meshio(path: Path, V: FloatArray, F: np.ndarray, fmt: str) -> None:
    import meshio

    mesh = meshio.Mesh(V, [("triangle", F.astype(np.int32))])
    with contextlib.redirect_stdout(None):
        meshio.write(str(path), mesh, file_format=fmt)




_WRITERS: dict[str, Callable[..., None]] = {
    ".obj": _write_obj,
    ".ply": _write_ply,
    ".off": lambda p, V, F, uv, uv_space=None, double=True: _write_meshio(p, V, F, "off"),
    ".stl": lambda p, V, F, uv, uv_space=None, double=True: _write_meshio(p, V, F, "stl"),
}




def write_mesh(path: str | os.PathLike[str], mesh: TriMesh, *,
               uv: FloatArray | None = None, uv_space: str | None = None,
               double: bool = False) -> None:
    """Write `mesh` atomically; OBJ gets per-vertex ``vt`` and PLY ``s, t`` properties.

    Parameters
    ----------
    path : str or path
        ``.obj``, ``.ply`` (binary), ``.off`` or ``.stl``.
    mesh : TriMesh
    uv : (n, 2) float array, optional
        Per-vertex texture coordinates, written as given.
    uv_space : {"texture", "disk"}, optional
        Recorded in the file's header comment (``bemap uv-space ...``) so that
        `read_uv` knows what the UVs are.
    double : bool, optional
        PLY only: float64 positions and UVs (default float32, what WebGL viewers
        take). OBJ is always written with 17 significant digits.

    Raises
    ------
    MeshIOError
        Unknown suffix, unwritable folder, a `uv` for a format that cannot carry it
        (``.off``, ``.stl``), or float32 PLY positions out of float32's range.
    ValueError
        A `uv` that is not one row per vertex, or an unknown `uv_space`.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in _WRITERS:
        raise MeshIOError(f"cannot write {p.name}: unknown mesh suffix {p.suffix!r}; use one "
                          f"of {', '.join(_WRITERS)}")
    if uv_space is not None and uv_space not in UV_SPACES:
        raise ValueError(f"uv_space must be one of {UV_SPACES}, got {uv_space!r}")
    U = None if uv is None else np.asarray(uv, dtype=np.float64)
    if U is not None and suffix not in MAP_MESH_SUFFIXES:
        raise MeshIOError(f"cannot write a map to {p.name}: the {suffix} format has no texture "
                          f"coordinates, so the map would be lost; use "
                          f"{' or '.join(MAP_MESH_SUFFIXES)} (mesh and map), or .npy / .csv "
                          "(the map alone)")
    if U is not None and U.shape != (mesh.n_vertices, 2):
        raise ValueError(f"uv must be an ({mesh.n_vertices}, 2) array (one row per vertex), "
                         f"got shape {U.shape}")
    if suffix == ".ply" and not double:
        require_float32(mesh.vertices, p)
    with atomic_path(p) as tmp:
        _WRITERS[suffix](tmp, mesh.vertices, mesh.faces, U, uv_space=uv_space, double=double)


def write_map(path: str | os.PathLike[str], mesh: TriMesh, uv: FloatArray, *,
              flat: bool = False, uv_space: str | None = None, double: bool = False) -> None:
    """Write a disk map: a mesh with UVs (``.obj``, ``.ply``) or the bare map (``.npy``, ``.csv``).

    Parameters
    ----------
    path : str or path
        The suffix picks the format.
    mesh : TriMesh
    uv : (n, 2) float array
        The disk map (unit-disk coordinates, as `DiskMap.uv`).
    flat : bool, optional
        The mesh file holds the flattened disk itself (z = 0) as its geometry.
    uv_space : {"texture", "disk"}, optional
        Where the written UVs live. Default: ``"texture"`` for ``.obj`` / ``.ply``
        (``(x + 1) / 2``: a texture applied to the file lands once on [0, 1]^2),
        ``"disk"`` for ``.npy`` / ``.csv`` (the map itself). `read_uv` reads
        either back as the disk map.
    double : bool, optional
        PLY only: float64 instead of float32.

    Raises
    ------
    MeshIOError
        Unknown suffix, unwritable folder, or a mesh format that cannot carry the
        map (``.off``, ``.stl``: the map would be silently lost).
    ValueError
        Unknown `uv_space`.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    U = np.asarray(uv, dtype=np.float64)
    space = uv_space or ("disk" if suffix in UV_SUFFIXES else "texture")
    if space not in UV_SPACES:
        raise ValueError(f"uv_space must be one of {UV_SPACES}, got {uv_space!r}")
    W = to_texture_space(U) if space == "texture" else U
    if suffix == ".npy":
        with atomic_path(p) as tmp, open(tmp, "wb") as fh:
            # a file object: np.save would append ".npy" to a name ending in ".NPY"
            np.save(fh, W, allow_pickle=False)
    elif suffix == ".csv":
        with atomic_path(p) as tmp:
            np.savetxt(tmp, W, delimiter=",", fmt="%.17g",
                       header="s,t" if space == "texture" else "u,v", comments="")
    elif flat:  # the geometry is the map: a format without UVs still carries it
        write_mesh(p, TriMesh(np.column_stack([U, np.zeros(len(U))]), mesh.faces),
                   uv=W if suffix in MAP_MESH_SUFFIXES else None,
                   uv_space=space if suffix in MAP_MESH_SUFFIXES else None, double=double)
    else:
        write_mesh(p, mesh, uv=W, uv_space=space, double=double)




def read_uv(path: str | os.PathLike[str], *, n_vertices: int | None = None,
            uv_space: str = "auto") -> FloatArray:
    """Read a map back as disk coordinates: ``.npy`` / ``.csv``, or an OBJ's ``vt`` / a PLY's UVs.

    A PLY's UVs are its ``s, t``, ``u, v`` or ``texture_u, texture_v`` properties.

    Parameters
    ----------
    path : str or path
    n_vertices : int, optional
        The row count the map must have.
    uv_space : {"auto", "texture", "disk"}, optional
        Where the file's UVs live. ``"auto"``: what a bemap-written file records;
        otherwise texture space when every coordinate lies in [0, 1] (a disk map in
        disk coordinates always has negative ones), else disk space.

    Returns
    -------
    (n, 2) float array
        The map in unit-disk coordinates.

    Raises
    ------
    MeshIOError
        Missing file, unknown suffix, or no UVs inside, or wrong row count.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if uv_space not in ("auto", *UV_SPACES):
        raise ValueError(f"uv_space must be 'auto' or one of {UV_SPACES}, got {uv_space!r}")
    if not p.is_file():
        raise MeshIOError(f"cannot read {p}: no such file")
    try:
        if suffix == ".npy":
            U = np.load(p, allow_pickle=False)
        elif suffix == ".csv":
            U = np.loadtxt(p, delimiter=",", comments="#", skiprows=_csv_header_rows(p), ndmin=2)
        elif suffix == ".obj":
            U = _read_obj_uv(p)
        elif suffix == ".ply":
            import meshio

            check_header(p)  # a header that lies is refused before meshio allocates
            with contextlib.redirect_stdout(None), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = meshio.read(str(p))
            names = [pair for pair in PLY_UV_NAMES if all(n in m.point_data for n in pair)]
            if not names:
                raise MeshIOError(f"cannot read a map from {p.name}: it has no UVs (PLY s,t "
                                  "/ u,v / texture_u,texture_v)")
            U = np.column_stack([m.point_data[n] for n in names[0]])
        else:
            raise MeshIOError(f"cannot read a map from {p.name}: use .npy, .csv, .obj or .ply")
    except MeshIOError:
        raise
    except Exception as exc:
        first = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise MeshIOError(f"cannot read a map from {p.name}: {first}") from None
    U = np.asarray(U)
    if U.dtype.kind not in "fiu":
        raise MeshIOError(f"expected a map of numbers in {p.name}, got an array of "
                          f"{U.dtype} values")
    U = U.astype(np.float64)
    columns_ok = U.ndim == 2 and (U.shape[1] >= 2 if suffix in (".obj", ".ply")
                                  else U.shape[1] == 2)
    if not columns_ok:
        raise MeshIOError(f"expected an (n, 2) map in {p.name} (u, v per vertex), got shape "
                          f"{U.shape}")
    U = U[:, :2]
    if n_vertices is not None and len(U) != n_vertices:
        raise MeshIOError(f"expected {n_vertices} map rows in {p.name} (one per vertex), "
                          f"found {len(U)}")
    space = uv_space
    if space == "auto":
        recorded = _file_uv_space(p, suffix)
        space = recorded or (
            "texture" if U.size and np.isfinite(U).all() and U.min() >= 0.0 and U.max() <= 1.0
            else "disk")
        if recorded == "texture" and U.size and not (U.min() >= -1e-6 and U.max() <= 1 + 1e-6):
            label = "an s,t header" if suffix == ".csv" else "a 'bemap uv-space texture' record"
            warnings.warn(
                f"{p.name} has {label} (texture space, [0, 1]^2) but its values span "
                f"[{U.min():.3g}, {U.max():.3g}]; read as texture space: if they are disk "
                "coordinates, say so (uv_space='disk', --uv-space disk, or a u,v header)",
                UserWarning, stacklevel=2)
    return from_texture_space(U) if space == "texture" else U

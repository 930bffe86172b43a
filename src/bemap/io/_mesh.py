"""Meshes and maps in and out, by suffix: the formats and what each can carry."""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bemap._typing import FloatArray
from bemap.errors import BemapError, MeshIOError
from bemap.io._atomic import atomic_path
from bemap.io._glb_map import write_glb_map
from bemap.io._gltf_in import read_gltf
from bemap.io._obj import _read_obj_uv, _write_obj, corner_uv_of, per_vertex_uv, read_obj
from bemap.io._ply import (
    PLY_UV_NAMES,
    _write_ply,
    check_header,
    read_binary_triangles,
    require_float32,
)
from bemap.io._polygons import polygon_file_triangles
from bemap.io._uvspace import (
    UV_SPACES,
    _csv_header_rows,
    _file_uv_space,
    from_texture_space,
    to_texture_space,
)
from bemap.mesh.core import TriMesh


@dataclass(frozen=True)
class MeshFormat:
    """One mesh file format: how bemap reads and writes it and what it carries.

    Attributes
    ----------
    suffix : str
    name : str
    read : callable or None
        ``read(path, polygons) -> (vertices, faces, corner_uv)``; ``corner_uv`` is the
        (m, 3, 2) texture coordinates at every triangle corner, or None.
    write : callable or None
        ``write(path, V, F, uv, uv_space=None, double=False)``.
    read_uv : callable or None
        ``read_uv(path) -> (n, 2)``: the file's map, one UV per vertex (`read_uv`).
    uv : bool
        Whether a written file carries a per-vertex map.
    reader : str
        What parses it (the library, or bemap itself).
    """

    suffix: str
    name: str
    read: Callable[[Path, str], tuple[FloatArray, np.ndarray, FloatArray | None]] | None
    write: Callable[..., None] | None
    read_uv: Callable[[Path], FloatArray] | None
    uv: bool
    reader: str


def _read_obj_file(p: Path, polygons: str) -> tuple[FloatArray, np.ndarray, FloatArray | None]:
    d = read_obj(p, polygons=polygons)
    corner = None
    if d.texcoords is not None and not d.vt_missing and (
            d.corner_texcoords is not None or len(d.texcoords) == len(d.vertices)):
        corner = corner_uv_of(d, p)
    return d.vertices, d.faces, corner


def _read_gltf_file(p: Path, polygons: str) -> tuple[FloatArray, np.ndarray, FloatArray | None]:
    d = read_gltf(p)
    return d.vertices, d.faces, None if d.uv is None else d.uv[d.faces]


def _require_indices(p: Path, faces: np.ndarray, n: int) -> None:
    bad = np.flatnonzero(((faces < 0) | (faces >= n)).any(axis=1))
    if bad.size:
        raise MeshIOError(f"cannot read {p.name}: face indices must name one of its "
                          f"{n} vertices; {bad.size} faces do not, first: "
                          f"{faces[bad[0]].tolist()}")


def _ply_corner_uv(point_data: dict, points: FloatArray, faces: np.ndarray
                   ) -> FloatArray | None:
    """(m, 3, 2) corner UVs from a PLY's s, t (u, v / texture_u, texture_v) properties."""
    names = [pair for pair in PLY_UV_NAMES if all(n in point_data for n in pair)]
    if not names:
        return None
    U = np.column_stack([np.asarray(point_data[n], dtype=np.float64) for n in names[0]])
    if len(U) == len(points) and (faces.size == 0 or faces.max() < len(U)):
        return U[faces]
    return None


def _read_meshio_file(p: Path, polygons: str
                      ) -> tuple[FloatArray, np.ndarray, FloatArray | None]:
    import importlib

    suffix = p.suffix.lower()
    check_header(p)
    fast = read_binary_triangles(p) if suffix == ".ply" else None
    if fast is not None and len(fast[1]):
        points, faces, point_data = fast
        _require_indices(p, faces, len(points))
        return points, faces, _ply_corner_uv(point_data, points, faces)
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
    if other and (polygons == "refuse" or suffix == ".off" or not set(other) <= polygonal):
        raise MeshIOError(f"cannot read {p.name}: expected triangles only, found {other} cells; "
                          "triangulate the mesh first")
    if not blocks:
        raise MeshIOError(f"cannot read {p.name}: the file holds no triangles")
    points = np.asarray(m.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise MeshIOError(f"cannot read {p.name}: expected 3D points, got shape {points.shape}")
    parts = []
    for c in blocks:
        raw = np.asarray(c.data)
        if raw.dtype.kind == "f" and not np.array_equal(raw, np.round(raw)):
            bad = np.flatnonzero((raw != np.round(raw)).any(axis=1))
            raise MeshIOError(f"cannot read {p.name}: face indices must be whole numbers, "
                              f"found {bad.size} faces with fractions, first face "
                              f"{int(bad[0])}: {raw[bad[0]].tolist()}")
        data = raw.astype(np.int64)
        if data.ndim != 2 or data.shape[1] < 3:
            raise MeshIOError(f"cannot read {p.name}: malformed {suffix[1:].upper()} file (faces "
                              f"of fewer than three corners in its {c.type} cells)")
        _require_indices(p, data, len(points))
        parts.append(data)
    if other:
        V3 = points if points.shape[1] == 3 else np.column_stack([points, np.zeros(len(points))])
        faces = polygon_file_triangles(p, parts, V3)
    else:
        faces = np.concatenate(parts)
    if suffix == ".stl":
        # a triangle soup: meshio merges identical corner points, which also joins parts
        # that touch at a point (Suzanne's eyes and head) into pinched vertices; the soup
        # is stitched along its coincident edges instead (`bemap.weld`, exact positions)
        from bemap.mesh.weld import weld

        soup = TriMesh(points[faces].reshape(-1, points.shape[1]),
                       np.arange(3 * len(faces)).reshape(-1, 3))
        w = weld(soup, tolerance=0.0)
        return w.mesh.vertices, w.mesh.faces, None
    corner = _ply_corner_uv(m.point_data, points, faces) if suffix == ".ply" else None
    return points, faces, corner


def _read_ply_uv(p: Path) -> FloatArray:
    """A PLY's per-vertex UVs: its s, t (or u, v / texture_u, texture_v) properties."""
    import meshio

    check_header(p)  # a header that lies is refused before meshio allocates
    with contextlib.redirect_stdout(None), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = meshio.read(str(p))
    names = [pair for pair in PLY_UV_NAMES if all(n in m.point_data for n in pair)]
    if not names:
        raise MeshIOError(f"cannot read a map from {p.name}: it has no UVs (PLY s,t / u,v / "
                          "texture_u,texture_v)")
    return np.column_stack([m.point_data[n] for n in names[0]])


def _read_gltf_uv(p: Path) -> FloatArray:
    """A glTF's per-vertex TEXCOORD_0 (one UV per vertex: a seam has split vertices)."""
    d = read_gltf(p)
    if d.uv is None:
        raise MeshIOError(f"cannot read a map from {p.name}: it has no UVs (glTF TEXCOORD_0)")
    return per_vertex_uv(d.uv[d.faces], d.faces, len(d.vertices), p)


def _write_meshio(path: Path, V: FloatArray, F: np.ndarray, fmt: str) -> None:
    import meshio

    mesh = meshio.Mesh(V, [("triangle", F.astype(np.int32))])
    with contextlib.redirect_stdout(None):
        meshio.write(str(path), mesh, file_format=fmt)


#: every mesh format bemap knows, by suffix: the one table that read_mesh, write_mesh,
#: read_uv and read_corner_uv dispatch through
FORMATS: dict[str, MeshFormat] = {f.suffix: f for f in (
    MeshFormat(".obj", "Wavefront OBJ", _read_obj_file, _write_obj, _read_obj_uv, True,
               "bemap"),
    MeshFormat(".ply", "PLY (ASCII or binary)", _read_meshio_file, _write_ply, _read_ply_uv,
               True, "meshio (bemap writes)"),
    MeshFormat(".off", "OFF", _read_meshio_file,
               lambda p, V, F, uv, uv_space=None, double=True: _write_meshio(p, V, F, "off"),
               None, False, "meshio"),
    MeshFormat(".stl", "STL (ASCII or binary)", _read_meshio_file,
               lambda p, V, F, uv, uv_space=None, double=True: _write_meshio(p, V, F, "stl"),
               None, False, "meshio"),
    MeshFormat(".glb", "glTF 2.0 binary", _read_gltf_file, write_glb_map, _read_gltf_uv, True,
               "pygltflib (bemap writes)"),
    MeshFormat(".gltf", "glTF 2.0 (JSON)", _read_gltf_file, None, _read_gltf_uv, False,
               "pygltflib"),
)}
MESH_SUFFIXES = tuple(FORMATS)
UV_SUFFIXES = (".npy", ".csv")
#: the mesh formats that carry a map (per-vertex texture coordinates)
MAP_MESH_SUFFIXES = tuple(s for s, f in FORMATS.items() if f.write is not None and f.uv)
#: the mesh formats bemap writes
WRITE_SUFFIXES = tuple(s for s, f in FORMATS.items() if f.write is not None)

__all__ = ["FORMATS", "MAP_MESH_SUFFIXES", "MESH_SUFFIXES", "UV_SUFFIXES", "WRITE_SUFFIXES",
           "MeshFormat", "read_corner_uv", "read_mesh", "read_mesh_uv", "read_uv", "write_map",
           "write_mesh"]


def _open_mesh_file(path: str | os.PathLike[str], polygons: str
                    ) -> tuple[FloatArray, np.ndarray, FloatArray | None]:
    if polygons not in ("triangulate", "refuse"):
        raise ValueError(f"polygons must be 'triangulate' or 'refuse', got {polygons!r}")
    p = Path(path)
    suffix = p.suffix.lower()
    if p.is_dir():
        raise MeshIOError(f"cannot read {p}: it is a folder, not a mesh file")
    if suffix not in FORMATS:
        raise MeshIOError(f"cannot read {p.name}: unknown mesh suffix {p.suffix!r}; use one of "
                          f"{', '.join(MESH_SUFFIXES)}")
    if not p.is_file():
        if p.exists():
            raise MeshIOError(f"cannot read {p}: not a regular file (a FIFO or device?); "
                              "name a mesh file")
        raise MeshIOError(f"cannot read {p}: no such file")
    if not os.access(p, os.R_OK):
        raise MeshIOError(f"cannot read {p}: permission denied")
    read = FORMATS[suffix].read
    assert read is not None  # every format in the table is read
    try:
        return read(p, polygons)
    except BemapError:
        raise
    except OSError as exc:  # unreadable after all (a race, an I/O error)
        raise MeshIOError(f"cannot read {p}: {exc.strerror or exc}") from None


def read_mesh(path: str | os.PathLike[str], *, polygons: str = "triangulate") -> TriMesh:
    """Read a triangle mesh (OBJ, PLY, OFF, STL, glTF) into a validated `TriMesh`.

    Parameters
    ----------
    path : str or path-like
        The suffix picks the format (`FORMATS`). A glTF file (``.glb``, ``.gltf``)
        gives the triangles of every mesh primitive of its default scene, placed by
        their nodes, one primitive after another.
    polygons : {"triangulate", "refuse"}, optional
        What to do with faces of more than three corners (Blender's quads, n-gons)
        in OBJ and PLY files: split each into a fan of triangles, in file order
        (default; `bemap.io._polygons` says which corner each fan starts from), or
        refuse the file.

    Returns
    -------
    TriMesh
        Vertices in file order; faces in file order, a polygon's triangles in its
        place.

    Raises
    ------
    MeshIOError
        Missing or unreadable file, unknown suffix, no triangles, faces of fewer
        than three corners, a non-convex polygon whose fan folds over, or polygons
        with ``polygons="refuse"`` (OFF polygons are always refused).
    InvalidMeshArrayError
        NaN coordinates, bad indices (from `TriMesh`).
    """
    V, F, _ = _open_mesh_file(path, polygons)
    return TriMesh(V, F)


def read_mesh_uv(path: str | os.PathLike[str]) -> tuple[TriMesh, FloatArray]:
    """A mesh file's surface and the texture coordinates at its faces' corners, in one read.

    Returns
    -------
    mesh : TriMesh
        As `read_mesh` reads it.
    corner_uv : (m, 3, 2) float array
        As `read_corner_uv` reads it.

    Raises
    ------
    MeshIOError
        No UVs in the file (or a format without them), and `read_mesh`'s errors.
    """
    V, F, C = _open_mesh_file(path, "triangulate")
    if C is None:
        raise MeshIOError(f"cannot read a map from {Path(path).name}: it has no UVs at its "
                          "corners (OBJ vt, glTF TEXCOORD_0, PLY s,t / u,v)")
    return TriMesh(V, F), C


def read_corner_uv(path: str | os.PathLike[str]) -> FloatArray:
    """(m, 3, 2) the texture coordinates of a mesh file at every corner of `read_mesh`'s faces.

    What a seamed map needs: an OBJ's ``vt`` through its faces' ``v/vt`` pairs, a glTF's
    ``TEXCOORD_0``, a PLY's per-vertex UVs, as the file stores them (texture space).

    Raises
    ------
    MeshIOError
        No UVs in the file (or a format without them), and `read_mesh`'s errors.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "q.obj"
    >>> _ = f.write_text("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nvt 0 0\\nvt 1 0\\nvt 0 1\\n"
    ...                  "f 1/1 2/2 3/3\\n")
    >>> read_corner_uv(f).tolist()
    [[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]]
    """
    return read_mesh_uv(path)[1]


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
    fmt = FORMATS.get(suffix)
    if fmt is None or fmt.write is None:
        raise MeshIOError(f"cannot write {p.name}: unknown mesh suffix {p.suffix!r}; use one "
                          f"of {', '.join(WRITE_SUFFIXES)}")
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
        fmt.write(tmp, mesh.vertices, mesh.faces, U, uv_space=uv_space, double=double)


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
        elif suffix in FORMATS and FORMATS[suffix].read_uv is not None:
            U = FORMATS[suffix].read_uv(p)           # type: ignore[misc]
        else:
            takes = [s for s, f in FORMATS.items() if f.read_uv is not None]
            raise MeshIOError(f"cannot read a map from {p.name}: use .npy, .csv or a mesh "
                              f"file with UVs ({', '.join(takes)})")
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
    columns_ok = U.ndim == 2 and (U.shape[1] >= 2 if suffix in FORMATS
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

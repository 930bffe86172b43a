"""Mesh and map input/output.

Reading goes through meshio (OBJ, PLY ascii/binary, OFF, STL) with no
processing: vertices are never merged, reordered or dropped (STL, a triangle
soup, is the exception: meshio merges its identical corner points). Every write
is atomic: a temporary file in the target folder, renamed into place.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import BemapError, LandmarkError, MeshIOError, TriangulatedWarning
from bemap.mesh.core import TriMesh

__all__ = [
    "MAP_MESH_SUFFIXES",
    "MESH_SUFFIXES",
    "PLY_UV_NAMES",
    "UV_SPACES",
    "UV_SUFFIXES",
    "atomic_path",
    "check_header",
    "from_texture_space",
    "landmark_vertices",
    "read_json",
    "read_landmark_list",
    "read_landmark_sets",
    "read_mesh",
    "read_uv",
    "remove_stale_temporaries",
    "strict_json",
    "to_texture_space",
    "write_map",
    "write_mesh",
]

MESH_SUFFIXES = (".obj", ".ply", ".off", ".stl")
UV_SUFFIXES = (".npy", ".csv")
#: the mesh formats that carry a map (per-vertex texture coordinates)
MAP_MESH_SUFFIXES = (".obj", ".ply")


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


_PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
              "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4,
              "float32": 4, "double": 8, "float64": 8}


def _ply_elements(p: Path, data: bytes) -> tuple[str, list[tuple[str, int, int]], int]:
    """The format, the (name, count, smallest record bytes) of each element, the header size."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshIOError(f"cannot read {p.name}: malformed PLY file (no 'ply' ... 'end_header' "
                          "header in its first 64 KiB)")
    nl = data.find(b"\n", end)
    header_size = (nl + 1) if nl >= 0 else len(data)
    fmt = ""
    elements: list[tuple[str, int, int]] = []
    for raw in data[:end].decode("latin-1").splitlines():
        words = raw.split()
        if not words:
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise MeshIOError(f"cannot read {p.name}: malformed PLY header line "
                                  f"{raw.strip()!r}")
            elements.append((words[1], int(words[2]), 0))
        elif words[0] == "property" and elements:
            name, count, size = elements[-1]
            if len(words) >= 2 and words[1] == "list":
                t = words[2] if len(words) > 2 else ""
                item = words[3] if len(words) > 3 else ""
                # a face lists at least 3 vertices; any other list may be empty
                least = 3 if name == "face" else 0
                add = 2 * (1 + least) if fmt == "ascii" else \
                    _PLY_SIZES.get(t, 1) + least * _PLY_SIZES.get(item, 1)
            else:
                t = words[1] if len(words) > 1 else ""
                add = 2 if fmt == "ascii" else _PLY_SIZES.get(t, 1)
            elements[-1] = (name, count, size + add)
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshIOError(f"cannot read {p.name}: unknown PLY format {fmt!r}")
    return fmt, elements, header_size


def check_header(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    r"""Check a PLY, OFF or STL header against the file size; return (vertices, faces).

    A header that announces more elements than the file's bytes can hold (a
    truncated file, or a lie such as 10**12 vertices) is refused here, before
    any reader allocates memory for it. OBJ files have no counts: None.

    Raises
    ------
    MeshIOError
        The counts cannot fit, or the header is malformed.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "lie.ply"
    >>> _ = p.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n"
    ...                   b"property double x\nend_header\n")
    >>> try:
    ...     check_header(p)
    ... except MeshIOError as e:
    ...     print(str(e)[:57])
    cannot read lie.ply: its header announces 1000000000000 v
    """
    p = Path(path)
    suffix = p.suffix.lower()
    try:
        size = p.stat().st_size
        with open(p, "rb") as fh:
            head = fh.read(65536)
    except OSError as exc:
        raise MeshIOError(f"cannot read {p}: {exc.strerror}") from None
    if suffix == ".ply":
        _, elements, hsize = _ply_elements(p, head)
        room = size - hsize
        for name, count, rec in elements:
            if count * max(rec, 1) > room:
                raise MeshIOError(
                    f"cannot read {p.name}: its header announces {count} {name} elements of at "
                    f"least {max(rec, 1)} bytes each, but the file holds only {max(room, 0)} bytes "
                    "after the header; the file is truncated or its header is wrong")
            room -= count * max(rec, 1)
        counts = {name: count for name, count, _ in elements}
        return counts.get("vertex", 0), counts.get("face", 0)
    if suffix == ".off":
        words: list[bytes] = []
        for line in head.splitlines()[:64]:
            line = line.split(b"#", 1)[0].strip()
            if line:
                words += line.split()
            if (len(words) >= 3 and words[0].upper().endswith(b"OFF")) or len(words) >= 4:
                break
        if words and words[0].upper().endswith(b"OFF"):
            words = words[1:]
        if len(words) < 2 or not (words[0].isdigit() and words[1].isdigit()):
            raise MeshIOError(f"cannot read {p.name}: malformed OFF header (expected 'OFF' and "
                              "the vertex and face counts)")
        nv, nf = int(words[0]), int(words[1])
        if nv * 6 + nf * 8 > size:
            raise MeshIOError(f"cannot read {p.name}: its header announces {nv} vertices and {nf} "
                              f"faces, more than its {size} bytes can hold; the file is truncated "
                              "or its header is wrong")
        return nv, nf
    if suffix == ".stl":
        binary_size = 84 + 50 * int.from_bytes(head[80:84], "little") if len(head) >= 84 else -1
        if size == binary_size:
            n = (size - 84) // 50
            return 3 * n, n
        if not head.lstrip().startswith(b"solid"):
            raise MeshIOError(f"cannot read {p.name}: a binary STL of {size} bytes must hold "
                              "84 + 50 x its triangle count bytes; the file is truncated or its "
                              "header is wrong")
        n = head.count(b"facet") + (size - len(head)) // 200
        return 3 * n, n
    return None


_OBJ_V = re.compile(rb"^v[ \t]+(\S+[ \t]+\S+[ \t]+\S+)", re.M)
_OBJ_F = re.compile(rb"^f[ \t]+(.*?)[ \t]*$", re.M)
_OBJ_SLASH = re.compile(rb"/[^ \t]*")
_OBJ_VT = re.compile(rb"^vt[ \t]+(\S+)[ \t]+(\S+)", re.M)
#: a face corner ``v/vt``, ``v/vt/vn`` or ``v//vn`` reduced to its vt index (empty for ``v//vn``)
_OBJ_CORNER_VT = re.compile(rb"(?<!\S)[^/\s]*/([^/\s]*)\S*")


#: a token that is not a plain integer of at most 18 digits (no "1.5", "1e3", "2x")
_NOT_INT = re.compile(rb"(?<!\S)(?![+-]?\d{1,18}(?!\S))\S+")


def _numbers(buf: bytes, dtype: Any, count: int, p: Path, what: str) -> np.ndarray:
    """`count` numbers from a whitespace-separated buffer, or a `MeshIOError` naming the
    first token that is not one (the buffer is scanned, never split into a list)."""
    if dtype is np.int64:
        m = _NOT_INT.search(buf)
        if m is not None:
            raise MeshIOError(f"cannot read {p.name}: malformed OBJ {what} index "
                              f"{m.group(0)[:30].decode(errors='replace')!r}")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns, and stops, at an unparsable token
        try:
            out = np.fromstring(buf, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            out = np.zeros(0, dtype=dtype)
    if out.size != count:
        raise MeshIOError(f"cannot read {p.name}: malformed OBJ {what} records (expected "
                          f"{count} numbers, read {out.size})")
    return out


def _fan(polys: np.ndarray) -> np.ndarray:
    """(n * (k - 2), 3) triangles of n k-gons, each a fan from its first corner."""
    k = polys.shape[1]
    i = np.arange(1, k - 1)
    tris = np.stack([np.broadcast_to(polys[:, :1], (len(polys), k - 2)), polys[:, i],
                     polys[:, i + 1]], axis=-1)
    return tris.reshape(-1, 3)


def _warn_triangulated(p: Path, n_polygons: int, n_triangles: int, *, stacklevel: int) -> None:
    warnings.warn(f"{p.name}: {n_polygons} faces of more than three corners were split into "
                  f"triangles (a fan from each one's first corner; vertices and their order "
                  f"kept): {n_triangles} triangles in all. Pass polygons='refuse' to "
                  "bemap.read_mesh to refuse such files instead", TriangulatedWarning,
                  stacklevel=stacklevel)


def _read_obj(p: Path, *, polygons: str = "triangulate") -> TriMesh:
    """Positions and position indices of an OBJ (any ``v/vt/vn`` face syntax).

    meshio's reader refuses OBJ files whose ``vt`` count differs from the ``v``
    count, which is the norm for UV-mapped files, so bemap parses the two
    record types it needs itself (vectorised over records).
    """
    data = p.read_bytes()
    # parsed as whole buffers (np.fromstring over the joined records), not as lists of
    # Python objects per number: a 66 MB OBJ peaks at about 4x its size, not 10x
    vlines = _OBJ_V.findall(data)
    V = _numbers(b" ".join(vlines), np.float64, 3 * len(vlines), p, "vertex").reshape(-1, 3)
    del vlines
    flines = _OBJ_F.findall(data)
    del data
    if not flines:
        raise MeshIOError(f"cannot read {p.name}: the file holds no faces")
    sizes = np.fromiter((len(f.split()) for f in flines), dtype=np.int64, count=len(flines))
    few = np.flatnonzero(sizes < 3)
    if few.size:
        raise MeshIOError(f"cannot read {p.name}: {few.size} faces have fewer than three "
                          f"corners, first face {int(few[0])}: every face needs three")
    if polygons == "refuse" and (sizes != 3).any():
        bad = np.flatnonzero(sizes != 3)
        raise MeshIOError(f"cannot read {p.name}: expected triangles only, found {bad.size} "
                          f"faces with {sorted(set(sizes[bad].tolist()))[:4]} corners, first "
                          f"face {int(bad[0])}; triangulate the mesh first")
    joined = _OBJ_SLASH.sub(b"", b" ".join(flines))
    del flines
    flat = _numbers(joined, np.int64, int(sizes.sum()), p, "face")
    if (sizes == 3).all():
        F = flat.reshape(-1, 3)
    else:  # fans, in file order: face j's triangles from its first corner
        start = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        ntri = sizes - 2
        first = np.repeat(start, ntri)
        step = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
        F = np.column_stack([flat[first], flat[first + step], flat[first + step + 1]])
        _warn_triangulated(p, int((sizes > 3).sum()), len(F), stacklevel=4)
    n = len(V)
    bad = np.flatnonzero(((F == 0) | (F > n) | (F < -n)).any(axis=1))
    if bad.size:
        raise MeshIOError(f"cannot read {p.name}: OBJ face indices are 1-based (or negative, "
                          f"counting back from the last vertex) and must name one of the {n} "
                          f"vertices; {bad.size} faces do not, first face {int(bad[0])}: "
                          f"{F[bad[0]].tolist()}")
    F = np.where(F < 0, F + n, F - 1)  # 1-based; negative = relative to the end
    return TriMesh(V, F)


_TMP_TAG = "bemap-tmp-"
_TMP_PATTERN = re.compile(r"^\..*\." + _TMP_TAG + r"(\d+)\.")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files that `atomic_path` left in `folder` for dead processes.

    Every temporary file's name carries its writer's process id
    (``.NAME.bemap-tmp-PID.XXXX.SUFFIX``); a writer killed before its rename leaves
    one behind, and the next write into the folder removes it. Files of live
    processes (a concurrent writer) and every other file are left alone.

    Returns
    -------
    list of Path
        The files removed.
    """
    removed = []
    with contextlib.suppress(OSError), os.scandir(folder) as it:
        for entry in it:
            m = _TMP_PATTERN.match(entry.name)
            if m is None or not entry.is_file(follow_symlinks=False):
                continue
            pid = int(m.group(1))
            if pid != os.getpid() and not _alive(pid):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it onto `path` only on success.

    Raises
    ------
    MeshIOError
        If the target folder does not exist or is not writable.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise MeshIOError(f"cannot write {target}: folder {folder} does not exist")
    remove_stale_temporaries(folder)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.{_TMP_TAG}{os.getpid()}.",
                                   suffix=target.suffix, dir=folder)
    except OSError as exc:
        raise MeshIOError(f"cannot write {target}: {exc.strerror}") from None
    os.close(fd)
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)          # mkstemp makes 0600; give the file the usual mode
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise


#: where UVs live in a file: ``"texture"``, the [0, 1]^2 square that texture lookups use
#: (``(x + 1) / 2``, ``(y + 1) / 2`` of the unit disk), or ``"disk"``, the unit disk itself
UV_SPACES = ("texture", "disk")


def to_texture_space(uv: FloatArray) -> FloatArray:
    """(n, 2) disk coordinates in [-1, 1]^2 -> texture coordinates in [0, 1]^2.

    Examples
    --------
    >>> to_texture_space(np.array([[-1.0, 0.0], [1.0, 1.0]])).tolist()
    [[0.0, 0.5], [1.0, 1.0]]
    """
    return (np.asarray(uv, dtype=np.float64) + 1.0) / 2.0


def from_texture_space(st: FloatArray) -> FloatArray:
    """(n, 2) texture coordinates in [0, 1]^2 -> the disk coordinates they encode."""
    return 2.0 * np.asarray(st, dtype=np.float64) - 1.0


def _uv_comment(uv_space: str | None) -> str:
    return "" if uv_space is None else f"bemap uv-space {uv_space}"


def _write_obj(path: Path, V: FloatArray, F: np.ndarray, uv: FloatArray | None,
               uv_space: str | None = None, double: bool = True) -> None:
    with open(path, "w", encoding="ascii") as fh:
        fh.write("# written by bemap\n")
        if uv is not None and uv_space is not None:
            fh.write(f"# {_uv_comment(uv_space)}\n")
        np.savetxt(fh, V, fmt="v %.17g %.17g %.17g")
        if uv is not None:
            np.savetxt(fh, uv, fmt="vt %.17g %.17g")
            idx = np.repeat(F + 1, 2, axis=1)
            np.savetxt(fh, idx, fmt="f %d/%d %d/%d %d/%d")
        else:
            np.savetxt(fh, F + 1, fmt="f %d %d %d")


def _write_meshio(path: Path, V: FloatArray, F: np.ndarray, fmt: str) -> None:
    import meshio

    mesh = meshio.Mesh(V, [("triangle", F.astype(np.int32))])
    with contextlib.redirect_stdout(None):
        meshio.write(str(path), mesh, file_format=fmt)


def _write_ply(path: Path, V: FloatArray, F: np.ndarray, uv: FloatArray | None,
               uv_space: str | None = None, double: bool = False) -> None:
    """Binary little-endian PLY with a header of bemap's own: the same bytes for the same
    mesh on every run (meshio's writer adds a timestamp comment).

    Positions and UVs are float32 unless `double` (WebGL, and so three.js, cannot take
    64-bit attributes); UVs are the ``s, t`` properties, which Blender, three.js,
    trimesh and meshio all read.
    """
    kind, code = ("double", "<f8") if double else ("float", "<f4")
    props = ["x", "y", "z"] + ([] if uv is None else ["s", "t"])
    comment = "" if uv is None or uv_space is None else f"comment {_uv_comment(uv_space)}\n"
    header = ("ply\nformat binary_little_endian 1.0\ncomment written by bemap\n" + comment
              + f"element vertex {len(V)}\n"
              + "".join(f"property {kind} {n}\n" for n in props)
              + f"element face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    verts = np.empty(len(V), dtype=[(n, code) for n in props])
    for k, n in enumerate(("x", "y", "z")):
        verts[n] = V[:, k]
    if uv is not None:
        verts["s"], verts["t"] = uv[:, 0], uv[:, 1]
    faces = np.empty(len(F), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"] = 3
    faces["i"] = F
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(verts.tobytes())
        fh.write(faces.tobytes())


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
        Unknown suffix, unwritable folder, or a `uv` for a format that cannot carry
        it (``.off``, ``.stl``).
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


def _indices(raw: np.ndarray, count: int, p: Path, what: str) -> np.ndarray:
    """0-based indices from an OBJ's 1-based (or negative, from the end) ones."""
    bad = np.flatnonzero((raw == 0) | (raw > count) | (raw < -count))
    if bad.size:
        raise MeshIOError(f"cannot read {p.name}: OBJ {what} indices must name one of the "
                          f"{count} {what} records; {bad.size} corners do not, first: "
                          f"{int(raw[bad[0]])}")
    return np.where(raw < 0, raw + count, raw - 1)


def _read_obj_uv(p: Path) -> FloatArray:
    """(n, 2) per-vertex UVs of an OBJ, through its faces' ``v/vt`` corner pairs.

    Blender, trimesh and most tools write ``vt`` records in their own order (often
    more of them than vertices) and pair them with vertices in the faces; only a
    file whose faces carry no ``vt`` index pairs the k-th ``vt`` with the k-th
    vertex, and then the counts must agree. A vertex whose corners name different
    UVs lies on a seam, which a disk map does not have: refused, as is a vertex
    with no UV.
    """
    data = p.read_bytes()
    n = len(_OBJ_V.findall(data))
    vt_lines = _OBJ_VT.findall(data)
    if not vt_lines:
        raise MeshIOError(f"cannot read a map from {p.name}: it has no UVs (OBJ vt records)")
    VT = _numbers(b" ".join(a + b" " + b for a, b in vt_lines), np.float64,
                  2 * len(vt_lines), p, "texture coordinate").reshape(-1, 2)
    flines = _OBJ_F.findall(data)
    del data
    joined = b" ".join(flines)
    if b"/" not in joined:
        if len(VT) != n:
            raise MeshIOError(f"cannot read a map from {p.name}: its faces name no vt "
                              f"indices and it has {len(VT)} vt records for {n} vertices")
        return VT
    corners = len(joined.split())
    v_raw = _numbers(_OBJ_SLASH.sub(b"", joined), np.int64, corners, p, "face")
    vt_part, with_slash = _OBJ_CORNER_VT.subn(rb"\1", joined)
    if with_slash != corners or len(vt_part.split()) != corners:
        raise MeshIOError(f"cannot read a map from {p.name}: some face corners have no vt "
                          "index (v or v//vn): every corner needs its UV")
    t_raw = _numbers(vt_part, np.int64, corners, p, "face texture")
    vi = _indices(v_raw, n, p, "vertex")
    ti = _indices(t_raw, len(VT), p, "texture coordinate")
    U = np.full((n, 2), np.nan)
    U[vi] = VT[ti]
    seam = np.flatnonzero(np.abs(U[vi] - VT[ti]).max(axis=1) > 1e-12)
    if seam.size:
        verts = np.unique(vi[seam])
        raise MeshIOError(f"cannot read a map from {p.name}: {verts.size} vertices have "
                          f"different UVs on different faces (a UV seam), first vertex "
                          f"{int(verts[0])}; a disk map gives each vertex one UV")
    missing = np.flatnonzero(np.isnan(U[:, 0]))
    if missing.size:
        raise MeshIOError(f"cannot read a map from {p.name}: {missing.size} vertices are in "
                          f"no face and so have no UV, first {int(missing[0])}")
    return U


#: the vertex properties read as a PLY's UVs, in this order
PLY_UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"))


def _file_uv_space(p: Path, suffix: str) -> str | None:
    """The uv space a bemap-written file records in its header (None if it says nothing)."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(4096)
    except OSError:
        return None
    if suffix == ".csv":
        first = head.split(b"\n", 1)[0].strip().lower()
        return {b"s,t": "texture", b"u,v": "disk"}.get(first)
    for space in UV_SPACES:
        if _uv_comment(space).encode() in head:
            return space
    return None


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


def _csv_header_rows(p: Path) -> int:
    with open(p, encoding="utf-8", errors="replace") as fh:
        first = fh.readline()
    try:
        [float(x) for x in first.split(",")]
    except ValueError:
        return 1
    return 0


def strict_json(obj: Any) -> Any:
    """`obj` with numpy scalars and arrays as Python values and every NaN or infinity as
    None, so that it serialises as strict JSON (``NaN`` and ``Infinity`` are not JSON)."""
    if isinstance(obj, dict):
        return {str(k): strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if np.isfinite(v) else None
    return obj


#: the largest JSON file bemap reads (landmarks, manifests): far above any real one
MAX_JSON_BYTES = 64 * 2**20
#: the most landmarks one list may hold
MAX_LANDMARKS = 100_000


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def read_json(path: str | os.PathLike[str], what: str) -> Any:
    """Parse a JSON file strictly, every failure a one-line `MeshIOError`.

    Refused: a missing path, a folder or a FIFO or device, an unreadable file, a
    file over `MAX_JSON_BYTES`, text that is not UTF-8 or not JSON, ``NaN`` and
    ``Infinity`` (not JSON, though Python's parser takes them), and nesting too
    deep to parse.

    Parameters
    ----------
    path : path-like
    what : str
        What the file holds, for the messages ("landmark file").
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise MeshIOError(f"cannot read the {what} {p}: no such file") from None
    except OSError as exc:
        raise MeshIOError(f"cannot read the {what} {p}: {exc.strerror}") from None
    if not p.is_file():
        kind = "a folder" if p.is_dir() else "not a regular file (a FIFO or device?)"
        raise MeshIOError(f"cannot read the {what} {p}: it is {kind}; name a JSON file")
    if st.st_size > MAX_JSON_BYTES:
        raise MeshIOError(f"cannot read the {what} {p}: {st.st_size / 2**20:.0f} MiB is over "
                          f"the {MAX_JSON_BYTES // 2**20} MiB limit for JSON inputs")
    try:
        text = p.read_text(encoding="utf-8")
    except PermissionError:
        raise MeshIOError(f"cannot read the {what} {p}: permission denied") from None
    except OSError as exc:
        raise MeshIOError(f"cannot read the {what} {p}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise MeshIOError(f"cannot read the {what} {p}: not UTF-8 text") from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise MeshIOError(f"cannot read the {what} {p}: nested too deeply") from None
    except ValueError as exc:
        raise MeshIOError(f"cannot read the {what} {p}: not valid JSON ({exc})") from None


#: [x, y, z] landmarks farther than this fraction of the surface's bounding-box diagonal
#: from every vertex are refused, not snapped (they are in other units or another frame)
SNAP_LIMIT = 0.05


def landmark_vertices(values: Any, vertices: FloatArray, what: str, *,
                      pool: IndexArray | None = None, unique: bool = False,
                      min_count: int = 0) -> IndexArray:
    """Landmark vertex indices from a parsed JSON value, validated.

    `values` is a list of vertex indices (integers: no booleans, no floats such as
    1.7) or a list of ``[x, y, z]`` points (finite numbers), each point snapped to
    the nearest vertex of `pool` (default: every vertex) with a KD-tree; a point
    farther than `SNAP_LIMIT` of the surface's size from every vertex is refused.

    Raises
    ------
    LandmarkError
        Anything else: the message names what was expected and what was found.
    """
    n = int(np.asarray(vertices).shape[0])
    if not isinstance(values, list):
        raise LandmarkError(f"expected {what} as a JSON list, got {_json_kind(values)}")
    if len(values) > MAX_LANDMARKS:
        raise LandmarkError(f"expected at most {MAX_LANDMARKS} {what}, got {len(values)}")
    if len(values) < min_count:
        raise LandmarkError(f"expected at least {min_count} {what}, got {len(values)}")
    if not values:
        return np.zeros(0, dtype=np.int64)
    if all(isinstance(v, list) for v in values):
        ok = all(len(v) == 3 and all(_is_number(x) for x in v) for v in values)
        if not ok:
            raise LandmarkError(f"expected {what} as [x, y, z] points of three numbers each; "
                                "found a row that is not")
        P = np.array(values, dtype=np.float64)
        if not np.isfinite(P).all() or np.abs(P).max() > 1e150:
            raise LandmarkError(f"expected {what} as finite [x, y, z] points, found NaN, "
                                "infinite or absurdly large coordinates")
        from scipy.spatial import cKDTree

        cand = np.arange(n) if pool is None else np.asarray(pool, dtype=np.int64)
        V = np.asarray(vertices)
        dist, k = cKDTree(V[cand]).query(P)
        arr = cand[np.asarray(k, dtype=np.int64)]
        size = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
        far = np.flatnonzero(np.asarray(dist) > SNAP_LIMIT * size)
        if far.size:
            raise LandmarkError(
                f"expected {what} on the surface, found {far.size} of {len(P)} points farther "
                f"than {SNAP_LIMIT:.0%} of its size (bounding-box diagonal {size:.3g}) from "
                f"every vertex, first: point {int(far[0])} at {float(dist[far[0]]):.3g}; are "
                "they in the mesh's units and frame?", indices=far)
    else:
        bad = [v for v in values if not (isinstance(v, int) and not isinstance(v, bool))]
        if bad:
            raise LandmarkError(f"expected {what} as vertex indices (integers) or [x, y, z] "
                                f"points, found {_json_kind(bad[0])} {bad[0]!r:.40}")
        big = [v for v in values if not 0 <= v < n]
        if big:
            arr_bad = np.array([v for v in big if abs(v) < 2**62], dtype=np.int64)
            raise LandmarkError(f"expected {what} in [0, {n}), found {len(big)} out of range, "
                                f"first: {big[:5]}", indices=arr_bad)
        arr = np.array(values, dtype=np.int64)
    if unique and np.unique(arr).size != arr.size:
        raise LandmarkError(f"{what} repeat a vertex; give each landmark its own vertex")
    return arr


def _pair_columns(entry: Any, kind: str) -> tuple[list[Any], list[Any]]:
    """The source and target columns of one kind of the pairs layout."""
    if isinstance(entry, dict):
        return entry.get("source", []), entry.get("target", [])
    if isinstance(entry, list) and all(isinstance(x, list) and len(x) == 2 for x in entry):
        return [x[0] for x in entry], [x[1] for x in entry]
    raise LandmarkError(f"expected the {kind} landmarks as [[source, target], ...] pairs "
                        "or {\"source\": [...], \"target\": [...]}")


def read_landmark_sets(path: str | os.PathLike[str], names: tuple[str | None, ...]
                       ) -> list[dict[str, list[Any]]]:
    """The named landmark lists of each mesh in `names`, from one landmark file.

    The landmark file format (``docs/formats.md``): a JSON object of landmark
    *sets* keyed by the mesh file's stem, each set an object of named lists of
    vertex indices or ``[x, y, z]`` points; keys starting with ``_`` are comments::

        {"chy_1": {"landmarks51": [...], "boundary16": [...]}, "chy_6": {...}}

    Lists of the same name in two sets correspond entry by entry; lists whose name
    starts with ``boundary`` hold boundary vertices. Two shorter spellings: a file
    holding one set (``{"landmarks": [...]}``) or one bare list (a set with the list
    ``"landmarks"``) gives that set to every mesh; and for two meshes (a source and a
    target) the pairs layout ``{"interior": [[s, t], ...], "boundary": [[s, t], ...]}``
    (or ``{"source": [...], "target": [...]}`` per kind) is read as the two sets
    ``{"interior": [s, ...], "boundary": [s, ...]}`` and ``{... t ...}``. ``FILE#NAME``
    keeps only the list NAME of each set.

    Parameters
    ----------
    path : str or path
        The JSON file, optionally with ``#NAME``.
    names : tuple of str or None
        The meshes' names (their file stems), in the order the sets are returned.

    Returns
    -------
    list of dict
        One set per name: list name -> the list as parsed (validate its entries with
        `landmark_vertices`).

    Raises
    ------
    MeshIOError
        Unreadable or not JSON.
    LandmarkError
        A file without a set for one of `names`, a malformed pairs layout, or a
        missing ``#NAME``.
    """
    spath, _, key = str(path).partition("#")
    fname = Path(spath).name
    data = read_json(spath, "landmark file")
    if isinstance(data, list):
        sets: list[dict[str, list[Any]]] = [{"landmarks": data} for _ in names]
    elif not isinstance(data, dict):
        raise LandmarkError(f"expected a JSON object or list in the landmark file {fname}, "
                            f"got {_json_kind(data)}")
    elif ("interior" in data or "boundary" in data) and len(names) == 2:
        cols = {kind: _pair_columns(data[kind], kind) for kind in ("interior", "boundary")
                if kind in data}
        sets = [{kind: c[side] for kind, c in cols.items()} for side in (0, 1)]
    else:
        body = {k: v for k, v in data.items() if not k.startswith("_")}
        if all(isinstance(v, list) for v in body.values()) and body:
            sets = [body for _ in names]
        else:
            missing = [n for n in names if not isinstance(body.get(str(n)), dict)]
            if None in missing:
                raise LandmarkError(f"found no list of landmark vertices in {fname}; expected a "
                                    "list of vertex indices, {\"name\": [...]}, or sets keyed "
                                    "by the meshes' file stems")
            if missing:
                found = sorted(k for k, v in body.items() if isinstance(v, dict))
                raise LandmarkError(f"expected landmark sets for {', '.join(map(repr, missing))} "
                                    f"(the meshes' file stems) in {fname}, found sets for "
                                    f"{found[:10]}")
            sets = [{k: v for k, v in body[str(n)].items() if not k.startswith("_")}
                    for n in names]
    if key:
        for name, s in zip(names, sets, strict=True):
            if key not in s:
                raise LandmarkError(f"the landmark file {fname} has no list {key!r}"
                                    + (f" for {name!r}" if name else "") + f"; lists: "
                                    f"{sorted(s)[:10]}")
        sets = [{key: s[key]} for s in sets]
    return sets


def read_landmark_list(path: str | os.PathLike[str], mesh: TriMesh, *,
                       name: str | None = None) -> IndexArray:
    """One ordered list of landmark vertices of `mesh`, from a landmark file.

    The mesh's set is found as `read_landmark_sets` finds it (`name`: the mesh
    file's stem); from it the list ``FILE#NAME`` names, else the first list whose
    name starts with ``landmarks``, else the first list.

    Raises
    ------
    MeshIOError
        Unreadable or not JSON.
    LandmarkError
        No landmark list for this mesh, or entries out of range or repeated.
    """
    spath = str(path).partition("#")[0]
    (lists,) = read_landmark_sets(path, (name,))
    order = [k for k in lists if k.startswith("landmarks")] + list(lists)
    chosen = next((k for k in order if isinstance(lists[k], list) and lists[k]), None)
    if chosen is None:
        raise LandmarkError(f"found no list of landmark vertices in {spath}"
                            + (f" for {name!r}" if name else "") + "; expected a list of "
                            "vertex indices, {\"name\": [...]}, or sets keyed by file stem")
    return landmark_vertices(lists[chosen], mesh.vertices,
                             f"landmarks {chosen!r} from {Path(spath).name}", unique=True,
                             min_count=1)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _json_kind(v: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null", int: "an integer", float: "a number"}.get(type(v), type(v).__name__)

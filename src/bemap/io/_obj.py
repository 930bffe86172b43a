"""OBJ: bemap's own reader (positions, faces of any ``v/vt/vn`` syntax, polygons as fans),
its UVs through the faces' ``v/vt`` pairs, and the writer."""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import MeshIOError
from bemap.io._polygons import fan_corners
from bemap.io._uvspace import _uv_comment
from bemap.mesh.core import TriMesh

__all__: list[str] = []  # ObjData, read_obj and corner_uv_of serve bemap.io

# records may be indented (leading blanks), lines may end in CR LF
_OBJ_V = re.compile(rb"^[ \t]*v[ \t]+(\S+[ \t]+\S+[ \t]+\S+)", re.M)
_OBJ_F = re.compile(rb"^[ \t]*f[ \t]+(.*?)[ \t\r]*$", re.M)
_OBJ_SLASH = re.compile(rb"/[^ \t]*")
_OBJ_VT = re.compile(rb"^[ \t]*vt[ \t]+(\S+)[ \t]+(\S+)", re.M)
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


@dataclass(frozen=True)
class ObjData:
    """What an OBJ holds for bemap: positions, triangles, and the triangles' vt corners.

    Attributes
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
        0-based, polygons split (`bemap.io._polygons.fan_corners`).
    texcoords : (t, 2) float array or None
        The ``vt`` records, None when there are none.
    corner_texcoords : (m, 3) int array or None
        The ``vt`` index of every triangle corner; None when the faces name no vt.
    vt_missing : bool
        Some face corners name a vt index and others do not (``v`` or ``v//vn``).
    """

    vertices: FloatArray
    faces: IndexArray
    texcoords: FloatArray | None
    corner_texcoords: IndexArray | None
    vt_missing: bool = False


def _resolve(raw: np.ndarray, sizes: np.ndarray, data: bytes, record: re.Pattern[bytes],
             count: int, p: Path, what: str) -> np.ndarray:
    """0-based indices from an OBJ's 1-based ones; a negative index counts back from the
    last `what` record read before its face line, as the format defines."""
    neg = raw < 0
    if neg.any():
        rec_at = np.fromiter((m.start() for m in record.finditer(data)), dtype=np.int64)
        face_at = np.fromiter((m.start() for m in _OBJ_F.finditer(data)), dtype=np.int64)
        before = np.repeat(np.searchsorted(rec_at, face_at), sizes)
        out = np.where(neg, before + raw, raw - 1)
        bad = np.flatnonzero((raw == 0) | (raw > count) | (neg & (out < 0)))
    else:
        out = raw - 1
        bad = np.flatnonzero((raw == 0) | (raw > count))
    if bad.size:
        corner = int(bad[0])
        face = int(np.searchsorted(np.cumsum(sizes), corner, side="right"))
        raise MeshIOError(f"cannot read {p.name}: OBJ {what} indices are 1-based (or "
                          f"negative, counting back from the last {what} record before the "
                          f"face) and must name one of the {count} {what} records; "
                          f"{bad.size} corners do not, first in face {face}: {int(raw[corner])}")
    return out


def read_obj(p: Path, *, polygons: str = "triangulate") -> ObjData:
    """Positions, triangles and texture-coordinate corners of an OBJ (any ``v/vt/vn`` face
    syntax), vectorised over records.

    meshio's reader refuses OBJ files whose ``vt`` count differs from the ``v``
    count, which is the norm for UV-mapped files, so bemap parses the record types it
    needs itself: buffers of joined records (np.fromstring), not Python lists per number
    (a 66 MB OBJ peaks at about 4x its size, not 10x).
    """
    data = p.read_bytes()
    vlines = _OBJ_V.findall(data)
    V = _numbers(b" ".join(vlines), np.float64, 3 * len(vlines), p, "vertex").reshape(-1, 3)
    del vlines
    vt_lines = _OBJ_VT.findall(data)
    VT = _numbers(b" ".join(a + b" " + b for a, b in vt_lines), np.float64,
                  2 * len(vt_lines), p, "texture coordinate").reshape(-1, 2) \
        if vt_lines else None
    del vt_lines
    flines = _OBJ_F.findall(data)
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
    joined = b" ".join(flines)
    del flines
    corners = int(sizes.sum())
    flat = _resolve(_numbers(_OBJ_SLASH.sub(b"", joined), np.int64, corners, p, "face"),
                    sizes, data, _OBJ_V, len(V), p, "vertex")
    flat_vt = None
    missing = False
    if b"/" in joined:
        vt_part, with_slash = _OBJ_CORNER_VT.subn(rb"\1", joined)
        missing = with_slash != corners or len(vt_part.split()) != corners
        if not missing and VT is not None:
            raw = _numbers(vt_part, np.int64, corners, p, "face texture")
            flat_vt = _resolve(raw, sizes, data, _OBJ_VT, len(VT), p, "texture coordinate")
    del data, joined
    T = fan_corners(sizes, flat, V, name=p.name)
    return ObjData(V, flat[T], VT, None if flat_vt is None else flat_vt[T], missing)


def _read_obj(p: Path, *, polygons: str = "triangulate") -> TriMesh:
    """The OBJ's surface (positions and triangles)."""
    d = read_obj(p, polygons=polygons)
    return TriMesh(d.vertices, d.faces)


def corner_uv_of(d: ObjData, p: Path) -> FloatArray:
    """(m, 3, 2) texture coordinates at every triangle corner of an OBJ.

    A file whose faces carry no ``vt`` index pairs the k-th ``vt`` with the k-th vertex
    (then the counts must agree).
    """
    if d.texcoords is None:
        raise MeshIOError(f"cannot read a map from {p.name}: it has no UVs (OBJ vt records)")
    if d.vt_missing:
        raise MeshIOError(f"cannot read a map from {p.name}: some face corners have no vt "
                          "index (v or v//vn): every corner needs its UV")
    if d.corner_texcoords is None:
        if len(d.texcoords) != len(d.vertices):
            raise MeshIOError(f"cannot read a map from {p.name}: its faces name no vt indices "
                              f"(or not at every corner) and it has {len(d.texcoords)} vt "
                              f"records for {len(d.vertices)} vertices")
        return d.texcoords[d.faces]
    return d.texcoords[d.corner_texcoords]


def _read_obj_uv(p: Path) -> FloatArray:
    """(n, 2) per-vertex UVs of an OBJ, through its faces' ``v/vt`` corner pairs.

    Blender, trimesh and most tools write ``vt`` records in their own order (often
    more of them than vertices) and pair them with vertices in the faces. A vertex whose
    corners name different UVs lies on a seam, which a disk map does not have: refused
    (`bemap.io.read_corner_uv` reads such a map), as is a vertex with no UV.
    """
    d = read_obj(p)
    C = corner_uv_of(d, p)
    return per_vertex_uv(C, d.faces, len(d.vertices), p)


def per_vertex_uv(C: FloatArray, F: IndexArray, n: int, p: Path) -> FloatArray:
    """(n, 2) one UV per vertex from (m, 3, 2) corner UVs, or a `MeshIOError` at a seam."""
    vi = F.ravel()
    Cf = C.reshape(-1, 2)
    U = np.full((n, 2), np.nan)
    U[vi] = Cf
    seam = np.flatnonzero(np.abs(U[vi] - Cf).max(axis=1) > 1e-12)
    if seam.size:
        verts = np.unique(vi[seam])
        raise MeshIOError(f"cannot read a map from {p.name}: {verts.size} vertices have "
                          f"different UVs on different faces (a UV seam), first vertex "
                          f"{int(verts[0])}; a disk map gives each vertex one UV (bemap "
                          "metrics scores a seamed map island by island)")
    missing = np.flatnonzero(np.isnan(U[:, 0]))
    if missing.size:
        raise MeshIOError(f"cannot read a map from {p.name}: {missing.size} vertices are in "
                          f"no face and so have no UV, first {int(missing[0])}")
    return U


def _write_obj(path: Path, V: FloatArray, F: np.ndarray, uv: FloatArray | None,
               uv_space: str | None = None, double: bool = True) -> None:
    with open(path, "w", encoding="ascii") as fh:
        fh.write("# written by bemap\n")
        if uv is not None and uv_space is not None:
            fh.write(f"# {_uv_comment(uv_space)}\n")
        write_rows(fh, "v %.17g %.17g %.17g", V)
        if uv is not None:
            write_rows(fh, "vt %.17g %.17g", uv)
            idx = np.repeat(F + 1, 2, axis=1)
            write_rows(fh, "f %d/%d %d/%d %d/%d", idx)
        else:
            write_rows(fh, "f %d %d %d", F + 1)


#: rows formatted in one string operation at a time (bounded memory on huge meshes)
_ROWS_AT_ONCE = 1 << 16


def write_rows(fh: Any, fmt: str, rows: np.ndarray, *, block: int = _ROWS_AT_ONCE) -> None:
    """Write each row of `rows` as ``fmt % tuple(row)`` and a newline: what `np.savetxt`
    writes, byte for byte, formatted a block of rows at a time (about 4x faster, as the
    numbers are Python's own, not NumPy scalars formatted one row at a time)."""
    line = fmt + "\n"
    for start in range(0, len(rows), block):
        part = np.asarray(rows[start:start + block])
        fh.write((line * len(part)) % tuple(part.ravel().tolist()))

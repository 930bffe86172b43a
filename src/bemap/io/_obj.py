"""OBJ: bemap's own reader (positions, faces of any ``v/vt/vn`` syntax, polygons as fans),
its UVs through the faces' ``v/vt`` pairs, and the writer."""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray
from bemap.errors import MeshIOError, TriangulatedWarning
from bemap.io._uvspace import _uv_comment
from bemap.mesh.core import TriMesh

__all__: list[str] = []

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

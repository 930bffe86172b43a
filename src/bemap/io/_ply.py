"""PLY: the header checked against the file size before anything is allocated (with the OFF
and STL ones), the writer, the UV property names."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from bemap._typing import FloatArray
from bemap.errors import MeshIOError
from bemap.io._uvspace import _uv_comment

__all__ = ["PLY_UV_NAMES", "check_header", "read_binary_triangles"]

#: the longest PLY header read (comments and obj_info lines included); longer is refused
PLY_HEADER_MAX = 16 * 2**20

_PLY_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2,
              "uint16": 2, "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4,
              "float32": 4, "double": 8, "float64": 8}


def _ply_elements(p: Path, data: bytes) -> tuple[str, list[tuple[str, int, int]], int]:
    """The format, the (name, count, smallest record bytes) of each element, the header size."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshIOError(f"cannot read {p.name}: malformed PLY file (no 'ply' ... 'end_header' "
                          f"header in its first {PLY_HEADER_MAX // 2**20} MiB)")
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
            if suffix == ".ply":  # a long header (comments, obj_info): read on to its end
                while b"end_header" not in head and len(head) < PLY_HEADER_MAX:
                    more = fh.read(1 << 20)
                    if not more:
                        break
                    head += more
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




#: PLY scalar types as NumPy codes (byte order added per file)
_PLY_NUMPY = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}


def _binary_triangle_layout(head: bytes) -> tuple[str, int, list[tuple[str, str]], int,
                                                  tuple[str, str], int] | None:
    """(byte order, vertex count, vertex properties, face count, face list types, header
    bytes) of a binary PLY holding only a vertex element of scalars with x, y, z and a
    face element of one vertex-index list; None for any other layout."""
    end = head.find(b"end_header")
    nl = head.find(b"\n", end) if end >= 0 else -1
    if not head.startswith(b"ply") or nl < 0:
        return None
    lines = [ln.split() for ln in head[:end].decode("latin-1").splitlines()]
    lines = [w for w in lines if w and w[0] not in ("comment", "obj_info", "ply")]
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}
    if not lines or lines[0][:1] != ["format"] or len(lines[0]) < 2 \
            or lines[0][1] not in order:
        return None
    elements: list[tuple[str, int, list[list[str]]]] = []
    for w in lines[1:]:
        if w[0] == "element" and len(w) == 3 and w[2].isdigit():
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property" and elements:
            elements[-1][2].append(w[1:])
        else:
            return None
    if [e[0] for e in elements] != ["vertex", "face"]:
        return None
    (_, nv, vprops), (_, nf, fprops) = elements
    scalars = [(w[1], _PLY_NUMPY[w[0]]) for w in vprops if len(w) == 2 and w[0] in _PLY_NUMPY]
    names = [n for n, _ in scalars]
    if len(scalars) != len(vprops) or len(set(names)) != len(names) \
            or not {"x", "y", "z"} <= set(names):
        return None
    if len(fprops) != 1 or len(fprops[0]) != 4 or fprops[0][0] != "list" \
            or fprops[0][3] not in ("vertex_indices", "vertex_index"):
        return None
    count, index = (_PLY_NUMPY.get(t, "") for t in fprops[0][1:3])
    if count[:1] not in ("i", "u") or index[:1] not in ("i", "u"):
        return None
    return order[lines[0][1]], nv, scalars, nf, (count, index), nl + 1


def read_binary_triangles(path: str | os.PathLike[str]
                          ) -> tuple[FloatArray, np.ndarray, dict[str, np.ndarray]] | None:
    """The points (n, 3), faces (m, 3) int64 and other vertex properties of a binary PLY
    of triangles, read as whole arrays; None where the file is laid out otherwise
    (other elements or face properties, polygons, trailing bytes), for meshio to read.

    meshio parses a binary face list one face at a time (1.7 s at 1.7 M faces); here it
    is one structured array, checked to hold 3 corners per face. Call `check_header`
    first: the counts are trusted to fit the file.
    """
    p = Path(path)
    with open(p, "rb") as fh:
        head = fh.read(65536)
        layout = _binary_triangle_layout(head)
        if layout is None:
            return None
        bo, nv, scalars, nf, (count, index), hsize = layout
        vtype = np.dtype([(n, bo + t) for n, t in scalars])
        ftype = np.dtype([("n", bo + count), ("i", bo + index, (3,))])
        if p.stat().st_size != hsize + nv * vtype.itemsize + nf * ftype.itemsize:
            return None   # not all triangles, or bytes beyond the elements
        fh.seek(hsize)
        verts = np.fromfile(fh, dtype=vtype, count=nv)
        faces = np.fromfile(fh, dtype=ftype, count=nf)
    if len(verts) != nv or len(faces) != nf or (faces["n"] != 3).any():
        return None
    points = np.column_stack([verts["x"], verts["y"], verts["z"]]).astype(np.float64)
    data = {n: verts[n] for n, _ in scalars if n not in ("x", "y", "z")}
    return points, faces["i"].astype(np.int64), data


def require_float32(V: FloatArray, path: Path | str) -> None:
    """Refuse positions that float32 would turn into inf, or a mesh so small that its
    edges would fall into float32's subnormals or to 0 (a lost mesh).

    Raises
    ------
    MeshIOError
        Naming the extreme size and what to write instead.
    """
    P = np.asarray(V, dtype=np.float64)
    f32 = np.finfo(np.float32)
    largest = float(f32.max)
    big = float(np.abs(P).max())
    extent = float(np.ptp(P, axis=0).max())
    smallest = float(f32.tiny) / float(f32.eps)   # below it, edges keep fewer than 23 bits
    if big > largest:
        what = f"its coordinates reach {big:.3g}, over float32's largest {largest:.3g}"
    elif 0 < extent < smallest:
        what = f"its extent is {extent:.3g}, under the {smallest:.3g} float32 keeps exactly"
    else:
        return
    raise MeshIOError(f"cannot write {Path(path).name} in float32: {what}; write float64 "
                      "(--double, double=True) or .obj")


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




#: the vertex properties read as a PLY's UVs, in this order
PLY_UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"))

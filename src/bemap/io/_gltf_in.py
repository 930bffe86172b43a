"""glTF 2.0 in (``.glb``, ``.gltf``): the triangles of every mesh primitive in the default
scene, placed by their nodes' transforms, with their ``TEXCOORD_0`` when present.

pygltflib reads the container (the GLB chunks, the JSON, external and data-URI buffers);
bemap decodes the accessors it needs (strides, normalized integers, sparse accessors) with
numpy. Vertices come primitive by primitive in the order of a depth-first walk of the
scene's nodes, each primitive's vertices in accessor order: as glTF stores them, split at
every UV seam and sharp edge (`bemap.weld` stitches them).
"""

from __future__ import annotations

import contextlib
import io
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import MeshIOError

__all__: list[str] = []

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
              5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_TRIANGLES, _STRIP, _FAN = 4, 5, 6


@dataclass(frozen=True)
class GltfData:
    """The surfaces of a glTF file, concatenated.

    Attributes
    ----------
    vertices : (n, 3) float array
    faces : (m, 3) int array
    uv : (n, 2) float array or None
        ``TEXCOORD_0`` in bemap's texture space (t up: glTF's v flipped), None unless
        every primitive has one.
    primitives : int
    """

    vertices: FloatArray
    faces: IndexArray
    uv: FloatArray | None
    primitives: int


class _Reader:
    def __init__(self, p: Path) -> None:
        import pygltflib

        self.p = p
        try:
            with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.g = pygltflib.GLTF2().load(str(p))
        except Exception as exc:  # pygltflib raises many types on malformed files
            msg = " ".join(str(exc).split())[:160] or type(exc).__name__
            if isinstance(exc, AttributeError | TypeError | struct.error):
                msg = "not a complete glTF 2.0 file: truncated, or another format"
            raise MeshIOError(f"cannot read {p.name}: malformed glTF file ({msg})") from None
        if self.g is None:
            raise MeshIOError(f"cannot read {p.name}: malformed glTF file (no JSON)")
        used = set(self.g.extensionsRequired or [])
        known = {"KHR_mesh_quantization", "KHR_materials_unlit", "KHR_texture_transform",
                 "KHR_materials_emissive_strength"}
        if used - known:
            raise MeshIOError(f"cannot read {p.name}: it requires the glTF extensions "
                              f"{sorted(used - known)} (compressed geometry, for example), "
                              "which bemap does not decode; export without them")
        self._buffers: dict[int, bytes] = {}

    def buffer(self, i: int) -> bytes:
        if i not in self._buffers:
            b = self.g.buffers[i]
            if b.uri is None:
                blob = self.g.binary_blob()
                if blob is None:
                    raise MeshIOError(f"cannot read {self.p.name}: buffer {i} has no data")
                self._buffers[i] = bytes(blob)
            elif b.uri.startswith("data:"):
                self._buffers[i] = self.g.decode_data_uri(b.uri)
            else:
                path = self.p.parent / b.uri
                if not path.is_file():
                    raise MeshIOError(f"cannot read {self.p.name}: its buffer file {b.uri} is "
                                      "missing; keep it beside the .gltf (or export .glb)")
                self._buffers[i] = path.read_bytes()
        return self._buffers[i]

    def _view(self, view: int, offset: int, dtype: Any, width: int, count: int) -> np.ndarray:
        bv = self.g.bufferViews[view]
        data = self.buffer(bv.buffer)
        itemsize = np.dtype(dtype).itemsize
        start = (bv.byteOffset or 0) + offset
        stride = bv.byteStride or itemsize * width
        end = start + stride * (count - 1) + itemsize * width if count else start
        if end > len(data) or end > (bv.byteOffset or 0) + bv.byteLength:
            raise MeshIOError(f"cannot read {self.p.name}: an accessor runs past the end of "
                              "its buffer (a truncated or malformed file)")
        raw = np.frombuffer(data, dtype=np.uint8, count=end - start, offset=start)
        if stride == itemsize * width:
            return np.frombuffer(raw.tobytes(), dtype=dtype).reshape(count, width)
        rows = np.lib.stride_tricks.as_strided(raw, shape=(count, itemsize * width),
                                               strides=(stride, 1))
        return np.frombuffer(rows.tobytes(), dtype=dtype).reshape(count, width)

    def accessor(self, i: int) -> np.ndarray:
        """(count, width) values of accessor `i`, normalized integers as floats."""
        a = self.g.accessors[i]
        if a.componentType not in _COMPONENT or a.type not in _WIDTH:
            raise MeshIOError(f"cannot read {self.p.name}: accessor {i} has an unknown type")
        dtype, width = _COMPONENT[a.componentType], _WIDTH[a.type]
        out = np.zeros((a.count, width), dtype=dtype) if a.bufferView is None else \
            self._view(a.bufferView, a.byteOffset or 0, dtype, width, a.count).copy()
        if a.sparse is not None and a.sparse.count:
            s = a.sparse
            idx = self._view(s.indices.bufferView, s.indices.byteOffset or 0,
                             _COMPONENT[s.indices.componentType], 1, s.count).ravel()
            vals = self._view(s.values.bufferView, s.values.byteOffset or 0, dtype, width,
                              s.count)
            if idx.size and int(idx.max()) >= a.count:
                raise MeshIOError(f"cannot read {self.p.name}: a sparse accessor names rows "
                                  "past its end")
            out[idx.astype(np.int64)] = vals
        if a.normalized and dtype is not np.float32:
            info = np.iinfo(out.dtype)
            return np.maximum(out.astype(np.float64) / info.max, -1.0)
        return out.astype(np.float64) if dtype is np.float32 else out.astype(np.int64)


def _node_matrix(node: Any) -> np.ndarray:
    if node.matrix is not None and len(node.matrix) == 16:
        return np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T   # column-major
    T = np.eye(4)
    if node.scale is not None:
        T = np.diag([*node.scale, 1.0]) @ T
    if node.rotation is not None:
        x, y, z, w = node.rotation
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        M = np.eye(4)
        M[:3, :3] = R
        T = M @ T
    if node.translation is not None:
        M = np.eye(4)
        M[:3, 3] = node.translation
        T = M @ T
    return T


def _triangles(mode: int, idx: np.ndarray) -> np.ndarray:
    if mode == _TRIANGLES:
        return idx[: len(idx) - len(idx) % 3].reshape(-1, 3)
    k = np.arange(len(idx) - 2)
    if mode == _STRIP:   # every other triangle reversed, so that all face one way
        even = k % 2 == 0
        return np.column_stack([idx[k], np.where(even, idx[k + 1], idx[k + 2]),
                                np.where(even, idx[k + 2], idx[k + 1])])
    return np.column_stack([np.full(k.size, idx[0]), idx[k + 1], idx[k + 2]])


def read_gltf(p: Path) -> GltfData:
    """Every triangle primitive of `p`'s default scene (all meshes, when it has no scene).

    Raises
    ------
    MeshIOError
        A malformed file, a missing buffer file, required extensions bemap does not
        decode (Draco, meshopt), or no triangles.
    """
    r = _Reader(p)
    g = r.g
    placed: list[tuple[int, np.ndarray]] = []   # (mesh index, world matrix), in walk order
    if g.scenes:
        scene = g.scenes[g.scene or 0]

        def walk(n: int, parent: np.ndarray, depth: int) -> None:
            if depth > 256:
                raise MeshIOError(f"cannot read {p.name}: its node hierarchy is cyclic")
            node = g.nodes[n]
            M = parent @ _node_matrix(node)
            if node.mesh is not None:
                placed.append((node.mesh, M))
            for c in node.children or []:
                walk(c, M, depth + 1)

        for n in scene.nodes or []:
            walk(n, np.eye(4), 0)
    else:
        placed = [(i, np.eye(4)) for i in range(len(g.meshes or []))]
    Vs, Fs, Us = [], [], []
    offset = 0
    for mesh_index, M in placed:
        for prim in g.meshes[mesh_index].primitives:
            mode = _TRIANGLES if prim.mode is None else prim.mode
            if mode not in (_TRIANGLES, _STRIP, _FAN) or prim.attributes.POSITION is None:
                continue    # points and lines carry no surface
            V = r.accessor(prim.attributes.POSITION)[:, :3]
            idx = np.arange(len(V)) if prim.indices is None else \
                r.accessor(prim.indices).ravel()
            if idx.size and (idx.min() < 0 or idx.max() >= len(V)):
                raise MeshIOError(f"cannot read {p.name}: a primitive's indices name "
                                  f"vertices outside its {len(V)}")
            F = _triangles(mode, idx.astype(np.int64))
            if not len(F):
                continue
            Vs.append(V @ M[:3, :3].T + M[:3, 3])
            Fs.append(F + offset)
            uv_acc = getattr(prim.attributes, "TEXCOORD_0", None)
            Us.append(None if uv_acc is None else r.accessor(uv_acc)[:, :2])
            offset += len(V)
    if not Fs:
        raise MeshIOError(f"cannot read {p.name}: the file holds no triangles")
    uv = None
    if all(u is not None for u in Us):
        U = np.vstack(Us)      # type: ignore[arg-type]
        uv = np.column_stack([U[:, 0], 1.0 - U[:, 1]])
    return GltfData(np.vstack(Vs), np.vstack(Fs), uv, len(Fs))

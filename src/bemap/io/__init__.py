"""Mesh and map input/output.

Reading goes through one format table (`FORMATS`: suffix -> reader, writer, what it
carries): bemap's own OBJ parser, meshio (PLY ascii/binary, OFF, STL) and pygltflib (glTF
``.glb`` / ``.gltf``), with no processing: vertices are never merged, reordered or dropped
(STL, a triangle soup, is the exception: meshio merges its identical corner points;
`bemap.weld` is the explicit repair for the others); polygons are split into fans unless
refused. Every write is atomic: a temporary file in the target folder, renamed
into place. One room per concern:

``_mesh``
    `read_mesh`, `write_mesh`, `write_map`, `read_uv` and the suffixes, with what each
    format can carry (`MAP_MESH_SUFFIXES` hold a map; ``.off`` / ``.stl`` do not);
``_obj``, ``_ply``, ``_gltf_in``, ``_polygons``
    the formats bemap parses or writes itself, and the split of polygons into triangles;
``_uvspace``
    disk versus texture-space UVs and how a file records them;
``_atomic``
    the temporary-file lifecycle;
``_json``
    strict JSON for reports, manifests and landmark files;
``_gltf``, ``_material``
    animated surfaces as glTF binaries, and the material model they share with the
    videos of `bemap.viz.render_mp4`.

The landmark-file schema lives with the applications that read it
(`bemap.applications.landmarks`).
"""

from bemap.io._atomic import atomic_path, remove_stale_temporaries
from bemap.io._gltf import GlbCamera, srgb_to_linear, write_glb, write_glb_blendshapes
from bemap.io._json import MAX_JSON_BYTES, read_json, strict_json
from bemap.io._material import CLAY, Material, resolve_parts
from bemap.io._mesh import (
    FORMATS,
    MAP_MESH_SUFFIXES,
    MESH_SUFFIXES,
    UV_SUFFIXES,
    WRITE_SUFFIXES,
    MeshFormat,
    read_corner_uv,
    read_mesh,
    read_mesh_uv,
    read_uv,
    write_map,
    write_mesh,
)
from bemap.io._obj import per_vertex_uv
from bemap.io._ply import PLY_UV_NAMES, check_header
from bemap.io._uvspace import UV_SPACES, from_texture_space, to_texture_space, uv_space_of

__all__ = [
    "CLAY",
    "FORMATS",
    "MAP_MESH_SUFFIXES",
    "MAX_JSON_BYTES",
    "MESH_SUFFIXES",
    "PLY_UV_NAMES",
    "UV_SPACES",
    "UV_SUFFIXES",
    "WRITE_SUFFIXES",
    "GlbCamera",
    "Material",
    "MeshFormat",
    "atomic_path",
    "check_header",
    "from_texture_space",
    "per_vertex_uv",
    "read_corner_uv",
    "read_json",
    "read_mesh",
    "read_mesh_uv",
    "read_uv",
    "remove_stale_temporaries",
    "resolve_parts",
    "srgb_to_linear",
    "strict_json",
    "to_texture_space",
    "uv_space_of",
    "write_glb",
    "write_glb_blendshapes",
    "write_map",
    "write_mesh",
]

"""Run inside Blender (background): make the files users export, for the import tests.

    blender -b --factory-startup --python make_assets.py -- OUT_DIR

Blender's own primitives (Suzanne, a UV sphere, a cylinder, a plane with a hole, a quad
grid), each with Blender's default UVs, exported the way a user exports them: OBJ with and
without UVs, PLY, STL and glb, by Blender's own exporters. Writes OUT_DIR/assets.json,
the files made and their object's vertex and face counts in Blender.
"""

import json
import os
import sys

import bmesh
import bpy

out = sys.argv[sys.argv.index("--") + 1]
os.makedirs(out, exist_ok=True)


def clear():
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)


def plane_with_hole():
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=24, y_subdivisions=24, size=2)
    obj = bpy.context.active_object
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    inner = [f for f in bm.faces if max(abs(v.co.x) for v in f.verts) < 0.3
             and max(abs(v.co.y) for v in f.verts) < 0.3]
    bmesh.ops.delete(bm, geom=inner, context="FACES")
    bm.to_mesh(obj.data)
    bm.free()
    obj.data.update()
    return obj


MAKERS = {
    "suzanne": lambda: bpy.ops.mesh.primitive_monkey_add(),
    "uv_sphere": lambda: bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16),
    "cylinder": lambda: bpy.ops.mesh.primitive_cylinder_add(vertices=32),
    "plane_hole": plane_with_hole,
    "quad_grid": lambda: bpy.ops.mesh.primitive_grid_add(x_subdivisions=12, y_subdivisions=9,
                                                         size=2),
}


def export(name, kind):
    path = os.path.join(out, f"{name}{kind}")
    if kind == ".obj":
        bpy.ops.export_scene.obj(filepath=path, use_selection=True, use_materials=False,
                                 use_uvs=True, use_normals=True, use_triangles=False)
    elif kind == "_nouv.obj":
        bpy.ops.export_scene.obj(filepath=path, use_selection=True, use_materials=False,
                                 use_uvs=False, use_normals=False)
    elif kind == ".ply":
        bpy.ops.export_mesh.ply(filepath=path, use_selection=True, use_uv_coords=True,
                                use_normals=True, use_colors=False)
    elif kind == ".stl":
        bpy.ops.export_mesh.stl(filepath=path, use_selection=True)
    elif kind == ".glb":
        bpy.ops.export_scene.gltf(filepath=path, use_selection=True, export_format="GLB")
    return os.path.basename(path)


report = {"blender": bpy.app.version_string, "assets": {}}
for name, make in MAKERS.items():
    clear()
    obj = make() or bpy.context.active_object
    obj = bpy.context.active_object
    obj.select_set(True)
    files = [export(name, kind) for kind in (".obj", "_nouv.obj", ".ply", ".stl", ".glb")]
    report["assets"][name] = {"files": files, "vertices": len(obj.data.vertices),
                              "faces": len(obj.data.polygons),
                              "loops": len(obj.data.loops)}
with open(os.path.join(out, "assets.json"), "w") as fh:
    json.dump(report, fh, indent=1)

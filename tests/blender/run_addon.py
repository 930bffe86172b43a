"""Run inside Blender (background): install bemap's add-on from a zip, unwrap, report JSON.

    blender -b --factory-startup --python run_addon.py -- ZIP CASE OUT.json [MESH.npz]

CASE: "lion" and "quads" (unwrap the mesh of MESH.npz, every face, with the method in
$BEMAP_METHOD, default BALANCED; write the corner UVs),
"sphere" (a UV sphere: refused without seams, then unwrapped along a marked meridian, then
undone in one step and redone), "render" (the Lion unwrapped, rendered with a checker image
through the UVs),
"pip" (the preferences' pip requirement set to MESH.npz's place, the argument after OUT;
the Install button pressed; a grid unwrapped with the bemap it installed).
"""

import json
import os
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
zip_path, case, out = argv[0], argv[1], argv[2]
report = {"case": case, "blender": bpy.app.version_string}
bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.preferences.addon_enable(module="bemap_unwrap")
report["registered"] = hasattr(bpy.types, "UV_OT_bemap_unwrap_disk") or \
    "uv.bemap_unwrap_disk" in dir(bpy.ops.uv) or hasattr(bpy.ops.uv, "bemap_unwrap_disk")
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
# Debian's Blender has no numpy: the add-on's environment folders bring it (as they bring bemap)
prefs = bpy.context.preferences.addons["bemap_unwrap"].preferences
sys.path.extend(f for f in prefs.site_packages.split(os.pathsep) if f)
import numpy as np  # noqa: E402


def make_object(V, polys):
    me = bpy.data.meshes.new("m")
    me.from_pydata([tuple(v) for v in V], [], [tuple(p) for p in polys])
    me.update()
    obj = bpy.data.objects.new("m", me)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def state(me):
    n = len(me.loops)
    lv = np.empty(n, np.int64)
    me.loops.foreach_get("vertex_index", lv)
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    return lv, co


def corner_uvs(me, name=None):
    layer = me.uv_layers[name] if name else me.uv_layers.active
    uv = np.empty(len(me.loops) * 2)
    layer.data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)


def run_op(**kw):
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    try:
        res = bpy.ops.uv.bemap_unwrap_disk(**kw)
    except RuntimeError as exc:   # an operator that reports an error raises in background
        res = {"ERROR: " + str(exc).splitlines()[0]}
    bpy.ops.object.mode_set(mode="OBJECT")
    return sorted(res)


if case in ("lion", "quads", "render"):
    d = np.load(argv[3])
    V, F = d["vertices"], d["faces"]
    polys = [list(p[p >= 0]) for p in F]
    obj = make_object(V, polys)
    before = state(obj.data)
    report["result"] = run_op(method=os.environ.get("BEMAP_METHOD", "BALANCED"))
    after = state(obj.data)
    report["unchanged"] = bool(np.array_equal(before[0], after[0]) and
                               np.array_equal(before[1], after[1]))
    report["n_polygons"] = len(obj.data.polygons)
    uv = corner_uvs(obj.data)
    report["corner_vertex"] = after[0].tolist()
    report["corner_uv"] = uv.tolist()
    if case == "render":   # an emission checker through the new UVs, seen from above
        import mathutils

        mat = bpy.data.materials.new("checker")
        mat.use_nodes = True
        nt = mat.node_tree
        chk = nt.nodes.new("ShaderNodeTexChecker")
        chk.inputs["Scale"].default_value = 16.0
        chk.inputs["Color1"].default_value = (1, 1, 1, 1)
        chk.inputs["Color2"].default_value = (0, 0, 0, 1)
        nt.links.new(nt.nodes.new("ShaderNodeTexCoord").outputs["UV"], chk.inputs["Vector"])
        emis = nt.nodes.new("ShaderNodeEmission")
        nt.links.new(chk.outputs["Color"], emis.inputs["Color"])
        nt.links.new(emis.outputs["Emission"], nt.nodes["Material Output"].inputs["Surface"])
        obj.data.materials.append(mat)
        scene = bpy.context.scene
        cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
        scene.collection.objects.link(cam)
        scene.camera = cam
        bb = [obj.matrix_world @ mathutils.Vector(c) for c in obj.bound_box]
        c = sum(bb, mathutils.Vector()) / 8
        r = max((v - c).length for v in bb)
        cam.location = c + mathutils.Vector((0, 0, 2.8 * r))
        cam.data.clip_end = 100 * r
        scene.render.engine = "CYCLES"
        scene.cycles.samples = 4
        scene.cycles.device = "CPU"
        scene.cycles.use_denoising = False
        scene.render.resolution_x, scene.render.resolution_y = 320, 240
        scene.render.filepath = argv[4]
        scene.world = bpy.data.worlds.new("w")
        scene.world.color = (0.1, 0.3, 0.8)
        bpy.ops.render.render(write_still=True)
        report["render"] = argv[4]
elif case == "pip":   # the preferences' Install button, then an unwrap with what it installed
    report["before"] = prefs.bl_rna.properties["requirement"].default
    prefs.requirement = "--no-index no-such-package-bemap"
    try:
        report["failed"] = sorted(bpy.ops.bemap.install_with_pip())
    except RuntimeError as exc:
        report["failed"] = ["ERROR: " + str(exc).splitlines()[0]]
    prefs.requirement = argv[3]
    try:
        import bemap
        report["imported_before"] = True
    except ImportError:
        report["imported_before"] = False
    try:
        report["install"] = sorted(bpy.ops.bemap.install_with_pip())
    except RuntimeError as exc:
        report["install"] = ["ERROR: " + str(exc).splitlines()[0]]
    import bemap

    report["bemap_file"] = bemap.__file__
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=8, y_subdivisions=8)
    report["result"] = run_op(method="CONFORMAL")
    report["uv"] = corner_uvs(bpy.context.active_object.data).tolist()
elif case == "sphere":
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
    obj = bpy.context.active_object
    me = obj.data
    report["refused"] = run_op(method="CONFORMAL")
    report["uv_after_refusal"] = corner_uvs(me).tolist()
    # a seam along one meridian, pole to pole: the edges whose ends both have x = 0, y > 0
    co = np.array([v.co for v in me.vertices])
    on = (np.abs(co[:, 0]) < 1e-6) & (co[:, 1] >= -1e-6)
    poles = np.abs(np.abs(co[:, 2]) - 1) < 1e-6
    for e in me.edges:
        a, b = e.vertices
        e.use_seam = bool((on[a] or poles[a]) and (on[b] or poles[b]))
    report["seams"] = int(sum(e.use_seam for e in me.edges))
    # undo as the UI does it: the operator called with undo=True pushes its step (the UI's
    # way); background mode starts its undo system at the first explicit push
    import bmesh

    def edit_uvs():
        bm = bmesh.from_edit_mesh(bpy.context.active_object.data)
        lay = bm.loops.layers.uv.active
        return np.array([tuple(lp[lay].uv) for f in bm.faces for lp in f.loops])

    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.ed.undo_push(message="seams marked")
    before = edit_uvs()
    report["result"] = sorted(bpy.ops.uv.bemap_unwrap_disk("EXEC_DEFAULT", True,
                                                           method="CONFORMAL"))
    after = edit_uvs()
    report["changed"] = bool(np.abs(after - before).max() > 1e-3)
    report["uv"] = after.tolist()
    bpy.ops.ed.undo()                                   # one step
    report["undo_mode"] = bpy.context.active_object.mode
    report["undone"] = bool(np.abs(edit_uvs() - before).max() < 1e-9)
    bpy.ops.ed.redo()
    report["redone"] = bool(np.abs(edit_uvs() - after).max() < 1e-9)
with open(out, "w") as fh:
    json.dump(report, fh)

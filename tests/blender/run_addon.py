"""Run inside Blender (background): install bemap's add-on from a zip, unwrap, report JSON.

    blender -b --factory-startup --python run_addon.py -- ZIP CASE OUT.json [MESH.npz]

CASE: "lion" and "quads" (unwrap the mesh of MESH.npz, every face, with the method in
$BEMAP_METHOD, default BALANCED; write the corner UVs),
"sphere" (a UV sphere: refused without seams, then unwrapped along a marked meridian, then
undone in one step and redone), "suzanne" (Blender's monkey, refused with its two eye
sockets, then a seam joins them; with a second object, a seamed sphere, every island of
both unwrapped in one call and packed; nothing selected cancels; a pinned island is left
alone), "render" (the Lion unwrapped, rendered with a checker image
through the UVs),
"pip" (the preferences' pip requirement set to MESH.npz's place, the argument after OUT;
the Install button pressed; a grid unwrapped with the bemap it installed).
"""

import json
import os
import sys
import time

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
try:    # a bare zip (no environment) gets numpy from the Install button, in case "pip"
    import numpy as np
except ImportError:
    np = None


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


def run_op(select=True, **kw):
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT" if select else "DESELECT")
    try:
        res = bpy.ops.uv.bemap_unwrap_disk(**kw)
    except RuntimeError as exc:   # an operator that reports an error raises in background
        res = {"ERROR: " + str(exc).splitlines()[0]}
    bpy.ops.object.mode_set(mode="OBJECT")
    return sorted(res)


def addon_reports():
    import bemap_unwrap

    return [list(r) for r in bemap_unwrap.LAST_REPORTS]


def mark_meridian(me):
    """A seam along one meridian of a UV sphere, pole to pole (x = 0, y > 0)."""
    co = np.array([v.co for v in me.vertices])
    on = (np.abs(co[:, 0]) < 1e-6) & (co[:, 1] >= -1e-6)
    poles = np.abs(np.abs(co[:, 2]) - np.abs(co[:, 2]).max()) < 1e-6
    for e in me.edges:
        a, b = e.vertices
        e.use_seam = bool((on[a] or poles[a]) and (on[b] or poles[b]))
    return int(sum(e.use_seam for e in me.edges))


def loop_triangles(me):
    me.calc_loop_triangles()
    lt = np.empty(len(me.loop_triangles) * 3, np.int64)
    me.loop_triangles.foreach_get("loops", lt)
    return lt.reshape(-1, 3)


def seam_between_eyes(me):
    """Suzanne's head has two eye sockets (two borders): a seam along the shortest edge
    path from one socket's rim to the other's joins them into one border."""
    import collections

    import bmesh

    bm = bmesh.new()
    bm.from_mesh(me)
    bm.verts.ensure_lookup_table()
    # the head: the largest part; its border edges form the two sockets
    parts, seen = [], set()
    for v in bm.verts:
        if v.index in seen:
            continue
        stack, part = [v], []
        seen.add(v.index)
        while stack:
            u = stack.pop()
            part.append(u.index)
            for e in u.link_edges:
                w = e.other_vert(u)
                if w.index not in seen:
                    seen.add(w.index)
                    stack.append(w)
        parts.append(part)
    head = set(max(parts, key=len))
    rim = [e for e in bm.edges if e.is_boundary and e.verts[0].index in head]
    # split the rim into its two loops by connectivity
    adj = collections.defaultdict(set)
    for e in rim:
        a, b = (v.index for v in e.verts)
        adj[a].add(b)
        adj[b].add(a)
    first = next(iter(adj))
    loop_a, stack = {first}, [first]
    while stack:
        for w in adj[stack.pop()]:
            if w not in loop_a:
                loop_a.add(w)
                stack.append(w)
    loop_b = set(adj) - loop_a
    # breadth-first from loop a to loop b over the head's edges
    prev = {v: None for v in loop_a}
    queue = collections.deque(loop_a)
    end = None
    while queue:
        u = queue.popleft()
        if u in loop_b:
            end = u
            break
        for e in bm.verts[u].link_edges:
            w = e.other_vert(bm.verts[u]).index
            if w not in prev:
                prev[w] = u
                queue.append(w)
    path = []
    while end is not None:
        path.append(end)
        end = prev[end]
    marked = 0
    for e in bm.edges:
        a, b = (v.index for v in e.verts)
        if any({a, b} == {path[i], path[i + 1]} for i in range(len(path) - 1)):
            e.seam = True
            marked += 1
    bm.to_mesh(me)
    bm.free()
    me.update()
    return marked


if case in ("lion", "quads", "render"):
    d = np.load(argv[3])
    V, F = d["vertices"], d["faces"]
    polys = [list(p[p >= 0]) for p in F]
    obj = make_object(V, polys)
    before = state(obj.data)
    cpu, wall = time.process_time(), time.perf_counter()
    report["result"] = run_op(method=os.environ.get("BEMAP_METHOD", "BALANCED"))
    report["first_call"] = {"cpu_s": time.process_time() - cpu,
                            "wall_s": time.perf_counter() - wall}
    if os.environ.get("BEMAP_TIME_AGAIN"):   # bench/blender_first_call.py: the same call again
        cpu, wall = time.process_time(), time.perf_counter()
        run_op(method=os.environ.get("BEMAP_METHOD", "BALANCED"))
        report["second_call"] = {"cpu_s": time.process_time() - cpu,
                                 "wall_s": time.perf_counter() - wall}
    after = state(obj.data)
    report["unchanged"] = bool(np.array_equal(before[0], after[0]) and
                               np.array_equal(before[1], after[1]))
    report["n_polygons"] = len(obj.data.polygons)
    uv = corner_uvs(obj.data)
    report["corner_vertex"] = after[0].tolist()
    report["corner_uv"] = uv.tolist()
    report["loop_triangles"] = loop_triangles(obj.data).tolist()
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
    import numpy as np

    import bemap

    report["bemap_file"] = bemap.__file__
    from bemap.solvers.sparse import available_backends

    report["backends"] = available_backends()
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=8, y_subdivisions=8)
    report["result"] = run_op(method="CONFORMAL")
    report["uv"] = corner_uvs(bpy.context.active_object.data).tolist()
elif case == "suzanne":   # head and two eyes, one seam, every island in one call, packed
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.active_object
    me = obj.data
    report["refused_before_seam"] = run_op(method="CONFORMAL")
    report["reports_before_seam"] = addon_reports()
    report["seams"] = seam_between_eyes(me)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=12, ring_count=6, location=(4, 0, 0))
    other = bpy.context.active_object
    mark_meridian(other.data)           # a meridian seam opens the second object
    obj.select_set(True)
    other.select_set(True)
    bpy.context.view_layer.objects.active = obj
    before = state(me)
    report["nothing_selected"] = run_op(select=False, method="CONFORMAL")
    report["reports_nothing"] = addon_reports()
    report["result"] = run_op(method="CONFORMAL", margin=0.02)
    report["reports"] = addon_reports()
    after = state(me)
    report["unchanged"] = bool(np.array_equal(before[0], after[0]) and
                               np.array_equal(before[1], after[1]))
    for key, o in (("suzanne", obj), ("sphere", other)):
        report[key] = {"corner_vertex": state(o.data)[0].tolist(),
                       "corner_uv": corner_uvs(o.data).tolist(),
                       "loop_triangles": loop_triangles(o.data).tolist()}
    # pins: the first corner's island pinned, unwrapped again: left alone, the report says so
    layer = me.uv_layers.active
    pins = np.zeros(len(me.loops), bool)
    pins[0] = True
    layer.data.foreach_set("pin_uv", pins)
    uv_before = corner_uvs(me)
    report["pinned_result"] = run_op(method="CONFORMAL")
    report["pinned_reports"] = addon_reports()
    report["pinned_corner_kept"] = bool(np.abs(corner_uvs(me)[0] - uv_before[0]).max() < 1e-9)
elif case == "small":     # islands too small for bemap's maps, as artists select them
    out_small = {}
    for name, make in (("pyramid", lambda: bpy.ops.mesh.primitive_cone_add(vertices=4)),
                       ("cap", lambda: bpy.ops.mesh.primitive_cylinder_add(vertices=256)),
                       ("strip", lambda: bpy.ops.mesh.primitive_grid_add(x_subdivisions=12,
                                                                       y_subdivisions=1))):
        for o in list(bpy.data.objects):
            bpy.data.objects.remove(o)
        make()
        o = bpy.context.active_object
        me = o.data
        if name in ("cap", "pyramid"):   # the 256-gon on top; the cone's four sides
            import bmesh

            bpy.ops.object.mode_set(mode="EDIT")
            bm = bmesh.from_edit_mesh(me)
            for f in bm.faces:
                f.select_set(False)
            for f in bm.faces:
                keep = (len(f.verts) == 256 and f.calc_center_median().z > 0) \
                    if name == "cap" else len(f.verts) == 3
                f.select_set(keep)
            bm.select_flush(True)
            chosen = [f.index for f in bm.faces if f.select]
            bmesh.update_edit_mesh(me)
            try:
                res = sorted(bpy.ops.uv.bemap_unwrap_disk(method="BALANCED"))
            except RuntimeError as exc:
                res = ["ERROR: " + str(exc).splitlines()[0]]
            bpy.ops.object.mode_set(mode="OBJECT")
        else:
            res = run_op(method="BALANCED")
            chosen = list(range(len(me.polygons)))
        me.calc_loop_triangles()
        poly = np.empty(len(me.loop_triangles), np.int64)
        me.loop_triangles.foreach_get("polygon_index", poly)
        out_small[name] = {"result": res, "reports": addon_reports(),
                           "corner_uv": corner_uvs(me).tolist(),
                           "corner_vertex": state(me)[0].tolist(),
                           "loop_triangles":
                               loop_triangles(me)[np.isin(poly, chosen)].tolist()}
    report["small"] = out_small
elif case == "sphere":
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12)
    obj = bpy.context.active_object
    me = obj.data
    report["refused"] = run_op(method="CONFORMAL")
    report["uv_after_refusal"] = corner_uvs(me).tolist()
    report["seams"] = mark_meridian(me)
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

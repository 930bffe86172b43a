"""bemap's Blender add-on: "Unwrap to Disk (bemap)" in the UV menu of Edit Mode.

This package is not imported by bemap: it is the add-on itself, zipped by
``bemap blender-addon -o bemap_addon.zip`` and installed in Blender (Edit > Preferences >
Add-ons > Install). It imports bemap only when it runs, from Blender's own Python or from
the environment folder set in its preferences.

The operator maps the selected faces (all faces when none is selected) to the disk:
seams the artist marked are cut first; quads and n-gons go through a triangulated copy
and the UVs come back to the original face corners, so the mesh itself is untouched.
"""

# no `from __future__ import annotations`: Blender reads the properties from the classes'
# annotations, which must be evaluated
import os
import sys
import time

import bpy

bl_info = {
    "name": "bemap: unwrap to disk",
    "author": "bemap",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "UV Editor and 3D Viewport > Edit Mode > UV > Unwrap to Disk (bemap)",
    "description": "Balanced energy minimization disk maps (conformal, balanced, equiareal)",
    "category": "UV",
}

#: the folders of the environment the zip was made from (`bemap blender-addon`), joined
#: by os.pathsep: bemap's own and its dependencies' site-packages
DEFAULT_SITE = ""

#: what the preferences' Install button hands to pip (`bemap blender-addon --requirement`):
#: this bemap's version, or the folder of the checkout the zip was made from
DEFAULT_REQUIREMENT = "bemap"


def _prefs():
    return bpy.context.preferences.addons[__package__].preferences


def _modules_folder(create=False):
    """Blender's user modules folder, where the Install button puts bemap (on sys.path)."""
    folder = bpy.utils.user_resource("SCRIPTS", path="modules", create=create)
    if folder and os.path.isdir(folder) and folder not in sys.path:
        sys.path.append(folder)
    return folder


def _blender_python():
    """The interpreter Blender runs: sys.executable is not it in every build (Debian's
    Blender reports the first python3.X on PATH), the one beside Blender's prefix is."""
    v = sys.version_info
    for name in (f"python{v.major}.{v.minor}", f"python{v.major}", "python.exe"):
        candidate = os.path.join(sys.prefix, "bin", name)
        if os.path.isfile(candidate):
            return candidate
    return sys.executable


def _pip_command(requirement, target):
    """The pip command line of the Install button: `requirement` is what pip installs
    (a name, a version, a folder or a wheel, with pip's own options if wanted)."""
    import shlex

    return [_blender_python(), "-m", "pip", "install", "--upgrade", "--target", target,
            *shlex.split(requirement)]


def _last_line(text):
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("ERROR")]
    return (errors or lines or ["no output"])[-1][:200]


def _import_bemap():
    """bemap, from Blender's Python or the preferences' folder; None and a reason if not."""
    _modules_folder()
    folders = [f for f in _prefs().site_packages.strip().split(os.pathsep) if f]
    for folder in folders:
        if folder not in sys.path:
            sys.path.append(folder)
    try:
        import bemap

        return bemap, ""
    except ImportError as exc:
        where = f" or in {os.pathsep.join(folders)}" if folders else ""
        return None, (f"bemap does not import in Blender's Python{where} ({exc}); press "
                      "'Install bemap with pip' in the add-on's preferences, or set its 'bemap "
                      "environment' to the site-packages folder of a Python "
                      f"{sys.version_info.major}.{sys.version_info.minor} environment where "
                      "bemap is installed")


def _advice(exc) -> str:
    """One line for the status bar: what is wrong with the selection and what to do in
    Blender (bemap's own messages name its command-line options)."""
    msg = str(exc).splitlines()[0]
    kind = type(exc).__name__
    if kind == "NotADiskError" and "closed" in msg:
        return ("the selection is a closed surface: mark a seam that opens it into a disk "
                "(Edge > Mark Seam), or select fewer faces")
    if kind in ("NotADiskError", "MultipleBoundariesError"):
        return (f"the selection is not one disk ({msg.split(';')[0]}): select faces that "
                "form one patch with one border, or mark seams that cut it into one")
    return f"{msg.split(';')[0]}: select fewer faces, or fix the mesh (Mesh > Clean Up)"


class BemapPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    site_packages: bpy.props.StringProperty(
        name="bemap environment", subtype="DIR_PATH", default=DEFAULT_SITE,
        description="site-packages folders where bemap and its dependencies are installed "
                    "(the same Python version as Blender's), separated by the path "
                    "separator; empty: Blender's own Python")

    requirement: bpy.props.StringProperty(
        name="pip requirement", default=DEFAULT_REQUIREMENT,
        description="what 'Install bemap with pip' installs into Blender's user modules "
                    "folder: a name with a version, a folder or a wheel, and pip options "
                    "if needed")

    def draw(self, context):
        layout = self.layout
        bemap, why = _import_bemap()
        if bemap is None:
            layout.label(text=why[:160], icon="ERROR")
        else:
            layout.label(text=f"bemap {bemap.__version__} imports from {bemap.__file__}",
                         icon="CHECKMARK")
        box = layout.box()
        box.label(text="Use an existing environment:")
        box.prop(self, "site_packages")
        box = layout.box()
        box.label(text=f"Or install into Blender's Python ({_blender_python()}), "
                       f"folder {_modules_folder() or 'scripts/modules'}:")
        box.prop(self, "requirement")
        box.operator(BEMAP_OT_install_with_pip.bl_idname, icon="IMPORT")


class BEMAP_OT_install_with_pip(bpy.types.Operator):  # noqa: N801 - Blender's naming
    """Install bemap and its dependencies with pip into Blender's user modules folder
    (minutes: numpy, scipy and the MKL solver are downloaded; Blender waits)"""

    bl_idname = "bemap.install_with_pip"
    bl_label = "Install bemap with pip"

    def execute(self, context):
        import importlib
        import subprocess

        prefs = _prefs()
        target = _modules_folder(create=True)
        python = _blender_python()
        check = subprocess.run([python, "-m", "pip", "--version"], capture_output=True,
                               text=True)
        if check.returncode != 0:           # the documented way: bootstrap pip first
            subprocess.run([python, "-m", "ensurepip", "--upgrade"], capture_output=True,
                           text=True)
            check = subprocess.run([python, "-m", "pip", "--version"], capture_output=True,
                                   text=True)
        if check.returncode != 0:
            self.report({"ERROR"}, f"Blender's Python ({python}) has no pip and ensurepip "
                        "failed: install pip for it (Debian: apt install python3-pip), or set "
                        "'bemap environment' to an environment where bemap is installed")
            return {"CANCELLED"}
        cmd = _pip_command(prefs.requirement, target)
        context.window_manager.progress_begin(0, 1)
        try:
            res = subprocess.run(cmd, capture_output=True, text=True)
        finally:
            context.window_manager.progress_end()
        if res.returncode != 0:
            self.report({"ERROR"}, f"pip could not install {prefs.requirement!r}: "
                        f"{_last_line(res.stderr or res.stdout)}")
            return {"CANCELLED"}
        importlib.invalidate_caches()
        for name in [m for m in sys.modules if m == "bemap" or m.startswith("bemap.")]:
            del sys.modules[name]           # a bemap that failed to import before
        bemap, why = _import_bemap()
        if bemap is None:
            self.report({"ERROR"}, f"pip installed {prefs.requirement!r} into {target}, "
                        f"but {why}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"bemap {bemap.__version__} installed into {target}")
        return {"FINISHED"}


def _corner_vertices(loop_vert, loop_edge, loop_face, loop_start, loop_total, selected, seam):
    """(c,) a split-vertex label per corner of the selected faces (-1 elsewhere), and their
    count: corners of one vertex are the same vertex unless a seam, or the selection's
    edge, lies between them."""
    import numpy as np
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    corners = np.flatnonzero(selected[loop_face])
    nxt = np.arange(len(loop_vert)) + 1
    ends = loop_start + loop_total
    nxt[ends - 1] = loop_start                       # the corner after the last is the first
    # each edge's two corners (one per face), across non-seam edges between selected faces
    e = loop_edge[corners]
    order = np.argsort(e, kind="stable")
    ce, cs = e[order], corners[order]
    pair = np.flatnonzero(ce[1:] == ce[:-1])
    a, b = cs[pair], cs[pair + 1]
    ok = ~seam[ce[pair]]
    a, b = a[ok], b[ok]
    # a goes v -> w in its face, b goes w -> v: corners at v are a and next(b), at w next(a), b
    rows = np.concatenate([a, nxt[a]])
    cols = np.concatenate([nxt[b], b])
    n = len(loop_vert)
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, label = connected_components(g, directed=False)
    # numbered in the mesh's own vertex order (a vertex split by a seam: its pieces in turn),
    # so a selection without seams maps its vertices in the order the artist has them
    key = loop_vert[corners] * (int(label.max()) + 1) + label[corners]
    used, local = np.unique(key, return_inverse=True)
    out = np.full(n, -1, dtype=np.int64)
    out[corners] = local
    return out, len(used)


class BEMAP_OT_unwrap_disk(bpy.types.Operator):  # noqa: N801 - Blender's naming
    """Map the selected faces to the unit disk with bemap (seams cut first)"""

    bl_idname = "uv.bemap_unwrap_disk"
    bl_label = "Unwrap to Disk (bemap)"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 - Blender's API

    method: bpy.props.EnumProperty(
        name="Method", default="BALANCED",
        items=[("BALANCED", "Balanced (auto beta*)", "beta* by golden-section search"),
               ("BALANCED_FIXED", "Balanced (fixed beta)", "the balance you choose"),
               ("CONFORMAL", "Conformal", "angles kept (beta = 0)"),
               ("EQUIAREAL", "Equiareal", "areas kept (beta = 1)")])
    beta: bpy.props.FloatProperty(name="Beta", default=0.5, min=0.0, max=1.0,
                                  description="with 'Balanced (fixed beta)'")
    placement: bpy.props.EnumProperty(
        name="Placement", default="TEXTURE",
        items=[("TEXTURE", "Texture space", "the disk in [0, 1]^2: (x + 1) / 2"),
               ("DISK", "Unit disk", "the disk itself, in [-1, 1]^2")])
    uv_layer: bpy.props.StringProperty(
        name="UV map", default="",
        description="the UV map to write (empty: the active one; a new name makes it)")

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH" and context.mode == "EDIT_MESH"

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "method")
        if self.method == "BALANCED_FIXED":
            layout.prop(self, "beta")
        layout.prop(self, "placement")
        layout.prop(self, "uv_layer")

    def execute(self, context):
        bemap, why = _import_bemap()
        if bemap is None:
            self.report({"ERROR"}, why)
            return {"CANCELLED"}
        import numpy as np

        obj = context.active_object
        bpy.ops.object.mode_set(mode="OBJECT")      # flush the edit mesh to obj.data
        try:
            return self._unwrap(context, obj, bemap, np)
        finally:
            bpy.ops.object.mode_set(mode="EDIT")

    def _unwrap(self, context, obj, bemap, np):
        me = obj.data
        nv, nl, nf, ne = len(me.vertices), len(me.loops), len(me.polygons), len(me.edges)
        co = np.empty(nv * 3)
        me.vertices.foreach_get("co", co)
        loop_vert, loop_edge = np.empty(nl, np.int64), np.empty(nl, np.int64)
        me.loops.foreach_get("vertex_index", loop_vert)
        me.loops.foreach_get("edge_index", loop_edge)
        loop_start, loop_total = np.empty(nf, np.int64), np.empty(nf, np.int64)
        me.polygons.foreach_get("loop_start", loop_start)
        me.polygons.foreach_get("loop_total", loop_total)
        selected = np.empty(nf, bool)
        me.polygons.foreach_get("select", selected)
        if not selected.any():
            selected[:] = True
        seam = np.empty(ne, bool)
        me.edges.foreach_get("use_seam", seam)
        loop_face = np.repeat(np.arange(nf), loop_total)
        label, n_split = _corner_vertices(loop_vert, loop_edge, loop_face, loop_start,
                                          loop_total, selected, seam)
        # a fan per selected polygon, over the split vertices
        faces_sel = np.flatnonzero(selected)
        k = loop_total[faces_sel]
        tri_face = np.repeat(faces_sel, k - 2)
        j = np.arange(len(tri_face)) - np.repeat(np.cumsum(k - 2) - (k - 2), k - 2)
        first = loop_start[tri_face]
        tris = np.column_stack([first, first + 1 + j, first + 2 + j])
        V = np.empty((n_split, 3))
        corners = np.flatnonzero(label >= 0)
        V[label[corners]] = co.reshape(-1, 3)[loop_vert[corners]]
        try:
            mesh = bemap.TriMesh(V, label[tris])
            t0 = time.perf_counter()
            wm = context.window_manager
            wm.progress_begin(0, 30)
            calls = []

            def progress(ev):
                calls.append(ev)
                wm.progress_update(min(len(calls), 30))

            if self.method == "BALANCED":
                result = bemap.balanced_disk_map(mesh, callback=progress)
            elif self.method == "BALANCED_FIXED":
                result = bemap.balanced_disk_map(mesh, beta=float(self.beta))
            elif self.method == "CONFORMAL":
                result = bemap.conformal_disk_map(mesh)
            else:
                result = bemap.equiareal_disk_map(mesh)
            wm.progress_end()
        except bemap.BemapError as exc:
            context.window_manager.progress_end()
            self.report({"ERROR"}, _advice(exc))
            return {"CANCELLED"}
        seconds = time.perf_counter() - t0
        uv = result.uv if self.placement == "DISK" else (result.uv + 1.0) / 2.0
        layer = self._layer(me)
        data = np.empty(nl * 2)
        layer.data.foreach_get("uv", data)
        data = data.reshape(-1, 2)
        data[corners] = uv[label[corners]]
        layer.data.foreach_set("uv", data.ravel())
        me.update()
        s = bemap.distortion_summary(mesh, result.uv)
        beta = "" if result.beta is None else f"beta = {result.beta:.4f}, "
        self.report({"INFO"}, f"bemap {result.method} map: {beta}angle distortion mean "
                              f"{s['angle_mean']:.3f} deg, area ratio SD {s['area_sd']:.4f}, "
                              f"{s['folds']} folds, {seconds:.2f} s")
        return {"FINISHED"}

    def _layer(self, me):
        name = self.uv_layer.strip()
        if name:
            layer = me.uv_layers.get(name) or me.uv_layers.new(name=name)
        else:
            layer = me.uv_layers.active or me.uv_layers.new(name="bemap")
        me.uv_layers.active = layer
        return layer


def _menu(self, context):
    self.layout.separator()
    self.layout.operator(BEMAP_OT_unwrap_disk.bl_idname)


_CLASSES = (BEMAP_OT_install_with_pip, BemapPreferences, BEMAP_OT_unwrap_disk)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_uv_map.append(_menu)
    bpy.types.IMAGE_MT_uvs_unwrap.append(_menu)


def unregister():
    bpy.types.IMAGE_MT_uvs_unwrap.remove(_menu)
    bpy.types.VIEW3D_MT_uv_map.remove(_menu)
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)


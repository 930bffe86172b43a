"""bemap's Blender add-on: "Unwrap to Disk (bemap)" in the UV menu of Edit Mode.

This package is not imported by bemap: it is the add-on itself, zipped by
``bemap blender-addon -o bemap_addon.zip`` and installed in Blender (Edit > Preferences >
Add-ons > Install). It imports bemap only when it runs, from Blender's own Python or from
the environment folder set in its preferences.

The operator maps every selected island of every object in Edit Mode to its own disk (it
cancels when nothing is selected, as Blender's Unwrap does): seams the artist marked and
the selection's border cut first; quads and n-gons go through Blender's own triangulation
and the UVs come back to the original face corners, so the mesh itself is untouched. The
islands are then scaled by surface area and packed by Blender's packer. An island with
pinned UVs is left alone (bemap maps a whole island, it cannot keep pins), and the report
says so. From the UI the maps run in a worker thread, with progress; Esc cancels.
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


#: artist-level advice per kind of bemap error (bemap's own messages name its command line)
_ADVICE = {
    "closed": "is a closed surface: mark a seam that opens it into a disk (Edge > Mark Seam)",
    "loops": "has {n} borders (holes): mark seams that join each hole to the outer border, "
             "or fill the holes (Face > Grid Fill)",
    "handles": "has a handle (a tunnel through it): mark a seam across the handle",
    "small": "is too small to map to a disk (it needs at least three inner vertices): "
             "select more faces around it, or subdivide it (Edge > Subdivide)",
    "edge": "has an edge shared by more than two faces: Select > Select All by Trait > Non "
            "Manifold, and fix or separate those faces",
    "pinched": "has a vertex where two parts touch at a point: mark a seam through it, or "
               "separate the parts",
    "area": "has faces of zero area: Mesh > Clean Up > Degenerate Dissolve",
    "orient": "has faces facing the other way: Mesh > Normals > Recalculate Outside",
}


def _advice(exc) -> str:
    """What is wrong with an island, and what to do in Blender (bemap's messages name its
    command-line options and the paper's definitions)."""
    import re

    msg = str(exc).splitlines()[0]
    kind = type(exc).__name__
    if kind == "NotADiskError" and "closed" in msg:
        return _ADVICE["closed"]
    if kind == "MultipleBoundariesError":
        m = re.search(r"found (\d+) with", msg)
        return _ADVICE["loops"].format(n=m.group(1) if m else "several")
    if kind == "NotADiskError" and "handle" in msg:
        return _ADVICE["handles"]
    if kind == "NotWellConditionedError" or "Definition 3.1" in msg:
        return _ADVICE["small"]
    if kind == "NonManifoldError":
        return _ADVICE["pinched" if "pinched" in msg else "edge"]
    if kind == "DegenerateMeshError":
        return _ADVICE["area"]
    if kind == "OrientationError":
        return _ADVICE["orient"]
    return f"could not be mapped ({msg.split(';')[0]})"


def _solver_line(bemap):
    """Which sparse solver bemap will use here, for the preferences."""
    from bemap.solvers.sparse import available_backends

    if "pardiso" in available_backends():
        return "solver: PARDISO (Intel MKL)", "CHECKMARK"
    return ("solver: SciPy (MKL's runtime was not found: maps are correct, 2-5x slower)",
            "INFO")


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
            line, icon = _solver_line(bemap)
            layout.label(text=line, icon=icon)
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
        line, _ = _solver_line(bemap)
        self.report({"INFO"}, f"bemap {bemap.__version__} installed into {target}; {line}")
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


class _CancelledError(Exception):
    """Raised from bemap's progress callback when the artist presses Esc."""


def _read_selection(obj, np):
    """The selected faces of `obj` cut along its seams and the selection's border, as
    islands: each a list of (vertices, triangles, corners, label) for bemap. Blender's own
    triangulation (loop triangles) splits the polygons, as its unwrap does."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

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
        return []
    seam = np.empty(ne, bool)
    me.edges.foreach_get("use_seam", seam)
    pins = np.zeros(nl, bool)
    if me.uv_layers.active is not None:
        me.uv_layers.active.data.foreach_get("pin_uv", pins)
    loop_face = np.repeat(np.arange(nf), loop_total)
    label, n_split = _corner_vertices(loop_vert, loop_edge, loop_face, loop_start,
                                      loop_total, selected, seam)
    me.calc_loop_triangles()
    nt = len(me.loop_triangles)
    lt = np.empty(nt * 3, np.int64)
    me.loop_triangles.foreach_get("loops", lt)
    lt_poly = np.empty(nt, np.int64)
    me.loop_triangles.foreach_get("polygon_index", lt_poly)
    tris = lt.reshape(-1, 3)[selected[lt_poly]]
    F = label[tris]
    V = np.empty((n_split, 3))
    corners = np.flatnonzero(label >= 0)
    V[label[corners]] = co.reshape(-1, 3)[loop_vert[corners]]
    # islands: the split surface's connected pieces
    rows = np.concatenate([F[:, 0], F[:, 1]])
    cols = np.concatenate([F[:, 1], F[:, 2]])
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_split, n_split))
    _, piece = connected_components(g, directed=False)
    out = []
    for k in np.unique(piece[F[:, 0]]):   # a loop over islands (allowed)
        faces = F[piece[F[:, 0]] == k]
        verts = np.unique(faces)
        mine = corners[np.isin(label[corners], verts)]
        out.append({"object": obj.name, "vertices": V[verts],
                    "faces": np.searchsorted(verts, faces), "corners": mine,
                    "local": np.searchsorted(verts, label[mine]),
                    "pinned": bool(pins[mine].any())})
    return out


def _map_islands(bemap, islands, method, beta, state):
    """Map every island that is not pinned (in a worker thread: numpy only, no bpy).
    Writes into each island ``uv``, ``error`` or ``warnings``; stops at a cancel."""
    import warnings

    for i, isl in enumerate(islands):
        state["island"] = i
        if state.get("cancel"):
            return
        if isl["pinned"]:
            continue

        def progress(ev):
            state["evaluations"] = state.get("evaluations", 0) + 1
            if state.get("cancel"):
                raise _CancelledError

        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                mesh = bemap.TriMesh(isl["vertices"], isl["faces"])
                if method == "BALANCED":
                    r = bemap.balanced_disk_map(mesh, callback=progress)
                elif method == "BALANCED_FIXED":
                    r = bemap.balanced_disk_map(mesh, beta=beta)
                elif method == "CONFORMAL":
                    r = bemap.conformal_disk_map(mesh)
                else:
                    r = bemap.equiareal_disk_map(mesh)
            isl["uv"] = r.uv
            isl["summary"] = bemap.distortion_summary(mesh, r.uv)
            isl["beta"] = r.beta
            isl["warnings"] = [w for w in caught if type(w.message).__name__ in
                               ("BetaAtBoundWarning", "FoldoverWarning")]
        except _CancelledError:
            state["cancel"] = True
            return
        except bemap.BemapError as exc:
            if "Definition 3.1 iii" not in str(exc):
                isl["error"] = _advice(exc)
                continue
            from bemap.parameterization.tutte import tutte_disk_map

            try:    # too few inner vertices for bemap: Tutte's embedding, which never folds
                mesh = bemap.TriMesh(isl["vertices"], isl["faces"])
                isl["uv"] = tutte_disk_map(mesh)
            except bemap.BemapError as exc2:
                isl["error"] = _advice(exc2)
                continue
            isl["summary"] = bemap.distortion_summary(mesh, isl["uv"])
            isl["beta"] = None
            isl["warnings"] = []
            isl["note"] = ("too small for bemap's maps (fewer than three inner vertices): "
                           "laid out by Tutte's embedding, border on the circle")
    state["island"] = len(islands)


#: the reports of the last unwrap, (level, text) pairs, for scripts (the UI shows them)
LAST_REPORTS = []


class BEMAP_OT_unwrap_disk(bpy.types.Operator):  # noqa: N801 - Blender's naming
    """Map every selected island of every object in Edit Mode to a disk with bemap (seams
    cut first), then pack the islands with Blender's packer (Esc cancels)"""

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
    pack: bpy.props.BoolProperty(
        name="Pack islands", default=True,
        description="scale the islands by their surface area and pack them into the UV "
                    "square with Blender's packer; off: each disk fills the square")
    margin: bpy.props.FloatProperty(name="Margin", default=0.01, min=0.0, max=0.25,
                                    description="space between packed islands")
    placement: bpy.props.EnumProperty(
        name="Placement", default="TEXTURE",
        items=[("TEXTURE", "Texture space", "the disk in [0, 1]^2: (x + 1) / 2"),
               ("DISK", "Unit disk", "the disk itself, in [-1, 1]^2 (not packed)")])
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
        if self.placement == "TEXTURE":
            layout.prop(self, "pack")
            if self.pack:
                layout.prop(self, "margin")
        layout.prop(self, "uv_layer")

    # -- the steps shared by execute (scripts, redo) and the modal run (the UI) --

    def _say(self, level, text):
        LAST_REPORTS.append((level, text))
        self.report({level}, text)

    def _prepare(self, context):
        LAST_REPORTS.clear()
        bemap, why = _import_bemap()
        if bemap is None:
            self._say("ERROR", why)
            return None
        import numpy as np

        objects = [o for o in (context.objects_in_mode_unique_data or [context.active_object])
                   if o.type == "MESH"]
        bpy.ops.object.mode_set(mode="OBJECT")      # flush the edit meshes to their data
        try:
            islands = [isl for o in objects for isl in _read_selection(o, np)]
        finally:
            bpy.ops.object.mode_set(mode="EDIT")
        if not islands:
            self._say("WARNING", "nothing is selected: select the faces to unwrap")
            return None
        self._bemap, self._np, self._islands = bemap, np, islands
        self._objects = objects
        self._state = {"island": 0}
        self._t0 = time.perf_counter()
        return islands

    def _finish(self, context):
        np = self._np
        islands, state = self._islands, self._state
        if state.get("cancel"):
            self._say("WARNING", "unwrap cancelled: the UVs are as they were")
            return {"CANCELLED"}
        done = [i for i in islands if "uv" in i]
        if not done:
            first = next((i for i in islands if "error" in i or i["pinned"]), islands[0])
            self._say("ERROR", self._why_left(first))
            return {"CANCELLED"}
        bpy.ops.object.mode_set(mode="OBJECT")
        try:
            for obj in self._objects:
                mine = [i for i in done if i["object"] == obj.name]
                me = obj.data
                layer = self._layer(me)
                nl = len(me.loops)
                data = np.empty(nl * 2)
                layer.data.foreach_get("uv", data)
                data = data.reshape(-1, 2)
                sel = np.zeros(nl, bool)
                for isl in mine:
                    uv = isl["uv"] if self.placement == "DISK" else (isl["uv"] + 1.0) / 2.0
                    data[isl["corners"]] = uv[isl["local"]]
                    sel[isl["corners"]] = True
                layer.data.foreach_set("uv", data.ravel())
                layer.data.foreach_set("select", sel)   # what the packer packs
                me.update()
        finally:
            bpy.ops.object.mode_set(mode="EDIT")
        packed = ""
        if self.pack and self.placement == "TEXTURE" and len(done) > 1:
            bpy.ops.uv.average_islands_scale()
            bpy.ops.uv.pack_islands(margin=self.margin)
            packed = f" and packed (margin {self.margin:g})"
        w = np.array([i["summary"]["angle_mean"] for i in done])
        area = np.array([float(np.linalg.norm(np.cross(
            i["vertices"][i["faces"][:, 1]] - i["vertices"][i["faces"][:, 0]],
            i["vertices"][i["faces"][:, 2]] - i["vertices"][i["faces"][:, 0]]), axis=1).sum())
            for i in done])
        sd = np.array([i["summary"]["area_sd"] for i in done])
        folds = sum(i["summary"]["folds"] for i in done)
        betas = sorted({round(i["beta"], 3) for i in done if i["beta"] is not None}) \
            if self.method == "BALANCED" else []
        beta = f"beta* {', '.join(map(str, betas[:4]))}; " if betas else ""
        n_obj = len({i["object"] for i in done})
        self._say("INFO", f"bemap {self.method.lower().replace('_fixed', '')}: "
                              f"{len(done)} island{'s' if len(done) != 1 else ''} on {n_obj} "
                              f"object{'s' if n_obj != 1 else ''} unwrapped{packed}; {beta}"
                              f"angle distortion mean {np.average(w, weights=area):.2f} deg, "
                              f"area ratio SD {np.average(sd, weights=area):.3f}, {folds} "
                              f"flipped faces, {time.perf_counter() - self._t0:.1f} s")
        for isl in islands:
            if "uv" not in isl:
                self._say("WARNING", self._why_left(isl))
            if "note" in isl:
                self._say("INFO", f"{isl['object']}, island of {len(isl['faces'])} faces: "
                                  f"{isl['note']}")
            for w_ in isl.get("warnings", []):
                kind = type(w_.message).__name__
                text = ("no balance of angles and areas was found: the map is the "
                        "conformal (or equiareal) one; pick 'Balanced (fixed beta)' to "
                        "choose one") if kind == "BetaAtBoundWarning" else \
                    str(w_.message).split(";")[0]
                self._say("WARNING", f"{isl['object']}, island of {len(isl['faces'])} "
                                         f"faces: {text}")
        return {"FINISHED"}

    @staticmethod
    def _why_left(isl):
        where = f"{isl['object']}: an island of {len(isl['faces'])} faces"
        if isl["pinned"]:
            return (f"{where} has pinned UVs and was left alone (bemap maps a whole island "
                    "to a disk and cannot keep pins): unpin it (UV > Unpin) to unwrap it")
        return f"{where} {isl.get('error', 'was not mapped')}; it was left alone"

    def execute(self, context):
        if self._prepare(context) is None:
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, len(self._islands))
        try:
            _map_islands(self._bemap, self._islands, self.method, float(self.beta),
                         self._state)
        finally:
            wm.progress_end()
        return self._finish(context)

    def invoke(self, context, event):
        import threading

        if self._prepare(context) is None:
            return {"CANCELLED"}
        self._thread = threading.Thread(
            target=_map_islands, daemon=True,
            args=(self._bemap, self._islands, self.method, float(self.beta), self._state))
        self._thread.start()
        wm = context.window_manager
        wm.progress_begin(0, len(self._islands))
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        wm = context.window_manager
        if event.type == "ESC":
            self._state["cancel"] = True
        if event.type == "TIMER":
            wm.progress_update(self._state.get("island", 0))
            if context.area is not None:
                context.area.header_text_set(
                    f"bemap: island {self._state.get('island', 0) + 1} of "
                    f"{len(self._islands)} (Esc cancels)")
        if self._thread.is_alive():
            # the mesh must not change under the maps: other input waits (Esc is handled
            # above; the map stops at its next evaluation)
            return {"RUNNING_MODAL"}
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        if context.area is not None:
            context.area.header_text_set(None)
        return self._finish(context)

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


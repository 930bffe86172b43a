"""bemap's files in the tools people open them in.

Each test runs a real tool where this machine has it (``.ci/run`` installs them all) and
skips with the reason where it does not: the Khronos glTF validator and three.js (npm,
``tests/interop``), headless Chromium, Blender, ffprobe, trimesh, plyfile and meshio.
Pages are served on 127.0.0.1 only, and each server is stopped by its own process id.
"""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bemap import balanced_disk_map, read_mesh
from bemap.io import read_uv, to_texture_space, write_glb, write_map, write_mesh
from bemap.shapes import bumpy_cap
from bemap.viz import render_mp4
from tests.conftest import shared_mesh

INTEROP = Path(__file__).resolve().parents[1] / "interop"
NODE_MODULES = INTEROP / "node_modules"
BACKGROUND = np.array([0x1E, 0x5A, 0xC8])


def _need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        pytest.skip(f"{tool} is not installed here (.ci/run installs it)")
    return path


def _need_node_module(name: str) -> None:
    _need("node")
    if not (NODE_MODULES / name).is_dir():
        pytest.skip(f"npm package {name} missing: run npm ci --prefix tests/interop")


@pytest.fixture(scope="module")
def lion(tmp_path_factory):
    """The Chinese Lion and its balanced map, written as bemap param writes them."""
    mesh = read_mesh(shared_mesh("disk/chinese_lion.ply"))
    uv = balanced_disk_map(mesh).uv
    out = tmp_path_factory.mktemp("lion")
    write_map(out / "lion.obj", mesh, uv)
    write_map(out / "lion.ply", mesh, uv)
    write_map(out / "lion64.ply", mesh, uv, double=True)
    frames = np.stack([mesh.vertices, mesh.vertices * 1.02, mesh.vertices * 0.98])
    write_glb(out / "lion.glb", mesh.faces, frames, np.arange(3) / 25)
    return mesh, uv, out


# ---- texture coordinates -------------------------------------------------------------------

def test_mesh_files_carry_texture_space_uvs_and_arrays_the_disk(lion, tmp_path):
    mesh, uv, out = lion
    for name in ("lion.obj", "lion.ply"):
        back = read_uv(out / name)
        np.testing.assert_allclose(back, uv, atol=1e-6)        # read back as the disk map
        st = read_uv(out / name, uv_space="disk")               # the file's own numbers
        assert st.min() >= 0.0 and st.max() <= 1.0, name
        np.testing.assert_allclose(st, to_texture_space(uv), atol=1e-6)
    write_map(tmp_path / "m.npy", mesh, uv)
    write_map(tmp_path / "m.csv", mesh, uv)
    assert np.load(tmp_path / "m.npy").min() < -0.99            # the unit disk itself
    np.testing.assert_allclose(read_uv(tmp_path / "m.csv"), uv, atol=1e-12)
    write_map(tmp_path / "d.obj", mesh, uv, uv_space="disk")
    np.testing.assert_allclose(read_uv(tmp_path / "d.obj"), uv, atol=1e-12)
    write_map(tmp_path / "t.npy", mesh, uv, uv_space="texture")
    np.testing.assert_allclose(read_uv(tmp_path / "t.npy"), uv, atol=1e-12)  # [0, 1]: auto


def test_ply_is_float32_with_s_t_unless_double(lion):
    _, uv, out = lion
    header = (out / "lion.ply").read_bytes()[:400].decode("ascii", "replace")
    assert "property float x" in header and "property float s" in header
    assert "property float t" in header and "property double" not in header
    header64 = (out / "lion64.ply").read_bytes()[:400].decode("ascii", "replace")
    assert "property double x" in header64 and "property double s" in header64
    np.testing.assert_allclose(read_uv(out / "lion64.ply"), uv, atol=1e-12)


@pytest.mark.parametrize("names", [("s", "t"), ("u", "v"), ("texture_u", "texture_v")])
def test_ply_uvs_are_read_whatever_the_property_names(tmp_path, names):
    mesh = bumpy_cap(rings=4)
    st = np.random.default_rng(0).uniform(0.1, 0.9, (mesh.n_vertices, 2))
    props = "".join(f"property float {n}\n" for n in ("x", "y", "z", *names))
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {mesh.n_vertices}\n{props}"
              f"element face {mesh.n_faces}\nproperty list uchar int vertex_indices\n"
              "end_header\n")
    verts = np.column_stack([mesh.vertices, st]).astype("<f4")
    faces = np.empty(mesh.n_faces, dtype=[("n", "u1"), ("i", "<i4", (3,))])
    faces["n"], faces["i"] = 3, mesh.faces
    (tmp_path / "x.ply").write_bytes(header.encode() + verts.tobytes() + faces.tobytes())
    np.testing.assert_allclose(read_uv(tmp_path / "x.ply"), 2 * st - 1, atol=1e-6)


def test_trimesh_plyfile_and_meshio_read_the_uvs(lion):
    trimesh = pytest.importorskip("trimesh", reason="pip install trimesh (in bemap[test])")
    plyfile = pytest.importorskip("plyfile", reason="pip install plyfile (in bemap[test])")
    import meshio

    _, uv, out = lion
    st = to_texture_space(uv)
    t_obj = trimesh.load(out / "lion.obj", process=False, maintain_order=True)
    np.testing.assert_allclose(t_obj.visual.uv, st, atol=1e-6)
    t_ply = trimesh.load(out / "lion.ply", process=False)
    np.testing.assert_allclose(t_ply.visual.uv, st, atol=1e-6)
    v = plyfile.PlyData.read(str(out / "lion.ply"))["vertex"]
    np.testing.assert_allclose(np.column_stack([v["s"], v["t"]]), st, atol=1e-6)
    m = meshio.read(out / "lion.ply")
    np.testing.assert_allclose(np.column_stack([m.point_data["s"], m.point_data["t"]]), st,
                               atol=1e-6)


# ---- glTF -----------------------------------------------------------------------------------

def _validate(path: Path) -> dict:
    _need_node_module("gltf-validator")
    res = subprocess.run(["node", str(INTEROP / "validate.mjs"), str(path)], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def _gltf_json(path: Path) -> dict:
    data = path.read_bytes()
    n = int.from_bytes(data[12:16], "little")
    return json.loads(data[20:20 + n])


def _check_glb(path: Path, frames: int) -> dict:
    report = _validate(path)
    issues = report["issues"]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, issues["messages"][:5]
    g = _gltf_json(path)
    prim = g["meshes"][0]["primitives"][0]
    assert "NORMAL" in prim["attributes"] and all("NORMAL" in t for t in prim["targets"])
    for mat in g["materials"]:
        pbr = mat["pbrMetallicRoughness"]
        assert pbr["metallicFactor"] == 0.0 and pbr["roughnessFactor"] < 1.0
    anim = g["animations"][0]
    times = g["accessors"][anim["samplers"][0]["input"]]
    assert times["count"] == frames == anim["extras"]["frames"]
    assert len(g["nodes"][0]["rotation"]) == 4
    return g


def test_a_map_as_glb_validates_and_reads_back_in_bemap_and_trimesh(lion, tmp_path):
    """bemap param -o MAP.glb: the surface as it stands with TEXCOORD_0 (glTF's v axis);
    the Khronos validator finds no error or warning, and bemap and trimesh read the map back
    as the OBJ's (float32)."""
    mesh, uv, _ = lion
    write_map(tmp_path / "lion.glb", mesh, uv)
    issues = _validate(tmp_path / "lion.glb")["issues"]
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, issues["messages"][:5]
    back = read_mesh(tmp_path / "lion.glb")
    assert np.array_equal(back.faces, mesh.faces)
    assert np.allclose(back.vertices, mesh.vertices, atol=1e-4)
    assert np.allclose(read_uv(tmp_path / "lion.glb"), uv, atol=1e-6)
    trimesh = pytest.importorskip("trimesh")
    tm = trimesh.load(tmp_path / "lion.glb", force="mesh", process=False)
    assert np.allclose(tm.visual.uv, (uv + 1) / 2, atol=1e-6)      # trimesh flips v back


def test_the_morph_glb_validates_with_normals_and_materials(lion):
    g = _check_glb(lion[2] / "lion.glb", 3)
    assert [m["name"] for m in g["materials"]] == ["surface"]


def test_a_mouth_backdrop_is_unlit_in_the_glb_and_validates(tmp_path):
    """The issue's streaked backdrop: the strip behind a morph's lips was lit like skin. Its
    material is unlit now (KHR_materials_unlit, declared as used); the validator is clean."""
    from bemap.applications.palette import MATERIALS
    from bemap.io import write_glb
    from bemap.shapes import bumpy_cap

    cap = bumpy_cap(8, rng=1)
    frames = np.stack([cap.vertices, cap.vertices * 1.1])
    m = cap.n_faces
    write_glb(tmp_path / "m.glb", cap.faces, frames, np.array([0.0, 1.0]),
              parts={"skin": np.arange(m - 6), "backdrop": np.arange(m - 6, m)},
              materials=MATERIALS)
    g = _check_glb(tmp_path / "m.glb", 2)
    mats = {mat["name"]: mat for mat in g["materials"]}
    assert mats["backdrop"]["extensions"] == {"KHR_materials_unlit": {}}
    assert "extensions" not in mats["skin"] and g["extensionsUsed"] == ["KHR_materials_unlit"]


def test_the_broadcast_glbs_validate_face_and_head(tmp_path, capsys):
    pytest.importorskip("pypinyin", reason="pip install 'bemap[broadcast]'")
    pytest.importorskip("pyvista", reason="pip install 'bemap[broadcast]'")
    _need_node_module("gltf-validator")
    from bemap.cli import main

    for extra, name in (([], "face"), (["--head"], "head")):
        glb = tmp_path / f"{name}.glb"
        assert main(["broadcast", "你好", "-o", str(tmp_path / f"{name}.mp4"), "--glb", str(glb),
                     "--size", "160x160", "--subtitles", "none", "--json", *extra]) == 0
        report = json.loads(capsys.readouterr().out)
        _check_glb(glb, report["frames"])
        boxes = _top_boxes(tmp_path / f"{name}.mp4")
        assert boxes.index("moov") < boxes.index("mdat"), boxes   # the broadcast streams too


def _accessor_floats(path: Path, index: int) -> np.ndarray:
    data = path.read_bytes()
    n = int.from_bytes(data[12:16], "little")
    g = json.loads(data[20:20 + n])
    a = g["accessors"][index]
    v = g["bufferViews"][a["bufferView"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a["type"]]
    return np.frombuffer(data[20 + n + 8:], np.float32, count=a["count"] * width,
                         offset=v.get("byteOffset", 0))


def _decode_glb_frame(path: Path, frame: int) -> np.ndarray:
    """The positions a glTF player shows at key `frame`: base + sum_i w_i target_i, with the
    sparse targets decoded as the spec says (zeros, then the listed rows)."""
    data = path.read_bytes()
    n = int.from_bytes(data[12:16], "little")
    g = json.loads(data[20:20 + n])
    binary = data[20 + n + 8:]
    views, accs = g["bufferViews"], g["accessors"]

    def raw(view: int, dtype, shape) -> np.ndarray:
        v = views[view]
        return np.frombuffer(binary, dtype, count=int(np.prod(shape)),
                             offset=v.get("byteOffset", 0)).reshape(shape)

    def vec3(i: int) -> np.ndarray:
        a = accs[i]
        out = np.zeros((a["count"], 3), np.float32) if "bufferView" not in a else \
            raw(a["bufferView"], np.float32, (a["count"], 3)).copy()
        sp = a.get("sparse")
        if sp:
            idx = raw(sp["indices"]["bufferView"], np.uint32, (sp["count"],))
            out[idx] = raw(sp["values"]["bufferView"], np.float32, (sp["count"], 3))
        return out

    prim = g["meshes"][0]["primitives"][0]
    X = vec3(prim["attributes"]["POSITION"]).astype(np.float64)
    sampler = g["animations"][0]["samplers"][0]
    W = raw(accs[sampler["output"]]["bufferView"], np.float32,
            (accs[sampler["input"]]["count"], len(prim["targets"])))
    for w, t in zip(W[frame], prim["targets"], strict=True):
        X += w * vec3(t["POSITION"])
    return X


def test_the_poem_glb_is_small_valid_and_shows_the_video(tmp_path, capsys):
    """The issue's measure: <= 10 MB for the 5 s poem (it was 72.8), 0 validator errors, the
    video's materials (linear colours, no lashes) and framing (a camera), and every frame
    the video's own surface."""
    pytest.importorskip("pypinyin", reason="pip install 'bemap[broadcast]'")
    pytest.importorskip("pyvista", reason="pip install 'bemap[broadcast]'")
    _need_node_module("gltf-validator")
    from bemap.applications.broadcast import make_timeline, text_to_units
    from bemap.applications.broadcast.head import (
        INTERIOR,
        HeadAnimation,
        animate_head,
        load_talking_head,
        talking_head_animation,
    )
    from bemap.applications.palette import MATERIALS
    from bemap.cli import main
    from bemap.io import srgb_to_linear

    line = "白日依山尽，黄河入海流。"
    sizes = {}
    for extra, name in (([], "face"), (["--head"], "head")):
        glb = tmp_path / f"{name}.glb"
        assert main(["broadcast", line, "-o", str(tmp_path / f"{name}.mp4"), "--glb", str(glb),
                     "--size", "160x160", "--subtitles", "none", "--json", *extra]) == 0
        report = json.loads(capsys.readouterr().out)
        sizes[name] = glb.stat().st_size
        assert sizes[name] <= 10_000_000, sizes
        g = _check_glb(glb, report["frames"])
        head = load_talking_head()
        names = [m["name"] for m in g["materials"]]
        assert "lashes" not in names and set(names) == set(head.parts) - {"lashes"}
        prims = {g["materials"][p["material"]]["name"]: p for p in g["meshes"][0]["primitives"]}
        for m in g["materials"]:
            base = m["pbrMetallicRoughness"]["baseColorFactor"][:3]
            if "COLOR_0" in prims[m["name"]]["attributes"]:   # colour per vertex: white base
                assert m["name"] in ("skin", "sclera", "iris", "pupil", *INTERIOR) \
                    and base == [1.0] * 3
                continue
            want = srgb_to_linear(np.array(MATERIALS[m["name"]].color[:3]))
            assert base == pytest.approx(list(want))
        # the lips and the eyes' soft edges: one colour array, stored once; the inside of
        # the mouth, darker with depth, another
        assert len({prims[p]["attributes"]["COLOR_0"]
                    for p in ("skin", "sclera", "iris", "pupil")}) == 1
        assert len({prims[p]["attributes"]["COLOR_0"] for p in INTERIOR}) == 1
        assert g["meshes"][0]["extras"]["targetNames"] == list(head.model_names)
        (cam,) = g["cameras"]
        assert cam["perspective"]["yfov"] == pytest.approx(np.radians(30))
        anim = talking_head_animation(make_timeline(text_to_units(line)), 25, head=head)
        still = animate_head(head, HeadAnimation(anim.weights, np.zeros_like(anim.pose)))
        for j in (0, len(still) // 3, len(still) // 2):
            assert np.abs(_decode_glb_frame(glb, j) - still[j]).max() < 2e-5   # 20 microns
        # the head's turns: an animated node about the pivot, the video's rotations
        rot = [c for c in g["animations"][0]["channels"] if c["target"]["path"] == "rotation"]
        assert len(rot) == 1 and g["nodes"][rot[0]["target"]["node"]]["translation"] == \
            pytest.approx(list(head.pivot))
        q = _accessor_floats(glb, g["animations"][0]["samplers"][rot[0]["sampler"]]["output"])
        from scipy.spatial.transform import Rotation

        R = Rotation.from_quat(q.reshape(-1, 4)).as_matrix()
        assert np.abs(R - anim.rotations()).max() < 1e-6
        if name == "head":   # the two framings are two cameras
            assert g["cameras"] != _gltf_json(tmp_path / "face.glb")["cameras"]


# ---- MP4 ------------------------------------------------------------------------------------

def _top_boxes(path: Path) -> list[str]:
    data, boxes, i = path.read_bytes(), [], 0
    while i + 8 <= len(data):
        size = int.from_bytes(data[i:i + 4], "big")
        boxes.append(data[i + 4:i + 8].decode("latin-1"))
        if size == 1:
            size = int.from_bytes(data[i + 8:i + 16], "big")
        if size < 8:
            break
        i += size
    return boxes


def test_mp4_has_its_index_first_h264_yuv420p_and_every_frame(tmp_path):
    pytest.importorskip("pyvista", reason="pip install 'bemap[morph]'")
    mesh = bumpy_cap(rings=6)
    frames = np.stack([mesh.vertices * (1 + 0.05 * k) for k in range(7)])
    path = tmp_path / "m.mp4"
    render_mp4(path, mesh.faces, frames, fps=10, size=(96, 64))
    boxes = _top_boxes(path)
    assert boxes.index("moov") < boxes.index("mdat"), boxes      # faststart
    ffprobe = _need("ffprobe")
    res = subprocess.run([ffprobe, "-v", "error", "-select_streams", "v:0", "-count_frames",
                          "-show_entries", "stream=codec_name,pix_fmt,nb_read_frames,width,height",
                          "-of", "json", str(path)], capture_output=True, text=True, timeout=60)
    s = json.loads(res.stdout)["streams"][0]
    assert (s["codec_name"], s["pix_fmt"], int(s["nb_read_frames"])) == ("h264", "yuv420p", 7)
    assert (s["width"], s["height"]) == (96, 64)


# ---- three.js in headless Chromium ----------------------------------------------------------

PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><style>html,body{margin:0;background:#1e5ac8}</style>
<script type="importmap">{"imports": {"three": "./three/build/three.module.js",
 "three/addons/": "./three/examples/jsm/"}}</script></head><body><script type="module">
import * as THREE from "three";
import { OBJLoader } from "three/addons/loaders/OBJLoader.js";
import { PLYLoader } from "three/addons/loaders/PLYLoader.js";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
const file = new URLSearchParams(location.search).get("file");
const W = 640, H = 480;
const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
renderer.setSize(W, H); renderer.setClearColor(0x1e5ac8);
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.add(new THREE.AmbientLight(0xffffff, 1.0));
const sun = new THREE.DirectionalLight(0xffffff, 2.0); sun.position.set(1, 1, 2); scene.add(sun);
const n = 16, px = 16, size = n * px, data = new Uint8Array(size * size * 4);
for (let y = 0; y < size; y++) for (let x = 0; x < size; x++) {
  const v = ((Math.floor(x / px) + Math.floor(y / px)) % 2) ? 255 : 0, i = 4 * (y * size + x);
  data[i] = data[i + 1] = data[i + 2] = v; data[i + 3] = 255;
}
const checker = new THREE.DataTexture(data, size, size); checker.needsUpdate = true;
checker.magFilter = THREE.NearestFilter;
const textured = new THREE.MeshBasicMaterial({ map: checker, side: THREE.DoubleSide });
function show(object) {
  scene.add(object);
  const box = new THREE.Box3().setFromObject(object), c = box.getCenter(new THREE.Vector3());
  const r = box.getSize(new THREE.Vector3()).length() / 2;
  const camera = new THREE.PerspectiveCamera(40, W / H, r / 100, r * 100);
  camera.position.set(c.x, c.y, c.z + 2.6 * r); camera.lookAt(c);
  renderer.render(scene, camera);
}
if (file.endsWith(".obj")) new OBJLoader().load(file, (g) => {
  g.traverse((o) => { if (o.isMesh) o.material = textured; }); show(g); });
else if (file.endsWith(".ply")) new PLYLoader().load(file, (geo) => {
  show(new THREE.Mesh(geo, textured)); });
else new GLTFLoader().load(file, (gltf) => show(gltf.scene));
</script></body></html>
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def served(lion, tmp_path):
    """The lion's files, three.js and the page, served on 127.0.0.1 (stopped by its pid)."""
    _need_node_module("three")
    for f in ("lion.obj", "lion.ply", "lion64.ply", "lion.glb"):
        (tmp_path / f).symlink_to(lion[2] / f)
    (tmp_path / "three").symlink_to(NODE_MODULES / "three")
    (tmp_path / "page.html").write_text(PAGE)
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind",
                               "127.0.0.1", "--directory", str(tmp_path)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(100):
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.05)
        yield f"http://127.0.0.1:{port}/page.html", tmp_path
    finally:
        server.terminate()
        server.wait(timeout=10)


def _screenshot(url: str, out: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    chromium = _need("chromium")
    subprocess.run([chromium, "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader", "--hide-scrollbars", "--window-size=640,480",
                    "--virtual-time-budget=20000", f"--screenshot={out}", url],
                   capture_output=True, timeout=120)
    assert out.is_file(), "chromium wrote no screenshot"
    return (mpimg.imread(out)[..., :3] * 255).round().astype(int)


def _coverage(img: np.ndarray) -> tuple[float, float, float]:
    """Fraction of the canvas off the background; of that, dark and light pixels."""
    fg = np.abs(img - BACKGROUND).sum(-1) > 30
    lum = img.mean(-1)[fg]
    if not fg.any():
        return 0.0, 0.0, 0.0
    return float(fg.mean()), float((lum < 60).mean()), float((lum > 200).mean())


def test_threejs_renders_the_obj_and_ply_with_the_checkerboard_once(served):
    url, folder = served
    for name in ("lion.obj", "lion.ply"):
        cover, dark, light = _coverage(_screenshot(f"{url}?file={name}", folder / f"{name}.png"))
        assert cover > 0.1, (name, cover)                 # the lion fills part of the canvas
        assert dark > 0.3 and light > 0.3, (name, dark, light)   # both colours of the squares
    # the control: three.js keeps a PLY's 64-bit types, WebGL cannot take them, nothing shows
    cover, _, _ = _coverage(_screenshot(f"{url}?file=lion64.ply", folder / "lion64.png"))
    assert cover < 0.01


def test_threejs_renders_the_glb_smooth_and_skin_coloured(served):
    url, folder = served
    img = _screenshot(f"{url}?file=lion.glb", folder / "glb.png")
    cover, dark, _ = _coverage(img)
    assert cover > 0.03 and dark < 0.05                  # lit skin, not black metal
    fg = np.abs(img - BACKGROUND).sum(-1) > 30
    r, g, b = (img[fg][:, k].mean() for k in range(3))
    assert r > g > b                                      # warm: the skin material


# ---- Blender --------------------------------------------------------------------------------

BLENDER_SCRIPT = """
import json, sys
import bpy, mathutils
path, png = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
if path.endswith(".obj"):
    bpy.ops.wm.obj_import(filepath=path)
else:
    bpy.ops.import_mesh.ply(filepath=path)
obj = [o for o in bpy.context.scene.objects if o.type == "MESH"][0]
me = obj.data
report = {"vertices": len(me.vertices), "uv_layers": len(me.uv_layers)}
if me.uv_layers:
    uv = [c for d in me.uv_layers[0].data for c in d.uv]
    report["uv_min"], report["uv_max"] = min(uv), max(uv)
    mat = bpy.data.materials.new("checker"); mat.use_nodes = True
    nt = mat.node_tree
    chk = nt.nodes.new("ShaderNodeTexChecker"); chk.inputs["Scale"].default_value = 16.0
    chk.inputs["Color1"].default_value = (1, 1, 1, 1)
    chk.inputs["Color2"].default_value = (0, 0, 0, 1)
    nt.links.new(nt.nodes.new("ShaderNodeTexCoord").outputs["UV"], chk.inputs["Vector"])
    emis = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(chk.outputs["Color"], emis.inputs["Color"])
    nt.links.new(emis.outputs["Emission"], nt.nodes["Material Output"].inputs["Surface"])
    me.materials.clear(); me.materials.append(mat)
    scene = bpy.context.scene
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(cam); scene.camera = cam
    bb = [obj.matrix_world @ mathutils.Vector(c) for c in obj.bound_box]
    c = sum(bb, mathutils.Vector()) / 8
    r = max((v - c).length for v in bb)
    cam.location = c + mathutils.Vector((0, 0, 2.8 * r)); cam.data.clip_end = 100 * r
    scene.render.engine = "CYCLES"; scene.cycles.samples = 4; scene.cycles.device = "CPU"
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = 320, 240
    scene.render.filepath = png
    scene.world = bpy.data.worlds.new("w"); scene.world.color = (0.1, 0.3, 0.8)
    bpy.ops.render.render(write_still=True)
print("BEMAP-REPORT " + json.dumps(report))
"""


def test_blender_imports_the_uvs_and_renders_the_checkerboard(lion, tmp_path):
    import matplotlib.image as mpimg

    blender = _need("blender")
    script = tmp_path / "check.py"
    script.write_text(BLENDER_SCRIPT)
    for name in ("lion.obj", "lion.ply"):
        png = tmp_path / f"{name}.png"
        res = subprocess.run([blender, "-b", "--factory-startup", "--python", str(script), "--",
                              str(lion[2] / name), str(png)], capture_output=True, text=True,
                             timeout=300)
        line = next((ln for ln in res.stdout.splitlines() if ln.startswith("BEMAP-REPORT")),
                    None)
        assert line is not None, res.stdout[-2000:] + res.stderr[-2000:]
        rep = json.loads(line.split(" ", 1)[1])
        assert rep["vertices"] == lion[0].n_vertices and rep["uv_layers"] == 1, rep
        assert 0.0 <= rep["uv_min"] and rep["uv_max"] <= 1.0, rep   # once on the texture
        img = mpimg.imread(png)[..., :3]
        lum = img.mean(-1)
        sky = np.abs(img - img[0, 0]).sum(-1) < 0.05
        assert (~sky).mean() > 0.1
        assert (lum[~sky] < 0.15).mean() > 0.2 and (lum[~sky] > 0.5).mean() > 0.2


def test_meshes_without_uvs_keep_writing_plainly(tmp_path):
    """A frame or a fused head (no UVs): float32 positions, read back within float32."""
    mesh = bumpy_cap(rings=5)
    write_mesh(tmp_path / "f.ply", mesh)
    back = read_mesh(tmp_path / "f.ply")
    np.testing.assert_allclose(back.vertices, mesh.vertices, atol=1e-6)
    np.testing.assert_array_equal(back.faces, mesh.faces)


def test_param_texture_renders_the_checkerboard_and_metrics_reads_either_space(tmp_path, capsys):
    pytest.importorskip("pyvista", reason="pip install 'bemap[morph]'")
    import matplotlib.image as mpimg

    from bemap.cli import main

    write_mesh(tmp_path / "cap.ply", bumpy_cap(rings=10), double=True)
    png = tmp_path / "check.png"
    assert main(["param", str(tmp_path / "cap.ply"), "-o", str(tmp_path / "map.obj"),
                 "--texture", str(png), "-q"]) == 0
    img = mpimg.imread(png)[..., :3].mean(-1)
    assert (img < 0.25).mean() > 0.05 and (img > 0.85).mean() > 0.05   # dark and light squares
    radii = []
    for space in ("auto", "texture"):
        assert main(["metrics", str(tmp_path / "cap.ply"), "--uv", str(tmp_path / "map.obj"),
                     "--uv-space", space, "--json"]) == 0
        radii.append(json.loads(capsys.readouterr().out)["boundary_radius_max"])
    assert radii[0] == pytest.approx(1.0) and radii[1] == pytest.approx(1.0)
    assert main(["metrics", str(tmp_path / "cap.ply"), "--uv", str(tmp_path / "map.obj"),
                 "--uv-space", "disk", "--json"]) == 0     # the raw [0, 1] numbers, as asked
    assert json.loads(capsys.readouterr().out)["boundary_radius_max"] != pytest.approx(1.0)

"""Morphing through registered surfaces (Section 5.3): homotopies, frames, glTF and MP4."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from bemap.applications import (
    Landmarks,
    Morph,
    build_morph,
    interpolate_frames,
    write_frames,
)
from bemap.applications.palette import MATERIALS
from bemap.applications.register import read_landmarks
from bemap.cli import main
from bemap.io import CLAY, Material, read_mesh, srgb_to_linear, write_glb, write_mesh
from bemap.mesh import TriMesh
from bemap.shapes import bumpy_cap
from tests.conftest import shared_mesh


def _family(heights, rings=(10, 11, 12)):
    """Caps of one shape family, each triangulated differently; the centre is vertex 0."""
    return [bumpy_cap(r, height=h, rng=r) for h, r in zip(heights, rings, strict=False)]


def _two_surfaces(tmp_path) -> list[str]:
    """Two caps of one family as s0.ply, s1.ply in `tmp_path`, with lm.json pairing their
    centres; the two paths."""
    names = []
    for i, m in enumerate(_family([0.3, 0.7])):
        write_mesh(tmp_path / f"s{i}.ply", m)
        names.append(str(tmp_path / f"s{i}.ply"))
    (tmp_path / "lm.json").write_text(json.dumps({"s0": {"centre": [0]}, "s1": {"centre": [0]}}))
    return names


def _centre_landmarks(meshes):
    return [Landmarks(np.array([0]), np.array([0])) for _ in meshes[1:]]


def test_two_surfaces_give_the_linear_homotopy():
    ms = _family([0.3, 0.7])
    mo = build_morph(ms, _centre_landmarks(ms), n_vertices=400)
    assert mo.keyframes.shape[0] == 2
    mid = interpolate_frames(mo, np.array([0.5]))[0]
    assert np.allclose(mid, 0.5 * (mo.keyframes[0] + mo.keyframes[1]))
    ends = interpolate_frames(mo, np.array([0.0, 1.0]))
    assert np.allclose(ends, mo.keyframes)


def _on_polyline(X, B):
    """(k,) each point's distance to the closed polyline B (b, 3)."""
    a, e = B, np.roll(B, -1, axis=0) - B
    t = np.clip(np.einsum("psd,sd->ps", X[:, None] - a[None], e) / np.einsum("sd,sd->s", e, e),
                0, 1)
    return np.linalg.norm(X[:, None] - (a[None] + t[..., None] * e[None]), axis=2).min(axis=1)


def test_every_keyframe_has_its_surfaces_outline():
    """The remesh's rim lies on each surface's boundary (a staircase inside it, the paper's
    clipped lattice, made a saw-toothed silhouette in every frame)."""
    from bemap.mesh.topology import boundary_loops

    ms = _family([0.3, 0.7])
    mo = build_morph(ms, _centre_landmarks(ms), n_vertices=600)
    rim = boundary_loops(TriMesh(mo.keyframes[0], mo.faces))[0]
    assert rim.size > 60
    for K, m in zip(mo.keyframes, ms, strict=True):
        B = m.vertices[boundary_loops(m)[0]]
        assert _on_polyline(K[rim], B).max() < 1e-7


def test_pchip_passes_through_keyframes_without_overshoot():
    faces = np.array([[0, 1, 2]])
    K = np.zeros((3, 3, 3))
    K[1, :, 2] = 1.0
    K[2, :, 2] = 1.0  # flat after t = 1: pchip must stay at 1, a cubic spline would overshoot
    mo = Morph(faces, K, np.array([0.0, 1.0, 2.0]), [])
    t = np.linspace(0, 2, 41)
    z = interpolate_frames(mo, t, method="pchip")[:, 0, 2]
    assert np.allclose(interpolate_frames(mo, mo.times)[:, 0, 2], [0, 1, 1])
    assert z.max() <= 1.0 + 1e-12 and np.all(np.diff(z) >= -1e-12)


def test_registered_keyframes_lie_on_their_surfaces():
    ms = _family([0.3, 0.6, 0.9])
    mo = build_morph(ms, _centre_landmarks(ms), n_vertices=400)
    for k in (1, 2):
        X = mo.keyframes[k]
        x, y = X[:, 0], X[:, 1]
        h = [0.3, 0.6, 0.9][k]
        z = h * np.exp(-((x - 0.25) ** 2 + (y + 0.1) ** 2) / 0.08) + 0.2 * (1 - x * x - y * y)
        assert np.abs(X[:, 2] - z).max() < 0.05  # on the (piecewise linear) height field


def _read_glb(path):
    data = path.read_bytes()
    magic, version, total = struct.unpack("<4sII", data[:12])
    n = struct.unpack("<I", data[12:16])[0]
    doc = json.loads(data[20:20 + n])
    return magic, version, total, len(data), doc


def test_glb_has_morph_targets_and_an_animation(tmp_path):
    mesh = bumpy_cap(5)
    frames = np.stack([mesh.vertices * s for s in (1.0, 1.1, 1.2, 1.3)])
    write_glb(tmp_path / "m.glb", mesh.faces, frames, np.arange(4) / 10)
    magic, version, total, size, doc = _read_glb(tmp_path / "m.glb")
    assert (magic, version, total) == (b"glTF", 2, size)
    prim = doc["meshes"][0]["primitives"][0]
    assert len(prim["targets"]) == 3
    assert doc["animations"][0]["channels"][0]["target"]["path"] == "weights"
    assert doc["accessors"][prim["attributes"]["POSITION"]]["count"] == mesh.n_vertices
    paths = write_frames(tmp_path / "f", mesh.faces, frames)
    assert len(paths) == 4 and np.allclose(read_mesh(paths[2]).vertices, frames[2])


def test_glb_materials_come_from_the_palette_given_and_are_checked(tmp_path):
    mesh = bumpy_cap(5)
    frames = np.stack([mesh.vertices, mesh.vertices * 1.1])
    m = mesh.n_faces
    parts = {"skin": np.arange(m - 10), "mouth": np.arange(m - 10, m)}
    write_glb(tmp_path / "p.glb", mesh.faces, frames, np.arange(2) / 10, parts=parts,
              materials=MATERIALS)
    doc = _read_glb(tmp_path / "p.glb")[4]
    got = {g["name"]: g["pbrMetallicRoughness"] for g in doc["materials"]}
    assert list(got) == ["skin", "mouth"]
    for name, pbr in got.items():
        want = [*srgb_to_linear(np.array(MATERIALS[name].color[:3])), MATERIALS[name].color[3]]
        assert pbr["baseColorFactor"] == pytest.approx(want)   # linear, as glTF takes them
        assert pbr["roughnessFactor"] == pytest.approx(MATERIALS[name].roughness)
        assert pbr["metallicFactor"] == 0.0
    write_glb(tmp_path / "d.glb", mesh.faces, frames, np.arange(2) / 10)   # no palette: clay
    (only,) = _read_glb(tmp_path / "d.glb")[4]["materials"]
    assert only["name"] == "surface"
    assert only["pbrMetallicRoughness"]["baseColorFactor"] == pytest.approx(
        [*srgb_to_linear(np.array(CLAY.color[:3])), 1.0])
    with pytest.raises(ValueError, match=r"no material for parts \['mouth'\]"):
        write_glb(tmp_path / "x.glb", mesh.faces, frames, np.arange(2) / 10, parts=parts,
                  materials={"skin": CLAY})
    with pytest.raises(ValueError, match="10 faces belong to no part"):
        write_glb(tmp_path / "x.glb", mesh.faces, frames, np.arange(2) / 10,
                  parts={"skin": parts["skin"]}, materials=MATERIALS)
    with pytest.raises(ValueError, match="outside"):
        write_glb(tmp_path / "x.glb", mesh.faces, frames, np.arange(2) / 10,
                  parts={"skin": np.arange(m + 1)}, materials=MATERIALS)
    assert not (tmp_path / "x.glb").exists()
    with pytest.raises(ValueError, match="RGBA"):
        Material((1.2, 0.0, 0.0, 1.0), 0.5)
    with pytest.raises(ValueError, match="roughness"):
        Material((1.0, 0.0, 0.0, 1.0), 2.0)


def test_mp4_is_rendered(tmp_path):
    pytest.importorskip("pyvista")
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from bemap.viz import render_mp4

    mesh = bumpy_cap(6)
    frames = np.stack([mesh.vertices * [1, 1, s] for s in np.linspace(1, 2, 6)])
    render_mp4(tmp_path / "m.mp4", mesh.faces, frames, fps=6, size=(160, 120))
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "m.mp4"))
    meta = next(reader)
    images = [np.frombuffer(f, np.uint8) for f in reader]
    assert meta["size"] == (160, 120) and len(images) == 6
    assert np.ptp(images[0]) > 50  # something was drawn, not a blank frame
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.mp4"]


def test_morph_cli(tmp_path, capsys):
    names = _two_surfaces(tmp_path)
    out = tmp_path / "out"
    assert main(["morph", *names, "--landmarks", str(tmp_path / "lm.json"), "-o", str(out),
                 "--frames", "5", "--vertices", "300", "--glb", str(out / "morph.glb"),
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["frames"] == 5 and rep["registrations"][0]["folds"] == 0
    assert len(list(out.glob("frame_*.ply"))) == 5 and (out / "morph.glb").is_file()
    assert main(["morph", names[0], "--landmarks", "x.json", "-o", str(out)]) == 2



def _grid_mouth(n=31):
    """A planar grid in the disk's place with a closed mouth: 8 inner-lip points along
    y = 0 (corners at x = -0.5 and 0.5), the upper ones a hair above the lower ones."""
    from bemap.shapes import triangulate

    u, v = np.meshgrid(np.linspace(-0.7, 0.7, n), np.linspace(-0.7, 0.7, n))
    U = np.column_stack([u.ravel(), v.ravel()])
    F = triangulate(U)
    xs = np.array([-0.5, -0.25, 0.0, 0.25, 0.5])
    upper = np.column_stack([xs, [0, 0.004, 0.004, 0.004, 0]])
    lower = np.column_stack([xs, [0, -0.004, -0.004, -0.004, 0]])
    C = np.vstack([upper, lower[[3, 2, 1]]])              # 60, 61-63, 64, 65-67
    return U, F, C


def test_split_mouth_cuts_the_remesh_along_the_lips_contact_line():
    """The cut runs corner to corner near the midline; its inner vertices get copies on
    the other lip; every face is kept; the backdrop is a strip between the two chains."""
    from bemap.applications.morph import split_mouth
    from bemap.mesh import TriMesh, boundary_loops

    U, F, C = _grid_mouth()
    sp = split_mouth(F, U, C)
    n = len(U)
    k = sp.path.size
    assert np.abs(U[sp.path, 1]).max() < 0.05                     # near the contact line
    assert np.abs(U[sp.path[[0, -1]], 0]).min() > 0.45            # corner to corner
    assert len(sp.uv) == n + k - 2
    surface = sp.faces[: len(F)]
    assert np.array_equal(np.r_[np.arange(n), sp.path[1:-1]][surface], F)   # faces kept
    loops = boundary_loops(TriMesh(np.column_stack([sp.uv, np.zeros(len(sp.uv))]), surface))
    assert len(loops) == 2                                        # the slit is a second loop
    # the upper chain lies on the upper lip's curve, the lower on the lower's
    assert (sp.uv[sp.upper[1:-1], 1] > 0).all() and (sp.uv[sp.lower[1:-1], 1] < 0).all()
    assert len(sp.faces) - len(F) == 2 * (k - 1) - 2             # the backdrop strip


def test_open_lips_moves_the_surface_out_of_a_keyframes_opening():
    """A keyframe whose registered map sends a band around the closed lips into its open
    mouth: after open_lips no surface vertex is carried into the opening, each lip's
    vertices stay on their lip, and far from the mouth nothing moves."""
    from matplotlib.path import Path as Polygon

    from bemap.applications.morph import open_lips, split_mouth

    U, F, C = _grid_mouth()
    sp = split_mouth(F, U, C)
    spacing = 1.4 / 30
    # the keyframe's surface: the plane z = 0 where h is the identity on the points of a
    # dense grid; its opening is the ellipse |x| < 0.5, |y| < 0.12 (4 spacings around y = 0)
    g = np.linspace(-0.7, 0.7, 141)
    x, y = np.meshgrid(g, g)
    h = np.column_stack([x.ravel(), y.ravel()])
    V = np.column_stack([h, np.zeros(len(h))])
    t = np.linspace(0, np.pi, 5)
    lips = np.zeros((8, 3))
    lips[:5, 0], lips[:5, 1] = -0.5 * np.cos(t), 0.12 * np.sin(t)        # 60 .. 64, upper
    lips[5:, 0], lips[5:, 1] = -0.5 * np.cos(t[[3, 2, 1]]), -0.12 * np.sin(t[[3, 2, 1]])
    W = open_lips(sp.uv, sp, C, h, V, lips, np.array([0.0, 0.0, 1.0]), spacing)
    # inside the opening (but for the keyframe's sampling, 0.01 here, at its edge)
    opening = Polygon(0.9 * lips[:, :2])
    assert opening.contains_points(sp.uv).sum() > 10          # there was a curtain
    assert opening.contains_points(W).sum() == 0, W[opening.contains_points(W)]
    inner = np.r_[sp.path[1:-1], np.arange(len(U), len(W))]
    up, low = W[sp.upper[1:-1]], W[sp.lower[1:-1]]               # the lips parted
    assert (up[:, 1] > 0).all() and (low[:, 1] < 0).all()
    mid_up, mid_low = np.abs(up[:, 0]) < 0.3, np.abs(low[:, 0]) < 0.3
    assert (up[mid_up, 1] > 0.08).all() and (low[mid_low, 1] < -0.08).all()
    far = np.linalg.norm(U - [0, 0], axis=1) > 0.65
    assert np.array_equal(W[: len(U)][far], U[far])
    assert inner.size == 2 * (sp.path.size - 2)


@pytest.mark.slow
@pytest.mark.parametrize("target", ["chy_6", "chy_7", "chy_8"])
def test_a_closed_mouth_is_not_stretched_over_an_open_one(target):
    """The issue's check: in every frame of chy_1 -> an open mouth, no more faces with an edge
    over 6x the frame's median edge than the two scans have themselves; the first frame's
    lips closed; the open mouth clear of surface."""
    from bemap.applications.landmarks import read_landmark_list

    lm_file = shared_mesh("faces_scans/face_scan_landmarks.json")
    ref = read_mesh(shared_mesh("faces_scans/chy_1.ply"))
    m = read_mesh(shared_mesh(f"faces_scans/{target}.ply"))
    lm = read_landmarks(lm_file, m, ref, source_name=target, target_name="chy_1")
    mouth = read_landmark_list(lm_file, ref, name="chy_1")[43:51]   # ibug51 inner lips
    morph = build_morph([ref, m], [lm], n_vertices=20000, mouth=mouth)

    def long_faces(V, F):
        L = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
        return int((L.max(axis=1) > 6 * np.median(L)).sum())

    allowed = long_faces(ref.vertices, ref.faces) + long_faces(m.vertices, m.faces)
    frames = interpolate_frames(morph, np.linspace(0, 1, 11))
    counts = [long_faces(X, morph.faces[morph.surface_faces]) for X in frames]
    assert max(counts) <= allowed, (counts, allowed)
    split = morph.info[0]["mouth_split_vertices"]
    assert split > 20                                   # the lips were split, not left whole
    # the first frame is closed: each split vertex's copy sits exactly on it (no gap)
    used = np.unique(morph.faces[morph.surface_faces])
    assert len(np.unique(morph.keyframes[0][used], axis=0)) == len(used) - split
    # the open mouth, seen from the front (the scans face +z), holds no surface: at most 10
    # remesh vertices inside 95 % of the target's inner-lip polygon (53-59 without the cut)
    from matplotlib.path import Path as Polygon

    lips = m.vertices[read_landmark_list(lm_file, m, name=target)[43:51]]
    X = morph.keyframes[-1][np.unique(morph.faces[morph.surface_faces])]
    c = lips.mean(axis=0)
    near = np.abs(X[:, 2] - c[2]) < 20
    inside = Polygon(0.95 * (lips[:, :2] - c[:2])).contains_points(X[near, :2] - c[:2])
    assert inside.sum() <= 10, inside.sum()


def _face_points(count: int) -> np.ndarray:
    """(count, 2) a face's landmarks in the ibug51 (or ibug68, with the jaw first) order, in
    a unit square around the origin: brows, nose, eyes, outer lips, inner lips (and jaw)."""
    arc = lambda n, cx, cy, rx, ry, a0, a1: np.column_stack(   # noqa: E731
        [cx + rx * np.cos(np.linspace(a0, a1, n)), cy + ry * np.sin(np.linspace(a0, a1, n))])
    brows = np.vstack([arc(5, -0.3, 0.45, 0.15, 0.05, np.pi, 0),
                       arc(5, 0.3, 0.45, 0.15, 0.05, np.pi, 0)])
    nose = np.vstack([np.column_stack([np.zeros(4), np.linspace(0.3, 0.12, 4)]),
                      arc(5, 0.0, 0.05, 0.08, 0.02, np.pi, 2 * np.pi)])
    eyes = np.vstack([arc(6, -0.3, 0.3, 0.08, 0.03, np.pi, -np.pi * 2 / 3),
                      arc(6, 0.3, 0.3, 0.08, 0.03, np.pi, -np.pi * 2 / 3)])
    outer = arc(12, 0.0, -0.25, 0.2, 0.08, np.pi, -np.pi * 5 / 6)
    inner = arc(8, 0.0, -0.25, 0.12, 0.03, np.pi, -np.pi * 3 / 4)
    P = np.vstack([brows, nose, eyes, outer, inner])
    if count == 68:
        P = np.vstack([arc(17, 0.0, 0.05, 0.45, 0.55, np.pi, 2 * np.pi), P])
    return P


def _face_list(mesh, count: int) -> list[int]:
    """`_face_points` snapped to the nearest vertices of `mesh` (a cap around the origin)."""
    P = _face_points(count) * 0.9 * np.abs(mesh.vertices[:, :2]).max()
    d = np.linalg.norm(mesh.vertices[None, :, :2] - P[:, None], axis=2)
    idx = np.argmin(d, axis=1)
    assert len(set(idx.tolist())) == count   # fine enough for distinct vertices
    return idx.tolist()


def test_morph_cuts_the_mouth_by_default_when_the_layout_reads_as_a_face(tmp_path, capsys):
    """--mouth auto: a first surface whose landmark list has exactly 51 (or 68) points that
    read as a face in that order is in that layout; the same count in another order is a
    usage error naming --mouth (it used to cut the brows open); another count, or --mouth
    none, leaves the surface closed."""
    from bemap.applications.landmarks import face_layout_failures, mouth_layout
    from bemap.errors import LandmarkError
    from bemap.shapes import planar_disk

    fine = planar_disk(60)
    for count, layout in ((51, "ibug51"), (68, "ibug68")):
        ok = _face_list(fine, count)
        assert face_layout_failures(fine.vertices[ok], layout) == []
        (tmp_path / "lm.json").write_text(json.dumps({"s0": ok}))
        assert mouth_layout(str(tmp_path / "lm.json"), fine, "s0") == layout
        for other in (ok[::-1], list(np.random.default_rng(0).permutation(ok))):
            (tmp_path / "lm.json").write_text(json.dumps({"s0": [int(v) for v in other]}))
            with pytest.raises(LandmarkError, match=f"--mouth {layout}"):
                mouth_layout(str(tmp_path / "lm.json"), fine, "s0")
    for count in (50, 1):
        (tmp_path / "lm.json").write_text(json.dumps({"s0": list(range(count))}))
        assert mouth_layout(str(tmp_path / "lm.json"), fine, "s0") is None
    assert mouth_layout(str(tmp_path / "lm.json"), fine, "nobody") is None
    names = _two_surfaces(tmp_path)
    for extra in ([], ["--mouth", "none"]):
        assert main(["morph", *names, "--landmarks", str(tmp_path / "lm.json"), "-o",
                     str(tmp_path / "out"), "--frames", "3", "--vertices", "300", "--no-frames",
                     "--json", *extra]) == 0
        assert json.loads(capsys.readouterr().out)["mouth"] is None
    # a 51-point list out of order: a usage error before any registration
    rev = list(range(51))[::-1]
    (tmp_path / "lm.json").write_text(json.dumps({"s0": {"landmarks": rev},
                                                  "s1": {"landmarks": rev}}))
    assert main(["morph", *names, "--landmarks", str(tmp_path / "lm.json"), "-o",
                 str(tmp_path / "out2"), "--frames", "3", "--vertices", "300"]) == 2
    err = capsys.readouterr().err
    assert "usage error" in err and "--mouth" in err and not (tmp_path / "out2").exists()


def test_the_scans_landmark_lists_are_read_as_ibug51():
    """The chy scans' 51-point lists (the 68-point layout without the jaw) select the ibug51
    mouth by default, so `bemap morph chy_1 chy_6` cuts the lips without --mouth."""
    from bemap.applications.landmarks import mouth_layout

    lm_file = shared_mesh("faces_scans/face_scan_landmarks.json")
    ref = read_mesh(shared_mesh("faces_scans/chy_1.ply"))
    assert mouth_layout(str(lm_file), ref, "chy_1") == "ibug51"


def test_the_face_test_holds_on_every_scan_and_ict_shape_and_fails_out_of_order():
    """face_layout_failures: empty on the ten scans' 51-point lists and on four ICT FaceKit
    shapes' 68-point list; not empty on each of them reversed or shuffled."""
    from bemap.applications.landmarks import face_layout_failures

    rng = np.random.default_rng(1)
    scans = json.loads(shared_mesh("faces_scans/face_scan_landmarks.json").read_text())
    ict = json.loads(shared_mesh("faces_ict/ict_landmarks_multipie68.json").read_text())
    cases = [(f"faces_scans/{k}.ply", v["landmarks51"], "ibug51") for k, v in scans.items()
             if not k.startswith("_")]
    cases += [(f"faces_ict/ict_face_{k}.ply", ict["multipie68"], "ibug68")
              for k in ("neutral", "jawOpen", "smile", "mouthFunnel")]
    for path, order, layout in cases:
        P = read_mesh(shared_mesh(path)).vertices[np.asarray(order)]
        assert face_layout_failures(P, layout) == [], path
        assert face_layout_failures(P[::-1], layout), path
        assert face_layout_failures(P[rng.permutation(len(P))], layout), path


def test_a_morph_folder_holds_one_run_only(tmp_path, capsys):
    """--frames 6 then --frames 3 into one folder: the second run leaves frames 0-2 of its
    own, none of the first's 3-5, and nothing else in the folder is touched."""
    names = _two_surfaces(tmp_path)
    out = tmp_path / "out"
    base = ["morph", *names, "--landmarks", str(tmp_path / "lm.json"), "-o", str(out),
            "--vertices", "300", "--json"]
    assert main([*base, "--frames", "6"]) == 0
    (out / "notes.txt").write_text("mine")
    (out / "frame_12.ply").write_text("not bemap's name")
    capsys.readouterr()
    assert main([*base, "--frames", "3"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["removed_stale_frames"] == 3
    assert sorted(p.name for p in out.glob("frame_*")) == [
        "frame_0000.ply", "frame_0001.ply", "frame_0002.ply", "frame_12.ply"]
    assert (out / "notes.txt").read_text() == "mine"
    assert main([*base, "--frames", "3", "--format", "obj"]) == 0   # another format: replaced
    assert sorted(p.name for p in out.glob("frame_0*")) == [
        "frame_0000.obj", "frame_0001.obj", "frame_0002.obj"]


@pytest.mark.slow
def test_a_sealed_keyframe_keeps_its_lips_closed():
    """The issue's scanned-face b: chy_2, the bilabial scan, has its inner-lip landmarks 2.0-2.7
    mm apart, so its split lips parted and the backdrop showed through a slit while the lips
    should be sealed. As a `sealed` keyframe its lips stay closed like the reference's: each
    split vertex's copy on it; not sealed, they part. The second build takes the first's
    registration from `steps`."""
    from bemap.applications.landmarks import read_landmark_list

    lm_file = shared_mesh("faces_scans/face_scan_landmarks.json")
    ref = read_mesh(shared_mesh("faces_scans/chy_1.ply"))
    m = read_mesh(shared_mesh("faces_scans/chy_2.ply"))
    lm = read_landmarks(lm_file, m, ref, source_name="chy_2", target_name="chy_1")
    mouth = read_landmark_list(lm_file, ref, name="chy_1")[43:51]
    steps: dict = {}
    sealed = build_morph([ref, m], [lm], n_vertices=5000, mouth=mouth, sealed=[1], steps=steps)
    parted = build_morph([ref, m], [lm], n_vertices=5000, mouth=mouth, steps=steps)
    split = sealed.info[0]["mouth_split_vertices"]
    used = np.unique(sealed.faces[sealed.surface_faces])
    n = len(used) - split                                   # the remesh without the copies

    def gap(morph):
        X = morph.keyframes[1]
        return float(np.linalg.norm(X[n:n + split] - X[sealed_path(morph)], axis=1).max())

    def sealed_path(morph):   # each copy's original: the split path's inner vertices
        from scipy.spatial import cKDTree

        X0 = morph.keyframes[0]
        return cKDTree(X0[:n]).query(X0[n:n + split])[1]

    assert split > 20
    assert gap(sealed) == 0.0
    assert gap(parted) > 1.0, gap(parted)


def test_an_open_rim_is_smoothed_along_itself_with_its_corners_fixed():
    """The issue's saw-toothed rims: the lips' chain zigzags across the contact line (remesh
    edges), and an open keyframe showed the zigzag. The rim smoothing keeps a straight,
    even chain as it is and the corners where they are, and takes out a zigzag."""
    from bemap.applications.morph import _smooth_chain

    x = np.linspace(-0.5, 0.5, 21)
    straight = np.column_stack([x, 0.2 * x, np.zeros_like(x)])
    assert np.allclose(_smooth_chain(straight), straight)
    zigzag = straight + np.column_stack([np.zeros_like(x), 0.01 * (-1) ** np.arange(21),
                                         np.zeros_like(x)])
    zigzag[[0, -1]] = straight[[0, -1]]
    out = _smooth_chain(zigzag)
    assert np.array_equal(out[[0, -1]], zigzag[[0, -1]])

    def roughness(P):
        return np.linalg.norm(P[:-2] - 2 * P[1:-1] + P[2:], axis=1).mean()

    assert roughness(out) < 0.1 * roughness(zigzag)
    assert np.abs(out - straight).max() < 0.01        # nearer the line than the zigzag was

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
from bemap.shapes import bumpy_cap
from tests.conftest import shared_mesh


def _family(heights, rings=(10, 11, 12)):
    """Caps of one shape family, each triangulated differently; the centre is vertex 0."""
    return [bumpy_cap(r, height=h, rng=r) for h, r in zip(heights, rings, strict=False)]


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
    ms = _family([0.3, 0.7])
    names = []
    for i, m in enumerate(ms):
        write_mesh(tmp_path / f"s{i}.ply", m)
        names.append(str(tmp_path / f"s{i}.ply"))
    (tmp_path / "lm.json").write_text(json.dumps({"s0": {"centre": [0]}, "s1": {"centre": [0]}}))
    out = tmp_path / "out"
    assert main(["morph", *names, "--landmarks", str(tmp_path / "lm.json"), "-o", str(out),
                 "--frames", "5", "--vertices", "300", "--glb", str(out / "morph.glb"),
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["frames"] == 5 and rep["registrations"][0]["folds"] == 0
    assert len(list(out.glob("frame_*.ply"))) == 5 and (out / "morph.glb").is_file()
    assert main(["morph", names[0], "--landmarks", "x.json", "-o", str(out)]) == 2



def test_mouth_opening_cuts_only_the_torn_faces_near_the_lips():
    """A grid whose middle row tears open in the second keyframe: those faces, and only
    those near the contour, are the opening."""
    from bemap.applications.morph import mouth_opening
    from bemap.shapes import triangulate

    n = 21
    u, v = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
    P = np.column_stack([u.ravel(), v.ravel(), np.zeros(n * n)])
    F = triangulate(P[:, :2])
    X1 = P.copy()
    X1[P[:, 1] > 0.01, 1] += 0.8              # the upper half moves up: the middle row tears
    contour = np.flatnonzero((np.abs(P[:, 1]) < 1e-9) & (np.abs(P[:, 0]) < 0.5))
    cut = mouth_opening(F, np.stack([P, X1]), contour, band=0.05)
    C = P[F[cut]].mean(axis=1)
    assert cut.size > 0 and (np.abs(C[:, 1]) < 0.1).all() and (np.abs(C[:, 0]) < 0.65).all()
    corner = np.array([0, 1])                                # a contour far from the tear
    assert mouth_opening(F, np.stack([P, X1]), corner, band=0.05).size == 0


@pytest.mark.slow
@pytest.mark.parametrize("target", ["chy_6", "chy_7", "chy_8"])
def test_a_closed_mouth_is_not_stretched_over_an_open_one(target):
    """The issue's check: in every frame of chy_1 -> an open mouth, no more faces with an edge
    over 6x the frame's median edge than the two scans have themselves, plus 10."""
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

    allowed = long_faces(ref.vertices, ref.faces) + long_faces(m.vertices, m.faces) + 10
    frames = interpolate_frames(morph, np.linspace(0, 1, 11))
    counts = [long_faces(X, morph.faces[morph.surface_faces]) for X in frames]
    assert max(counts) <= allowed, (counts, allowed)
    assert morph.info[0]["mouth_cut_faces"] > 50      # the lips were cut, not left whole


def test_morph_cuts_the_mouth_by_default_when_the_layout_is_exact(tmp_path, capsys):
    """--mouth auto: a first surface whose landmark list has exactly 51 (or 68) points is in
    that layout, and its inner lips are cut (said on stderr and in the report); another count,
    or --mouth none, leaves the surface closed."""
    from bemap.cli._morph import _mouth_layout

    ms = _family([0.3, 0.7])
    for count, want in ((51, "ibug51"), (68, "ibug68"), (50, None), (1, None)):
        (tmp_path / "lm.json").write_text(json.dumps({"s0": list(range(count))}))
        assert _mouth_layout(str(tmp_path / "lm.json"), ms[0], "s0") == want, count
    assert _mouth_layout(str(tmp_path / "lm.json"), ms[0], "nobody") is None
    names = []
    for i, m in enumerate(ms):
        write_mesh(tmp_path / f"s{i}.ply", m)
        names.append(str(tmp_path / f"s{i}.ply"))
    (tmp_path / "lm.json").write_text(json.dumps({"s0": {"centre": [0]}, "s1": {"centre": [0]}}))
    for extra in ([], ["--mouth", "none"]):
        assert main(["morph", *names, "--landmarks", str(tmp_path / "lm.json"), "-o",
                     str(tmp_path / "out"), "--frames", "3", "--vertices", "300", "--no-frames",
                     "--json", *extra]) == 0
        assert json.loads(capsys.readouterr().out)["mouth"] is None


def test_the_scans_landmark_lists_are_read_as_ibug51():
    """The chy scans' 51-point lists (the 68-point layout without the jaw) select the ibug51
    mouth by default, so `bemap morph chy_1 chy_6` cuts the lips without --mouth."""
    from bemap.cli._morph import _mouth_layout

    lm_file = shared_mesh("faces_scans/face_scan_landmarks.json")
    ref = read_mesh(shared_mesh("faces_scans/chy_1.ply"))
    assert _mouth_layout(str(lm_file), ref, "chy_1") == "ibug51"

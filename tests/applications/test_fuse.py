"""Head-face alignment and fusion (Section 5.4)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.applications.broadcast.faces import face_surface, head_surface
from bemap.applications.fuse import (
    LandmarkDeformer,
    blend_weights,
    deform_to_landmarks,
    face_region,
    fuse,
    fuse_frames,
    pair_landmarks,
    similarity_transform,
)
from bemap.applications.landmarks import read_landmark_list
from bemap.cli import main
from bemap.errors import LandmarkError, MeshIOError, TopologyError
from bemap.io import read_mesh, write_mesh
from bemap.mesh import TriMesh, require_disk
from bemap.operators import geodesic_distance
from bemap.shapes import bumpy_cap, planar_disk
from tests.conftest import shared_mesh


@pytest.fixture(scope="module")
def pair():
    return head_surface(points=2500), face_surface(rings=14)


@pytest.fixture(scope="module")
def fusion(pair):
    h, f = pair
    return fuse(h.mesh, f.mesh, h.landmarks, f.landmarks)


def _rotation(a: float, b: float, c: float) -> np.ndarray:
    def rx(t):
        return np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])

    def rz(t):
        return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])

    return rz(a) @ rx(b) @ rz(c)


# ---- alignment ------------------------------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(0, np.pi), st.floats(-np.pi, np.pi),
       st.floats(0.01, 100.0), st.lists(st.floats(-50, 50), min_size=3, max_size=3),
       st.integers(0, 2 ** 31))
def test_a_known_similarity_is_recovered_exactly(a, b, c, s, t, seed):
    X = np.random.default_rng(seed).normal(size=(12, 3))
    R = _rotation(a, b, c)
    T = similarity_transform(X, s * X @ R.T + np.array(t))
    assert T.scale == pytest.approx(s, rel=1e-10)
    np.testing.assert_allclose(T.rotation, R, atol=1e-9)
    np.testing.assert_allclose(T.translation, t, atol=1e-8 * (1 + s))
    assert np.linalg.det(T.rotation) == pytest.approx(1.0)


def test_a_mirror_image_gives_the_best_proper_rotation_not_a_reflection():
    X = np.random.default_rng(1).normal(size=(10, 3))
    T = similarity_transform(X, X * [1, 1, -1])
    assert np.linalg.det(T.rotation) == pytest.approx(1.0)


def test_rigid_alignment_keeps_the_scale():
    X = np.random.default_rng(2).normal(size=(5, 3))
    assert similarity_transform(X, 3 * X, scaling=False).scale == 1.0


@pytest.mark.parametrize("src, why", [
    (np.zeros((2, 3)), "at least 3"),
    (np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2.0]]), "one line"),
    (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]]), "NaN"),
])
def test_alignment_refuses_degenerate_landmarks(src, why):
    with pytest.raises(LandmarkError, match=why):
        similarity_transform(src, src)


# ---- deformation (5.4) ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def cap():
    return bumpy_cap(12, rng=3)


def test_landmarks_approach_their_targets_faster_as_lambda_grows(cap):
    P = np.array([0, 40, 90, 150])
    q = cap.vertices[P] + [0.0, 0.0, 0.15]
    res = [deform_to_landmarks(cap, P, q, lam2=lam2, iterations=5, tol=0).residuals[-1]
           for lam2 in (0.003, 0.03, 0.3, 3.0)]
    assert all(b < a for a, b in itertools.pairwise(res))
    assert res[-1] < 1e-3 * res[0]


def test_the_residual_falls_at_every_step_and_reaches_the_tolerance(cap):
    P = np.array([0, 40, 90])
    q = cap.vertices[P] + [0.05, -0.1, 0.2]
    d = deform_to_landmarks(cap, P, q, lam2=0.3, iterations=200, tol=1e-9)
    assert np.all(np.diff(d.residuals) < 0)
    diag = np.linalg.norm(np.ptp(cap.vertices, axis=0))
    assert d.residuals[-1] <= 1e-9 * diag


def test_a_translation_of_all_targets_translates_the_whole_mesh(cap):
    # L_D annihilates constants: the smoothest displacement meeting a common shift is that shift
    P = np.array([0, 40, 90, 150])
    shift = np.array([0.3, -0.2, 0.1])
    d = deform_to_landmarks(cap, P, cap.vertices[P] + shift, lam2=3.0, iterations=300, tol=1e-12)
    np.testing.assert_allclose(d.vertices - cap.vertices, np.broadcast_to(shift, d.vertices.shape),
                               atol=1e-6)


def test_targets_at_the_landmarks_leave_the_mesh_unchanged(cap):
    P = np.array([5, 50])
    d = LandmarkDeformer(cap, P).deform(cap.vertices[P], iterations=3)
    np.testing.assert_allclose(d.vertices, cap.vertices, atol=1e-12)


@pytest.mark.parametrize("P, q, err", [
    (np.array([0, 0]), np.zeros((2, 3)), "repeat"),
    (np.array([10 ** 6]), np.zeros((1, 3)), "out of range"),
    (np.array([0]), np.full((1, 3), np.inf), "finite"),
    (np.array([0, 1]), np.zeros((3, 3)), "finite"),
])
def test_bad_deformation_landmarks_are_named(cap, P, q, err):
    with pytest.raises(LandmarkError, match=err):
        deform_to_landmarks(cap, P, q)


def test_lambda_must_be_positive(cap):
    with pytest.raises(ValueError, match="lam2"):
        deform_to_landmarks(cap, np.array([0]), cap.vertices[:1], lam2=0)


# ---- the face region and the weights --------------------------------------------------------

def test_the_face_region_is_a_disk_holding_every_landmark(pair):
    h, _ = pair
    r = face_region(h.mesh, h.landmarks)
    require_disk(r.filled.mesh)
    assert np.isin(h.landmarks, r.vertices).all()
    assert np.all(np.diff(r.vertices) > 0)                      # head order kept
    np.testing.assert_array_equal(r.mesh.vertices, h.mesh.vertices[r.vertices])
    # a larger margin gives a larger region that contains the smaller one
    big = face_region(h.mesh, h.landmarks, margin=2 * r.margin)
    assert np.isin(r.vertices, big.vertices).all() and big.vertices.size > r.vertices.size


def test_a_closed_head_needs_no_cut():
    h, f = head_surface(points=2000, neck=False), face_surface(rings=12)
    assert not h.mesh.boundary_mask.any()
    fu = fuse(h.mesh, f.mesh, h.landmarks, f.landmarks)
    require_disk(fu.region.filled.mesh)
    assert fu.report["seam_gap"] == 0.0 and fu.report["seam_ring_step"] < 0.005


@pytest.mark.parametrize("lo, hi, why", [(0.3, 0.8, "2 boundary loops"),
                                         (0.4, 2.0, "longer than its own seam")])
def test_a_given_vertex_set_that_is_an_annulus_is_refused(lo, hi, why):
    m = planar_disk(8)
    r = np.linalg.norm(m.vertices[:, :2], axis=1)
    with pytest.raises(TopologyError, match=why):
        face_region(m, np.array([0, 1, 2]), vertices=np.flatnonzero((r > lo) & (r < hi)))


def test_an_empty_region_is_refused(pair):
    h, _ = pair
    with pytest.raises(TopologyError, match="empty"):
        face_region(h.mesh, h.landmarks, vertices=h.landmarks[:2])


def test_landmarks_all_on_their_outline_are_refused(pair):
    h, _ = pair
    with pytest.raises(LandmarkError, match="outline"):
        face_region(h.mesh, h.landmarks[[0, 1, 16]])


def test_blend_weights_are_one_on_the_seam_zero_at_the_centre_and_follow_the_distance():
    m = planar_disk(16)
    r = face_region(m, np.array([0, 1, 2]), vertices=np.arange(m.n_vertices))
    w = blend_weights(r)
    np.testing.assert_array_equal(w[r.seam], 1.0)
    assert w.min() == 0.0 and np.argmin(w) == 0                 # the centre vertex
    # the analytic oracle on the unit disk: d = 1 - |x|, so w = 1 - (1 - |x|)^2
    rad = np.linalg.norm(m.vertices[:, :2], axis=1)
    assert np.abs(w - (1 - (1 - rad) ** 2)).max() < 0.05


def test_geodesic_distance_is_zero_at_every_source_and_euclidean_on_a_plane():
    m = planar_disk(12)
    src = np.array([0, 7, 30])
    d = geodesic_distance(m, src)
    np.testing.assert_array_equal(d[src], 0.0)
    eu = np.linalg.norm(m.vertices[:, None, :] - m.vertices[src][None], axis=2).min(1)
    assert np.abs(d - eu).max() < 0.05


# ---- the fusion -----------------------------------------------------------------------------

def test_fusion_keeps_the_head_connectivity_and_closes_the_seam(pair, fusion):
    h, _ = pair
    np.testing.assert_array_equal(fusion.mesh.faces, h.mesh.faces)
    r = fusion.report
    assert r["seam_gap"] == 0.0
    assert r["seam_ring_step"] < 0.005
    assert r["registration_folds"] == 0 and r["flipped_faces"] == 0
    outside = np.setdiff1d(np.arange(h.mesh.n_vertices), fusion.region.vertices)
    np.testing.assert_array_equal(fusion.mesh.vertices[outside], fusion.deformed[outside])
    # the fused face lies on the aligned face near the centre of S, where w is smallest
    centre = fusion.region.vertices[np.argmin(fusion.weights)]
    dist = np.linalg.norm(fusion.face.vertices - fusion.mesh.vertices[centre], axis=1).min()
    assert dist < 0.01 * r["head_diagonal"]


def test_fusing_the_frames_of_the_fused_face_reproduces_the_fusion(fusion):
    original = _untransform(fusion, fusion.face.vertices)
    out = fuse_frames(fusion, np.stack([original, original]))
    np.testing.assert_allclose(out[0], fusion.mesh.vertices, atol=1e-9)
    np.testing.assert_allclose(out[1], out[0])
    with pytest.raises(ValueError, match="frames of shape"):
        fuse_frames(fusion, np.zeros((1, 5, 3)))


def _untransform(fusion, X):
    T = fusion.transform
    return (X - T.translation) @ T.rotation / T.scale


def test_a_face_with_too_few_landmarks_is_refused(pair):
    h, f = pair
    with pytest.raises(LandmarkError, match="as many"):
        fuse(h.mesh, f.mesh, h.landmarks, f.landmarks[:5])


def test_pairing_68_points_with_51_drops_the_jaw():
    a, b = np.arange(68), np.arange(100, 151)
    P, _, note = pair_landmarks(a, b)
    np.testing.assert_array_equal(P, np.arange(17, 68))
    assert "jaw" in note
    with pytest.raises(LandmarkError, match="same number"):
        pair_landmarks(np.arange(10), np.arange(9))


def test_landmark_lists_are_read_from_every_layout(tmp_path, pair):
    m = pair[0].mesh
    layouts = {"list.json": [3, 1, 2], "keyed.json": {"_about": "x", "points": [3, 1, 2]},
               "stems.json": {"other": {"landmarks51": [0]},
                              "head": {"boundary16": [9], "landmarks51": [3, 1, 2]}}}
    for name, data in layouts.items():
        (tmp_path / name).write_text(json.dumps(data))
        got = read_landmark_list(tmp_path / name, m, name="head")
        np.testing.assert_array_equal(got, [3, 1, 2])
    assert read_landmark_list(f"{tmp_path / 'stems.json'}#boundary16", m,
                              name="head").tolist() == [9]
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(MeshIOError, match="cannot read"):
        read_landmark_list(tmp_path / "bad.json", m)
    (tmp_path / "none.json").write_text('{"a": "b"}')
    with pytest.raises(LandmarkError, match="no list"):
        read_landmark_list(tmp_path / "none.json", m)
    (tmp_path / "far.json").write_text(json.dumps([m.n_vertices]))
    with pytest.raises(LandmarkError, match="out of range"):
        read_landmark_list(tmp_path / "far.json", m)


# ---- the command line -----------------------------------------------------------------------

def test_cli_fuses_the_builtin_pair(tmp_path, capsys):
    out = tmp_path / "fused.ply"
    assert main(["fuse", "-o", str(out), "--json", "-q"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["seam_gap"] == 0.0 and report["seam_ring_step"] < 0.005
    assert report["landmarks"] == 68 and "ICT FaceKit" in report["pairing"]
    assert report["registration_folds"] == 0 and report["landmark_residual_max"] < 0.005
    from bemap.applications.fuse import builtin_pair

    pair = builtin_pair()
    fused = read_mesh(out)
    np.testing.assert_array_equal(fused.faces, pair.head.faces)
    # another person: the face's landmarks moved off the head's by millimetres
    moved = np.linalg.norm(fused.vertices - pair.head.vertices, axis=1)
    assert np.median(moved[pair.head_landmarks]) > 0.002                 # metres


@pytest.fixture(scope="module")
def files(tmp_path_factory, pair):
    d = tmp_path_factory.mktemp("fuse")
    h, f = pair
    write_mesh(d / "head.ply", h.mesh)
    write_mesh(d / "face.ply", f.mesh)
    (d / "head.json").write_text(json.dumps(h.landmarks.tolist()))
    (d / "face.json").write_text(json.dumps(f.landmarks.tolist()))
    (d / "short.json").write_text(json.dumps(f.landmarks[:7].tolist()))
    return d


def test_cli_fuses_files_with_a_plot(files, capsys):
    d = files
    code = main(["fuse", str(d / "head.ply"), str(d / "face.ply"), "--head-landmarks",
                 str(d / "head.json"), "--face-landmarks", str(d / "face.json"), "-o",
                 str(d / "out.obj"), "--plot", str(d / "fuse.png")])
    assert code == 0
    assert (d / "out.obj").stat().st_size > 0 and (d / "fuse.png").stat().st_size > 10_000
    assert "seam gap 0.000 %" in capsys.readouterr().out


@pytest.mark.parametrize("extra, code, message", [
    (["HEAD"], 2, "with a HEAD"),
    (["HEAD", "FACE", "--head-landmarks", "H", "--face-landmarks", "SHORT"], 1, "same number"),
    (["HEAD", "FACE", "--head-landmarks", "MISSING", "--face-landmarks", "F"], 1, "cannot read"),
    (["--margin", "-1"], 2, "margin"),
    (["--iterations", "0"], 2, "--iterations"),
    (["HEAD", "FACE", "--head-landmarks", "H", "--face-landmarks", "F", "--region", "H"], 1,
     "empty"),
])
def test_cli_errors_are_one_line_and_write_nothing(files, capsys, extra, code, message):
    d = files
    sub = {"HEAD": str(d / "head.ply"), "FACE": str(d / "face.ply"), "H": str(d / "head.json"),
           "F": str(d / "face.json"), "SHORT": str(d / "short.json"),
           "MISSING": str(d / "nope.json")}
    out = d / "never.ply"
    assert main(["fuse", *[sub.get(a, a) for a in extra], "-o", str(out)]) == code
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_cli_fills_the_holes_of_a_face_when_asked(files, capsys, tmp_path):
    from bemap.mesh.repair import remove_unreferenced

    d = files
    f = face_surface(rings=14)
    V = f.mesh.vertices
    mouth = (V[f.landmarks[10]] + V[f.landmarks[11]]) / 2  # between the lips
    order = np.argsort(np.linalg.norm(V - mouth, axis=1))
    v = next(int(i) for i in order if i not in f.landmarks)
    fan = (f.mesh.faces == v).any(axis=1)                   # a hole: the fan of one vertex
    holed = remove_unreferenced(TriMesh(V, f.mesh.faces[~fan]))
    kept = np.searchsorted(holed.kept_vertices, f.landmarks)
    assert np.array_equal(holed.kept_vertices[kept], f.landmarks)   # no landmark in the hole
    write_mesh(tmp_path / "holed.ply", holed.mesh)
    (tmp_path / "holed.json").write_text(json.dumps(kept.tolist()))
    argv = ["fuse", str(d / "head.ply"), str(tmp_path / "holed.ply"), "--head-landmarks",
            str(d / "head.json"), "--face-landmarks", str(tmp_path / "holed.json"), "-o",
            str(tmp_path / "fused.ply"), "-q"]
    assert main(argv) == 1 and "fill the holes" in capsys.readouterr().err
    assert main([*argv, "--fill-holes", "--json"]) == 0 and (tmp_path / "fused.ply").is_file()
    rep = json.loads(capsys.readouterr().out)
    assert rep["face_filled_loops"] == [len(f.mesh.faces[fan])] and rep["face_added_vertices"] >= 1


def test_cli_refuses_a_face_that_is_not_a_disk(files, capsys, tmp_path):
    d = files
    h, f = head_surface(points=2500), face_surface(rings=14)
    two = TriMesh(np.vstack([f.mesh.vertices, f.mesh.vertices + np.array([5, 0, 0])]),
                  np.vstack([f.mesh.faces, f.mesh.faces + f.mesh.n_vertices]))
    write_mesh(tmp_path / "two.ply", two)
    code = main(["fuse", str(d / "head.ply"), str(tmp_path / "two.ply"), "--head-landmarks",
                 str(d / "head.json"), "--face-landmarks", str(d / "face.json"), "-o",
                 str(tmp_path / "x.ply")])
    assert code == 1 and "component" in capsys.readouterr().err
    assert h.mesh.n_vertices > 0


# ---- the real pair --------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("scan", ["chy_1", "chy_4"])
def test_the_ict_head_and_a_scanned_face_fuse_without_a_gap(scan):
    head = read_mesh(shared_mesh("faces_ict/ict_head_neutral.ply"))
    face = read_mesh(shared_mesh(f"faces_scans/{scan}.ply"))
    P = read_landmark_list(f"{shared_mesh('faces_ict/ict_landmarks_multipie68.json')}#multipie68",
                           head)
    Q = read_landmark_list(shared_mesh("faces_scans/face_scan_landmarks.json"), face, name=scan)
    P, Q, _ = pair_landmarks(P, Q)
    fu = fuse(head, face, P, Q)
    r = fu.report
    assert r["seam_gap"] <= 0.005 and r["seam_ring_step"] <= 0.005
    assert r["registration_folds"] == 0
    assert r["landmark_residual_max"] < 0.005
    # the seam's normals turn no more than the head's own do there, give or take 2 degrees
    assert r["normal_jump_deg"] <= r["normal_jump_before_deg"] + 2.0
    require_disk(fu.region.filled.mesh)
    assert fu.region.vertices.size > 3000


def test_talking_head_frames_show_the_whole_head_and_move_the_mouth():
    from bemap.applications.broadcast import broadcast_frames, viseme_surfaces
    from bemap.applications.broadcast.faces import _distinct_nearest
    from bemap.applications.broadcast.pipeline import _fuse_head
    from bemap.applications.broadcast.text import make_timeline, text_to_units

    fs = {k: face_surface(k, rings=12, rng=i) for i, k in enumerate(["neutral", "open"])}
    F, surf, _ = viseme_surfaces(fs)
    surf = {**surf, **{k: surf["neutral"] for k in ("closed", "labiodental", "rounded", "spread",
                                                   "mid", "alveolar", "velar")}}
    tl = make_timeline(text_to_units("八"))
    frames = broadcast_frames(tl, F, surf, 25)
    h = head_surface(points=2500)
    neutral = fs["neutral"]
    Q = _distinct_nearest(surf["neutral"], neutral.mesh.vertices[neutral.landmarks])
    HF, out, _, info, _ = _fuse_head(h.mesh, h.landmarks, F, surf["neutral"], frames, Q,
                                  frames[:, Q] - surf["neutral"][Q], None)
    assert out.shape == (len(frames), h.mesh.n_vertices, 3)
    np.testing.assert_array_equal(HF, h.mesh.faces)
    lip = h.landmarks[11]                                    # the lower lip's centre
    motion = np.linalg.norm(out[:, lip] - out[0, lip], axis=1).max()
    back = np.flatnonzero(h.mesh.vertices[:, 2] < -0.5)      # the back of the head stays
    assert motion > 0.02 and np.abs(out[:, back] - out[0, back]).max() < 1e-3 * motion
    assert info["fusion"]["seam_gap"] == 0.0


def test_the_built_in_heads_eyeballs_sit_in_its_eyes_and_follow_the_fused_ones():
    """The issue's empty eye holes: the fused built-in head is its skin alone. Its eyeballs
    (the talking head's) are drawn in them: each sits behind its own eye's landmarks, and
    moves by their mean move (a translated head carries them exactly)."""
    from bemap.applications.fuse import builtin_eyes, builtin_pair, follow_eyes

    e, pair = builtin_eyes(), builtin_pair()
    for ball, lm in zip(e.eyes, e.landmarks, strict=True):
        gap = np.linalg.norm(e.vertices[ball].mean(axis=0) - pair.head.vertices[lm].mean(axis=0))
        assert gap < 0.02, gap                               # within 2 cm: its own eye
    assert not set(e.eyes[0].tolist()) & set(e.eyes[1].tolist())
    shift = np.array([0.01, -0.02, 0.005])
    after = pair.head.vertices.copy()
    after[e.landmarks[0]] += shift                           # only the first eye's corners
    moved = follow_eyes(e, pair.head.vertices, after)
    assert np.allclose(moved[e.eyes[0]] - e.vertices[e.eyes[0]], shift)
    assert np.array_equal(moved[e.eyes[1]], e.vertices[e.eyes[1]])


@pytest.fixture(scope="module")
def builtin_fusion():
    from bemap.applications.fuse import builtin_pair

    pair = builtin_pair()
    return pair, fuse(pair.head, pair.face, pair.head_landmarks, pair.face_landmarks)


def _dropped_jaw(face, Q, *, upper_follows: bool = True):
    """The built-in face with its jaw dropped below the closed lip line (ibug 68: inner lips
    60-67), the skin on the line stretched across the opening as on a scan; the inner-lip
    points on a closed face cross (62, upper, lies 0.6 mm below 66): each moves with its
    own lip, or (`upper_follows` False) the upper ones are dragged with the lower lip, as
    a registration of an open scan left chy_6's."""
    V = face.vertices
    line = 0.5 * (V[Q[62], 1] + V[Q[66], 1])
    width = abs(V[Q[64], 0] - V[Q[60], 0])
    drop = 0.6 * width
    below = np.clip((line - V[:, 1]) / (0.02 * width), 0, 1)
    side = np.clip(1 - np.abs(V[:, 0] - 0.5 * (V[Q[60], 0] + V[Q[64], 0])) / (1.6 * width), 0, 1)
    opened = V.copy()
    opened[:, 1] -= drop * below * side
    opened[Q[65:68], 1] = V[Q[65:68], 1] - drop
    opened[Q[61:64]] = V[Q[61:64]]
    if not upper_follows:
        opened[Q[61:64], 1] -= drop
    return opened, drop


def _rim_moves(pair, fu, frame):
    """The largest fall of the head's upper mouth rim and of its lower one in `frame`."""
    from bemap.mesh.topology import boundary_loops

    H, P = fu.mesh.vertices, pair.head_landmarks
    rim = min(boundary_loops(pair.head),
              key=lambda loop: np.linalg.norm(H[loop] - H[P[62]], axis=1).min())
    a, b = sorted(int(np.argmin(np.linalg.norm(H[rim] - H[P[k]], axis=1))) for k in (60, 64))
    arcs = [rim[a:b + 1], np.concatenate([rim[b:], rim[:a + 1]])]
    upper = max(arcs, key=lambda arc: H[arc, 1].mean())   # the head's lips cross too
    lower = np.setdiff1d(rim, upper)
    return (float(-(frame[upper, 1] - H[upper, 1]).min()),
            float(-(frame[lower, 1] - H[lower, 1]).min()))


def test_an_opening_jaw_leaves_the_heads_upper_lip_where_it_is(builtin_fusion):
    """The tear of `broadcast --faces DIR --head HEAD`: a face scanned with closed lips
    stretches its lip line across every opening, and the head's upper lip rim, registered
    onto that line, was dragged down with the lower lip (shreds in the video). The head's own
    mouth now follows the landmarks on the head, whose lips meet only at the corners."""
    pair, fu = builtin_fusion
    opened, drop = _dropped_jaw(pair.face, pair.face_landmarks)
    out = fuse_frames(fu, np.stack([pair.face.vertices, opened]))
    np.testing.assert_allclose(out[0], fu.mesh.vertices, atol=1e-12)   # the neutral as fused
    upper, lower = _rim_moves(pair, fu, out[1])
    assert upper < 0.05 * drop, upper / drop   # 1 % (14.5 % when it followed the face)
    assert lower > 0.3 * drop                   # the jaw opened


def test_the_landmarks_own_motion_overrides_frames_that_lost_them(builtin_fusion):
    """The remesh vertex nearest an upper inner-lip landmark of closed lips can lie across
    their contact line, and an open shape carries it with the lower lip (chy_6's, 2.5 cm
    off): the head's upper lip then hung into the opening. Given the
    landmarks' own motion (the shapes' landmark lists blended as their surfaces are), the
    head follows it and not the frame's vertices."""
    pair, fu = builtin_fusion
    Q = pair.face_landmarks
    lost, drop = _dropped_jaw(pair.face, Q, upper_follows=False)
    right, _ = _dropped_jaw(pair.face, Q)
    frames = np.stack([pair.face.vertices, lost])
    hung = _rim_moves(pair, fu, fuse_frames(fu, frames)[1])[0]
    motion = np.stack([np.zeros((Q.size, 3)), right[Q] - pair.face.vertices[Q]])
    kept = _rim_moves(pair, fu, fuse_frames(fu, frames, landmark_motion=motion)[1])[0]
    assert hung > 0.5 * drop and kept < 0.05 * drop, (hung / drop, kept / drop)
    with pytest.raises(ValueError, match="landmark motion of shape"):
        fuse_frames(fu, frames, landmark_motion=motion[:, :3])


def test_a_fused_built_in_head_talks_with_its_eyeballs_behind_its_lids():
    """`broadcast --faces DIR --head` into the built-in head's skin showed empty eye holes.
    Its eyeballs are added as sclera, iris and pupil parts; they move with the head, and
    when a scan's squint draws the lids back over them they go back as far as the lid point
    that moved farthest (the iris disc showed through the upper lid with the mean move)."""
    from bemap.applications.broadcast.pipeline import _with_builtin_eyes
    from bemap.applications.fuse import builtin_eyes, builtin_pair

    pair, e = builtin_pair(), builtin_eyes()
    H = pair.head.vertices
    view = np.array([0.0, 0.0, 1.0])
    squint = H.copy()
    lm = e.landmarks[0]
    squint[lm[[1, 2]]] -= [0.0, 0.002, 0.003]        # the upper lid: down and 3 mm back
    step = np.array([0.01, 0.0, 0.0])
    frames = np.stack([H, squint, H + step])
    F, out, parts, colors = _with_builtin_eyes(pair.head, pair.head.faces, frames, view)
    n = pair.head.n_vertices
    assert sorted(np.concatenate(list(parts.values())).tolist()) == list(range(len(F)))
    assert set(parts) == {"skin", "sclera", "iris", "pupil"}
    np.testing.assert_array_equal(out[:, :n], frames)                  # the head untouched
    np.testing.assert_allclose(out[0, n:], e.vertices)                 # at rest: in place
    np.testing.assert_allclose(out[2, n:], e.vertices + step)          # with the head
    ball = n + e.eyes[0]
    back = out[1, ball, 2] - e.vertices[e.eyes[0], 2]
    np.testing.assert_allclose(back, -0.003)                           # as far as the lid
    np.testing.assert_allclose(out[1, n + e.eyes[1]], e.vertices[e.eyes[1]])
    assert colors["iris"].shape == (len(out[0]), 3)


def test_a_fused_built_in_head_opens_its_own_jaw_behind_the_scanned_lips():
    """The fused built-in head showed a dark hole for a mouth. Its inside (socket, throat,
    gums, teeth, tongue) is added: back by TEETH_BACK behind closed lips (a slit shows the
    dim inside, not the teeth), and opened by the head's jawOpen as far as the fused lower
    lip drops."""
    from bemap.applications.broadcast.head import INTERIOR, load_talking_head
    from bemap.applications.broadcast.pipeline import TEETH_BACK, _with_builtin_mouth
    from bemap.applications.fuse import builtin_pair

    pair, th = builtin_pair(), load_talking_head()
    H, P = pair.head.vertices, pair.head_landmarks
    view = np.array([0.0, 0.0, 1.0])
    jaw = th.model_offsets[th.model_names.index("jawOpen")]
    opened = H.copy()
    opened[P[65:68], 1] -= 0.02                                  # the lower lip 2 cm down
    frames = np.stack([H, opened])
    colors = {"skin": np.zeros((len(H), 3))}
    F, out, parts, shade = _with_builtin_mouth(pair.head, pair.head.faces, frames,
                                               {"skin": np.arange(pair.head.n_faces)}, colors,
                                               H, view)
    assert set(parts) == {"skin", *INTERIOR}
    n = len(H)
    used = np.unique(np.concatenate([th.faces[th.parts[p]] for p in INTERIOR]))
    np.testing.assert_allclose(out[0, n:], th.vertices[used] - [0.0, 0.0, TEETH_BACK])
    moved = out[1, n:] - out[0, n:]
    lower = np.abs(jaw[used]).sum(axis=1) > 1e-6                # what jawOpen moves
    assert moved[lower, 1].min() < -0.005 and np.abs(moved[~lower]).max() < TEETH_BACK + 1e-6
    assert shade["teeth"].shape == (len(out[0]), 3) and len(F) == sum(map(len, parts.values()))


def test_the_bilabial_shapes_landmarks_close_their_lips_as_the_neutrals():
    """chy_2, the scanned closure, has its inner lips 2.0-2.7 mm apart: through that slit the
    fused head showed its teeth. The closure's inner-lip pairs meet, as far apart as the
    neutral's, at their own midpoints; other shapes keep theirs."""
    from bemap.applications.broadcast.pipeline import _seal_lips

    rng = np.random.default_rng(0)
    marks = {k: rng.normal(size=(51, 3)) for k in ("neutral", "closed", "open")}
    before = {k: v.copy() for k, v in marks.items()}
    _seal_lips(marks, {"closed"})
    up, lo = [44, 45, 46], [50, 49, 48]
    N, C, B = marks["neutral"], marks["closed"], before["closed"]
    np.testing.assert_allclose(C[up] - C[lo], N[up] - N[lo])
    np.testing.assert_allclose(C[up] + C[lo], B[up] + B[lo])
    np.testing.assert_array_equal(np.delete(C, up + lo, axis=0), np.delete(B, up + lo, axis=0))
    np.testing.assert_array_equal(marks["open"], before["open"])

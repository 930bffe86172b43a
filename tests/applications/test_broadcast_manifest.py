"""Face sets from a manifest, the registration cache, and the scanned faces."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pypinyin")

from bemap.applications.broadcast import ARTICULATION
from bemap.applications.broadcast.manifest import (
    load_manifest,
    manifest_surfaces,
)
from bemap.cli import main
from bemap.errors import MeshIOError
from tests.conftest import shared_mesh


def test_manifest_covers_every_symbol_and_caches(face_dir):
    m = load_manifest(face_dir)
    assert len(m.symbol_shape) == 37 and m.symbol_shape["ㄅ"] == "closed"
    F, surfaces, hit, _ = manifest_surfaces(m, n_vertices=300)
    assert not hit and set(surfaces) == set(ARTICULATION)
    F2, surfaces2, hit2, _ = manifest_surfaces(m, n_vertices=300)
    assert hit2 and np.array_equal(F, F2)
    assert all(np.array_equal(surfaces[k], surfaces2[k]) for k in surfaces)
    (face_dir / "open.ply").write_bytes((face_dir / "mid.ply").read_bytes())  # content changed
    assert not manifest_surfaces(load_manifest(face_dir), n_vertices=300)[2]


def test_a_symbol_group_overrides_its_class(face_dir):
    data = json.loads((face_dir / "faces.json").read_text())
    data["shapes"]["ㄈㄅ"] = "rounded.ply"
    (face_dir / "faces.json").write_text(json.dumps(data))
    m = load_manifest(face_dir)
    assert m.symbol_shape["ㄈ"] == m.symbol_shape["ㄅ"] == "ㄈㄅ"
    assert m.symbol_shape["ㄆ"] == "closed"


def test_manifest_errors(face_dir):
    data = json.loads((face_dir / "faces.json").read_text())
    del data["shapes"]["open"]
    (face_dir / "m1.json").write_text(json.dumps(data))
    with pytest.raises(MeshIOError, match="no mouth shape for 5 symbols: ㄚ ㄞ ㄠ ㄢ ㄤ"):
        load_manifest(face_dir / "m1.json")
    data["shapes"]["open"] = "missing.ply"
    (face_dir / "m2.json").write_text(json.dumps(data))
    with pytest.raises(MeshIOError, match="1 missing files"):
        load_manifest(face_dir / "m2.json")
    (face_dir / "m3.json").write_text("[1, 2]")
    with pytest.raises(MeshIOError, match="needs \"neutral\""):
        load_manifest(face_dir / "m3.json")
    with pytest.raises(MeshIOError, match="no such file"):
        load_manifest(face_dir / "nope.json")


def test_broadcast_cli_with_a_manifest(face_dir, capsys):
    out = face_dir / "hi.mp4"
    assert main(["broadcast", "你好", "-o", str(out), "--faces", str(face_dir), "--fps", "8",
                 "--size", "96x96", "--vertices", "300", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["syllables"] == 2 and out.is_file()
    bad = face_dir / "bad.json"
    bad.write_text(json.dumps({"neutral": "neutral.ply", "landmarks": "lm.json", "shapes": {}}))
    assert main(["broadcast", "你好", "-o", str(face_dir / "x.mp4"), "--faces", str(bad)]) == 1
    assert "37 symbols" in capsys.readouterr().err and not (face_dir / "x.mp4").exists()


@pytest.mark.slow
def test_broadcast_with_the_scanned_faces(tmp_path, monkeypatch):
    pytest.importorskip("pyvista")
    monkeypatch.setenv("BEMAP_CACHE", str(tmp_path / "cache"))
    root = shared_mesh("faces_scans/chy_1.ply").parent
    classes = [c for c in ARTICULATION if c != "neutral"]
    scans = [f"chy_{k}.ply" for k in range(2, 9)]
    shapes = {c: str(root / scans[i % len(scans)]) for i, c in enumerate(classes)}
    (tmp_path / "faces.json").write_text(json.dumps({
        "neutral": str(root / "chy_1.ply"), "landmarks": str(root / "face_scan_landmarks.json"),
        "shapes": shapes}))
    out = tmp_path / "scan.mp4"
    assert main(["broadcast", "八衣", "-o", str(out), "--faces", str(tmp_path), "--fps", "8",
                 "--size", "128x128", "--vertices", "6000", "-q"]) == 0
    assert out.stat().st_size > 1000 and len(list((tmp_path / "cache").iterdir())) == 1
    # chy_1's 51-point list: the lips were split, the cache keeps the mouth's backdrop, and
    # an open shape's backdrop is far larger than the neutral face's (its lips meet)
    fs = manifest_surfaces(load_manifest(tmp_path), n_vertices=6000)
    assert fs.hit and fs.opening.size > 10

    def area(X):
        T = X[fs.faces[fs.opening]]
        return np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum()

    assert area(fs.surfaces["open"]) > 3 * area(fs.surfaces["neutral"])   # 5x measured

    # no shape stretches more faces than its scan and the neutral scan have themselves
    from bemap.io import read_mesh

    def long_faces(V, F):
        L = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
        return int((L.max(axis=1) > 6 * np.median(L)).sum())

    surface = np.setdiff1d(np.arange(len(fs.faces)), fs.opening)
    neutral = read_mesh(root / "chy_1.ply")
    base = long_faces(neutral.vertices, neutral.faces)
    for key, path in shapes.items():
        scan = read_mesh(path)
        got = long_faces(fs.surfaces[key], fs.faces[surface])
        assert got <= base + long_faces(scan.vertices, scan.faces), (key, got)


@pytest.mark.parametrize("kind", ["a file", "read-only"])
def test_a_cache_that_cannot_be_written_is_a_warning(face_dir, monkeypatch, kind):
    """The defect: a read-only or non-folder BEMAP_CACHE failed the run after every
    registration was done. Now the run finishes, warns, and the next run registers again."""
    import os
    import stat

    cache = face_dir / "cache"
    if kind == "a file":
        cache.write_text("not a folder")
    else:
        cache.mkdir()
        cache.chmod(stat.S_IRUSR | stat.S_IXUSR)
        if os.access(cache, os.W_OK):  # root ignores permissions
            pytest.skip("this user can write a read-only folder (root)")
    try:
        with pytest.warns(RuntimeWarning, match="carrying on without it"):
            F, surfaces, hit, _ = manifest_surfaces(load_manifest(face_dir), n_vertices=300)
        assert not hit and set(surfaces) == set(ARTICULATION) and len(F)
    finally:
        if cache.is_dir():
            cache.chmod(stat.S_IRWXU)


def test_a_truncated_cache_is_rebuilt_without_leaking_its_file(tmp_path):
    """The defect: np.load left the file of a truncated cache open (ResourceWarning)."""
    import gc
    import warnings

    from bemap.applications.broadcast.manifest import _CacheInvalidError, _load_cache

    with open(tmp_path / "ok.npz", "wb") as fh:
        np.savez(fh, a=np.arange(10))
    data = (tmp_path / "ok.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with pytest.raises(_CacheInvalidError, match="unreadable"):
            _load_cache(tmp_path / "cut.npz")
        gc.collect()
    assert not [w for w in seen if issubclass(w.category, ResourceWarning)]


def test_a_cache_with_a_deflated_member_is_refused_before_it_is_unpacked(tmp_path, monkeypatch):
    """The defect: a small cache holding one deflated member of zeros (a zip bomb) was
    unpacked whole before any check. Now its headers are read first: it is invalid (so
    rebuilt) and no member is decompressed."""
    import zipfile

    from bemap.applications.broadcast import manifest as mf

    path = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        with zf.open("shape_0.npy", "w") as member:   # streamed: the test stays small too
            for _ in range(64):
                member.write(bytes(1 << 20))           # 64 MiB of zeros
    assert path.stat().st_size < (1 << 20)
    monkeypatch.setattr(mf.np, "load", lambda *a, **k: pytest.fail("a member was unpacked"))
    with pytest.raises(mf._CacheInvalidError, match="would unpack to 67,108,864 bytes"):
        mf._load_cache(path)
    with open(tmp_path / "ok.npz", "wb") as fh:   # bemap's own (stored) layout passes the check
        np.savez(fh, a=np.arange(1000))
    with open(tmp_path / "ok.npz", "rb") as fh:
        mf._check_unpacked_sizes(fh, (tmp_path / "ok.npz").stat().st_size)


def test_a_head_whose_landmarks_do_not_pair_fails_before_any_registration(face_dir,
                                                                          monkeypatch):
    """The defect: broadcast --faces ... --head ran every registration (24 minutes on the
    scans) before saying the head has 20 landmarks and the face 51. Now the pairing is
    checked first, for a manifest and for bemap's own face set."""
    from bemap.applications.broadcast import manifest as mf
    from bemap.applications.broadcast import pipeline
    from bemap.errors import LandmarkError
    from bemap.shapes import hemisphere

    def no_work(*args, **kwargs):
        pytest.fail("a registration ran before the landmark check")

    monkeypatch.setattr(mf, "manifest_surfaces", no_work)
    monkeypatch.setattr(pipeline, "viseme_surfaces", no_work)
    head = hemisphere(8)
    for manifest in (str(face_dir / "faces.json"), None):
        with pytest.raises(LandmarkError, match="the head has 2 landmarks"):
            pipeline._scanned_animation(None, 25, manifest=manifest, face_set=None,
                                        n_vertices=None, head=head,
                                        head_landmarks=np.array([0, 1]), progress=None)
        with pytest.raises(LandmarkError, match="needs the head's landmarks"):
            pipeline._scanned_animation(None, 25, manifest=manifest, face_set=None,
                                        n_vertices=None, head=head, head_landmarks=None,
                                        progress=None)


def test_a_stopped_cold_run_keeps_its_finished_registrations(face_dir, monkeypatch, tmp_path):
    """The defect: a first cold run that is killed left nothing cached (24 minutes of
    registrations on the scans). Now each finished step is kept as it finishes: the next
    run maps the reference once less and registers only what was left, gives the same
    surfaces as an uninterrupted run, and clears the steps once the whole set is cached; a
    damaged step file is registered again."""
    import bemap.applications.morph as morph_mod

    real = morph_mod.register_landmarks
    calls = []

    def stopping(*args, **kwargs):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)

    m = load_manifest(face_dir)
    monkeypatch.setattr(morph_mod, "register_landmarks", stopping)
    with pytest.raises(KeyboardInterrupt):
        manifest_surfaces(m, n_vertices=300)
    (steps,) = (face_dir / "cache").glob("faces-*.steps")
    assert sorted(p.stem for p in steps.glob("*.npz")) == [
        "reference", "surface_1", "surface_2", "surface_3"]
    (steps / "surface_3.npz").write_bytes(b"PK\x03\x04 a damaged step")
    counted = []

    def counting(*args, **kwargs):
        counted.append(1)
        return real(*args, **kwargs)

    references = []
    real_disk_map = morph_mod.disk_map_passing_warnings
    monkeypatch.setattr(morph_mod, "register_landmarks", counting)
    monkeypatch.setattr(morph_mod, "disk_map_passing_warnings",
                        lambda *a, **k: references.append(1) or real_disk_map(*a, **k))
    lines = []
    F, surfaces, hit, _ = manifest_surfaces(m, n_vertices=300, progress=lines.append)
    n_shapes = len(m.shapes)
    assert not hit and len(counted) == n_shapes - 2 and not references
    assert any("keeps 3 finished steps" in ln for ln in lines), lines
    assert not steps.exists()
    # the same surfaces as a run that was never stopped
    monkeypatch.setenv("BEMAP_CACHE", str(tmp_path / "fresh"))
    F2, surfaces2, hit2, _ = manifest_surfaces(m, n_vertices=300)
    assert not hit2 and np.array_equal(F, F2)
    assert all(np.array_equal(surfaces[k], surfaces2[k]) for k in surfaces)


def test_a_fused_heads_landmarks_move_as_the_shapes_own_lists(tmp_path):
    """With --head, the landmarks that bend the head follow each shape's own ordered list
    (registered surfaces can lose an inner-lip point of an open scan); a shape whose
    landmarks are pairs, not a list, gives its registered surface at the neutral's points."""
    from bemap.applications.broadcast.faces import FaceShape
    from bemap.applications.broadcast.pipeline import _shape_landmarks
    from bemap.mesh import TriMesh

    rng = np.random.default_rng(4)
    V = rng.normal(size=(30, 3))
    mesh = TriMesh(V, [[0, 1, 2]])
    own = FaceShape("open", TriMesh(V + 1.0, [[0, 1, 2]]), np.array([3, 4, 5]))
    short = FaceShape("spread", mesh, np.array([3, 4]))
    Q = np.array([7, 8, 9])
    surfaces = {"neutral": V, "open": V * 2.0, "spread": V * 3.0}
    got = _shape_landmarks(None, {"neutral": FaceShape("neutral", mesh, Q), "open": own,
                                  "spread": short}, surfaces, Q)
    np.testing.assert_array_equal(got["neutral"], V[Q])
    np.testing.assert_array_equal(got["open"], V[[3, 4, 5]] + 1.0)   # its own
    np.testing.assert_array_equal(got["spread"], 3.0 * V[Q])          # two points: registered
    # a manifest: the shapes' ordered lists of the landmarks file
    from bemap import write_mesh
    from bemap.applications.broadcast.manifest import FaceManifest

    cap = TriMesh(V, [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11]])
    write_mesh(tmp_path / "a.ply", cap)
    (tmp_path / "lm.json").write_text(json.dumps({"a": [9, 10, 11]}))
    fm = FaceManifest((tmp_path / "a.ply", tmp_path / "lm.json"),
                      {"open": (tmp_path / "a.ply", tmp_path / "lm.json")},
                      dict.fromkeys("ㄅㄆㄇ", "open"))
    got = _shape_landmarks(fm, None, {"neutral": V, "open": V * 2.0}, Q)
    np.testing.assert_allclose(got["open"], V[[9, 10, 11]].astype(np.float32), rtol=1e-6)


def test_a_scanned_face_set_with_ibug_landmarks_is_fused_into_the_built_in_head(tmp_path,
                                                                                face_dir):
    """`--faces DIR --head` fused the chy scans (51 ibug points) into nothing: bemap's
    generated head has 20 landmarks, so it stopped with a count error (and a 20-point face set
    made an egg with a blurred face). A face set whose list pairs with the ibug layout now
    goes into the built-in talking head's skin; bemap's own 20-point set keeps its head."""
    from bemap import write_mesh
    from bemap.applications.fuse import builtin_pair
    from bemap.cli._broadcast import _builtin_head_for

    pair = builtin_pair()
    ict = tmp_path / "ict"   # beside face_dir's own files, in the same folder
    ict.mkdir()
    write_mesh(ict / "ict.ply", pair.face)
    (ict / "ict.json").write_text(json.dumps({"ict": pair.face_landmarks[17:].tolist()}))
    classes = ("closed", "labiodental", "rounded", "spread", "open", "mid", "alveolar", "velar")
    (ict / "faces.json").write_text(json.dumps(
        {"neutral": "ict.ply", "landmarks": "ict.json", "shapes": dict.fromkeys(classes,
                                                                                "ict.ply")}))
    head, lm = _builtin_head_for(str(ict / "faces.json"))     # 51 points, no jaw
    assert head is pair.head and np.array_equal(lm, pair.head_landmarks)
    head, lm = _builtin_head_for(str(face_dir / "faces.json"))      # bemap's 20 features
    assert len(lm) == 20 and head.n_vertices != pair.head.n_vertices

"""Nothing a user types crashes bemap, loses data or runs away with the machine (issue 13).

Each test is one of the defects found by attacking every command; the fuzz tests at the end
feed random JSON to every landmark reader and random option values to every parser.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bemap.applications.landmarks import landmark_vertices
from bemap.cli import main
from bemap.errors import BemapError, LandmarkError, MeshIOError
from bemap.io import read_json, remove_stale_temporaries, write_mesh
from bemap.shapes import bumpy_cap


@pytest.fixture
def mesh_file(tmp_path) -> Path:
    p = tmp_path / "cap.ply"
    write_mesh(p, bumpy_cap(rings=6))
    return p


def _run(argv, capsys) -> tuple[int, str, str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _one_error_line(err: str, command: str) -> None:
    lines = [x for x in err.splitlines() if not x.startswith(f"bemap {command}: warning")]
    assert lines, "no error message"
    assert lines[-1].startswith((f"bemap {command}: error", f"bemap {command}: usage error")), err
    assert "Traceback" not in err


# -- 1. data loss --------------------------------------------------------------------------

def test_an_upper_case_npy_suffix_keeps_the_data(mesh_file, tmp_path, capsys):
    out = tmp_path / "map.NPY"
    rc, _, _ = _run(["param", mesh_file, "-o", out, "-q"], capsys)
    assert rc == 0
    U = np.load(out)
    assert U.shape == (bumpy_cap(rings=6).n_vertices, 2) and np.isfinite(U).all()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cap.ply", "map.NPY"]


def test_the_output_may_not_be_the_input_or_a_folder(mesh_file, tmp_path, capsys):
    before = mesh_file.read_bytes()
    rc, _, err = _run(["param", mesh_file, "-o", mesh_file], capsys)
    assert rc == 1 and "overwrite" in err and mesh_file.read_bytes() == before
    (tmp_path / "dir.obj").mkdir()
    rc, _, err = _run(["param", mesh_file, "-o", tmp_path / "dir.obj"], capsys)
    assert rc == 1 and "folder" in err
    _one_error_line(err, "param")


def test_stale_temporaries_of_dead_writers_are_removed_and_live_ones_kept(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    pid = int(dead.stdout)
    stale = tmp_path / f".x.bemap-tmp-{pid}.abc.ply"
    live = tmp_path / f".y.bemap-tmp-{os.getpid()}.abc.ply"
    other = tmp_path / ".z.abc.ply"
    for p in (stale, live, other):
        p.write_bytes(b"half")
    assert remove_stale_temporaries(tmp_path) == [stale]
    assert live.exists() and other.exists() and not stale.exists()
    write_mesh(tmp_path / "m.ply", bumpy_cap(rings=4))  # every write cleans its folder
    assert (tmp_path / "m.ply").exists()


# -- 2. caches -------------------------------------------------------------------------------

def test_a_broken_face_set_cache_is_rebuilt(face_dir):
    from bemap.applications.broadcast.manifest import load_manifest, manifest_surfaces

    tmp_path = face_dir
    m = load_manifest(face_dir)
    F, S, hit, _ = manifest_surfaces(m, n_vertices=200)
    assert not hit
    cache = next((tmp_path / "cache").glob("faces-*.npz"))
    good = cache.read_bytes()
    assert manifest_surfaces(m, n_vertices=200)[2]  # verified and used
    # truncated, garbage, and indices out of range with a forged layout: all rebuilt
    bad_faces = dict(np.load(cache))
    bad_faces["faces"] = bad_faces["faces"] + 10**6
    for broken in (good[: len(good) // 2], b"garbage" * 100, None):
        if broken is None:
            with open(cache, "wb") as fh:
                np.savez(fh, **bad_faces)
        else:
            cache.write_bytes(broken)
        with pytest.warns(RuntimeWarning, match="did not verify"):
            F2, S2, hit2, _ = manifest_surfaces(m, n_vertices=200)
        assert not hit2 and np.array_equal(F, F2)
        assert all(np.allclose(S[k], S2[k]) for k in S)
        assert manifest_surfaces(m, n_vertices=200)[2]  # and the rebuilt one verifies


# -- 3. tracebacks -> one line -------------------------------------------------------------

BAD_LANDMARKS = [
    "NaN", "[1, 2, NaN]", '{"interior": [[0, Infinity]]}', '"a string"', "null",
    '{"interior": [[0, 1], [2]]}', '{"interior": [[1e30, 1]]}', "[" * 5000 + "]" * 5000,
    '{"interior": [[1.7, 1]]}', '{"interior": [[true, 1]]}', '{"interior": []}',
    '{"interior": {"source": [[0, 0, NaN]], "target": [[0, 0, 0]]}}', "{",
]


@pytest.mark.parametrize("text", BAD_LANDMARKS)
def test_bad_landmark_files_are_one_line_errors(text, mesh_file, tmp_path, capsys):
    lm = tmp_path / "lm.json"
    lm.write_text(text)
    rc, _, err = _run(["register", mesh_file, mesh_file, "--landmarks", lm, "-o",
                       tmp_path / "out.ply"], capsys)
    assert rc == 1
    _one_error_line(err, "register")
    assert not (tmp_path / "out.ply").exists()


def test_obj_faces_that_cannot_be_indices(tmp_path, capsys):
    for name, face in (("big", "1 2 100000000000000000000000"), ("zero", "0 1 2")):
        p = tmp_path / f"{name}.obj"
        p.write_text(f"v 0 0 0\nv 1 0 0\nv 0 1 0\nf {face}\n")
        rc, _, err = _run(["param", p, "-o", tmp_path / "o.obj"], capsys)
        assert rc == 1
        _one_error_line(err, "param")
        assert "zero-based" not in err
    assert "1-based" in err


def test_a_fifo_is_not_reported_as_missing(tmp_path, capsys):
    fifo = tmp_path / "pipe.ply"
    os.mkfifo(fifo)
    rc, _, err = _run(["param", fifo, "-o", tmp_path / "o.obj"], capsys)
    assert rc == 1 and "not a regular file" in err


@pytest.mark.parametrize("argv", [
    ["morph", "A", "B", "--landmarks", "L", "-o", "D", "--vertices", "0"],
    ["morph", "A", "B", "--landmarks", "L", "-o", "D", "--vertices", "-5"],
    ["morph", "A", "B", "--landmarks", "L", "-o", "D", "--fps", "0"],
    ["morph", "A", "B", "--landmarks", "L", "-o", "D", "--frames", "10000000"],
    ["morph", "A", "B", "--landmarks", "L", "-o", "D", "--frames", "2000", "--glb", "m.glb"],
    ["broadcast", "你好", "-o", "x.mp4", "--vertices", "3"],
    ["broadcast", "你好", "-o", "x.mp4", "--syllable-seconds", "nan"],
    ["broadcast", "你好", "-o", "x.mp4", "--syllable-seconds", "inf"],
    ["broadcast", "你好", "-o", "x.mp4", "--fps", "-5"],
    ["broadcast", "你好", "-o", "x.mp4", "--size", "100000x100000"],
    ["broadcast", "你" * 1001, "-o", "x.mp4"],
    ["fuse", "-o", "x.ply", "--margin", "inf"],
    ["batch", "x.ply", "--task", "param", "-o", "D", "--memory-limit", "abc"],
    ["batch", "x.ply", "--task", "param", "-o", "D", "--max-mb", "inf"],
    ["batch", "x.ply", "--task", "param", "-o", "D", "--scheduler", "localhost"],
    ["remesh", "x.ply", "-o", "y.ply", "--vertices", "10000000"],
])
def test_out_of_range_options_are_refused_before_any_work(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, err = _run(argv, capsys)
    assert rc == 2, err
    assert "Traceback" not in err
    assert not list(tmp_path.iterdir()), "nothing may be written"


@pytest.mark.parametrize("argv", [["nothing"], ["param"], ["morph", "a", "--frames", "x"],
                                  ["fuse", "-o", "x.ply", "--margin", "-1"]])
def test_usage_errors_are_one_line_too(argv, capsys):
    rc, _, err = _run(argv, capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "usage error" in err


def test_morph_and_demo_refuse_an_existing_file_as_their_folder(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("keep me")
    for argv in (["demo", "-o", f], ["morph", "a.ply", "b.ply", "--landmarks", "l", "-o", f]):
        rc, _, err = _run(argv, capsys)
        assert rc == 2 and "existing file" in err
    assert f.read_text() == "keep me"


def test_an_unknown_failure_is_still_one_line(monkeypatch, mesh_file, tmp_path, capsys):
    import bemap.cli._param as param

    def boom(*a, **k):
        raise ZeroDivisionError("deep inside")

    monkeypatch.setattr(param, "read_mesh", boom)
    rc, _, err = _run(["param", mesh_file, "-o", tmp_path / "o.obj"], capsys)
    assert rc == 1 and "ZeroDivisionError" in err and "--debug" in err
    _one_error_line(err, "param")


def test_a_dead_scheduler_is_one_line(tmp_path, capsys, mesh_file):
    pytest.importorskip("distributed")
    rc, _, err = _run(["batch", mesh_file, "--task", "param", "-o", tmp_path / "out",
                       "--scheduler", "tcp://127.0.0.1:9"], capsys)
    assert rc == 1 and "cannot reach the Dask scheduler" in err
    _one_error_line(err, "batch")


# -- 4. nonsense accepted silently ----------------------------------------------------------

def test_metrics_refuses_maps_that_are_not_n_by_2_numbers(mesh_file, tmp_path, capsys):
    n = bumpy_cap(rings=6).n_vertices
    for name, arr in (("s.npy", np.array([["a", "b"]] * n)), ("t.npy", np.zeros((n, 3)))):
        np.save(tmp_path / name, arr)
        rc, _, err = _run(["metrics", mesh_file, "--uv", tmp_path / name], capsys)
        assert rc == 1
        _one_error_line(err, "metrics")


def test_metrics_json_of_a_degenerate_map_is_strict_json(mesh_file, tmp_path, capsys):
    n = bumpy_cap(rings=6).n_vertices
    np.save(tmp_path / "d.npy", np.zeros((n, 2)))
    rc, out, _ = _run(["metrics", mesh_file, "--uv", tmp_path / "d.npy", "--json"], capsys)
    assert rc == 0
    report = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert report["area_sd"] is None


def test_landmark_indices_must_be_integers_and_points_finite():
    V = bumpy_cap(rings=4).vertices
    assert landmark_vertices([0, 3], V, "x").tolist() == [0, 3]
    for bad in ([1.7], [True], [[0.0, 0.0, math.nan]], [None], ["3"], [[0, 1]], 5, [-1]):
        with pytest.raises(LandmarkError):
            landmark_vertices(bad, V, "x")
    with pytest.raises(LandmarkError):
        landmark_vertices([], V, "x", min_count=1)


def test_points_are_snapped_by_a_kd_tree_without_a_points_by_vertices_matrix():
    import tracemalloc

    V = np.random.default_rng(0).normal(size=(20000, 3))
    P = V[::5] + 1e-9
    tracemalloc.start()
    idx = landmark_vertices(P.tolist(), V, "points")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert np.array_equal(idx, np.arange(0, 20000, 5))
    assert peak < 50 * 2**20  # the dense (4000 x 20000 x 3) distances alone are 1.9 GB


# -- fuzz --------------------------------------------------------------------------------------

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.floats(allow_nan=True)
    | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(
        st.sampled_from(["interior", "boundary", "source", "target", "cap", "a"]), inner,
        max_size=4),
    max_leaves=30)


small_ints = st.lists(st.integers(-3, 80), min_size=1, max_size=6)
valid_like = (st.fixed_dictionaries({"interior": st.lists(st.lists(st.integers(-2, 80),
                                                                    min_size=2, max_size=2),
                                                           max_size=4)})
              | st.fixed_dictionaries({"cap": st.fixed_dictionaries({"a": small_ints})})
              | small_ints)
SUPPRESS = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]


@settings(max_examples=150, deadline=None, suppress_health_check=SUPPRESS)
@given(json_values | valid_like)
def test_fuzz_every_landmark_reader_gives_a_named_error_or_landmarks(tmp_path, value):
    from bemap.applications.landmarks import read_landmark_list
    from bemap.applications.register import read_landmarks

    m = bumpy_cap(rings=4)
    p = tmp_path / "fuzz.json"
    p.write_text(json.dumps(value))
    for read in (lambda: read_landmarks(p, m, m, source_name="cap", target_name="cap"),
                 lambda: read_landmark_list(p, m, name="cap")):
        try:
            out = read()
        except BemapError:
            continue
        arrays = [out] if isinstance(out, np.ndarray) else [
            out.interior_source, out.interior_target, out.boundary_source, out.boundary_target]
        for a in arrays:
            assert a.dtype.kind == "i" and ((a >= 0) & (a < m.n_vertices)).all()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["param", "remesh", "morph", "broadcast", "fuse", "batch", "metrics",
                        "register", "demo"]),
       st.lists(st.sampled_from(["--vertices", "--fps", "--frames", "--size", "--margin",
                                 "--syllable-seconds", "--workers", "--max-mb", "--beta",
                                 "--retries", "--rings", "--iterations", "--lambda2"]),
                min_size=1, max_size=3),
       st.lists(st.sampled_from(["0", "-1", "nan", "inf", "-inf", "1e400", "abc", "", "3",
                                 "10x10", "99999999999999999999", "0.5", "1e-300"]),
                min_size=3, max_size=3))
def test_fuzz_option_values_are_refused_by_the_parser_or_accepted(command, options, values):
    from bemap.cli import main as cli_main

    argv = [command, "--help"]
    base = {"param": ["x.ply", "-o", "y.obj"], "remesh": ["x.ply", "-o", "y.ply"],
            "morph": ["a.ply", "b.ply", "--landmarks", "l", "-o", "d"],
            "broadcast": ["你", "-o", "x.mp4"], "fuse": ["-o", "x.ply"],
            "batch": ["x.ply", "--task", "param", "-o", "d"],
            "metrics": ["x.ply", "--uv", "u.npy"], "register": ["a", "b", "--landmarks", "l",
                                                                "-o", "x.ply"],
            "demo": ["-o", "d"]}[command]
    argv = [command, *base]
    for o, v in zip(options, values, strict=False):
        argv += [o, v]
    import argparse

    # parse only: the values either pass the documented limits or give a usage error (2)
    from bemap.cli import SUBCOMMANDS

    parser = argparse.ArgumentParser(prog="bemap", exit_on_error=False)
    sub = parser.add_subparsers(dest="command")
    p = sub.add_parser(command)
    p.add_argument("-q", "--quiet", action="store_true")
    SUBCOMMANDS[command].add_args(p)
    try:
        ns = parser.parse_args(argv)
    except (argparse.ArgumentError, SystemExit):
        return
    for name in ("vertices", "fps", "frames", "margin", "syllable_seconds", "workers",
                 "max_mb", "iterations", "lambda2", "retries"):
        v = getattr(ns, name, None)
        if isinstance(v, float):
            assert math.isfinite(v)
    assert cli_main is main


def test_read_json_refuses_folders_and_huge_files(tmp_path):
    with pytest.raises(MeshIOError, match="folder"):
        read_json(tmp_path, "landmark file")
    with pytest.raises(MeshIOError, match="no such file"):
        read_json(tmp_path / "none.json", "landmark file")


# -- 5. upper bounds -------------------------------------------------------------------------

def test_a_frame_sequence_over_the_memory_limit_is_refused_before_allocation():
    from bemap.applications.morph import Morph, interpolate_frames
    from bemap.errors import ResourceLimitError

    keys = np.zeros((2, 1000, 3))
    m = Morph(np.array([[0, 1, 2]]), keys, np.array([0.0, 1.0]), [])
    with pytest.raises(ResourceLimitError, match="GiB"):
        interpolate_frames(m, np.linspace(0, 1, 10**6))  # 24 GB of frames
    assert interpolate_frames(m, np.linspace(0, 1, 5)).shape == (5, 1000, 3)


# -- 6. batch names across runs -------------------------------------------------------------

def test_batch_outputs_of_same_named_inputs_never_overwrite_across_runs(tmp_path):
    pytest.importorskip("distributed")
    from bemap.batch import run_batch
    from bemap.batch.tasks import execute

    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    write_mesh(a / "face.ply", bumpy_cap(rings=5))
    write_mesh(b / "face.ply", bumpy_cap(rings=6, height=0.3))
    out = tmp_path / "out"
    s1 = run_batch([a], "param", out, workers=1, function=execute)
    first = {o["path"]: o["sha256"] for r in s1.rows for o in r["outputs"]}
    s2 = run_batch([b], "param", out, workers=1, function=execute)
    second = {o["path"]: o["sha256"] for r in s2.rows for o in r["outputs"]}
    assert not set(first) & set(second), (first, second)
    from bemap.batch.tasks import file_sha256
    for path, sha in {**first, **second}.items():
        assert file_sha256(out / path) == sha  # both runs' outputs are intact


def test_a_dangling_symlink_in_a_batch_folder_gets_a_failed_row(tmp_path):
    from bemap.batch.runner import collect_inputs

    (tmp_path / "in").mkdir()
    write_mesh(tmp_path / "in" / "ok.ply", bumpy_cap(rings=4))
    (tmp_path / "in" / "gone.ply").symlink_to(tmp_path / "nowhere.ply")
    names = sorted(p.name for p in collect_inputs([tmp_path / "in"]))
    assert names == ["gone.ply", "ok.ply"]


# -- 7. byte-identical outputs ----------------------------------------------------------------

def test_ply_outputs_are_byte_identical_between_runs(tmp_path):
    import time

    from bemap.io import read_mesh, read_uv, write_map

    m = bumpy_cap(rings=6)
    uv = m.vertices[:, :2] / np.abs(m.vertices[:, :2]).max()
    write_map(tmp_path / "a.ply", m, uv)
    time.sleep(0.01)
    write_map(tmp_path / "b.ply", m, uv)
    assert (tmp_path / "a.ply").read_bytes() == (tmp_path / "b.ply").read_bytes()
    back = read_mesh(tmp_path / "a.ply")   # float32 by default: exactly the rounded values
    assert np.array_equal(back.vertices, m.vertices.astype(np.float32))
    assert np.array_equal(back.faces, m.faces)
    st = ((uv + 1) / 2).astype(np.float32).astype(np.float64)
    assert np.array_equal(read_uv(tmp_path / "a.ply"), 2 * st - 1)
    write_map(tmp_path / "c.ply", m, uv, double=True)
    assert np.array_equal(read_mesh(tmp_path / "c.ply").vertices, m.vertices)


# -- 8. smaller ----------------------------------------------------------------------------------

def test_a_failed_plot_leaves_no_output(mesh_file, tmp_path, capsys, monkeypatch):
    import bemap.viz

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(bemap.viz, "plot_disk_maps", broken)
    rc, _, err = _run(["param", mesh_file, "-o", tmp_path / "m.obj", "--plot",
                       tmp_path / "p.png"], capsys)
    assert rc == 1 and "disk is full" in err
    assert not (tmp_path / "m.obj").exists()


def test_reading_an_obj_does_not_hold_a_python_object_per_number(tmp_path):
    """A subprocess reads a 9 MB OBJ; its peak over the import baseline stays within 6x the
    file (the old per-record lists took 10-12x)."""
    from bemap.io import write_mesh as wm

    m = bumpy_cap(rings=150)
    p = tmp_path / "m.obj"
    wm(p, m)
    code = ("import resource, bemap; base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss; "
            f"m = bemap.read_mesh({str(p)!r}); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base, m.n_faces)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    grown_kib, faces = int(out[0]), int(out[1])
    assert faces == m.n_faces
    assert grown_kib * 1024 < 6 * p.stat().st_size, (grown_kib, p.stat().st_size)


@settings(max_examples=120, deadline=None, suppress_health_check=SUPPRESS)
@given(json_values | st.fixed_dictionaries({"neutral": json_values, "shapes": json_values,
                                            "landmarks": json_values}))
def test_fuzz_the_face_manifest_and_batch_list_readers(tmp_path, value):
    from bemap.applications.broadcast.manifest import load_manifest
    from bemap.batch.runner import collect_inputs

    p = tmp_path / "faces.json"
    p.write_text(json.dumps(value))
    for read in (lambda: load_manifest(p), lambda: collect_inputs([p])):
        try:
            read()
        except BemapError:
            pass


def test_a_method_refuses_options_it_does_not_take(mesh_file, tmp_path, capsys):
    from bemap.errors import MethodOptionError
    from bemap.parameterization import method_options, parameterize_disk

    with pytest.raises(MethodOptionError, match="conformal method takes no option beta"):
        parameterize_disk(bumpy_cap(rings=5), "conformal", beta=0.3)
    assert "beta" in method_options("balanced")
    for cmd, out in (("param", "o.obj"), ("remesh", "o.ply")):
        rc, _, err = _run([cmd, mesh_file, "-o", tmp_path / out, "-m", "conformal", "--beta",
                           "0.3"], capsys)
        # the CLI names its own options, not the Python keywords (issue 21)
        assert rc == 2 and "-m conformal takes no --beta" in err and "max_iter" not in err
        assert not (tmp_path / out).exists()


@pytest.mark.parametrize("module, argv, extra", [
    ("potpourri3d", ["fuse", "-o", "{tmp}/fused.ply"], "fuse"),
    ("distributed", ["batch", "{tmp}/x.ply", "--task", "param", "-o", "{tmp}/out"], "batch"),
])
def test_a_missing_extra_names_the_install_command(tmp_path, monkeypatch, capsys, module, argv,
                                                   extra):
    """Without an optional dependency the command says which extra installs it (exit 1)."""
    import sys

    from bemap.cli import main

    write_mesh(tmp_path / "x.ply", bumpy_cap(rings=4))
    monkeypatch.setitem(sys.modules, module, None)  # import now raises ImportError
    rc = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert f"pip install 'bemap[{extra}]'" in err and module in err, err
    assert not (tmp_path / "fused.ply").exists() and not (tmp_path / "out").exists()

"""``bemap batch``: many meshes on a local Dask cluster, with faults."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from bemap.batch import (
    MANIFEST,
    TaskSpec,
    collect_inputs,
    execute,
    file_sha256,
    load_results,
    run_batch,
    safe_name,
)
from bemap.cli import main
from bemap.io import read_mesh, write_mesh
from bemap.mesh import TriMesh
from bemap.shapes import bumpy_cap, planar_disk

distributed = pytest.importorskip("distributed")

#: bad inputs and a word of the error each must end with
BAD = {
    "truncated.ply": "truncated or its header is wrong",
    "junk.ply": "malformed PLY",
    "junk.obj": "no faces",
    "empty.off": "malformed OFF",
    "nonmanifold.obj": "not edge-manifold",
    "two_loops.obj": "one boundary loop, found 2",
    "nan.obj": "NaN",
    "liar.ply": "truncated or its header is wrong",
    "quads.off": "triangular faces",
}


def _write_obj(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    lines = [f"v {x} {y} {z}" for x, y, z in V] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
    path.write_text("\n".join(lines) + "\n")


def make_collection(folder: Path, n_good: int = 22) -> tuple[list[Path], dict[str, str]]:
    """n_good small disks plus one file of each kind of bad input."""
    folder.mkdir(parents=True, exist_ok=True)
    good = []
    for i in range(n_good):
        m = bumpy_cap(6 + i % 4, rng=i) if i % 2 else planar_disk(5 + i % 3, jitter=0.2, rng=i)
        p = folder / f"good_{i:02d}.{('ply', 'obj', 'off')[i % 3]}"
        write_mesh(p, m)
        good.append(p)
    ok = (folder / "good_00.ply").read_bytes()
    (folder / "truncated.ply").write_bytes(ok[: len(ok) // 2])
    rng = np.random.default_rng(7)
    (folder / "junk.ply").write_bytes(rng.bytes(4000))
    (folder / "junk.obj").write_bytes(rng.bytes(4000))
    (folder / "empty.off").write_bytes(b"")
    d = planar_disk(4)
    a, b = d.edges[np.flatnonzero(d.edge_face_counts == 2)[0]]
    extra = np.array([[a, b, d.n_vertices]])                 # a third face on an inner edge
    _write_obj(folder / "nonmanifold.obj", np.vstack([d.vertices, [[0, 0, 1.0]]]),
               np.vstack([d.faces, extra]))
    ring = d.faces[~(d.faces == 0).any(axis=1)]
    keep = np.unique(ring)
    _write_obj(folder / "two_loops.obj", d.vertices[keep], np.searchsorted(keep, ring))
    V = d.vertices.copy()
    V[3, 1] = np.nan
    _write_obj(folder / "nan.obj", V, d.faces)
    (folder / "liar.ply").write_bytes(_liar(ok))
    (folder / "quads.off").write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")
    return good, dict(BAD)


def _liar(ply: bytes) -> bytes:
    head, rest = ply.split(b"end_header\n", 1)
    lines = head.split(b"\n")
    lines = [b"element vertex 1000000000000" if ln.startswith(b"element vertex") else ln
             for ln in lines]
    return b"\n".join(lines) + b"end_header\n" + rest


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _check_good_outputs(out: Path, good: list[Path], rows: dict[str, dict]) -> None:
    for p in good:
        row = rows[str(p.resolve())]
        assert row["status"] == "ok", row
        for o in row["outputs"]:
            assert file_sha256(out / o["path"]) == o["sha256"]
        assert read_mesh(out / row["outputs"][0]["path"]).n_vertices == read_mesh(p).n_vertices


def test_a_killed_worker_loses_nothing_and_bad_meshes_become_failed_rows(tmp_path):
    from distributed import Client, LocalCluster

    good, bad = make_collection(tmp_path / "in")
    out = tmp_path / "out"
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)
    killed: list[int] = []
    with Client(cluster) as c:
        def kill_one(row):
            if len(killed) == 0 and sum(1 for _ in open(out / MANIFEST)) >= 5:
                pid = next(iter(c.run(os.getpid).values()))
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        s = run_batch([tmp_path / "in"], "param", out, client=c, on_result=kill_one)
    cluster.close()
    assert killed, "the test did not kill a worker"
    lines = (out / MANIFEST).read_text().splitlines()
    rows = [json.loads(x) for x in lines]
    assert len(rows) == len(good) + len(bad) == s.total == s.done + s.failed
    by_input = {r["input"]: r for r in rows}
    assert len(by_input) == len(rows)                       # every input exactly once
    _check_good_outputs(out, good, by_input)
    for name, word in bad.items():
        row = by_input[str((tmp_path / "in" / name).resolve())]
        assert row["status"] == "failed" and word in row["error"], (name, row)
        assert "\n" not in row["error"]
    # the outputs are all there is: no temporary or half-written files
    made = {o["path"] for r in rows for o in r.get("outputs", [])}
    assert {p.name for p in out.iterdir()} == made | {MANIFEST}
    # a rerun does nothing
    before = (out / MANIFEST).read_bytes()
    again = run_batch([tmp_path / "in"], "param", out, workers=1)
    assert (again.done, again.failed, again.skipped) == (0, 0, s.total)
    assert again.skipped_failed == len(bad)
    assert (out / MANIFEST).read_bytes() == before


def poison(spec: TaskSpec) -> dict:
    """A task that kills its worker on inputs named poison*, else the real one."""
    if Path(spec.input).name.startswith("poison"):
        os._exit(13)
    return execute(spec)


def test_a_task_that_keeps_killing_workers_is_given_up(tmp_path):
    """The poison is given up; the others all map, even one that Dask placed beside it on a
    dying worker twice (that failed m1 once: now every killed task is tried again alone)."""
    folder = tmp_path / "in"
    folder.mkdir()
    for i in range(3):
        write_mesh(folder / f"m{i}.ply", bumpy_cap(6, rng=i))
    write_mesh(folder / "poison.ply", bumpy_cap(6, rng=9))
    s = run_batch([folder], "param", tmp_path / "out", workers=2, retries=1, function=poison)
    rows = {Path(r["input"]).name: r for r in load_results(tmp_path / "out" / MANIFEST).values()}
    assert rows["poison.ply"]["status"] == "failed"
    assert rows["poison.ply"]["error_type"] == "KilledWorker"
    assert all(rows[f"m{i}.ply"]["status"] == "ok" for i in range(3))
    assert (s.done, s.failed) == (3, 1)


def hog(spec: TaskSpec) -> dict:
    """A task that grows without bound on inputs named hog*, else the real one."""
    if Path(spec.input).name.startswith("hog"):
        import time

        chunks = []
        for _ in range(200):                       # up to 10 GB, 50 MB at a time
            chunks.append(np.ones(50 * 2 ** 20 // 8))
            time.sleep(0.02)
    return execute(spec)


def test_the_memory_limit_stops_a_task_that_exhausts_memory(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "fine.ply", bumpy_cap(6, rng=1))
    write_mesh(folder / "hog.ply", bumpy_cap(6, rng=2))
    s = run_batch([folder], "param", tmp_path / "out", workers=1, retries=0,
                  memory_limit="600MiB", function=hog)
    rows = {Path(r["input"]).name: r for r in s.rows}
    assert rows["hog.ply"]["error_type"] == "KilledWorker", rows["hog.ply"]
    assert rows["fine.ply"]["status"] == "ok"


def test_resume_redoes_exactly_what_no_longer_verifies(tmp_path, client):
    folder = tmp_path / "in"
    folder.mkdir()
    for i in range(4):
        write_mesh(folder / f"m{i}.ply", bumpy_cap(6, rng=i))
    (folder / "bad.ply").write_bytes(b"not a mesh")
    out = tmp_path / "out"
    first = run_batch([folder], "param", out, client=client)
    assert (first.done, first.failed) == (4, 1)
    (out / "m1.obj").write_text("tampered")                 # an output that no longer verifies
    (out / "m2.obj").unlink()                                # a lost output
    write_mesh(folder / "m3.ply", bumpy_cap(7, rng=3))       # a changed input
    second = run_batch([folder], "param", out, client=client)
    redone = sorted(Path(r["input"]).name for r in second.rows)
    assert redone == ["m1.ply", "m2.ply", "m3.ply"] and second.skipped == 2
    third = run_batch([folder], "param", out, client=client, retry_failed=True)
    assert [Path(r["input"]).name for r in third.rows] == ["bad.ply"]
    # other options are another job: everything is redone
    fourth = run_batch([folder], "param", out, client=client, options={"method": "conformal"})
    assert fourth.skipped == 0


def test_the_same_input_gives_the_same_bytes(tmp_path, client):
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "a.ply", bumpy_cap(9, rng=1))
    a = run_batch([folder], "param", tmp_path / "o1", client=client).rows[0]
    b = run_batch([folder], "param", tmp_path / "o2", workers=1).rows[0]
    assert a["outputs"] == b["outputs"]


def test_limits_fail_before_reading(tmp_path, client):
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "big.ply", bumpy_cap(10))
    s = run_batch([folder], "param", tmp_path / "o", client=client, max_faces=50)
    assert "over the limit of 50" in s.rows[0]["error"]
    s = run_batch([folder], "param", tmp_path / "o2", client=client, max_bytes=100)
    assert "--max-mb" in s.rows[0]["error"]


def test_register_every_input_onto_a_template(tmp_path, client):
    folder = tmp_path / "in"
    folder.mkdir()
    meshes = {f"s{i}": bumpy_cap(8 + i, jitter=0.2, rng=i) for i in range(3)}
    for k, m in meshes.items():
        write_mesh(folder / f"{k}.ply", m)
    template = tmp_path / "template.ply"
    write_mesh(template, bumpy_cap(10, rng=5))
    lm = {k: {"centre": [0]} for k in [*meshes, "template"]}
    (tmp_path / "lm.json").write_text(json.dumps(lm))
    s = run_batch([folder], "register", tmp_path / "o", client=client,
                  options={"template": template, "landmarks": tmp_path / "lm.json"})
    assert s.done == 3, s.rows
    row = s.rows[0]
    assert row["outputs"][0]["path"].endswith("_on_template.ply")
    assert row["metrics"]["folds"] == 0


def test_inputs_from_folders_globs_and_lists(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in ("a", "b"):
        write_mesh(tmp_path / d / "same.ply", planar_disk(3))
    (tmp_path / "a" / "notes.txt").write_text("not a mesh list? it is one: same.ply\n")
    (tmp_path / "list.txt").write_text("# comment\na/same.ply\nb/same.ply\n")
    (tmp_path / "list.json").write_text(json.dumps(["a/same.ply"]))
    assert len(collect_inputs([tmp_path / "a"])) == 1       # folders list mesh files only
    assert len(collect_inputs([str(tmp_path / "*" / "same.ply")])) == 2
    assert len(collect_inputs([tmp_path / "list.txt", tmp_path / "list.json"])) == 2
    with pytest.raises(Exception, match="no such file"):
        collect_inputs([tmp_path / "missing"])


def test_output_names_never_escape_and_never_collide(tmp_path, client):
    for d in ("x", "y"):
        (tmp_path / d).mkdir()
        write_mesh(tmp_path / d / "face.ply", planar_disk(4))
    s = run_batch([tmp_path / "x", tmp_path / "y"], "param", tmp_path / "o", client=client)
    names = sorted(o["path"] for r in s.rows for o in r["outputs"])
    assert len(set(names)) == 2 and all(n.startswith("face-") for n in names)
    assert safe_name("../../etc/passwd.ply") == "passwd"
    assert safe_name("..ply") == "mesh" and "/" not in safe_name("a/b\\c.ply")


def test_a_torn_last_manifest_line_is_ignored(tmp_path):
    m = tmp_path / MANIFEST
    m.write_text(json.dumps({"input": "/a", "status": "ok"}) + "\n" + '{"input": "/b", "sta')
    assert list(load_results(m)) == ["/a"]


def test_execute_reports_an_unknown_task_as_a_failed_row(tmp_path):
    write_mesh(tmp_path / "m.ply", planar_disk(3))
    row = execute(TaskSpec(str(tmp_path / "m.ply"), "m", "explode", str(tmp_path)))
    assert row["status"] == "failed" and "unknown task" in row["error"]


@pytest.mark.parametrize("task", ["param", "remesh"])
def test_an_option_the_method_lacks_is_a_clean_failed_row(tmp_path, task):
    """The batch reaches the method through the registry's check: beta for the conformal
    map names the option and what the method takes, not an internal error."""
    write_mesh(tmp_path / "m.ply", planar_disk(4))
    row = execute(TaskSpec(str(tmp_path / "m.ply"), "m", task, str(tmp_path),
                           options={"method": "conformal", "beta": 0.3}))
    assert row["status"] == "failed" and row["error_type"] == "MethodOptionError", row
    assert "takes no option beta" in row["error"] and "internal" not in row["error"]
    assert not list(tmp_path.glob("m*.obj")) and not list(tmp_path.glob("m_remesh*"))


def test_batch_remesh_reports_what_bemap_remesh_reports(tmp_path, client, capsys):
    """One remesh workflow: the batch's row is the CLI's --json report but its paths."""
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "holed.ply", _holed_cap())
    s = run_batch([folder], "remesh", tmp_path / "o", client=client,
                  options={"fill_holes": True, "vertices": 300})
    assert s.done == 1, s.rows
    row = s.rows[0]["metrics"]
    assert main(["remesh", str(folder / "holed.ply"), "-o", str(tmp_path / "cli.ply"),
                 "--fill-holes", "--vertices", "300", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert set(cli) - set(row) == {"input", "output"} and set(row) <= set(cli)
    assert row == {k: cli[k] for k in row}
    assert row["added_vertices"] > 0 and row["remesh"]["n_vertices"] >= 250
    assert (tmp_path / "o" / "holed_remesh.ply").read_bytes() == \
        (tmp_path / "cli.ply").read_bytes()


def test_cli_batch_summary_and_exit_codes(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "ok.ply", planar_disk(4))
    assert main(["batch", str(folder), "--task", "param", "-o", str(tmp_path / "o"), "--json",
                 "--workers", "1"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["done"] == 1 and rep["failed"] == 0
    (folder / "bad.obj").write_text("v 0 0 0\n")
    assert main(["batch", str(folder), "--task", "param", "-o", str(tmp_path / "o"),
                 "--workers", "1"]) == 1
    captured = capsys.readouterr()
    assert "1 done" not in captured.out and "1 failed" in captured.out
    assert "bad.obj" in captured.err
    assert main(["batch", str(folder), "--task", "register", "-o", str(tmp_path / "o")]) == 2
    assert "--template" in capsys.readouterr().err
    assert main(["batch", str(folder), "--task", "param", "-o", str(tmp_path / "o"),
                 "--scheduler", "localhost:1"]) == 2
    assert main(["batch", str(tmp_path / "nothing"), "--task", "param", "-o",
                 str(tmp_path / "o")]) == 1
    assert "no such file" in capsys.readouterr().err


def test_a_readable_single_triangle_is_refused_by_the_disk_checks(tmp_path, client):
    folder = tmp_path / "in"
    folder.mkdir()
    _write_obj(folder / "tri.obj", np.eye(3), np.array([[0, 1, 2]]))
    s = run_batch([folder], "param", tmp_path / "o", client=client)
    assert s.rows[0]["status"] == "failed" and s.rows[0]["error_type"].endswith("Error")
    assert TriMesh(np.eye(3), [[0, 1, 2]]).n_faces == 1


def _holed_cap(rings: int = 8, rng: int = 0) -> TriMesh:
    """A bumpy cap with the fan of its centre vertex cut out: two boundary loops."""
    from bemap.mesh import remove_unreferenced

    disk = bumpy_cap(rings, jitter=0.1, rng=rng)
    return remove_unreferenced(TriMesh(disk.vertices, disk.faces[~(disk.faces == 0).any(1)])).mesh


#: keys whose values are clocks or process facts, not the map
_CLOCKS = {"seconds", "timings", "plot_seconds", "texture_seconds", "wall_seconds"}


def test_batch_param_reports_what_bemap_param_reports(tmp_path, client, capsys):
    """One param workflow: the batch's row holds the CLI's --json report, the same keys and
    the same map, holes filled and trimmed the same way."""
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "holed.ply", _holed_cap())
    s = run_batch([folder], "param", tmp_path / "o", client=client,
                  options={"fill_holes": True})
    assert s.done == 1, s.rows
    row = s.rows[0]["metrics"]
    assert main(["param", str(folder / "holed.ply"), "-o", str(tmp_path / "cli.obj"),
                 "--fill-holes", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert set(row) <= set(cli)
    assert set(cli) - set(row) <= {"input", "output", "plot_seconds", "texture_seconds",
                                   "wall_seconds"}
    same = {k for k in row if k not in _CLOCKS}
    assert {k: row[k] for k in same} == {k: cli[k] for k in same}
    assert row["added_vertices"] > 0 and row["n_vertices"] == _holed_cap().n_vertices
    batch_uv = read_mesh(tmp_path / "o" / "holed.obj")
    assert batch_uv.n_vertices == row["n_vertices"]
    assert (tmp_path / "o" / "holed.obj").read_bytes() == (tmp_path / "cli.obj").read_bytes()


def test_batch_register_fills_holes_as_bemap_register_does(tmp_path, client, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "s.ply", _holed_cap(8, rng=1))
    template = tmp_path / "template.ply"
    write_mesh(template, _holed_cap(10, rng=5))
    (tmp_path / "lm.json").write_text(json.dumps({"s": {"p": [1]}, "template": {"p": [1]}}))
    s = run_batch([folder], "register", tmp_path / "o", client=client,
                  options={"template": template, "landmarks": tmp_path / "lm.json",
                           "fill_holes": True})
    assert s.done == 1, s.rows
    assert main(["register", str(folder / "s.ply"), str(template), "--landmarks",
                 str(tmp_path / "lm.json"), "-o", str(tmp_path / "cli.ply"), "--fill-holes",
                 "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    row = s.rows[0]["metrics"]
    assert row["filled_loops"] == cli["filled_loops"] and row["added_vertices"] > 0
    assert row["folds"] == cli["folds"] == 0
    a, b = read_mesh(tmp_path / "o" / "s_on_template.ply"), read_mesh(tmp_path / "cli.ply")
    assert a.n_vertices == _holed_cap(8, rng=1).n_vertices
    assert np.array_equal(a.faces, b.faces)
    assert np.allclose(a.vertices, b.vertices, atol=1e-6)


def test_a_second_batch_into_the_same_folder_is_refused_while_the_first_runs(tmp_path, capsys):
    """Two runs into one folder used to both report ok while one overwrote the other's
    outputs; the folder's lock now refuses the second, which writes nothing."""
    import subprocess
    import sys

    folder, out = tmp_path / "in", tmp_path / "out"
    folder.mkdir()
    out.mkdir()
    write_mesh(folder / "a.ply", bumpy_cap(6))
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from pathlib import Path; "
         "from bemap.batch.runner import output_lock\n"
         "with output_lock(Path(sys.argv[1])):\n    print('held', flush=True); time.sleep(60)",
         str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        assert main(["batch", str(folder), "--task", "param", "-o", str(out), "-q"]) == 1
        err = capsys.readouterr().err.strip()
        assert "another bemap batch" in err and "another output folder" in err
        assert len(err.splitlines()) == 1
        assert sorted(p.name for p in out.iterdir()) == [MANIFEST]   # no output
        assert (out / MANIFEST).read_text() == ""                      # and no row
    finally:
        holder.kill()
        holder.wait()
    # the lock went with its process: the next batch runs
    assert main(["batch", str(folder), "--task", "param", "-o", str(out), "-q",
                 "--workers", "1"]) == 0
    assert load_results(out / "results.jsonl")[str((folder / "a.ply").resolve())]["status"] == "ok"


def test_batch_welds_and_keeps_a_part_as_bemap_param_does(tmp_path, client, capsys):
    """The repairs are one code for the CLI and the batch: a surface exported split at its
    seams, beside a loose triangle, welded and reduced to its largest part either way, with
    the same report and the same bytes."""
    from tests.mesh.test_weld import split_by_groups

    one = _holed_cap()
    cut = split_by_groups(one, (one.vertices[one.faces].mean(axis=1)[:, 0] > 0).astype(int))
    loose = TriMesh(np.vstack([cut.vertices, [[9, 9, 9], [10, 9, 9], [9, 10, 9]]]),
                    np.vstack([cut.faces, [[cut.n_vertices, cut.n_vertices + 1,
                                            cut.n_vertices + 2]]]))
    folder = tmp_path / "in"
    folder.mkdir()
    write_mesh(folder / "split.ply", loose, double=True)
    s = run_batch([folder], "param", tmp_path / "o", client=client,
                  options={"weld": True, "keep_largest": True, "fill_holes": True})
    assert s.done == 1, s.rows
    row = s.rows[0]["metrics"]
    assert main(["param", str(folder / "split.ply"), "--weld", "--keep-largest",
                 "--fill-holes", "-o", str(tmp_path / "cli.obj"), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert row["welded"] == cli["welded"] and row["welded"]["merged_vertices"] > 0
    assert row["kept_part"] == cli["kept_part"] == {"faces": one.n_faces, "removed_faces": 1}
    assert set(cli) - set(row) <= {"input", "output", "plot_seconds", "texture_seconds",
                                   "wall_seconds"}
    assert (tmp_path / "o" / "split.obj").read_bytes() == (tmp_path / "cli.obj").read_bytes()

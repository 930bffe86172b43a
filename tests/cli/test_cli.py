"""The command line through main([...]): exit codes, one-line errors, JSON contract."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from bemap.cli import main
from bemap.io import read_uv, write_mesh
from bemap.shapes import bumpy_cap

KEYS = {"beta", "energy", "angle_mean", "angle_sd", "area_mean", "area_sd", "folds",
        "iterations", "seconds"}


@pytest.fixture
def cap_file(tmp_path):
    path = tmp_path / "cap.ply"
    write_mesh(path, bumpy_cap(8))
    return path


def test_param_json_and_outputs(tmp_path, cap_file, capsys):
    out = tmp_path / "cap.obj"
    assert main(["param", str(cap_file), "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert KEYS <= set(report)
    assert 0 < report["beta"] < 1 and report["folds"] == 0
    assert read_uv(out).shape == (report["n_vertices"], 2)


@pytest.mark.parametrize("suffix", [".ply", ".npy", ".csv"])
def test_param_formats(tmp_path, cap_file, suffix):
    out = tmp_path / f"uv{suffix}"
    assert main(["param", str(cap_file), "-o", str(out), "--method", "conformal", "-q"]) == 0
    assert np.allclose(np.linalg.norm(read_uv(out), axis=1).max(), 1.0)


def test_param_paper_fixed_beta_and_plot(tmp_path, cap_file, capsys):
    png = tmp_path / "maps.png"
    assert main(["param", str(cap_file), "-o", str(tmp_path / "u.npy"), "--beta", "0.25",
                 "--paper", "--json", "--plot", str(png)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["beta"] == 0.25 and report["mode"] == "paper"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_metrics_scores_a_foreign_map(tmp_path, cap_file, capsys):
    uv = tmp_path / "u.npy"
    main(["param", str(cap_file), "-o", str(uv), "-q"])
    capsys.readouterr()
    assert main(["metrics", str(cap_file), "--uv", str(uv), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["folds"] == 0 and s["boundary_radius_min"] == pytest.approx(1.0)


def test_mesh_error_is_one_line_exit_1(tmp_path, annulus, capsys):
    path = tmp_path / "ring.obj"
    write_mesh(path, annulus)
    out = tmp_path / "x.obj"
    assert main(["param", str(path), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("bemap param: error: expected one boundary loop, found 2")
    assert "Traceback" not in err and err.count("\n") == 1
    assert not out.exists()


def test_debug_shows_the_traceback(tmp_path, annulus):
    path = tmp_path / "ring.obj"
    write_mesh(path, annulus)
    from bemap.errors import MultipleBoundariesError

    with pytest.raises(MultipleBoundariesError):
        main(["--debug", "param", str(path), "-o", str(tmp_path / "x.obj")])


@pytest.mark.parametrize("argv", [
    ["param"],
    ["param", "a.ply", "-o", "b.obj", "--beta", "2"],
    ["param", "a.ply", "-o", "b.obj", "--method", "tutte"],
    ["nope"],
])
def test_usage_errors_exit_2(argv, capsys):
    assert main(argv) == 2


def test_unknown_output_suffix_and_missing_file(tmp_path, cap_file, capsys):
    assert main(["param", str(cap_file), "-o", str(tmp_path / "x.txt")]) == 1
    assert "suffix picks the format" in capsys.readouterr().err
    assert main(["param", str(tmp_path / "none.ply"), "-o", str(tmp_path / "x.obj")]) == 1
    assert "no such file" in capsys.readouterr().err


def test_unreferenced_needs_the_explicit_flag(tmp_path, capsys):
    mesh = bumpy_cap(5)
    from bemap.mesh import TriMesh

    V = np.vstack([mesh.vertices, [[9, 9, 9]]])
    path = tmp_path / "u.obj"
    write_mesh(path, TriMesh(V, mesh.faces))
    assert main(["param", str(path), "-o", str(tmp_path / "x.npy")]) == 1
    assert "--remove-unreferenced" in capsys.readouterr().err
    assert main(["param", str(path), "-o", str(tmp_path / "x.npy"), "--remove-unreferenced",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["removed_unreferenced"] == 1


def test_demo(tmp_path, capsys):
    assert main(["demo", "-o", str(tmp_path), "--rings", "12", "--no-video"]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"relief.ply", "relief_balanced.obj", "relief_maps.png", "report.json"} <= names
    rows = json.loads((tmp_path / "report.json").read_text())
    assert rows["balanced"]["folds"] == 0
    assert rows["equiareal"]["area_sd"] < rows["balanced"]["area_sd"] < rows["conformal"]["area_sd"]


def test_fill_holes_writes_the_input_vertices_by_default(tmp_path, capsys):
    from bemap.mesh import TriMesh, remove_unreferenced

    disk = bumpy_cap(8)
    holed = remove_unreferenced(TriMesh(disk.vertices, disk.faces[~(disk.faces == 0).any(1)]))
    path = tmp_path / "holed.ply"
    write_mesh(path, holed.mesh)
    assert main(["param", str(path), "-o", str(tmp_path / "x.npy")]) == 1
    assert "--fill-holes" in capsys.readouterr().err
    assert main(["param", str(path), "-o", str(tmp_path / "x.npy"), "--fill-holes", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["n_vertices"] == holed.mesh.n_vertices and rep["added_vertices"] > 0
    assert np.load(tmp_path / "x.npy").shape == (holed.mesh.n_vertices, 2)
    assert main(["param", str(path), "-o", str(tmp_path / "y.npy"), "--fill-holes",
                 "--keep-filled", "-q"]) == 0
    assert len(np.load(tmp_path / "y.npy")) == holed.mesh.n_vertices + rep["added_vertices"]
    assert main(["param", str(path), "-o", str(tmp_path / "z.npy"), "--keep-filled"]) == 2


def test_missing_output_folder_fails_before_any_work(tmp_path, cap_file, capsys):
    assert main(["param", str(cap_file), "-o", str(tmp_path / "no" / "x.obj")]) == 1
    assert "does not exist" in capsys.readouterr().err
    assert main(["param", str(tmp_path), "-o", str(tmp_path / "x.obj")]) == 1
    assert "is a folder" in capsys.readouterr().err


def test_shared_option_names_are_the_same_in_every_command():
    """Shared options come from one family each (argparse parents), never redefined."""
    import argparse

    from bemap.cli import SUBCOMMANDS, build_parser
    from bemap.cli._common import OPTION_FAMILIES
    from bemap.parameterization import METHODS

    shared = {s: a for fam in OPTION_FAMILIES.values() for a in fam._actions
              for s in a.option_strings if s not in ("-h", "--help")}
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, module in SUBCOMMANDS.items():
        own = argparse.ArgumentParser()
        module.add_args(own)
        redefined = {s for a in own._actions for s in a.option_strings} & set(shared)
        assert not redefined, (name, redefined)  # a command defines no shared option itself
        opts = {s: a for a in sub.choices[name]._actions for s in a.option_strings}
        for s, action in opts.items():
            if s in shared:
                assert action is shared[s], (name, s)  # the one family's action object
        if "--backend" in opts:
            assert opts["--backend"].option_strings[0] == "--solver", name
        if "--method" in opts:
            assert sorted(opts["--method"].choices) == sorted(METHODS), name
        if "--plot" in opts:
            assert module.PLOT, name  # the help says what the picture shows
        assert "--output" in opts or name == "metrics", name
    # --json on every command that reports, --glb the same kind (a path) wherever it is
    with_json = {n for n in SUBCOMMANDS if "json" in SUBCOMMANDS[n].OPTIONS}
    assert with_json == set(SUBCOMMANDS) - {"demo"}
    assert OPTION_FAMILIES["glb"]._actions[0].metavar == "OUT.glb"


def test_every_option_says_what_it_does_and_where_its_format_is():
    """No option without a description; formats are documented in docs/formats.md, which
    the help names (it used to send users to a README that does not hold them)."""
    import argparse
    import re
    from pathlib import Path

    from bemap.cli import build_parser

    formats = (Path(__file__).resolve().parents[2] / "docs" / "formats.md").read_text()
    sections = set(re.findall(r"^## (.+?)(?: \(|$)", formats, flags=re.M))
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    for name, sp in sub.choices.items():
        for action in sp._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            what = (name, action.option_strings or action.dest)
            assert action.help and len(action.help) > 10, what
            assert "README" not in action.help, what
            for section in re.findall(r"docs/formats\.md, ([A-Z][a-z]+(?: [a-z]+)*)",
                                      action.help):
                assert section in sections, (what, section)


def test_the_docs_cli_reference_fits_its_boxes_whatever_the_terminal(monkeypatch):
    import importlib.util
    import os
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "tools" / "docs_hooks.py"
    spec = importlib.util.spec_from_file_location("docs_hooks", path)
    assert spec is not None and spec.loader is not None
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    monkeypatch.setenv("COLUMNS", "220")   # a wide terminal used to widen the page's text
    page = hooks.on_page_markdown(f"intro\n{hooks.MARKER}\n", None, None, None)
    assert hooks.MARKER not in page and "### bemap broadcast" in page
    assert max(len(line) for line in page.splitlines()) <= hooks.WIDTH
    assert os.environ["COLUMNS"] == "220"   # restored


def test_input_defects_of_issue_31_get_one_line_answers(tmp_path, capsys):
    """A 23-digit index in a --seam file was an 'unexpected OverflowError ... a bug in
    bemap'; --puncture-rings 1000000000 ran until killed; --seam reads a file (its help
    said IDX)."""
    from tests.mesh.test_puncture import icosphere

    write_mesh(tmp_path / "s.ply", icosphere(2), double=True)
    (tmp_path / "seam.txt").write_text("1 2 12345678901234567890123\n")
    assert main(["param", str(tmp_path / "s.ply"), "--seam", str(tmp_path / "seam.txt"),
                 "-o", str(tmp_path / "o.obj")]) == 1
    err = capsys.readouterr().err
    assert "holds something other than integers" in err and "bug" not in err
    assert main(["param", str(tmp_path / "s.ply"), "--puncture", "--puncture-rings",
                 "1000000000", "-o", str(tmp_path / "o.obj")]) == 2
    assert "documented limit" in capsys.readouterr().err
    assert main(["param", str(tmp_path / "s.ply"), "--puncture", "--puncture-rings",
                 "100000", "-o", str(tmp_path / "o.obj")]) == 1        # ends at once
    assert "removes every face" in capsys.readouterr().err
    assert not (tmp_path / "o.obj").exists()
    from bemap.cli import build_parser

    helps = build_parser()._subparsers._group_actions[0].choices["param"].format_help()
    assert "--seam FILE" in helps


def test_puncture_up_axis_cuts_a_z_up_sphere_at_its_bottom(tmp_path, capsys):
    from tests.mesh.test_puncture import icosphere

    s = icosphere(2)
    write_mesh(tmp_path / "s.ply", s, double=True)
    for up, want in (("z", np.argmin(s.vertices[:, 2])), ("-z", np.argmax(s.vertices[:, 2])),
                     ("y", np.argmin(s.vertices[:, 1]))):
        assert main(["param", str(tmp_path / "s.ply"), "--puncture", f"--up={up}", "-m",
                     "conformal", "-o", str(tmp_path / "o.obj"), "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["punctured"]["vertex"] == int(want)


def _modules_after(code: str) -> list[str]:
    """The heavy modules a fresh interpreter holds after running `code`."""
    probe = (f"import sys\n{code}\n"
             "print(sorted(m for m in ('numpy', 'scipy', 'scipy.sparse', 'matplotlib', "
             "'bemap.parameterization', 'bemap.mesh') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout
    return eval(out.strip().splitlines()[-1])  # a list literal printed by the probe


def test_bemap_help_and_import_bemap_load_no_numerics():
    """``bemap --help``, ``--version`` and ``import bemap`` import neither NumPy nor SciPy
    (the command modules and the facade's names load on first use): a fraction of a
    second of CPU, where the full import is about one second."""
    assert _modules_after("from bemap.cli import main\nmain(['--help'])") == []
    assert _modules_after("from bemap.cli import main\nmain(['--version'])") == []
    assert _modules_after("import bemap") == []
    assert "numpy" in _modules_after("import bemap\nbemap.TriMesh")  # the probe sees loads


def test_every_facade_name_is_its_modules_object():
    import importlib

    import bemap

    for name in bemap.__all__:
        value = getattr(bemap, name)
        where = bemap._WHERE.get(name)
        if where is None:
            assert name == "__version__"
        elif where == f"bemap.{name}":
            assert value is importlib.import_module(where)
        else:
            assert value is getattr(importlib.import_module(where), name), name
    assert sorted(dir(bemap)) == sorted(bemap.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        bemap.nope  # noqa: B018

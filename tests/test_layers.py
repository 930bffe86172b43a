"""The layers of bemap, bottom to top, each with its rule: a module imports only from the
layers below its own (lazily inside a function too), and every package and top-level module
of ``src/bemap`` has its place here, so a new one must be placed before it is used."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "bemap"
#: (package or top-level module, its rule), bottom first
LAYERS = [
    ("_typing", "the shared array type aliases; imports nothing of bemap"),
    ("_version", "the version string; imports nothing of bemap"),
    ("errors", "the named exceptions and warnings"),
    ("solvers", "sparse linear algebra; knows nothing of meshes"),
    ("mesh", "the validated immutable mesh, its checks, topology and repairs"),
    ("operators", "geometry and Laplacians on a mesh"),
    ("shapes", "meshes bemap generates (tests, demo); from the mesh alone"),
    ("data", "shipped data files (no code of bemap's)"),
    ("io", "mesh, map and glTF files; operators for normals and facing frames"),
    ("parameterization", "the disk maps and their registry"),
    ("metrics", "distortion and quality of any map; no map is computed here"),
    ("viz", "pictures and videos of meshes and maps"),
    ("applications", "remeshing, registration, morphing, broadcasting, fusion"),
    ("examples", "example data, the face set built by the applications"),
    ("jobs", "what a command does, written once for the CLI and the batch"),
    ("batch", "jobs over many meshes on a Dask cluster"),
    ("__init__", "the public facade: re-exports the layers below jobs"),
    ("blender_addon", "the Blender add-on: the maps through bpy, bemap as installed"),
    ("cli", "the command line"),
    ("__main__", "python -m bemap"),
]
ORDER = [name for name, _ in LAYERS]
#: where ``from bemap import X`` lands when X is not a layer: the facade's re-exports
_FACADE = "__init__"


def _layer_of(path: Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path) -> set[str]:
    """The layers `path` imports from (``bemap.X...`` -> X; ``from bemap import name``
    -> the layer `name` is, or the facade)."""
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module == "bemap":
            found |= {a.name if a.name in ORDER else _FACADE for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.startswith("bemap."):
            found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names if a.name.startswith("bemap.")}
            found |= {_FACADE for a in node.names if a.name == "bemap"}
    return found - {_layer_of(path)}


def test_every_package_and_module_has_a_layer():
    present = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    present |= {p.stem for p in SRC.glob("*.py")}
    assert present - set(ORDER) == set(), "place the new package in LAYERS with its rule"
    assert set(ORDER) - present == set(), "LAYERS names a package that is gone"


@pytest.mark.parametrize("layer", ORDER)
def test_no_layer_imports_from_above_it(layer):
    root = SRC / layer
    paths = list(root.rglob("*.py")) if root.is_dir() else [SRC / f"{layer}.py"]
    above = set(ORDER[ORDER.index(layer) + 1:])
    for path in paths:
        bad = _imports(path) & above
        assert not bad, f"{path.relative_to(SRC)} ({layer}) imports {bad}, above it"


def test_the_layer_check_sees_an_upward_import(tmp_path, monkeypatch):
    planted = SRC / "mesh" / "core.py"
    copy = tmp_path / "core.py"
    copy.write_text(planted.read_text() + "\n\ndef _f():\n    from bemap.cli import main\n")
    monkeypatch.setattr(f"{__name__}.SRC", tmp_path)
    assert "cli" in _imports(copy)


def private_imports(root: Path) -> list[str]:
    """``file: module`` for every import of another package's private module or name.

    A module ``bemap.<pkg>.<...>`` may import ``bemap.<pkg>._x`` (its own package's
    internals); any other module importing a ``_private`` module or name of ``bemap.<pkg>``
    is a leak. Top-level ``bemap._typing`` (the shared type aliases) and ``bemap._version``
    are allowed.
    """
    leaks = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        own = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                mods = [(node.module, [a.name for a in node.names])]
            elif isinstance(node, ast.Import):
                mods = [(a.name, []) for a in node.names]
            else:
                continue
            for mod, names in mods:
                parts = mod.split(".")
                if parts[0] != "bemap" or len(parts) < 2 or \
                        mod in ("bemap._typing", "bemap._version"):
                    continue
                pkg = parts[1]
                private_mod = any(p.startswith("_") for p in parts[1:])
                private_name = any(n.startswith("_") for n in names)
                if pkg != own and (private_mod or private_name):
                    leaks.append(f"{rel}: {mod}" + (f" ({', '.join(names)})" if names else ""))
    return leaks


def test_no_package_imports_another_packages_private_module():
    assert private_imports(SRC) == []


def test_the_private_import_check_catches_a_planted_leak(tmp_path):
    import shutil

    copy = tmp_path / "bemap"
    shutil.copytree(SRC, copy, ignore=shutil.ignore_patterns("__pycache__"))
    planted = copy / "applications" / "planted.py"
    planted.write_text("from bemap.parameterization._system import DiskSystem\n"
                       "from bemap.shapes import _nothing\n")
    leaks = private_imports(copy)
    assert len(leaks) == 2 and all("planted.py" in x for x in leaks)


def test_the_public_api_imports():
    import bemap

    for name in bemap.__all__:
        assert getattr(bemap, name) is not None

"""Import direction: solvers -> mesh -> operators -> parameterization -> metrics -> applications
-> jobs -> batch -> cli (sparse linear algebra knows nothing of meshes)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "bemap"
ORDER = ["solvers", "mesh", "operators", "parameterization", "metrics", "applications", "jobs",
         "batch", "cli"]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("bemap."):
            found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names if a.name.startswith("bemap.")}
    return found


@pytest.mark.parametrize("layer", ORDER)
def test_no_layer_imports_from_its_right(layer):
    folder = SRC / layer
    if not folder.is_dir():
        pytest.skip(f"no {layer} layer yet")
    allowed_right = set(ORDER[ORDER.index(layer) + 1:])
    for path in folder.rglob("*.py"):
        bad = _imports(path) & allowed_right
        assert not bad, f"{path.relative_to(SRC)} imports {bad}"


def private_imports(root: Path) -> list[str]:
    """``file: module`` for every import of another package's private module or name.

    A module ``bemap.<pkg>.<...>`` may import ``bemap.<pkg>._x`` (its own package's
    internals); any other module importing a ``_private`` module or name of ``bemap.<pkg>``
    is a leak. Top-level ``bemap._typing`` (the shared type aliases) is allowed.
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
                if parts[0] != "bemap" or len(parts) < 2 or mod == "bemap._typing":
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


@pytest.mark.parametrize("package", ["io", "viz", "shapes", "errors"])
def test_outside_packages_import_only_downwards(package):
    """io, viz, shapes and errors sit beside the layers: they may not import the
    command line or batch (the top of the stack)."""
    target = SRC / package
    paths = list(target.rglob("*.py")) if target.is_dir() else [SRC / f"{package}.py"]
    for path in paths:
        bad = _imports(path) & {"cli", "batch"}
        assert not bad, f"{path.relative_to(SRC)} imports {bad}"


def test_the_public_api_imports():
    import bemap

    for name in bemap.__all__:
        assert getattr(bemap, name) is not None

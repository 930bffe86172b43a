"""Import direction: mesh -> operators -> solvers -> parameterization -> metrics -> applications
-> batch -> cli."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "bemap"
ORDER = ["mesh", "operators", "solvers", "parameterization", "metrics", "applications", "batch",
         "cli"]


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

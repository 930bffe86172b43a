"""The shape of the code: no function in ``src/`` longer than `MAX_LINES` lines, its
docstring included, but those listed with the reason they read better whole."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "bemap"
MAX_LINES = 100
#: ``"path/to/module.py:function"`` -> why it reads better as one function
LONG_ON_PURPOSE: dict[str, str] = {}


def long_functions(root: Path, limit: int = MAX_LINES) -> dict[str, int]:
    """``module:function`` -> its lines, for every function over `limit` lines."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1   # type: ignore[operator]
                if lines > limit:
                    out[f"{path.relative_to(root).as_posix()}:{node.name}"] = lines
    return out


def test_no_function_is_over_100_lines_without_a_reason():
    over = {k: v for k, v in long_functions(SRC).items() if k not in LONG_ON_PURPOSE}
    assert not over, f"split these, or say in LONG_ON_PURPOSE why they read better whole: {over}"


def test_the_length_check_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    (tmp_path / "m.py").write_text(f"def f():\n{body}\n")
    assert long_functions(tmp_path) == {"m.py:f": MAX_LINES + 1}

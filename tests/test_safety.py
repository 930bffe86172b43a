"""Nothing a user passes is unpickled; outputs stay where they belong."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from bemap.errors import MeshIOError
from bemap.io import read_uv

SRC = Path(__file__).resolve().parents[1] / "src" / "bemap"


def test_no_module_imports_pickle_or_loads_pickles():
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] + [getattr(node, "module", "") or ""]
                assert not any(n.split(".")[0] in ("pickle", "cloudpickle", "dill", "marshal",
                                                   "shelve") for n in names), path
            if isinstance(node, ast.keyword) and node.arg == "allow_pickle":
                assert isinstance(node.value, ast.Constant) and node.value.value is False, path


def test_a_pickled_npy_is_refused_not_run(tmp_path):
    np.save(tmp_path / "evil.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(MeshIOError, match="allow_pickle"):
        read_uv(tmp_path / "evil.npy")

"""Strict JSON in and out: size-limited, UTF-8, no NaN or Infinity."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from bemap.errors import MeshIOError

__all__ = ["MAX_JSON_BYTES", "read_json", "strict_json"]

def strict_json(obj: Any) -> Any:
    """`obj` with numpy scalars and arrays as Python values and every NaN or infinity as
    None, so that it serialises as strict JSON (``NaN`` and ``Infinity`` are not JSON)."""
    if isinstance(obj, dict):
        return {str(k): strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if np.isfinite(v) else None
    return obj


#: the largest JSON file bemap reads (landmarks, manifests): far above any real one
MAX_JSON_BYTES = 64 * 2**20


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def read_json(path: str | os.PathLike[str], what: str) -> Any:
    """Parse a JSON file strictly, every failure a one-line `MeshIOError`.

    Refused: a missing path, a folder or a FIFO or device, an unreadable file, a
    file over `MAX_JSON_BYTES`, text that is not UTF-8 or not JSON, ``NaN`` and
    ``Infinity`` (not JSON, though Python's parser takes them), and nesting too
    deep to parse.

    Parameters
    ----------
    path : path-like
    what : str
        What the file holds, for the messages ("landmark file").
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise MeshIOError(f"cannot read the {what} {p}: no such file") from None
    except OSError as exc:
        raise MeshIOError(f"cannot read the {what} {p}: {exc.strerror}") from None
    if not p.is_file():
        kind = "a folder" if p.is_dir() else "not a regular file (a FIFO or device?)"
        raise MeshIOError(f"cannot read the {what} {p}: it is {kind}; name a JSON file")
    if st.st_size > MAX_JSON_BYTES:
        raise MeshIOError(f"cannot read the {what} {p}: {st.st_size / 2**20:.0f} MiB is over "
                          f"the {MAX_JSON_BYTES // 2**20} MiB limit for JSON inputs")
    try:
        text = p.read_text(encoding="utf-8")
    except PermissionError:
        raise MeshIOError(f"cannot read the {what} {p}: permission denied") from None
    except OSError as exc:
        raise MeshIOError(f"cannot read the {what} {p}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise MeshIOError(f"cannot read the {what} {p}: not UTF-8 text") from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise MeshIOError(f"cannot read the {what} {p}: nested too deeply") from None
    except ValueError as exc:
        raise MeshIOError(f"cannot read the {what} {p}: not valid JSON ({exc})") from None

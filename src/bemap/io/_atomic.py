"""Atomic writes: a temporary file beside the target, renamed into place; stale ones cleaned."""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator
from pathlib import Path

from bemap.errors import MeshIOError

__all__ = ["atomic_path", "remove_stale_temporaries"]

_TMP_TAG = "bemap-tmp-"
_TMP_PATTERN = re.compile(r"^\..*\." + _TMP_TAG + r"(\d+)\.")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files that `atomic_path` left in `folder` for dead processes.

    Every temporary file's name carries its writer's process id
    (``.NAME.bemap-tmp-PID.XXXX.SUFFIX``); a writer killed before its rename leaves
    one behind, and the next write into the folder removes it. Files of live
    processes (a concurrent writer) and every other file are left alone.

    Returns
    -------
    list of Path
        The files removed.
    """
    removed = []
    with contextlib.suppress(OSError), os.scandir(folder) as it:
        for entry in it:
            m = _TMP_PATTERN.match(entry.name)
            if m is None or not entry.is_file(follow_symlinks=False):
                continue
            pid = int(m.group(1))
            if pid != os.getpid() and not _alive(pid):
                with contextlib.suppress(OSError):
                    os.unlink(entry.path)
                    removed.append(Path(entry.path))
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it onto `path` only on success.

    Raises
    ------
    MeshIOError
        If the target folder does not exist or is not writable.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise MeshIOError(f"cannot write {target}: folder {folder} does not exist")
    remove_stale_temporaries(folder)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.{_TMP_TAG}{os.getpid()}.",
                                   suffix=target.suffix, dir=folder)
    except OSError as exc:
        raise MeshIOError(f"cannot write {target}: {exc.strerror}") from None
    os.close(fd)
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)          # mkstemp makes 0600; give the file the usual mode
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise


#: where UVs live in a file: ``"texture"``, the [0, 1]^2 square that texture lookups use
#: (``(x + 1) / 2``, ``(y + 1) / 2`` of the unit disk), or ``"disk"``, the unit disk itself

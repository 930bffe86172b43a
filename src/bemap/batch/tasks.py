"""What one batch task does to one mesh, on a worker: read, check limits, compute, write.

`execute` never raises for a bad input: every failure becomes a row with the
one-line error, so one broken mesh cannot stop a batch. Outputs are written
atomically inside the output folder under a sanitised name.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import time
import traceback
import unicodedata
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bemap.errors import BemapError, MeshIOError

__all__ = ["TASKS", "TaskSpec", "execute", "file_sha256", "safe_name"]

#: the tasks `bemap batch` runs
TASKS = ("param", "remesh", "register")


@dataclass(frozen=True)
class TaskSpec:
    """Everything a worker needs for one input (plain data, cheap to send).

    Attributes
    ----------
    input : str
        The mesh file.
    name : str
        The sanitised output stem (unique within the batch).
    task : str
        One of `TASKS`.
    out_dir : str
    options : dict
        ``method``, ``beta``, ``vertices`` (remesh), ``template`` and ``landmarks``
        (register), ``fill_holes``.
    max_faces : int
    max_bytes : int
    """

    input: str
    name: str
    task: str
    out_dir: str
    options: dict[str, Any] = field(default_factory=dict)
    max_faces: int = 2_000_000
    max_bytes: int = 1 << 30


#: anything but letters and digits of any script, "_", "." and "-"
_SAFE = re.compile(r"[^\w.-]+")


def safe_name(path: str | os.PathLike[str]) -> str:
    """A file stem that is safe as an output name: no separators, no leading dot.

    Letters of every script are kept (``café``, ``面``), in Unicode's composed form.

    Examples
    --------
    >>> safe_name("../../etc/pass wd.ply"), safe_name(".hidden.obj"), safe_name("面.ply")
    ('pass_wd', 'hidden', '面')
    >>> safe_name("café.ply"), safe_name("...ply"), safe_name("a/b:c?.ply")
    ('café', 'mesh', 'b_c')
    """
    stem = _SAFE.sub("_", unicodedata.normalize("NFC", Path(path).stem)).strip("._")
    return stem if stem and stem.replace("_", "") else "mesh"


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _inside(out_dir: Path, name: str) -> Path:
    target = (out_dir / name).resolve()
    if target.parent != out_dir.resolve():
        raise MeshIOError(f"refusing to write {name!r} outside the output folder {out_dir}")
    return target


def _load(spec: TaskSpec):
    from bemap.io import check_header, read_mesh

    p = Path(spec.input)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise MeshIOError(f"cannot read {p}: {exc.strerror}") from None
    if size > spec.max_bytes:
        raise MeshIOError(f"{p.name} is {size} bytes, over the limit of {spec.max_bytes} "
                          "(--max-mb); raise the limit to process it")
    counts = check_header(p) if p.suffix.lower() != ".obj" else None
    if counts is not None and counts[1] > spec.max_faces:
        raise MeshIOError(f"{p.name} announces {counts[1]} faces, over the limit of "
                          f"{spec.max_faces} (--max-faces); raise the limit to process it")
    mesh = read_mesh(p)
    if mesh.n_faces > spec.max_faces:
        raise MeshIOError(f"{p.name} has {mesh.n_faces} faces, over the limit of "
                          f"{spec.max_faces} (--max-faces); raise the limit to process it")
    return mesh


def _repaired(spec: TaskSpec, mesh) -> tuple[Any, dict[str, Any]]:
    """The repairs the batch carries (``--weld``, ``--split-nonmanifold``,
    ``--keep-largest``, ``--component``), in the command line's order and by its code."""
    from bemap.jobs.repairs import Repairs, repair_mesh

    o = spec.options
    repairs = Repairs(weld=o.get("weld", False), split_nonmanifold=bool(o.get("split_nonmanifold")),
                      keep_largest=bool(o.get("keep_largest")), component=o.get("component"))
    if repairs == Repairs():
        return mesh, {}
    done = repair_mesh(mesh, repairs)
    return done.mesh, done.report


def _param(spec: TaskSpec, mesh, out: Path) -> tuple[list[Path], dict[str, Any]]:
    from bemap.io import write_map
    from bemap.jobs import param_job

    job = param_job(mesh, spec.options.get("method", "balanced"),
                    fill_holes=bool(spec.options.get("fill_holes")), **_method_options(spec))
    path = _inside(out, f"{spec.name}.obj")
    write_map(path, job.mesh, job.uv)
    return [path], job.report   # the keys of bemap param --json


def _method_options(spec: TaskSpec) -> dict[str, Any]:
    """The method options the batch carries; the method refuses one it lacks."""
    return {k: spec.options[k] for k in ("beta", "paper", "backend") if k in spec.options}


def _remesh(spec: TaskSpec, mesh, out: Path) -> tuple[list[Path], dict[str, Any]]:
    from bemap.io import write_mesh
    from bemap.jobs import remesh_job

    job = remesh_job(mesh, spec.options.get("method", "balanced"),
                     vertices=spec.options.get("vertices"),
                     fill_holes=bool(spec.options.get("fill_holes")), **_method_options(spec))
    path = _inside(out, f"{spec.name}_remesh.ply")
    write_mesh(path, job.mesh)
    return [path], job.report   # the keys of bemap remesh --json


@functools.lru_cache(maxsize=4)
def _template(path: str, sha256: str, fill: bool):
    """The template's balanced disk map (on the filled template with ``fill``), once per
    worker process (keyed by content)."""
    from bemap.io import read_mesh
    from bemap.jobs import prepare_holes
    from bemap.parameterization import balanced_disk_map

    target, _ = prepare_holes(read_mesh(path), fill=fill)
    return balanced_disk_map(target)


def _register(spec: TaskSpec, mesh, out: Path) -> tuple[list[Path], dict[str, Any]]:
    from bemap.io import write_mesh
    from bemap.jobs import register_job

    template = Path(spec.options["template"])
    fill = bool(spec.options.get("fill_holes"))
    g = _template(str(template), file_sha256(template), fill)
    job = register_job(mesh, g.mesh, spec.options["landmarks"], source_name=Path(spec.input).stem,
                       target_name=template.stem, fill_holes=fill, g=g)
    path = _inside(out, f"{spec.name}_on_{safe_name(template)}.ply")
    write_mesh(path, job.mesh)
    return [path], job.report   # the keys of bemap register --json


_RUN = {"param": _param, "remesh": _remesh, "register": _register}


def execute(spec: TaskSpec) -> dict[str, Any]:
    """Run one task; return its manifest row (``status`` ``ok`` or ``failed``), never raise."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"input": spec.input, "name": spec.name, "task": spec.task,
                           "pid": os.getpid()}
    caught: list[warnings.WarningMessage] = []
    try:
        if spec.task not in _RUN:
            raise ValueError(f"unknown task {spec.task!r}; choose one of {TASKS}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            mesh, fixes = _repaired(spec, _load(spec))
            row["n_vertices"], row["n_faces"] = mesh.n_vertices, mesh.n_faces
            paths, metrics = _RUN[spec.task](spec, mesh, Path(spec.out_dir))
            metrics = {**metrics, **fixes}     # the repairs' keys, as bemap param reports
        row.update(status="ok", metrics=metrics,
                   outputs=[{"path": p.name, "sha256": file_sha256(p)} for p in paths])
    except (BemapError, ValueError, OSError) as exc:
        row.update(status="failed", error_type=type(exc).__name__, error=_one_line(exc))
    except MemoryError:
        row.update(status="failed", error_type="MemoryError",
                   error="out of memory; give the workers more memory or skip this mesh")
    except Exception as exc:  # a bug in bemap: report it on the row, keep the batch going
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        row.update(status="failed", error_type=type(exc).__name__,
                   error=f"internal error{where}: {_one_line(exc)} (please report it)")
    notes = list(dict.fromkeys(str(w.message).splitlines()[0] for w in caught))
    if notes:
        row["warnings"] = notes[:5]
    row["seconds"] = round(time.perf_counter() - t0, 4)
    return row


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__

"""Run one task over many meshes on Dask distributed, resumably, one manifest row per input.

The client (this process) lists the inputs, skips those whose recorded outputs
still verify, submits the rest, and appends each result to ``results.jsonl`` in
the output folder as it arrives (flushed and synced, so a crash loses nothing
already done). The work runs on a Dask cluster: by default a local cluster of
single-threaded worker processes; or an existing one given by its scheduler
address. A worker that dies has its tasks retried elsewhere by Dask's scheduler;
a task that kills ``allowed-failures`` workers is given up and becomes a failed
row.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import logging
import os
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bemap.batch.tasks import TASKS, TaskSpec, execute, file_sha256, safe_name
from bemap.errors import BatchError, MeshIOError, require_extra
from bemap.io import MESH_SUFFIXES, read_json, strict_json

__all__ = ["MANIFEST", "BatchSummary", "collect_inputs", "load_results", "output_lock",
           "run_batch"]

#: the results manifest's file name inside the output folder
MANIFEST = "results.jsonl"


@dataclass
class BatchSummary:
    """What a batch did.

    Attributes
    ----------
    done, failed, skipped : int
        Inputs processed now with success, with a failure, and skipped because an
        earlier run's result still verifies.
    skipped_failed : int
        Of the skipped, those whose recorded result is a failure.
    total : int
    manifest : Path
    seconds : float
        Wall time of the batch.
    rows : list of dict
        The rows written by this run.
    """

    done: int = 0
    failed: int = 0
    skipped: int = 0
    skipped_failed: int = 0
    total: int = 0
    manifest: Path = Path(MANIFEST)
    seconds: float = 0.0
    rows: list[dict[str, Any]] = field(default_factory=list)


def collect_inputs(items: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """Mesh files from folders, globs, list files (``.txt``: one path per line; ``.json``: a list).

    Relative paths in a list file are relative to its folder. Duplicates are dropped,
    the first occurrence kept.

    Raises
    ------
    MeshIOError
        An item that is no file, folder or matching glob, or an unreadable list.
    """
    found: list[Path] = []
    for item in items:
        s = os.fspath(item)
        p = Path(s)
        if p.is_dir():
            # a dangling symlink is kept: it becomes a failed row, not a silent omission
            found += sorted(q for q in p.iterdir() if q.suffix.lower() in MESH_SUFFIXES
                            and (q.is_file() or q.is_symlink()))
        elif p.suffix.lower() in (".txt", ".json") and p.is_file():
            found += _list_file(p)
        elif p.is_file():
            found.append(p)
        elif any(c in s for c in "*?["):
            hits = sorted(Path(h) for h in glob.glob(s, recursive=True))
            if not hits:
                raise MeshIOError(f"the pattern {s!r} matches no file")
            found += [h for h in hits if h.is_file() or h.is_symlink()]
        else:
            raise MeshIOError(f"cannot use input {s!r}: no such file, folder or pattern")
    seen: set[str] = set()
    out = []
    for f in found:  # over input files (dedupe)
        key = str(f.resolve())
        if key not in seen:
            seen.add(key)
            out.append(f)
    return out


def _list_file(p: Path) -> list[Path]:
    if p.suffix.lower() == ".json":
        entries = read_json(p, "input list")
    else:
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise MeshIOError(f"cannot read the input list {p}: {exc}") from None
        entries = [line.strip() for line in text.splitlines()
                   if line.strip() and not line.lstrip().startswith("#")]
    if not isinstance(entries, list) or not all(isinstance(e, str) and "\0" not in e
                                                for e in entries):
        raise MeshIOError(f"the input list {p} must be a JSON list of paths (or one path per "
                          "line in a .txt file)")
    return [(p.parent / e) if not Path(e).is_absolute() else Path(e) for e in entries]


def _names(inputs: list[Path]) -> list[str]:
    """Sanitised output stems, made unique with a hash of the full path where stems collide."""
    stems = [safe_name(p) for p in inputs]
    counts: dict[str, int] = {}
    for s in stems:
        counts[s] = counts.get(s, 0) + 1
    return [s if counts[s] == 1 else _hashed(s, str(p.resolve()))
            for s, p in zip(stems, inputs, strict=True)]


def _hashed(name: str, key: str) -> str:
    """`name` made unique by a hash of the input's resolved path `key`."""
    return f"{name}-{hashlib.sha1(key.encode()).hexdigest()[:8]}"


def load_results(manifest: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The last row per input of a results manifest (a torn last line is ignored)."""
    rows: dict[str, dict[str, Any]] = {}
    p = Path(manifest)
    if not p.is_file():
        return rows
    with open(p, encoding="utf-8") as fh:
        for line in fh:  # over manifest rows
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if isinstance(row, dict) and isinstance(row.get("input"), str):
                rows[row["input"]] = row
    return rows


def _verified(row: dict[str, Any] | None, out_dir: Path, sha: str, task: str,
              options: dict[str, Any], retry_failed: bool) -> bool:
    if not row or row.get("input_sha256") != sha or row.get("task") != task \
            or row.get("options") != options:
        return False
    if row.get("status") == "failed":
        return not retry_failed
    if row.get("status") != "ok":
        return False
    for out in row.get("outputs", []):
        f = out_dir / out["path"]
        if not f.is_file() or file_sha256(f) != out["sha256"]:
            return False
    return True


def _cluster(workers: int, memory_limit: str | int, dashboard: str | None):
    from distributed import LocalCluster

    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        memory_limit=memory_limit, host="127.0.0.1",
                        dashboard_address=dashboard or "127.0.0.1:0",
                        silence_logs=logging.CRITICAL)


def run_batch(inputs: Sequence[str | os.PathLike[str]], task: str,
              out_dir: str | os.PathLike[str], *, options: dict[str, Any] | None = None,
              workers: int = 2, scheduler: str | None = None, client: Any = None,
              memory_limit: str | int = "4GiB", retries: int = 2,
              max_faces: int = 2_000_000, max_bytes: int = 1 << 30,
              retry_failed: bool = False, dashboard: str | None = None,
              function: Callable[[TaskSpec], dict[str, Any]] = execute,
              progress: Callable[[BatchSummary, int], None] | None = None,
              on_result: Callable[[dict[str, Any]], None] | None = None) -> BatchSummary:
    """Run `task` over every input on Dask; write ``results.jsonl`` in `out_dir`.

    Parameters
    ----------
    inputs : sequence of str or path
        Files, folders, globs or list files (see `collect_inputs`).
    task : str
        ``param``, ``remesh`` or ``register`` (the latter with ``options["template"]``
        and ``options["landmarks"]``).
    out_dir : str or path
        Created if needed; outputs are named after the inputs' sanitised stems.
    options : dict, optional
        Task options (``method``, ``beta``, ``vertices``, ``fill_holes``, ...).
    workers : int, optional
        Worker processes of the local cluster.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of an existing cluster instead of a local one.
    client : distributed.Client, optional
        An existing client instead (neither cluster is made or closed).
    memory_limit : str or int, optional
        Per worker of the local cluster (one task at a time each): Dask's nanny
        restarts a worker that goes over it.
    retries : int, optional
        How many worker deaths a task may cause before it is given up (Dask's
        ``distributed.scheduler.allowed-failures``; local cluster only).
    max_faces, max_bytes : int, optional
        Inputs over these limits fail with a message, before they are read in full.
    retry_failed : bool, optional
        Redo inputs whose recorded row failed (by default a rerun skips them).
    dashboard : str, optional
        Address of the local cluster's dashboard (default: a free port on 127.0.0.1,
        never another interface unless asked).
    function : callable, optional
        What runs per input (default `execute`).
    progress : callable, optional
        Called with the summary so far and the number of remaining inputs.
    on_result : callable, optional
        Called with each row as it is written.

    Returns
    -------
    BatchSummary

    Raises
    ------
    MeshIOError
        Bad inputs list, an unwritable output folder.
    BatchError
        Another batch is writing into `out_dir` now (it holds the folder's lock), or the
        scheduler cannot be reached.
    ValueError
        An unknown task, a register task without template and landmarks.
    """
    t0 = time.perf_counter()
    options = dict(options or {})
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; choose one of {', '.join(TASKS)}")
    if task == "register" and not (options.get("template") and options.get("landmarks")):
        raise ValueError("the register task needs a template mesh and a landmarks file")
    for key in ("template", "landmarks"):
        if options.get(key):
            if not Path(options[key]).is_file():
                raise MeshIOError(f"cannot read the {key} {options[key]}: no such file")
            options[key] = str(Path(options[key]).resolve())
    files = collect_inputs(inputs)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MeshIOError(f"cannot create the output folder {out}: {exc.strerror}") from None
    with output_lock(out):
        return _run_locked(files, task, out, options, workers=workers, scheduler=scheduler,
                           client=client, memory_limit=memory_limit, retries=retries,
                           max_faces=max_faces, max_bytes=max_bytes, retry_failed=retry_failed,
                           dashboard=dashboard, function=function, progress=progress,
                           on_result=on_result, t0=t0)


@contextlib.contextmanager
def output_lock(out: Path) -> Iterator[None]:
    """Hold the output folder's batch lock for the block: an OS file lock on its manifest
    (`MANIFEST`), the file every run of the folder appends to.

    The lock goes with the process: a batch that is killed leaves none behind, and no
    lock file is left in the folder.

    Raises
    ------
    BatchError
        Another batch holds it.
    MeshIOError
        The manifest cannot be opened for appending.
    """
    path = out / MANIFEST
    try:
        fh = open(path, "a", encoding="utf-8")
    except OSError as exc:
        raise MeshIOError(f"cannot write into the output folder {out}: {exc.strerror}") from None
    with fh:
        try:
            _try_lock(fh)
        except BlockingIOError:
            raise BatchError(f"another bemap batch is writing into {out} now: wait for it to "
                             "finish, or give another output folder") from None
        yield


def _try_lock(fh: Any) -> None:
    """An exclusive, non-blocking lock on an open file; BlockingIOError when it is held."""
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        fh.seek(0)
        try:
            msvcrt.locking(fh.fileno(), msvcrt.LK_NBLCK, 1)  # type: ignore[attr-defined]
        except OSError:
            raise BlockingIOError from None
        return
    fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)


def _run_locked(files: list[Path], task: str, out: Path, options: dict[str, Any], *,
                workers: int, scheduler: str | None, client: Any, memory_limit: str | int,
                retries: int, max_faces: int, max_bytes: int, retry_failed: bool,
                dashboard: str | None, function: Callable[[TaskSpec], dict[str, Any]],
                progress: Callable[[BatchSummary, int], None] | None,
                on_result: Callable[[dict[str, Any]], None] | None, t0: float) -> BatchSummary:
    manifest = out / MANIFEST
    previous = load_results(manifest)
    summary = BatchSummary(total=len(files), manifest=manifest)
    specs, shas, unreadable = [], {}, []
    # a name an earlier run gave another input stays that input's: outputs never collide
    # across runs into one folder (two scans/face.ply from different folders, say)
    taken = {row["name"]: inp for inp, row in previous.items()
             if isinstance(row.get("name"), str)}
    for f, name in zip(files, _names(files), strict=True):  # over inputs (cheap checks)
        key = str(f.resolve())
        if taken.get(name, key) != key:
            name = _hashed(name, key)
        try:
            sha = file_sha256(f)
        except OSError as exc:
            unreadable.append({"input": key, "name": name, "task": task, "status": "failed",
                               "error_type": "MeshIOError",
                               "error": f"cannot read {f}: {exc.strerror}"})
            continue
        if _verified(previous.get(key), out, sha, task, options, retry_failed):
            summary.skipped += 1
            summary.skipped_failed += previous[key].get("status") == "failed"
            continue
        shas[key] = sha
        specs.append(TaskSpec(key, name, task, str(out.resolve()), options, max_faces,
                              max_bytes))
    with open(manifest, "a", encoding="utf-8") as fh:
        def write(row: dict[str, Any]) -> None:
            row.setdefault("options", options)
            row.setdefault("input_sha256", shas.get(row["input"]))
            fh.write(json.dumps(strict_json(row), sort_keys=True, allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
            summary.rows.append(row)
            if row["status"] == "ok":
                summary.done += 1
            else:
                summary.failed += 1
            if on_result is not None:
                on_result(row)

        for row in unreadable:
            write(row)
        if specs:
            _run(specs, function, write, summary, workers=workers, scheduler=scheduler,
                 client=client, memory_limit=memory_limit, retries=retries,
                 dashboard=dashboard, progress=progress)
    summary.seconds = time.perf_counter() - t0
    return summary


def _run(specs: list[TaskSpec], function: Callable[[TaskSpec], dict[str, Any]],
         write: Callable[[dict[str, Any]], None], summary: BatchSummary, *, workers: int,
         scheduler: str | None, client: Any, memory_limit: str | int, retries: int,
         dashboard: str | None, progress: Callable[[BatchSummary, int], None] | None) -> None:
    require_extra("distributed", "batch", "bemap batch (Dask distributed)")
    import dask
    from distributed import Client, as_completed
    from distributed.scheduler import KilledWorker

    own_cluster = own_client = None
    # one task per worker thread at a time: a worker that dies then takes down only the task
    # it was running, and innocent queued tasks are not counted against their retries
    with dask.config.set({"distributed.scheduler.allowed-failures": retries,
                          "distributed.scheduler.worker-saturation": 1.0}):
        if client is None:
            if scheduler is not None:
                try:
                    own_client = Client(scheduler, timeout="10s")
                except (OSError, TimeoutError, ValueError, MemoryError) as exc:
                    # a dead address, a refused port, a service that is not a Dask scheduler
                    # (whose answer can decode as an absurd message length)
                    what = " ".join(str(exc).split())[:200] or type(exc).__name__
                    raise BatchError(f"cannot reach the Dask scheduler {scheduler} within 10 s "
                                     f"({what}); check the address and that the scheduler "
                                     "runs") from None
            else:
                own_cluster = _cluster(workers, memory_limit, dashboard)
                own_client = Client(own_cluster)
            client = own_client
        try:
            run = uuid.uuid4().hex[:8]   # keys unique per run: a cluster may still hold old ones
            futures = {client.submit(function, s, key=f"bemap-{s.task}-{s.name}-{run}",
                                     pure=False): s for s in specs}
            remaining = len(futures)
            if progress is not None:
                progress(summary, remaining)

            def finish(row: dict[str, Any]) -> None:
                nonlocal remaining
                remaining -= 1
                write(row)
                if progress is not None:
                    progress(summary, remaining)

            suspects = []
            for fut in as_completed(futures):  # over results as they arrive
                spec = futures[fut]
                try:
                    row = fut.result()
                except KilledWorker:
                    # it may only have shared a dying worker's turn with the culprit (Dask can
                    # place a rescheduled task beside a running one): tried again alone below
                    suspects.append(spec)
                    continue
                except Exception as exc:  # the cluster lost the task in another way
                    row = _lost(spec, exc)
                finish(row)
            for spec in suspects:   # one at a time: a task that kills workers alone is the one
                try:
                    row = client.submit(function, spec, key=f"bemap-{spec.task}-{spec.name}-"
                                        f"{run}-alone", pure=False).result()
                except KilledWorker as exc:
                    row = _failed(spec, "KilledWorker",
                                  f"the task ended {retries + 1} worker processes (out of memory, "
                                  f"or a crash in a compiled library); given up: {exc}")
                except Exception as exc:
                    row = _lost(spec, exc)
                finish(row)
        finally:
            if own_client is not None:
                own_client.close()
            if own_cluster is not None:
                own_cluster.close()


def _lost(spec: TaskSpec, exc: Exception) -> dict[str, Any]:
    """The row of a task the cluster lost (not the task's own failure)."""
    return _failed(spec, type(exc).__name__, f"the task was lost: {exc}")


def _failed(spec: TaskSpec, kind: str, message: str) -> dict[str, Any]:
    return {"input": spec.input, "name": spec.name, "task": spec.task, "status": "failed",
            "error_type": kind, "error": message.splitlines()[0]}


"""``bemap batch INPUT... --task param|remesh|register -o DIR``: many meshes on Dask."""

from __future__ import annotations

import argparse
import re
import sys

from bemap.cli._common import (
    UsageError,
    check_beta_option,
    emit_json,
    float_arg,
    int_arg,
    plain_fill,
)
from bemap.errors import require_extra

OPTIONS = ("method", "solver", "json", "fill", "parts")


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="+", help="mesh files, folders, globs ('scans/*.ply') or "
                   "lists (.txt: one path per line; .json: a list of paths)")
    p.add_argument("--task", required=True, choices=("param", "remesh", "register"),
                   help="what to run on every input: param (a disk map, .obj), remesh (.ply) or "
                        "register (onto --template, with --landmarks)")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="output folder; results.jsonl in it records every input")
    p.add_argument("--template", help="register: the mesh every input is registered onto")
    p.add_argument("--landmarks", metavar="LM.json",
                   help="register: landmark sets keyed by file stem (format: docs/formats.md, "
                        "Landmark files)")
    p.add_argument("--vertices", type=int_arg("vertices"), default=None,
                   help="remesh: lattice vertices")
    p.add_argument("--workers", type=int_arg("workers"), default=2,
                   help="worker processes of the local cluster (default 2)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="use this existing Dask cluster instead of a local one")
    p.add_argument("--memory-limit", default="4GiB",
                   help="per local worker; a worker over it is restarted (default 4GiB)")
    p.add_argument("--retries", type=int_arg("retries"), default=2,
                   help="worker deaths a task may cause before it is given up (default 2)")
    p.add_argument("--max-faces", type=int_arg("max_faces"), default=2_000_000,
                   help="inputs with more faces fail (default 2,000,000)")
    p.add_argument("--max-mb", type=float_arg("max_mb"), default=1024.0,
                   help="inputs larger than this many MiB fail (default 1024)")
    p.add_argument("--retry-failed", action="store_true",
                   help="redo inputs whose recorded result is a failure")
    p.add_argument("--dashboard", nargs="?", const="127.0.0.1:8787", default=None,
                   metavar="ADDR", help="serve the local cluster's dashboard (default address "
                   "127.0.0.1:8787; none unless asked)")


class _Bar:
    """done / failed / remaining on one stderr line, redrawn in place on a terminal."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.on = not args.quiet and sys.stderr.isatty()

    def __call__(self, summary, remaining: int) -> None:
        if not self.on:
            return
        total = summary.done + summary.failed + remaining
        width = 30
        filled = int(width * (summary.done + summary.failed) / max(total, 1))
        print(f"\r[{'#' * filled}{'.' * (width - filled)}] {summary.done} done, "
              f"{summary.failed} failed, {remaining} remaining", end="", file=sys.stderr,
              flush=True)
        if remaining == 0:
            print(file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from bemap.batch import run_batch

    if args.workers < 1 or args.retries < 0 or args.max_faces < 1 or not args.max_mb > 0:
        raise UsageError("--workers, --max-faces and --max-mb must be positive, --retries "
                         "non-negative")
    if args.task == "register" and not (args.template and args.landmarks):
        raise UsageError("--task register needs --template and --landmarks")
    if args.scheduler and not re.fullmatch(r"(tcp|tls)://[^\s:/]+:\d{1,5}", args.scheduler):
        raise UsageError(f"--scheduler must look like tcp://HOST:PORT, got {args.scheduler!r}")
    require_extra("distributed", "batch", "bemap batch (Dask distributed)")
    try:
        from dask.utils import parse_bytes

        limit = parse_bytes(args.memory_limit)
    except (ValueError, TypeError):
        raise UsageError(f"--memory-limit must be a size such as 4GiB or 500MB, got "
                         f"{args.memory_limit!r}") from None
    if not 0 < limit <= 2**50:
        raise UsageError(f"--memory-limit must be positive and at most 1 PiB, got "
                         f"{args.memory_limit!r}")
    check_beta_option(args)
    options = {"method": args.method}
    if args.beta != "auto":
        options["beta"] = args.beta
    if args.paper:
        options["paper"] = True
    if args.backend != "auto":
        options["backend"] = args.backend
    if args.vertices is not None:
        options["vertices"] = args.vertices
    if plain_fill(args):
        options["fill_holes"] = True
    if args.weld is not None:
        options["weld"] = args.weld
    for flag in ("split_nonmanifold", "keep_largest"):
        if getattr(args, flag):
            options[flag] = True
    if args.component is not None:
        options["component"] = args.component
    if args.keep_largest and args.component is not None:
        raise UsageError("--keep-largest and --component both choose the part to keep: give one")
    if args.task == "register":
        options.update(template=args.template, landmarks=args.landmarks)
    s = run_batch(args.inputs, args.task, args.output, options=options, workers=args.workers,
                  scheduler=args.scheduler, memory_limit=args.memory_limit,
                  retries=args.retries, max_faces=args.max_faces,
                  max_bytes=int(args.max_mb * (1 << 20)), retry_failed=args.retry_failed,
                  dashboard=args.dashboard, progress=_Bar(args))
    failed = s.failed + s.skipped_failed
    report = {"task": args.task, "total": s.total, "done": s.done, "failed": s.failed,
              "skipped": s.skipped, "skipped_failed": s.skipped_failed,
              "seconds": round(s.seconds, 3), "manifest": str(s.manifest)}
    if args.json:
        emit_json(report)
    elif not args.quiet:
        print(f"batch {args.task}: {s.done} done, {s.failed} failed, {s.skipped} skipped "
              f"({s.skipped_failed} of them failed before) of {s.total} in {s.seconds:.1f} s "
              f"-> {s.manifest}")
        for row in s.rows:
            if row["status"] != "ok":
                print(f"  failed {row['input']}: {row['error']}", file=sys.stderr)
    return 1 if failed else 0

"""Batch throughput (a benchmark): ``bemap batch --task param`` with 1 and 2 workers.

Inputs: every mesh of ``../shared/meshes/disk/`` and ``faces_scans/`` (31 meshes,
0.6k-186k faces). Each run starts its own local Dask cluster in a fresh output
folder (cluster start-up included in the wall time), then a rerun of the 2-worker
batch shows the resume path. Prints one table; also checks that both runs wrote
byte-identical outputs (the same input gives the same bytes on one machine).

    python bench/batch.py
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from _child import run_bemap

MESHES = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def _batch(out: Path, workers: int) -> tuple[float, dict]:
    rc, rep, err, wall = run_bemap(["batch", str(MESHES / "disk"), str(MESHES / "faces_scans"),
                                    "--task", "param", "-o", str(out), "--workers", str(workers)])
    if rc not in (0, 1):
        raise SystemExit(err)
    return wall, rep


def main() -> int:
    if not (MESHES / "disk").is_dir():
        print(f"{MESHES} not found", file=sys.stderr)
        return 1
    rows = ["| run | workers | meshes | done | failed | skipped | wall s | meshes / min | "
            "Mfaces / min | task seconds (sum) |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    sums = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2, 2):
            out = Path(tmp) / f"w{workers}"
            rerun = out.exists()
            wall, rep = _batch(out, workers)
            manifest = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
            faces = sum(r.get("n_faces", 0) for r in manifest if r["status"] == "ok")
            tasks = sum(r.get("seconds", 0) for r in manifest)
            if not rerun:
                sums[workers] = {r["name"]: r["outputs"][0]["sha256"] for r in manifest
                                 if r["status"] == "ok"}
            label = "rerun (resume)" if rerun else "fresh"
            processed = rep["done"] + rep["failed"]
            rows.append(f"| {label} | {workers} | {rep['total']} | {rep['done']} | "
                        f"{rep['failed']} | {rep['skipped']} | {wall:.1f} | "
                        f"{60 * processed / wall:.1f} | "
                        f"{60 * faces / wall / 1e6 if processed else 0:.2f} | "
                        f"{tasks if processed else 0:.1f} |")
            print(rows[-1], file=sys.stderr, flush=True)
    print("\n".join(rows))
    same = sums.get(1) == sums.get(2)
    print(f"\noutputs byte-identical between 1 and 2 workers: {same} "
          f"({len(sums.get(1, {}))} files)")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Fingerprints of bemap's outputs, to show a refactor changed nothing.

Maps every method on a few meshes (bemap's generated shapes and the Lion it ships),
remeshes, registers, morphs and writes a talking-head glb, then prints one SHA-256 per
output: of the map's coordinates, of the files written and of the reports with their
timings removed. Run it on two trees and diff the outputs::

    python3 tools/fingerprint.py > after.txt
    PYTHONPATH=/path/to/old/src python3 tools/fingerprint.py > before.txt
    diff before.txt after.txt
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

TIMING_KEYS = {"seconds", "timings", "wall_seconds", "elapsed", "pid", "time"}


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _strip(obj: Any) -> Any:
    """The report without wall times, process ids and paths to temporary folders."""
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items()
                if k not in TIMING_KEYS and not k.endswith("seconds")}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    if isinstance(obj, str) and tempfile.gettempdir() in obj:
        return Path(obj).name
    return obj


def _report(obj: Any) -> str:
    return _digest(json.dumps(_strip(obj), sort_keys=True, default=str).encode())


def _maps(lion: Path) -> None:
    from bemap.io import read_mesh
    from bemap.parameterization import parameterize_disk
    from bemap.shapes import bumpy_cap, planar_disk

    meshes = {"bumpy_cap": bumpy_cap(rings=14), "planar_disk": planar_disk(rings=10),
              "lion": read_mesh(lion)}
    runs = [("balanced", {}), ("conformal", {}), ("equiareal", {}),
            ("balanced", {"paper": True}), ("equiareal", {"paper": True}),
            ("balanced", {"beta": 0.3})]
    for name, mesh in meshes.items():
        for method, opts in runs:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                g = parameterize_disk(mesh, method, **opts)
            tag = ",".join(f"{k}={v}" for k, v in opts.items())
            print(f"map {name} {method} {tag}: uv {_digest(g.uv.tobytes())} "
                  f"info {_report(g.info)} beta {g.beta!r}")


def _cli(args: list[str], cwd: Path) -> Any:
    out = subprocess.run([sys.executable, "-m", "bemap", *args], cwd=cwd, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out) if out.strip().startswith(("{", "[")) else out


def _files(folder: Path) -> None:
    for p in sorted(folder.rglob("*")):
        if not p.is_file():
            continue
        if p.suffix == ".jsonl":   # a batch's rows carry their wall times
            rows = [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
            print(f"file {p.relative_to(folder)}: {_report(rows)}")
        else:
            print(f"file {p.relative_to(folder)}: {_digest(p.read_bytes())}")


def _commands(lion: Path, work: Path, broadcast: bool) -> None:
    faces = work / "faces"
    _cli(["example", "faces", "-o", str(faces), "-q"], work)
    print("param", _report(_cli(["param", str(lion), "-o", "lion_map.obj", "--json",
                                 "--plot", "lion.png"], work)))
    print("param glb", _report(_cli(["param", str(lion), "-o", "lion_map.glb", "--json"],
                                    work)))
    print("remesh", _report(_cli(["remesh", str(lion), "-o", "lion_remesh.ply", "--json",
                                  "--compare"], work)))
    neutral, opened = faces / "neutral.ply", faces / "open.ply"
    print("register", _report(_cli(["register", str(opened), str(neutral), "--landmarks",
                                    str(faces / "landmarks.json"), "-o", "reg.ply", "--json"],
                                   work)))
    print("morph", _report(_cli(["morph", str(neutral), str(opened), "--landmarks",
                                 str(faces / "landmarks.json"), "-o", "morph", "--frames", "4",
                                 "--json"], work)))
    for task in ("param", "remesh"):
        batch = _cli(["batch", "--task", task, str(lion), str(neutral), "-o", f"batch_{task}",
                      "--json", "-q", "--workers", "1"], work)
        print(f"batch {task}", _report(batch))
    if broadcast:
        print("broadcast", _report(_cli(["broadcast", "你好", "-o", "hello.mp4", "--glb",
                                         "hello.glb", "--json", "-q"], work)))
        print("broadcast faces", _report(_cli(
            ["broadcast", "八百", "-o", "scan.mp4", "--glb", "scan.glb", "--faces", str(faces),
             "--vertices", "800", "--json", "-q"], work)))
    _files(work)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-broadcast", action="store_true", help="skip the talking head")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        _cli(["example", "lion", "-o", str(work / "lion.ply"), "-q"], work)
        lion = work / "lion.ply"
        _maps(lion)
        _commands(lion, work, not args.no_broadcast)


if __name__ == "__main__":
    main()

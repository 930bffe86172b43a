"""Run the public MATLAB peers in GNU Octave on a mesh and score their maps (a benchmark tool).

The peers are Choi and Lui's ``disk_conformal_map`` (Fast Disk Conformal Parameterization,
J. Sci. Comput. 2015; github.com/garyptchoi/disk-conformal-map) and Yueh et al.'s
``DiskmapSEM`` (stretch energy minimization, J. Sci. Comput. 2019; the MonkeyChuang/DiskmapSEM
repository). Their code is not part of bemap: check the two repositories out side by side in
a folder of your own and pass it as ``--peers`` (or ``BEMAP_PEERS``)::

    PEERS/disk-conformal-map/mfile/disk_conformal_map.m
    PEERS/DiskmapSEM/subprograms/DiskmapSEM.m

(any folder names; the ``.m`` files are found by name). Each map is scored with
`bemap.distortion_summary` on the peer's ``(n, 2)`` output, vertex order unchanged, as
``bemap metrics`` scores a map file.

    apt-get install octave
    python bench/peers.py MESH [--peers DIR] [--timeout 900]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import bemap

#: MATLAB functions Octave lacks (TriRep, freeBoundary, vertexAttachments), our own stand-ins
SHIMS = Path(__file__).resolve().parent / "octave"

#: peer name -> (the .m file that defines it, the Octave call; V and F are loaded)
PEERS = {
    "choi_lui": ("disk_conformal_map.m", "uv = disk_conformal_map(V, F);"),
    "sem": ("DiskmapSEM.m", "uv = DiskmapSEM(F, V);"),
}


def peer_folder(peers: Path, name: str) -> Path:
    """The folder of `peers` whose tree holds the peer's entry point, to add with genpath."""
    entry = PEERS[name][0]
    hits = sorted(peers.rglob(entry))
    if not hits:
        raise FileNotFoundError(f"{entry} not found under {peers}: check the peer's repository "
                                f"out there (see bench/peers.py)")
    # the repository root: the entry point's folder's parent holds its helper folders
    return hits[0].parent.parent


def run_peer(mesh: bemap.TriMesh, name: str, peers: Path, *, timeout: float = 900.0
             ) -> tuple[np.ndarray | None, float, str]:
    """Run peer `name` on `mesh` in Octave: its (n, 2) map (None when it failed), the
    seconds inside Octave (the call alone), and Octave's last output line."""
    if shutil.which("octave-cli") is None:
        raise FileNotFoundError("octave-cli is not installed: apt-get install octave")
    root = peer_folder(peers, name)
    with tempfile.TemporaryDirectory(prefix="bemap-peer-") as tmp:
        t = Path(tmp)
        np.savetxt(t / "V.txt", mesh.vertices, fmt="%.17g")
        np.savetxt(t / "F.txt", mesh.faces + 1, fmt="%d")
        script = (f"addpath(genpath('{root}')); addpath('{SHIMS}'); warning('off', 'all');"
                  f"V = load('-ascii', '{t / 'V.txt'}'); F = load('-ascii', '{t / 'F.txt'}');"
                  f"tic; {PEERS[name][1]} s = toc;"
                  f"uv = double(uv(:, 1:2)); save('-ascii', '-double', '{t / 'uv.txt'}', 'uv');"
                  f"printf('seconds %.6f\\n', s);")
        try:
            p = subprocess.run(["octave-cli", "--no-gui", "--quiet", "--no-window-system",
                                "--eval", script], capture_output=True, text=True,
                               timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            return None, float(timeout), f"timed out after {timeout:g} s"
        out = (p.stdout + p.stderr).strip().splitlines()
        secs = next((float(x.split()[1]) for x in out if x.startswith("seconds ")), float("nan"))
        uv_file = t / "uv.txt"
        if p.returncode != 0 or not uv_file.exists():
            return None, secs, out[-1] if out else f"octave exited {p.returncode}"
        uv = np.loadtxt(uv_file).reshape(-1, 2)
    if uv.shape != (mesh.n_vertices, 2):
        return None, secs, f"the map has shape {uv.shape}, not ({mesh.n_vertices}, 2)"
    return uv, secs, out[-1] if out else ""


def score(mesh: bemap.TriMesh, uv: np.ndarray | None) -> dict:
    """`distortion_summary` of a peer map (non-finite maps are reported as failed)."""
    if uv is None or not np.isfinite(uv).all():
        return {"failed": True}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = bemap.distortion_summary(mesh, uv)
    return {"failed": False, "angle_mean": s["angle_mean"], "area_sd": s["area_sd"],
            "folds": int(s["folds"])}


def default_peers() -> Path | None:
    env = os.environ.get("BEMAP_PEERS")
    return Path(env) if env else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh", type=Path)
    ap.add_argument("--peers", type=Path, default=default_peers(),
                    help="folder holding the peers' repositories (default: $BEMAP_PEERS)")
    ap.add_argument("--timeout", type=float, default=900.0)
    args = ap.parse_args()
    if args.peers is None:
        ap.error("--peers DIR (or BEMAP_PEERS) is required")
    mesh = bemap.read_mesh(args.mesh)
    for name in PEERS:
        t0 = time.perf_counter()
        uv, secs, last = run_peer(mesh, name, args.peers, timeout=args.timeout)
        row = {"peer": name, "seconds": secs, "wall_s": time.perf_counter() - t0, **score(mesh, uv)}
        if uv is None:
            row["why"] = last
        print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Speed and scale of bemap's balanced map against the paper and libigl (a benchmark).

Per mesh, each in fresh subprocesses (so peak memory is per run): bemap's default
balanced map with beta* (``seconds`` = loaded mesh to final map, as Table 4.1; and
the whole ``bemap param`` command's wall time, reading and writing included), the
default conformal and equiareal maps (``--also``), the balanced map in ``--paper``
mode, libigl's harmonic disk map (boundary_loop +
map_vertices_to_circle + harmonic) and libigl ARAP (precomputation + 10 iterations
from the harmonic map), all medians of ``--repeats`` runs measured in this one run.
Large meshes are made here by 1-to-4 midpoint subdivision with a small normal
jitter (not trivially smooth) of ``disk/left_hand`` and ``disk/matterhorn`` (``--large``),
and of ``disk/ogre_cut`` and ``disk/matterhorn`` to 10.2 M and 11.9 M faces (``--huge``);
the meshes of 1.69 M faces or more get a table of issue 33's scale targets; every
bemap run also reports PARDISO's own time in it (the floor of the balanced map).

    pip install -e '.[bench]'
    python bench/speed.py [--repeats 3] [--large | --huge] [--out bench/out]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "meshes" / "disk"
PAPER_SECONDS = {"chinese_lion": 3.17, "stanford_bunny_65k": 9.37, "human_brain": 19.77,
                 "left_hand": 20.30}

BEMAP = r"""
import io, json, resource, sys, contextlib
def peak_mib():
    # VmHWM of this process image (ru_maxrss would carry the forking parent's high-water mark)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

import time
from bemap.solvers import sparse as _sparse
spent = {"s": 0.0, "calls": 0}
_call = _sparse.SPDPattern._pardiso_call
def _timed(self, phase, b):   # PARDISO's own time: analysis, factorizations, solves
    if phase < 0:             # the release at garbage collection is not the map's work
        return _call(self, phase, b)
    t = time.perf_counter()
    try:
        return _call(self, phase, b)
    finally:
        spent["s"] += time.perf_counter() - t
        spent["calls"] += 1
_sparse.SPDPattern._pardiso_call = _timed

from bemap.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    rc = main(["param", sys.argv[1], "-o", sys.argv[2], "--json", "-q"] + sys.argv[3:])
rep = json.loads(buf.getvalue())
rep["peak_mib"] = peak_mib()
rep["pardiso_s"] = spent["s"] if spent["calls"] else None
rep["pardiso_calls"] = spent["calls"]
print(json.dumps(rep))
"""

IGL = r"""
import json, resource, sys, time, warnings
def peak_mib():
    # VmHWM of this process image (ru_maxrss would carry the forking parent's high-water mark)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

import numpy as np, igl
from bemap import read_mesh, distortion_summary
mesh = read_mesh(sys.argv[1])
V, F = np.array(mesh.vertices), np.array(mesh.faces)
t0 = time.perf_counter()
bnd = igl.boundary_loop(F)
uv = igl.harmonic(V, F, bnd, igl.map_vertices_to_circle(V, bnd), 1)
t1 = time.perf_counter()
# ARAP's rest state is the surface metric: start from the harmonic map scaled to its area
uv0 = uv * np.sqrt(0.5 * igl.doublearea(V, F).sum() / np.pi)
data = igl.ARAPData()
data.with_dynamics = True  # libigl's ARAP parameterization: free boundary, no constraints
data.max_iter = 10
igl.arap_precomputation(V, F, 2, np.zeros(0, dtype=np.int64), data)
uva = igl.arap_solve(np.zeros((0, 0)), data, uv0)
t2 = time.perf_counter()
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    sh = distortion_summary(mesh, uv)
    sa = distortion_summary(mesh, uva)
print(json.dumps({"harmonic_s": t1 - t0, "arap_s": t2 - t1, "harmonic": sh, "arap": sa,
                  "arap_iterations": 10,
                  "peak_mib": peak_mib()}))
"""


def subdivide(V: np.ndarray, F: np.ndarray, *, jitter: float, seed: int) -> tuple:
    """1-to-4 midpoint subdivision; original vertices first, then one per edge, jittered."""
    n = len(V)
    he = np.sort(np.stack([F, np.roll(F, -1, axis=1)], axis=-1).reshape(-1, 2), axis=1)
    edges, inv = np.unique(he[:, 0] * n + he[:, 1], return_inverse=True)
    i, j = edges // n, edges % n
    mid = n + inv.reshape(-1, 3)  # mid[f, c] is on edge (F[f,c], F[f,c+1])
    V2 = np.vstack([V, 0.5 * (V[i] + V[j])])
    a, b, c = F[:, 0], F[:, 1], F[:, 2]
    ab, bc, ca = mid[:, 0], mid[:, 1], mid[:, 2]
    F2 = np.vstack([np.column_stack([a, ab, ca]), np.column_stack([ab, b, bc]),
                    np.column_stack([ca, bc, c]), np.column_stack([ab, bc, ca])])
    P = V2[F2]
    fn = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    vn = np.zeros_like(V2)
    for k in range(3):
        np.add.at(vn, F2[:, k], fn)
    vn /= np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-300)
    h = np.linalg.norm(V2[F2[:, 0]] - V2[F2[:, 1]], axis=1).mean()
    V2 = V2 + jitter * h * np.random.default_rng(seed).normal(size=(len(V2), 1)) * vn
    return V2, F2


def make_large(out: Path) -> list[tuple[str, Path]]:
    from bemap import read_mesh, write_mesh
    from bemap.mesh import TriMesh

    made = []
    hand = read_mesh(SHARED / "left_hand.ply")
    V, F = np.array(hand.vertices), np.array(hand.faces)
    for level in (1, 2):
        V, F = subdivide(V, F, jitter=0.05, seed=level)
        path = out / f"left_hand_x{4 ** level}.ply"
        if not path.exists():
            write_mesh(path, TriMesh(V, F))
        made.append((f"left_hand subdivided x{4 ** level}", path))
    mt = read_mesh(SHARED / "matterhorn.ply")
    V, F = subdivide(np.array(mt.vertices), np.array(mt.faces), jitter=0.05, seed=7)
    path = out / "matterhorn_x4.ply"
    if not path.exists():
        write_mesh(path, TriMesh(V, F))
    made.append(("matterhorn subdivided x4", path))
    return made


def make_huge(out: Path) -> list[tuple[str, Path]]:
    """The 10 M-face target's meshes: ogre_cut subdivided four times (10.2 M faces) and
    matterhorn subdivided three times (11.9 M faces)."""
    from bemap import read_mesh, write_mesh
    from bemap.mesh import TriMesh

    made = []
    for name, levels, seed in (("ogre_cut", 4, 31), ("matterhorn", 3, 11)):
        label = f"{name} subdivided x{4 ** levels}"
        path = out / f"{name}_x{4 ** levels}.ply"
        if not path.exists():
            mesh = read_mesh(SHARED / f"{name}.ply")
            V, F = np.array(mesh.vertices), np.array(mesh.faces)
            for level in range(levels):
                V, F = subdivide(V, F, jitter=0.05, seed=seed + level)
            write_mesh(path, TriMesh(V, F))
        made.append((label, path))
    return made


def child(code: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True,
                         text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--large", action="store_true", help="also the subdivided large meshes")
    ap.add_argument("--no-paper-mode", action="store_true",
                    help="skip the --paper runs (made on the paper's four meshes only)")
    ap.add_argument("--no-igl", action="store_true", help="skip libigl")
    ap.add_argument("--also", nargs="*", default=["conformal", "equiareal"],
                    help="other methods timed beside the balanced map (default: conformal "
                         "equiareal; none: --also)")
    ap.add_argument("--huge", action="store_true",
                    help="only the balanced maps of ogre_cut subdivided x256 (10.2 M faces) and "
                         "matterhorn subdivided x64 (11.9 M faces), "
                         "once: the 10 M-face target")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out")
    args = ap.parse_args()
    if args.huge:
        args.repeats, args.also, args.no_igl, args.no_paper_mode = 1, [], True, True
    if not SHARED.is_dir():
        print(f"the meshes are not here ({SHARED})", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    meshes = [(k, SHARED / f"{k}.ply") for k in PAPER_SECONDS]
    if args.huge:
        meshes = make_huge(args.out)
    elif args.large:
        meshes += make_large(args.out)
    rows, records = [], []
    for label, path in meshes:
        uv = str(args.out / "uv.npy")
        runs = [child(BEMAP, str(path), uv) for _ in range(args.repeats)]
        rec = {"mesh": label, "faces": runs[0]["n_faces"],
               "seconds": statistics.median(r["seconds"] for r in runs),
               "wall_seconds": statistics.median(r["wall_seconds"] for r in runs),
               "peak_mib": max(r["peak_mib"] for r in runs), "beta": runs[0]["beta"],
               "angle_mean": runs[0]["angle_mean"], "area_sd": runs[0]["area_sd"],
               "folds": runs[0]["folds"], "all_seconds": [r["seconds"] for r in runs],
               "pardiso_s": _median_of(runs, "pardiso_s"),
               "pardiso_calls": runs[0]["pardiso_calls"]}
        for method in args.also:  # the conformal and equiareal maps, same mesh, same run
            mr = [child(BEMAP, str(path), uv, "-m", method) for _ in range(args.repeats)]
            rec[f"{method}_seconds"] = statistics.median(r["seconds"] for r in mr)
            rec[f"{method}_angle_mean"] = mr[0]["angle_mean"]
            rec[f"{method}_area_sd"] = mr[0]["area_sd"]
            rec[f"{method}_folds"] = mr[0]["folds"]
            rec[f"{method}_pardiso_s"] = _median_of(mr, "pardiso_s")
        if not args.no_paper_mode and label in PAPER_SECONDS:  # the 4x target's meshes
            pr = [child(BEMAP, str(path), uv, "--paper") for _ in range(args.repeats)]
            rec.update(paper_mode_seconds=statistics.median(r["seconds"] for r in pr),
                       paper_mode_beta=pr[0]["beta"], paper_mode_angle_mean=pr[0]["angle_mean"],
                       paper_mode_area_sd=pr[0]["area_sd"])
        if not args.no_igl:
            ig = [child(IGL, str(path)) for _ in range(args.repeats)]
            rec.update(igl_harmonic_s=statistics.median(r["harmonic_s"] for r in ig),
                       igl_arap_s=statistics.median(r["arap_s"] for r in ig),
                       igl_harmonic_area_sd=ig[0]["harmonic"]["area_sd"],
                       igl_arap_area_sd=ig[0]["arap"]["area_sd"],
                       igl_arap_folds=ig[0]["arap"]["folds"],
                       igl_harmonic_folds=ig[0]["harmonic"]["folds"])
        records.append(rec)
        print(json.dumps(rec), file=sys.stderr, flush=True)
    rows = ["| mesh | faces | bemap s | wall s | paper s | x paper | --paper s | x paper "
            "| igl harmonic s | bemap / harmonic | igl ARAP s | bemap / ARAP | peak MiB | beta* "
            "| angle mean | area SD | folds | ARAP area SD | ARAP folds |"]
    rows.append("|---|" + "---:|" * 18)
    nan = float("nan")
    for r in records:
        ps = PAPER_SECONDS.get(r["mesh"], nan)
        pm = r.get("paper_mode_seconds", nan)
        hs, arap = r.get("igl_harmonic_s", nan), r.get("igl_arap_s", nan)
        rows.append(
            f"| {r['mesh']} | {r['faces']:,} | {r['seconds']:.2f} | {r['wall_seconds']:.2f} | "
            f"{ps:.2f} | {ps / r['seconds']:.1f} | {pm:.2f} | {ps / pm:.1f} | {hs:.2f} | "
            f"{r['seconds'] / hs:.1f} | {arap:.2f} | {r['seconds'] / arap:.2f} | "
            f"{r['peak_mib']:.0f} | {r['beta']:.4f} | {r['angle_mean']:.3f} | "
            f"{r['area_sd']:.3f} | {r['folds']} | {r.get('igl_arap_area_sd', nan):.3f} | "
            f"{r.get('igl_arap_folds', '-')} |")
    rows += ["", targets(records, args.also)]
    scale = scale_targets(records)
    if scale:
        rows += ["", scale]
    text = "\n".join(rows) + "\n"
    (args.out / "speed.md").write_text(text)
    (args.out / "speed.json").write_text(json.dumps(records, indent=1))
    plot(records, args.out / "scaling.png")
    print(text)
    return 0


def _median_of(runs: list[dict], key: str) -> float | None:
    values = [r[key] for r in runs if r.get(key) is not None]
    return statistics.median(values) if values else None


def targets(records: list[dict], also: list[str]) -> str:
    """The speed targets (issue 33), each a ratio from this one run: the balanced map
    within 1.3x of PARDISO's own time on its trajectory (the floor: analysis,
    factorizations and solves, timed call by call in the same process) and >= 12x the
    paper's seconds where that floor allows it (``paper / PARDISO`` is the most the floor
    allows); balanced <= 4x libigl's harmonic map, the other maps <= 3x."""
    nan = float("nan")
    head = ("| mesh | PARDISO s (floor) | balanced / PARDISO (<= 1.3) | floor x paper | "
            "balanced x paper (>= 12) | balanced / harmonic (<= 4) |")
    for m in also:
        measure = "angle mean" if m == "conformal" else "area SD"
        head += f" {m} s | {m} / PARDISO | {m} / harmonic (<= 3) | {m} {measure} |"
    out = [head, "|---|" + "---:|" * (5 + 4 * len(also))]
    for r in records:
        hs = r.get("igl_harmonic_s", nan)
        ps = PAPER_SECONDS.get(r["mesh"], nan)
        floor = r.get("pardiso_s") or nan
        row = (f"| {r['mesh']} | {floor:.3f} | {r['seconds'] / floor:.2f} | {ps / floor:.1f} | "
               f"{ps / r['seconds']:.1f} | {r['seconds'] / hs:.1f} |")
        for m in also:
            s = r.get(f"{m}_seconds", nan)
            q = r.get(f"{m}_angle_mean" if m == "conformal" else f"{m}_area_sd", nan)
            mf = r.get(f"{m}_pardiso_s") or nan
            row += f" {s:.2f} | {s / mf:.2f} | {s / hs:.1f} | {q:.4f} |"
        out.append(row)
    return "\n".join(out)


#: issue 33's scale targets: (faces at least, wall seconds at most, peak GiB at most)
SCALE_TARGETS = ((1_690_000, 45.0, 3.0), (10_000_000, 200.0, 12.0))


def scale_targets(records: list[dict]) -> str:
    """The scale targets (issue 33) for the meshes of 1.69 M faces or more: the whole
    ``bemap param`` command's wall time and the peak memory of its process."""
    out = ["| mesh | faces | wall s | target s | peak GiB | target GiB | met |",
           "|---|---:|---:|---:|---:|---:|---|"]
    for r in records:
        fit = [t for t in SCALE_TARGETS if r["faces"] >= t[0] * 0.99]
        if not fit:
            continue
        _, secs, gib = fit[-1]
        peak = r["peak_mib"] / 1024
        met = "yes" if r["wall_seconds"] <= secs and peak <= gib else "no"
        out.append(f"| {r['mesh']} | {r['faces']:,} | {r['wall_seconds']:.1f} | {secs:.0f} | "
                   f"{peak:.2f} | {gib:.0f} | {met} |")
    return "\n".join(out) if len(out) > 2 else ""


def plot(records: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = sorted(records, key=lambda x: x["faces"])
    f = np.array([x["faces"] for x in r])
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].loglog(f, [x["seconds"] for x in r], "o-", label="bemap balanced (beta*)")
    if "igl_harmonic_s" in r[0]:
        ax[0].loglog(f, [x["igl_harmonic_s"] for x in r], "s--", label="libigl harmonic")
        ax[0].loglog(f, [x["igl_arap_s"] for x in r], "^--", label="libigl ARAP (10 it.)")
    ax[0].loglog(f, f / f[0] * r[0]["seconds"], "k:", lw=0.8, label="linear")
    ax[0].set_xlabel("faces")
    ax[0].set_ylabel("seconds")
    ax[0].legend(fontsize=8)
    ax[1].loglog(f, [x["peak_mib"] for x in r], "o-")
    ax[1].set_xlabel("faces")
    ax[1].set_ylabel("peak memory (MiB)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    raise SystemExit(main())

"""The measures of 'faces that look alive' (a benchmark): speech motion, the mouth, the glb,
the morph's lips, the time.

Prints, for the built-in talking head:
- per line, the inner-lip distance per frame: the longest run of equal frames inside a voiced
  syllable, the largest frame-to-frame step, and the widest lip gap on each b/p/m;
- per line spoken by espeak-ng: the frames sealed while the sound is above half its peak,
  the longest closure, the largest step;
- the 啊 / 木 pixel measure at both framings;
- the poem's glb size;
- the 20-character line's wall time (warm).

With ``../shared/meshes/faces_scans`` beside the checkout, it also prints, for chy_1 -> chy_6,
chy_7 and chy_8 (20,000 remesh vertices), the stretched faces in the worst frame against the
scans' own, the surface vertices inside the open mouth, and the first frame's gap along the lips.

    python bench/faces_alive.py [--no-scans]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

LINES = ["白日依山尽，黄河入海流。", "八百标兵奔北坡，炮兵并排北边跑。", "妈妈骂马，马慢。"]
POEM20 = "白日依山尽，黄河入海流。欲穷千里目，更上一层楼。"
SCANS = Path(__file__).resolve().parents[2] / "shared" / "meshes" / "faces_scans"


def lip_measures(line: str) -> tuple[int, float, float]:
    """(longest equal run inside a voiced syllable, largest step mm, widest b/p/m gap mm)."""
    from bemap.applications.broadcast.head import load_talking_head, talking_head_frames
    from bemap.applications.broadcast.text import make_timeline, text_to_units

    head = load_talking_head()
    tl = make_timeline(text_to_units(line))
    X = talking_head_frames(tl, 25, idle=False)
    gap = np.linalg.norm(X[:, head.landmarks[62]] - X[:, head.landmarks[66]], axis=1)
    t = np.arange(len(X)) / 25
    step = np.abs(np.diff(gap))
    voiced = np.zeros(len(t), dtype=bool)
    for a, b, _ in tl.cues:
        voiced |= (t >= a) & (t < b)
    equal = (step < 5e-5) & voiced[1:] & voiced[:-1]
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, equal.astype(int), 0])))[::2]
    closures = [gap[np.abs(t - k.time) <= 0.04].min() for k in tl.keyframes
                if k.symbol and k.symbol in "ㄅㄆㄇ"]
    return (int(runs.max() + 1) if runs.size else 1, 1000 * float(step.max()),
            1000 * max(closures) if closures else float("nan"))


def seal_measures(line: str) -> tuple[int, int, float] | None:
    """Spoken by espeak-ng (None without it): (frames with the lips sealed, inner lips under
    1.5 mm, while the sound is above half its peak; the longest sealed run in a syllable or
    its closure, frames; the largest step, mm)."""
    from bemap.applications.broadcast.audio import find_synthesizer, loudness
    from bemap.applications.broadcast.head import (
        animate_head,
        load_talking_head,
        talking_head_animation,
    )
    from bemap.applications.broadcast.pipeline import _speech
    from bemap.applications.broadcast.text import make_timeline, text_to_units

    if find_synthesizer() is None:
        return None
    head = load_talking_head()
    units = text_to_units(line)
    speech = _speech(units)           # the broadcast's own: clips, durations, releases
    tl = make_timeline(units, durations=speech.durations, releases=speech.releases)
    t = np.arange(int(np.ceil(tl.duration * 25))) / 25
    loud = loudness(speech.clips, speech.rate, tl, t)
    X = animate_head(head, talking_head_animation(tl, 25, head=head, idle=False, loudness=loud))
    gap = np.linalg.norm(X[:, head.landmarks[62]] - X[:, head.landmarks[66]], axis=1)
    sealed = gap < 0.0015
    inside = np.zeros(len(t), dtype=bool)   # in a syllable or its closure before it
    for a, b in [c[:2] for c in tl.cues] + [k.seal for k in tl.keyframes if k.seal]:
        inside |= (t >= a) & (t <= b)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, (sealed & inside).astype(int), 0])))[::2]
    return (int((sealed & (loud > 0.5)).sum()), int(runs.max(initial=0)),
            1000 * float(np.abs(np.diff(gap)).max()))


def open_close_pixels(framing: str, tmp: Path) -> float:
    """Share of pixels that change between the middle of 啊 and the closure of 木."""
    import imageio_ffmpeg

    from bemap.applications.broadcast import broadcast

    b = broadcast("啊木", tmp / f"a_{framing}.mp4", framing=framing, subtitles="none")
    reader = imageio_ffmpeg.read_frames(str(tmp / f"a_{framing}.mp4"))
    w, h = next(reader)["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3).astype(int) for f in reader]
    (a0, a1, _), _ = b.timeline.cues
    seal = next(k.seal for k in b.timeline.keyframes if k.seal is not None)
    a, m = (frames[round(t * b.fps)] for t in ((a0 + a1) / 2, (seal[0] + seal[1]) / 2))
    return float((np.abs(a - m).max(axis=-1) > 30).mean())


def scan_measures() -> list[str]:
    from matplotlib.path import Path as Polygon

    from bemap.applications.landmarks import inner_lips, read_landmark_list
    from bemap.applications.morph import build_morph, interpolate_frames
    from bemap.applications.register import read_landmarks
    from bemap.io import read_mesh

    def long_faces(V, F):
        L = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
        return int((L.max(axis=1) > 6 * np.median(L)).sum())

    lm_file = SCANS / "face_scan_landmarks.json"
    ref = read_mesh(SCANS / "chy_1.ply")
    rows = ["| morph | stretched faces, worst frame | the two scans' own | surface vertices in "
            "the open mouth (uncut) | first frame: gap along the lips, mm | registration s |",
            "|---|---:|---:|---:|---:|---:|"]
    for target in ("chy_6", "chy_7", "chy_8"):
        m = read_mesh(SCANS / f"{target}.ply")
        lm = read_landmarks(lm_file, m, ref, source_name=target, target_name="chy_1")
        t0 = time.perf_counter()
        morph = build_morph([ref, m], [lm], n_vertices=20000,
                            mouth=inner_lips(lm_file, ref, "chy_1", "ibug51"))
        seconds = time.perf_counter() - t0
        plain = build_morph([ref, m], [lm], n_vertices=20000)
        surface = morph.faces[morph.surface_faces]
        frames = interpolate_frames(morph, np.linspace(0, 1, 11))
        worst = max(long_faces(X, surface) for X in frames)
        own = long_faces(ref.vertices, ref.faces) + long_faces(m.vertices, m.faces)
        lips = m.vertices[read_landmark_list(lm_file, m, name=target)[43:51]]
        c = lips.mean(axis=0)
        opening = Polygon(0.95 * (lips[:, :2] - c[:2]))

        def inside(X, used, c=c, opening=opening):
            Y = X[used]
            near = np.abs(Y[:, 2] - c[2]) < 20
            return int(opening.contains_points(Y[near, :2] - c[:2]).sum())

        used = np.unique(surface)
        now = inside(morph.keyframes[-1], used)
        before = inside(plain.keyframes[-1], np.unique(plain.faces))
        # the first frame: how far each split vertex's copy (after the remesh's vertices,
        # before the backdrop's 2 split + 2) is from the nearest remesh vertex
        from scipy.spatial import cKDTree

        split = morph.info[0]["mouth_split_vertices"]
        K0 = morph.keyframes[0]
        n = len(K0) - split - (2 * split + 2)
        gap = float(cKDTree(K0[:n]).query(K0[n:n + split])[0].max())
        rows.append(f"| chy_1 -> {target} | {worst} | {own} | {now} ({before}) | {gap:.2f} | "
                    f"{seconds:.1f} |")
    return rows


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        print("| line | longest equal run (<= 3) | largest step, mm (<= 12) | widest b/p/m "
              "gap, mm (< 3) |\n|---|---:|---:|---:|")
        for line in LINES:
            run, step, closure = lip_measures(line)
            print(f"| {line} | {run} | {step:.1f} | {closure:.2f} |")
        print()
        print("spoken by espeak-ng:\n| line | frames sealed above half the peak (0) | longest "
              "closure, frames (<= 3) | largest step, mm |\n|---|---:|---:|---:|")
        for line in LINES:
            m = seal_measures(line)
            print(f"| {line} | " + ("no espeak-ng | | |" if m is None else
                                    f"{m[0]} | {m[1]} | {m[2]:.1f} |"))
        print()
        for framing, least in (("face", 0.05), ("head", 0.02)):
            print(f"啊 / 木 changed pixels, {framing} framing: "
                  f"{100 * open_close_pixels(framing, Path(tmp)):.1f} % (>= {100 * least:.0f} %)")
        from bemap.applications.broadcast import broadcast

        glb = Path(tmp) / "poem.glb"
        broadcast(LINES[0], Path(tmp) / "poem.mp4", glb=glb, subtitles="none")
        print(f"poem glb: {glb.stat().st_size / 1e6:.1f} MB (<= 10 MB)")
        broadcast(POEM20, Path(tmp) / "warm.mp4", subtitles="none")     # warm-up
        t0 = time.perf_counter()
        broadcast(POEM20, Path(tmp) / "p20.mp4", subtitles="none")
        print(f"20-character line, warm, in process: {time.perf_counter() - t0:.1f} s (<= 20 s)")
    if "--no-scans" not in sys.argv and SCANS.is_dir():
        print()
        print("\n".join(scan_measures()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

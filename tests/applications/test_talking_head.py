"""bemap's built-in talking head: the ICT FaceKit subset, its viseme table, lip sync."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from bemap.applications.broadcast.head import (
    VISEME_WEIGHTS,
    head_weights,
    load_talking_head,
    talking_head_frames,
)
from bemap.applications.broadcast.text import VISEMES, make_timeline, text_to_units


@pytest.fixture(scope="module")
def head():
    return load_talking_head()


def _lip_gap(head, X) -> float:
    """Distance between the inner lips' middle points (Multi-PIE 62 and 66, 0-based), m."""
    return float(np.linalg.norm(X[head.landmarks[62]] - X[head.landmarks[66]]))


def test_the_asset_has_every_part_and_the_shapes_the_table_uses(head):
    assert {"skin", "teeth", "gums", "mouth", "sclera", "iris", "pupil", "lashes"} <= \
        set(head.parts)
    covered = np.zeros(len(head.faces), dtype=bool)
    for idx in head.parts.values():
        covered[idx] = True
    assert covered.all()
    used = {s for w in VISEME_WEIGHTS.values() for s in w}
    assert used <= set(head.shape_names) and set(VISEMES.values()) <= set(VISEME_WEIGHTS)
    assert head.offsets.shape == (len(head.shape_names), len(head.vertices), 3)
    size = head.vertices.max(0) - head.vertices.min(0)
    assert 0.15 < size[1] < 0.5            # a head in metres, not centimetres


def test_mouth_shapes_do_what_the_phonetics_says(head):
    gap = {v: _lip_gap(head, head.pose(w)) for v, w in VISEME_WEIGHTS.items()}
    assert gap["open"] > 0.012                       # 啊: the jaw drops, over a centimetre
    assert gap["closed"] < 0.003                     # ㄅㄆㄇ: the lips meet
    assert gap["rounded"] < gap["mid"] < gap["open"]
    corners = head.landmarks[[48, 54]]               # the mouth corners
    width = {v: float(np.linalg.norm(np.subtract(*head.pose(w)[corners])))
             for v, w in VISEME_WEIGHTS.items()}
    assert width["rounded"] < width["neutral"] < width["spread"]   # ㄨ puckers, ㄧ spreads
    teeth = np.unique(head.faces[head.parts["teeth"]])
    jaw = head.pose(VISEME_WEIGHTS["open"])
    moved = np.linalg.norm(jaw[teeth] - head.vertices[teeth], axis=1)
    lower = moved > 0.001                  # the lower teeth go down with the jaw, the upper stay
    assert moved.max() > 0.01 and 0.3 < lower.mean() < 0.7
    assert head.vertices[teeth][lower, 1].mean() < head.vertices[teeth][~lower, 1].mean()


def test_weights_blend_the_table_and_blink(head):
    tl = make_timeline(text_to_units("啊木"))
    t = np.arange(int(np.ceil(tl.duration * 25))) / 25
    W = head_weights(tl, t, head.shape_names, idle=False)
    from bemap.applications.broadcast.motion import mouth_weights

    shapes, w = mouth_weights(tl, t)
    assert np.all(w >= 0) and np.allclose(w.sum(axis=1), 1.0)      # convex
    K = np.array([[VISEME_WEIGHTS[v].get(s, 0.0) for s in head.shape_names] for v in shapes])
    assert np.allclose(W, np.clip(w @ K, 0, 1))        # the table, blended by the trajectory
    rest = np.array([VISEME_WEIGHTS["neutral"].get(s, 0.0) for s in head.shape_names])
    assert np.allclose(W[0], rest) and np.allclose(W[-1], rest)   # at rest around the line
    t = np.linspace(0, 10, 1001)
    blink = head_weights(make_timeline(text_to_units("啊" * 30)), t, head.shape_names)[
        :, head.shape_names.index("eyeBlink_L")]
    assert 2 <= (np.diff((blink > 0.5).astype(int)) == 1).sum() <= 5   # every 1.8 s or more
    X = talking_head_frames(tl, 25)
    assert X.shape == (int(np.ceil(tl.duration * 25)), len(head.vertices), 3)


#: the largest change of the inner-lip distance from one frame to the next at 25 fps, m
#: (0.3 m/s: a fast bilabial release; the old keyframe holds jumped 15 mm)
MAX_LIP_STEP = 0.012


@pytest.mark.parametrize("line", ["白日依山尽，黄河入海流。", "八百标兵奔北坡，炮兵并排北边跑。",
                                  "妈妈骂马，马慢。"])
def test_the_mouth_moves_like_speech_not_from_pose_to_pose(head, line):
    """The issue's measures on the inner-lip distance per frame: no plateau of more than 3
    equal frames (0.05 mm) inside a voiced syllable, no jump over MAX_LIP_STEP, the lips
    within 3 mm on every b/p/m, and still at rest in the middle of every pause."""
    tl = make_timeline(text_to_units(line))
    X = talking_head_frames(tl, 25, idle=False)
    gap = np.linalg.norm(X[:, head.landmarks[62]] - X[:, head.landmarks[66]], axis=1)
    t = np.arange(len(X)) / 25
    step = np.abs(np.diff(gap))
    assert step.max() <= MAX_LIP_STEP, step.max()
    voiced = np.zeros(len(t), dtype=bool)
    for a, b, _ in tl.cues:
        voiced |= (t >= a) & (t < b)
    equal = (step < 5e-5) & voiced[1:] & voiced[:-1]
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, equal.astype(int), 0])))[::2]
    assert runs.size == 0 or runs.max() + 1 <= 3, runs
    for k in tl.keyframes:
        if k.symbol and k.symbol in "ㄅㄆㄇ":
            near = np.abs(t - k.time) <= 0.04
            assert gap[near].min() < 0.003, (k, gap[near].min())
    # the middle of each pause: the mouth at rest, not moving
    rest = head.pose(VISEME_WEIGHTS["neutral"])
    for a, b in zip([c[1] for c in tl.cues[:-1]], [c[0] for c in tl.cues[1:]], strict=True):
        if b - a > 0.2:
            mid = np.abs(t - (a + 0.45 * (b - a))) <= 0.02
            assert np.abs(X[mid] - rest).max() < 1e-6


def _frames_at(path, times, fps):
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]
    return [frames[round(t * fps)].astype(int) for t in times]


@pytest.mark.parametrize("framing, least", [("face", 0.05), ("head", 0.02)])
def test_the_mouth_visibly_opens_between_a_and_mu(tmp_path, framing, least):
    """The issue's measure at the default size and framing: the middle frame of 啊 against
    木's closure (the middle of its seal; its vowel is a rounded, part-open u)."""
    pytest.importorskip("pyvista", reason="pip install 'bemap[broadcast]'")
    pytest.importorskip("pypinyin", reason="pip install 'bemap[broadcast]'")
    from bemap.applications.broadcast import broadcast

    b = broadcast("啊木", tmp_path / "a.mp4", framing=framing, subtitles="none")
    (a0, a1, _), _ = b.timeline.cues
    seal = next(k.seal for k in b.timeline.keyframes if k.seal is not None)
    a, m = _frames_at(tmp_path / "a.mp4", [(a0 + a1) / 2, (seal[0] + seal[1]) / 2], b.fps)
    changed = (np.abs(a - m).max(axis=-1) > 30).mean()
    assert changed >= least, changed


def test_every_syllable_mouth_key_is_within_60_ms_of_its_sound(tmp_path):
    """Lip sync, measured on the delivered MP4: each syllable's sound (found by
    cross-correlating the synthesizer's own syllable in the decoded audio track) starts
    within 60 ms of that syllable's first mouth keyframe."""
    pytest.importorskip("pyvista", reason="pip install 'bemap[broadcast]'")
    pytest.importorskip("pypinyin", reason="pip install 'bemap[broadcast]'")
    import imageio_ffmpeg

    from bemap.applications.broadcast import broadcast
    from bemap.applications.broadcast.audio import find_synthesizer, speak_syllables

    synth = find_synthesizer()
    if synth is None:
        pytest.skip("no espeak-ng here (.ci/run installs it)")
    text = "你好世界，我们说话。"
    b = broadcast(text, tmp_path / "s.mp4", audio=True, size=(96, 96), subtitles="none")
    assert b.audio
    rate = 16000
    raw = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i",
                          str(tmp_path / "s.mp4"), "-vn", "-ac", "1", "-ar", str(rate), "-f",
                          "s16le", "-"], capture_output=True, check=True).stdout
    track = np.frombuffer(raw, dtype="<i2").astype(np.float64)
    chars = [c for c in text if c not in "，。"]
    clips, clip_rate = speak_syllables(chars, synthesizer=synth)
    keys = [k for k in b.timeline.keyframes if k.symbol]
    firsts = []
    for start, end, _ in b.timeline.cues:     # the syllable's first keyframe
        firsts.append(min(k.time for k in keys if start <= k.time < end))
    assert len(firsts) == len(clips) == len(chars)
    for (start, _, cue), clip, first in zip(b.timeline.cues, clips, firsts, strict=True):
        c = np.interp(np.arange(0, len(clip) / clip_rate, 1 / rate),
                      np.arange(len(clip)) / clip_rate, clip.astype(np.float64))
        lo = max(int((start - 0.25) * rate), 0)
        seg = track[lo:lo + int(0.5 * rate) + len(c)]
        # normalised cross-correlation of the whole syllable against the track
        corr = np.correlate(seg, c, mode="valid")
        energy = np.sqrt(np.convolve(seg ** 2, np.ones(len(c)), mode="valid")) + 1e-9
        onset = (lo + int(np.argmax(corr / energy))) / rate
        assert abs(first - onset) <= 0.060, (cue, first, onset)


def test_the_idle_life_is_natural_small_smooth_and_the_same_for_the_same_text(head):
    from bemap.applications.broadcast.head import talking_head_animation

    line = "白日依山尽，黄河入海流。欲穷千里目，更上一层楼。"
    tl = make_timeline(text_to_units(line))
    a = talking_head_animation(tl, 25, head=head)
    b = talking_head_animation(tl, 25, head=head)
    assert np.array_equal(a.weights, b.weights) and np.array_equal(a.pose, b.pose)
    other = talking_head_animation(make_timeline(text_to_units("床前明月光，疑是地上霜。")), 25,
                                   head=head)
    assert not np.array_equal(a.pose[:50], other.pose[:50])       # another text, another life
    names = head.model_names
    blink = a.weights[:, names.index("eyeBlink_L")]
    closes = np.flatnonzero(np.diff((blink > 0.5).astype(int)) == 1) / 25
    assert len(closes) >= 2 and np.diff(closes).min() >= 1.8      # natural, not a metronome
    assert np.ptp(np.diff(closes)) > 0.3 if len(closes) > 2 else True
    gaze = a.weights[:, [names.index("gazeYaw"), names.index("gazePitch")]]
    assert 0.01 < np.abs(gaze).max() <= 0.1                        # saccades of a few degrees
    assert np.degrees(np.abs(a.pose).max()) < 4.0 and np.degrees(np.ptp(a.pose[:, 0])) > 0.5
    assert np.degrees(np.abs(np.diff(a.pose, axis=0)).max()) < 1.0   # 25 deg/s: no pops
    brow = a.weights[:, names.index("browInnerUp_L")]
    assert brow.max() > 0.2 and brow[0] == 0.0                     # up with the phrases
    # --still: only the mouth moves
    s = talking_head_animation(tl, 25, head=head, idle=False)
    assert not s.pose.any()
    mouth_only = [i for i, n in enumerate(names) if n.startswith(("mouth", "jaw", "tongue"))]
    assert not np.delete(s.weights, mouth_only, axis=1).any()
    assert np.array_equal(s.weights[:, mouth_only], a.weights[:, mouth_only])


def test_the_gaze_turns_the_eyeballs_and_the_head_turns_rigidly(head):
    from bemap.applications.broadcast.head import HeadAnimation, animate_head

    k = len(head.model_names)
    w = np.zeros((2, k), dtype=np.float32)
    w[1, head.model_names.index("gazeYaw")] = 0.1
    X = animate_head(head, HeadAnimation(w, np.zeros((2, 3))))
    for eye in head.eyeballs:
        c = head.vertices[eye].mean(axis=0)
        r0 = np.linalg.norm(head.vertices[eye] - c, axis=1)
        r1 = np.linalg.norm(X[1][eye] - c, axis=1)
        assert np.abs(r1 - r0).max() < 0.006 * r0.max()            # a turn, to first order
        front = np.argmax(head.vertices[eye][:, 2])
        assert X[1][eye][front, 0] > head.vertices[eye][front, 0]   # towards +x
    moved = np.abs(X[1] - X[0]).max(axis=1) > 0
    assert np.isin(np.flatnonzero(moved), np.concatenate(head.eyeballs)).all()
    pose = np.array([[0.0, 0.0, 0.0], [0.03, -0.02, 0.01]])
    Y = animate_head(head, HeadAnimation(np.zeros((2, k), np.float32), pose))
    d0 = np.linalg.norm(Y[0][:, None] - Y[0][None, :100], axis=2)
    d1 = np.linalg.norm(Y[1][:, None] - Y[1][None, :100], axis=2)
    assert np.abs(d0 - d1).max() < 1e-5                             # rigid


def _teeth_pixels(head, X) -> int:
    """Teeth pixels in a flat-coloured render of X at the video's face framing."""
    pv = pytest.importorskip("pyvista", reason="pip install 'bemap[broadcast]'")
    from bemap.viz.render import load_pyvista
    from bemap.viz.video import video_framing

    pv = load_pyvista()
    p = pv.Plotter(off_screen=True, window_size=[640, 640])
    p.set_background("white")
    for name, idx in head.parts.items():
        if name == "lashes":
            continue
        Fi = head.faces[idx]
        vi = np.unique(Fi)
        cells = np.hstack([np.full((len(Fi), 1), 3), np.searchsorted(vi, Fi)]).ravel()
        p.add_mesh(pv.PolyData(np.asarray(X[vi], dtype=np.float64), cells), lighting=False,
                   color=(0.0, 1.0, 0.0) if name == "teeth" else (0.5, 0.5, 0.5))
    R, c, d = video_framing(X[None], head.faces, view=np.array([0.0, 0.0, 1.0]),
                            frame_vertices=head.frame_vertices("face"), zoom=1.4)
    p.camera_position = [tuple(c + d * R[2]), tuple(c), tuple(R[1])]
    img = np.asarray(p.screenshot(return_img=True)).astype(int)
    p.close()
    return int(((img[..., 1] > 200) & (img[..., 0] < 60) & (img[..., 2] < 60)).sum())


def test_no_teeth_show_while_the_lips_are_closed(head):
    """The issue's measure: teeth showed through the closed lips at rest (97 pixels of a
    640 x 640 face frame with the FaceKit's neutral mouth); at rest and on every b/p/m
    now none, while an open vowel shows them."""
    tl = make_timeline(text_to_units("妈妈，宝贝。"))
    X = talking_head_frames(tl, 25, idle=False)
    t = np.arange(len(X)) / 25
    closed = [0, len(X) - 1] + [round((k.seal[0] + k.seal[1]) / 2 * 25) for k in tl.keyframes
                                if k.seal is not None]        # the middle of each closure
    for j in closed:
        assert _teeth_pixels(head, X[j]) == 0, (j, t[j])
    assert _teeth_pixels(head, head.pose(VISEME_WEIGHTS["open"])) > 500


def test_the_mouth_has_an_inside_and_the_lips_their_colour(head):
    from bemap.applications.palette import MATERIALS

    for part in ("tongue", "throat", "gums", "mouth", "teeth"):
        assert head.parts[part].size > 100, part
    C = head.vertices[head.faces].mean(axis=1)
    assert C[head.parts["throat"], 2].max() < C[head.parts["mouth"], 2].min() + 0.06
    lum = {k: np.mean(m.color[:3]) for k, m in MATERIALS.items()}
    assert lum["throat"] < lum["mouth"] < lum["tongue"]            # darker towards the throat
    colors = head.skin_colors(MATERIALS)
    lips = head.landmarks[[62, 66]]                                  # the lips' middles
    assert np.allclose(colors[lips], MATERIALS["lips"].color[:3])
    cheek = head.landmarks[2]
    assert np.allclose(colors[cheek], MATERIALS["skin"].color[:3])
    w = head.lip_weight
    assert w.min() == 0 and w.max() == 1 and ((w > 0.05) & (w < 0.95)).sum() > 50   # a ramp


def test_the_jaw_follows_the_voice(head):
    """With the speech's loudness, the jaw opens with a syllable's sound: of two equal
    syllables (八八) the quietly spoken one opens the jaw less than its viseme would, the loud
    one fully, and silence keeps it at JAW_FLOOR of its viseme's opening."""
    from bemap.applications.broadcast.audio import loudness
    from bemap.applications.broadcast.head import JAW_FLOOR, talking_head_animation

    tl = make_timeline(text_to_units("八八"), durations=[0.4, 0.4])
    rate, fps = 16000, 25
    s = np.sin(np.arange(int(0.3 * rate)) / 5)
    clips = [(12000 * s).astype(np.int16), (2500 * s).astype(np.int16)]   # loud, quiet
    t = np.arange(int(np.ceil(tl.duration * fps))) / fps
    loud = loudness(clips, rate, tl, t)
    j = head.model_names.index("jawOpen")
    plain = talking_head_animation(tl, fps, head=head, idle=False).weights[:, j]
    voiced = talking_head_animation(tl, fps, head=head, idle=False, loudness=loud).weights[:, j]
    (a0, a1, _), (b0, b1, _) = tl.cues
    first, second = (t >= a0) & (t < a1), (t >= b0) & (t < b1)
    # at each syllable's widest opening: the loud one opens fully, the quiet one less
    k1 = np.flatnonzero(first)[np.argmax(plain[first])]
    k2 = np.flatnonzero(second)[np.argmax(plain[second])]
    assert voiced[k1] / plain[k1] > 0.9 and voiced[k2] / plain[k2] < 0.75, (
        voiced[k1] / plain[k1], voiced[k2] / plain[k2])
    assert np.all(voiced >= JAW_FLOOR * plain - 1e-6) and np.all(voiced <= plain + 1e-6)
    with pytest.raises(ValueError, match="one value per frame"):
        talking_head_animation(tl, fps, head=head, loudness=loud[:-1])


def test_the_tongue_tip_rises_to_the_ridge_on_alveolars(head):
    """ㄉㄊㄋㄌ: the tongue's tip (its frontmost vertices, midline) rises by over 8 mm and
    ends within 8 mm of the upper teeth and gums; the open vowel keeps it low."""
    tongue = np.unique(head.faces[head.parts["tongue"]])
    front = tongue[np.argsort(head.vertices[tongue, 2])[-20:]]
    upper = np.unique(head.faces[np.r_[head.parts["teeth"], head.parts["gums"]]])
    upper = upper[head.vertices[upper, 1] > head.vertices[front, 1].max()]   # above the tip
    tip = {v: head.pose(VISEME_WEIGHTS[v])[front].mean(axis=0)
           for v in ("neutral", "alveolar", "open")}
    assert tip["alveolar"][1] - tip["neutral"][1] > 0.008
    assert tip["open"][1] < tip["neutral"][1]
    X = head.pose(VISEME_WEIGHTS["alveolar"])
    assert np.linalg.norm(X[upper] - tip["alveolar"], axis=1).min() < 0.008


def test_the_eyes_have_soft_irises_and_whole_pupils(head):
    """eye_colors: the pupil is dark on the gaze's axis, through the FaceKit's pupil tunnel
    and at the sphere's back that shows through it; the iris between, darker at its rim;
    the sclera beyond; the iris's edge is blended over the vertices, not a step."""
    from bemap.applications.broadcast.head import IRIS_DEG
    from bemap.applications.palette import MATERIALS

    col = head.eye_colors(MATERIALS)
    pupil = np.asarray(MATERIALS["pupil"].color[:3])
    iris = np.asarray(MATERIALS["iris"].color[:3])
    sclera = np.asarray(MATERIALS["sclera"].color[:3])
    for eye in head.eyeballs:
        r = head.vertices[eye] - head.vertices[eye].mean(axis=0)
        radius = np.linalg.norm(r, axis=1)
        a = np.degrees(np.arccos(np.clip(r[:, 2] / radius, -1, 1)))
        axis = np.hypot(r[:, 0], r[:, 1]) < 0.05 * radius.mean()
        assert np.allclose(col[eye][axis], pupil, atol=0.02)              # front, tunnel, back
        assert np.allclose(col[eye][(a > 15) & (a < 22)], iris, atol=0.03)
        assert np.allclose(col[eye][(a > 40) & (r[:, 2] > 0)], sclera, atol=0.01)
        rim = col[eye][(a > IRIS_DEG - 3) & (a < IRIS_DEG - 1)]
        assert (rim.mean(axis=1) < iris.mean()).all() or len(rim) == 0    # the limbal ring
        edge = (a > IRIS_DEG - 1.2) & (a < IRIS_DEG + 1.2)
        if edge.any():   # blended: between the iris's colour and the sclera's
            lum = col[eye][edge].mean(axis=1)
            assert ((lum > 0.5 * iris.mean()) & (lum < sclera.mean())).all()


#: the inner-lip distance under which the lips read as sealed, m (the closed shape's own is
#: 0.9 mm: the landmarks sit a little inside the lips' contact)
SEALED = 0.0015


def _seal_measures(head, tl, clips, rate, fps=25):
    """(frames sealed while the sound is above half its peak, the longest sealed run inside
    the speech, each syllable's widest opening (m))."""
    from bemap.applications.broadcast.audio import loudness
    from bemap.applications.broadcast.head import animate_head, talking_head_animation

    t = np.arange(int(np.ceil(tl.duration * fps))) / fps
    loud = loudness(clips, rate, tl, t)
    X = animate_head(head, talking_head_animation(tl, fps, head=head, idle=False, loudness=loud))
    gap = np.linalg.norm(X[:, head.landmarks[62]] - X[:, head.landmarks[66]], axis=1)
    sealed = gap < SEALED
    inside = np.zeros(len(t), dtype=bool)   # in a syllable or its closure before it
    for a, b in [c[:2] for c in tl.cues] + [k.seal for k in tl.keyframes if k.seal]:
        inside |= (t >= a) & (t <= b)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, (sealed & inside).astype(int), 0])))[::2]
    peaks = [gap[(t >= a) & (t < b)].max() for a, b, _ in tl.cues]
    return int((sealed & (loud > 0.5)).sum()), int(runs.max(initial=0)), peaks


def test_a_bilabial_closure_is_silent_short_and_does_not_damp_its_vowel(head):
    """The issue's measure on synthetic speech (each syllable a burst, then a loud vowel):
    the lips were shut on loud frames and for 4-6 frames (the closure's dominance), and 百
    opened to 40 % of 八. Now each closure has silence of its own before its syllable, no
    frame is sealed while the sound is above half its peak, a closure is sealed for at most
    3 frames at 25 fps, and two equal syllables open equally."""
    from bemap.applications.broadcast.audio import sound_onsets, speech_signal

    rate = 16000
    n = int(0.2 * rate)
    vowel = np.sin(np.arange(n) / 4) * np.minimum(1.0, np.arange(n) / (0.03 * rate))
    burst = np.r_[np.full(int(0.03 * rate), 0.05), np.ones(n - int(0.03 * rate))]
    clip = (12000 * vowel * burst).astype(np.int16)
    units = text_to_units("八八八，八八。")
    clips = [clip] * 5
    onsets = sound_onsets(clips, rate)
    assert all(0.02 <= o <= 0.05 for o in onsets), onsets
    tl = make_timeline(units, durations=[n / rate] * 5, releases=onsets)
    seals = [k.seal for k in tl.keyframes if k.seal is not None]
    assert len(seals) == 5
    signal = speech_signal(clips, rate, tl)
    for a, b in seals:    # the lips are shut on silence
        assert np.abs(signal[round(a * rate):round(b * rate)]).max() < 0.06 * 12000, (a, b)
    loud_sealed, longest, peaks = _seal_measures(head, tl, clips, rate)
    assert loud_sealed == 0 and 1 <= longest <= 3, (loud_sealed, longest)
    assert min(peaks) > 0.8 * max(peaks), peaks


def test_the_broadcast_speaks_mandarin_not_english_digits():
    """espeak-ng 1.51's cmn voice turns 八 into the pinyin 'ba1' and reads that as English:
    'ba one' (every syllable twice as long, a second vowel the mouth never made). The voice
    bemap picks reads it as one Mandarin syllable."""
    from bemap.applications.broadcast.audio import find_synthesizer, mandarin_voice

    synth = find_synthesizer()
    if synth is None:
        pytest.skip("no espeak-ng here (.ci/run installs it)")
    voice = mandarin_voice(synth)
    phonemes = subprocess.run([synth, "-v", voice, "-q", "-x", "八百"], capture_output=True,
                              text=True, check=True, timeout=60).stdout
    assert "(en)" not in phonemes, (voice, phonemes)


def test_the_bilabial_line_spoken_by_espeak_is_sealed_only_in_its_silences(head):
    """The issue's line 八百标兵奔北坡，炮兵并排北边跑。 spoken by the synthesizer: 20 frames were
    sealed above half the audio peak; now none, closures of at most 3 frames."""
    pytest.importorskip("pypinyin", reason="pip install 'bemap[broadcast]'")
    from bemap.applications.broadcast.audio import find_synthesizer
    from bemap.applications.broadcast.pipeline import _speech

    if find_synthesizer() is None:
        pytest.skip("no espeak-ng here (.ci/run installs it)")
    units = text_to_units("八百标兵奔北坡，炮兵并排北边跑。")
    speech = _speech(units)           # the broadcast's own: clips, durations, releases
    tl = make_timeline(units, durations=speech.durations, releases=speech.releases)
    loud_sealed, longest, peaks = _seal_measures(head, tl, speech.clips, speech.rate)
    assert loud_sealed == 0 and 1 <= longest <= 3, (loud_sealed, longest)
    assert peaks[1] > 0.8 * peaks[0], peaks             # 百 opens as far as 八


def test_the_inside_of_the_mouth_darkens_with_depth(head):
    """The issue's flat salmon wall: the renderer has no shadows, so an open mouth showed the
    tongue's back lit like its tip. Each inside part keeps its own colour at the lips and
    falls to INTERIOR_DEPTH's floor deep in: the front teeth bright, the molars, the back of
    the tongue and the throat dark."""
    from bemap.applications.broadcast.head import INTERIOR, INTERIOR_DEPTH
    from bemap.applications.palette import MATERIALS

    C = head.interior_colors(MATERIALS)
    depth = head.vertices[head.landmarks[[62, 66]], 2].mean() - head.vertices[:, 2]
    near, far, floor = INTERIOR_DEPTH
    owner = {}
    for part in INTERIOR:        # a vertex two parts share takes the later one's colour
        owner.update(dict.fromkeys(np.unique(head.faces[head.parts[part]]).tolist(), part))
    for part in INTERIOR:
        vi = np.array([v for v, p in owner.items() if p == part])
        base = np.asarray(MATERIALS[part].color[:3])
        ratio = C[vi].sum(axis=1) / base.sum()
        assert np.all(ratio <= 1 + 1e-12) and np.all(ratio >= floor - 1e-12), part
        shallow, deep = vi[depth[vi] < near], vi[depth[vi] > far]
        assert np.allclose(C[shallow], base), part
        assert np.allclose(C[deep], floor * base), part
    teeth = np.unique(head.faces[head.parts["teeth"]])
    front, back = teeth[depth[teeth] < 0.01], teeth[depth[teeth] > 0.04]
    assert front.size > 50 and back.size > 50
    assert C[back].mean() < 0.3 * C[front].mean()


def test_a_closure_after_a_rest_goes_rest_to_closed_to_its_vowel():
    """The issue's scanned-face b of 白: at the line's start the mouth left the rest for the
    vowel before the closure (a slit of the backdrop before 白's b). Now until the release
    the mouth is rest and closure alone, and it is at rest until the closure begins."""
    from bemap.applications.broadcast.motion import mouth_weights

    for durations in (None, [0.2, 0.25]):
        tl = make_timeline(text_to_units("白，八"), durations=durations)
        seals = [k.seal for k in tl.keyframes if k.seal is not None]
        assert len(seals) == 2
        t = np.linspace(0, tl.duration, 2001)
        shapes, W = mouth_weights(tl, t)
        others = [i for i, s in enumerate(shapes) if s not in ("neutral", "closed")]
        for a, b in seals:
            before = (t < b) & (t > a - 0.15)          # the rest before it, then the seal
            assert W[np.ix_(before, others)].max() < 1e-12, (a, b)
            resting = (t > a - 0.15) & (t < a - 0.07)
            assert W[resting, shapes.index("closed")].max(initial=0.0) < 1e-12

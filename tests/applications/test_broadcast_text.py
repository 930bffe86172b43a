"""Text -> Zhuyin -> timeline, the first stage of the virtual broadcast."""

from __future__ import annotations

import pytest

pytest.importorskip("pypinyin")

from bemap.applications.broadcast import (
    SYMBOLS,
    VISEMES,
    Pause,
    Syllable,
    TextError,
    make_timeline,
    text_to_units,
    write_srt,
)


def _zhuyin(text, **kw):
    return [u.zhuyin for u in text_to_units(text, **kw) if isinstance(u, Syllable)]


def test_the_37_symbols_each_have_a_mouth_shape():
    assert len(SYMBOLS) == 37 and len(set(SYMBOLS)) == 37
    assert set(VISEMES) == set(SYMBOLS)
    assert {"closed", "labiodental", "rounded", "spread", "open"} <= set(VISEMES.values())


def test_classical_line_and_punctuation():
    units = text_to_units("床前明月光，疑是地上霜。")
    assert [u.char for u in units if isinstance(u, Syllable)] == list("床前明月光疑是地上霜")
    pauses = [u for u in units if isinstance(u, Pause)]
    assert [(p.char, p.long) for p in pauses] == [("，", False), ("。", True)]
    first = units[0]
    assert first.zhuyin == "ㄔㄨㄤˊ" and first.symbols == ("ㄔ", "ㄨ", "ㄤ") and first.tone == 2
    assert units[4].tone == 1  # 光: first tone, unmarked


@pytest.mark.parametrize("text, expected", [
    ("银行行长", ["ㄧㄣˊ", "ㄏㄤˊ", "ㄏㄤˊ", "ㄓㄤˇ"]),   # 行: háng in both words
    ("重庆很重要", ["ㄔㄨㄥˊ", "ㄑㄧㄥˋ", "ㄏㄣˇ", "ㄓㄨㄥˋ", "ㄧㄠˋ"]),  # 重: chóng / zhòng
    ("音乐很快乐", ["ㄧㄣ", "ㄩㄝˋ", "ㄏㄣˇ", "ㄎㄨㄞˋ", "ㄌㄜˋ"]),  # 乐: yuè / lè
])
def test_polyphonic_characters_are_read_in_context(text, expected):
    assert _zhuyin(text) == expected


def test_digits_are_read_and_latin_refused_or_skipped():
    assert _zhuyin("3年") == ["ㄙㄢ", "ㄋㄧㄢˊ"]
    with pytest.raises(TextError, match="cannot read 'a'"):
        text_to_units("我爱apple")
    assert _zhuyin("我爱apple", latin="skip") == ["ㄨㄛˇ", "ㄞˋ"]


@pytest.mark.parametrize("text, match", [("", "empty"), ("   ", "empty"),
                                         ("。，！", "no Chinese"), ("123", None)])
def test_bad_text(text, match):
    if match is None:  # digits alone are read as numerals
        assert _zhuyin(text) == ["ㄧ", "ㄦˋ", "ㄙㄢ"]
        return
    with pytest.raises(TextError, match=match):
        text_to_units(text)


def test_timeline_keyframes_and_durations():
    units = text_to_units("你好，世界。")
    tl = make_timeline(units, syllable_seconds=0.3, pause_seconds=0.25, long_pause_seconds=0.5)
    times = [k.time for k in tl.keyframes]
    assert times == sorted(times) and times[0] == 0.0 and tl.duration > times[-1]
    assert tl.keyframes[0].viseme == "neutral" and tl.keyframes[-1].viseme == "neutral"
    syllables = [u for u in units if isinstance(u, Syllable)]
    n_symbols = sum(len(u.symbols) for u in syllables)
    # one key per symbol, plus the last symbol held to 3/4 of its syllable
    assert sum(k.viseme != "neutral" for k in tl.keyframes) == n_symbols + len(syllables)
    for (start, end, _), u in zip(tl.cues, syllables, strict=True):
        inside = [k for k in tl.keyframes if start <= k.time < end and k.symbol]
        assert inside[0].time - start == pytest.approx(0.03)   # at the sound's onset
        assert [k.symbol for k in inside] == [*u.symbols, u.symbols[-1]]
    spans = [b - a for a, b, _ in tl.cues]
    assert spans[0] == pytest.approx(0.3) and spans[1] == pytest.approx(0.42)  # before a pause
    # during a pause the mouth stays neutral: every keyframe between the cues of 好 and 世 is
    gap = [k for k in tl.keyframes if tl.cues[1][1] <= k.time < tl.cues[2][0]]
    assert gap and all(k.viseme == "neutral" for k in gap)


def test_timeline_takes_the_synthesizer_durations():
    units = text_to_units("你好，世界")
    tl = make_timeline(units, durations=[0.2, 0.35, 0.25, 0.3])
    assert [round(b - a, 6) for a, b, _ in tl.cues] == [0.2, 0.35, 0.25, 0.3]
    with pytest.raises(ValueError, match="expected 4 positive syllable durations"):
        make_timeline(units, durations=[0.2, 0.3])


def test_srt(tmp_path):
    tl = make_timeline(text_to_units("好"))
    write_srt(tmp_path / "s.srt", tl)
    text = (tmp_path / "s.srt").read_text(encoding="utf-8")
    assert text.startswith("1\n00:00:00,100 --> 00:00:00,520\n好 ㄏㄠˇ\n")

"""Bad input everywhere: random bytes, mutations, lying headers and bad arrays.

Every case must end in a named bemap error (or a valid mesh), within a few
seconds and without a large allocation: never another exception, a hang or a
crash. ``pytest tests/io/test_fuzz.py --hypothesis-show-statistics`` shows how
many cases ran (150 per property by default, ``BEMAP_FUZZ_EXAMPLES`` to change).
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import tempfile
from pathlib import Path

import meshio
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bemap.errors import BemapError, InvalidMeshArrayError, MeshIOError
from bemap.io import read_mesh, write_mesh
from bemap.mesh import TriMesh, require_disk
from bemap.shapes import planar_disk

SUFFIXES = (".ply", ".obj", ".off", ".stl")
#: examples per property; ``BEMAP_FUZZ_EXAMPLES=5000`` for a longer campaign
EXAMPLES = int(os.environ.get("BEMAP_FUZZ_EXAMPLES", "150"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
WORK = Path(tempfile.mkdtemp(prefix="bemap-fuzz-"))


@contextlib.contextmanager
def time_limit(seconds: int):
    """Fail instead of hanging."""
    def alarm(*_):
        raise TimeoutError(f"hung for more than {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def outcome(data: bytes, suffix: str) -> TriMesh | BemapError:
    """read_mesh on `data`: the mesh or the bemap error; anything else fails the test."""
    p = WORK / f"case{suffix}"
    p.write_bytes(data)
    with time_limit(10):
        try:
            return read_mesh(p)
        except BemapError as exc:
            assert str(exc) and "\n" not in str(exc).strip()
            return exc


def _valid_files() -> dict[str, bytes]:
    m = planar_disk(3)
    files = {}
    for suffix in SUFFIXES:
        write_mesh(WORK / f"valid{suffix}", m)
        files[suffix] = (WORK / f"valid{suffix}").read_bytes()
    cells = [("triangle", m.faces.astype(np.int32))]
    meshio.write(WORK / "ascii.ply", meshio.Mesh(m.vertices, cells), binary=False)
    meshio.write(WORK / "ascii.stl", meshio.Mesh(m.vertices, cells), binary=False)
    files["ascii.ply"] = (WORK / "ascii.ply").read_bytes()
    files["ascii.stl"] = (WORK / "ascii.stl").read_bytes()
    return files


VALID = _valid_files()
KINDS = sorted(VALID)


def _suffix(kind: str) -> str:
    return "." + kind.rsplit(".", 1)[-1]


@FUZZ
@given(st.binary(max_size=4096), st.sampled_from(SUFFIXES))
def test_random_bytes_end_in_a_named_error(data, suffix):
    outcome(data, suffix)


@FUZZ
@given(st.sampled_from(KINDS), st.data())
def test_truncated_files_end_in_a_named_error(kind, data):
    raw = VALID[kind]
    cut = data.draw(st.integers(0, len(raw) - 1))
    assert isinstance(outcome(raw[:cut], _suffix(kind)), BemapError | TriMesh)


@FUZZ
@given(st.sampled_from(KINDS), st.data())
def test_flipped_inserted_and_deleted_bytes_end_in_a_named_error(kind, data):
    raw = bytearray(VALID[kind])
    for _ in range(data.draw(st.integers(1, 8))):
        op = data.draw(st.sampled_from(["flip", "insert", "delete"]))
        i = data.draw(st.integers(0, len(raw) - 1))
        if op == "flip":
            raw[i] = data.draw(st.integers(0, 255))
        elif op == "insert":
            raw[i:i] = data.draw(st.binary(min_size=1, max_size=64))
        elif len(raw) > 1:
            del raw[i]
    outcome(bytes(raw), _suffix(kind))


def _allocated_mib(fn):
    """Run `fn`; return its result and the peak of memory it allocated (tracemalloc, which
    numpy reports its arrays to). ``ru_maxrss`` could not tell: it is the process's peak so
    far, which an earlier test may already have raised."""
    import tracemalloc

    tracemalloc.start()
    try:
        result = fn()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return result, peak / 2**20


@FUZZ
@given(st.sampled_from(["ply", "ascii.ply", "off", "stl"]),
       st.integers(10 ** 5, 10 ** 15), st.sampled_from(["vertex", "face"]))
def test_headers_that_lie_are_refused_before_any_allocation(kind, count, element):
    raw = VALID[kind if kind != "ply" and kind != "off" and kind != "stl" else f".{kind}"]
    if "ply" in kind:
        raw = re.sub(rb"element " + element.encode() + rb" \d+",
                     b"element " + element.encode() + b" " + str(count).encode(), raw, count=1)
    elif kind == "off":
        lines = raw.split(b"\n")
        at = next(i for i, ln in enumerate(lines) if re.match(rb"^\d+ \d+ \d+", ln))
        nv, nf, ne = lines[at].split()
        lines[at] = b" ".join([str(count).encode(), nf, ne] if element == "vertex"
                              else [nv, str(count).encode(), ne])
        raw = b"\n".join(lines)
    else:
        raw = raw[:80] + (count % 2 ** 32).to_bytes(4, "little") + raw[84:]
    result, peak = _allocated_mib(lambda: outcome(raw, _suffix(kind)))
    assert isinstance(result, MeshIOError) or (kind == "stl" and isinstance(result, TriMesh))
    assert peak < 100                                       # no allocation for the lie


def _ascii_mesh(values: list[str]) -> dict[str, bytes]:
    m = planar_disk(2)
    V = np.array(m.vertices, dtype=object)
    V.flat[: len(values)] = values
    obj = "\n".join(f"v {x} {y} {z}" for x, y, z in V) + "\n" + "\n".join(
        f"f {a + 1} {b + 1} {c + 1}" for a, b, c in m.faces)
    off = f"OFF\n{m.n_vertices} {m.n_faces} 0\n" + "\n".join(
        f"{x} {y} {z}" for x, y, z in V) + "\n" + "\n".join(f"3 {a} {b} {c}" for a, b, c in m.faces)
    return {".obj": obj.encode(), ".off": off.encode()}


@FUZZ
@given(st.lists(st.sampled_from(["nan", "inf", "-inf", "NaN", "1e400", "-1e999"]),
                min_size=1, max_size=6), st.sampled_from([".obj", ".off"]))
def test_non_finite_coordinates_are_named(values, suffix):
    result = outcome(_ascii_mesh(values)[suffix], suffix)
    assert isinstance(result, InvalidMeshArrayError | MeshIOError)
    assert re.search(r"NaN|inf|finite", str(result), re.I)


@FUZZ
@given(st.lists(st.integers(-10 ** 9, 10 ** 9), min_size=3, max_size=3))
def test_face_indices_out_of_range_are_named(idx):
    m = planar_disk(2)
    text = "\n".join(f"v {x} {y} {z}" for x, y, z in m.vertices)
    text += f"\nf {' '.join(map(str, idx))}\n"
    result = outcome(text.encode(), ".obj")
    n = m.n_vertices
    inside = all(1 <= i <= n or -n <= i <= -1 for i in idx)
    assert isinstance(result, TriMesh if inside and len(set(
        (i - 1) if i > 0 else n + i for i in idx)) == 3 else BemapError)


@FUZZ
@given(st.integers(0, 12), st.integers(0, 16), st.integers(0, 2 ** 32 - 1),
       st.sampled_from(["plain", "nan", "repeat"]))
def test_validators_name_every_bad_array(n, m, seed, flavour):
    """The error names the offending elements, and every element it names is bad:
    non-finite vertices, faces out of range or with a repeated vertex."""
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(n, 3))
    F = rng.integers(-2, n + 2, size=(m, 3))
    if flavour == "nan" and n:
        V[rng.integers(n)] = np.nan
    if flavour == "repeat" and m > 1:
        F[1] = F[0]
    nonfinite = set(np.flatnonzero(~np.isfinite(V).all(axis=1)).tolist())
    out_of_range = set(np.flatnonzero(((F < 0) | (F >= n)).any(axis=1)).tolist())
    collapsed = set(np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2])
                                   | (F[:, 2] == F[:, 0])).tolist()) if m else set()
    with time_limit(10):
        try:
            mesh = TriMesh(V, F)
        except InvalidMeshArrayError as exc:
            named_v = set(np.asarray(exc.vertices).tolist())
            named_f = set(np.asarray(exc.faces).tolist())
            if n == 0 or m == 0:
                assert "shape" in str(exc)
                return
            assert named_v or named_f, str(exc)
            if named_v:
                assert named_v == nonfinite       # every non-finite vertex, nothing else
            else:
                assert not nonfinite
                assert named_f == (out_of_range if out_of_range else collapsed)
            return
        assert n and m and not (nonfinite or out_of_range or collapsed)
        try:
            require_disk(mesh)
        except BemapError as exc:
            assert str(exc) and "\n" not in str(exc)  # a named, one-line reason


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_an_empty_file_is_named(suffix):
    assert isinstance(outcome(b"", suffix), MeshIOError)


def test_a_single_triangle_reads_but_is_no_disk_to_map():
    m = TriMesh(np.eye(3), [[0, 1, 2]])
    for suffix in SUFFIXES:
        write_mesh(WORK / f"one{suffix}", m)
        assert read_mesh(WORK / f"one{suffix}").n_faces == 1
    with pytest.raises(BemapError, match="interior"):
        from bemap import balanced_disk_map

        balanced_disk_map(m)


def test_duplicate_faces_are_named():
    m = planar_disk(3)
    with pytest.raises(BemapError, match="duplicate"):
        require_disk(TriMesh(m.vertices, np.vstack([m.faces, m.faces[:1]])))

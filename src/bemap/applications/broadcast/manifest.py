"""Face sets from a manifest, and the on-disk cache of their registration.

A manifest (``faces.json`` in the face directory, or any JSON file) maps groups of
the 37 phonetic symbols, or viseme class names, to mesh files, plus the neutral
face; landmarks come from per-mesh landmark sets keyed by file stem::

    {"neutral": "chy_1.ply",
     "landmarks": "face_scan_landmarks.json",
     "shapes": {"closed": "chy_2.ply", "ㄈ": "chy_3.ply", "open": "chy_4.ply", ...}}

A shape's value may also be ``{"mesh": "...", "landmarks": "..."}``. Paths are
relative to the manifest's folder (absolute paths are accepted). Every symbol must
be covered, by its own key or its viseme class; a mesh may serve several keys.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import warnings
from collections.abc import Iterator, MutableMapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.applications.broadcast.text import NEUTRAL, SYMBOLS, VISEMES
from bemap.applications.morph import build_morph
from bemap.applications.register import read_landmarks
from bemap.errors import BemapError, MeshIOError
from bemap.io import atomic_path, read_json, read_mesh

__all__ = ["FaceManifest", "FaceSetSurfaces", "cache_dir", "load_manifest", "manifest_surfaces"]


@dataclass(frozen=True)
class FaceManifest:
    """A resolved manifest: the mesh and landmark file of the neutral face and each shape."""

    neutral: tuple[Path, Path]
    shapes: dict[str, tuple[Path, Path]]     # key -> (mesh, landmarks)
    symbol_shape: dict[str, str]             # each of the 37 symbols -> its shape key


def _resolve(base: Path, value: object, default_lm: Path | None, what: str) -> tuple[Path, Path]:
    if isinstance(value, str):
        mesh, lm = value, None
    elif isinstance(value, dict) and isinstance(value.get("mesh"), str):
        mesh, lm = value["mesh"], value.get("landmarks")
    else:
        raise MeshIOError(f"manifest entry {what!r} must be a mesh path or "
                          "{\"mesh\": ..., \"landmarks\": ...}")
    if "\0" in mesh or (isinstance(lm, str) and "\0" in lm):
        raise MeshIOError(f"manifest entry {what!r} holds a NUL character in a path")
    mp = (base / mesh).resolve()
    lp = (base / lm).resolve() if isinstance(lm, str) else default_lm
    if lp is None:
        raise MeshIOError(f"manifest entry {what!r} names no landmarks file and the manifest "
                          "has no default \"landmarks\"")
    return mp, lp


def load_manifest(path: str | os.PathLike[str]) -> FaceManifest:
    """Read and check a face-set manifest (a JSON file, or a folder holding ``faces.json``).

    Raises
    ------
    MeshIOError
        Missing or malformed manifest, files it names that do not exist, or symbols
        that no shape covers (all of them listed in one message).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "faces.json"
    data = read_json(p, "face manifest")
    if not isinstance(data, dict) or "neutral" not in data or not isinstance(
            data.get("shapes"), dict):
        raise MeshIOError(f"the face manifest {p.name} needs \"neutral\" and a \"shapes\" object")
    base = p.parent
    lm_default = data.get("landmarks")
    if isinstance(lm_default, str) and "\0" in lm_default:
        raise MeshIOError(f"the face manifest {p.name} holds a NUL character in a path")
    default_lm = (base / lm_default).resolve() if isinstance(lm_default, str) else None
    neutral = _resolve(base, data["neutral"], default_lm, "neutral")
    shapes = {str(k): _resolve(base, v, default_lm, str(k)) for k, v in data["shapes"].items()}
    missing_files = sorted({str(f) for m, lm in [neutral, *shapes.values()] for f in (m, lm)
                            if not f.is_file()})
    if missing_files:
        raise MeshIOError(f"the face manifest {p.name} names {len(missing_files)} missing files: "
                          f"{', '.join(missing_files[:6])}")
    symbol_shape: dict[str, str] = {}
    for key in shapes:  # viseme class names first, then explicit symbol groups win
        for s, v in VISEMES.items():
            if v == key:
                symbol_shape[s] = key
    for key in shapes:
        for s in key:
            if s in VISEMES:
                symbol_shape[s] = key
    missing = [s for s in SYMBOLS if s not in symbol_shape]
    if missing:
        raise MeshIOError(f"the face manifest {p.name} covers no mouth shape for {len(missing)} "
                          f"symbols: {' '.join(missing)}; add shapes for them (a symbol group "
                          "or a viseme class name)")
    return FaceManifest(neutral, shapes, symbol_shape)


def cache_dir() -> Path:
    """``$BEMAP_CACHE``, else ``$XDG_CACHE_HOME/bemap``, else ``~/.cache/bemap``."""
    env = os.environ.get("BEMAP_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "bemap"


def _sealed_keys(manifest: FaceManifest) -> set[str]:
    """The shapes of the bilabials ㄅㄆㄇ: their lips meet (`build_morph`'s `sealed`)."""
    return {manifest.symbol_shape[s] for s in "ㄅㄆㄇ"} - {NEUTRAL}


def _key(manifest: FaceManifest, n_vertices: int | None, mouth: bool) -> str:
    from bemap._version import __version__

    h = hashlib.sha256(f"bemap {__version__} n={n_vertices} mouth={mouth} "
                       f"sealed={sorted(_sealed_keys(manifest))}".encode())
    for name, (mesh, lm) in [(NEUTRAL, manifest.neutral), *sorted(manifest.shapes.items())]:
        h.update(name.encode())
        for f in (mesh, lm):
            h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()[:32]


class FaceSetSurfaces(NamedTuple):
    """A face set registered onto one connectivity (`manifest_surfaces`).

    Attributes
    ----------
    faces : (m, 3) int array
    surfaces : dict of str to (n, 3) float arrays
        Vertex positions per shape key, and ``neutral``.
    hit : bool
        Whether the cache served them.
    opening : (j,) int array
        The faces of the mouth's backdrop (`bemap.applications.morph.build_morph`'s
        `mouth`), empty when the lips were not split.
    """

    faces: IndexArray
    surfaces: dict[str, FloatArray]
    hit: bool
    opening: IndexArray


def manifest_surfaces(manifest: FaceManifest, *, n_vertices: int | None = None,
                      mouth: bool = True, progress=None) -> FaceSetSurfaces:
    """Every shape registered onto the neutral face's remesh, cached on disk by file content.

    With `mouth`, when the neutral face's landmark list is an ordered list of exactly 51
    or 68 points (the ibug layouts), its lips are split along their contact line and the
    open shapes get a real opening (`build_morph`'s `mouth`).
    """
    from bemap.applications.landmarks import (
        MOUTH_LAYOUTS,
        MOUTH_LIST_SIZES,
        list_layout,
        read_landmark_list,
    )

    key = _key(manifest, n_vertices, mouth)
    path = cache_dir() / f"faces-{key}.npz"
    if path.exists():
        try:
            faces, shapes, opening = _load_cache(path)
            return FaceSetSurfaces(faces, shapes, True, opening)
        except _CacheInvalidError as exc:
            warnings.warn(f"the face-set cache {path} did not verify ({exc}); it is rebuilt",
                          RuntimeWarning, stacklevel=2)
    neutral_mesh = read_mesh(manifest.neutral[0])
    names = [NEUTRAL, *manifest.shapes]
    meshes, lms = [neutral_mesh], []
    for name in names[1:]:
        mp, lp = manifest.shapes[name]
        mesh = read_mesh(mp)
        meshes.append(mesh)
        lms.append(read_landmarks(lp, mesh, neutral_mesh, source_name=mp.stem,
                                  target_name=manifest.neutral[0].stem))
    lips = None
    if mouth:
        stem = manifest.neutral[0].stem
        try:   # the list is read once: its layout, its check and its inner lips
            order = read_landmark_list(manifest.neutral[1], neutral_mesh, name=stem)
        except (BemapError, ValueError):   # no ordered list: the lips stay closed
            order = np.zeros(0, dtype=np.int64)
        layout, failures = list_layout(order, neutral_mesh)
        if failures:
            warnings.warn(f"{stem}'s landmark list has the {MOUTH_LIST_SIZES[str(layout)]} "
                          f"points of the {layout} layout but does not read as a face in its "
                          f"order ({failures[0]}): the lips are not split; put the list in the "
                          f"{layout} order to open the mouth", UserWarning, stacklevel=2)
            layout = None
        if layout is not None:
            lips = np.asarray(order, dtype=np.int64)[MOUTH_LAYOUTS[layout]]
            if progress is not None:
                progress(f"mouth: {stem}'s landmark list has the {MOUTH_LIST_SIZES[layout]} "
                         f"points of the {layout} layout: the lips are split")
    steps = _StepStore(path.with_suffix(".steps"))
    if steps.kept and progress is not None:
        progress(f"the face-set cache keeps {len(steps.kept)} finished steps of an earlier "
                 f"run: {', '.join(sorted(steps.kept))}")
    sealed = [i for i, name in enumerate(names) if i and name in _sealed_keys(manifest)]
    morph = build_morph(meshes, lms, n_vertices=n_vertices, mouth=lips, progress=progress,
                        steps=steps, sealed=sealed)
    arrays = {f"shape_{i}": np.asarray(morph.keyframes[i], dtype=np.float64)
              for i in range(len(names))}
    faces = np.asarray(morph.faces, dtype=np.int64)
    opening = np.asarray(morph.opening, dtype=np.int64)
    name_arr = np.array(names)
    if _store_cache(path, faces, name_arr, arrays, opening):
        steps.clear()                 # the whole set is cached: its steps are not needed
    return FaceSetSurfaces(morph.faces, dict(zip(names, morph.keyframes, strict=True)), False,
                           opening)


class _StepStore(MutableMapping[str, dict[str, np.ndarray]]):
    """`build_morph`'s finished steps, one verified file each in a folder beside the face-set
    cache (same key: same files, remesh size and mouth), so a cold run that is stopped
    keeps its registrations. A step file that does not verify is left out (rebuilt); a
    folder that cannot be written keeps the steps in memory, with one warning."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.kept: dict[str, dict[str, np.ndarray]] = {}
        self._writable = True
        if folder.is_dir():
            for f in sorted(folder.glob("*.npz")):
                try:
                    data = _load_step(f)
                except _CacheInvalidError:
                    continue
                self.kept[f.stem] = data

    def __getitem__(self, name: str) -> dict[str, np.ndarray]:
        return self.kept[name]

    def __setitem__(self, name: str, arrays: dict[str, np.ndarray]) -> None:
        self.kept[name] = arrays
        if not self._writable:
            return
        digest = _step_digest(name, arrays)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            with atomic_path(self.folder / f"{name}.npz") as tmp, open(tmp, "wb") as fh:
                np.savez(fh, format=np.array(CACHE_FORMAT), digest=np.array(digest),
                         **arrays)  # type: ignore[arg-type]
        except (OSError, MeshIOError) as exc:
            self._writable = False
            first = " ".join(str(exc).split())[:160]
            warnings.warn(f"the face-set steps could not be written to {self.folder} "
                          f"({first}): a run that is stopped keeps nothing", RuntimeWarning,
                          stacklevel=2)

    def __delitem__(self, name: str) -> None:
        del self.kept[name]
        (self.folder / f"{name}.npz").unlink(missing_ok=True)

    def __iter__(self) -> Iterator[str]:
        return iter(self.kept)

    def __len__(self) -> int:
        return len(self.kept)

    def clear(self) -> None:
        """Forget every step and remove the folder (what is left of it, quietly)."""
        self.kept.clear()
        shutil.rmtree(self.folder, ignore_errors=True)


def _step_digest(name: str, arrays: dict[str, np.ndarray]) -> str:
    """A step file's checksum: `_cache_digest` over its name and arrays."""
    return _cache_digest(np.zeros((0, 3), np.int64), np.array([name]), arrays)


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """Every member of a cache or step file, read with bounded memory
    (`_check_unpacked_sizes`), or `_CacheInvalidError`: a truncated zip, garbage or a folder
    all mean "rebuild"."""
    try:
        # our own file object: np.load leaks the one it opens when a truncated zip fails
        with open(path, "rb") as fh:
            _check_unpacked_sizes(fh, path.stat().st_size)
            with np.load(fh, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
    except _CacheInvalidError:
        raise
    except Exception as exc:
        raise _CacheInvalidError(f"unreadable: {type(exc).__name__}") from None


def _load_step(path: Path) -> dict[str, np.ndarray]:
    """A verified step file's arrays, or `_CacheInvalidError`."""
    data = _read_npz(path)
    try:
        fmt, digest = int(data.pop("format")), str(data.pop("digest"))
    except (KeyError, TypeError, ValueError):
        raise _CacheInvalidError("not a bemap face-set step") from None
    if fmt != CACHE_FORMAT or digest != _step_digest(path.stem, data):
        raise _CacheInvalidError("its checksum does not match its content")
    if not all(np.isfinite(a).all() for a in data.values() if a.dtype.kind == "f"):
        raise _CacheInvalidError("its values are not finite")
    return data


def _store_cache(path: Path, faces: np.ndarray, names: np.ndarray,
                 arrays: dict[str, np.ndarray], opening: np.ndarray) -> bool:
    """Write the face-set cache, and say whether it was written; a cache that cannot be
    written (a read-only folder, a file where the folder should be, a full disk) costs the
    next run its registrations, not this run its result: it is a warning, never an error."""
    digest = _cache_digest(faces, names, {**arrays, "opening": opening})
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            contents: dict[str, np.ndarray] = {"format": np.array(CACHE_FORMAT),
                                               "digest": np.array(digest), "faces": faces,
                                               "names": names, "opening": opening,
                                               **arrays}
            np.savez(fh, **contents)  # type: ignore[arg-type]
    except (OSError, MeshIOError) as exc:
        first = " ".join(str(exc).split())[:160]
        warnings.warn(f"the face-set cache could not be written to {path.parent} ({first}); "
                      "carrying on without it: set BEMAP_CACHE to a writable folder to keep "
                      "the registrations for the next run", RuntimeWarning, stacklevel=3)
        return False
    return True


#: the layout version of the face-set cache files; a file of another version is rebuilt
#: (4: the remesh reaches the surface's outline, `bemap.applications.remesh`'s rim)
CACHE_FORMAT = 4


class _CacheInvalidError(Exception):
    pass


def _cache_digest(faces: np.ndarray, names: np.ndarray, arrays: dict[str, np.ndarray]) -> str:
    """sha256 over every array's dtype, shape and bytes, in a fixed order."""
    h = hashlib.sha256()
    for key, a in [("faces", faces), ("names", names), *sorted(arrays.items())]:
        a = np.ascontiguousarray(a)
        h.update(f"{key}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _check_unpacked_sizes(fh: Any, on_disk: int) -> None:
    """Refuse a cache whose members would unpack to more than the file holds, before any is
    read: bemap writes its members stored, uncompressed, so a deflated member (a zip bomb of
    zeros would take gigabytes) is not one of its files. The sizes are the zip's own
    headers, which `zipfile` also holds each member's read to."""
    import zipfile

    with zipfile.ZipFile(fh) as zf:
        sizes = [info.file_size for info in zf.infolist()]
    if sum(sizes) > on_disk:
        raise _CacheInvalidError(f"its members would unpack to {sum(sizes):,} bytes from a "
                                 f"{on_disk:,}-byte file (bemap stores them uncompressed)")
    fh.seek(0)


def _load_cache(path: Path) -> tuple[IndexArray, dict[str, FloatArray], IndexArray]:
    """A verified cache file's faces, shapes and mouth opening, or `_CacheInvalidError`
    saying what is wrong.

    A cache is a copy: its format version, its checksum over the content, and the
    arrays themselves (indices in range, finite positions of one shape) are checked
    before anything is used, so a truncated, garbage or tampered file is rebuilt
    instead of crashing a run (or the renderer).
    """
    data = _read_npz(path)
    try:
        fmt = int(data.pop("format"))
        digest = str(data.pop("digest"))
        faces, names = data.pop("faces"), data.pop("names")
        opening = data.pop("opening")
    except (KeyError, TypeError, ValueError):
        raise _CacheInvalidError("not a bemap face-set cache") from None
    if fmt != CACHE_FORMAT:
        raise _CacheInvalidError(f"format {fmt}, expected {CACHE_FORMAT}")
    if digest != _cache_digest(faces, names, {**data, "opening": opening}):
        raise _CacheInvalidError("its checksum does not match its content")
    keys = [f"shape_{i}" for i in range(len(names))]
    if sorted(keys) != sorted(data):
        raise _CacheInvalidError("its shapes do not match its names")
    n = {data[k].shape for k in keys}
    if len(n) != 1 or len(next(iter(n))) != 2 or next(iter(n))[1] != 3:
        raise _CacheInvalidError("its shapes are not (n, 3) arrays of one size")
    nv = next(iter(n))[0]
    if (faces.dtype.kind not in "iu" or faces.ndim != 2 or faces.shape[1] != 3
            or faces.size == 0 or faces.min() < 0 or faces.max() >= nv):
        raise _CacheInvalidError("its faces are not triangles of its vertices")
    if not all(np.isfinite(data[k]).all() for k in keys):
        raise _CacheInvalidError("its positions are not finite")
    if opening.dtype.kind not in "iu" or opening.ndim != 1 or (
            opening.size and (opening.min() < 0 or opening.max() >= len(faces))):
        raise _CacheInvalidError("its mouth opening is not a list of its faces")
    return (faces, {str(nm): data[k] for nm, k in zip(names, keys, strict=True)},
            opening.astype(np.int64))

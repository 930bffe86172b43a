"""Landmark files: the one schema register, morph, fuse and broadcast read (docs/formats.md).

Sets keyed by the mesh file's stem, each set an object of named lists; a list holds vertex
indices or [x, y, z] points, which are snapped to the nearest vertex (and refused when far from
the surface).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import LandmarkError
from bemap.io import read_json
from bemap.mesh.core import TriMesh

__all__ = ["MAX_LANDMARKS", "MOUTH_LAYOUTS", "MOUTH_LIST_SIZES", "SNAP_LIMIT",
           "face_layout_failures", "inner_lips", "landmark_vertices", "list_layout",
           "mouth_layout", "read_landmark_list", "read_landmark_sets"]

#: the most landmarks one list may hold
MAX_LANDMARKS = 100_000

#: [x, y, z] landmarks farther than this fraction of the surface's bounding-box diagonal
#: from every vertex are refused, not snapped (they are in other units or another frame)
SNAP_LIMIT = 0.05


def landmark_vertices(values: Any, vertices: FloatArray, what: str, *,
                      pool: IndexArray | None = None, unique: bool = False,
                      min_count: int = 0) -> IndexArray:
    """Landmark vertex indices from a parsed JSON value, validated.

    `values` is a list of vertex indices (integers: no booleans, no floats such as
    1.7) or a list of ``[x, y, z]`` points (finite numbers), each point snapped to
    the nearest vertex of `pool` (default: every vertex) with a KD-tree; a point
    farther than `SNAP_LIMIT` of the surface's size from every vertex is refused.

    Raises
    ------
    LandmarkError
        Anything else: the message names what was expected and what was found.
    """
    n = int(np.asarray(vertices).shape[0])
    if not isinstance(values, list):
        raise LandmarkError(f"expected {what} as a JSON list, got {_json_kind(values)}")
    if len(values) > MAX_LANDMARKS:
        raise LandmarkError(f"expected at most {MAX_LANDMARKS} {what}, got {len(values)}")
    if len(values) < min_count:
        raise LandmarkError(f"expected at least {min_count} {what}, got {len(values)}")
    if not values:
        return np.zeros(0, dtype=np.int64)
    if all(isinstance(v, list) for v in values):
        ok = all(len(v) == 3 and all(_is_number(x) for x in v) for v in values)
        if not ok:
            raise LandmarkError(f"expected {what} as [x, y, z] points of three numbers each; "
                                "found a row that is not")
        P = np.array(values, dtype=np.float64)
        if not np.isfinite(P).all() or np.abs(P).max() > 1e150:
            raise LandmarkError(f"expected {what} as finite [x, y, z] points, found NaN, "
                                "infinite or absurdly large coordinates")
        from scipy.spatial import cKDTree

        cand = np.arange(n) if pool is None else np.asarray(pool, dtype=np.int64)
        V = np.asarray(vertices)
        dist, k = cKDTree(V[cand]).query(P)
        arr = cand[np.asarray(k, dtype=np.int64)]
        size = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
        far = np.flatnonzero(np.asarray(dist) > SNAP_LIMIT * size)
        if far.size:
            raise LandmarkError(
                f"expected {what} on the surface, found {far.size} of {len(P)} points farther "
                f"than {SNAP_LIMIT:.0%} of its size (bounding-box diagonal {size:.3g}) from "
                f"every vertex, first: point {int(far[0])} at {float(dist[far[0]]):.3g}; are "
                "they in the mesh's units and frame?", indices=far)
    else:
        bad = [v for v in values if not (isinstance(v, int) and not isinstance(v, bool))]
        if bad:
            raise LandmarkError(f"expected {what} as vertex indices (integers) or [x, y, z] "
                                f"points, found {_json_kind(bad[0])} {bad[0]!r:.40}")
        big = [v for v in values if not 0 <= v < n]
        if big:
            arr_bad = np.array([v for v in big if abs(v) < 2**62], dtype=np.int64)
            raise LandmarkError(f"expected {what} in [0, {n}), found {len(big)} out of range, "
                                f"first: {big[:5]}", indices=arr_bad)
        arr = np.array(values, dtype=np.int64)
    if unique and np.unique(arr).size != arr.size:
        raise LandmarkError(f"{what} repeat a vertex; give each landmark its own vertex")
    return arr


def _pair_columns(entry: Any, kind: str) -> tuple[list[Any], list[Any]]:
    """The source and target columns of one kind of the pairs layout."""
    if isinstance(entry, dict):
        return entry.get("source", []), entry.get("target", [])
    if isinstance(entry, list) and all(isinstance(x, list) and len(x) == 2 for x in entry):
        return [x[0] for x in entry], [x[1] for x in entry]
    raise LandmarkError(f"expected the {kind} landmarks as [[source, target], ...] pairs "
                        "or {\"source\": [...], \"target\": [...]}")


def read_landmark_sets(path: str | os.PathLike[str], names: tuple[str | None, ...]
                       ) -> list[dict[str, list[Any]]]:
    """The named landmark lists of each mesh in `names`, from one landmark file.

    The landmark file format (``docs/formats.md``): a JSON object of landmark
    *sets* keyed by the mesh file's stem, each set an object of named lists of
    vertex indices or ``[x, y, z]`` points; keys starting with ``_`` are comments::

        {"chy_1": {"landmarks51": [...], "boundary16": [...]}, "chy_6": {...}}

    Lists of the same name in two sets correspond entry by entry; lists whose name
    starts with ``boundary`` hold boundary vertices. Two shorter spellings: a file
    holding one set (``{"landmarks": [...]}``) or one bare list (a set with the list
    ``"landmarks"``) gives that set to every mesh; and for two meshes (a source and a
    target) the pairs layout ``{"interior": [[s, t], ...], "boundary": [[s, t], ...]}``
    (or ``{"source": [...], "target": [...]}`` per kind) is read as the two sets
    ``{"interior": [s, ...], "boundary": [s, ...]}`` and ``{... t ...}``. ``FILE#NAME``
    keeps only the list NAME of each set.

    Parameters
    ----------
    path : str or path
        The JSON file, optionally with ``#NAME``.
    names : tuple of str or None
        The meshes' names (their file stems), in the order the sets are returned.

    Returns
    -------
    list of dict
        One set per name: list name -> the list as parsed (validate its entries with
        `landmark_vertices`).

    Raises
    ------
    MeshIOError
        Unreadable or not JSON.
    LandmarkError
        A file without a set for one of `names`, a malformed pairs layout, or a
        missing ``#NAME``.
    """
    spath, _, key = str(path).partition("#")
    fname = Path(spath).name
    data = read_json(spath, "landmark file")
    if isinstance(data, list):
        sets: list[dict[str, list[Any]]] = [{"landmarks": data} for _ in names]
    elif not isinstance(data, dict):
        raise LandmarkError(f"expected a JSON object or list in the landmark file {fname}, "
                            f"got {_json_kind(data)}")
    elif ("interior" in data or "boundary" in data) and len(names) == 2:
        cols = {kind: _pair_columns(data[kind], kind) for kind in ("interior", "boundary")
                if kind in data}
        sets = [{kind: c[side] for kind, c in cols.items()} for side in (0, 1)]
    else:
        body = {k: v for k, v in data.items() if not k.startswith("_")}
        if all(isinstance(v, list) for v in body.values()) and body:
            sets = [body for _ in names]
        else:
            missing = [n for n in names if not isinstance(body.get(str(n)), dict)]
            if None in missing:
                raise LandmarkError(f"found no list of landmark vertices in {fname}; expected a "
                                    "list of vertex indices, {\"name\": [...]}, or sets keyed "
                                    "by the meshes' file stems")
            if missing:
                found = sorted(k for k, v in body.items() if isinstance(v, dict))
                raise LandmarkError(f"expected landmark sets for {', '.join(map(repr, missing))} "
                                    f"(the meshes' file stems) in {fname}, found sets for "
                                    f"{found[:10]}")
            sets = [{k: v for k, v in body[str(n)].items() if not k.startswith("_")}
                    for n in names]
    if key:
        for name, s in zip(names, sets, strict=True):
            if key not in s:
                raise LandmarkError(f"the landmark file {fname} has no list {key!r}"
                                    + (f" for {name!r}" if name else "") + f"; lists: "
                                    f"{sorted(s)[:10]}")
        sets = [{key: s[key]} for s in sets]
    return sets


def read_landmark_list(path: str | os.PathLike[str], mesh: TriMesh, *,
                       name: str | None = None) -> IndexArray:
    """One ordered list of landmark vertices of `mesh`, from a landmark file.

    The mesh's set is found as `read_landmark_sets` finds it (`name`: the mesh
    file's stem); from it the list ``FILE#NAME`` names, else the first list whose
    name starts with ``landmarks``, else the first list.

    Raises
    ------
    MeshIOError
        Unreadable or not JSON.
    LandmarkError
        No landmark list for this mesh, or entries out of range or repeated.
    """
    spath = str(path).partition("#")[0]
    (lists,) = read_landmark_sets(path, (name,))
    order = [k for k in lists if k.startswith("landmarks")] + list(lists)
    chosen = next((k for k in order if isinstance(lists[k], list) and lists[k]), None)
    if chosen is None:
        raise LandmarkError(f"found no list of landmark vertices in {spath}"
                            + (f" for {name!r}" if name else "") + "; expected a list of "
                            "vertex indices, {\"name\": [...]}, or sets keyed by file stem")
    return landmark_vertices(lists[chosen], mesh.vertices,
                             f"landmarks {chosen!r} from {Path(spath).name}", unique=True,
                             min_count=1)


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _json_kind(v: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            type(None): "null", int: "an integer", float: "a number"}.get(type(v), type(v).__name__)


#: positions of the inner-lip points, in order around the mouth (a corner first, the other
#: fifth), in each landmark layout: ibug51 is the 68-point layout without the jaw
MOUTH_LAYOUTS = {"ibug51": list(range(43, 51)), "ibug68": list(range(60, 68))}
#: the landmark-list length each layout is read from (another length is another layout)
MOUTH_LIST_SIZES = {"ibug51": 51, "ibug68": 68}


#: where a layout's parts sit in its list: brows, lower nose, the two eyes, outer and inner
#: lips, and the chin (ibug68 only)
_FACE_PARTS = {
    "ibug51": {"brows": range(0, 10), "nose": range(14, 19), "eye_r": range(19, 25),
               "eye_l": range(25, 31), "outer": range(31, 43), "inner": range(43, 51)},
    "ibug68": {"brows": range(17, 27), "nose": range(31, 36), "eye_r": range(36, 42),
               "eye_l": range(42, 48), "outer": range(48, 60), "inner": range(60, 68),
               "chin": range(8, 9)},
}


def face_layout_failures(points: FloatArray, layout: str) -> list[str]:
    """What does not hold when `points` (the layout's count, 3) are read in `layout`'s
    order; empty when they read as a face.

    The outer lips must span less than 0.58 of the landmarks' extent and the eyes be more
    than 0.25 of it from the mouth; the inner lips sit inside the outer lips (centred within
    0.3 of the eye distance, no wider), the lower nose between the mouth and the eyes along
    the mouth-to-eyes axis, the brows above the eyes, the eyes apart, and (ibug68) the chin
    below the mouth. Measured: it holds on the ten face scans' lists and four ICT FaceKit
    shapes' (outer lips at most 0.51 of the extent) and fails on each of them reversed and on
    every one of 500 shuffles (outer lips at least 0.61).
    """
    P = np.asarray(points, dtype=np.float64)
    k = _FACE_PARTS[layout]

    def centre(part: str) -> np.ndarray:
        return P[list(k[part])].mean(axis=0)

    def width(part: str) -> float:
        Q = P[list(k[part])]
        return float(np.linalg.norm(Q[:, None] - Q[None], axis=2).max())

    mouth, eyes = centre("inner"), 0.5 * (centre("eye_r") + centre("eye_l"))
    up = eyes - mouth
    h = float(np.linalg.norm(up))
    if not h > 0:
        return ["the eyes and the inner lips are at one point"]
    up /= h

    def height(part: str) -> float:
        return float((centre(part) - mouth) @ up)

    apart = float(np.linalg.norm(centre("eye_r") - centre("eye_l")))
    extent = float(np.linalg.norm(P[:, None] - P[None], axis=2).max())
    tests = {
        # a shuffled list's parts all centre near the middle and each spans the whole face
        "the outer lips span more than half the face": width("outer") < 0.58 * extent,
        "the mouth is not apart from the eyes": h > 0.25 * extent,
        "the inner lips are not centred in the outer lips":
            np.linalg.norm(mouth - centre("outer")) < 0.3 * apart,
        "the inner lips are wider than the outer lips": width("inner") < 1.05 * width("outer"),
        "the nose is not between the mouth and the eyes": 0.1 * h < height("nose") < 0.9 * h,
        "the brows are not above the eyes": height("brows") > 1.05 * h,
        "the eyes are not apart": apart > 0.5 * h,
    }
    if "chin" in k:
        tests["the chin is not below the mouth"] = height("chin") < 0.0
    return [what for what, ok in tests.items() if not ok]


def list_layout(ordered: IndexArray, mesh: TriMesh) -> tuple[str | None, list[str]]:
    """The layout whose point count the ordered landmark list `ordered` (of `mesh`'s
    vertices) has, None when no layout has it, and what fails when its points are read in
    that order (`face_layout_failures`; empty when they read as a face)."""
    sizes = {v: k for k, v in MOUTH_LIST_SIZES.items()}
    layout = sizes.get(int(np.asarray(ordered).size))
    if layout is None:
        return None, []
    return layout, face_layout_failures(mesh.vertices[ordered], layout)


def mouth_layout(path: str | os.PathLike[str], mesh: TriMesh, name: str) -> str | None:
    """The mouth layout of `name`'s ordered landmark list: the one whose point count it has
    (51 or 68) when its points read as a face in that order, else None when no layout has
    its count (also when the file holds no ordered list for `name`).

    Raises
    ------
    LandmarkError
        The count is a layout's but the points do not read as a face in its order
        (`face_layout_failures`): a list in another order would cut the wrong contour.
    """
    from bemap.errors import BemapError

    try:
        ordered = read_landmark_list(path, mesh, name=name)
    except (BemapError, ValueError):
        return None
    layout, failures = list_layout(ordered, mesh)
    if failures:
        raise LandmarkError(
            f"{name}'s landmark list has the {ordered.size} points of the {layout} layout but "
            f"they do not read as a face in its order ({failures[0]}); name the layout "
            f"yourself if it is one (--mouth {layout}), or keep the surface closed "
            "(--mouth none)")
    return layout


def inner_lips(path: str | os.PathLike[str], mesh: TriMesh, name: str,
               layout: str) -> IndexArray:
    """(8,) the inner-lip landmark vertices of `name`'s ordered list in `layout`.

    Raises
    ------
    LandmarkError
        The list does not have the layout's number of points.
    """
    ordered = read_landmark_list(path, mesh, name=name)
    count = MOUTH_LIST_SIZES[layout]
    if ordered.size != count:
        hint = {68: ": use --mouth ibug68", 51: ": use --mouth ibug51"}.get(int(ordered.size), "")
        raise LandmarkError(f"--mouth {layout} reads the inner lips of a {count}-point landmark "
                            f"list, but {name}'s list has {ordered.size} points{hint}")
    return np.asarray(ordered, dtype=np.int64)[MOUTH_LAYOUTS[layout]]

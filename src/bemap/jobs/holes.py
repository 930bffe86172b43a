"""``--fill-holes``: one implementation for every command that takes it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bemap.mesh.core import TriMesh
from bemap.mesh.fill import FilledMesh, fill_holes

__all__ = ["fill_report", "prepare_holes"]


def fill_report(filled: FilledMesh | None) -> dict[str, Any]:
    """The report keys of a hole filling (the same keys, null, when nothing was filled).

    Returns
    -------
    dict
        ``filled_loops`` (the length of each closed loop, in vertices),
        ``added_vertices``, ``added_faces``.
    """
    if filled is None:
        return {"filled_loops": None, "added_vertices": None, "added_faces": None}
    return {"filled_loops": [len(lp) for lp in filled.filled_loops],
            "added_vertices": int(filled.added_vertices.size),
            "added_faces": int(filled.added_faces.size)}


def prepare_holes(mesh: TriMesh, *, fill: bool, outer_vertex: int | None = None,
                  log: Callable[[str], None] | None = None
                  ) -> tuple[TriMesh, FilledMesh | None]:
    """The mesh to compute on: `mesh` itself, or with its holes filled when `fill`.

    Parameters
    ----------
    mesh : TriMesh
    fill : bool
        Close every boundary loop but the outer one (`bemap.mesh.fill_holes`).
    outer_vertex : int, optional
        With `fill`: a vertex on the loop to keep (default: the longest loop).
    log : callable, optional
        Told what was filled.

    Returns
    -------
    mesh : TriMesh
        What to compute on: the input's vertices and faces first, the patches after.
    filled : FilledMesh or None
        The filling (its `FilledMesh.trim` gives the input's rows back), None without
        `fill`.

    Raises
    ------
    ValueError
        `outer_vertex` without `fill`.
    NotADiskError, MeshError
        From `bemap.mesh.fill_holes`.
    """
    if not fill:
        if outer_vertex is not None:
            raise ValueError("outer_vertex chooses the loop to keep when filling holes: "
                             "pass fill=True too")
        return mesh, None
    filled = fill_holes(mesh, outer_vertex=outer_vertex)
    if log is not None:
        n_added = int(filled.added_vertices.size)
        holes = len(filled.filled_loops)
        log(f"filled {holes} hole{'s' if holes != 1 else ''} with {n_added} "
            f"{'vertex' if n_added == 1 else 'vertices'}")
    return filled.mesh, filled

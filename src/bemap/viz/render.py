"""Shaded renders of surfaces (pyvista, off screen, imported lazily)."""

from __future__ import annotations

import contextlib
import os

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.io import atomic_path

__all__ = ["plot_fusion"]


def plot_fusion(path: str | os.PathLike[str], faces: IndexArray, before: FloatArray,
                after: FloatArray, region: IndexArray, weights: FloatArray, *,
                view: FloatArray, size: tuple[int, int] = (1500, 520)) -> None:
    """Three panels: the head before, the fused head, and the blend weight w on S.

    Parameters
    ----------
    path : str or PathLike
        A PNG file (written atomically).
    faces : (m, 3) int array
        The head's faces.
    before, after : (n, 3) float arrays
        The head and the fused head.
    region : (k,) int array
        The face region's head vertices.
    weights : (k,) float array
        w on them.
    view : (3,) float array
        The direction the face looks (the camera sits there).

    Raises
    ------
    ImportError
        Without pyvista (``pip install 'bemap[morph]'``).
    """
    try:
        import pyvista as pv
    except ImportError as exc:
        raise ImportError("renders need pyvista: pip install 'bemap[morph]'") from exc
    pv.OFF_SCREEN = True
    with contextlib.suppress(Exception):
        import vtk

        vtk.vtkObject.GlobalWarningDisplayOff()
    cells = np.hstack([np.full((len(faces), 1), 3), faces]).astype(np.int64).ravel()
    wfull = np.full(len(after), np.nan)
    wfull[region] = weights
    plotter = pv.Plotter(off_screen=True, shape=(1, 3), window_size=list(size), border=False)
    d = np.asarray(view, dtype=np.float64)
    d = d / np.linalg.norm(d)
    side = np.cross(d, [0.0, 1.0, 0.0])
    d3 = d + 0.35 * side / max(float(np.linalg.norm(side)), 1e-12)   # a three-quarter view
    lo, hi = before.min(0), before.max(0)
    centre, dist = (lo + hi) / 2, 1.9 * float(np.linalg.norm(hi - lo))
    for j, (X, title) in enumerate([(before, "head"), (after, "fused"),
                                    (after, "blend weight w on S")]):
        plotter.subplot(0, j)
        plotter.set_background("white")  # type: ignore[arg-type]
        surf = pv.PolyData(np.asarray(X, dtype=np.float64), cells)
        if j < 2:
            plotter.add_mesh(surf, color="#d9b38c", smooth_shading=True, specular=0.3)
        else:
            surf.point_data["w"] = wfull
            plotter.add_mesh(surf, scalars="w", cmap="viridis", nan_color="#dddddd",
                             smooth_shading=True, clim=(0.0, 1.0),
                             scalar_bar_args={"title": "blend weight w\n", "color": "black",
                                              "position_y": 0.04, "n_labels": 5,
                                              "fmt": "%.2f", "label_font_size": 12,
                                              "title_font_size": 12})
        plotter.add_text(title, font_size=11, color="black")
        plotter.camera_position = [tuple(centre + dist * d3 / np.linalg.norm(d3)),
                                   tuple(centre), (0, 1, 0)]
    with atomic_path(path) as tmp:
        plotter.screenshot(os.fspath(tmp))
    plotter.close()

"""Shaded renders of surfaces (pyvista, off screen, imported lazily)."""

from __future__ import annotations

import contextlib
import os

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import require_extra
from bemap.io import atomic_path
from bemap.operators.geometry import facing_rotation

#: the colour of a back face in a render that does not cull them: the dark inside of a head
#: or face seen through its holes (eye holes, nostrils, the mouth) or past its rim
BACKFACE_COLOR = "#3a2820"


def triangle_cells(faces: IndexArray) -> np.ndarray:
    """(4 m,) int64: (m, 3) triangles as VTK's flat cell array (``3, a, b, c`` each)."""
    F = np.asarray(faces, dtype=np.int64)
    return np.hstack([np.full((len(F), 1), 3), F]).astype(np.int64).ravel()


def rgb_bytes(colors: FloatArray) -> np.ndarray:
    """(n, 3) uint8: display colours in [0, 1], rounded, as VTK's ``rgb`` scalars."""
    return np.clip(np.asarray(colors, dtype=np.float64) * 255 + 0.5, 0, 255).astype(np.uint8)


__all__ = ["checkerboard", "plot_checkerboard", "plot_fusion"]


def load_pyvista():
    require_extra("pyvista", "morph", "rendering")
    import pyvista as pv

    pv.OFF_SCREEN = True
    with contextlib.suppress(Exception):
        import vtk

        vtk.vtkObject.GlobalWarningDisplayOff()
    return pv


def checkerboard(squares: int = 16, pixels: int = 64) -> np.ndarray:
    """(squares * pixels, squares * pixels, 3) uint8 checkerboard, the standard UV test image.

    Dark and light squares, with one edge row of squares tinted red and one edge column
    blue, so that a mirrored or rotated map shows.

    Examples
    --------
    >>> img = checkerboard(4, 2)
    >>> img.shape, img[2, 2].tolist(), img[2, 4].tolist()   # a dark and a light square
    ((8, 8, 3), [45, 45, 45], [235, 235, 235])
    """
    i = np.arange(squares * pixels) // pixels
    odd = (i[:, None] + i[None, :]) % 2 == 1
    img = np.where(odd[..., None], np.uint8(235), np.uint8(45)).repeat(3, axis=2)
    img = img.astype(np.int16)
    img[i == 0, :, 0] += 60       # the first row of squares: red tint
    img[:, i == 0, 2] += 60       # the first column: blue tint
    return np.clip(img, 0, 255).astype(np.uint8)


#: the caption under each disk of `plot_checkerboard`
STRIPS = ("tinted squares: red, the texture's top row (v near 1); blue, its left column\n"
          "(u near 0): on the surface they show the map's orientation, and any mirror")


def plot_checkerboard(path: str | os.PathLike[str], vertices: FloatArray, faces: IndexArray,
                      maps: list[tuple[str, FloatArray]], *, squares: int = 16,
                      panel: int = 420, flat: str = "the disk") -> None:
    """The standard check of a parameterization: a checkerboard through each map.

    For each map, the surface textured through the map's texture coordinates
    (``(uv + 1) / 2``), seen along its mean normal, and the disk itself with the same
    texture: side by side for one map, else one column per map (surfaces above, disks
    below). Squares that stay square on the surface mean little angle
    distortion; squares of one size mean little area distortion.

    Parameters
    ----------
    path : str or PathLike
        A PNG file (written atomically).
    vertices : (n, 3) float array
    faces : (m, 3) int array
    maps : list of (title, (n, 2) float array)
        Disk maps (unit-disk coordinates) with their titles.
    squares : int, optional
        Squares along each side of the texture.
    panel : int, optional
        Pixels per panel side.
    flat : str, optional
        What the flat panel is called ("the disk"; "the atlas" for packed islands).

    Raises
    ------
    ImportError
        Without pyvista (``pip install 'bemap[morph]'``).
    """
    pv = load_pyvista()
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    cells = triangle_cells(F)
    texture = pv.Texture(checkerboard(squares))
    k = len(maps)
    shape = (1, 2) if k == 1 else (2, k)
    plotter = pv.Plotter(off_screen=True, shape=shape,
                         window_size=[panel * shape[1], panel * shape[0]], border=False)
    R = facing_rotation(V, F)                 # the view (R[2]) and up (R[1]) directions
    d, up = R[2], tuple(R[1])
    lo, hi = V.min(0), V.max(0)
    centre, dist = (lo + hi) / 2, 1.45 * float(np.linalg.norm(hi - lo))
    for r, (title, uv) in enumerate(maps):
        st = (np.asarray(uv, dtype=np.float64) + 1.0) / 2.0
        for c, (X, label) in enumerate(((V, f"{title}: the surface"),
                                        (np.column_stack([uv, np.zeros(len(uv))]),
                                         f"{title}: {flat}"))):
            plotter.subplot(*((0, c) if k == 1 else (c, r)))
            plotter.set_background("white")
            surf = pv.PolyData(np.asarray(X, dtype=np.float64), cells)
            surf.active_texture_coordinates = np.ascontiguousarray(st)
            plotter.add_mesh(surf, texture=texture, smooth_shading=c == 0,
                             lighting=c == 0, specular=0.1 if c == 0 else 0.0)
            plotter.add_text(label, font_size=10, color="black")
            if c == 1:   # say what the tinted squares are for
                plotter.add_text(STRIPS, position="lower_left", font_size=9, color="black")
            if c == 0:
                plotter.camera_position = [tuple(centre + dist * d), tuple(centre), up]
            else:
                plotter.view_xy()
                plotter.camera.zoom(1.0)
    with atomic_path(path) as tmp:
        plotter.screenshot(os.fspath(tmp))
    plotter.close()


def plot_fusion(path: str | os.PathLike[str], faces: IndexArray, before: FloatArray,
                after: FloatArray, region: IndexArray, weights: FloatArray, *,
                view: FloatArray, size: tuple[int, int] = (1500, 520),
                eyes: tuple[IndexArray, FloatArray, FloatArray, FloatArray] | None = None
                ) -> None:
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
    eyes : (faces, before, after, colours), optional
        Eyeballs to draw in the head's eye holes in the first two panels: their (q, 3)
        faces, (p, 3) vertices with the head and with the fused head, and (p, 3) display
        colours (`bemap.applications.fuse.builtin_eyes`).

    Raises
    ------
    ImportError
        Without pyvista (``pip install 'bemap[morph]'``).
    """
    pv = load_pyvista()
    cells = triangle_cells(faces)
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
        plotter.set_background("white")
        surf = pv.PolyData(np.asarray(X, dtype=np.float64), cells)
        if j < 2:   # the inside seen through a hole (nostrils, empty eye holes) reads dark
            plotter.add_mesh(surf, color="#d9b38c", smooth_shading=True, specular=0.3,
                             backface_params={"color": BACKFACE_COLOR})
            if eyes is not None:
                ball = pv.PolyData(np.asarray(eyes[1 + j], dtype=np.float64),
                                   triangle_cells(eyes[0]))
                ball.point_data["rgb"] = rgb_bytes(eyes[3])
                plotter.add_mesh(ball, scalars="rgb", rgb=True, smooth_shading=True)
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

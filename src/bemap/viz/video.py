"""Videos of animated surfaces: off-screen renders (pyvista) encoded as H.264 MP4."""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from bemap._typing import FloatArray, IndexArray
from bemap.errors import require_extra
from bemap.io import Material, atomic_path, resolve_parts
from bemap.operators.geometry import facing_rotation, vertex_normals
from bemap.viz.render import BACKFACE_COLOR, load_pyvista, rgb_bytes, triangle_cells

__all__ = ["VIEW_ANGLE", "render_mp4", "smooth_stair_steps", "video_framing"]

#: the vertical field of view of the videos' camera, degrees (VTK's default)
VIEW_ANGLE = 30.0


def smooth_stair_steps(img: np.ndarray, *, threshold: int = 24) -> np.ndarray:
    """(h, w, 3) uint8: a picture's hard edges blended with their 3 x 3 neighbourhood.

    Where the luma changes by more than `threshold` (of 255) to a neighbour, the pixel
    becomes ``(7 p + sum of the 3 x 3 block) / 16`` (about half itself, half its eight
    neighbours): stair steps soften into ramps, flat areas and fine shading are left as
    they are. Integer arithmetic, a few milliseconds for 640 x 640.
    """
    a = img.astype(np.int16)
    luma = (77 * a[..., 0] + 150 * a[..., 1] + 29 * a[..., 2]) >> 8
    mask = np.zeros(luma.shape, dtype=bool)
    dx = np.abs(luma[:, 1:] - luma[:, :-1]) > threshold
    dy = np.abs(luma[1:] - luma[:-1]) > threshold
    mask[:, 1:] |= dx                    # both pixels of each step
    mask[:, :-1] |= dx
    mask[1:] |= dy
    mask[:-1] |= dy
    if not mask.any():
        return img
    p = np.pad(a, ((1, 1), (1, 1), (0, 0)), mode="edge")
    row = p[:, :-2] + p[:, 1:-1] + p[:, 2:]
    box = row[:-2] + row[1:-1] + row[2:]
    out = img.copy()
    out[mask] = ((7 * a[mask] + box[mask]) >> 4).astype(np.uint8)
    return out


def video_framing(frames: FloatArray, faces: IndexArray, *, view: FloatArray | None = None,
                  frame_vertices: IndexArray | None = None, zoom: float = 1.0
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """Where `render_mp4`'s fixed camera is: the frame, the point it looks at, its distance.

    Returns
    -------
    R : (3, 3) float array
        `facing_rotation`: rows x, y (up), z (towards the camera).
    centre : (3,) float array
        The middle of the framed vertices' box over all frames.
    distance : float
        1.7 box diagonals over `zoom` (`VIEW_ANGLE` sees the whole box).
    """
    F = np.asarray(faces, dtype=np.int64)
    X = np.asarray(frames)
    used = np.unique(F) if frame_vertices is None else np.asarray(frame_vertices, dtype=np.int64)
    lo, hi = X[:, used].min(axis=(0, 1)), X[:, used].max(axis=(0, 1))
    R = facing_rotation(X[0], F, view=view)
    return R, (lo + hi) / 2, 1.7 * float(np.linalg.norm(hi - lo)) / zoom


def _add_parts(plotter: Any, pv: Any, F: np.ndarray, frames: FloatArray,
               parts: Mapping[str, IndexArray], mats: Mapping[str, Material], *,
               vertex_colors: Mapping[str, FloatArray] | None, cull_back: bool
               ) -> list[tuple[Any, np.ndarray, np.ndarray]]:
    """Add one surface per part, on its own vertices, in its material (or its vertices'
    colours); the parts that move, as (surface, vertices, local faces) to update."""
    surfaces = []
    for name, idx in parts.items():
        Fi = F[idx]
        vi = np.unique(Fi)
        local = np.searchsorted(vi, Fi)
        surf = pv.PolyData(np.asarray(frames[0][vi], dtype=np.float64), triangle_cells(local))
        surf.point_data.set_array(vertex_normals(frames[0][vi], local), "Normals")
        surf.point_data.active_normals_name = "Normals"   # VTK uses ours, computes none
        m = mats[name]
        paint: dict = {"color": m.color[:3]}
        if vertex_colors is not None and name in vertex_colors:   # colour per vertex
            surf.point_data["rgb"] = rgb_bytes(np.asarray(vertex_colors[name])[vi])
            paint = {"scalars": "rgb", "rgb": True}
        # not culled (an open surface: a face scan, a fused head), a back face is the inside
        # seen through a hole or past the rim, and is drawn dark
        back = {} if cull_back else {"backface_params": {"color": BACKFACE_COLOR}}
        plotter.add_mesh(surf, smooth_shading=True, specular=0.5 * (1.0 - m.roughness),
                         lighting=not m.unlit,
                         specular_power=20.0, culling="back" if cull_back else None,
                         opacity=float(m.color[3]), **paint, **back)
        # a part that never moves (the eyeballs while the mouth speaks) is uploaded once
        moves = bool(np.ptp(frames[:, vi], axis=0).max() > 0) if len(frames) > 1 else False
        if moves:
            surfaces.append((surf, vi, local))
    return surfaces


def render_mp4(path: str | os.PathLike[str], faces: IndexArray, frames: FloatArray, *,
               fps: int = 25, size: tuple[int, int] = (640, 480),
               view: FloatArray | None = None, parts: Mapping[str, IndexArray] | None = None,
               materials: Mapping[str, Material] | None = None,
               frame_vertices: IndexArray | None = None, zoom: float = 1.0,
               cull_back: bool = False, multi_samples: int | None = None,
               smooth_edges: bool = False,
               vertex_colors: Mapping[str, FloatArray] | None = None,
               progress: Callable[[int, int], None] | None = None) -> None:
    """Render frames off screen (lit, smooth-shaded, fixed camera) into an H.264 MP4.

    Parameters
    ----------
    path : str or path
    faces : (m, 3) int array
    frames : (k, n, 3) float array
    fps : int, optional
    size : (int, int), optional
        Width and height in pixels.
    view : (3,) float array, optional
        The direction the surface looks; the camera sits there, +y up (default: the
        first frame's area-weighted mean normal, right for an open face).
    parts : dict of str to (m_i,) int arrays, optional
        Face indices per part (default: every face in one part), each drawn in its own
        material; faces in no part are not drawn.
    materials : dict of str to Material, optional
        A material per part (default: `bemap.io.CLAY`; as in `bemap.io.write_glb`).
    frame_vertices : (j,) int array, optional
        The vertices the camera frames over all frames (default: all).
    zoom : float, optional
        > 1 moves the camera closer.
    cull_back : bool, optional
        Skip faces turned away from the camera (a closed, outward-oriented model such
        as the built-in head: about a third faster in software rendering).
    multi_samples : int, optional
        MSAA samples per pixel (default: pyvista's theme, 8). 1 renders about 30 %
        faster in software (Mesa llvmpipe) at the price of jagged edges.
    vertex_colors : dict of str to (n, 3) float arrays, optional
        Per part, a display (sRGB) colour per vertex of the whole surface, drawn instead
        of the part's material colour (lips blended into the skin, say).
    smooth_edges : bool, optional
        Smooth the stair steps of a one-sample render in screen space (`smooth_edges`):
        most of what MSAA gives, at a twentieth of its cost in software rendering
        (VTK's FXAA is not available with OSMesa/EGL, where it falls back to SSAA).
    progress : callable, optional
        Called with (frames done, frames).

    Raises
    ------
    ValueError
        A part with no material, or a face index out of range.
    ImportError
        If pyvista or imageio-ffmpeg is missing (``pip install 'bemap[morph]'``).
    """
    F = np.asarray(faces, dtype=np.int64)
    parts_, mats = resolve_parts(len(F), parts, materials, cover=False)
    require_extra("imageio_ffmpeg", "morph", "the MP4 writer")
    import imageio_ffmpeg

    pv = load_pyvista()
    theme = copy.deepcopy(pv.global_theme)
    if multi_samples is not None:
        theme.multi_samples = multi_samples
    plotter = pv.Plotter(off_screen=True, window_size=list(size), theme=theme)
    plotter.set_background("white")
    surfaces = _add_parts(plotter, pv, F, frames, parts_, mats, vertex_colors=vertex_colors,
                          cull_back=cull_back)

    # fixed camera on the view direction, framing the chosen faces in all frames
    R, centre, dist = video_framing(frames, F, view=view, frame_vertices=frame_vertices,
                                    zoom=zoom)
    plotter.camera_position = [tuple(centre + dist * R[2]), tuple(centre), tuple(R[1])]
    w, h = size
    with atomic_path(path) as tmp:
        # the index (moov) first: players start before the whole file has arrived
        writer = imageio_ffmpeg.write_frames(os.fspath(tmp), (w, h), fps=fps, codec="libx264",
                                             pix_fmt_out="yuv420p", macro_block_size=8,
                                             quality=7,
                                             output_params=["-y", "-preset", "veryfast",
                                                            "-movflags", "+faststart"])
        writer.send(None)
        try:
            for i, X in enumerate(frames):  # loop over frames
                for surf, vi, local in surfaces:   # in place: the GPU buffers are reused
                    P = np.asarray(X[vi], dtype=np.float64)
                    surf.points[:] = P
                    surf.point_data["Normals"][:] = vertex_normals(P, local)
                    surf.Modified()
                plotter.render()
                img = np.asarray(plotter.screenshot(return_img=True))[:h, :w, :3]
                if smooth_edges:
                    img = smooth_stair_steps(img)
                writer.send(np.ascontiguousarray(img))
                if progress is not None:
                    progress(i + 1, len(frames))
        finally:
            writer.close()
            plotter.close()

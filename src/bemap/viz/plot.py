"""Pictures of disk maps (matplotlib, off screen): the paper's Figs. 4.1, 4.3 and 4.4."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from bemap.io import atomic_path
from bemap.mesh.core import TriMesh
from bemap.metrics.distortion import angle_distortion, area_ratios, distortion_summary
from bemap.parameterization import DiskMap

__all__ = ["plot_disk_maps", "plot_registration", "plot_remesh_histograms"]



def _save(fig: Any, path: str | os.PathLike[str], *, dpi: int) -> None:
    """Write `fig` as a PNG atomically, then free it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)


#: pixels across each disk panel's raster (the panels are about 300 px wide at 110 dpi)
PANEL_PIXELS = 600


def face_raster(uv: np.ndarray, faces: np.ndarray, *, pixels: int = PANEL_PIXELS
                ) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """(pixels, pixels) index of the face under each pixel's centre of a 2D map (-1 where
    none), and the image's extent (left, right, bottom, top) for ``imshow``.

    Every face is tested against the pixel centres of its own bounding box, all faces at
    once: the cost is the faces plus the pixels they cover, where matplotlib's
    ``tripcolor`` builds one path object per face (1.8 s for the six panels of the Lion's
    34k faces; minutes at a million). Where faces overlap (a folded map), the later wins.

    Parameters
    ----------
    uv : (n, 2) float array
    faces : (m, 3) int array
    pixels : int, optional

    Returns
    -------
    index : (pixels, pixels) int array
        Row 0 at the bottom (``origin="lower"``); ``values[index]`` colours it.
    extent : tuple of 4 floats
    """
    U = np.asarray(uv, dtype=np.float64)
    lo, hi = U.min(axis=0), U.max(axis=0)
    side = float((hi - lo).max()) or 1.0
    step = side / pixels
    x0, y0 = 0.5 * (lo + hi) - 0.5 * side
    F = np.asarray(faces)
    fx = (U[:, 0][F] - x0) / step - 0.5   # pixel (i, j) has its centre at (j, i) here
    fy = (U[:, 1][F] - y0) / step - 0.5
    j0 = np.clip(np.ceil(fx.min(axis=1)), 0, pixels).astype(np.int64)
    j1 = np.clip(np.floor(fx.max(axis=1)), -1, pixels - 1).astype(np.int64)
    i0 = np.clip(np.ceil(fy.min(axis=1)), 0, pixels).astype(np.int64)
    i1 = np.clip(np.floor(fy.max(axis=1)), -1, pixels - 1).astype(np.int64)
    w = np.maximum(j1 - j0 + 1, 0)
    count = w * np.maximum(i1 - i0 + 1, 0)
    face = np.repeat(np.arange(len(F)), count)
    k = np.arange(face.size) - np.repeat(np.cumsum(count) - count, count)
    wf = np.take(w, face)
    px = np.take(j0, face) + k % np.maximum(wf, 1)
    py = np.take(i0, face) + k // np.maximum(wf, 1)
    ax, ay = np.take(fx, face, axis=0).T, np.take(fy, face, axis=0).T
    twice = (ax[1] - ax[0]) * (ay[2] - ay[0]) - (ax[2] - ax[0]) * (ay[1] - ay[0])
    sign = np.where(twice < 0, -1.0, 1.0)
    inside = np.ones(face.size, dtype=bool)
    for c in range(3):   # the pixel centre on the inner side of every edge (or on it)
        a, b = c, (c + 1) % 3
        edge = (ax[b] - ax[a]) * (py - ay[a]) - (ay[b] - ay[a]) * (px - ax[a])
        inside &= sign * edge >= -1e-9 * np.abs(twice)
    index = np.full((pixels, pixels), -1, dtype=np.int64)
    index[py[inside], px[inside]] = face[inside]
    return index, (x0, x0 + side, y0, y0 + side)


def _face_log_area(result: DiskMap) -> np.ndarray:
    ar = area_ratios(result.mesh, result.uv)
    return np.abs(np.log(np.maximum(ar, 1e-12)))[result.mesh.faces].mean(axis=1)


def plot_disk_maps(path: str | os.PathLike[str], maps: Sequence[DiskMap], *,
                   title: str | None = None) -> None:
    """Write a PNG comparing disk maps side by side.

    Row 1: each map coloured by angle distortion (degrees, face mean of the
    corner values, Fig. 4.3). Row 2: coloured by |log area ratio| (Fig. 4.4).
    Row 3: E_beta per iteration of every map (Fig. 4.1) and, when a map has
    g(beta) evaluations, the g(beta) curve with beta* marked.

    Parameters
    ----------
    path : str or path-like
        Output ``.png``; written atomically.
    maps : sequence of DiskMap
        Typically conformal, balanced and equiareal maps of one mesh.
    title : str, optional

    Raises
    ------
    ImportError
        If matplotlib is missing.
    MeshIOError
        If the folder is not writable.
    """
    import matplotlib  # a dependency of bemap

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    k = len(maps)
    fig, axes = plt.subplots(3, max(k, 2), figsize=(4.2 * max(k, 2), 12.0), squeeze=False)
    ang = [angle_distortion(m.mesh, m.uv).mean(axis=1) for m in maps]
    lar = [_face_log_area(m) for m in maps]
    amax = max(float(np.percentile(a, 99)) for a in ang) or 1.0
    lmax = max(float(np.percentile(a, 99)) for a in lar) or 1.0
    for j, m in enumerate(maps):
        index, extent = face_raster(m.uv, m.mesh.faces)
        for i, (vals, vmax, cmap, label) in enumerate(
                [(ang[j], amax, "viridis", "angle distortion (deg)"),
                 (lar[j], lmax, "YlOrRd", "|log area ratio|")]):
            ax = axes[i, j]
            img = np.ma.masked_array(vals[np.maximum(index, 0)], mask=index < 0)
            pc = ax.imshow(img, extent=extent, origin="lower", cmap=cmap, vmin=0.0,
                           vmax=vmax, interpolation="antialiased")
            # the unit circle over the rim's slivers (they rasterize as a comb of pixels)
            ax.add_patch(Circle((0.0, 0.0), 1.0, fill=False, lw=0.8, ec="0.35"))
            ax.set_aspect("equal")
            ax.set_axis_off()
            ax.set_title(f"{m.method}, beta = {m.beta:.4f}\n{label}: mean {vals.mean():.3f}",
                         fontsize=10)
            fig.colorbar(pc, ax=ax, fraction=0.046, pad=0.04).set_label(label, fontsize=8)
    ax = axes[2, 0]
    driven = [k for k, m in enumerate(maps) if m.info.get("objective")]
    for k, m in enumerate(maps):
        if k in driven:  # its iteration minimised another energy: that one is plotted
            continue
        ax.plot(range(len(m.energies)), m.energies, "o-", color=f"C{k}",
                label=f"{m.method} (beta={m.beta:.3f}): E_beta")
    handles, labels = ax.get_legend_handles_labels()
    if driven:
        right = ax.twinx()
        for k in driven:
            m = maps[k]
            obj = m.info["objective"]
            (line,) = right.plot(range(len(obj["values"])), obj["values"], "s--",
                                 color=f"C{k}", markersize=3,
                                 label=f"{m.method}: {obj['name']} (right axis)")
            handles.append(line)
            labels.append(line.get_label())
        right.set_ylabel("scale-free stretch energy (>= 1)")
    ax.set_xlabel("iteration")
    ax.set_ylabel("E_beta")
    ax.set_title("energy per iteration (Fig. 4.1)", fontsize=10)
    # below the axes: the energies start at the top left, where a legend would cover them
    ax.legend(handles, labels, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16),
              frameon=False)
    ax = axes[2, 1]
    searched = [m for m in maps if m.evaluations]
    if searched:
        ev = sorted(searched[0].evaluations, key=lambda e: e.beta)
        ax.plot([e.beta for e in ev], [e.energy for e in ev], "o-")
        ax.axvline(searched[0].beta, color="r", ls="--", label=f"beta* = {searched[0].beta:.4f}")
        ax.set_xlabel("beta")
        ax.set_ylabel("g(beta)")
        ax.set_title("g(beta) evaluations of the beta* search", fontsize=10)
        ax.legend(fontsize=8)
    else:
        ax.set_axis_off()
    for j in range(2, axes.shape[1]):
        axes[2, j].set_axis_off()
    if axes.shape[1] > 2:   # the last cell: the numbers of Table 4.1 for each map
        _summary_table(axes[2, 2], maps)
    for j in range(k, axes.shape[1]):
        axes[0, j].set_axis_off()
        axes[1, j].set_axis_off()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path, dpi=110)


def _summary_table(ax: Any, maps: Sequence[DiskMap]) -> None:
    """The maps' beta, angle and area distortion and folds, as a small table."""

    rows = []
    for m in maps:   # over the maps drawn (three)
        s = distortion_summary(m.mesh, m.uv)
        beta = "-" if m.beta is None else f"{m.beta:.3f}"
        rows.append([m.method, beta, f"{s['angle_mean']:.2f}", f"{s['area_sd']:.3f}",
                     str(s["folds"])])
    table = ax.table(cellText=rows, colLabels=["map", "beta", "angle\n(deg)",
                                               "area\nSD", "folds"],
                     loc="center", cellLoc="center", colWidths=[0.3, 0.16, 0.22, 0.2, 0.12])
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1.0, 2.2)
    ax.set_title("Table 4.1's measures: angle distortion mean,\narea ratio SD, folded faces",
                 fontsize=10)
    ax.set_axis_off()


def plot_remesh_histograms(path: str | os.PathLike[str], meshes: dict[str, TriMesh], *,
                           title: str | None = None) -> None:
    """Write a PNG of corner-angle and face-area histograms (the paper's Fig. 5.1).

    Parameters
    ----------
    path : str or path-like
        Output ``.png``; written atomically.
    meshes : dict of str to TriMesh
        Label to mesh, e.g. the raw mesh and its remeshes for beta*, 0 and 1.
    title : str, optional

    Raises
    ------
    MeshIOError
        If the folder is not writable.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from bemap.metrics.distortion import triangle_quality
    from bemap.operators.geometry import corner_angles, face_areas

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for label, m in meshes.items():
        ang = np.degrees(corner_angles(m.vertices, m.faces)).ravel()
        a = face_areas(m.vertices, m.faces)
        _, qr = triangle_quality(m.vertices, m.faces)
        ax[0].hist(ang, bins=90, range=(0, 180), histtype="step", density=True,
                   label=f"{label} (SD {ang.std():.1f})")
        ax[1].hist(a / a.mean(), bins=100, range=(0, 4), histtype="step", density=True,
                   label=f"{label} (CV {a.std() / a.mean():.2f})")
        ax[2].hist(qr, bins=100, range=(0, 1.2), histtype="step", density=True,
                   label=f"{label} (mean {qr.mean():.3f})")
    ax[0].axvline(60, color="k", lw=0.6, label="60 deg (equilateral)")
    ax[0].set_xlabel("corner angle (degrees)")
    ax[1].set_xlabel("face area / mean face area")
    ax[2].set_xlabel("triangle quality Q / mean edge length (0 = equilateral)")
    for a_ in ax:
        a_.legend(fontsize=8)
        a_.set_ylabel("density")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    _save(fig, path, dpi=100)


def plot_registration(path: str | os.PathLike[str], registration: Any, landmarks: Any) -> None:
    """Write a PNG of a disk registration (the paper's Fig. 5.3).

    Left: f(M) with the source landmarks (dots) and the target landmarks g(Q)
    (circles). Right: h(f(M)), where each dot has moved into its circle.

    Raises
    ------
    MeshIOError
        If the folder is not writable.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    reg = registration
    F = reg.f.mesh.faces
    fig, ax = plt.subplots(1, 2, figsize=(11, 6.2))
    P, Q = landmarks.interior_source, landmarks.interior_target
    R, S = landmarks.boundary_source, landmarks.boundary_target
    for a, uv, title in ((ax[0], reg.f.uv, "before: the source's disk map f(M)"),
                         (ax[1], reg.h, "after: h(f(M)), each landmark on its target")):
        tri = Triangulation(uv[:, 0], uv[:, 1], F)
        a.triplot(tri, lw=0.1, color="0.75")
        a.plot(reg.g.uv[Q, 0], reg.g.uv[Q, 1], "o", mfc="none", mec="g", ms=7,
               label="interior target g(q)")
        a.plot(uv[P, 0], uv[P, 1], ".", color="r", ms=5, label="interior source landmark")
        a.plot(reg.g.uv[S, 0], reg.g.uv[S, 1], "s", mfc="none", mec="b", ms=7,
               label="boundary target g(q)")
        a.plot(uv[R, 0], uv[R, 1], ".", color="b", ms=5, label="boundary source landmark")
        a.set_aspect("equal")
        a.set_axis_off()
        a.set_title(title, fontsize=10)
    handles, labels = ax[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    _save(fig, path, dpi=100)

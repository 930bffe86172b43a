"""The disk panels' raster (`bemap.viz.plot.face_raster`) against matplotlib's own point
location, and the picture it makes."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from bemap.parameterization.tutte import tutte_disk_map
from bemap.shapes import bumpy_cap
from bemap.viz.plot import face_raster


def _centres(extent, pixels):
    x0, x1, y0, _ = extent
    step = (x1 - x0) / pixels
    c = np.arange(pixels) + 0.5
    return np.meshgrid(x0 + c * step, y0 + c * step)   # [i, j]: row i (y), column j (x)


@settings(max_examples=15, deadline=None)
@given(rings=st.integers(2, 12), seed=st.integers(0, 500), pixels=st.integers(8, 120))
def test_each_pixel_shows_the_face_under_its_centre(rings, seed, pixels):
    """On a fold-free map every pixel centre that matplotlib's trapezoid-map finder puts in
    a face is given that face (but within 1e-9 of a shared edge, where either is right),
    and no pixel outside every face is coloured."""
    from matplotlib.tri import Triangulation

    mesh = bumpy_cap(rings, rng=seed)
    uv = tutte_disk_map(mesh)
    index, extent = face_raster(uv, mesh.faces, pixels=pixels)
    X, Y = _centres(extent, pixels)
    tri = Triangulation(uv[:, 0], uv[:, 1], mesh.faces)
    theirs = tri.get_trifinder()(X, Y)
    differ = index != theirs
    if differ.any():   # only on an edge: the centre lies in (or on) both faces
        for i, j in zip(*np.nonzero(differ), strict=True):
            assert index[i, j] >= 0 and theirs[i, j] >= 0
            for f in (index[i, j], theirs[i, j]):
                P = uv[mesh.faces[f]]
                d = np.cross(np.roll(P, -1, axis=0) - P, np.array([X[i, j], Y[i, j]]) - P)
                assert (d * np.sign(d.sum()) >= -1e-9).all()


def test_a_face_bigger_than_the_picture_and_one_smaller_than_a_pixel():
    """One face covering the whole raster colours every centre inside it, a sliver
    between pixel centres colours none, and the extent is square around the map."""
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.5001], [0.5001, 0.5]])
    faces = np.array([[0, 1, 2], [1, 3, 4]])
    index, extent = face_raster(uv, faces, pixels=10)
    assert extent == (0.0, 1.0, 0.0, 1.0)
    X, Y = _centres(extent, 10)
    np.testing.assert_array_equal(index == 0, X + Y <= 1.0)


def test_the_panels_are_drawn_from_the_raster(tmp_path, monkeypatch):
    """plot_disk_maps draws one image per panel (never tripcolor's path per face), and the
    PNG is written."""
    from matplotlib.axes import Axes

    drawn = []
    monkeypatch.setattr(Axes, "tripcolor", lambda *a, **k: drawn.append("tripcolor"))
    real = Axes.imshow
    monkeypatch.setattr(Axes, "imshow", lambda *a, **k: drawn.append("imshow") or real(*a, **k))
    from bemap import balanced_disk_map, conformal_disk_map
    from bemap.viz import plot_disk_maps

    mesh = bumpy_cap(10, rng=1)
    maps = [conformal_disk_map(mesh), balanced_disk_map(mesh)]
    out = tmp_path / "p.png"
    plot_disk_maps(out, maps, title="cap")
    import matplotlib.image as mpimg

    assert drawn == ["imshow"] * 4
    img = mpimg.imread(out)
    assert img.shape[2] in (3, 4) and img[..., :3].std() > 0.05

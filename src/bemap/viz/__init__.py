"""Plots of disk maps and their distortion (matplotlib, imported lazily); renders and videos
(pyvista).
"""

from bemap.viz.plot import plot_disk_maps, plot_registration, plot_remesh_histograms
from bemap.viz.render import checkerboard, plot_checkerboard, plot_fusion
from bemap.viz.video import render_mp4

__all__ = ["checkerboard", "plot_checkerboard", "plot_disk_maps", "plot_fusion",
           "plot_registration", "plot_remesh_histograms", "render_mp4"]

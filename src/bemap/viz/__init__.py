"""Plots of disk maps and their distortion (matplotlib, imported lazily), and renders (pyvista)."""

from bemap.viz.plot import plot_disk_maps, plot_registration, plot_remesh_histograms
from bemap.viz.render import checkerboard, plot_checkerboard, plot_fusion

__all__ = ["checkerboard", "plot_checkerboard", "plot_disk_maps", "plot_fusion",
           "plot_registration", "plot_remesh_histograms"]

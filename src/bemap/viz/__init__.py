"""Plots of disk maps and their distortion (matplotlib, imported lazily)."""

from bemap.viz.plot import plot_disk_maps, plot_registration, plot_remesh_histograms
from bemap.viz.render import plot_fusion

__all__ = ["plot_disk_maps", "plot_fusion", "plot_registration", "plot_remesh_histograms"]

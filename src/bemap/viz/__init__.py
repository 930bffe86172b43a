"""Plots of disk maps and their distortion (matplotlib, imported lazily)."""

from bemap.viz.plot import plot_disk_maps, plot_registration, plot_remesh_histograms

__all__ = ["plot_disk_maps", "plot_registration", "plot_remesh_histograms"]

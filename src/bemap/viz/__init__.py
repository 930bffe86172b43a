"""Plots of disk maps and their distortion (matplotlib, imported lazily)."""

from bemap.viz.plot import plot_disk_maps

__all__ = ["plot_disk_maps"]

"""Distortion and quality metrics."""

from bemap.metrics.distortion import (
    angle_distortion,
    area_ratios,
    distortion_summary,
    folded_faces,
    triangle_quality,
)

__all__ = [
    "angle_distortion",
    "area_ratios",
    "distortion_summary",
    "folded_faces",
    "triangle_quality",
]

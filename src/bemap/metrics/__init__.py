"""Distortion and quality metrics."""

from bemap.metrics.distortion import (
    angle_distortion,
    area_ratios,
    distortion_summary,
    folded_faces,
    triangle_quality,
)
from bemap.metrics.islands import island_totals, match_corner_uv, score_corner_map

__all__ = [
    "angle_distortion",
    "area_ratios",
    "distortion_summary",
    "folded_faces",
    "island_totals",
    "match_corner_uv",
    "score_corner_map",
    "triangle_quality",
]

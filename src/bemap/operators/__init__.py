"""Discrete differential operators."""

from bemap.operators.geometry import (
    beltrami_coefficients,
    corner_angles,
    corner_dots,
    face_areas,
    flipped_faces,
    signed_areas,
    vertex_area_ratios,
)
from bemap.operators.laplacian import (
    assemble_laplacian,
    balanced_weights,
    cotangent_laplacian,
    cotangent_weights,
    dirichlet_energy,
    laplacian_frobenius_norm,
    stretch_weights,
)

__all__ = [
    "assemble_laplacian",
    "balanced_weights",
    "beltrami_coefficients",
    "corner_angles",
    "corner_dots",
    "cotangent_laplacian",
    "cotangent_weights",
    "dirichlet_energy",
    "face_areas",
    "flipped_faces",
    "laplacian_frobenius_norm",
    "signed_areas",
    "stretch_weights",
    "vertex_area_ratios",
]

"""Discrete differential operators."""

from bemap.mesh.topology import uniform_laplacian
from bemap.operators.geodesic import geodesic_distance
from bemap.operators.geometry import (
    angle_differences,
    beltrami_coefficients,
    corner_angles,
    corner_dots,
    count_folds,
    face_areas,
    face_frames,
    face_normals,
    facing_rotation,
    fold_faces,
    map_measures,
    signed_areas,
    vertex_area_ratios,
    vertex_normals,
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
    "angle_differences",
    "assemble_laplacian",
    "balanced_weights",
    "beltrami_coefficients",
    "corner_angles",
    "corner_dots",
    "cotangent_laplacian",
    "cotangent_weights",
    "count_folds",
    "dirichlet_energy",
    "face_areas",
    "face_frames",
    "face_normals",
    "facing_rotation",
    "fold_faces",
    "geodesic_distance",
    "laplacian_frobenius_norm",
    "map_measures",
    "signed_areas",
    "stretch_weights",
    "uniform_laplacian",
    "vertex_area_ratios",
    "vertex_normals",
]

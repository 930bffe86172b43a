"""Disk parameterizations: conformal, equiareal and balanced (BEM)."""

from bemap.parameterization._registry import (
    COMMON_OPTIONS,
    METHODS,
    BEMReport,
    DiskMap,
    GEvaluation,
    check_method_options,
    method_options,
    parameterize_disk,
    register_method,
)
from bemap.parameterization._system import DiskSystem, to_complex, to_uv
from bemap.parameterization.balanced import (
    BetaAtBoundWarning,
    balanced_disk_map,
    conformal_disk_map,
    count_folds,
    equiareal_disk_map,
    initial_disk_map,
)

__all__ = [
    "COMMON_OPTIONS",
    "METHODS",
    "BEMReport",
    "BetaAtBoundWarning",
    "DiskMap",
    "DiskSystem",
    "GEvaluation",
    "balanced_disk_map",
    "check_method_options",
    "conformal_disk_map",
    "count_folds",
    "equiareal_disk_map",
    "initial_disk_map",
    "method_options",
    "parameterize_disk",
    "register_method",
    "to_complex",
    "to_uv",
]

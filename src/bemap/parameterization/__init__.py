"""Disk parameterizations: conformal, equiareal and balanced (BEM)."""

from bemap.operators.geometry import count_folds
from bemap.parameterization._engine import initial_disk_map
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
from bemap.parameterization.maps import (
    BetaAtBoundWarning,
    balanced_disk_map,
    conformal_disk_map,
    equiareal_disk_map,
)
from bemap.parameterization.packing import DiskPacking, pack_disks
from bemap.parameterization.search import maximise_scalar
from bemap.parameterization.tutte import tutte_disk_map

__all__ = [
    "COMMON_OPTIONS",
    "METHODS",
    "BEMReport",
    "BetaAtBoundWarning",
    "DiskMap",
    "DiskPacking",
    "DiskSystem",
    "GEvaluation",
    "balanced_disk_map",
    "check_method_options",
    "conformal_disk_map",
    "count_folds",
    "equiareal_disk_map",
    "initial_disk_map",
    "maximise_scalar",
    "method_options",
    "pack_disks",
    "parameterize_disk",
    "register_method",
    "to_complex",
    "to_uv",
    "tutte_disk_map",
]

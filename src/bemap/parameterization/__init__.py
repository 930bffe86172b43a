"""Disk parameterizations: conformal, equiareal and balanced (BEM).

The maps, their registry and island packing; the blocks they are built of (the disk
systems, the initial map, the beta* search) are in `bemap.parameterization.kernels`.
"""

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
from bemap.parameterization.maps import (
    BetaAtBoundWarning,
    balanced_disk_map,
    conformal_disk_map,
    equiareal_disk_map,
)
from bemap.parameterization.packing import DiskPacking, pack_disks
from bemap.parameterization.tutte import tutte_disk_map

__all__ = [
    "COMMON_OPTIONS",
    "METHODS",
    "BEMReport",
    "BetaAtBoundWarning",
    "DiskMap",
    "DiskPacking",
    "GEvaluation",
    "balanced_disk_map",
    "check_method_options",
    "conformal_disk_map",
    "equiareal_disk_map",
    "method_options",
    "pack_disks",
    "parameterize_disk",
    "register_method",
    "tutte_disk_map",
]

"""What the commands do, written once: ``bemap param``, ``remesh``, ``register`` and ``batch``.

The command line and the batch run these same functions, so a mesh filled, mapped or
registered by either gives the same outputs and the same report keys
(``docs/formats.md``). Each job takes a user's mesh as read and returns what is
written: the input's own vertices and faces, in order, whatever was filled to
compute it.
"""

from bemap.jobs.holes import fill_report, prepare_holes
from bemap.jobs.islands import IslandsJob, islands_job
from bemap.jobs.param import ParamJob, map_report, param_job
from bemap.jobs.register import RegisterJob, register_job
from bemap.jobs.remesh import RemeshJob, remesh_job
from bemap.jobs.repairs import RepairedInput, Repairs, repair_mesh

__all__ = ["IslandsJob", "ParamJob", "RegisterJob", "RemeshJob", "RepairedInput", "Repairs",
           "fill_report", "islands_job", "map_report", "param_job", "prepare_holes",
           "register_job", "remesh_job", "repair_mesh"]

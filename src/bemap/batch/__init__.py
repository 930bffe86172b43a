"""Many meshes on many machines: one bemap task over a collection, on Dask distributed."""

from bemap.batch.runner import MANIFEST, BatchSummary, collect_inputs, load_results, run_batch
from bemap.batch.tasks import TASKS, TaskSpec, execute, file_sha256, safe_name

__all__ = ["MANIFEST", "TASKS", "BatchSummary", "TaskSpec", "collect_inputs", "execute",
           "file_sha256", "load_results", "run_batch", "safe_name"]

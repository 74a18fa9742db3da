"""Many inputs or many runs on one engine (serial, or Dask distributed), resumable, with one
summary table.

* :mod:`~depthnav.batch.engine` - :class:`Engine` (serial / local Dask cluster / scheduler
  address) and :func:`run_batch` (manifest, fault isolation, atomic per-task outputs);
* :mod:`~depthnav.batch.tasks` - the task registry (scan, calibrate, cliff);
* :mod:`~depthnav.batch.inputs` - bags, folders and globs -> named inputs;
* :mod:`~depthnav.batch.summary` - the summary table;
* :mod:`~depthnav.batch.experiment` - navigation experiments over seeds and sweeps.

Dask is an optional extra (``pip install 'depthnav[batch]'``), imported only by the engine
when a cluster is asked for.
"""

from depthnav.batch.engine import BatchResult, Engine, ItemOutcome, run_batch
from depthnav.batch.errors import BatchError, SchedulerError
from depthnav.batch.inputs import BatchItem, expand_inputs, name_items
from depthnav.batch.tasks import TASKS, BatchTask

__all__ = [
    "TASKS",
    "BatchError",
    "BatchItem",
    "BatchResult",
    "BatchTask",
    "Engine",
    "ItemOutcome",
    "SchedulerError",
    "expand_inputs",
    "name_items",
    "run_batch",
]

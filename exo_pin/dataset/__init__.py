"""The training set of Fig 9: closed-loop CTC runs over Table 2's grid, kept whole in Zarr.

For every reference motion (Table 2's ten speeds in both modes, Fig 10; optionally the
gait-speed family) and every subject (Table 2's five heights x eleven weights) a computed
torque controller (eq 44 with friction compensation) drives the subject's leg, and the desired
motion (the 23 inputs of :mod:`exo_pin.features`) is recorded with the controller's seven
torques at the control rate. The paper recorded 43,560,880 samples and downsampled tenfold;
here every sample is kept unless ``downsample`` says otherwise.

One module per concern, data flowing one way:

* :mod:`.plan` — :class:`GenerationConfig`, the motions and subjects, every run's rows, the pieces of work.
* :mod:`.estimate` — a data set's size counted from its configuration; what cannot fit the machine is refused.
* :mod:`.worker` — one task (a motion x a block of subjects), or a piece of one, computed on a worker.
* :mod:`.store` — the Zarr writer and the split; :mod:`.reader` — :class:`Dataset`, the one reader (rows, splits,
  shuffled blocks, ranges) that training uses. It imports no controller.
* :mod:`.integrity` and :mod:`.chunks` — whether a store is whole (on open, on read, on resume) and its files.
* :mod:`.run` — :func:`generate`: local processes or a Dask cluster, resumable piece by piece.
* :mod:`.stats` — the paper's input-output correlation table.

``generate`` and ``compute_task`` are loaded on first use, so reading a store does not import
the controllers.
"""

from __future__ import annotations

from .plan import GenerationConfig, Motion, Plan, Task, config_hash, make_plan
from .reader import Dataset, open_dataset
from .stats import correlation_from_moments, correlation_table
from .store import SPLITS, is_store, split_of

__all__ = ["GenerationConfig", "Motion", "Plan", "Task", "make_plan", "config_hash", "Dataset", "open_dataset",
           "is_store", "split_of", "SPLITS", "correlation_from_moments", "correlation_table", "generate",
           "compute_task"]


def __getattr__(name: str):
    if name == "generate":
        from .run import generate

        return generate
    if name == "compute_task":
        from .worker import compute_task

        return compute_task
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

"""Pieces of work stepped together: how :func:`~exo_pin.dataset.run.generate` groups its pieces into batches.

A piece (:meth:`~exo_pin.dataset.plan.Plan.pieces`) stays the unit that is written and marked done;
a batch is the unit a worker computes (:func:`~exo_pin.dataset.worker.compute_tasks`): the
closed loops of all its pieces advance in one state, one step at a time
(:func:`exo_pin.sim.lockstep.ctc_lockstep`), so the Python cost of a step is paid once for all their
robots. A piece's labels are the same bits in any batch (tested), so the grouping changes the
speed only: a rerun after an interruption, whatever batches it makes, writes the bytes of an
uninterrupted run.

:func:`batches` groups pieces of similar length (a batch runs until its longest piece ends, and
the robots of a finished piece leave the state), at most :data:`BATCH_SAMPLES` control steps a
batch (an interruption costs at most one batch per worker), and smaller towards the end of the
work (guided scheduling: each batch at most the work left over twice the workers, so the last
batches are short and the workers finish together).
"""

from __future__ import annotations

from collections.abc import Sequence

from .plan import PIECE_SAMPLES, Plan, Task

__all__ = ["BATCH_SAMPLES", "batches", "batch_label"]

BATCH_SAMPLES = PIECE_SAMPLES
"""Control steps (robots x steps) per batch at most, unless one piece holds more: under a minute of one
core at the lockstep's rate (about 200,000 steps/s for 55 legs on this project's 2-core machine). Short
pieces share a batch; twice this held the throughput within noise and nearly doubled the memory a
worker holds (``reproduce paper``'s evaluation sets: 9.7 GiB estimated against 5.3)."""


def batches(pieces: Sequence[Task], plan: Plan, workers: int, max_samples: int | None = None) -> list[list[Task]]:
    """Group ``pieces`` into batches for ``workers`` workers, the longest batches first.

    Pieces are taken longest first (control steps per run); each batch takes the next pieces
    while it holds at most ``max_samples`` steps and at most the steps left over twice the
    workers (a batch always holds one piece).

    Parameters
    ----------
    pieces : sequence of Task
        The pieces to compute (:meth:`~exo_pin.dataset.plan.Plan.pieces`, or those not done).
    plan : Plan
        Their plan.
    workers : int
        Workers computing them.
    max_samples : int, optional
        Control steps per batch at most (default :data:`BATCH_SAMPLES`, read when called).

    Returns
    -------
    list of list of Task
        Every piece exactly once.
    """
    limit = max(int(BATCH_SAMPLES if max_samples is None else max_samples), 1)
    share = 2 * max(int(workers), 1)
    order = sorted(pieces, key=lambda t: (-plan.task_samples(t) // max(len(t.subjects), 1), -plan.task_samples(t)))
    left = sum(plan.task_samples(t) for t in order)
    out: list[list[Task]] = []
    current: list[Task] = []
    room = 0
    for task in order:
        size = plan.task_samples(task)
        if current and size > room:
            out.append(current)
            current = []
        if not current:
            room = min(limit, max(-(-left // share), 1))
        current.append(task)
        room -= size
        left -= size
    if current:
        out.append(current)
    return out


def batch_label(batch: Sequence[Task]) -> str:
    """How messages name a batch.

    Parameters
    ----------
    batch : sequence of Task
        A batch (:func:`batches`).

    Returns
    -------
    str
        Its first piece's motion, and how many more motions it holds.
    """
    motions = list(dict.fromkeys(t.motion.label for t in batch))
    more = len(motions) - 1
    return motions[0] + (f" (and {more} more motion{'s' if more > 1 else ''} beside it)" if more else "")

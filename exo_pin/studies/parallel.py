"""The studies' closed-loop runs on every core: one run a job, forked workers, results in order.

A study's runs are independent (each builds its controller and plant, and a plant's noise has
its own seed), so they spread over processes without changing a number: the same run gives
the same bytes in any worker. The jobs live in the parent; the workers are forked after the
jobs are made (they inherit them, nothing is pickled but the result), one per core at most and
one per job. Where ``fork`` is not available (Windows) or one worker is asked for, the jobs run
in this process, one after the other.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Sequence
from typing import Any

from ..util.budget import cores, exit_with_parent

__all__ = ["run_jobs", "study_workers"]

_JOBS: Sequence[Callable[[], Any]] = ()


def study_workers(workers: int | None, jobs: int) -> int:
    """Worker processes for ``jobs`` runs: ``workers`` (default: ``$EXO_PIN_WORKERS``, else every core
    this process may use), at most one per job.

    Parameters
    ----------
    workers : int, optional
        Asked for.
    jobs : int
        Runs to do.

    Returns
    -------
    int
    """
    if workers is None:
        env = os.environ.get("EXO_PIN_WORKERS", "")
        workers = int(env) if env.isdigit() and int(env) > 0 else cores()
    return max(1, min(int(workers), jobs))


def _run(i: int):
    return _JOBS[i]()


def _orphan_guard(parent: int) -> None:  # pragma: no cover - runs in the workers
    """A worker ends when its parent does (an interrupted study leaves no processes behind)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the parent, which stops the pool
    exit_with_parent(parent)


def run_jobs(jobs: Sequence[Callable[[], Any]], workers: int | None = None,
             on_result: Callable[[int], None] | None = None) -> list:
    """``[job() for job in jobs]``, over forked worker processes.

    Parameters
    ----------
    jobs : sequence of callable
        Zero-argument functions (closures are fine: the workers inherit them); each result must pickle.
    workers : int, optional
        Processes (:func:`study_workers`).
    on_result : callable, optional
        Called with each job's index as its result arrives (a progress bar's update), in order.

    Returns
    -------
    list
        The results, in the jobs' order. A job's exception is raised here.
    """
    global _JOBS
    import multiprocessing as mp

    n = study_workers(workers, len(jobs))
    if n == 1 or "fork" not in mp.get_all_start_methods():
        out = []
        for i, job in enumerate(jobs):
            out.append(job())
            if on_result is not None:
                on_result(i)
        return out
    _JOBS = jobs
    try:
        with mp.get_context("fork").Pool(n, initializer=_orphan_guard, initargs=(os.getpid(),)) as pool:
            out = []
            for i, res in enumerate(pool.imap(_run, range(len(jobs)), chunksize=1)):
                out.append(res)
                if on_result is not None:
                    on_result(i)
            return out
    finally:
        _JOBS = ()

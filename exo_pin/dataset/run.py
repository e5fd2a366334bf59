"""``generate``: plan the data set, run its tasks on local processes or a Dask cluster, write the store.

Only the calling process writes the store; workers compute (:func:`.worker.compute_task`).
Longest tasks go first for balance; a rerun after an interruption computes exactly the tasks
not marked done (deterministically, so the result is bit-identical to an uninterrupted run).
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np

from ..errors import ExoPinError
from ..paper import PAPER_SAMPLES
from .plan import GenerationConfig, Plan, Task, make_plan
from .stats import correlation_from_moments
from .store import check_new_store, create_store, is_store, open_for_resume, write_task
from .worker import compute_task

__all__ = ["generate"]


def _exit_with_parent(parent: int) -> None:
    """Worker initializer: end this worker when the process that started it is gone.

    A SIGKILLed ``generate`` cannot shut its pool down, and a forked worker waiting for its next
    task would wait forever (it holds its own copy of the queue's pipe, so it never reads EOF).
    On Linux the kernel sends SIGTERM at the parent's death (``PR_SET_PDEATHSIG``); everywhere a
    daemon thread also checks the parent once a second.
    """
    import signal
    import threading

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # died before we got here
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exo_pin-parent-watch", daemon=True).start()


def _executor(scheduler: str | None, workers: int | None):
    if scheduler:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - distributed is a dependency
            raise ExoPinError("scheduler: needs the 'distributed' package") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ExoPinError(f"scheduler: cannot reach {scheduler}: {exc}") from None
        return client, client.submit
    import multiprocessing as mp

    # fork: workers need no re-import of the caller's script (spawn would demand a __main__
    # guard of every user script); they never touch the store, only compute.
    method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
    pool = ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=mp.get_context(method),
                               initializer=_exit_with_parent, initargs=(os.getpid(),))
    return pool, pool.submit


def _dask_wait(pending: dict) -> tuple[list, list]:
    from distributed import wait as dwait

    res = dwait(list(pending), return_when="FIRST_COMPLETED")
    return list(res.done), list(res.not_done)


def generate(config: GenerationConfig, output: str | Path, *, scheduler: str | None = None,
             workers: int | None = None, progress: bool = True,
             on_task: Callable[[int, int], None] | None = None) -> dict:
    """Generate (or resume) the data set ``config`` into the Zarr store ``output``.

    Parameters
    ----------
    config : GenerationConfig
        The grid and settings.
    output : str or Path
        Store path; an existing store of the same configuration is resumed.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); default: local processes.
    workers : int, optional
        Local worker processes (default: all cores).
    progress : bool, optional
        Show a progress bar on stderr.
    on_task : callable, optional
        Called after each written task with (tasks done, tasks total).

    Returns
    -------
    dict
        A summary: ``rows``, ``runs``, ``runs_done``, ``complete``, ``seconds``,
        ``rows_computed``, ``samples_per_s`` and, once complete, the worst tracking error per
        joint (``max_tracking_error_deg``), the labels' distance from the ideal inverse dynamics
        and the diverged runs.

    Raises
    ------
    ExoPinError
        ``output`` holds something else or a data set of another configuration, or the
        scheduler cannot be reached.
    """
    path = Path(output)
    plan = make_plan(config)
    created = False
    if is_store(path):
        root = open_for_resume(path, config)
    else:
        check_new_store(path)
        root, created = create_store(path, config, plan), True
    try:
        return _generate(root, path, plan, scheduler, workers, progress, on_task)
    except BaseException:
        # A store we made and never wrote to is removed (an unreachable scheduler, a Ctrl-C
        # before the first task): nothing of the user's is in it, and nothing to resume.
        if created and not root["run_done"][:].any():
            shutil.rmtree(path, ignore_errors=True)
        raise


def _generate(root, path: Path, plan: Plan, scheduler, workers, progress, on_task) -> dict:
    done = root["run_done"][:]
    todo = [t for t in plan.tasks if not done[t.first_run:t.first_run + len(t.subjects)].all()]
    rows_todo = sum(plan.task_rows(t) for t in todo)
    todo.sort(key=lambda t: -plan.task_rows(t))  # longest first: better balance across workers
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=plan.n_rows, initial=plan.n_rows - rows_todo, unit="sample", unit_scale=True,
                   desc="generate", file=sys.stderr, smoothing=0.05)
    n_done = len(plan.tasks) - len(todo)
    if todo:
        executor, submit = _executor(scheduler, workers)
        try:
            pending: dict[Future, Task] = {}
            queue = list(todo)
            limit = 2 * (workers or os.cpu_count() or 1) if scheduler is None else len(queue)
            while queue or pending:
                while queue and len(pending) < limit:
                    task = queue.pop(0)
                    pending[submit(compute_task, task)] = task
                finished, _ = wait(list(pending), return_when=FIRST_COMPLETED) if scheduler is None else _dask_wait(pending)
                for fut in finished:
                    task = pending.pop(fut)
                    res = fut.result()
                    write_task(root, plan, task, res)
                    n_done += 1
                    if bar is not None:
                        bar.update(plan.task_rows(task))
                    if on_task is not None:
                        on_task(n_done, len(plan.tasks))
        except BaseException:
            # Ctrl-C or an error: stop the workers now rather than wait for their tasks; what is
            # written stays written, and a rerun resumes from it.
            if scheduler is None:
                for proc in list(getattr(executor, "_processes", {}).values()):
                    proc.terminate()
            raise
        finally:
            if scheduler is None:
                executor.shutdown(wait=False, cancel_futures=True)
            else:
                executor.close()
    if bar is not None:
        bar.close()
    elapsed = time.perf_counter() - t0
    summary = _finish(root, plan)
    summary.update({"seconds": elapsed, "rows_computed": rows_todo,
                    "samples_per_s": rows_todo / elapsed if elapsed > 0 and rows_todo else None})
    return summary


def _finish(root, plan: Plan) -> dict:
    """Summaries over every run, and the correlation table, once every run is done."""
    done = root["run_done"][:]
    complete = bool(done.all())
    summary = {
        "rows": plan.n_rows,
        "runs": int(done.size),
        "runs_done": int(done.sum()),
        "paper_samples": PAPER_SAMPLES,
        "complete": complete,
    }
    if complete:
        err = root["run_max_error_deg"][:]
        summary["max_tracking_error_deg"] = np.nanmax(err.astype(np.float64), axis=0).round(6).tolist()
        summary["labels_minus_ideal_rms_nm"] = (
            np.nanmax(root["run_labels_minus_ideal_rms_nm"][:].astype(np.float64), axis=0).round(6).tolist())
        summary["diverged_runs"] = int(root["run_diverged"][:].sum())
        corr = correlation_from_moments(root["run_moments"][:].sum(axis=0))
        # JSON has no NaN: an undefined r (a constant column) is stored as null.
        corr_json = [[None if not np.isfinite(v) else float(v) for v in row] for row in corr]
        root.attrs.update({"complete": True, "correlation": corr_json, "summary": summary})
    return summary

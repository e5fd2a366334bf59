"""``generate``: plan the data set, run its pieces on local processes or a Dask cluster, write the store.

Only the calling process writes the store; workers compute (:func:`.worker.compute_tasks`). The
work is cut into pieces of at most :data:`~exo_pin.dataset.plan.PIECE_SAMPLES` control steps
(:meth:`~exo_pin.dataset.plan.Plan.pieces`), the pieces grouped into batches of at most
:data:`~exo_pin.dataset.lockstep.BATCH_SAMPLES` (:func:`~exo_pin.dataset.lockstep.batches`), each
batch's closed loops stepped together on a worker and each of its pieces committed as the batch
arrives, so an interruption costs at most one batch per worker. Longest batches go first for
balance; a rerun after an interruption checks the store (:mod:`.integrity`), computes again the
runs of any damaged chunk, and computes exactly the pieces not marked done (deterministically,
and a piece's labels do not depend on its batch, so the result is bit-identical to an
uninterrupted run). A store this call created and that holds no finished run
when it fails is removed, entry by entry (never a folder the user made, nor what it holds).
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from ..errors import ExoPinError, RunFailed
from ..paper import PAPER_SAMPLES
from ..util.budget import cores, exit_with_parent
from ..util.writing import write_error
from .estimate import check_fits
from .lock import folder_lock
from .lockstep import batch_label, batches
from .plan import GenerationConfig, Plan, Task, make_plan
from .stats import correlation_from_moments
from .store import OWN_ENTRIES, check_target, create_store, is_store, open_for_resume, write_task
from .worker import compute_tasks

__all__ = ["generate", "cores", "worker_count"]


def worker_count(workers: int | None, pieces: int) -> int:
    """Local worker processes for ``pieces`` pieces of work: ``workers`` (default all cores), at most
    one per core and one per piece; a request beyond that is said once on stderr.

    Parameters
    ----------
    workers : int, optional
        Asked for.
    pieces : int
        Pieces of work left.

    Returns
    -------
    int
        At least 1.
    """
    n = max(1, min(workers or cores(), cores(), pieces))
    if workers is not None and workers > n:
        print(f"exo-pin: warning: --workers {workers}: using {n} worker process{'es' if n > 1 else ''} (one per core "
              f"at most, {cores()} here, and per piece of work left, {pieces})", file=sys.stderr)
    return n


def _executor(scheduler: str | None, workers: int):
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
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context(method),
                               initializer=exit_with_parent, initargs=(os.getpid(),))
    return pool, pool.submit


def _dask_workers(client, default: int) -> int:
    """The threads of a Dask cluster (``default`` where it does not say)."""
    try:
        return max(sum(client.nthreads().values()), 1)
    except Exception:  # an older or a mocked client: one batch per piece
        return default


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
        Store path; an existing store of the same configuration is checked, repaired where a
        chunk is damaged (its runs computed again) and resumed.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); default: local processes.
    workers : int, optional
        Local worker processes (default: all cores; never more than the cores or the pieces left).
    progress : bool, optional
        Show a progress bar on stderr.
    on_task : callable, optional
        Called after each written piece with (pieces done, pieces in all).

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
        ``output`` is being written by another process (its lock, :mod:`.lock`), holds something
        else, a data set of another configuration or a damaged one
        whose runs cannot be told apart; the scheduler cannot be reached; the data set cannot fit
        the machine (:class:`~exo_pin.errors.ResourceError`, before any work); the file system
        refused a write (:class:`~exo_pin.errors.WriteError`: the finished runs are kept).
    RunFailed
        A worker process died (killed, or out of memory): the finished runs are kept.
    """
    path = Path(output)
    check_fits(config, workers or cores(), path)
    with folder_lock(path, "output"):  # one writer: a second generate into this store is refused in one line
        return _generate_locked(config, path, scheduler, workers, progress, on_task)


def _generate_locked(config: GenerationConfig, path: Path, scheduler, workers, progress, on_task) -> dict:
    """:func:`generate` once it holds the store's lock."""
    existed = path.exists()
    resumed = check_target(path, config)  # reads only: a refusal changes nothing
    plan = make_plan(config)
    try:
        root = open_for_resume(path, config, plan) if resumed else create_store(path, config, plan)
    except BaseException as exc:
        if not resumed:
            _remove_own(path, made_folder=not existed)
        err = _as_write_error(exc, path, _store_runs_done(path) if resumed else 0, len(plan.lengths))
        if err is not None:
            raise err from None
        raise
    try:
        return _generate(root, path, plan, scheduler, workers, progress, on_task)
    except BaseException as exc:
        done = _runs_done(root)
        # A store made by this call that holds no finished run has nothing to resume: removed,
        # entry by entry (a folder the user made stays, with whatever else it holds).
        if not resumed and done == 0:
            _remove_own(path, made_folder=not existed)
        err = _as_write_error(exc, path, done, len(plan.lengths))
        if err is not None:
            raise err from None
        raise


def _runs_done(root) -> int:
    try:
        return int(root["run_done"][:].sum())
    except Exception:  # the store cannot be read back: nothing to count on
        return 0


def _store_runs_done(path: Path) -> int:
    try:
        import zarr

        return _runs_done(zarr.open_group(str(path), mode="r"))
    except Exception:  # unreadable: nothing to count on
        return 0


def _as_write_error(exc: BaseException, path: Path, done: int, runs: int):
    """A file-system refusal as one line naming the store and what is kept (read back from the folder);
    None for anything else."""
    if not isinstance(exc, OSError):
        return None
    err = write_error(exc, path)
    if err is None:
        return None
    if done:
        kept = f"{done} of {runs} runs are kept in {path}: run the same command to resume once it can be written"
    elif is_store(path):
        kept = f"{path} holds no finished run yet: run the same command once it can be written"
    else:
        kept = "nothing was kept"
    return type(err)(f"output: cannot write {path}: {exc.strerror or exc}; {kept}", path=path)


def _remove_own(path: Path, made_folder: bool) -> None:
    """Remove what :func:`~exo_pin.dataset.store.create_store` put in ``path``, and ``path`` if this call made it."""
    for name in OWN_ENTRIES:
        entry = path / name
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            try:
                entry.unlink()
            except OSError:
                pass
    if made_folder:
        try:
            path.rmdir()  # only if empty: what someone else put there stays
        except OSError:
            pass


def _todo(root, plan: Plan) -> list[Task]:
    """The pieces with a run not done, longest first (better balance across workers)."""
    done = root["run_done"][:]
    todo = [t for t in plan.pieces() if not done[t.first_run:t.first_run + len(t.subjects)].all()]
    todo.sort(key=lambda t: -plan.task_samples(t))
    return todo


def _result(fut, batch: list[Task], path: Path, done: int, runs: int):
    """A batch's results; a worker's death or failure as one line that says what is kept."""
    kept = f"{done} of {runs} runs are kept in {path}: run the same command to resume"
    label = batch_label(batch)
    try:
        return fut.result()
    except BrokenProcessPool:
        raise RunFailed(f"generate: a worker process died computing {label} (killed, or out of "
                        f"memory); {kept}") from None
    except MemoryError:
        raise RunFailed(f"generate: a worker ran out of memory computing {label}; {kept}") from None
    except OSError as exc:
        err = write_error(exc)
        if err is None:
            raise
        raise type(err)(f"generate: a worker could not write {exc.filename or 'a file'} ({exc.strerror or exc}) "
                        f"computing {label}; {kept}", path=exc.filename) from None


def _generate(root, path: Path, plan: Plan, scheduler, workers, progress, on_task) -> dict:
    todo = _todo(root, plan)
    n_pieces = len(plan.pieces())
    rows_todo = sum(plan.task_rows(t) for t in todo)
    runs_done = _runs_done(root)
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=plan.n_rows, initial=plan.n_rows - rows_todo, unit="sample", unit_scale=True,
                   desc="generate", file=sys.stderr, smoothing=0.05)
    n_done = n_pieces - len(todo)
    if todo:
        n_workers = worker_count(workers, len(todo)) if scheduler is None else len(todo)
        executor, submit = _executor(scheduler, n_workers)
        try:
            pending: dict[Future, list[Task]] = {}
            queue = batches(todo, plan, n_workers if scheduler is None else _dask_workers(executor, len(todo)))
            limit = 2 * n_workers if scheduler is None else len(queue)
            while queue or pending:
                while queue and len(pending) < limit:
                    batch = queue.pop(0)
                    pending[submit(compute_tasks, batch)] = batch
                finished, _ = wait(list(pending), return_when=FIRST_COMPLETED) if scheduler is None else _dask_wait(pending)
                for fut in finished:
                    batch = pending.pop(fut)
                    results = _result(fut, batch, path, runs_done, len(plan.lengths))
                    for task, res in zip(batch, results):
                        write_task(root, plan, task, res)
                        n_done += 1
                        runs_done += len(task.subjects)
                        if bar is not None:
                            bar.update(plan.task_rows(task))
                        if on_task is not None:
                            on_task(n_done, n_pieces)
        except BaseException:
            # Ctrl-C or an error: stop the workers now rather than wait for their pieces; what is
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
        root.update_attributes({"complete": True, "correlation": corr_json, "summary": summary})  # one write
    return summary

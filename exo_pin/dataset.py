"""The training set of Fig 9: closed-loop CTC runs over Table 2's grid, kept whole in Zarr.

For every reference motion (Table 2's ten speeds in both modes, Fig 10; optionally the
gait-speed family) and every subject (Table 2's five heights x eleven weights) a computed
torque controller (eq 44 with friction compensation, :mod:`exo_pin.controllers.ctc`) drives the
subject's leg and the desired motion (23 inputs: q_d, qd_d, qdd_d of the seven joints in SI,
height_m, mass_kg) is recorded with the controller's seven torques at the control rate. The
paper recorded 43,560,880 samples and downsampled tenfold; here every sample is kept unless
``downsample`` says otherwise.

Store (``zarr`` v3, one group): float32 ``inputs`` (N x 23) and ``torques`` (N x 7), int32
``run`` (N), row-aligned, chunked and compressed; per-run tables (``run_*``: motion, subject,
row offset and length, done flag, tracking error, distance of the labels from the ideal
inverse dynamics, moments for the correlation table); the configuration and provenance in the
attributes.

Resumable by construction: every run has a fixed row range, decided before any work, and work
is done in tasks (one motion x a block of subjects) whose rows are written, then marked done.
zarr's local store replaces each chunk file atomically, so a kill leaves every chunk either as
it was or as it became; rows of runs not marked done are never served by :func:`open_dataset`,
and a rerun recomputes exactly the tasks that are not done (deterministically, so the result
is bit-identical to an uninterrupted run).

Scale: a task steps all its subjects at once through one Pinocchio model
(:class:`~exo_pin.batch.RobotStack`); tasks run on all local cores (processes) or on a Dask
cluster (``scheduler``). Only the calling process writes the store.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from . import __version__
from .controllers.ctc import DEFAULT_KP, DEFAULT_KV
from .motions import MODES, TABLE2_SPEEDS_DEG_S, gait_motion, paper_motion
from .resources import JOINT_NAMES
from .subject import Subject
from .trajectory import Trajectory

__all__ = [
    "PAPER_SAMPLES",
    "TABLE2_HEIGHTS_IN",
    "TABLE2_WEIGHTS_LB",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "Motion",
    "GenerationConfig",
    "generate",
    "open_dataset",
    "Dataset",
    "correlation_table",
    "compute_task",
]

PAPER_SAMPLES = 43_560_880
"""Samples the paper recorded over its grid (before its tenfold downsampling)."""
TABLE2_HEIGHTS_IN: tuple[float, ...] = (50.0, 55.0, 60.0, 70.0, 75.0)
TABLE2_WEIGHTS_LB: tuple[float, ...] = tuple(float(w) for w in range(150, 251, 10))
INPUT_NAMES: tuple[str, ...] = tuple(
    [f"q{j}_d" for j in range(1, 8)] + [f"qd{j}_d" for j in range(1, 8)] + [f"qdd{j}_d" for j in range(1, 8)]
    + ["height_m", "mass_kg"]
)
OUTPUT_NAMES: tuple[str, ...] = tuple(f"tau{j}" for j in range(1, 8))
LABELS = ("ctc", "ideal")
_CHUNK_ROWS = 1 << 16


@dataclass(frozen=True)
class Motion:
    """A reference motion: a paper mode at a speed, or a gait-family motion by seed."""

    mode: str
    speed_deg_s: float = 0.0
    seed: int = 0
    duration_s: float = 0.0

    def build(self, rate_hz: float) -> Trajectory:
        if self.mode == "gait":
            return gait_motion(self.seed, self.duration_s, rate_hz)
        return paper_motion(self.mode, self.speed_deg_s, rate_hz)

    @property
    def label(self) -> str:
        return f"gait seed {self.seed}" if self.mode == "gait" else f"{self.mode} {self.speed_deg_s:g} deg/s"


@dataclass(frozen=True)
class GenerationConfig:
    """What to generate. The defaults are the paper's grid (Table 2, both modes) at 1 kHz.

    Attributes:
        speeds_deg_s, heights_in, weights_lb, modes: the grid (Table 2).
        gait_motions: number of gait-family motions added per subject (0 = the paper's set).
        gait_duration_s: length of each gait motion.
        seed: seed of the gait family (motion i uses ``seed + i``).
        rate_hz: control (and recording) rate.
        labels: ``ctc`` (the controller's torques, the paper's) or ``ideal`` (rnea(q_d, qd_d,
            qdd_d) + friction(qd_d), open loop).
        downsample: keep every n-th sample of each run.
        coefficients: anthropometric coefficient set.
        kp, kv: CTC gains (acceleration units).
        subjects_per_task: subjects stepped together in one task.
    """

    speeds_deg_s: tuple[float, ...] = TABLE2_SPEEDS_DEG_S
    heights_in: tuple[float, ...] = TABLE2_HEIGHTS_IN
    weights_lb: tuple[float, ...] = TABLE2_WEIGHTS_LB
    modes: tuple[str, ...] = MODES
    gait_motions: int = 0
    gait_duration_s: float = 10.0
    seed: int = 0
    rate_hz: float = 1000.0
    labels: str = "ctc"
    downsample: int = 1
    coefficients: str = "paper"
    kp: float = DEFAULT_KP
    kv: float = DEFAULT_KV
    subjects_per_task: int = 55

    def __post_init__(self) -> None:
        for key in ("speeds_deg_s", "heights_in", "weights_lb", "modes"):
            object.__setattr__(self, key, tuple(getattr(self, key)))
        bad = [m for m in self.modes if m not in MODES]
        if bad:
            raise ValueError(f"modes: unknown mode(s) {', '.join(bad)}; expected {', '.join(MODES)}")
        if any(not (s > 0 and math.isfinite(s)) for s in self.speeds_deg_s):
            raise ValueError("speeds_deg_s: speeds must be positive")
        for h in self.heights_in:
            Subject.from_imperial(h, 170.0)
        for w in self.weights_lb:
            Subject.from_imperial(70.0, w)
        if self.labels not in LABELS:
            raise ValueError(f"labels: expected one of {', '.join(LABELS)}, got {self.labels!r}")
        if int(self.downsample) != self.downsample or self.downsample < 1:
            raise ValueError(f"downsample: must be a whole number >= 1, got {self.downsample!r}")
        if self.gait_motions < 0 or self.subjects_per_task < 1 or not self.rate_hz > 0:
            raise ValueError("gait_motions, subjects_per_task, rate_hz: out of range")
        if not self.motions() or not self.subjects():
            raise ValueError("the grid is empty: give at least one speed and mode (or gait motions), height and weight")

    @classmethod
    def paper(cls, **overrides) -> "GenerationConfig":
        """Table 2's grid: 10 speeds x 5 heights x 11 weights x 2 modes = 1,100 runs."""
        return cls(**overrides)

    def motions(self) -> list[Motion]:
        out = [Motion(m, float(s)) for m in self.modes for s in self.speeds_deg_s]
        out += [Motion("gait", seed=self.seed + i, duration_s=self.gait_duration_s) for i in range(self.gait_motions)]
        return out

    def subjects(self) -> list[tuple[float, float]]:
        return [(float(h), float(w)) for h in self.heights_in for w in self.weights_lb]

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))


@dataclass(frozen=True)
class Task:
    """One motion for a block of subjects; its runs occupy consecutive rows."""

    index: int
    motion: Motion
    subjects: tuple[tuple[float, float], ...]
    first_run: int
    config: GenerationConfig


@dataclass
class TaskResult:
    index: int
    reference: NDArray[np.float32]    # (n, 21): q_d, qd_d, qdd_d, shared by the task's runs
    subjects: NDArray[np.float32]     # (K, 2): height_m, mass_kg
    torques: NDArray[np.float32]      # (n, K, 7)
    max_error_deg: NDArray[np.float32]  # (K, 7)
    ideal_rms_nm: NDArray[np.float32]   # (K, 7)
    moments: NDArray[np.float64]      # (K, 31, 31)
    diverged: NDArray[np.bool_]
    seconds: float = 0.0


@dataclass
class Plan:
    runs_motion: list[int]
    runs_subject: list[int]
    offsets: NDArray[np.int64]
    lengths: NDArray[np.int64]
    tasks: list[Task] = field(default_factory=list)

    @property
    def n_rows(self) -> int:
        return int(self.lengths.sum())


def make_plan(config: GenerationConfig) -> Plan:
    """Fix every run's rows before any work: motion-major, subjects in Table 2 order."""
    motions, subjects = config.motions(), config.subjects()
    lengths_per_motion = [-(-m.build(config.rate_hz).n // config.downsample) for m in motions]
    runs_motion, runs_subject, lengths, tasks = [], [], [], []
    step = config.subjects_per_task
    for mi, motion in enumerate(motions):
        for s0 in range(0, len(subjects), step):
            block = tuple(subjects[s0:s0 + step])
            tasks.append(Task(len(tasks), motion, block, len(runs_motion), config))
            for si in range(s0, s0 + len(block)):
                runs_motion.append(mi)
                runs_subject.append(si)
                lengths.append(lengths_per_motion[mi])
    lengths = np.array(lengths, dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return Plan(runs_motion, runs_subject, offsets, lengths, tasks)


# ---------------------------------------------------------------- worker side
_STACKS: dict = {}


def _stack(subjects: tuple[tuple[float, float], ...], coefficients: str):
    from .batch import RobotStack
    from .model import load_subject

    key = (subjects, coefficients)
    if key not in _STACKS:
        if len(_STACKS) >= 4:
            _STACKS.pop(next(iter(_STACKS)))
        _STACKS[key] = RobotStack([load_subject(Subject.from_imperial(h, w), coefficients, geometry=False)
                                   for h, w in subjects])
    return _STACKS[key]


def compute_task(task: Task) -> TaskResult:
    """Run one task (a worker's job): all its subjects along its motion, then summarise."""
    from .batch import ctc_batch, ideal_torques_batch

    t0 = time.perf_counter()
    cfg = task.config
    stack = _stack(task.subjects, cfg.coefficients)
    traj = task.motion.build(cfg.rate_hz)
    K, ds = stack.k, cfg.downsample
    if cfg.labels == "ctc":
        run = ctc_batch(stack, traj, cfg.kp, cfg.kv, dtype=np.float32)
        tau, max_err, diverged = run.tau, run.max_abs_error, run.diverged
        # Distance of the labels from the ideal inverse dynamics, on every 10th sample.
        check = Trajectory(traj.t[::10], traj.q[::10], traj.qd[::10], traj.qdd[::10])
        ideal_check = ideal_torques_batch(stack, check)
        ideal_rms = np.sqrt(np.nanmean((tau[::10] - ideal_check) ** 2, axis=0))
    else:
        tau = ideal_torques_batch(stack, traj)
        max_err, diverged, ideal_rms = np.zeros((K, stack.nv)), np.zeros(K, bool), np.zeros((K, stack.nv))
    reference = np.hstack([traj.q[::ds], traj.qd[::ds], traj.qdd[::ds]]).astype(np.float32)
    subjects = np.array([[r.subject.height_m, r.subject.mass_kg] for r in stack.robots], dtype=np.float32)
    torques = np.ascontiguousarray(tau[::ds], dtype=np.float32)
    moments = _moments(reference, subjects, torques)
    return TaskResult(task.index, reference, subjects, torques, np.degrees(max_err).astype(np.float32),
                      ideal_rms.astype(np.float32), moments, diverged, time.perf_counter() - t0)


def _moments(reference: NDArray, subjects: NDArray, torques: NDArray) -> NDArray[np.float64]:
    """Per run, the moments Z'Z of the rows z = [1, inputs (23), torques (7)], as stored (float32).

    The reference block is shared by the task's runs and the subject columns are constants,
    so only the torque blocks are per run: one GEMM for all runs instead of one per run.
    """
    n, K = reference.shape[0], subjects.shape[0]
    X = np.empty((n, 22))
    X[:, 0] = 1.0
    X[:, 1:] = reference
    Y = torques.astype(np.float64)                       # (n, K, 7)
    XtX = X.T @ X                                        # (22, 22)
    XtY = (X.T @ Y.reshape(n, K * 7)).reshape(22, K, 7)  # (22, K, 7)
    sy = XtY[0]                                          # (K, 7): column sums of each run's torques
    out = np.empty((K, 31, 31))
    iu = np.triu_indices(31, 1)
    for k in range(K):
        h, m = float(subjects[k, 0]), float(subjects[k, 1])
        M = out[k]
        M[:22, :22] = XtX
        M[:22, 22], M[:22, 23] = h * XtX[0], m * XtX[0]
        M[22, 22], M[22, 23], M[23, 23] = h * h * n, h * m * n, m * m * n
        M[:22, 24:] = XtY[:, k]
        M[22, 24:], M[23, 24:] = h * sy[k], m * sy[k]
        M[24:, 24:] = Y[:, k].T @ Y[:, k]
        M[iu[1], iu[0]] = M[iu]
    return out


# ---------------------------------------------------------------- store side
def _create_store(path: Path, config: GenerationConfig, plan: Plan):
    import zarr
    from zarr.codecs import BloscCodec

    from .friction import leg_friction

    root = zarr.open_group(str(path), mode="w")
    n, R = max(plan.n_rows, 1), len(plan.lengths)
    chunk = min(_CHUNK_ROWS, n)
    # Blosc-LZ4 with byte shuffle: several GB/s, so the single writer keeps up with the workers.
    fast = [BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")]
    root.create_array("inputs", shape=(n, 23), chunks=(chunk, 23), dtype="float32", fill_value=np.nan, compressors=fast)
    root.create_array("torques", shape=(n, 7), chunks=(chunk, 7), dtype="float32", fill_value=np.nan, compressors=fast)
    root.create_array("run", shape=(n,), chunks=(chunk,), dtype="int32", fill_value=-1, compressors=fast)
    tables = {
        "run_offset": plan.offsets, "run_length": plan.lengths,
        "run_motion": np.array(plan.runs_motion, dtype=np.int32), "run_subject": np.array(plan.runs_subject, dtype=np.int32),
    }
    for name, values in tables.items():
        root.create_array(name, shape=(R,), chunks=(R,), dtype=values.dtype)[:] = values
    root.create_array("run_done", shape=(R,), chunks=(R,), dtype="bool", fill_value=False)
    root.create_array("run_diverged", shape=(R,), chunks=(R,), dtype="bool", fill_value=False)
    root.create_array("run_max_error_deg", shape=(R, 7), chunks=(R, 7), dtype="float32", fill_value=np.nan)
    root.create_array("run_labels_minus_ideal_rms_nm", shape=(R, 7), chunks=(R, 7), dtype="float32", fill_value=np.nan)
    root.create_array("run_moments", shape=(R, 31, 31), chunks=(R, 31, 31), dtype="float64", fill_value=0.0)
    fr = leg_friction()
    root.attrs.update({
        "format": "exo_pin training set v1",
        "config": config.to_dict(),
        "motions": [asdict(m) | {"label": m.label} for m in config.motions()],
        "subjects_in_lb": config.subjects(),
        "input_names": list(INPUT_NAMES),
        "output_names": list(OUTPUT_NAMES),
        "joint_names": list(JOINT_NAMES),
        "units": {"inputs": "rad, rad/s, rad/s^2 (SI), height m, mass kg", "torques": "N m"},
        "controller": {"name": "ctc", "equation": "paper eq (44) + friction compensation", "kp": config.kp, "kv": config.kv},
        "friction": {k: getattr(fr, k).tolist() for k in ("breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity")},
        "n_rows": plan.n_rows,
        "paper_samples": PAPER_SAMPLES,
        "package_version": __version__,
        "complete": False,
    })
    return root


def _open_for_resume(path: Path, config: GenerationConfig):
    import zarr

    root = zarr.open_group(str(path), mode="r+")
    if root.attrs.get("config") != config.to_dict():
        raise ValueError(f"output: {path} holds a data set with another configuration; "
                         "give the same options to resume it, or another --output")
    for partial in path.rglob("*.partial"):  # temporary files of an interrupted atomic write
        partial.unlink(missing_ok=True)
    return root


def _write(root, plan: Plan, task: Task, res: TaskResult) -> None:
    K = len(task.subjects)
    r0, r1 = task.first_run, task.first_run + K
    start = int(plan.offsets[r0])
    n = res.reference.shape[0]
    stop = start + n * K
    # Rows are run-major: subject k's run occupies [start + k n, start + (k + 1) n).
    inputs = np.empty((K, n, 23), dtype=np.float32)
    inputs[:, :, :21] = res.reference
    inputs[:, :, 21:] = res.subjects[:, None, :]
    root["inputs"][start:stop] = inputs.reshape(-1, 23)
    root["torques"][start:stop] = res.torques.transpose(1, 0, 2).reshape(-1, 7)
    root["run"][start:stop] = np.repeat(np.arange(r0, r1, dtype=np.int32), n)
    root["run_max_error_deg"][r0:r1] = res.max_error_deg
    root["run_labels_minus_ideal_rms_nm"][r0:r1] = res.ideal_rms_nm
    root["run_moments"][r0:r1] = res.moments
    root["run_diverged"][r0:r1] = res.diverged
    done = root["run_done"][:]
    done[r0:r1] = True
    root["run_done"][:] = done  # last: the task's rows are in place before they count


def _executor(scheduler: str | None, workers: int | None):
    if scheduler:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - distributed is a dependency
            raise ValueError("scheduler: needs the 'distributed' package") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"scheduler: cannot reach {scheduler}: {exc}") from None
        return client, client.submit
    import multiprocessing as mp

    # fork: workers need no re-import of the caller's script (spawn would demand a __main__
    # guard of every user script); they never touch the store, only compute.
    method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
    pool = ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=mp.get_context(method))
    return pool, pool.submit


def generate(config: GenerationConfig, output: str | Path, *, scheduler: str | None = None,
             workers: int | None = None, progress: bool = True,
             on_task: Callable[[int, int], None] | None = None) -> dict:
    """Generate (or resume) the data set ``config`` into the Zarr store ``output``.

    Args:
        config: the grid and settings.
        output: store path; an existing store of the same configuration is resumed.
        scheduler: address of a Dask scheduler (``tcp://host:8786``); default: local processes.
        workers: local worker processes (default: all cores).
        progress: show a progress bar on stderr.
        on_task: called after each written task with (tasks done, tasks total).

    Returns:
        a summary: rows, runs, seconds, samples per second, worst tracking error.
    """
    path = Path(output)
    plan = make_plan(config)
    root = _open_for_resume(path, config) if (path / "zarr.json").exists() else _create_store(path, config, plan)
    done = root["run_done"][:]
    todo = [t for t in plan.tasks if not done[t.first_run:t.first_run + len(t.subjects)].all()]
    rows_todo = sum(int(plan.lengths[t.first_run]) * len(t.subjects) for t in todo)
    # Longest tasks first: better balance across workers.
    todo.sort(key=lambda t: -int(plan.lengths[t.first_run]) * len(t.subjects))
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
                    _write(root, plan, task, res)
                    n_done += 1
                    if bar is not None:
                        bar.update(res.reference.shape[0] * len(task.subjects))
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


def _dask_wait(pending: dict) -> tuple[list, list]:
    from distributed import wait as dwait

    res = dwait(list(pending), return_when="FIRST_COMPLETED")
    return list(res.done), list(res.not_done)


def _finish(root, plan: Plan) -> dict:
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
        root.attrs.update({"complete": True, "correlation": corr.tolist(), "summary": summary})
    return summary


def correlation_from_moments(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pearson r of each input (rows) with each torque (columns) from summed moments of [1, x, y]."""
    n = m[0, 0]
    mean = m[0, 1:] / n
    cov = m[1:, 1:] / n - np.outer(mean, mean)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = cov / np.outer(sd, sd)
    return np.nan_to_num(r[:23, 23:])


def correlation_table(corr: NDArray[np.float64]) -> str:
    """The paper's input-output correlation analysis as a Markdown table (Pearson r)."""
    corr = np.asarray(corr, dtype=float)
    head = "| input | " + " | ".join(OUTPUT_NAMES) + " |\n|---|" + "---|" * len(OUTPUT_NAMES) + "\n"
    rows = ["| " + name + " | " + " | ".join(f"{v:+.3f}" for v in corr[i]) + " |" for i, name in enumerate(INPUT_NAMES)]
    return head + "\n".join(rows) + "\n"


@dataclass(eq=False)
class Dataset:
    """A training set opened for reading: only the rows of finished runs."""

    root: object
    rows: NDArray[np.int64]

    @property
    def attrs(self) -> dict:
        return dict(self.root.attrs)

    @property
    def complete(self) -> bool:
        return bool(self.root.attrs.get("complete", False))

    def __len__(self) -> int:
        return int(self.rows.size)

    def arrays(self, start: int = 0, stop: int | None = None) -> tuple[NDArray, NDArray, NDArray]:
        """(inputs, torques, run) of the finished rows ``start:stop`` (in row order)."""
        sel = self.rows[start:stop]
        if sel.size == 0:
            return np.empty((0, 23), np.float32), np.empty((0, 7), np.float32), np.empty(0, np.int32)
        lo, hi = int(sel[0]), int(sel[-1]) + 1
        idx = sel - lo
        return (self.root["inputs"][lo:hi][idx], self.root["torques"][lo:hi][idx], self.root["run"][lo:hi][idx])


def open_dataset(path: str | Path) -> Dataset:
    """Open a training set; rows of runs that are not done (an interrupted generate) are left out."""
    import zarr

    path = Path(path)
    if not (path / "zarr.json").exists():
        raise ValueError(f"data: {path} is not an exo_pin Zarr store")
    root = zarr.open_group(str(path), mode="r")
    done = root["run_done"][:]
    off, length = root["run_offset"][:], root["run_length"][:]
    rows = np.concatenate([np.arange(o, o + n) for o, n, d in zip(off, length, done) if d] or [np.empty(0, np.int64)])
    return Dataset(root, rows.astype(np.int64))

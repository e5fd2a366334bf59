"""What to generate, and where every run's rows go: the configuration and the plan (Fig 9, Table 2).

A :class:`GenerationConfig` names the grid (Table 2's speeds x heights x weights x Fig 10's two
modes) and, beyond the paper, other motion families and the settings; :func:`make_plan` fixes
every run's row range before any work, so a store can be written in any order and resumed after
a kill.

Families (:data:`FAMILIES`, :attr:`Motion.family`): ``paper`` (Fig 10's movements at Table 2's
speeds), ``random`` (:func:`exo_pin.motion.movements.random_motion`), ``normative`` (the seeded normative
walking family, :func:`exo_pin.motion.walking.normative_motion`), ``walking`` (the mean real curves at
a class or speed, :func:`exo_pin.motion.walking.walking_motion`) and ``states`` (rows at independent
random states, each block for its own random subjects of the grid's envelope, labelled with the
ideal inverse dynamics plus friction: there is no trajectory to track).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import MISSING, asdict, dataclass, field, fields

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..leg.subject import Subject
from ..motion.movements import paper_motion, random_motion
from ..motion.trajectory import Trajectory
from ..paper import TABLE2_HEIGHTS_IN, TABLE2_MODES, TABLE2_SPEEDS_DEG_S, TABLE2_WEIGHTS_LB
from ..util.resources import rom_limits

__all__ = ["FAMILIES", "STATE_QD_SD", "STATE_QDD_SD", "random_states",
           "LABELS", "LABEL_KP", "LABEL_KV", "Motion", "GenerationConfig", "Task", "Plan", "make_plan", "config_hash",
           "PIECE_SAMPLES"]

LABELS = ("ctc", "ideal")
LABEL_KP = 400.0
"""The label CTC's position gain, 1/s^2 (``ComputedTorque``'s default; a test keeps them equal)."""
LABEL_KV = 40.0
"""The label CTC's velocity gain, 1/s (both error poles at -20 rad/s)."""


FAMILIES = ("paper", "random", "normative", "walking", "states")
STATE_QD_SD = 3.0
"""Standard deviation of the states family's joint speeds, rad/s (172 deg/s: walking peaks at 2-3 sigma)."""
STATE_QDD_SD = 30.0
"""Standard deviation of the states family's joint accelerations, rad/s^2."""


def random_states(seed: int, n: int, rate_hz: float = 1000.0, max_speed_deg_s: float = 0.0) -> Trajectory:
    """``n`` independent states: q uniform over the range of motion, qd ~ N(0, 3 rad/s), qdd ~ N(0, 30 rad/s^2).

    Parameters
    ----------
    seed : int
        Of the draws (its own stream of the seed).
    n : int
        Number of states.
    rate_hz : float, optional
        The nominal time grid's rate, Hz.
    max_speed_deg_s : float, optional
        > 0 truncates qd's normal at +-that speed, deg/s (values beyond are drawn again; 0, the
        default, draws exactly as before).

    Returns
    -------
    Trajectory
        On a nominal time grid, so the label code takes it like a motion; consecutive rows are
        unrelated (no derivative relation holds). A single state is followed by a copy of itself
        (a trajectory has at least two samples): its first ``n`` rows are the states.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x57A7E5]))
    lo, hi = rom_limits()
    q = rng.uniform(lo, hi, size=(n, lo.size))
    qd = rng.normal(0.0, STATE_QD_SD, q.shape)
    qdd = rng.normal(0.0, STATE_QDD_SD, q.shape)
    if max_speed_deg_s > 0:
        cap = math.radians(max_speed_deg_s)
        out = np.abs(qd) > cap
        while out.any():  # rejection: a truncated normal, from the same seeded stream
            qd[out] = rng.normal(0.0, STATE_QD_SD, int(out.sum()))
            out = np.abs(qd) > cap
    if n < 2:
        q, qd, qdd = (np.repeat(a, 2, axis=0) for a in (q, qd, qdd))
    return Trajectory(np.arange(max(n, 2)) / rate_hz, q, qd, qdd, name=f"states_seed{seed}")


@dataclass(frozen=True)
class Motion:
    """A reference motion of one family: a paper mode at a speed, a seeded motion, real walking, random states.

    Parameters
    ----------
    mode : str
        A Fig 10 mode (``sequential``, ``simultaneous``), ``gait`` (the random family),
        ``normative``, ``walking`` or ``states``.
    speed_deg_s : float, optional
        A Fig 10 mode's speed, deg/s.
    seed : int, optional
        Of a seeded motion (``gait``, ``normative``) or a states block.
    duration_s : float, optional
        Of a ``gait``, ``normative`` or ``walking`` motion, s.
    walking : str, optional
        A ``walking`` motion's class (``slow``, ``fast``) or speed in m/s.
    rows : int, optional
        A states block's number of states.
    subjects : tuple of (float, float), optional
        A states block's own subjects, (height in, weight lb).
    max_speed_deg_s : float, optional
        A states block's cap on the joint speeds, deg/s (0: none).
    speed_range : tuple of 2 floats, optional
        A ``normative`` motion's range of speed fractions (0 slow, 1 fast; empty: the family's).
    """

    mode: str
    speed_deg_s: float = 0.0
    seed: int = 0
    duration_s: float = 0.0
    walking: str = ""
    rows: int = 0
    subjects: tuple[tuple[float, float], ...] = ()
    max_speed_deg_s: float = 0.0
    speed_range: tuple[float, ...] = ()

    @property
    def family(self) -> str:
        return {"gait": "random", "normative": "normative", "walking": "walking", "states": "states"}.get(self.mode, "paper")

    def build(self, rate_hz: float) -> Trajectory:
        from ..motion.walking import normative_motion, parse_speed, walking_motion

        if self.mode == "gait":
            return random_motion(self.seed, self.duration_s, rate_hz)
        if self.mode == "normative":
            return normative_motion(self.seed, self.duration_s, rate_hz,
                                    **({"speed_range": tuple(self.speed_range)} if self.speed_range else {}))
        if self.mode == "walking":
            return walking_motion(parse_speed(self.walking), self.duration_s, rate_hz)
        if self.mode == "states":
            return random_states(self.seed, self.rows, rate_hz, self.max_speed_deg_s)
        return paper_motion(self.mode, self.speed_deg_s, rate_hz)

    @property
    def label(self) -> str:
        return {"gait": f"gait seed {self.seed}", "normative": f"normative seed {self.seed}",
                "walking": f"walking {self.walking}", "states": f"states block {self.seed}"}.get(
                    self.mode, f"{self.mode} {self.speed_deg_s:g} deg/s")


@dataclass(frozen=True)
class GenerationConfig:
    """What to generate. The defaults are the paper's grid (Table 2, both modes) at 1 kHz.

    Parameters
    ----------
    speeds_deg_s, heights_in, weights_lb, modes : tuple, optional
        The grid (Table 2): speeds in deg/s, heights in in, weights in lb, Fig 10's modes.
    gait_motions : int, optional
        Number of random-family gait motions added per subject (0 = the paper's set).
    gait_duration_s : float, optional
        Length of each gait motion, s.
    seed : int, optional
        Seed of the seeded families (random gait motion i uses ``seed + i``, normative motion i
        ``seed + i`` in its own stream, states block i ``seed + i`` in another).
    rate_hz : float, optional
        Control (and recording) rate, Hz.
    labels : {"ctc", "ideal"}, optional
        ``ctc`` (the controller's torques, the paper's) or ``ideal`` (rnea(q_d, qd_d, qdd_d) +
        friction(qd_d), open loop).
    downsample : int, optional
        Keep every n-th sample of each run.
    coefficients : str, optional
        Anthropometric coefficient set.
    kp, kv : float, optional
        The label CTC's gains, 1/s^2 and 1/s (acceleration units; the paper gives none).
    subjects_per_task : int, optional
        Subjects stepped together in one task.
    normative_motions : int, optional
        Motions of the normative walking family per subject.
    normative_duration_s : float, optional
        Their length, s.
    normative_speed_range : tuple of 2 floats, optional
        The normative family's range of speed fractions (0 slow, 1 fast; default the family's,
        a quarter beyond each class); ``(-0.25, 0.25)`` trains on the slow class alone (the
        leave-one-class-out check of docs/results.md).
    walking : tuple of str, optional
        Real walking curves (classes ``slow``/``fast`` or speeds in m/s) per subject.
    walking_duration_s : float, optional
        Their length, s.
    states : int, optional
        Rows at random states (the states family; 0 = none), in blocks of ``states_block``
        states for ``states_subjects`` random subjects each.
    states_block, states_subjects : int, optional
        See ``states``.
    subject_pairs : tuple of (float, float), optional
        Explicit (height in, weight lb) pairs instead of heights x weights.
    states_max_speed_deg_s : float, optional
        Caps the states' joint speeds, deg/s (0 = no cap; a truncated normal).
    actuators : str, optional
        The legs' drive trains (:func:`exo_pin.leg.actuators.load_actuators`: ``none``, the paper's leg,
        ``default`` or a YAML path): their reflected inertia and reducer friction are in the labels.

    Raises
    ------
    ExoPinError
        A value out of range, an unknown mode, label or walking class, a subject outside the
        model's validity range, or an empty grid.
    """

    speeds_deg_s: tuple[float, ...] = TABLE2_SPEEDS_DEG_S
    heights_in: tuple[float, ...] = TABLE2_HEIGHTS_IN
    weights_lb: tuple[float, ...] = TABLE2_WEIGHTS_LB
    modes: tuple[str, ...] = TABLE2_MODES
    gait_motions: int = 0
    gait_duration_s: float = 10.0
    seed: int = 0
    rate_hz: float = 1000.0
    labels: str = "ctc"
    downsample: int = 1
    coefficients: str = "paper"
    kp: float = LABEL_KP
    kv: float = LABEL_KV
    subjects_per_task: int = 55
    normative_motions: int = 0
    normative_duration_s: float = 4.0
    normative_speed_range: tuple[float, float] = (-0.25, 1.25)
    walking: tuple[str, ...] = ()
    walking_duration_s: float = 5.0
    states: int = 0
    states_block: int = 5000
    states_subjects: int = 4
    subject_pairs: tuple[tuple[float, float], ...] = ()
    states_max_speed_deg_s: float = 0.0
    actuators: str = "none"

    def __post_init__(self) -> None:
        for key in ("speeds_deg_s", "heights_in", "weights_lb", "modes", "walking"):
            object.__setattr__(self, key, tuple(getattr(self, key)))
        object.__setattr__(self, "normative_speed_range", tuple(float(x) for x in self.normative_speed_range))
        lo_hi = self.normative_speed_range
        from ..motion.walking import EXTRAPOLATION

        if len(lo_hi) != 2 or not (EXTRAPOLATION[0] <= lo_hi[0] <= lo_hi[1] <= EXTRAPOLATION[1]):
            raise ExoPinError(f"normative_speed_range: expected (low, high) speed fractions within {EXTRAPOLATION}, "
                              f"got {self.normative_speed_range!r}")
        object.__setattr__(self, "subject_pairs", tuple((float(h), float(w)) for h, w in self.subject_pairs))
        for h, w in self.subject_pairs:
            Subject.from_imperial(h, w)
        from ..motion.walking import parse_speed, walking_motion

        for speed in self.walking:
            walking_motion(parse_speed(speed), 0.01, 1000.0)  # an unknown class or a speed beyond the data
        if min(self.normative_motions, self.states) < 0 or self.states_block < 1 or self.states_subjects < 1:
            raise ExoPinError("normative_motions, states, states_block, states_subjects: out of range")
        if not (math.isfinite(self.states_max_speed_deg_s) and self.states_max_speed_deg_s >= 0):
            raise ExoPinError(f"states_max_speed_deg_s: must be >= 0 (0: no cap), got {self.states_max_speed_deg_s!r}")
        if not (self.normative_duration_s > 0 and self.walking_duration_s > 0 and self.gait_duration_s > 0):
            raise ExoPinError("gait_duration_s, normative_duration_s, walking_duration_s: must be positive")
        bad = [m for m in self.modes if m not in TABLE2_MODES]
        if bad:
            raise ExoPinError(f"modes: unknown mode(s) {', '.join(bad)}; expected {', '.join(TABLE2_MODES)}")
        if any(not (s > 0 and math.isfinite(s)) for s in self.speeds_deg_s):
            raise ExoPinError("speeds_deg_s: speeds must be positive")
        for h in self.heights_in:
            Subject.from_imperial(h, 170.0)
        for w in self.weights_lb:
            Subject.from_imperial(70.0, w)
        if self.labels not in LABELS:
            raise ExoPinError(f"labels: expected one of {', '.join(LABELS)}, got {self.labels!r}")
        if int(self.downsample) != self.downsample or self.downsample < 1:
            raise ExoPinError(f"downsample: must be a whole number >= 1, got {self.downsample!r}")
        if self.gait_motions < 0 or self.subjects_per_task < 1 or not self.rate_hz > 0:
            raise ExoPinError("gait_motions, subjects_per_task, rate_hz: out of range")
        # Counted, not listed: motions() of ``states=10**12`` would be 5e7 blocks (the size check comes later).
        trajectories = (len(self.modes) * len(self.speeds_deg_s) + self.gait_motions + self.normative_motions
                        + len(self.walking))
        if not (trajectories or self.states) or (trajectories and not self.subjects()):
            raise ExoPinError("the grid is empty: give at least one speed and mode (or gait motions), height and weight")

    @classmethod
    def paper(cls, **overrides) -> GenerationConfig:
        """Table 2's grid: 10 speeds x 5 heights x 11 weights x 2 modes = 1,100 runs."""
        return cls(**overrides)

    def motions(self) -> list[Motion]:
        """Every motion, family by family (:data:`FAMILIES` order); each runs for :meth:`subjects`,
        except a states block, which holds its own subjects."""
        out = [Motion(m, float(s)) for m in self.modes for s in self.speeds_deg_s]
        out += [Motion("gait", seed=self.seed + i, duration_s=self.gait_duration_s) for i in range(self.gait_motions)]
        family = () if self.normative_speed_range == _DEFAULTS["normative_speed_range"] else self.normative_speed_range
        out += [Motion("normative", seed=self.seed + i, duration_s=self.normative_duration_s, speed_range=family)
                for i in range(self.normative_motions)]
        out += [Motion("walking", walking=str(w), duration_s=self.walking_duration_s) for w in self.walking]
        per_block = self.states_block * self.states_subjects
        for i in range(-(-self.states // per_block)):
            left = self.states - i * per_block
            rows = min(self.states_block, -(-left // self.states_subjects))
            out.append(Motion("states", seed=self.seed + i, rows=rows, subjects=self._state_subjects(self.seed + i),
                              max_speed_deg_s=self.states_max_speed_deg_s))
        return out

    def _state_subjects(self, seed: int) -> tuple[tuple[float, float], ...]:
        """Random subjects, uniform over the grid's envelope (its height and weight ranges)."""
        grid = self.subjects() or [(70.0, 170.0)]
        hs, ws = [h for h, _ in grid], [w for _, w in grid]
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5B1EC7]))
        return tuple((round(float(rng.uniform(min(hs), max(hs))), 3), round(float(rng.uniform(min(ws), max(ws))), 3))
                     for _ in range(self.states_subjects))

    def subjects(self) -> list[tuple[float, float]]:
        """The subjects (height in, weight lb) every trajectory motion runs for."""
        if self.subject_pairs:
            return list(self.subject_pairs)
        return [(float(h), float(w)) for h in self.heights_in for w in self.weights_lb]

    def all_subjects(self) -> list[tuple[float, float]]:
        """:meth:`subjects`, then every states block's own subjects (what a store's ``run_subject`` indexes)."""
        out = self.subjects()
        for m in self.motions():
            out += list(m.subjects)
        return out

    def to_dict(self) -> dict:
        """The configuration as JSON; fields added after the paper grid are left out at their defaults,
        so a configuration that does not use them keeps its hash (and its stores stay resumable)."""
        d = json.loads(json.dumps(asdict(self)))
        for key in _LATER_FIELDS:
            if d[key] == json.loads(json.dumps(_DEFAULTS[key])):
                d.pop(key)
        return d

    def hash(self) -> str:
        """SHA-256 of the configuration (:func:`config_hash`): names a data set reproducibly."""
        return config_hash(self.to_dict())


_LATER_FIELDS = ("normative_motions", "normative_duration_s", "normative_speed_range", "walking", "walking_duration_s", "states",
                 "states_block", "states_subjects", "subject_pairs", "states_max_speed_deg_s", "actuators")
_DEFAULTS = {f.name: (f.default if f.default is not MISSING else None) for f in fields(GenerationConfig)}


PIECE_SAMPLES = 4_000_000
"""Control steps per piece of work (:meth:`Plan.pieces`): under a minute of one core (about 70,000
steps/s for a piece of 14 legs), so an interruption costs at most that. Reproduce's longest task,
13 million steps for 55 legs, becomes four pieces of 13-14 legs; smaller pieces would be slower per
step (8 legs: 48,000 steps/s; the 55 together: 90,000, measured on this project's 2-core machine)."""


def config_hash(config: dict) -> str:
    """SHA-256 of a configuration dict in canonical JSON (sorted keys, no spaces).

    Parameters
    ----------
    config : dict
        A configuration as JSON (:meth:`GenerationConfig.to_dict`).

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    text = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Task:
    """One motion for a block of subjects; its runs occupy consecutive rows.

    Parameters
    ----------
    index : int
        The task's number in the plan.
    motion : Motion
        The reference motion.
    subjects : tuple of (float, float)
        The block's subjects, (height in, weight lb).
    first_run : int
        The plan's run of the block's first subject.
    config : GenerationConfig
        The configuration the plan was made from.
    """

    index: int
    motion: Motion
    subjects: tuple[tuple[float, float], ...]
    first_run: int
    config: GenerationConfig


@dataclass
class Plan:
    """Every run's motion, subject and row range, and the tasks that compute them.

    Parameters
    ----------
    runs_motion : list of int
        Per run, its motion's index in :meth:`GenerationConfig.motions`.
    runs_subject : list of int
        Per run, its subject's index in :meth:`GenerationConfig.all_subjects`.
    offsets : ndarray of int64
        Per run, its first row.
    lengths : ndarray of int64
        Per run, its number of rows.
    tasks : list of Task, optional
        The tasks, in order.
    """

    runs_motion: list[int]
    runs_subject: list[int]
    offsets: NDArray[np.int64]
    lengths: NDArray[np.int64]
    tasks: list[Task] = field(default_factory=list)

    @property
    def n_rows(self) -> int:
        return int(self.lengths.sum())

    def task_rows(self, task: Task) -> int:
        return int(self.lengths[task.first_run]) * len(task.subjects)

    def task_samples(self, task: Task) -> int:
        """The control steps ``task`` computes: its rows before the downsample (a states block is never thinned)."""
        step = 1 if task.motion.family == "states" else task.config.downsample
        return self.task_rows(task) * step

    def pieces(self, max_samples: int | None = None) -> list[Task]:
        """The tasks split into pieces of at most ``max_samples`` control steps (a piece keeps at least one run).

        A piece is a :class:`Task` for some of its task's subjects (same ``index`` and motion, its own
        ``first_run``): rows and results do not depend on the split, so pieces are the unit of work
        that :func:`~exo_pin.dataset.run.generate` computes and commits, and an interruption loses at
        most one piece per worker. The split depends on the plan only, never on what is done.

        Parameters
        ----------
        max_samples : int, optional
            Control steps per piece (default :data:`PIECE_SAMPLES`, read when called).

        Returns
        -------
        list of Task
            In plan order.
        """
        limit = max(int(PIECE_SAMPLES if max_samples is None else max_samples), 1)
        out = []
        for task in self.tasks:
            K = len(task.subjects)
            per_run = self.task_samples(task) // max(K, 1)
            n = min(K, max(1, -(-per_run * K // limit)))
            bounds = np.linspace(0, K, n + 1).round().astype(int)
            out += [Task(task.index, task.motion, task.subjects[a:b], task.first_run + int(a), task.config)
                    for a, b in zip(bounds[:-1], bounds[1:])]
        return out


def make_plan(config: GenerationConfig) -> Plan:
    """Fix every run's rows before any work: motion-major, subjects in Table 2 order.

    Parameters
    ----------
    config : GenerationConfig
        What to generate.

    Returns
    -------
    Plan
    """
    motions, subjects = config.motions(), config.subjects()
    runs_motion, runs_subject, lengths, tasks = [], [], [], []
    step = config.subjects_per_task
    n_subjects = len(subjects)
    for mi, motion in enumerate(motions):
        if motion.family == "states":  # its own subjects, after the grid's and earlier blocks'
            length, ids = motion.rows, list(range(n_subjects, n_subjects + len(motion.subjects)))
            n_subjects += len(motion.subjects)
            blocks = [(motion.subjects, ids)]
        else:
            length = -(-motion.build(config.rate_hz).n // config.downsample)
            blocks = [(tuple(subjects[s0:s0 + step]), list(range(s0, min(s0 + step, len(subjects)))))
                      for s0 in range(0, len(subjects), step)]
        for block, ids in blocks:
            tasks.append(Task(len(tasks), motion, block, len(runs_motion), config))
            for si in ids:
                runs_motion.append(mi)
                runs_subject.append(si)
                lengths.append(length)
    lengths = np.array(lengths, dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return Plan(runs_motion, runs_subject, offsets, lengths, tasks)

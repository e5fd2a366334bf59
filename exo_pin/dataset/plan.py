"""What to generate, and where every run's rows go: the configuration and the plan (Fig 9, Table 2).

A :class:`GenerationConfig` names the grid (Table 2's speeds x heights x weights x Fig 10's two
modes, optionally gait-family motions) and the settings; :func:`make_plan` fixes every run's
row range before any work, so a store can be written in any order and resumed after a kill.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..motions import gait_motion, paper_motion
from ..paper import TABLE2_HEIGHTS_IN, TABLE2_MODES, TABLE2_SPEEDS_DEG_S, TABLE2_WEIGHTS_LB
from ..subject import Subject
from ..trajectory import Trajectory

__all__ = ["LABELS", "LABEL_KP", "LABEL_KV", "Motion", "GenerationConfig", "Task", "Plan", "make_plan", "config_hash"]

LABELS = ("ctc", "ideal")
LABEL_KP = 400.0
"""The label CTC's position gain, 1/s^2 (``ComputedTorque``'s default; a test keeps them equal)."""
LABEL_KV = 40.0
"""The label CTC's velocity gain, 1/s (both error poles at -20 rad/s)."""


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
        kp, kv: the label CTC's gains (acceleration units; the paper gives none).
        subjects_per_task: subjects stepped together in one task.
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

    def __post_init__(self) -> None:
        for key in ("speeds_deg_s", "heights_in", "weights_lb", "modes"):
            object.__setattr__(self, key, tuple(getattr(self, key)))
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
        if not self.motions() or not self.subjects():
            raise ExoPinError("the grid is empty: give at least one speed and mode (or gait motions), height and weight")

    @classmethod
    def paper(cls, **overrides) -> GenerationConfig:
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

    def hash(self) -> str:
        """SHA-256 of the configuration (:func:`config_hash`): names a data set reproducibly."""
        return config_hash(self.to_dict())


def config_hash(config: dict) -> str:
    """SHA-256 of a configuration dict in canonical JSON (sorted keys, no spaces)."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Task:
    """One motion for a block of subjects; its runs occupy consecutive rows."""

    index: int
    motion: Motion
    subjects: tuple[tuple[float, float], ...]
    first_run: int
    config: GenerationConfig


@dataclass
class Plan:
    """Every run's motion, subject and row range, and the tasks that compute them."""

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

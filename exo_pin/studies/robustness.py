"""Robustness beyond the paper, and the movements the studies run on.

:func:`run_robustness` runs every controller on one movement under each :class:`Scenario` of
:data:`ROBUSTNESS_SCENARIOS`: the nominal plant, plant masses and inertias +-20 %, sensor noise,
torques saturated at the URDF's effort limits, and the held-out subjects
(:data:`exo_pin.leg.subject.HELD_OUT_SUBJECTS`: off Table 2's grid, our choice). The controllers keep
the nominal model of the scenario's subject; only the plant changes. :func:`robustness_table` and
:func:`estimate_table` render the result.

The movements (:data:`COMPARE_MODES`, :func:`movement_trajectories`) are the comparison's
(:mod:`exo_pin.studies.compare` takes them from here): Fig 10's two and, beyond the paper,
normative walking (:func:`exo_pin.motion.walking.walking_motion`), the slow and the fast class,
scaled to the subject's leg.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from ..controllers import CONTROLLERS, make_controller, network_for
from ..errors import ExoPinError
from ..leg.model import Robot, load_subject
from ..leg.subject import HELD_OUT_SUBJECTS, Subject
from ..motion.movements import DEFAULT_SPEED_DEG_S, MODES, paper_motion
from ..motion.trajectory import Trajectory
from ..sampling import Sampling
from ..sim.simulator import Plant, simulate
from ..util.report import markdown_table
from .parallel import run_jobs

__all__ = ["COMPARE_MODES", "WALKING_CLASSES", "WALKING_SECONDS", "movement_trajectories", "robustness_movements",
           "Scenario", "ROBUSTNESS_SCENARIOS", "scenario_robots", "run_robustness", "robustness_table", "estimate_table"]


def progress_bar(total: int, desc: str, enabled: bool):
    """A tqdm bar of ``total`` runs on stderr (disabled: silent), left off the screen when done."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", disable=not enabled, leave=False)


COMPARE_MODES = (*MODES, "walking")
"""Movements of the comparison: Fig 10's two, and normative walking (both classes and the evaluation walking)."""
WALKING_CLASSES = ("slow", "fast", "cgm23_spont")
"""The comparison's walking: the two training classes and another laboratory's walking that no network was
trained on (:data:`exo_pin.motion.walking.EVALUATION_CLASSES`)."""
ROBUSTNESS_WALKING = ("slow", "fast")
"""The walking the robustness scenarios run on (the classes the paper-style tables have always used)."""
WALKING_SECONDS = 5.0
"""Length of the comparison's walking runs: four to five strides."""


def movement_trajectories(mode: str, subject: Subject, speed_deg_s: float = DEFAULT_SPEED_DEG_S,
                          control_rate_hz: float = 1000.0, walking_seconds: float = WALKING_SECONDS
                          ) -> dict[str, Trajectory]:
    """The trajectories of one movement of :data:`COMPARE_MODES`, by result name.

    Parameters
    ----------
    mode : str
        ``sequential`` or ``simultaneous`` (Fig 10, :func:`exo_pin.motion.movements.paper_motion`),
        ``walking`` (every class of :data:`WALKING_CLASSES`), or ``walking_slow`` /
        ``walking_fast`` / ``walking_cgm23_spont`` (that one).
    subject : Subject
        Whose leg length scales walking.
    speed_deg_s : float
        Joint speed of Fig 10's movements, deg/s.
    control_rate_hz : float
        The sampling rate, Hz.
    walking_seconds : float
        Length of the walking trajectories, s.

    Returns
    -------
    dict
        ``{name: Trajectory}``: ``{mode: ...}``, or ``walking_CLASS`` per walking class.

    Raises
    ------
    ExoPinError
        A non-positive ``walking_seconds``, or an unknown movement.
    """
    if mode == "walking" or mode.removeprefix("walking_") in WALKING_CLASSES:
        from ..motion.walking import leg_length_m, walking_motion

        if not (walking_seconds > 0 and np.isfinite(walking_seconds)):
            raise ExoPinError(f"walking_seconds: must be positive, got {walking_seconds!r}")
        leg = leg_length_m(subject.height_m)
        classes = WALKING_CLASSES if mode == "walking" else (mode.removeprefix("walking_"),)
        return {f"walking_{c}": walking_motion(c, walking_seconds, control_rate_hz, leg) for c in classes}
    return {mode: paper_motion(mode, speed_deg_s, control_rate_hz)}


def robustness_movements(modes) -> tuple[str, ...]:
    """The movements the robustness study runs on for a comparison of ``modes``.

    Parameters
    ----------
    modes : sequence of str
        The comparison's movements (:data:`COMPARE_MODES`).

    Returns
    -------
    tuple of str
        The simultaneous movement (the paper's harder one), and both training walking classes
        (:data:`ROBUSTNESS_WALKING`) when ``walking`` is among ``modes``.
    """
    return ("simultaneous", *(f"walking_{c}" for c in ROBUSTNESS_WALKING if "walking" in modes))


@dataclass
class Scenario:
    """One robustness condition: plant options, and optionally another subject or trajectory.

    Parameters
    ----------
    name : str
        The table's row name.
    description : str
        What it changes, in words.
    plant : dict
        Keyword arguments of :class:`exo_pin.sim.simulator.Plant` (``mass_scale``, ``noise_q``, ...).
    subject : Subject, optional
        Another subject: the controllers and the plant use that subject's nominal model.
    trajectory : Trajectory, optional
        Another trajectory in place of the movement's.
    """

    name: str
    description: str
    plant: dict = field(default_factory=dict)
    subject: Subject | None = None
    trajectory: Trajectory | None = None


ROBUSTNESS_SCENARIOS = (
    Scenario("nominal", "the plant is the controllers' model"),
    Scenario("mass+20", "plant link masses and inertias +20 %", {"mass_scale": 1.2}),
    Scenario("mass-20", "plant link masses and inertias -20 %", {"mass_scale": 0.8}),
    Scenario("noise", "sensor noise: 1e-4 rad on q, 1e-3 rad/s on qd (std)", {"noise_q": 1e-4, "noise_v": 1e-3}),
    Scenario("torque_limits", "torques saturated at the URDF's effort limits", {"torque_limit": True}),
    *(Scenario(f"subject_{h:g}_{w:g}", f"held-out subject {h:g} in / {w:g} lb (not a grid point)",
               subject=Subject.from_imperial(h, w)) for h, w in HELD_OUT_SUBJECTS),
)


def scenario_robots(scenarios=ROBUSTNESS_SCENARIOS, coefficients: str | Path = "paper",
                    actuators=None) -> dict[Subject, Robot]:
    """The model of every subject the scenarios name, each rendered once.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The scenarios; those without a subject use the study's robot and need no model here.
    coefficients : str or Path
        The anthropometric coefficient set (``paper``, ``winter``, ``de_leva`` or a YAML path):
        the nominal robot's.
    actuators : ActuatorSet, optional
        The nominal robot's drives (:mod:`exo_pin.leg.actuators`), given to every subject's model.

    Returns
    -------
    dict
        :class:`~exo_pin.leg.subject.Subject` to :class:`~exo_pin.leg.model.Robot` (no geometry).
    """
    subjects = dict.fromkeys(sc.subject for sc in scenarios if sc.subject is not None)
    return {s: load_subject(s, coefficients, geometry=False, actuators=actuators) for s in subjects}


def run_robustness(robot: Robot, scenarios=ROBUSTNESS_SCENARIOS, controllers=tuple(CONTROLLERS),
                   mode: str = "simultaneous", speed_deg_s: float = DEFAULT_SPEED_DEG_S,
                   sampling: Sampling | None = None, net=None, progress: bool = True,
                   walking_seconds: float = WALKING_SECONDS, coefficients: str | Path = "paper",
                   robots: Mapping[Subject, Robot] | None = None,
                   workers: int | None = None) -> dict[str, dict[str, dict]]:
    """Metrics of every controller under each scenario (robustness beyond the paper's Tables 6-7).

    Parameters
    ----------
    robot : Robot
        The nominal subject's model (``robot.subject``): the controllers' model, and the plant's
        before each scenario changes it.
    scenarios : sequence of Scenario
        The conditions, default :data:`ROBUSTNESS_SCENARIOS`.
    controllers : sequence of str
        Names of :data:`exo_pin.controllers.CONTROLLERS`.
    mode : str
        One movement: ``sequential``, ``simultaneous``, ``walking_slow`` or ``walking_fast``
        (walking is scaled to each scenario's subject); a scenario's own trajectory replaces it.
    speed_deg_s, sampling, walking_seconds
        As :func:`exo_pin.studies.compare.run_comparison`'s (a digital loop's gains designed on each subject's model).
    net : InverseDynamicsModel, str or Path, optional
        The hybrid's network (:func:`exo_pin.controllers.network_for`; default the shipped ``lagrangian``).
    progress : bool
        Show a progress bar on stderr.
    coefficients : str or Path
        The coefficient set of the scenarios' own subjects (the nominal robot's), for those not in ``robots``.
    robots : mapping, optional
        Models of the scenarios' subjects already rendered (:func:`scenario_robots`), so that a study
        over several movements renders each subject once.
    workers : int, optional
        Processes the runs spread over (:func:`exo_pin.studies.parallel.run_jobs`; default every core;
        the numbers do not depend on it).

    Returns
    -------
    dict
        ``{scenario: {controller: metrics}}``, each as :meth:`exo_pin.sim.results.SimResult.metrics`.

    Raises
    ------
    ExoPinError
        ``mode`` is ``walking`` (name one class) or not a movement; a bad option of a run.
    """
    if mode == "walking":
        raise ExoPinError("mode: the robustness study runs one movement; name walking_slow or walking_fast")
    out: dict[str, dict[str, dict]] = {}
    sampling = Sampling.of(sampling)
    net = network_for(controllers, net)
    given = dict(robots or {})
    robots = {**scenario_robots([sc for sc in scenarios if sc.subject not in given], coefficients, robot.actuators),
              **given}
    bar = progress_bar(len(scenarios) * len(controllers), f"robustness {mode}", progress)
    keys, jobs = [], []
    for sc in scenarios:
        model = robot if sc.subject is None else robots[sc.subject]
        traj = sc.trajectory if sc.trajectory is not None else movement_trajectories(
            mode, model.subject, speed_deg_s, sampling.rate_hz, walking_seconds)[mode]
        for name in controllers:
            ctl = make_controller(name, model, sampling=sampling, net=net)
            keys.append((sc.name, name))
            jobs.append(partial(_metrics_of_run, ctl, Plant(model, **sc.plant), traj, sampling))
    metrics = run_jobs(jobs, workers, on_result=lambda i: bar.update())
    bar.close()
    for (scenario, name), m in zip(keys, metrics):
        out.setdefault(scenario, {})[name] = m
    return out


def _metrics_of_run(controller, plant, traj, sampling: Sampling) -> dict:
    """One robustness run's metrics (what comes back from a worker: not the run's samples)."""
    return simulate(controller, plant, traj, sampling).metrics()


def _worst(m: dict, key: str):
    """A run's worst joint's ``key``, or where it diverged (never a number for a diverged run)."""
    return f"diverged at {m['duration_s']:.3g} s" if m["diverged"] else max(m[key])


def robustness_table(rob: dict[str, dict[str, dict]], key: str = "max_abs_error_deg") -> str:
    """Worst joint's value of ``key`` per scenario (rows) and controller (columns).

    Parameters
    ----------
    rob : dict
        ``{scenario: {controller: metrics}}``, as :func:`run_robustness` returns it.
    key : str
        A per-joint metric (default the maximum |error|, deg).

    Returns
    -------
    str
        A Markdown table; a diverged run reads ``diverged at T s`` (T from the run's start), never a number.
    """
    controllers = list(next(iter(rob.values())))
    rows = [[sc] + [_worst(by_ctl[c], key) for c in controllers] for sc, by_ctl in rob.items()]
    return markdown_table(["scenario"] + controllers, rows)


def estimate_table(rob: dict[str, dict[str, dict]], controller: str = "adaptive") -> str | None:
    """An adaptive controller's parameter estimate per scenario.

    Parameters
    ----------
    rob : dict
        ``{scenario: {controller: metrics}}``, as :func:`run_robustness` returns it.
    controller : str
        The adaptive controller's name.

    Returns
    -------
    str or None
        A Markdown table: the estimate's relative distance from the plant's parameters (initial,
        final, largest) and whether it stayed physically consistent; None if no scenario ran it.
    """
    rows = []
    for sc, by_ctl in rob.items():
        m = by_ctl.get(controller)
        if m is None or "parameter_error" not in m:
            continue
        d = m["parameter_error"]
        rows.append([sc, d["initial"], d["final"], d["max"], "yes" if m["estimate_physically_consistent"] else "NO",
                     f"diverged at {m['duration_s']:.3g} s" if m["diverged"] else "no"])
    if not rows:
        return None
    return markdown_table(["scenario", "initial", "final", "largest", "physically consistent", "diverged"], rows)

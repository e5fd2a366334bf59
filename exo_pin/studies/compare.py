"""The paper's controller comparison (Tables 6-7, Figs 14-28), with robustness and stability beside it.

:func:`run_comparison` runs every controller on the same plant, motion, control rate and
integrator; :func:`write_report` writes the tables (ours beside the paper's Tables 6-7, from
:mod:`exo_pin.paper`), the figures and a Markdown report, every table through
:func:`exo_pin.util.report.markdown_table`; :func:`comparison_study` is the whole study (what
``exo-pin compare`` and ``exo-pin demo`` run): the comparison, the robustness tables
(:mod:`exo_pin.studies.robustness`), the stability analysis and the report. The paper does not
say at which joint speed Tables 6-7 were measured; the default
:data:`exo_pin.motion.movements.DEFAULT_SPEED_DEG_S` (Table 2's fastest, 100 deg/s, the hardest)
is our choice, and ``speed_deg_s`` changes it.

Beyond the paper, the movement ``walking`` (:data:`COMPARE_MODES`) runs every controller on the
normative mean walking curves (:func:`exo_pin.motion.walking.walking_motion`) of the slow and the fast
class, scaled to the subject's leg: Table 6-style rows, without paper values (it has none).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from ..controllers import CONTROLLERS, make_controller, network_for
from ..leg.model import Robot
from ..motion.movements import DEFAULT_SPEED_DEG_S, MODES
from ..motion.walking import EVALUATION_CLASSES
from ..paper import TABLE6 as PAPER_TABLE6  # re-exported: Table 6 as printed
from ..paper import TABLE7 as PAPER_TABLE7  # re-exported: Table 7 as printed
from ..paper import TABLES_6_7
from ..sampling import Sampling
from ..sim.results import SimResult
from ..sim.simulator import Plant, simulate
from ..util.budget import check_memory
from ..util.report import markdown_table  # markdown_table re-exported: the one table builder
from ..util.writing import staged, write_text
from .figures import comparison_figures
from .parallel import run_jobs
from .robustness import (
    COMPARE_MODES,
    ROBUSTNESS_SCENARIOS,
    WALKING_CLASSES,
    WALKING_SECONDS,
    Scenario,
    estimate_table,
    movement_trajectories,
    progress_bar,
    robustness_movements,
    robustness_table,
    run_robustness,
    scenario_robots,
)
from .sections import stability_section

__all__ = ["COMPARE_MODES", "WALKING_CLASSES", "WALKING_SECONDS", "movement_trajectories", "PAPER_TABLE6",
           "PAPER_TABLE7", "run_comparison", "write_report", "max_error_table", "metric_table", "markdown_table",
           "ComparisonStudy", "comparison_study", "check_comparison"]


def run_comparison(robot: Robot, controllers=tuple(CONTROLLERS), modes=MODES,
                   speed_deg_s: float = DEFAULT_SPEED_DEG_S, sampling: Sampling | None = None, net=None,
                   progress: bool = True, walking_seconds: float = WALKING_SECONDS,
                   workers: int | None = None, stance: str | None = None) -> dict[str, dict[str, SimResult]]:
    """Every controller on each movement for ``robot``'s subject (Tables 6-7, and walking).

    Same plant (``robot``, with its friction), rate and integrator for all; the controllers'
    gains come from the common tuning procedure (:mod:`exo_pin.controllers.tuning`).

    Parameters
    ----------
    robot : Robot
        The subject's model (``robot.subject`` scales walking), the controllers' and the plant's.
    controllers : sequence of str
        Names of :data:`exo_pin.controllers.CONTROLLERS` (default all).
    modes : sequence of str
        Movements of :data:`COMPARE_MODES`: Fig 10's (``sequential``, ``simultaneous``) and
        ``walking`` (a run per walking class: ``walking_slow``, ``walking_fast`` and ``walking_cgm23_spont``;
        :func:`movement_trajectories`).
    speed_deg_s : float
        Joint speed of Fig 10's movements, deg/s.
    sampling : Sampling, optional
        The control rate, the digital loop (every controller then designed for it) and the integrator
        (:class:`exo_pin.sampling.Sampling`; default 1 kHz, continuous, ``implicit``).
    net : InverseDynamicsModel, str or Path, optional
        The hybrid's network (:func:`exo_pin.controllers.network_for`; default the shipped ``lagrangian``).
    progress : bool
        Show a progress bar on stderr.
    walking_seconds : float
        Length of the walking runs, s.
    workers : int, optional
        Processes the runs spread over (:func:`exo_pin.studies.parallel.run_jobs`; default every core;
        the numbers do not depend on it).
    stance : {"none", "insole", "exact"}, optional
        The walking runs on the ground (``compare --stance``): the plant under the normative stance
        (:func:`exo_pin.stance.walking_load.walking_stance`), the controllers knowing it through that
        ``--grf-sensing`` (:func:`exo_pin.sim.sensing.load_aware`); default None, the hanging leg.

    Returns
    -------
    dict
        ``{movement: {controller: SimResult}}``.
    """
    sampling = Sampling.of(sampling)
    out: dict[str, dict[str, SimResult]] = {}
    net = network_for(controllers, net)
    trajs = {k: v for mode in modes
             for k, v in movement_trajectories(mode, robot.subject, speed_deg_s, sampling.rate_hz, walking_seconds).items()}
    bar = progress_bar(len(trajs) * len(controllers), "compare", progress)
    keys, jobs = [], []
    for mode, traj in trajs.items():
        plant = movement_plant(robot, mode, traj, stance)
        for name in controllers:
            ctl = make_controller(name, robot, sampling=sampling, net=net)
            if plant.load is not None:
                from ..sim.sensing import load_aware

                ctl = load_aware(ctl, plant, traj, sampling.rate_hz, stance, delay_ticks=sampling.delay_ticks,
                                 scheme=sampling.scheme)
            keys.append((mode, name))
            jobs.append(partial(simulate, ctl, plant, traj, sampling))
    results = run_jobs(jobs, workers, on_result=lambda i: bar.update())
    bar.close()
    for (mode, name), res in zip(keys, results):
        out.setdefault(mode, {})[name] = res
    return out


def movement_plant(robot: Robot, mode: str, traj, stance: str | None) -> Plant:
    """The plant of one movement of the comparison: on the ground under the normative stance
    (:func:`exo_pin.stance.walking_load.walking_stance`) for a walking run with ``stance``, else the hanging leg.

    Parameters
    ----------
    robot : Robot
        The subject's model.
    mode : str
        The movement's name (``walking_slow``, ...; :func:`movement_trajectories`).
    traj : Trajectory
        Its reference.
    stance : str or None
        The sensing of ``compare --stance``, or None.

    Returns
    -------
    Plant
    """
    if stance is None or not mode.startswith("walking_"):
        return Plant(robot)
    from ..motion.walking import leg_length_m
    from ..stance.walking_load import walking_stance

    subject = robot.subject
    load = walking_stance(robot, traj, mode.removeprefix("walking_"), subject.mass_kg, leg_length_m(subject.height_m))
    return Plant(robot, load=load)


def check_comparison(nv: int, controllers: Sequence[str], modes: Sequence[str], speed_deg_s: float, control_rate_hz: float,
                     walking_seconds: float, names: dict[str, str] | None = None) -> None:
    """Refuse, before any run, a comparison whose movements are too short or whose results (every
    controller's run on every movement, all kept for the report) cannot fit the machine's memory.

    Parameters
    ----------
    nv : int
        The leg's joints.
    controllers, modes : sequence of str
        As :func:`run_comparison` takes them.
    speed_deg_s, control_rate_hz, walking_seconds : float
        Fig 10's joint speed, the control rate and the walking runs' length.
    names : dict, optional
        How the messages name ``speed``, ``rate`` and ``walking`` (default the parameters'; the
        command line passes its options).

    Raises
    ------
    ExoPinError, ResourceError
        As :func:`exo_pin.motion.trajectory.check_movement`, naming the option at fault.
    """
    from ..motion.movements import paper_motion_duration
    from ..motion.trajectory import check_movement
    from ..sim.results import bytes_per_tick

    names = {"speed": "speed_deg_s", "rate": "control_rate_hz", "walking": "walking_seconds", **(names or {})}
    per_tick, total = bytes_per_tick(nv) * max(1, len(controllers)), 0.0
    for mode in modes:
        walking = mode == "walking" or mode.startswith("walking_")
        runs = len(WALKING_CLASSES) if mode == "walking" else 1
        duration = walking_seconds if walking else paper_motion_duration(mode, speed_deg_s)
        what = (f"{names['walking']} {walking_seconds:g}" if walking
                else f"the {mode} movement at {names['speed']} {speed_deg_s:g}")
        check_movement(duration, control_rate_hz, motion=what, rate=names["rate"], bytes_per_sample=per_tick * runs)
        total += runs * (duration * control_rate_hz + 1) * per_tick
    check_memory(total, f"the comparison ({len(controllers)} controllers x {', '.join(modes)} at {names['rate']} "
                        f"{control_rate_hz:g} Hz)", fix=f"lower {names['rate']} or compare fewer movements")


def max_error_table(results: dict[str, SimResult], mode: str) -> str:
    """Table 6 (sequential) or 7 (simultaneous): our maximum |error| per joint beside the paper's.

    Parameters
    ----------
    results : dict
        ``{controller: SimResult}`` of one movement.
    mode : str
        The movement; one without a paper table (walking) gives our rows only.

    Returns
    -------
    str
        A Markdown table, deg; a diverged run is marked ``(diverged)``.
    """
    label, paper = TABLES_6_7.get(mode, ("", {}))
    rows = []
    for name, res in results.items():
        m = res.metrics()
        tag = " (diverged)" if m["diverged"] else ""
        rows.append([f"{name}{tag}", "ours", *m["max_abs_error_deg"]])
        if name in paper:
            rows.append(["", f"paper ({label})", *paper[name]])
    return markdown_table(["controller", "source"] + [f"joint {j}" for j in range(1, 8)], rows)


def metric_table(results: dict[str, SimResult], key: str, extra: tuple[str, ...] = ()) -> str:
    """One per-joint metric of every controller, plus scalar columns.

    Parameters
    ----------
    results : dict
        ``{controller: SimResult}`` of one movement.
    key : str
        A per-joint entry of :meth:`exo_pin.sim.results.SimResult.metrics` (``rms_error_deg``, ...).
    extra : tuple of str
        Scalar entries added as columns (``mean_tick_us``).

    Returns
    -------
    str
        A Markdown table.
    """
    rows = []
    for name, res in results.items():
        m = res.metrics()
        rows.append([name, *m[key], *(m[e] for e in extra)])
    return markdown_table(["controller"] + [f"joint {j}" for j in range(1, 8)] + list(extra), rows)


def write_report(results: dict[str, dict[str, SimResult]], output: str | Path, robustness=None,
                 settings: dict | None = None, stability: dict | None = None, plots: bool = True,
                 record: dict | None = None) -> Path:
    """Write ``report.md``, ``results.json``, the figures (Figs 14-28) and each run's folder.

    They are written into a hidden folder inside ``output`` and moved into place when all are written
    (:func:`exo_pin.util.writing.staged`): an interruption, a kill or a full disk leaves the comparison that was
    there (an earlier subject's, its figures included) whole, and whatever else ``output`` holds is kept.

    Parameters
    ----------
    results : dict
        ``{movement: {controller: SimResult}}`` (:func:`run_comparison`); each run is written to
        ``runs/MOVEMENT/CONTROLLER/`` (:meth:`~exo_pin.sim.results.SimResult.write`).
    output : str or Path
        The report's folder.
    robustness : dict, optional
        ``{movement: run_robustness(...)}``: one table per movement
        (:func:`~exo_pin.studies.robustness.robustness_table`), and the adaptive estimate's.
    settings : dict, optional
        What the study ran with, the report's first line.
    stability : dict, optional
        :func:`exo_pin.stability.stability_report` (eq 48, Table 3, the sampled loop).
    plots : bool
        Draw the figures.
    record : dict, optional
        More entries for ``results.json`` (``exo-pin compare``: what ``--envelope`` found).

    Returns
    -------
    Path
        The report.
    """
    out = Path(output)
    with staged(out, "comparison", replaces=_earlier_figures(out)) as stage:  # the old comparison stays until the new is whole
        _write_comparison(results, stage, robustness, dict(settings or {}), stability, plots, record or {})
    return out / "report.md"


REPORT_FILES = ("runs", "results.json", "report.md")
"""What a comparison's folder holds besides its figures (:func:`write_report`; the figures are listed in
``results.json``'s ``figures``)."""


def _earlier_figures(out: Path) -> list[str]:
    """The figures of the comparison already in ``out`` (its ``results.json``), replaced with it."""
    from ..util.reading import read_json

    try:
        figures = read_json(out / "results.json", "compare").get("figures", [])
    except ValueError:
        return []
    return [f for f in figures if isinstance(f, str) and f.endswith(".png") and Path(f).name == f] \
        if isinstance(figures, list) else []


def _write_comparison(results: dict[str, dict[str, SimResult]], out: Path, robustness, settings: dict,
                      stability: dict | None, plots: bool, record: dict) -> None:
    """:func:`write_report`'s files, into ``out`` (the stage)."""
    summary: dict = {"settings": settings, "runs": {}, **record}
    lines = ["# Controller comparison", ""]
    if settings:
        lines += ["Settings: " + ", ".join(f"{k} = {v}" for k, v in settings.items()) + ".", ""]
    for mode, by_ctl in results.items():
        summary["runs"][mode] = {}
        for name, res in by_ctl.items():
            res.write(out / "runs" / mode / name)
            summary["runs"][mode][name] = res.metrics()
        label = (TABLES_6_7[mode][0] if mode in TABLES_6_7 else
                 "another laboratory's walking, never trained on" if mode.removeprefix("walking_") in EVALUATION_CLASSES
                 else "normative walking, not in the paper")
        lines += [f"## {mode.replace('_', ' ').capitalize()} movement ({label})", "",
                  "Maximum absolute tracking error, deg:", "", max_error_table(by_ctl, mode), "",
                  "RMS tracking error, deg, and controller compute time per tick (us):", "",
                  metric_table(by_ctl, "rms_error_deg", ("mean_tick_us",)), "",
                  "Peak absolute torque, N m:", "", metric_table(by_ctl, "peak_abs_torque_nm"), ""]
    if robustness:
        summary["robustness"] = robustness
        for movement, rob in robustness.items():
            lines += [f"## Robustness, {movement.replace('_', ' ')} movement (worst joint's maximum |error|, deg)", "",
                      robustness_table(rob), ""]
            est = estimate_table(rob)
            if est:
                lines += ["Adaptive control's parameter estimate: relative distance from the plant's parameters "
                          "(length-scaled pseudo-inertias; 0 = exact):", "", est, ""]
    if stability:
        summary["stability"] = stability
        lines += stability_section(stability)
    if plots:
        figs = comparison_figures(results, out)
        summary["figures"] = figs
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    write_text(out / "results.json", json.dumps(summary, indent=1, default=_json_default))
    write_text(out / "report.md", "\n".join(lines))


@dataclass
class ComparisonStudy:
    """What :func:`comparison_study` ran and wrote.

    Parameters
    ----------
    results : dict
        ``{movement: {controller: SimResult}}``, as :func:`run_comparison` returns it.
    robustness : dict or None
        ``{movement: {scenario: {controller: metrics}}}``
        (:func:`~exo_pin.studies.robustness.run_robustness`), or None where it did not run.
    stability : dict
        :func:`exo_pin.stability.stability_report` of the hybrid's PD at the control rate (eq 48, Table 3).
    report : Path
        The ``report.md`` written.
    """

    results: dict[str, dict[str, SimResult]]
    robustness: dict[str, dict[str, dict[str, dict]]] | None
    stability: dict
    report: Path

    @property
    def diverged(self) -> bool:
        """Whether a run of the comparison diverged (``exo-pin compare`` then exits with status 1)."""
        return any(r.diverged for by in self.results.values() for r in by.values())


def comparison_study(robot: Robot, output: str | Path, controllers: Sequence[str] = tuple(CONTROLLERS),
                     modes: Sequence[str] = COMPARE_MODES, speed_deg_s: float = DEFAULT_SPEED_DEG_S,
                     sampling: Sampling | None = None, coefficients: str | Path = "paper", net=None,
                     robustness: bool = True, extra_scenarios: Sequence[Scenario] = (),
                     walking_seconds: float | None = None, plots: bool = True, progress: bool = True,
                     before_robustness: Callable[[], object] | None = None,
                     record: dict | None = None, stance: str | None = None) -> ComparisonStudy:
    """The comparison study: Tables 6-7 and the walking rows, robustness, stability, the report.

    Runs :func:`run_comparison`, then (``robustness``) :func:`~exo_pin.studies.robustness.run_robustness`
    on each movement of :func:`~exo_pin.studies.robustness.robustness_movements`, then
    :func:`exo_pin.stability.stability_report` (eq 48, Table 3, the sampled loop), and writes
    everything with :func:`write_report`. Every subject's model is rendered once.

    Parameters
    ----------
    robot : Robot
        The subject's model (``robot.subject``), the controllers' and the plant's.
    output : str or Path
        The report's folder.
    controllers, modes : sequence of str
        Controllers (:data:`exo_pin.controllers.CONTROLLERS`) and movements (:data:`COMPARE_MODES`).
    speed_deg_s : float
        The movements' joint speed, deg/s.
    sampling : Sampling, optional
        The control rate, the integrator and the digital loop (:class:`exo_pin.sampling.Sampling`; default 1 kHz,
        continuous): with a digital loop every controller's gains are designed for it
        (:func:`exo_pin.controllers.tuning.digital_setting`) and the held-out subjects get ``robot``'s actuators.
    coefficients : str or Path
        ``robot``'s coefficient set: the held-out subjects' models use it, the report records it.
    net : InverseDynamicsModel, str or Path, optional
        The hybrid's network: a model, a shipped name or a checkpoint folder, resolved here once
        (:func:`exo_pin.controllers.network_for`; default :data:`exo_pin.networks.checkpoint.DEFAULT_NETWORK`);
        the report records its name.
    robustness : bool
        Run the robustness tables.
    extra_scenarios : sequence of Scenario
        Joined to the first robustness movement's scenarios (``exo-pin compare --trajectory``).
    walking_seconds : float, optional
        Length of the walking runs (default :data:`WALKING_SECONDS`); when given, the report records it.
    plots, progress : bool
        Draw Figs 14-28; show progress bars on stderr.
    before_robustness : callable, optional
        Called once before the robustness runs (the demo announces its step).
    record : dict, optional
        More entries for ``results.json`` (:func:`write_report`).
    stance : {"none", "insole", "exact"}, optional
        The comparison's walking runs on the ground, sensed so (:func:`run_comparison`); the robustness tables stay
        on the hanging leg.

    Returns
    -------
    ComparisonStudy
        The results, the robustness tables, the stability analysis and the report's path.

    Raises
    ------
    ExoPinError
        A bad option (an unknown movement, a non-positive ``walking_seconds``, a run too short
        or too large: :func:`check_comparison`), or a ``net``
        that cannot be loaded (:class:`~exo_pin.errors.CheckpointError`).
    """
    from ..stability.continuous import stability_report

    sampling = Sampling.of(sampling)
    rate, digital = sampling.rate_hz, sampling.digital
    net = network_for(controllers, net)
    seconds = WALKING_SECONDS if walking_seconds is None else walking_seconds
    check_comparison(robot.model.nv, controllers, modes, speed_deg_s, rate, seconds)
    results = run_comparison(robot, controllers, modes, speed_deg_s, sampling, net=net, progress=progress,
                             walking_seconds=seconds, stance=stance)
    rob = None
    if robustness:
        if before_robustness is not None:
            before_robustness()
        extra = tuple(extra_scenarios)
        robots = scenario_robots(ROBUSTNESS_SCENARIOS + extra, coefficients, robot.actuators)  # each subject once
        rob = {mv: run_robustness(robot, ROBUSTNESS_SCENARIOS + (extra if i == 0 else ()), controllers, mv, speed_deg_s,
                                  sampling, net=net, progress=progress, walking_seconds=seconds, robots=robots)
               for i, mv in enumerate(robustness_movements(modes))}
    stability = stability_report(robot, rate_hz=rate)  # the hybrid's gains, HYBRID_KP and HYBRID_KV
    if digital is not None:
        from ..controllers.tuning import digital_report

        stability["digital"] = digital_report(robot, rate, digital)
    settings = {"subject": str(robot.subject), "speed_deg_s": speed_deg_s, "control_rate_hz": rate,
                "scheme": sampling.scheme, "coefficients": coefficients,
                "network": None if net is None else net.network_name,
                **({"walking_seconds": walking_seconds} if walking_seconds is not None and "walking" in modes else {}),
                **({"stance": {"load": "normative stance (exo_pin.stance.walking_load) on the walking runs",
                               "sensing": stance}} if stance is not None and "walking" in modes else {}),
                **({"digital": sampling.digital_summary()} if digital is not None else {}),
                **({"actuators": robot.actuators.summary()} if robot.actuators is not None else {})}
    report = write_report(results, output, rob, settings, stability, plots=plots, record=record)
    return ComparisonStudy(results, rob, stability, report)


def _json_default(x):
    if isinstance(x, complex):
        return [x.real, x.imag]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x)}")

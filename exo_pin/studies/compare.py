"""The paper's controller comparison (Tables 6-7, Figs 14-28) and robustness beyond it.

:func:`run_comparison` runs every controller on the same plant, motion, control rate and
integrator; :func:`write_report` writes the tables (ours beside the paper's Tables 6-7, from
:mod:`exo_pin.paper`), the figures and a Markdown report, every table through
:func:`exo_pin.report.markdown_table`. The paper does not say at which joint speed Tables 6-7
were measured; the default :data:`exo_pin.motion.movements.DEFAULT_SPEED_DEG_S` (Table 2's fastest,
100 deg/s, the hardest) is our choice, and ``speed_deg_s`` changes it. So are the held-out
subjects of the robustness scenarios (65 in / 195 lb, 72 in / 155 lb: off Table 2's grid).

Beyond the paper, the movement ``walking`` (:data:`COMPARE_MODES`) runs every controller on the
normative mean walking curves (:func:`exo_pin.motion.walking.walking_motion`) of the slow and the fast
class, scaled to the subject's leg: Table 6-style rows, without paper values (it has none).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..controllers import CONTROLLERS, make_controller
from ..errors import ExoPinError
from ..model import load_subject
from ..motion.movements import DEFAULT_SPEED_DEG_S, MODES, paper_motion
from ..motion.trajectory import Trajectory
from ..paper import TABLE6 as PAPER_TABLE6  # re-exported: Table 6 as printed
from ..paper import TABLE7 as PAPER_TABLE7  # re-exported: Table 7 as printed
from ..paper import TABLES_6_7
from ..report import fmt, markdown_table  # markdown_table re-exported: the one table builder
from ..simulate import Plant, SimResult, simulate
from ..subject import DEFAULT_SUBJECT, Subject

__all__ = ["COMPARE_MODES", "WALKING_CLASSES", "WALKING_SECONDS", "movement_trajectories", "robustness_movements",
           "estimate_table",
           "PAPER_TABLE6", "PAPER_TABLE7", "Scenario", "ROBUSTNESS_SCENARIOS", "run_comparison",
           "run_robustness", "write_report", "max_error_table", "metric_table", "robustness_table", "markdown_table"]


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="run", disable=not enabled, leave=False)


COMPARE_MODES = (*MODES, "walking")
"""Movements of the comparison: Fig 10's two, and normative walking (both classes)."""
WALKING_CLASSES = ("slow", "fast")
WALKING_SECONDS = 5.0
"""Length of the comparison's walking runs: four to five strides."""


def movement_trajectories(mode: str, subject: Subject, speed_deg_s: float = DEFAULT_SPEED_DEG_S,
                          control_rate_hz: float = 1000.0, walking_seconds: float = WALKING_SECONDS
                          ) -> dict[str, Trajectory]:
    """The trajectories of one movement of :data:`COMPARE_MODES`, by result name
    (``walking`` gives ``walking_slow`` and ``walking_fast``, ``walking_seconds`` long, scaled to
    ``subject``'s leg; ``walking_slow`` or ``walking_fast`` alone gives that one)."""
    if mode == "walking" or mode.removeprefix("walking_") in WALKING_CLASSES:
        from ..motion.walking import leg_length_m, walking_motion

        if not (walking_seconds > 0 and np.isfinite(walking_seconds)):
            raise ExoPinError(f"walking_seconds: must be positive, got {walking_seconds!r}")
        leg = leg_length_m(subject.height_m)
        classes = WALKING_CLASSES if mode == "walking" else (mode.removeprefix("walking_"),)
        return {f"walking_{c}": walking_motion(c, walking_seconds, control_rate_hz, leg) for c in classes}
    return {mode: paper_motion(mode, speed_deg_s, control_rate_hz)}


def robustness_movements(modes) -> tuple[str, ...]:
    """The movements the robustness study runs on for a comparison of ``modes``: the simultaneous
    movement (the paper's harder one), and both walking classes when ``walking`` is compared."""
    return ("simultaneous", *(f"walking_{c}" for c in WALKING_CLASSES if "walking" in modes))


def run_comparison(subject: Subject = DEFAULT_SUBJECT, controllers=tuple(CONTROLLERS), modes=MODES,
                   speed_deg_s: float = DEFAULT_SPEED_DEG_S, control_rate_hz: float = 1000.0, scheme: str = "implicit",
                   coefficients: str = "paper", net=None, progress: bool = True,
                   walking_seconds: float = WALKING_SECONDS) -> dict[str, dict[str, SimResult]]:
    """Every controller on each movement for ``subject``: ``{movement: {controller: result}}``.

    Movements: Fig 10's (``sequential``, ``simultaneous``) and ``walking`` (two runs,
    ``walking_slow`` and ``walking_fast``; :func:`movement_trajectories`). Same plant (the
    subject's model with friction), rate and integrator for all; the controllers' gains come
    from the common tuning procedure (:mod:`exo_pin.controllers.tuning`). ``net``: the hybrid's
    network (a shipped name, a folder or a network; default the shipped ``paper``).
    """
    from ..networks import resolve

    robot = load_subject(subject, coefficients, geometry=False)
    out: dict[str, dict[str, SimResult]] = {}
    net = resolve(net) if "hybrid" in controllers else None
    trajs = {k: v for mode in modes
             for k, v in movement_trajectories(mode, subject, speed_deg_s, control_rate_hz, walking_seconds).items()}
    bar = _progress(len(trajs) * len(controllers), "compare", progress)
    for mode, traj in trajs.items():
        out[mode] = {}
        for name in controllers:
            bar.set_postfix_str(f"{mode} {name}")
            opts = {"net": net} if (name == "hybrid" and net is not None) else {}
            out[mode][name] = simulate(make_controller(name, robot, control_rate_hz=control_rate_hz, **opts), Plant(robot), traj,
                                       scheme=scheme, control_rate_hz=control_rate_hz)
            bar.update()
    bar.close()
    return out


@dataclass
class Scenario:
    """One robustness condition: plant options, and optionally another subject or trajectory."""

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
    Scenario("subject_65_195", "held-out subject 65 in / 195 lb (not a grid point)", subject=Subject.from_imperial(65, 195)),
    Scenario("subject_72_155", "held-out subject 72 in / 155 lb (not a grid point)", subject=Subject.from_imperial(72, 155)),
)


def run_robustness(scenarios=ROBUSTNESS_SCENARIOS, subject: Subject = DEFAULT_SUBJECT, controllers=tuple(CONTROLLERS),
                   mode: str = "simultaneous", speed_deg_s: float = DEFAULT_SPEED_DEG_S,
                   control_rate_hz: float = 1000.0, scheme: str = "implicit", coefficients: str = "paper", net=None,
                   progress: bool = True, walking_seconds: float = WALKING_SECONDS) -> dict[str, dict[str, dict]]:
    """Metrics of every controller under each scenario: ``{scenario: {controller: metrics}}``.

    ``mode``: one movement (``sequential``, ``simultaneous``, ``walking_slow``, ``walking_fast``;
    walking is scaled to each scenario's subject). The controllers always use the nominal model
    of the scenario's subject; the plant differs.
    """
    from ..networks import resolve

    if mode == "walking":
        raise ExoPinError("mode: the robustness study runs one movement; name walking_slow or walking_fast")
    out: dict[str, dict[str, dict]] = {}
    net = resolve(net) if "hybrid" in controllers else None
    bar = _progress(len(scenarios) * len(controllers), f"robustness {mode}", progress)
    for sc in scenarios:
        who = sc.subject or subject
        robot = load_subject(who, coefficients, geometry=False)
        traj = sc.trajectory if sc.trajectory is not None else movement_trajectories(
            mode, who, speed_deg_s, control_rate_hz, walking_seconds)[mode]
        out[sc.name] = {}
        for name in controllers:
            bar.set_postfix_str(f"{sc.name} {name}")
            opts = {"net": net} if (name == "hybrid" and net is not None) else {}
            res = simulate(make_controller(name, robot, control_rate_hz=control_rate_hz, **opts),
                           Plant(robot, **sc.plant), traj, scheme=scheme, control_rate_hz=control_rate_hz)
            out[sc.name][name] = res.metrics()
            bar.update()
    bar.close()
    return out


def max_error_table(results: dict[str, SimResult], mode: str) -> str:
    """Table 6 (sequential) or 7 (simultaneous): our maximum |error| per joint beside the paper's
    (another movement, such as walking: ours only)."""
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
    """One per-joint metric of every controller, plus scalar columns ``extra``."""
    rows = []
    for name, res in results.items():
        m = res.metrics()
        rows.append([name, *m[key], *(m[e] for e in extra)])
    return markdown_table(["controller"] + [f"joint {j}" for j in range(1, 8)] + list(extra), rows)


def _worst(m: dict, key: str):
    """A run's worst joint's ``key``, or where it diverged (never a number for a diverged run)."""
    return f"diverged at {m['duration_s']:.3g} s" if m["diverged"] else max(m[key])


def robustness_table(rob: dict[str, dict[str, dict]], key: str = "max_abs_error_deg") -> str:
    """Worst joint's value of ``key`` per scenario (rows) and controller (columns); a diverged run
    reads ``diverged at T s`` (T from the run's start)."""
    controllers = list(next(iter(rob.values())))
    rows = [[sc] + [_worst(by_ctl[c], key) for c in controllers] for sc, by_ctl in rob.items()]
    return markdown_table(["scenario"] + controllers, rows)


def estimate_table(rob: dict[str, dict[str, dict]], controller: str = "adaptive") -> str | None:
    """An adaptive controller's parameter estimate per scenario: its relative distance from the
    plant's parameters (initial, final, largest) and whether it stayed physically consistent;
    None if no scenario ran it."""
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


def _plots(results: dict[str, dict[str, SimResult]], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    fig_numbers = {"sequential": (17, 18, 19), "simultaneous": (14, 15, 16)}

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)

    def joints_figure(series, ylabel, title, name, log=False, legend=None):
        """Seven stacked joint panels; ``series`` is (label, t, values (n, 7), plot kwargs)."""
        fig, axes = plt.subplots(7, 1, figsize=(9, 12), sharex=True)
        for j, ax in enumerate(axes):
            for label, t, y, style in series:
                ax.plot(t, y[:, j], label=label, **style)
            ax.set_ylabel(ylabel.format(j + 1))
            if log:
                ax.set_yscale("log")
        if legend:
            axes[0].legend(loc="upper right", **legend)
        axes[-1].set_xlabel("t (s)")
        fig.suptitle(title)
        save(fig, name)

    def numbered(num, title, stem):
        """A figure's title and file name, with the paper's figure number where it has one."""
        return (f"Fig {num}: " if num else "") + title, f"fig{num}_{stem}.png" if num else f"{stem}.png"

    ref_style = {"color": "k", "linestyle": "--"}
    for mode, by_ctl in results.items():
        ft, fe, fs = fig_numbers.get(mode, (None, None, None))  # walking: the same figures, no paper numbers
        if "hybrid" in by_ctl:
            r = by_ctl["hybrid"]
            joints_figure([("reference", r.t, np.degrees(r.q_ref), {**ref_style, "lw": 1.2}),
                           ("actual", r.t, np.degrees(r.q), {"lw": 0.9})], "q{} (deg)",
                          *numbered(ft, f"hybrid, {mode} movement, reference and actual", f"hybrid_tracking_{mode}"),
                          legend={"fontsize": 8})
            joints_figure([(None, r.t, np.degrees(r.error), {"lw": 0.9})], "e{} (deg)",
                          *numbered(fe, f"hybrid, {mode} movement, tracking error", f"hybrid_error_{mode}"))
            if r.tau_ff is not None:
                joints_figure([("network (feedforward)", r.t, r.tau_ff, {"lw": 0.9}),
                               ("PD (feedback)", r.t, r.tau_fb, {"lw": 0.9})], "tau{} (N m)",
                              *numbered(fs, f"hybrid, {mode} movement, torque split", f"hybrid_torque_split_{mode}"),
                              legend={"fontsize": 8})
        # Fig 22: every controller's tracking; and every controller's error on one page.
        # The reference from the longest run (a diverged run stops early).
        r = max(by_ctl.values(), key=lambda x: x.t.size)
        many = {"fontsize": 7, "ncol": 3}
        joints_figure([(n, x.t, np.degrees(x.q), {"lw": 0.8}) for n, x in by_ctl.items()]
                      + [("reference", r.t, np.degrees(r.q_ref), {**ref_style, "lw": 1.0})],
                      "q{} (deg)", *numbered(22 if ft else None, f"tracking, every controller, {mode} movement",
                                        f"tracking_{mode}"), legend=many)
        joints_figure([(n, x.t, np.degrees(np.abs(x.error)) + 1e-7, {"lw": 0.8}) for n, x in by_ctl.items()],
                      "|e{}| (deg)", f"|error| of every controller, {mode} movement", f"errors_all_{mode}.png",
                      log=True, legend=many)
    # Figs 23-28: each controller's torques, one column per movement (sequential, simultaneous, walking).
    names = list(next(iter(results.values())))
    fig_of = {"hybrid": 23, "ctc": 24, "mrctc": 25, "smc": 26, "adaptive": 27, "lqr": 28}
    for name in names:
        fig, axes = plt.subplots(7, len(results), figsize=(5 * len(results), 12), sharex="col", squeeze=False)
        for c, (mode, by_ctl) in enumerate(results.items()):
            r = by_ctl[name]
            for j in range(7):
                axes[j, c].plot(r.t, r.tau[:, j], lw=0.8)
                axes[j, c].set_ylabel(f"tau{j + 1} (N m)")
            axes[0, c].set_title(mode)
            axes[-1, c].set_xlabel("t (s)")
        title, file_name = numbered(fig_of.get(name), f"joint torques, {name}", f"torques_{name}")
        fig.suptitle(title)
        save(fig, file_name)
    return written


def write_report(results: dict[str, dict[str, SimResult]], output: str | Path, robustness=None,
                 settings: dict | None = None, stability: dict | None = None, plots: bool = True) -> Path:
    """Write ``report.md``, ``results.json``, the figures and each run's metrics/time series.

    ``robustness``: ``{movement: run_robustness(...)}``, one table per movement. Returns the
    report's path.
    """
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    settings = dict(settings or {})
    summary: dict = {"settings": settings, "runs": {}}
    lines = ["# Controller comparison", ""]
    if settings:
        lines += ["Settings: " + ", ".join(f"{k} = {v}" for k, v in settings.items()) + ".", ""]
    for mode, by_ctl in results.items():
        summary["runs"][mode] = {}
        for name, res in by_ctl.items():
            res.write(out / "runs" / mode / name)
            summary["runs"][mode][name] = res.metrics()
        label = TABLES_6_7[mode][0] if mode in TABLES_6_7 else "normative walking, not in the paper"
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
        rows = [[j["joint"], j["m_min"], j["m_max"], f"{j['min_rate_hz']:,.0f}"] for j in stability["joints"]]
        lines += ["## Stability of the hybrid's PD", "",
                  f"Continuous time (eq 48, Table 3): s^2 + {stability['kv']:g} s + {stability['kp']:g}, Routh first "
                  "column " + ", ".join(f"{r[0]:g}" for r in stability["routh"]) + ": stable for any positive gains.", "",
                  "Sampled at a rate with a zero-order hold, per joint at its lightest posture over the range of motion:", "",
                  markdown_table(["joint", "min M_jj (kg m^2)", "max M_jj", "lowest stable rate (Hz)"], rows), "",
                  f"Coupled leg (lambda_min(M) = {fmt(stability['coupled']['lambda_min'])} kg m^2): lowest stable rate "
                  f"{stability['coupled']['min_rate_hz']:,.0f} Hz.", ""]
    if plots:
        figs = _plots(results, out)
        summary["figures"] = figs
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    (out / "results.json").write_text(json.dumps(summary, indent=1, default=_json_default), encoding="utf-8")
    report = out / "report.md"
    report.write_text("\n".join(lines), encoding="utf-8")
    return report


def _json_default(x):
    if isinstance(x, complex):
        return [x.real, x.imag]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x)}")

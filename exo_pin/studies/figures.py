"""The comparison's figures (Figs 14-28, and the same for walking), drawn over every core.

The paper's numbers where a figure has one: the hybrid's tracking, error and torque split on each
movement (Figs 14-19), every controller's tracking (Fig 22) and each controller's torques
(Figs 23-28); beyond the paper, every controller's |error| on a log scale, and the digital loop's
velocity estimate.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from ..sim.results import SimResult
from ..util.writing import save_figure
from .parallel import run_jobs

__all__ = ["comparison_figures"]


_FIG_NUMBERS = {"sequential": (17, 18, 19), "simultaneous": (14, 15, 16)}
"""The paper's numbers of the hybrid's tracking, error and torque split figures, by movement."""
_TORQUE_FIGS = {"hybrid": 23, "ctc": 24, "mrctc": 25, "smc": 26, "adaptive": 27, "lqr": 28}
_REF_STYLE = {"color": "k", "linestyle": "--"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, name: str) -> str:
    fig.tight_layout()
    save_figure(fig, out / name, dpi=110)
    _pyplot().close(fig)
    return name


def _numbered(num, title: str, stem: str) -> tuple[str, str]:
    """A figure's title and file name, with the paper's figure number where it has one."""
    return (f"Fig {num}: " if num else "") + title, f"fig{num}_{stem}.png" if num else f"{stem}.png"


def _joints(out: Path, series, ylabel: str, title: str, name: str, log: bool = False, legend=None) -> str:
    """Seven stacked joint panels; ``series`` is (label, t, values (n, 7), plot kwargs)."""
    fig, axes = _pyplot().subplots(7, 1, figsize=(9, 12), sharex=True)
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
    return _save(fig, out, name)


def _torques(out: Path, results: dict[str, dict[str, SimResult]], name: str) -> str:
    """Figs 23-28: one controller's torques, one column per movement."""
    fig, axes = _pyplot().subplots(7, len(results), figsize=(5 * len(results), 12), sharex="col", squeeze=False)
    for c, (mode, by_ctl) in enumerate(results.items()):
        r = by_ctl[name]
        for j in range(7):
            axes[j, c].plot(r.t, r.tau[:, j], lw=0.8)
            axes[j, c].set_ylabel(f"tau{j + 1} (N m)")
        axes[0, c].set_title(mode)
        axes[-1, c].set_xlabel("t (s)")
    title, file_name = _numbered(_TORQUE_FIGS.get(name), f"joint torques, {name}", f"torques_{name}")
    fig.suptitle(title)
    return _save(fig, out, file_name)


def _movement_jobs(out: Path, mode: str, by_ctl: dict[str, SimResult]) -> list[Callable[[], str]]:
    """One movement's figures: the hybrid's (Figs 14-19), every controller's tracking (Fig 22) and
    |error|, and the digital loop's velocity estimate."""
    jobs = []
    ft, fe, fs = _FIG_NUMBERS.get(mode, (None, None, None))  # walking: the same figures, no paper numbers
    r = by_ctl.get("hybrid")  # Figs 14-19 are the hybrid's
    if r is not None:
        jobs.append(partial(_joints, out, [("reference", r.t, np.degrees(r.q_ref), {**_REF_STYLE, "lw": 1.2}),
                                           ("actual", r.t, np.degrees(r.q), {"lw": 0.9})], "q{} (deg)",
                            *_numbered(ft, f"hybrid, {mode} movement, reference and actual", f"hybrid_tracking_{mode}"),
                            legend={"fontsize": 8}))
        jobs.append(partial(_joints, out, [(None, r.t, np.degrees(r.error), {"lw": 0.9})], "e{} (deg)",
                            *_numbered(fe, f"hybrid, {mode} movement, tracking error", f"hybrid_error_{mode}")))
        if r.tau_ff is not None:
            jobs.append(partial(_joints, out, [("network (feedforward)", r.t, r.tau_ff, {"lw": 0.9}),
                                               ("PD (feedback)", r.t, r.tau_fb, {"lw": 0.9})], "tau{} (N m)",
                                *_numbered(fs, f"hybrid, {mode} movement, torque split", f"hybrid_torque_split_{mode}"),
                                legend={"fontsize": 8}))
    r = max(by_ctl.values(), key=lambda x: x.t.size)  # the reference from the longest run (a diverged one stops early)
    many = {"fontsize": 7, "ncol": 3}
    jobs.append(partial(_joints, out, [(n, x.t, np.degrees(x.q), {"lw": 0.8}) for n, x in by_ctl.items()]
                        + [("reference", r.t, np.degrees(r.q_ref), {**_REF_STYLE, "lw": 1.0})], "q{} (deg)",
                        *_numbered(22 if ft else None, f"tracking, every controller, {mode} movement", f"tracking_{mode}"),
                        legend=many))
    jobs.append(partial(_joints, out, [(n, x.t, np.degrees(np.abs(x.error)) + 1e-7, {"lw": 0.8})
                                       for n, x in by_ctl.items()],
                        "|e{}| (deg)", f"|error| of every controller, {mode} movement", f"errors_all_{mode}.png",
                        log=True, legend=many))
    v = by_ctl.get("hybrid", r)
    if v.v_est is not None:
        jobs.append(partial(_joints, out, [("true", v.t, v.v, {"color": "k", "lw": 1.0}),
                                           ("estimated (encoder, filtered difference)", v.t, v.v_est, {"lw": 0.7})],
                            "qd{} (rad/s)", f"{v.controller}, {mode} movement: true and estimated joint velocity",
                            f"velocity_estimate_{mode}.png", legend={"fontsize": 8}))
    return jobs


def comparison_figures(results: dict[str, dict[str, SimResult]], out: Path) -> list[str]:
    """Figs 14-28 and the walking runs' figures into ``out``; each figure is drawn as one job
    (:func:`exo_pin.studies.parallel.run_jobs`: over every core, a second or so each).

    Parameters
    ----------
    results : dict
        Runs by movement, then by controller (:attr:`exo_pin.studies.compare.ComparisonStudy.results`).
    out : Path
        The report's folder.

    Returns
    -------
    list of str
        The figures' file names, in the order drawn.
    """
    jobs = [job for mode, by_ctl in results.items() for job in _movement_jobs(out, mode, by_ctl)]
    jobs += [partial(_torques, out, results, name) for name in next(iter(results.values()))]
    return run_jobs(jobs)

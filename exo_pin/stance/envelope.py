"""A motion's demand on the joints' drives: its torques and speeds against each drive's envelope (beyond the paper).

:func:`drive_demand` checks any motion's ``(t, tau, qd)`` (a trial's :class:`~exo_pin.stance.moments.TrialMoments`,
a reference's inverse dynamics, a run's torques) against an :class:`~exo_pin.leg.actuators.ActuatorSet`, four ways
per joint (:data:`DEMAND_CHECKS`): ``peak``, |tau| against the peak torque (the current limit); ``envelope``, |tau|
against what the drive delivers in tau's direction at the sample's speed (the peak, less along the voltage line
while motoring, zero beyond the no-load speed: what :meth:`exo_pin.sim.plant.Plant.deliver` saturates to);
``speed``, |qd| against the no-load speed; ``continuous``, the RMS torque against the continuous rating (thermal: the
motor heats with the square of its current; its time is that of |tau| above the rating). Each: whether exceeded,
how long (s, % of the trial), the worst excess (and as % of the rating) and when first. ``envelope`` and ``speed``
are what a drive cannot deliver at all (:data:`UNDELIVERABLE`).

:func:`reference_demand` is a reference's own inverse dynamics against the drives, ``rnea(q, qd, qdd) +
friction(qd)`` on the plant's model (the reflected inertia in its armature, the reducers' friction in the robot's;
with a stance load, its bias at the reference's state), the run's ``reference_ideal_peak_nm`` sample by sample;
:meth:`~exo_pin.leg.actuators.ActuatorSet.known_terms` are part of it already. :func:`plot_drive_demand` draws the
motion's (qd, tau) path over each drive's envelope.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from ..leg.actuators import ActuatorSet
from ..leg.model import Robot
from ..motion.trajectory import Trajectory
from ..util.arguments import of_type
from ..util.writing import save_figure
from .load import inverse_dynamics_along

__all__ = ["DEMAND_CHECKS", "UNDELIVERABLE", "DemandCheck", "DriveDemand", "drive_demand", "reference_demand",
           "plot_drive_demand"]

Vector = NDArray[np.float64]

DEMAND_CHECKS: dict[str, str] = {
    "peak": "|tau| against the drive's peak torque (its current limit)",
    "envelope": "|tau| against the torque the drive delivers in its direction at the sample's speed (the peak torque, "
                "less along the voltage line while motoring, zero beyond the no-load speed): what the plant saturates to",
    "speed": "|qd| against the drive's no-load speed",
    "continuous": "the trial's RMS torque (the thermal equivalent) against the continuous rating; its time is the "
                  "time |tau| spends above the rating",
}
"""The checks of :func:`drive_demand`, by name, with what each compares."""
UNDELIVERABLE = ("envelope", "speed")
"""The checks a drive cannot deliver at all: a joint beyond either exceeds (:meth:`DriveDemand.exceeding`)."""
TOLERANCE = 1e-9
"""Relative tolerance of every comparison (and as much absolute): a demand at its rating is within it."""

_UNITS = {"peak": "nm", "envelope": "nm", "speed": "rad_s", "continuous": "nm"}
_VALUE_KEYS = {"peak": ("peak_abs_torque_nm", "peak_torque_nm"),
               "envelope": ("envelope_worst_torque_nm", "envelope_worst_limit_nm"),
               "speed": ("peak_abs_speed_rad_s", "max_speed_rad_s"),
               "continuous": ("rms_torque_nm", "continuous_torque_nm")}


@dataclass(frozen=True, eq=False)
class DemandCheck:
    """One check of :data:`DEMAND_CHECKS` over every joint; each array has one entry per joint.

    Parameters
    ----------
    name : str
        The check (a key of :data:`DEMAND_CHECKS`).
    value : ndarray
        The demand compared: the peak |tau| (``peak``), |tau| at the worst sample (``envelope``), the peak |qd|
        (``speed``), the RMS torque (``continuous``); N m or rad/s.
    rating : ndarray
        What it is compared with: the peak torque, the torque available at the worst sample, the no-load speed,
        the continuous torque.
    exceeded : ndarray of bool
        Whether the demand goes beyond.
    duration_s, percent : ndarray
        The time beyond (``continuous``: above the rating), s and % of the trial.
    excess : ndarray
        The worst excess (0 where none), in the check's unit (``continuous``: the RMS less the rating).
    excess_percent : ndarray
        ``excess`` as % of the drive's rating (the peak torque for ``peak`` and ``envelope``).
    first_s, worst_s : ndarray
        When the demand first goes beyond, and the worst sample, s (nan where it never does; ``continuous``'s
        worst is the trial as a whole, nan).
    """

    name: str
    value: Vector
    rating: Vector
    exceeded: NDArray[np.bool_]
    duration_s: Vector
    percent: Vector
    excess: Vector
    excess_percent: Vector
    first_s: Vector
    worst_s: Vector


def _durations(t: Vector) -> Vector:
    """Each sample's share of the trial (half the steps on either side): they add up to its span."""
    dt = np.diff(t)
    return np.concatenate([[0.0], dt / 2]) + np.concatenate([dt / 2, [0.0]])


def _beyond(x: Vector, limit: Vector) -> NDArray[np.bool_]:
    return x - limit > TOLERANCE * (1.0 + np.abs(limit))


def _check(name: str, t: Vector, over: NDArray[np.bool_], excess: Vector, value: Vector, rating: Vector,
           scale: Vector) -> DemandCheck:
    """A check from its per-sample mask ``over`` and excess ``excess`` (n, joints); ``value``, ``rating``: (n, joints)
    at each sample, read at the worst one."""
    cols, worst, hit, duration = np.arange(excess.shape[1]), np.argmax(excess, axis=0), over.any(axis=0), _durations(t) @ over
    worst_excess = np.where(hit, np.maximum(excess[worst, cols], 0.0), 0.0)
    return DemandCheck(name, value[worst, cols], rating[worst, cols], hit, duration, 100.0 * duration / (t[-1] - t[0]),
                       worst_excess, 100.0 * worst_excess / scale, np.where(hit, t[np.argmax(over, axis=0)], np.nan),
                       np.where(hit, t[worst], np.nan))


def _continuous(t: Vector, tau: Vector, rating: Vector) -> DemandCheck:
    """The RMS torque against the continuous rating; its time is that of |tau| above the rating."""
    rms, above = np.sqrt(np.mean(tau * tau, axis=0)), _beyond(np.abs(tau), rating)
    duration, exceeded = _durations(t) @ above, _beyond(rms, rating)
    excess = np.where(exceeded, rms - rating, 0.0)
    return DemandCheck("continuous", rms, rating.copy(), exceeded, duration, 100.0 * duration / (t[-1] - t[0]), excess,
                       100.0 * excess / rating, np.where(above.any(axis=0), t[np.argmax(above, axis=0)], np.nan),
                       np.full(rating.shape, np.nan))


def _array(name: str, x: ArrayLike, shape: tuple[int, ...] | None) -> Vector:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ExoPinError(f"{name}: expected an array of numbers", option=name) from None
    if shape is not None and arr.shape != shape:
        raise ExoPinError(f"{name}: expected shape {shape}, got {arr.shape}", option=name)
    if not np.all(np.isfinite(arr)):
        raise ExoPinError(f"{name}: must be finite", option=name)
    return arr


def drive_demand(t: ArrayLike, tau: ArrayLike, qd: ArrayLike, actuators: ActuatorSet, what: str = "") -> DriveDemand:
    """A motion's torques and speeds against each joint's drive (the module docstring's four checks).

    Parameters
    ----------
    t : array_like, shape (n,)
        Times, s; finite, strictly increasing, at least two.
    tau : array_like, shape (n, joints)
        The joint torques the motion needs, N m, one column per drive of ``actuators``.
    qd : array_like, shape (n, joints)
        The joint velocities, rad/s.
    actuators : ActuatorSet
        The drives (any set; the shipped one: ``load_actuators("default")``).
    what : str, optional
        What the motion is, for reports.

    Returns
    -------
    DriveDemand

    Raises
    ------
    ExoPinError
        ``actuators`` not an :class:`~exo_pin.leg.actuators.ActuatorSet`; times not finite, not increasing or
        fewer than two; ``tau`` or ``qd`` not finite or not of shape (n, number of drives).
    """
    of_type("actuators", actuators, ActuatorSet)
    t = _array("t", t, None)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ExoPinError("t: expected at least two strictly increasing times", option="t")
    shape = (t.size, len(actuators.drives))
    tau, qd = _array("tau", tau, shape), _array("qd", qd, shape)
    peak, w0 = actuators.peak_torque, actuators.max_speed
    limit = actuators.torque_limits(tau, qd)
    mag, speed = np.abs(tau), np.abs(qd)
    every = np.ones_like(tau)
    checks = {
        "peak": _check("peak", t, _beyond(mag, peak), mag - peak, mag, peak * every, peak),
        "envelope": _check("envelope", t, _beyond(mag, limit), mag - limit, mag, limit, peak),
        "speed": _check("speed", t, _beyond(speed, w0), speed - w0, speed, w0 * every, w0),
        "continuous": _continuous(t, tau, actuators.continuous_torque),
    }
    return DriveDemand(t, tau, qd, limit, actuators, checks, str(what))


@dataclass(frozen=True, eq=False)
class DriveDemand:
    """What :func:`drive_demand` found: the motion, each sample's available torque and the checks.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times, s.
    tau, qd : ndarray, shape (n, joints)
        The torques, N m, and velocities, rad/s.
    limit : ndarray, shape (n, joints)
        The torque each drive delivers in tau's direction at the sample's speed, N m.
    actuators : ActuatorSet
        The drives.
    checks : dict of str to DemandCheck
        By name, :data:`DEMAND_CHECKS`' order.
    what : str
        What the motion is.
    """

    t: Vector
    tau: Vector
    qd: Vector
    limit: Vector
    actuators: ActuatorSet
    checks: dict[str, DemandCheck]
    what: str = ""

    @property
    def joints(self) -> tuple[str, ...]:
        """The drives' joints, in column order."""
        return tuple(d.joint for d in self.actuators.drives)

    def beyond(self, checks: tuple[str, ...] = UNDELIVERABLE) -> NDArray[np.bool_]:
        """The samples beyond any of ``checks`` (``continuous``: |tau| above the rating), per joint.

        Parameters
        ----------
        checks : tuple of str
            Keys of :data:`DEMAND_CHECKS` (default :data:`UNDELIVERABLE`).

        Returns
        -------
        ndarray of bool, shape (n, joints)
        """
        a = self.actuators
        masks = {"peak": lambda: _beyond(np.abs(self.tau), a.peak_torque),
                 "envelope": lambda: _beyond(np.abs(self.tau), self.limit),
                 "speed": lambda: _beyond(np.abs(self.qd), a.max_speed),
                 "continuous": lambda: _beyond(np.abs(self.tau), a.continuous_torque)}
        out = np.zeros(self.tau.shape, dtype=bool)
        for c in _names(checks):
            out |= masks[c]()
        return out

    def exceeding(self, checks: tuple[str, ...] = UNDELIVERABLE) -> list[str]:
        """The joints that go beyond any of ``checks``, in joint order.

        Parameters
        ----------
        checks : tuple of str
            Keys of :data:`DEMAND_CHECKS` (default :data:`UNDELIVERABLE`: the envelope and the speed).

        Returns
        -------
        list of str
        """
        hit = np.zeros(len(self.joints), dtype=bool)
        for c in _names(checks):
            hit |= self.checks[c].exceeded
        return [j for j, h in zip(self.joints, hit) if h]

    def worst(self, checks: tuple[str, ...] = UNDELIVERABLE) -> str | None:
        """The joint furthest beyond ``checks`` (the largest excess as % of its rating), None where none is.

        Parameters
        ----------
        checks : tuple of str
            Keys of :data:`DEMAND_CHECKS` (default :data:`UNDELIVERABLE`).

        Returns
        -------
        str or None
        """
        names = _names(checks)
        share = np.max([self.checks[c].excess_percent for c in names], axis=0)
        hit = np.any([self.checks[c].exceeded for c in names], axis=0)
        return self.joints[int(np.argmax(np.where(hit, share, -1.0)))] if hit.any() else None

    def describe(self, joint: str) -> str:
        """One joint's demand in words: its peak against the drive's, and each undeliverable check it exceeds.

        Parameters
        ----------
        joint : str
            One of :attr:`joints`.

        Returns
        -------
        str

        Raises
        ------
        ExoPinError
            Not one of the drives' joints.
        """
        if joint not in self.joints:
            raise ExoPinError(f"joint: expected one of {', '.join(self.joints)}, got {joint!r}", option="joint")
        j = self.joints.index(joint)
        p, e, s = (self.checks[c] for c in ("peak", "envelope", "speed"))
        t_peak = float(self.t[np.argmax(np.abs(self.tau[:, j]))])
        parts = [f"{joint} needs up to {p.value[j]:.1f} N m (t = {t_peak:.3f} s) of a drive of {p.rating[j]:g} N m peak"]
        if e.exceeded[j]:
            k = int(np.searchsorted(self.t, e.worst_s[j]))
            parts.append(f"beyond its torque-speed envelope for {e.duration_s[j]:.3g} s ({e.percent[j]:.1f} % of the "
                         f"trial) from t = {e.first_s[j]:.3f} s, worst {e.value[j]:.1f} N m where it delivers "
                         f"{e.rating[j]:.1f} N m at {self.qd[k, j]:+.2f} rad/s (t = {e.worst_s[j]:.3f} s)")
        if s.exceeded[j]:
            parts.append(f"faster than its no-load {s.rating[j]:g} rad/s for {s.duration_s[j]:.3g} s "
                         f"({s.percent[j]:.1f} %) from t = {s.first_s[j]:.3f} s, up to {s.value[j]:.2f} rad/s")
        return "; ".join(parts)

    def table(self) -> list[dict]:
        """One row per joint, every check's numbers as flat columns (for CSV or JSON; nan is None).

        Returns
        -------
        list of dict
            ``joint``, ``exceeds`` (beyond :data:`UNDELIVERABLE`) and, per check ``C`` of :data:`DEMAND_CHECKS`, its
            value and rating (``peak_abs_torque_nm``, ``peak_torque_nm``, ``envelope_worst_torque_nm``,
            ``envelope_worst_limit_nm``, ``peak_abs_speed_rad_s``, ``max_speed_rad_s``, ``rms_torque_nm``,
            ``continuous_torque_nm``), ``C_exceeded``, ``C_duration_s``, ``C_percent_of_trial``, ``C_excess_nm`` (or
            ``speed_excess_rad_s``), ``C_excess_percent`` (of the rating), ``C_first_s`` and ``C_worst_s``.
        """
        exceeds = set(self.exceeding())
        rows = []
        for j, joint in enumerate(self.joints):
            row: dict = {"joint": joint, "exceeds": joint in exceeds}
            for name, c in self.checks.items():
                value, rating = _VALUE_KEYS[name]
                row.update({value: _num(c.value[j]), rating: _num(c.rating[j]), f"{name}_exceeded": bool(c.exceeded[j]),
                            f"{name}_duration_s": _num(c.duration_s[j]), f"{name}_percent_of_trial": _num(c.percent[j]),
                            f"{name}_excess_{_UNITS[name]}": _num(c.excess[j]),
                            f"{name}_excess_percent": _num(c.excess_percent[j]), f"{name}_first_s": _num(c.first_s[j]),
                            f"{name}_worst_s": _num(c.worst_s[j])})
            rows.append(row)
        return rows

    def summary(self) -> dict:
        """The demand as a run's JSON records it: the drives, the trial, what was compared and the table by joint.

        Returns
        -------
        dict
            ``actuators`` (the set's name), ``motion``, ``samples``, ``duration_s``, ``compared``
            (:data:`DEMAND_CHECKS`), ``exceeding`` (the joints beyond :data:`UNDELIVERABLE`), ``exceeded_by_check``
            (``{check: [joints]}``) and ``joints`` (``{joint: row}``, the rows of :meth:`table` without ``joint``).
        """
        return {"actuators": self.actuators.name, "motion": self.what, "samples": int(self.t.size),
                "duration_s": float(self.t[-1] - self.t[0]), "compared": dict(DEMAND_CHECKS),
                "exceeding": self.exceeding(), "exceeded_by_check": {c: self.exceeding((c,)) for c in self.checks},
                "joints": {r["joint"]: {k: v for k, v in r.items() if k != "joint"} for r in self.table()}}


def _names(checks) -> tuple[str, ...]:
    checks = (checks,) if isinstance(checks, str) else tuple(checks)
    if not checks or any(c not in DEMAND_CHECKS for c in checks):
        raise ExoPinError(f"checks: expected some of {', '.join(DEMAND_CHECKS)}, got {checks!r}", option="checks")
    return checks


def _num(x) -> float | None:
    return float(x) if math.isfinite(float(x)) else None


def _reducer(drives: ActuatorSet | None, robot: Robot, qd: Vector) -> Vector | float:
    """The reducers' friction of ``drives`` at ``qd`` (their tanh the robot's joint friction's), 0 for none."""
    if drives is None:
        return 0.0
    fr = robot.friction
    return (drives.with_joint_friction(None) if fr is None else drives.reducer_friction(fr.breakaway_velocity)).torque(qd)


def reference_demand(robot: Robot, traj: Trajectory, actuators: ActuatorSet | None = None, model=None,
                     load=None) -> DriveDemand:
    """A reference's own inverse dynamics on the plant against its drives (the module docstring).

    The torque is ``rnea(q, qd, qdd) + friction(qd)`` on ``model`` with ``robot``'s friction: what
    :func:`exo_pin.sim.simulator.simulate` records as the reference's ideal torque. Drives other than the robot's
    (``actuators`` given, the robot built with none or others) stand in for its own: their reflected inertia in
    place of the model's armature and their reducers' friction in place of its drives', which is exactly the
    inverse dynamics of ``load_subject(..., actuators=actuators)``.

    Parameters
    ----------
    robot : Robot
        The plant's robot (:func:`exo_pin.leg.model.load_subject`; ``actuators="default"`` for the shipped drives).
    traj : Trajectory
        The reference.
    actuators : ActuatorSet, optional
        The drives (default the robot's own).
    model : pin.Model, optional
        The plant's model, where it is not the robot's (:attr:`exo_pin.sim.plant.Plant.model` with ``mass_scale``).
    load : StanceLoad, optional
        The stance leg's load (:class:`exo_pin.stance.load.StanceLoad`), added at the reference's state.

    Returns
    -------
    DriveDemand

    Raises
    ------
    ExoPinError
        A robot without drives and no ``actuators`` (the paper's ideal torque sources: no envelope to check), a
        reference whose joints are not the drives', or an argument of the wrong type.
    """
    of_type("robot", robot, Robot)
    of_type("traj", traj, Trajectory)
    drives = robot.actuators if actuators is None else of_type("actuators", actuators, ActuatorSet)
    if drives is None:
        raise ExoPinError("actuators: the robot has no drives (the paper's ideal torque sources have no envelope); give "
                          "an actuator set", option="actuators")
    model = robot.model if model is None else model
    if traj.q.shape[1] != model.nv or len(drives.drives) != model.nv:
        raise ExoPinError(f"traj: {traj.q.shape[1]} joints, the model {model.nv}, the drives {len(drives.drives)}",
                          option="traj")
    at = None if load is None else load.sampled(robot, traj.t, None if model is robot.model else model)
    tau = inverse_dynamics_along(model, traj.q, traj.qd, traj.qdd, at)  # with the stance load at the reference's state
    if robot.friction is not None:
        tau = tau + robot.friction.torque(traj.qd)
    if drives is not robot.actuators:
        tau = (tau + (drives.reflected_inertia - np.asarray(model.armature)) * traj.qdd
               + _reducer(drives, robot, traj.qd) - _reducer(robot.actuators, robot, traj.qd))
    return drive_demand(traj.t, tau, traj.qd, drives, what=traj.name)


def _panel(ax, demand: DriveDemand, j: int, over: NDArray[np.bool_]) -> None:
    """One joint: the drive's envelope in the (qd, tau) plane, its ratings, the motion's path, the samples beyond."""
    a, qd, tau = demand.actuators, demand.qd[:, j], demand.tau[:, j]
    w0, peak, cont = a.max_speed[j], a.peak_torque[j], a.continuous_torque[j]
    reach = 1.15 * max(w0, float(np.abs(qd).max()))
    v = np.linspace(-reach, reach, 601)[:, None] * np.ones(len(demand.joints))
    upper, lower = a.torque_limits(np.ones_like(v), v)[:, j], -a.torque_limits(-np.ones_like(v), v)[:, j]
    ax.fill_between(v[:, j], lower, upper, color="tab:green", alpha=0.12, label="delivered (torque-speed line)")
    ax.plot(v[:, j], np.column_stack([upper, lower]), color="tab:green", lw=1.0)
    for sign in (1.0, -1.0):
        ax.axhline(sign * peak, color="k", ls="--", lw=0.7, label="peak torque" if sign > 0 else None)
        ax.axhline(sign * cont, color="tab:orange", ls=":", lw=0.9, label="continuous torque" if sign > 0 else None)
        ax.axvline(sign * w0, color="0.4", ls="-.", lw=0.7, label="no-load speed" if sign > 0 else None)
    ax.plot(qd, tau, color="tab:blue", lw=0.8, label="motion (qd, tau)")
    if over.any():
        ax.scatter(qd[over], tau[over], s=5, color="tab:red", zorder=3, label="beyond the drive")
    top = 1.15 * max(peak, float(np.abs(tau).max()))
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-top, top)
    ax.set_title(demand.joints[j] + (" (exceeds)" if over.any() else ""), fontsize=9)
    ax.set(xlabel="qd (rad/s)", ylabel="tau (N m)")


def plot_drive_demand(demand: DriveDemand, path: str | Path, title: str | None = None) -> Path:
    """The motion's (qd, tau) path over each drive's envelope, one panel a joint, the samples beyond in red.

    Each panel shades what the drive delivers (:meth:`~exo_pin.leg.actuators.ActuatorSet.torque_limits` in both
    directions over the speeds), with its peak and continuous torques and its no-load speed; the samples beyond
    :data:`UNDELIVERABLE` (the envelope or the speed) are marked.

    Parameters
    ----------
    demand : DriveDemand
        What :func:`drive_demand` or :func:`reference_demand` found.
    path : str or Path
        The image (its suffix picks the format: ``.png``, ``.pdf``, ``.svg``).
    title : str, optional
        The figure's title (default: the motion and the drives).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ExoPinError
        ``demand`` not a :class:`DriveDemand`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    of_type("demand", demand, DriveDemand)
    n = len(demand.joints)
    cols = min(4, n + 1)
    rows = -(-(n + 1) // cols)  # a cell for the legend
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.1 * rows), squeeze=False)
    over = demand.beyond()
    for j in range(n):
        _panel(axes.flat[j], demand, j, over[:, j])
    handles, labels = axes.flat[int(np.argmax(over.any(axis=0)))].get_legend_handles_labels()
    for ax in axes.flat[n:]:
        ax.axis("off")
    axes.flat[n].legend(handles, labels, loc="center", fontsize=8)
    fig.suptitle(title or f"drive demand: {demand.what or 'the motion'} against the {demand.actuators.name} drives")
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=110)
    finally:  # a refused write too
        plt.close(fig)

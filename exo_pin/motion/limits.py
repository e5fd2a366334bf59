"""The range of motion: how far a motion leaves it, smooth clipping inside it, and the policy.

A reference outside the range of motion can be measured (:func:`limit_excess`), saturated
smoothly inside it (:func:`clip_to_limits`), or either, by the command line's policy
(:func:`apply_limits`, ``exo-pin track --limits refuse|clip|warn``). A file far outside
(:data:`LIMIT_MARGIN_RAD`) is refused on reading (:func:`exo_pin.motion.files.read_csv`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError
from ..util.resources import JOINT_NAMES, rom_limits
from .trajectory import Trajectory

__all__ = ["LIMIT_MARGIN_RAD", "CLIP_MARGIN_RAD", "LIMIT_MODES", "limit_excess", "clip_to_limits", "apply_limits"]

LIMIT_MARGIN_RAD = math.radians(10.0)
"""How far beyond a joint limit a file's angle may go before the file is refused."""
CLIP_MARGIN_RAD = math.radians(2.0)
"""Width of the band inside each limit where :func:`clip_to_limits` bends the reference."""
LIMIT_MODES = ("refuse", "clip", "warn")
"""What a reference outside the range of motion gets (``exo-pin track --limits``); the first is the default."""


def _sample_durations(t: NDArray) -> NDArray:
    """Each sample's share of the time span (half the steps on either side): they add up to it."""
    dt = np.diff(t)
    return np.concatenate([[0.0], dt / 2]) + np.concatenate([dt / 2, [0.0]])


def _samples_report(t: NDArray, mask: NDArray) -> dict:
    """How many samples ``mask`` marks, their fraction and the time they cover."""
    return {"samples": int(mask.sum()), "fraction": float(mask.mean()),
            "duration_s": float(_sample_durations(t)[mask].sum())}


def _bounds(traj: Trajectory, lo: ArrayLike, hi: ArrayLike) -> tuple[NDArray, NDArray]:
    n = traj.q.shape[1]
    lo, hi = (np.broadcast_to(np.asarray(x, dtype=float), (n,)) for x in (lo, hi))
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise ExoPinError("limits: need finite lower limits below the upper ones")
    return lo, hi


def limit_excess(traj: Trajectory, lo: ArrayLike, hi: ArrayLike) -> dict[str, dict]:
    """How far and how long each joint of ``traj`` lies outside ``[lo, hi]``.

    Parameters
    ----------
    traj : Trajectory
        The trajectory.
    lo, hi : float or array_like, shape (nv,)
        Lower and upper limits per joint, rad.

    Returns
    -------
    dict of str to dict
        For each joint with a sample outside, keyed ``q1``, ``q2``, ...: ``max_excess_deg`` (the
        largest distance beyond a limit, deg), ``limit`` (``lower``, ``upper`` or ``both``: which
        limits it crosses), ``samples``, ``fraction`` (of all samples) and ``duration_s`` (the
        time those samples cover). Empty where the trajectory is inside.

    Raises
    ------
    ExoPinError
        Limits not finite or not increasing.
    """
    lo, hi = _bounds(traj, lo, hi)
    below, above = np.maximum(lo - traj.q, 0.0), np.maximum(traj.q - hi, 0.0)
    out = {}
    for j in range(traj.q.shape[1]):
        b, a = below[:, j].max() > 0, above[:, j].max() > 0
        if b or a:
            out[f"q{j + 1}"] = {"max_excess_deg": math.degrees(max(below[:, j].max(), above[:, j].max())),
                                "limit": "both" if (a and b) else ("upper" if a else "lower"),
                                **_samples_report(traj.t, (below[:, j] > 0) | (above[:, j] > 0))}
    return out


def _soft_side(x: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """g(x) = 1 - tanh(x), -g'(x) = sech^2(x) and g''(x) = 2 tanh(x) sech^2(x) for x >= 0, without overflow."""
    e = np.exp(-2.0 * x)  # in (0, 1]: tanh(x) = (1 - e) / (1 + e)
    g = 2.0 * e / (1.0 + e)
    sech2 = 4.0 * e / (1.0 + e) ** 2
    return g, sech2, 2.0 * (1.0 - e) / (1.0 + e) * sech2


def clip_to_limits(traj: Trajectory, lo: ArrayLike, hi: ArrayLike,
                   margin_rad: float = CLIP_MARGIN_RAD) -> tuple[Trajectory, dict]:
    """Saturate a trajectory smoothly inside joint limits, its derivatives by the chain rule.

    Smooth, not a hard clip: a hard clip has a kink where the reference meets the limit, an
    infinite acceleration there, which inverse-dynamics-based controllers turn into torque spikes.

    Each angle goes through ``f``, the identity on ``[lo + m, hi - m]`` (``m = margin_rad``) and
    beyond ``c = hi - m`` the soft saturation ``f(q) = c + m tanh((q - c) / m)`` (mirrored at the
    lower limit). ``f`` is strictly increasing, twice continuously differentiable where the
    identity ends (value, slope 1 and curvature 0 match), tends to the limit and never passes
    it: however far out the reference goes, it is saturated. Velocities and accelerations follow
    by the chain rule, ``qd' = f'(q) qd`` and ``qdd' = f''(q) qd^2 + f'(q) qdd``, so the result
    stays consistent (its derivatives are the derivatives of its positions).

    Only a limit that the trajectory passes is bent: a joint side that stays within its limit,
    even one that reaches it (Fig 10's movements end at the range of motion), is left as it is,
    and a trajectory inside the limits comes back unchanged (the same values, bit for bit).

    Parameters
    ----------
    traj : Trajectory
        The reference.
    lo, hi : float or array_like, shape (nv,)
        Lower and upper limits per joint, rad (``exo_pin.util.resources.rom_limits()`` for the leg).
    margin_rad : float, optional
        Width of the band inside each limit where the reference is bent, rad (default
        :data:`CLIP_MARGIN_RAD`, 2 deg); under half of every joint's range.

    Returns
    -------
    clipped : Trajectory
        The saturated trajectory (``traj`` itself where nothing is outside).
    report : dict
        ``{"margin_deg": ..., "joints": {...}}`` whose joints, keyed ``q1``, ``q2``, ..., are
        those changed: ``max_cut_deg`` (the largest ``|q - q_clipped|``, deg),
        ``max_excess_deg`` (how far the reference went beyond the limit, deg), ``limit``
        (``lower``, ``upper`` or ``both``), and the changed samples' ``samples``, ``fraction``
        and ``duration_s``.

    Raises
    ------
    ExoPinError
        Limits not finite or not increasing, or a margin that is not positive or not under half
        a joint's range.
    """
    lo, hi = _bounds(traj, lo, hi)
    m = float(margin_rad)
    if not (math.isfinite(m) and m > 0 and np.all(2 * m < hi - lo)):
        raise ExoPinError(f"margin_rad: must be positive and under half of every joint's range, got {margin_rad!r}")
    report: dict = {"margin_deg": math.degrees(m), "joints": {}}
    excess = limit_excess(traj, lo, hi)
    if not excess:
        return traj, report
    q, qd, qdd = traj.q.copy(), traj.qd.copy(), traj.qdd.copy()
    for key, ex in excess.items():
        j = int(key[1:]) - 1
        changed = np.zeros(traj.n, dtype=bool)
        for side in ("upper", "lower"):
            if ex["limit"] not in (side, "both"):
                continue
            sign = 1.0 if side == "upper" else -1.0
            limit = hi[j] if side == "upper" else lo[j]
            x = sign * (traj.q[:, j] - limit) / m + 1.0  # distance past the band's inner edge, in margins
            band = x > 0
            g, d1, d2 = _soft_side(x[band])
            v, a = traj.qd[band, j], traj.qdd[band, j]
            q[band, j] = limit - sign * m * g  # never beyond the limit: g >= 0
            qd[band, j] = d1 * v
            with np.errstate(over="ignore", invalid="ignore"):
                qdd[band, j] = -sign * d2 / m * v * v + d1 * a
            changed |= band
        if not np.all(np.isfinite(qdd[:, j])):
            peak = float(np.abs(traj.qd[:, j]).max())
            raise ExoPinError(f"limits: clip: {key}: the reference's velocity reaches {peak:.3g} rad/s, so fast that its "
                              "clipped acceleration overflows; not a joint's motion")
        report["joints"][key] = {"max_cut_deg": math.degrees(float(np.abs(traj.q[:, j] - q[:, j]).max())),
                                 "max_excess_deg": ex["max_excess_deg"], "limit": ex["limit"],
                                 **_samples_report(traj.t, changed)}
    return Trajectory(traj.t, q, qd, qdd, traj.name), report


def apply_limits(trajectory: Trajectory, mode: str = "refuse", margin_rad: float = CLIP_MARGIN_RAD,
                 ) -> tuple[Trajectory, dict]:
    """The reference ``mode`` makes of ``trajectory`` against the leg's range of motion, and a report.

    Parameters
    ----------
    trajectory : Trajectory
        The leg's reference (seven joints).
    mode : {"refuse", "warn", "clip"}, optional
        One of :data:`LIMIT_MODES`. ``refuse``: returned as it is (the refusal of a file far
        outside happens on reading, :func:`exo_pin.motion.spec.reference_from_spec`); ``warn``:
        returned as it is; ``clip``: saturated smoothly inside the range, :func:`clip_to_limits`
        with ``margin_rad``.
    margin_rad : float, optional
        The clip's band inside each limit, rad (default 2 deg).

    Returns
    -------
    reference : Trajectory
        The reference to track.
    report : dict
        For ``metrics.json``'s ``reference_limits``: ``{"mode": mode, "joints": {...}}`` with,
        for each joint outside the range (``refuse``, ``warn``) or changed by the clip (``clip``,
        which adds ``margin_deg``), keyed ``q1`` ... ``q7``: its ``name``, ``lower_deg`` and
        ``upper_deg``, ``max_excess_deg`` (how far beyond the range it goes), ``samples``,
        ``fraction`` and ``duration_s`` (of the samples outside, or changed) and, for ``clip``,
        ``max_cut_deg`` (the largest change, deg).

    Raises
    ------
    ExoPinError
        An unknown mode, or (``clip``) a margin out of range.
    """
    if mode not in LIMIT_MODES:
        raise ExoPinError(f"limits: expected one of {', '.join(LIMIT_MODES)}, got {mode!r}")
    lo, hi = rom_limits()
    if mode == "clip":
        trajectory, clip = clip_to_limits(trajectory, lo, hi, margin_rad)
        joints, extra = clip["joints"], {"margin_deg": clip["margin_deg"]}
    else:
        joints, extra = limit_excess(trajectory, lo, hi), {}
    for key, entry in joints.items():
        j = int(key[1:]) - 1
        joints[key] = {"name": JOINT_NAMES[j], "lower_deg": math.degrees(lo[j]), "upper_deg": math.degrees(hi[j]),
                       **entry}
    return trajectory, {"mode": mode, **extra, "joints": joints}

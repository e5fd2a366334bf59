"""Stability of the hybrid loop: the paper's continuous-time analysis and the sampled loop.

Continuous time (eqs 45-48, Table 3): with the network cancelling the dynamics, each joint is a
double integrator G_p = 1/(m s^2) (eq 47 takes m = 1), the PD is G_c = Kp + Kv s, H_y = 1, and
the characteristic equation 1 + G_c G_p H_y = 0 is m s^2 + Kv s + Kp = 0 (eq 48): stable for all
positive gains (the Routh table's first column has no sign change).

Sampled (the paper is silent): a digital PD reads q and qd at the control period T and holds
its torque (zero-order hold). The joint's plant discretised with python-control's ``c2d`` and
closed by u = -[Kp Kv] x is stable only if T is small enough for the joint's inertia: the
velocity loop alone needs m > Kv T / 2 (docs/paper-notes.md). The leg's inertias change over the range
of motion, so the check uses the smallest over postures sampled across the robot's position
limits (for the leg, its ranges of motion, ``leg.yaml``; any other robot, e.g. the Panda, its
URDF limits), per joint (m_j = M_jj, the others held) and for the coupled robot (all its PDs
against the full M(q); its slowest-to-stabilise mode has the inertia lambda_min(M)).

The default gains are the hybrid's, ``HYBRID_KP`` and ``HYBRID_KV`` of :mod:`exo_pin.paper`.

The digital loop (beyond the paper; :mod:`exo_pin.sampling`): the same joint with the torque held
``delay_ticks`` late and the velocity estimated from encoder counts through a low-pass.
:func:`exo_pin.stability.digital.digital_joint_loop` builds its open loop with python-control (``c2d``, the
delay as z^-d), :func:`~exo_pin.stability.digital.digital_margins` its spectral radius and gain and phase
margins, and :func:`~exo_pin.stability.digital.digital_min_stable_rate` the lowest stable rate; the digital
designs of :mod:`exo_pin.controllers.tuning` use them.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin

from ..errors import ExoPinError, SampledStabilityWarning
from ..leg.dynamics import mass_matrix
from ..leg.model import Robot
from ..paper import HYBRID_KP, HYBRID_KV

__all__ = ["routh_table", "continuous_loop", "continuous_poles", "sampled_loop", "sampled_spectral_radius",
           "min_stable_rate", "UNLIMITED_SPAN_RAD", "sampling_box", "inertia_range", "stability_report",
           "check_control_rate"]


def routh_table(coefficients) -> list[list[float]]:
    """The Routh array of a polynomial (highest power first), rows s^n .. s^0 (Table 3).

    A zero first-column entry is replaced by a small epsilon, the textbook rule.

    Parameters
    ----------
    coefficients : sequence of float
        The polynomial's coefficients, highest power first (eq 48: ``[m, kv, kp]``).

    Returns
    -------
    list of list of float
        ``n + 1`` rows of equal width; stable when the first column has no sign change.
    """
    c = [float(x) for x in coefficients]
    n = len(c) - 1
    width = n // 2 + 1
    rows = [c[0::2] + [0.0] * (width - len(c[0::2])), c[1::2] + [0.0] * (width - len(c[1::2]))]
    for _ in range(n - 1):
        a, b = rows[-2], rows[-1]
        pivot = b[0] if b[0] != 0 else 1e-12
        rows.append([(pivot * a[j + 1] - a[0] * b[j + 1]) / pivot for j in range(width - 1)] + [0.0])
    return rows[: n + 1]


def continuous_loop(kp: float, kv: float, inertia: float = 1.0):
    """The closed loop theta/theta_ref = G_c G_p / (1 + G_c G_p H_y) (eq 45 without G_F), as a transfer function.

    Parameters
    ----------
    kp : float
        Proportional gain, N m/rad.
    kv : float
        Derivative gain, N m s/rad.
    inertia : float, optional
        The joint's inertia m of G_p = 1/(m s^2), kg m^2 (eq 47 has 1).

    Returns
    -------
    control.TransferFunction
    """
    import control as ct

    s = ct.tf("s")
    return ct.feedback((kp + kv * s) * (1 / (inertia * s ** 2)), 1)


def continuous_poles(kp: float, kv: float, inertia: float = 1.0) -> np.ndarray:
    """Roots of eq (48), inertia * s^2 + kv s + kp (eq 47 has inertia 1).

    Parameters
    ----------
    kp : float
        Proportional gain, N m/rad.
    kv : float
        Derivative gain, N m s/rad.
    inertia : float, optional
        The joint's inertia, kg m^2.

    Returns
    -------
    ndarray of complex, shape (2,)
        The poles, rad/s, sorted.
    """
    import control as ct

    return np.sort_complex(ct.poles(continuous_loop(kp, kv, inertia)))


def sampled_loop(kp, kv, inertia, rate_hz: float):
    """The PD loop sampled at ``rate_hz`` with a zero-order hold, as a discrete state space.

    Parameters
    ----------
    kp : float or array_like, shape (n,)
        Proportional gains, N m/rad: uniform or per joint.
    kv : float or array_like, shape (n,)
        Derivative gains, N m s/rad.
    inertia : float or array_like, shape (n, n)
        A scalar (one joint, kg m^2) or an n x n mass matrix (the coupled leg).
    rate_hz : float
        The control rate, Hz.

    Returns
    -------
    control.StateSpace
        Discrete, period ``1 / rate_hz``; state ``[q, qd]``.
    """
    import control as ct

    M = np.atleast_2d(np.asarray(inertia, dtype=float))
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
    B = np.vstack([np.zeros((n, n)), Minv])
    plant = ct.ss(A, B, np.eye(2 * n), np.zeros((2 * n, n)))
    pd = ct.c2d(plant, 1.0 / rate_hz, method="zoh")
    K = np.hstack([np.diag(np.broadcast_to(kp, (n,))), np.diag(np.broadcast_to(kv, (n,)))])
    return ct.ss(pd.A - pd.B @ K, pd.B, np.eye(2 * n), np.zeros((2 * n, n)), 1.0 / rate_hz)


def sampled_spectral_radius(kp, kv, inertia, rate_hz: float) -> float:
    """Largest |discrete pole| of :func:`sampled_loop` (stable below 1).

    Parameters
    ----------
    kp, kv, inertia, rate_hz
        As for :func:`sampled_loop`.

    Returns
    -------
    float
    """
    import control as ct

    return float(np.abs(ct.poles(sampled_loop(kp, kv, inertia, rate_hz))).max())


def min_stable_rate(kp, kv, inertia, lo_hz: float = 1.0, hi_hz: float = 1e8, rtol: float = 1e-3) -> float:
    """The lowest control rate (Hz) at which the sampled loop is stable (bisection in log rate).

    The double integrator under sampled state feedback is stable for all periods below a bound,
    so the stable rates form an interval [rate, inf).

    Parameters
    ----------
    kp, kv, inertia
        As for :func:`sampled_loop`.
    lo_hz, hi_hz : float, optional
        The bracket searched, Hz.
    rtol : float, optional
        Relative tolerance of the rate.

    Returns
    -------
    float
        Hz; ``lo_hz`` where the loop is already stable there.

    Raises
    ------
    ExoPinError
        The loop is unstable even at ``hi_hz``.
    """
    if sampled_spectral_radius(kp, kv, inertia, hi_hz) >= 1.0:
        raise ExoPinError(f"min_stable_rate: unstable even at {hi_hz:g} Hz")
    if sampled_spectral_radius(kp, kv, inertia, lo_hz) < 1.0:
        return lo_hz
    lo, hi = math.log(lo_hz), math.log(hi_hz)
    while hi - lo > rtol:
        mid = 0.5 * (lo + hi)
        if sampled_spectral_radius(kp, kv, inertia, math.exp(mid)) < 1.0:
            hi = mid
        else:
            lo = mid
    return math.exp(hi)


UNLIMITED_SPAN_RAD = math.pi
"""Half-span sampled about the neutral posture for a coordinate whose limit is infinite or
unset (Pinocchio's default, about 1.8e308): a full turn of a revolute joint."""
_FINITE_LIMIT = 1e10  # |limit| above this is "no limit" (URDF continuous joints, unset limits)


def sampling_box(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the postures sampled: the robot's own position limits
    (``model.lowerPositionLimit/upperPositionLimit``; for the leg, its range of motion, ``leg.yaml``),
    a coordinate without a finite limit spanning the neutral value +- :data:`UNLIMITED_SPAN_RAD`.

    Parameters
    ----------
    robot : Robot
        Any robot.

    Returns
    -------
    lower, upper : ndarray, shape (nq,)
        rad (m for prismatic joints).
    """
    lo = np.array(robot.model.lowerPositionLimit, dtype=float)
    hi = np.array(robot.model.upperPositionLimit, dtype=float)
    q0 = robot.neutral()
    free_lo = ~(np.isfinite(lo) & (np.abs(lo) < _FINITE_LIMIT))
    free_hi = ~(np.isfinite(hi) & (np.abs(hi) < _FINITE_LIMIT))
    # A free side spans from the neutral value, or from the other side's limit where that lies beyond it.
    lo[free_lo] = np.where(free_hi, q0, np.minimum(q0, hi))[free_lo] - UNLIMITED_SPAN_RAD
    hi[free_hi] = np.where(free_lo, q0, np.maximum(q0, lo))[free_hi] + UNLIMITED_SPAN_RAD
    return lo, hi


def _postures(robot: Robot, samples: int, seed: int) -> np.ndarray:
    """Configurations (nq) spanning the robot's position limits: the lower and upper corners, the
    middle, the neutral posture (clipped into the limits) and ``samples`` uniform draws.

    A robot whose configuration is not a vector space (nq != nv: continuous joints, a floating
    base) gets the neutral posture moved by uniform tangent steps of +- :data:`UNLIMITED_SPAN_RAD`.
    """
    rng = np.random.default_rng(seed)
    if robot.nq != robot.nv:
        q0 = robot.neutral()
        steps = rng.uniform(-UNLIMITED_SPAN_RAD, UNLIMITED_SPAN_RAD, size=(samples, robot.nv))
        return np.vstack([q0] + [pin.integrate(robot.model, q0, v) for v in steps])
    lo, hi = sampling_box(robot)
    corners = np.array([lo, hi, (lo + hi) / 2, np.clip(robot.neutral(), lo, hi)])
    return np.vstack([corners, rng.uniform(lo, hi, size=(samples, robot.nv))])


_MAX_CONDITION_INVERSE = 1e-12
"""The smallest ratio of M's least to its largest eigenvalue taken (the leg: about 1e-3); below it M^-1 and the
apparent inertias 1 / (M^-1)_jj are rounding noise."""


def inertia_range(robot: Robot, samples: int = 256, seed: int = 0) -> dict:
    """Per joint min and max of M_jj, and the min of lambda_min(M) and its posture, over postures
    spanning the robot's position limits (the leg's range of motion).

    Parameters
    ----------
    robot : Robot
        Any robot.
    samples : int, optional
        Uniform draws beyond the box's corners, middle and neutral posture.
    seed : int, optional
        Of the draws.

    Returns
    -------
    dict
        ``m_min``, ``m_max`` (per joint, kg m^2), ``apparent_min`` (per joint, the smallest
        1 / (M^-1)_jj, kg m^2), ``lambda_min`` (kg m^2), ``q_lambda_min`` (its posture) and
        ``M_lambda_min`` (M there).

    Raises
    ------
    ExoPinError
        M(q) not finite, or singular to working precision, at a posture sampled.
    """
    data = robot.model.createData()
    Q = _postures(robot, samples, seed)
    Ms = np.array([mass_matrix(robot.model, data, q) for q in Q])
    if not np.all(np.isfinite(Ms)):
        raise ExoPinError("robot: M(q) is not finite within the joint limits (inertias or armature out of range)",
                          option="robot")
    eig = np.linalg.eigvalsh(Ms)
    if not eig[:, 0].min() > _MAX_CONDITION_INVERSE * eig[:, -1].max():
        raise ExoPinError(f"robot: M(q) is singular to working precision within the joint limits (eigenvalues "
                          f"{eig[:, 0].min():.3g} to {eig[:, -1].max():.3g} kg m^2); give the joints armature of "
                          "comparable size", option="robot")
    diag = np.einsum("kii->ki", Ms)
    lam = eig[:, 0]
    k = int(lam.argmin())
    apparent = 1.0 / np.einsum("kii->ki", np.linalg.inv(Ms))
    return {"m_min": diag.min(axis=0), "m_max": diag.max(axis=0), "apparent_min": apparent.min(axis=0),
            "lambda_min": float(lam[k]), "q_lambda_min": Q[k], "M_lambda_min": Ms[k]}


def stability_report(robot: Robot, kp: float = HYBRID_KP, kv: float = HYBRID_KV, rate_hz: float | None = None,
                     samples: int = 256) -> dict:
    """The continuous and sampled analysis of the PD with these gains (default the hybrid's,
    section 3) on ``robot``, any robot: the leg or another (e.g. the Panda).

    ``routh``: the Routh array of eq (48), s^2 + kv s + kp (Table 3). Per joint: the inertia range
    over postures within the robot's position limits (:func:`inertia_range`), the continuous poles
    of eq (48) with that inertia at the lightest posture, the lowest stable control rate (at the
    lightest posture) and, for ``rate_hz``, the discrete spectral radius. ``coupled``: the same for
    all joints together against the full M(q) at the posture of smallest lambda_min(M).

    Parameters
    ----------
    robot : Robot
        Any robot.
    kp : float, optional
        Proportional gain, N m/rad.
    kv : float, optional
        Derivative gain, N m s/rad.
    rate_hz : float, optional
        A control rate to check, Hz; default none (continuous analysis and rates only).
    samples : int, optional
        Postures drawn (:func:`inertia_range`).

    Returns
    -------
    dict
        ``kp``, ``kv``, ``rate_hz``, ``routh``, ``joints`` (one dict per joint) and ``coupled``.
    """
    rng = inertia_range(robot, samples)
    joints = []
    for j in range(robot.nv):
        m = float(rng["m_min"][j])
        row = {"joint": j + 1, "m_min": m, "m_max": float(rng["m_max"][j]),
               "continuous_poles": [complex(p) for p in continuous_poles(kp, kv, m)],
               "min_rate_hz": min_stable_rate(kp, kv, m)}
        if rate_hz is not None:
            row["spectral_radius"] = sampled_spectral_radius(kp, kv, m, rate_hz)
        joints.append(row)
    coupled = {"lambda_min": rng["lambda_min"], "min_rate_hz": min_stable_rate(kp, kv, rng["M_lambda_min"])}
    if rate_hz is not None:
        coupled["spectral_radius"] = sampled_spectral_radius(kp, kv, rng["M_lambda_min"], rate_hz)
    return {"kp": kp, "kv": kv, "rate_hz": rate_hz, "routh": routh_table([1.0, kv, kp]), "joints": joints,
            "coupled": coupled}


def check_control_rate(robot: Robot, rate_hz: float, kp: float = HYBRID_KP, kv: float = HYBRID_KV) -> float:
    """Warn (:class:`SampledStabilityWarning`) if a sampled PD at ``rate_hz`` is unstable; returns the lowest stable rate.

    Parameters
    ----------
    robot : Robot
        Any robot.
    rate_hz : float
        The control rate, Hz.
    kp : float, optional
        Proportional gain, N m/rad.
    kv : float, optional
        Derivative gain, N m s/rad.

    Returns
    -------
    float
        The lowest stable rate of the coupled robot, Hz.

    Warns
    -----
    SampledStabilityWarning
        When ``rate_hz`` is below it.
    """
    rng = inertia_range(robot, 64)
    need = min_stable_rate(kp, kv, rng["M_lambda_min"])
    if rate_hz < need:
        unstable = [j + 1 for j in range(robot.nv) if sampled_spectral_radius(kp, kv, rng["m_min"][j], rate_hz) >= 1]
        warnings.warn(f"a sampled PD with Kp = {kp:g}, Kv = {kv:g} is unstable at {rate_hz:g} Hz on this leg "
                      f"(joints {', '.join(map(str, unstable)) or 'coupled modes'} alone; the coupled leg needs at least "
                      f"{need:,.0f} Hz); the continuous-time (implicit) scheme is the paper's setting, and --digital "
                      "designs gains for the sampled loop",
                      SampledStabilityWarning, stacklevel=2)
    return need

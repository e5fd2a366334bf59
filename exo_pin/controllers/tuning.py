"""One documented tuning procedure for every controller of the comparison (Tables 6-7).

The paper gives gains only for the hybrid (section 3: Kp = 3000 N m/rad, Kv = 250 N m s/rad,
``HYBRID_KP`` and ``HYBRID_KV`` of :mod:`exo_pin.paper`). For a fair
comparison every other controller gets the *same linear error dynamics per joint* at a tuning
posture q0 (default standing, q = 0): joint j with inertia m_j = M(q0)_jj under the hybrid's PD
has the error polynomial m_j p^2 + Kv p + Kp, with roots -p1 (slow, about Kp/Kv = 12 1/s) and
-p2 (fast, about Kv/m_j). Each controller's gains reproduce that polynomial:

* ``ctc``, ``mrctc``: eq (44) gains in acceleration units, kp_j = Kp/m_j, kv_j = Kv/m_j;
  ``mrctc``'s reference model has bandwidth p1 (of the heaviest joint);
* ``smc``: Lambda_j = p1, boundary-layer bandwidth omega_j = p2 clipped to a fifth of the
  control rate (what sampling carries: 200 1/s at 1 kHz, so the light joints' p2 of
  2,000-22,000 1/s are not reproduced); switching gain from a 20 % model-error bound along the
  reference and the layer by the balance condition (:mod:`exo_pin.controllers.smc`);
* ``adaptive``: K_D = Kv, Lambda = Kp/Kv: poles -Kp/Kv and -Kv/m_j (equal to the hybrid's to
  first order in Kp m_j / Kv^2, below 0.3 on every joint);
* ``lqr``: Q = diag(Kp^2, Kv^2 - 2 Kp m_j), R = 1: on a decoupled double integrator of inertia
  m_j the LQR gain is exactly (Kp, Kv); python-control solves the coupled problem with gravity;
* ``pd``, ``pd_gravity``, ``hybrid``: Kp, Kv as the paper.

Only the structure (model-based feedforward, adaptation, switching, linear design) differs.

For the digital loop (beyond the paper; :mod:`exo_pin.sampling`) :func:`digital_setting` designs the
same structure per joint for the sampled loop with its delay and estimated velocity, at the
joint's lightest and heaviest inertia over the range of motion.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import ExoPinError
from ..leg.dynamics import mass_matrix
from ..leg.model import Robot
from ..paper import HYBRID_KP, HYBRID_KV
from ..sampling import DigitalLoop, Sampling
from ..util.arguments import of_type, real

__all__ = ["tuning_inertias", "error_poles", "paper_setting", "setting", "digital_bandwidth", "digital_gains", "digital_setting",
           "DIGITAL_GAIN_MARGIN", "DIGITAL_PHASE_MARGIN_DEG", "digital_report", "apparent_inertia_range"]


def tuning_inertias(robot: Robot, q0=None) -> np.ndarray:
    """m_j = M(q0)_jj, kg m^2 (armature included), at ``q0`` (default standing).

    Parameters
    ----------
    robot : Robot
        The controller's model.
    q0 : array_like, shape (nv,), optional
        The tuning posture, rad; default zero (standing).

    Returns
    -------
    ndarray, shape (nv,)
        kg m^2.
    """
    q0 = np.zeros(robot.nv) if q0 is None else np.asarray(q0, dtype=float)
    return np.diag(mass_matrix(robot.model, robot.model.createData(), q0)).copy()


def error_poles(m: np.ndarray, kp: float = HYBRID_KP, kv: float = HYBRID_KV) -> tuple[np.ndarray, np.ndarray]:
    """(p1, p2) > 0 with m p^2 + kv p + kp = m (p + p1)(p + p2); critically damped pair if complex.

    Parameters
    ----------
    m : array_like
        Joint inertias, kg m^2 (:func:`tuning_inertias`).
    kp : float, optional
        Proportional gain, N m/rad (default the hybrid's).
    kv : float, optional
        Derivative gain, N m s/rad (default the hybrid's).

    Returns
    -------
    p1, p2 : ndarray
        The slow and the fast pole, 1/s, shaped as ``m``; both ``sqrt(kp/m)`` where the pair is complex.
    """
    m = np.asarray(m, dtype=float)
    disc = kv ** 2 - 4.0 * kp * m
    root = np.sqrt(np.maximum(disc, 0.0))
    p1 = np.where(disc > 0, (kv - root) / (2 * m), math.sqrt(kp) / np.sqrt(m))
    p2 = np.where(disc > 0, (kv + root) / (2 * m), math.sqrt(kp) / np.sqrt(m))
    return p1, p2


def paper_setting(robot: Robot, kp: float = HYBRID_KP, kv: float = HYBRID_KV, q0=None,
                  control_rate_hz: float = 1000.0) -> dict[str, dict]:
    """Keyword options of every controller under the procedure above, by controller name.

    Parameters
    ----------
    robot : Robot
        The controllers' model.
    kp : float, optional
        The hybrid's proportional gain, N m/rad, that every controller's error dynamics match.
    kv : float, optional
        The hybrid's derivative gain, N m s/rad.
    q0 : array_like, shape (nv,), optional
        The tuning posture, rad; default standing.
    control_rate_hz : float, optional
        The rate the controllers run at, Hz, which bounds ``smc``'s layer.

    Returns
    -------
    dict of str to dict
        Keyword options by controller name (:data:`~exo_pin.controllers.CONTROLLERS`).
    """
    m = tuning_inertias(robot, q0)
    p1, p2 = error_poles(m, kp, kv)
    q_diag = np.concatenate([np.full(robot.nv, kp ** 2), np.maximum(kv ** 2 - 2 * kp * m, 1e-6 * kv ** 2)])
    return {
        "hybrid": {"kp": kp, "kv": kv},
        "pd": {"kp": kp, "kv": kv},
        "pd_gravity": {"kp": kp, "kv": kv},
        "ctc": {"kp": kp / m, "kv": kv / m},
        "mrctc": {"kp": kp / m, "kv": kv / m, "model_bandwidth": float(p1.min())},
        "smc": {"lam": p1, "bandwidth": p2, "control_rate_hz": control_rate_hz},
        "adaptive": {"lam": kp / kv, "kd": kv},
        "lqr": {"Q": q_diag, "R": np.ones(robot.nv), "q0": q0},
    }


def setting(robot: Robot, sampling: Sampling) -> dict[str, dict]:
    """Keyword options of every controller for the loop ``sampling`` describes, by controller name: the digital
    design (:func:`digital_setting`) for a digital loop, else the paper's (:func:`paper_setting`) at its rate.

    Parameters
    ----------
    robot : Robot
        The controllers' model.
    sampling : Sampling
        The loop's rate and digital setting (:class:`~exo_pin.sampling.Sampling`).

    Returns
    -------
    dict of str to dict
        As :func:`paper_setting`.
    """
    if sampling.digital is not None:
        return digital_setting(robot, sampling.rate_hz, sampling.digital)
    return paper_setting(robot, control_rate_hz=sampling.rate_hz)


# ---- The digital loop (beyond the paper): gains designed for the sampled loop with its delay ----

DIGITAL_GAIN_MARGIN = 2.0
"""The smallest gain margin a digital design accepts at either end of a joint's inertia range (6 dB:
a plant twice as light as modelled still holds; the textbook floor, e.g. Franklin, Powell & Workman,
*Digital Control of Dynamic Systems*, 3rd ed., 1998, ch. 7)."""
DIGITAL_PHASE_MARGIN_DEG = 45.0
"""The smallest phase margin a digital design accepts, deg (same source)."""


DESIGN_DAMPING = (0.5, 0.6, 0.7, 0.85, 1.0)
"""Damping ratios at the heaviest posture that a digital design tries (the lightest is more damped)."""


def _feasible(m_min: float, m_max: float, rate_hz: float, loop: DigitalLoop, w: float, zeta: float) -> bool:
    from ..stability.digital import digital_margins

    kp, kv = m_max * w * w, 2.0 * zeta * m_max * w
    for m in (m_min, m_max):
        r = digital_margins(kp, kv, m, rate_hz, loop, points=768)
        if r["spectral_radius"] >= 1.0 or r["gain_margin"] < DIGITAL_GAIN_MARGIN \
                or r["phase_margin_deg"] < DIGITAL_PHASE_MARGIN_DEG:
            return False
    return True


@functools.lru_cache(maxsize=256)
def _design(m_min: float, m_max: float, rate_hz: float, loop: DigitalLoop) -> tuple[float, float]:
    best = None
    for zeta in DESIGN_DAMPING:
        lo, hi = math.log(0.1), math.log(math.pi * rate_hz)
        if not _feasible(m_min, m_max, rate_hz, loop, math.exp(lo), zeta):
            continue
        while hi - lo > 5e-3:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _feasible(m_min, m_max, rate_hz, loop, math.exp(mid), zeta) else (lo, mid)
        if best is None or lo > best[0]:
            best = (lo, zeta)
    if best is None:
        raise ExoPinError(f"digital design: no stable PD at {rate_hz:g} Hz for inertias {m_min:.3g}-{m_max:.3g} kg m^2 "
                          f"(a faster --control-rate, a shorter delay or heavier drives, --actuators)", option="--control-rate")
    return math.exp(best[0]), best[1]


def digital_bandwidth(m_min: float, m_max: float, rate_hz: float, loop: DigitalLoop) -> tuple[float, float]:
    """The stiffest PD a joint stands in the digital loop: (w, zeta) with Kp = m_max w^2, Kv = 2 zeta m_max w.

    For each damping ratio zeta of :data:`DESIGN_DAMPING` (at the heaviest posture; the lightest is
    more damped), w is the largest for which the sampled loop with the delay and the velocity
    estimate (:func:`exo_pin.stability.digital_margins`) is stable with at least
    :data:`DIGITAL_GAIN_MARGIN` and :data:`DIGITAL_PHASE_MARGIN_DEG` at both m_min and m_max
    (bisection in log w; the margins fall as w rises); the pair with the largest w (the stiffest
    Kp) is kept.

    Parameters
    ----------
    m_min, m_max : float
        The joint's lightest and heaviest inertia over its range of motion, kg m^2 (armature included).
    rate_hz : float
        The control rate, Hz.
    loop : DigitalLoop
        The firmware's setting.

    Returns
    -------
    w : float
        rad/s.
    zeta : float

    Raises
    ------
    ExoPinError
        No design down to 0.1 rad/s meets the margins; a delay longer than the loop takes at this rate
        (:meth:`~exo_pin.sampling.DigitalLoop.check_rate`), or inertias or a rate that are not positive.
    """
    of_type("loop", loop, DigitalLoop, "a DigitalLoop (exo_pin.sampling)")
    rate_hz = real("rate_hz", rate_hz, 0.0, lo_open=True)
    loop.check_rate(rate_hz)
    return _design(real("m_min", m_min, 0.0, lo_open=True), real("m_max", m_max, 0.0, lo_open=True), rate_hz, loop)


def apparent_inertia_range(robot: Robot, samples: int = 64, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the lightest apparent inertia 1 / (M^-1)_jj and the heaviest M_jj over the range of motion.

    A joint's PD sees M_jj when the other joints hold still and 1 / (M^-1)_jj (never more) when they
    move freely; the coupled leg lies between, so a design stable at both ends holds for either.

    Parameters
    ----------
    robot : Robot
        Any robot (the postures of :func:`exo_pin.stability.inertia_range`).
    samples : int, optional
        Uniform postures beyond the box's corners, middle and neutral posture.
    seed : int, optional
        Of the draws.

    Returns
    -------
    m_min, m_max : ndarray, shape (nv,)
        kg m^2.
    """
    from ..stability.continuous import inertia_range

    rng = inertia_range(robot, samples, seed)
    return rng["apparent_min"], rng["m_max"]


def digital_gains(robot: Robot, rate_hz: float, loop: DigitalLoop) -> dict[str, np.ndarray]:
    """Per-joint digital PD designs for ``robot`` (:func:`digital_bandwidth` over its inertia range).

    Parameters
    ----------
    robot : Robot
        The controllers' model (the actuators' reflected inertia included in its armature).
    rate_hz : float
        The control rate, Hz.
    loop : DigitalLoop
        The firmware's setting.

    Returns
    -------
    dict
        ``m_min``, ``m_max`` (kg m^2), ``bandwidth`` (rad/s), ``damping``, ``kp`` (N m/rad) and ``kv``
        (N m s/rad) per joint.
    """
    m_min, m_max = apparent_inertia_range(robot)
    w, zeta = np.array([digital_bandwidth(a, b, rate_hz, loop) for a, b in zip(m_min, m_max)]).T
    return {"m_min": m_min, "m_max": m_max, "bandwidth": w, "damping": zeta, "kp": m_max * w ** 2,
            "kv": 2.0 * zeta * m_max * w}


def digital_setting(robot: Robot, rate_hz: float, loop: DigitalLoop) -> dict[str, dict]:
    """Keyword options of every controller designed for the digital loop, by controller name.

    As the paper setting's procedure, every controller gets the same error dynamics per joint, now
    the ones :func:`digital_gains` allows (in place of the hybrid's Kp = 3000, Kv = 250, which the
    sampled loop with its delay cannot stand on light joints): p^2 + 2 zeta w p + w^2 per joint.
    Torque-unit PDs Kp = m_max w^2, Kv = 2 zeta m_max w for ``hybrid``, ``pd`` and ``pd_gravity``;
    kp = w^2, kv = 2 zeta w for ``ctc`` and ``mrctc`` (the model cancels the joint's inertia; a
    single unit-inertia design, w = 88 rad/s on every joint, put Kv M = 500 N m s/rad on the
    hip and fed the encoder's noise into 8 N m RMS of torque); for ``smc`` the same polynomial as
    (p + Lambda)(p + omega); for ``adaptive`` K_D = m_max w, Lambda = w; for ``lqr`` a ``dlqr``
    design on the sampled leg with the delay as states, weighted to give the same PD on a decoupled
    joint (:class:`~exo_pin.controllers.lqr.LQR`).

    Parameters
    ----------
    robot : Robot
        The controllers' model.
    rate_hz : float
        The control rate, Hz.
    loop : DigitalLoop
        The firmware's setting.

    Returns
    -------
    dict of str to dict
        As :func:`paper_setting`.
    """
    g = digital_gains(robot, rate_hz, loop)
    kp, kv, w, zeta, m = g["kp"], g["kv"], g["bandwidth"], g["damping"], g["m_max"]
    q_diag = np.concatenate([kp ** 2, np.maximum(kv ** 2 - 2 * kp * m, 1e-6 * kv ** 2)])
    # smc's linear zone (p + Lambda)(p + omega) has real roots: the design's where zeta = 1, else a
    # double root at zeta w (the same Kv, a softer Kp).
    lam = np.where(zeta >= 1.0, w * (zeta - np.sqrt(np.maximum(zeta ** 2 - 1, 0))), zeta * w)
    omega = np.where(zeta >= 1.0, w * (zeta + np.sqrt(np.maximum(zeta ** 2 - 1, 0))), zeta * w)
    return {
        "hybrid": {"kp": kp, "kv": kv},
        "pd": {"kp": kp, "kv": kv},
        "pd_gravity": {"kp": kp, "kv": kv},
        "ctc": {"kp": w ** 2, "kv": 2 * zeta * w},
        "mrctc": {"kp": w ** 2, "kv": 2 * zeta * w, "model_bandwidth": float(w.min())},
        "smc": {"lam": lam, "bandwidth": omega, "control_rate_hz": rate_hz},
        "adaptive": {"lam": w, "kd": m * w},
        "lqr": {"Q": q_diag, "R": np.ones(robot.nv), "rate_hz": rate_hz, "delay_ticks": loop.delay_ticks},
    }


def digital_report(robot: Robot, rate_hz: float, loop: DigitalLoop, kp: float = HYBRID_KP, kv: float = HYBRID_KV) -> dict:
    """Stability in the digital loop beside the continuous analysis: per joint, the design and its margins.

    Per joint: the inertia range (:func:`apparent_inertia_range`), the design of :func:`digital_gains`
    (w, zeta, Kp, Kv), its gain and phase margins at the lightest and heaviest posture, the lowest rate at which it stays stable
    (the lightest posture binds; the delay stays ``delay_ticks`` ticks), and the paper's continuous
    gains (``kp``, ``kv``) in the same loop (spectral radius at the lightest posture; above 1: unstable).

    Parameters
    ----------
    robot : Robot
        The controllers' model (actuators included).
    rate_hz : float
        The control rate, Hz.
    loop : DigitalLoop
        The firmware's setting.
    kp, kv : float, optional
        The continuous gains compared, N m/rad and N m s/rad (default the hybrid's).

    Returns
    -------
    dict
        ``setting`` (:meth:`~exo_pin.sampling.DigitalLoop.summary`), ``gain_margin_floor``,
        ``phase_margin_floor_deg``, ``unit`` (the unit-inertia design of ctc, mrctc and smc) and
        ``joints`` (one dict per joint).
    """
    from ..stability.digital import digital_margins, digital_min_stable_rate

    g = digital_gains(robot, rate_hz, loop)
    joints = []
    for j in range(robot.nv):
        a, b, k1, k2 = float(g["m_min"][j]), float(g["m_max"][j]), float(g["kp"][j]), float(g["kv"][j])
        light, heavy = digital_margins(k1, k2, a, rate_hz, loop), digital_margins(k1, k2, b, rate_hz, loop)
        joints.append({"joint": j + 1, "m_min": a, "m_max": b, "bandwidth": float(g["bandwidth"][j]),
                       "damping": float(g["damping"][j]), "kp": k1, "kv": k2, "margins_light": light,
                       "margins_heavy": heavy, "min_rate_hz": digital_min_stable_rate(k1, k2, a, loop),
                       "paper_gains_spectral_radius": digital_margins(kp, kv, a, rate_hz, loop)["spectral_radius"]})
    wu, zu = digital_bandwidth(1.0, 1.0, rate_hz, loop)  # what one design for a unit inertia would stand
    return {"setting": loop.summary(rate_hz), "gain_margin_floor": DIGITAL_GAIN_MARGIN,
            "phase_margin_floor_deg": DIGITAL_PHASE_MARGIN_DEG,
            "unit": {"bandwidth": wu, "damping": zu, "kp": wu ** 2, "kv": 2 * zu * wu,
                     "min_rate_hz": digital_min_stable_rate(wu ** 2, 2 * zu * wu, 1.0, loop)},
            "joints": joints}

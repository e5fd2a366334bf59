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
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import mass_matrix
from ..model import Robot
from ..paper import HYBRID_KP, HYBRID_KV

__all__ = ["tuning_inertias", "error_poles", "paper_setting"]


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

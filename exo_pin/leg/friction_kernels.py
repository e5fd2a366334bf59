"""Eq (41) compiled, once: the joint friction and its slope for the plant, the controllers and the Lagrangian
model's compiled path (numba; the numpy form is :class:`exo_pin.leg.friction.StribeckFriction`).

Each kernel keeps :meth:`~exo_pin.leg.friction.StribeckFriction.torque`'s order of operations, so the
compiled and numpy torques agree to rounding. ``fric`` is the (4, n) array of
:attr:`~exo_pin.leg.friction.StribeckFriction.packed`: T_brk, T_C, f, omega_brk per joint.
"""

from __future__ import annotations

import math

from ..util.numba_cache import numba_cache_dir

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["stribeck_terms", "friction", "friction_slope", "friction_into", "friction_slope_into"]

_SQRT_2E = math.sqrt(2.0 * math.e)
_SQRT_2 = math.sqrt(2.0)

_EXP_UNDERFLOW = 745.2
"""exp(-y) is exactly 0.0 in float64 beyond this; libm's exp takes a slow path there (errno), a
microsecond a joint at walking speeds, where the Stribeck term's argument is in the thousands."""


@njit(cache=True, nogil=True, inline="always")
def _gauss(xx):  # pragma: no cover - compiled
    """exp(-xx) for xx >= 0, without libm's underflow path."""
    return math.exp(-xx) if xx < _EXP_UNDERFLOW else 0.0


@njit(cache=True, nogil=True, inline="always")
def stribeck_terms(t_brk, t_c, viscous, w_brk, w):  # pragma: no cover - compiled
    """Eq (41)'s three terms at speed w, in :meth:`StribeckFriction.torque`'s order: the Stribeck hump,
    the Coulomb step (tanh at omega_brk / 10), the viscous term; a caller adds them where its sum goes."""
    x = w / (_SQRT_2 * w_brk)
    return (_SQRT_2E * (t_brk - t_c) * _gauss(x * x) * x, t_c * math.tanh(w / (w_brk / 10.0)), viscous * w)


@njit(cache=True, nogil=True, inline="always")
def friction(fric, i, w):  # pragma: no cover - compiled
    """Eq (41) on joint i at speed w, N m."""
    a, b, c = stribeck_terms(fric[0, i], fric[1, i], fric[2, i], fric[3, i], w)
    return a + b + c


@njit(cache=True, nogil=True, inline="always")
def friction_slope(fric, i, w):  # pragma: no cover - compiled
    """d eq(41)/dw on joint i, as :meth:`StribeckFriction.dtorque_dv` orders it, N m s/rad."""
    w_st = _SQRT_2 * fric[3, i]
    w_c = fric[3, i] / 10.0
    x = w / w_st
    t = math.tanh(w / w_c)
    return (_SQRT_2E * (fric[0, i] - fric[1, i]) * _gauss(x * x) * (1.0 - 2.0 * x * x) / w_st
            + fric[1, i] / w_c * (1.0 - t * t) + fric[2, i])


@njit(cache=True, nogil=True)
def friction_into(v, fric, out):  # pragma: no cover - compiled
    """out = eq (41) at the velocities ``v`` (one sample), N m; returns ``out``."""
    for i in range(v.shape[0]):
        out[i] = friction(fric, i, v[i])
    return out


@njit(cache=True, nogil=True)
def friction_slope_into(v, fric, out):  # pragma: no cover - compiled
    """out = the diagonal of d eq(41)/dv at ``v``, N m s/rad; returns ``out``."""
    for i in range(v.shape[0]):
        out[i] = friction_slope(fric, i, v[i])
    return out

"""The stance tick's compiled arithmetic (numba; issue 36): the residual observer's update and a wrench moved into
its joint's frame, around Pinocchio's calls, in the order of the numpy forms they replace
(:class:`exo_pin.sim.sensing.ResidualObserver`, :meth:`exo_pin.stance.load.SampledLoad.free_bias`), so that the two
agree to rounding (tests/leg/test_stance_kernels.py).

``fric`` is :attr:`exo_pin.leg.friction.StribeckFriction.packed` (4, n), or a (4, 0) array for no friction.
"""

from __future__ import annotations

from ..util.numba_cache import numba_cache_dir
from .friction_kernels import friction as _friction
from .friction_kernels import friction_slope as _friction_slope

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["difference_quotient", "observer_step", "joint_wrench"]


@njit(cache=True, nogil=True, _nrt=False)
def difference_quotient(v, v0, dt, out):  # pragma: no cover - compiled
    """out = (v - v0) / dt."""
    for i in range(out.shape[0]):
        out[i] = (v[i] - v0[i]) / dt
    return True


@njit(cache=True, nogil=True, _nrt=False)
def observer_step(tau0, rnea, v, fric, inertia, gain, dt, est):  # pragma: no cover - compiled
    """est += g_i (tau0 - rnea - f(v) - est), g_i = min(gain, inertia_i / (2 |f'(v_i)| dt)) (the observer's update,
    its gain capped by the loop through the friction's slope)."""
    n = est.shape[0]
    has_friction = fric.shape[1] == n
    for i in range(n):
        u = tau0[i] - rnea[i]
        g = gain
        if has_friction:
            u = u - _friction(fric, i, v[i])
            cap = 0.5 * inertia[i] / (abs(_friction_slope(fric, i, v[i])) * dt + 1e-300)
            if cap < g:
                g = cap
        est[i] = est[i] + g * (u - est[i])
    return True


@njit(cache=True, nogil=True, _nrt=False)
def joint_wrench(R, p0, f, p, m, out):  # pragma: no cover - compiled
    """The wrench (f at p, moment m; a frame's axes) in its joint's frame (the frame at ``R``, ``p0`` there):
    out[:3] = R f, out[3:] = (R p + p0) x (R f) + R m."""
    fj0 = R[0, 0] * f[0] + R[0, 1] * f[1] + R[0, 2] * f[2]
    fj1 = R[1, 0] * f[0] + R[1, 1] * f[1] + R[1, 2] * f[2]
    fj2 = R[2, 0] * f[0] + R[2, 1] * f[1] + R[2, 2] * f[2]
    pj0 = R[0, 0] * p[0] + R[0, 1] * p[1] + R[0, 2] * p[2] + p0[0]
    pj1 = R[1, 0] * p[0] + R[1, 1] * p[1] + R[1, 2] * p[2] + p0[1]
    pj2 = R[2, 0] * p[0] + R[2, 1] * p[1] + R[2, 2] * p[2] + p0[2]
    out[0], out[1], out[2] = fj0, fj1, fj2
    out[3] = pj1 * fj2 - pj2 * fj1 + R[0, 0] * m[0] + R[0, 1] * m[1] + R[0, 2] * m[2]
    out[4] = pj2 * fj0 - pj0 * fj2 + R[1, 0] * m[0] + R[1, 1] * m[1] + R[1, 2] * m[2]
    out[5] = pj0 * fj1 - pj1 * fj0 + R[2, 0] * m[0] + R[2, 1] * m[1] + R[2, 2] * m[2]
    return True

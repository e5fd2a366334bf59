"""The sliding mode's, the adaptive law's and the LQR's compiled ticks (smc.py, adaptive.py, lqr.py).

An entry point reads an array as the type it was compiled for: an array of more dimensions
overruns the argument's record while it is read (numba's unboxing copies every dimension), and
one of 8-byte integers is read as float64. So the arrays a caller passes are checked first, in
Python (:func:`tick_arrays`: float64 vectors of the joints' number, any strides); the kernels
check the lengths again and return False on a mismatch (they then computed nothing). ``K``
packs a controller's rows: its constants, the tick's work rows, its state. The friction of
eqs 41-43 is :mod:`exo_pin.controllers.kernels`' (the same operations as the numpy model's).
"""

from __future__ import annotations

import numpy as np

from ..util.numba_cache import numba_cache_dir
from .base import F8, tick_vectors

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

from ..leg.friction_kernels import friction as _friction  # noqa: E402
from ..leg.friction_kernels import friction_slope as _friction_slope  # noqa: E402
from .kernels import add_to  # noqa: E402

__all__ = ["tick_arrays", "add_to", "smc_command", "smc_peak", "smc_jacobian", "adaptive_reference",
           "adaptive_torque", "adaptive_jacobian", "adaptive_update", "lqr_tick", "lqr_advance"]

_tick = njit(cache=True, nogil=True, _nrt=False)
"""The decorator of the kernels below that allocate nothing: compiled without numba's reference-counted
runtime, an array argument is read without the allocation that registers it there (about 0.06 us
an array; a tick passes seven). Only arrays of the compiled dimensions may be passed (:func:`tick_arrays`)."""


def tick_arrays(shape, q, v, ref):
    """The tick's arrays as the entry points may read them: float64 vectors of ``shape``.

    The same arrays where they are (what the simulator passes, at the cost of a few comparisons),
    else contiguous float64 copies (:func:`exo_pin.controllers.base.tick_vectors`).

    Parameters
    ----------
    shape : tuple of int
        ``(nv,)``.
    q, v : array_like
        The measured state.
    ref : Reference
        The desired motion (q, qd, qdd).

    Returns
    -------
    q, v : ndarray
    ref : Reference

    Raises
    ------
    ExoPinError
        An array of another shape.
    """
    rq, rqd, rqdd = ref
    try:  # readable's check with the shapes', inlined: the hot path of every tick of these controllers
        if (q.shape == v.shape == rq.shape == rqd.shape == rqdd.shape == shape
                and q.dtype is v.dtype is rq.dtype is rqd.dtype is rqdd.dtype is F8):
            return q, v, ref
    except AttributeError:  # not arrays
        pass
    return tick_vectors(shape, q, v, ref)


@njit(cache=True, nogil=True, inline="always")
def _vec_n(a, n):  # pragma: no cover - compiled
    """``a`` has n elements."""
    return a.shape[0] == n


@njit(cache=True, nogil=True, inline="always")
def _tick_n(q, v, rq, rqd, rqdd, n):  # pragma: no cover - compiled
    return _vec_n(q, n) and _vec_n(v, n) and _vec_n(rq, n) and _vec_n(rqd, n) and _vec_n(rqdd, n)


@njit(cache=True, nogil=True, inline="always")
def _held(peak, d):  # pragma: no cover - compiled
    """np.maximum(peak, d): the larger, NaN if either is."""
    return d if (d > peak or d != d) else peak


@njit(cache=True, nogil=True, inline="always")
def _clip(x, lo, hi):  # pragma: no cover - compiled
    """np.clip(x, lo, hi) (NaN stays NaN)."""
    return lo if x < lo else (hi if x > hi else x)


# ``K`` of the sliding mode: rows Lambda, omega, eta_0, delta (constants), a, the friction at v
# (each tick's), the held peak demand (the state), then optionally the friction's four.
_SMC_FRICTION = 7


@njit(cache=True, nogil=True, inline="always")
def _smc_eta(K, rqdd, x, i):  # pragma: no cover - compiled
    """The switching gain eta_0 + delta max(peak, |qdd_d - aba(q_d, qd_d, 0)|) on joint i."""
    return K[2, i] + K[3, i] * _held(K[6, i], abs(rqdd[i] - x[i]))


@_tick
def smc_command(q, v, rq, rqd, rqdd, x, K):  # pragma: no cover - compiled
    """The sliding mode's commanded acceleration into ``K[4]`` and the friction at ``v`` into ``K[5]``.

    a = qdd_d + Lambda de + eta sat(s / phi), s = de + Lambda e, phi = eta / omega, eta from the
    held peak ``K[6]`` and the reference's demand |qdd_d - x| (x = ABA(q_d, qd_d, 0)), as
    :class:`exo_pin.controllers.smc.SlidingMode` orders it.
    """
    n = K.shape[1]
    if not (_tick_n(q, v, rq, rqd, rqdd, n) and _vec_n(x, n)):
        return False
    for i in range(n):
        eta = _smc_eta(K, rqdd, x, i)
        de = rqd[i] - v[i]
        s = de + K[0, i] * (rq[i] - q[i])
        phi = eta / K[1, i]
        K[4, i] = rqdd[i] + K[0, i] * de + eta * _clip(s / phi, -1.0, 1.0)
    if K.shape[0] > _SMC_FRICTION:
        fric = K[_SMC_FRICTION:]
        for i in range(n):
            K[5, i] = _friction(fric, i, v[i])
    return True


@_tick
def smc_peak(rqdd, x, K):  # pragma: no cover - compiled
    """The held peak ``K[6]`` <- max(peak, |qdd_d - x|) (x = ABA(q_d, qd_d, 0))."""
    n = K.shape[1]
    if not (_vec_n(rqdd, n) and _vec_n(x, n)):
        return False
    for i in range(n):
        K[6, i] = _held(K[6, i], abs(rqdd[i] - x[i]))
    return True


@_tick
def smc_jacobian(q, v, rq, rqd, rqdd, x, M, K, out):  # pragma: no cover - compiled
    """The sliding mode's (d tau/dq, d tau/dv) into ``out`` (2, n, n): -M g Lambda and -M (Lambda + g)
    + F'(v), g = omega inside the layer (|s| < phi), else 0. ``M``: CRBA's upper triangle."""
    n = K.shape[1]
    if not (_tick_n(q, v, rq, rqd, rqdd, n) and _vec_n(x, n)):
        return False
    for j in range(n):
        eta = _smc_eta(K, rqdd, x, j)
        s = (rqd[j] - v[j]) + K[0, j] * (rq[j] - q[j])
        g = K[1, j] if abs(s) < eta / K[1, j] else 0.0
        gl = g * K[0, j]
        lg = K[0, j] + g
        for i in range(n):
            m = M[i, j] if i <= j else M[j, i]
            out[0, i, j] = -m * gl
            out[1, i, j] = -m * lg
    if K.shape[0] > _SMC_FRICTION:
        fric = K[_SMC_FRICTION:]
        for i in range(n):
            out[1, i, i] += _friction_slope(fric, i, v[i])
    return True


# ``K`` of the adaptive law: rows Lambda, K_D (constants), a_r, p, m, s, the friction at v, ff, fb
# (each tick's), then optionally the friction's four.
_ADAPTIVE_FRICTION = 9


@_tick
def adaptive_reference(q, v, rq, rqd, rqdd, K):  # pragma: no cover - compiled
    """The adaptive law's vectors into ``K`` rows: a_r = qdd_d + Lambda de, p = (v + w) / 2,
    m = (v - w) / 2 (w = qd_d + Lambda e), s = de + Lambda e, and the friction at ``v``."""
    n = K.shape[1]
    if not _tick_n(q, v, rq, rqd, rqdd, n):
        return False
    for i in range(n):
        e = rq[i] - q[i]
        de = rqd[i] - v[i]
        w = rqd[i] + K[0, i] * e
        K[2, i] = rqdd[i] + K[0, i] * de
        K[3, i] = 0.5 * (v[i] + w)
        K[4, i] = 0.5 * (v[i] - w)
        K[5, i] = de + K[0, i] * e
    if K.shape[0] > _ADAPTIVE_FRICTION:
        fric = K[_ADAPTIVE_FRICTION:]
        for i in range(n):
            K[6, i] = _friction(fric, i, v[i])
    return True


@_tick
def adaptive_torque(r1, r2, K):  # pragma: no cover - compiled
    """ff = r1 - r2 (+ the friction) into ``K[7]``, fb = K_D s into ``K[8]``, tau = ff + fb into ``r1``;
    r1, r2 the two RNEAs on the estimate's models (M a_r + c(p) + g and c(m): Y theta + J_m a_r)."""
    n = K.shape[1]
    if not (_vec_n(r1, n) and _vec_n(r2, n)):
        return False
    fric = K.shape[0] > _ADAPTIVE_FRICTION
    for i in range(n):
        ff = r1[i] - r2[i]
        if fric:
            ff += K[6, i]
        fb = K[1, i] * K[5, i]
        K[7, i] = ff
        K[8, i] = fb
        r1[i] = ff + fb
    return True


@_tick
def adaptive_jacobian(M, v, K, out):  # pragma: no cover - compiled
    """The adaptive law's stiff (d tau/dq, d tau/dv) into ``out``: -diag(K_D Lambda) and
    -diag(K_D) - M Lambda + F'(v). ``M``: CRBA's upper triangle."""
    n = K.shape[1]
    if not _vec_n(v, n):
        return False
    for i in range(n):
        for j in range(n):
            m = M[i, j] if i <= j else M[j, i]
            if i == j:
                out[0, i, j] = -(K[1, i] * K[0, i])
                out[1, i, j] = -K[1, i] - m * K[0, j]
            else:
                out[0, i, j] = -0.0
                out[1, i, j] = -0.0 - m * K[0, j]
    if K.shape[0] > _ADAPTIVE_FRICTION:
        fric = K[_ADAPTIVE_FRICTION:]
        for i in range(n):
            out[1, i, i] += _friction_slope(fric, i, v[i])
    return True


@njit(cache=True, nogil=True)
def adaptive_update(Y1, Y2, K, dz, links, Pm, basis, bounds, G, theta0, dt, sigma, normc, phi, phi_out,
                    theta_out):  # pragma: no cover - compiled
    """One step of the adaptive law (:meth:`exo_pin.controllers.adaptive.Adaptive.phi_rate`, then the
    projection and the parameters): phi_out = Proj(phi + dt rate), theta_out its parameters.

    Y = Y1 - Y2 is the regressor (Y1 at (q, p, a_r) with gravity, Y2 at (q, m, 0) without);
    ``K[5]`` is s; ``links`` the massive links, ``Pm`` their (10, 10) maps phi -> theta,
    ``basis`` the (10, 4, 4) symmetric basis, ``bounds`` rows lo, hi per link, ``G`` rows the gain
    and phi_0, ``normc`` = K_D,min omega_a.
    """
    n = Y1.shape[0]
    L = links.shape[0]
    size = 10 * L
    Yp = np.empty((n, size))
    for li in range(L):
        c0 = 10 * links[li]
        for i in range(n):
            for k in range(10):
                acc = 0.0
                for j in range(10):
                    acc += (Y1[i, c0 + j] - Y2[i, c0 + j]) * Pm[li, j, k]
                Yp[i, 10 * li + k] = acc
    sdz = np.empty(n)
    for i in range(n):
        sdz[i] = K[5, i] - _clip(K[5, i], -dz[i], dz[i])
    tot = 0.0
    for i in range(n):
        for k in range(size):
            tot += Yp[i, k] * Yp[i, k] * G[0, k]
    norm = 1.0 + tot / normc
    x = np.empty(size)
    for k in range(size):
        acc = 0.0
        for i in range(n):
            acc += Yp[i, k] * sdz[i]
        rate = G[0, k] * acc / norm
        if sigma != 0.0:
            rate -= sigma * (phi[k] - G[1, k])
        x[k] = phi[k] + dt * rate
    J = np.empty((4, 4))
    Jt = np.empty((4, 4))
    for li in range(L):
        for a in range(4):
            for b in range(4):
                acc = 0.0
                for k in range(10):
                    acc += x[10 * li + k] * basis[k, a, b]
                J[a, b] = acc
        w, V = np.linalg.eigh(J)
        for c in range(4):
            w[c] = _clip(w[c], bounds[0, li], bounds[1, li])
        for a in range(4):
            for b in range(4):
                acc = 0.0
                for c in range(4):
                    acc += V[a, c] * w[c] * V[b, c]
                Jt[a, b] = acc
        for k in range(10):
            acc = 0.0
            for a in range(4):
                for b in range(4):
                    acc += basis[k, a, b] * Jt[a, b]
            phi_out[10 * li + k] = acc
    theta_out[:] = theta0
    for li in range(L):
        c0 = 10 * links[li]
        for r in range(10):
            acc = 0.0
            for k in range(10):
                acc += Pm[li, r, k] * phi_out[10 * li + k]
            theta_out[c0 + r] = acc
    return True


@njit(cache=True, nogil=True, inline="always")
def _lqr_fb(q, v, rq, rqd, K, U, i):  # pragma: no cover - compiled
    """Row i of Kq (q_d - q) + Kv (qd_d - qd) - sum_k Ku_k u_k, the torques in flight ``U[:-1]`` oldest first."""
    n = q.shape[0]
    aq = 0.0
    av = 0.0
    for j in range(n):
        aq += K[0, i, j] * (rq[j] - q[j])
        av += K[1, i, j] * (rqd[j] - v[j])
    fb = aq + av
    for k in range(U.shape[0] - 1):
        au = 0.0
        for j in range(n):
            au += K[2 + k, i, j] * U[k, j]
        fb = fb - au
    return fb


@_tick
def lqr_tick(q, v, rq, rqd, rqdd, g, K, U, fric, out):  # pragma: no cover - compiled
    """LQR's torque: out rows ff = G(q_d) [+ M0 qdd_d] [+ friction(qd_d)], fb (state feedback and
    the in-flight torques ``U[:-1]``), tau = ff + fb. ``K`` stacks Kq, Kv, the Ku (one per torque in
    flight) and, for the inertial feedforward, M0; ``fric`` has no columns without friction."""
    n = g.shape[0]
    if not _tick_n(q, v, rq, rqd, rqdd, n):
        return False
    inertial = K.shape[0] > 1 + U.shape[0]
    m0 = K.shape[0] - 1
    for i in range(n):
        ff = g[i]
        if inertial:
            acc = 0.0
            for j in range(n):
                acc += K[m0, i, j] * rqdd[j]
            ff += acc
        if fric.shape[1]:
            ff += _friction(fric, i, rqd[i])
        fb = _lqr_fb(q, v, rq, rqd, K, U, i)
        out[0, i] = ff
        out[1, i] = fb
        out[2, i] = ff + fb
    return True


@_tick
def lqr_advance(q, v, rq, rqd, K, U):  # pragma: no cover - compiled
    """The torques in flight ``U[:-1]`` (oldest first) move up one place; this sample's feedback joins
    last. ``U``'s last row is the kernel's scratch."""
    n = K.shape[1]
    if not (_vec_n(q, n) and _vec_n(v, n) and _vec_n(rq, n) and _vec_n(rqd, n)):
        return False
    d = U.shape[0] - 1
    for i in range(n):
        U[d, i] = _lqr_fb(q, v, rq, rqd, K, U, i)
    for k in range(d):
        for i in range(n):
            U[k, i] = U[k + 1, i]
    return True

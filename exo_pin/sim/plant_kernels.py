"""The simulator's compiled steps: the plant's integration between Pinocchio's calls, per sample.

:mod:`exo_pin.sim.simulator` calls Pinocchio for M (CRBA) and the nonlinear effects (or ABA), and
one of these kernels for the rest of a step: the friction of eqs 41-43 and its slope, the
linearised implicit system and its solve, the state update, written straight into the run's
record. The linear system is solved by Gaussian elimination with partial pivoting (7 x 7: no
LAPACK call, no allocation); the numbers agree with the numpy step they replace to rounding
(tests/test_plant_kernels.py).
"""

from __future__ import annotations

import math

from ..leg.friction_kernels import friction as _friction
from ..leg.friction_kernels import friction_slope as _friction_slope
from ..util.numba_cache import numba_cache_dir

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["implicit_step", "explicit_step", "zoh_substep", "state_error"]


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def _solve_into(A, b, x):  # pragma: no cover - compiled
    """x = A^-1 b by Gaussian elimination with partial pivoting; A and b are overwritten."""
    n = b.shape[0]
    for c in range(n):
        p = c
        best = abs(A[c, c])
        for r in range(c + 1, n):
            if abs(A[r, c]) > best:
                best = abs(A[r, c])
                p = r
        if p != c:
            for k in range(n):
                A[c, k], A[p, k] = A[p, k], A[c, k]
            b[c], b[p] = b[p], b[c]
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            if f != 0.0:
                for k in range(c + 1, n):
                    A[r, k] -= f * A[c, k]
                b[r] -= f * b[c]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for k in range(r + 1, n):
            acc -= A[r, k] * x[k]
        x[r] = acc / A[r, r]


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def implicit_step(M, nle, tau1, kq, kv, q, v, vm, h, fric, work, q_out, v_out):  # pragma: no cover - compiled
    """The ``implicit`` scheme's step (Newmark gamma = 1, beta = 1/2, linearised in the feedback):
    ``(M - h K_v - h^2/2 K_q + h F'(v_m)) dv = h (tau_1 - nle + h K_q v - f(v))``,
    ``q_out = q + h v + h dv / 2``, ``v_out = v + dv``.

    ``M`` is CRBA's upper triangle; ``fric`` (4, n) or (4, 0) without friction; ``work`` (n + 2, n) scratch.
    """
    n = q.shape[0]
    A = work[:n]
    b = work[n]
    dv = work[n + 1]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += kq[i, j] * v[j]
        b[i] = tau1[i] - nle[i] + h * acc
        for j in range(n):
            m = M[i, j] if i <= j else M[j, i]
            A[i, j] = m - h * kv[i, j] - 0.5 * h * h * kq[i, j]
    if fric.shape[1]:
        for i in range(n):
            b[i] -= _friction(fric, i, v[i])
            A[i, i] += h * _friction_slope(fric, i, vm[i])
    _solve_into(A, b, dv)
    for i in range(n):
        d = h * dv[i]
        q_out[i] = q[i] + h * v[i] + 0.5 * h * d
        v_out[i] = v[i] + d


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def explicit_step(a, q, v, h, q_out, v_out):  # pragma: no cover - compiled
    """The ``explicit`` scheme's update from ABA's acceleration: q += h v + h^2 a / 2, v += h a."""
    for i in range(q.shape[0]):
        q_out[i] = q[i] + h * v[i] + 0.5 * h * h * a[i]
        v_out[i] = v[i] + h * a[i]


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def friction_drive(tau, v, fric, out):  # pragma: no cover - compiled
    """out = tau - f(v): the torque that moves the links (eq 40)."""
    for i in range(tau.shape[0]):
        out[i] = tau[i] - (_friction(fric, i, v[i]) if fric.shape[1] else 0.0)


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def zoh_substep(M, nle, tau, q, v, hs, fric, work):  # pragma: no cover - compiled
    """One of the ``zoh`` scheme's substeps, in place: semi-implicit Euler, implicit in friction,
    ``(M + hs F'(v)) dv/dt = tau - nle - f(v)``, v += hs dv/dt, q += hs v."""
    n = q.shape[0]
    A = work[:n]
    b = work[n]
    acc = work[n + 1]
    for i in range(n):
        b[i] = tau[i] - nle[i]
        for j in range(n):
            A[i, j] = M[i, j] if i <= j else M[j, i]
    if fric.shape[1]:
        for i in range(n):
            b[i] -= _friction(fric, i, v[i])
            A[i, i] += hs * _friction_slope(fric, i, v[i])
    _solve_into(A, b, acc)
    for i in range(n):
        v[i] = v[i] + hs * acc[i]
        q[i] = q[i] + hs * v[i]


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def state_error(q, v, q_ref):  # pragma: no cover - compiled
    """max |q_ref - q| over the joints, or -1.0 where the state is not finite (the loop's divergence check)."""
    err = 0.0
    for i in range(q.shape[0]):
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            return -1.0
        e = abs(q_ref[i] - q[i])
        if e > err:
            err = e
    return err

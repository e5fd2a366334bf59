"""The controllers' compiled pieces: the arithmetic of one tick around Pinocchio's C++ calls.

A tick is at most a few calls: one of these kernels (the command, the friction of eqs 41-43,
the feedback), Pinocchio's own algorithm where it has one (``rnea``, ``aba``, ``crba``), and
no numpy temporaries in between. Each kernel writes into buffers the controller owns, in the
same order of operations as the numpy code it replaces (:class:`exo_pin.leg.friction.StribeckFriction`),
so the torques agree to rounding (tests/controllers/test_kernels.py).

The kernels that allocate nothing are compiled without numba's reference-counted runtime
(``_nrt=False``): an array argument is then read without registering it there, about 0.06 us an
array a call. ``fric`` is always the (4, n) array of :attr:`exo_pin.leg.friction.StribeckFriction.packed`: T_brk,
T_C, f, omega_brk per joint.
"""

from __future__ import annotations

from ..leg.friction_kernels import friction as _friction
from ..leg.friction_kernels import friction_slope as _friction_slope
from ..util.numba_cache import numba_cache_dir

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["add_to", "ctc_command", "mr_command", "propagate_2x2", "ctc_jacobian",
           "pd_tick"]

@njit(cache=True, nogil=True, inline="always")
def vector_ok(a, n):  # pragma: no cover - compiled
    """``a`` is a contiguous vector of n float64 (what the entry points may read without checks)."""
    return a.shape[0] == n and a.strides[0] == 8


@njit(cache=True, nogil=True, inline="always")
def state_ok(q, v, rq, rqd, rqdd, n):  # pragma: no cover - compiled
    """The five vectors of a tick (measured state, reference) are contiguous vectors of n."""
    return vector_ok(q, n) and vector_ok(v, n) and vector_ok(rq, n) and vector_ok(rqd, n) and vector_ok(rqdd, n)


@njit(cache=True, nogil=True, _nrt=False)
def add_to(a, b):  # pragma: no cover - compiled
    """a += b in place (no array returned: boxing one costs as much as the addition)."""
    for i in range(a.shape[0]):
        a[i] += b[i]
    return True


@njit(cache=True, nogil=True, _nrt=False)
def ctc_command(q, v, rq, rqd, rqdd, P, af):  # pragma: no cover - compiled
    """Eq (44)'s bracket into ``af[0]`` (qdd_d + Kv (qd_d - qd) + Kp (q_d - q)) and, where ``P``
    has friction rows, the friction at the measured velocity into ``af[1]``.

    ``P`` rows: Kp, Kv, then optionally :attr:`~exo_pin.leg.friction.StribeckFriction.packed`'s four.
    Returns False, computing nothing, when the vectors are not contiguous vectors of n
    (the caller then converts them, :func:`exo_pin.controllers.base.tick_vectors`).
    """
    n = P.shape[1]
    if not state_ok(q, v, rq, rqd, rqdd, n):
        return False
    for i in range(n):
        af[0, i] = rqdd[i] + P[1, i] * (rqd[i] - v[i]) + P[0, i] * (rq[i] - q[i])
    if P.shape[0] > 2:
        fric = P[2:]
        for i in range(n):
            af[1, i] = _friction(fric, i, v[i])
    return True


@njit(cache=True, nogil=True, _nrt=False)
def mr_command(q, v, rq, rqd, rqdd, em, started, w, P, af):  # pragma: no cover - compiled
    """Model-reference CTC's bracket: eq (44) on the reference model's output, as :func:`ctc_command`.

    The model's error ``em`` (rows e_m, de_m), or the measured error before the first tick
    (``started[0]`` False), gives q_m = q_d - e_m, qd_m = qd_d - de_m, qdd_m = qdd_d - dde_m with
    dde_m = -2 w de_m - w^2 e_m.
    """
    n = P.shape[1]
    if not state_ok(q, v, rq, rqd, rqdd, n):
        return False
    w2 = w ** 2
    for i in range(n):
        if started[0]:
            e = em[0, i]
            de = em[1, i]
        else:
            e = rq[i] - q[i]
            de = rqd[i] - v[i]
        dde = -2.0 * w * de - w2 * e
        qm = rq[i] - e
        qdm = rqd[i] - de
        qddm = rqdd[i] - dde
        af[0, i] = qddm + P[1, i] * (qdm - v[i]) + P[0, i] * (qm - q[i])
    if P.shape[0] > 2:
        fric = P[2:]
        for i in range(n):
            af[1, i] = _friction(fric, i, v[i])
    return True


@njit(cache=True, nogil=True, _nrt=False)
def propagate_2x2(phi, x):  # pragma: no cover - compiled
    """x <- phi x per column: (x0, x1) = (phi00 x0 + phi01 x1, phi10 x0 + phi11 x1), in place."""
    for i in range(x.shape[1]):
        a = x[0, i]
        b = x[1, i]
        x[0, i] = phi[0, 0] * a + phi[0, 1] * b
        x[1, i] = phi[1, 0] * a + phi[1, 1] * b


@njit(cache=True, nogil=True, _nrt=False)
def ctc_jacobian(M, kp, kv, fric, v, out):  # pragma: no cover - compiled
    """(d tau/dq, d tau/dv) of eq (44) with friction into ``out`` (2, n, n): -M Kp, -M Kv + F'(v).

    ``M`` is CRBA's output, of which only the upper triangle is set (Pinocchio's contract).
    Returns False, computing nothing, where ``v`` is not a contiguous vector of n.
    """
    n = kp.shape[0]
    if not vector_ok(v, n):
        return False
    for i in range(n):
        for j in range(n):
            m = M[i, j] if i <= j else M[j, i]
            out[0, i, j] = -m * kp[j]
            out[1, i, j] = -m * kv[j]
    if fric.shape[1]:
        for i in range(n):
            out[1, i, i] += _friction_slope(fric, i, v[i])
    return True


@njit(cache=True, nogil=True, _nrt=False)
def pd_tick(q, v, rq, rqd, rqdd, kp, kv, ff, out):  # pragma: no cover - compiled
    """The PD of Figs 12-13 on a feedforward: out rows ff, fb = Kp (q_d - q) + Kv (qd_d - qd), tau = ff + fb.

    Returns False, computing nothing, for vectors that are not contiguous vectors of n.
    """
    n = kp.shape[0]
    if not (state_ok(q, v, rq, rqd, rqdd, n) and vector_ok(ff, n)):
        return False
    for i in range(n):
        fb = kp[i] * (rq[i] - q[i]) + kv[i] * (rqd[i] - v[i])
        out[0, i] = ff[i]
        out[1, i] = fb
        out[2, i] = ff[i] + fb
    return True

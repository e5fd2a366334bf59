"""The lockstep closed loop's element-wise arithmetic, compiled (:func:`exo_pin.sim.lockstep.ctc_lockstep`).

Two calls a step replace fourteen numpy calls on the state of every running robot: eq (44)'s
commanded acceleration with the running largest error, and the integrator. Each element gets
the numpy code's operations in its order (products, sums and differences, IEEE-exact in any
implementation; no ``fastmath``, so nothing is fused or reordered), so the states are the same
bits (tests/test_stack_kernels.py). The friction of eqs 41-43 stays in numpy: its ``exp`` and
``tanh`` are numpy's own (SIMD) functions, whose last bits differ from libm's.
"""

from __future__ import annotations

from ..util.numba_cache import numba_cache_dir

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["command", "integrate"]


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def command(qr, vr, ar, q, v, kp, kv, max_err, a_cmd):  # pragma: no cover - compiled
    """a_cmd = qdd_d + kv (qd_d - qd) + kp (q_d - q) (eq 44, summed as the numpy code sums it) and
    max_err = np.maximum(max_err, |q_d - q|) (NaN wins, as in numpy)."""
    for i in range(q.shape[0]):
        e = qr[i] - q[i]
        a = abs(e)
        m = max_err[i]
        max_err[i] = a if (a > m or a != a) else m
        a_cmd[i] = ((vr[i] - v[i]) * kv + ar[i]) + e * kp


@njit(cache=True, nogil=True, _nrt=False)  # allocates nothing: no reference counting
def integrate(q, v, acc, h, half_h2):  # pragma: no cover - compiled
    """q += h v + h^2 a / 2 (as (v h + q) + a h^2 / 2), v += h a; ``h`` and ``half_h2`` per coordinate."""
    for i in range(q.shape[0]):
        q[i] = (v[i] * h[i] + q[i]) + acc[i] * half_h2[i]
        v[i] = v[i] + acc[i] * h[i]

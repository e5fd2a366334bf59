"""The fused, allocation-free single-sample path of the control loop, compiled with numba.

One compiled call evaluates the whole network (scalers folded into the first and last layers,
as :class:`~exo_pin.networks.mlp.FastMLP`) and, for the hybrid controller, the PD feedback too:
``tau = net([q_d, qd_d, qdd_d, height, mass]) + Kp (q_d - q) + Kv (qd_d - qd)``. A numpy
version costs one interpreter round trip per matrix product, bias and tanh (11 calls for the
paper's 4 layers, about 6 us); the fused kernel does the 973 multiply-adds in one call.
Compiled on first use and cached on disk (``cache=True``) in the user's cache directory
(:func:`exo_pin.numba_cache.numba_cache_dir`), never inside the installed package.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..numba_cache import entry_point, numba_cache_dir

numba_cache_dir()  # before the kernels below are decorated
# numba is imported after its cache directory is set:
from numba import njit  # noqa: E402

__all__ = ["pack", "mlp_forward", "hybrid_tick", "FusedMLP"]


def pack(W: list[NDArray], b: list[NDArray]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Flatten layers into one float64 buffer (W1 row-major, b1, W2, b2, ...) and their shapes.

    Parameters
    ----------
    W : list of ndarray
        Per layer, the weights (out, in).
    b : list of ndarray
        Per layer, the biases (out,).

    Returns
    -------
    flat : ndarray of float64
        The buffer.
    shapes : ndarray of int64, shape (layers, 2)
        Each layer's (out, in).
    """
    flat = np.concatenate([np.concatenate([w.ravel(), bb.ravel()]) for w, bb in zip(W, b)]).astype(np.float64)
    shapes = np.array([w.shape for w in W], dtype=np.int64)
    return flat, shapes


@njit(cache=True, nogil=True, fastmath=False)
def mlp_forward(flat, shapes, x, work, out):  # pragma: no cover - compiled
    """tanh hidden layers, linear last layer; ``work`` is (2, max width) scratch."""
    n_layers = shapes.shape[0]
    off = 0
    src = 0
    for layer in range(n_layers):
        n_out = shapes[layer, 0]
        n_in = shapes[layer, 1]
        bias = off + n_out * n_in
        last = layer == n_layers - 1
        for i in range(n_out):
            acc = flat[bias + i]
            row = off + i * n_in
            if layer == 0:
                for k in range(n_in):
                    acc += flat[row + k] * x[k]
            else:
                for k in range(n_in):
                    acc += flat[row + k] * work[src, k]
            if last:
                out[i] = acc
            else:
                work[1 - src, i] = np.tanh(acc)
        off = bias + n_out
        src = 1 - src
    return out


@njit(cache=True, nogil=True, fastmath=False)
def hybrid_tick(flat, shapes, offsets, q_d, qd_d, qdd_d, subject, q, v, kp, kv, x, work, ff, fb, tau):  # pragma: no cover
    """The hybrid controller's torque in one call: network feedforward + PD; fills x, ff, fb, tau.

    Returns False, computing nothing, when a vector is not a contiguous vector of the joints'
    number (the entry point the tick calls does not check).

    ``offsets`` are the first columns of the q, qd, qdd and subject blocks of the network's
    input row (:attr:`exo_pin.features.Layout.offsets`); this kernel does not know the layout.
    """
    n = kp.shape[0]
    for a in (q_d, qd_d, qdd_d, q, v):
        if a.shape[0] != n or a.strides[0] != 8:  # not a contiguous vector of n: the caller converts it
            return False
    for j in range(n):
        x[offsets[0] + j] = q_d[j]
        x[offsets[1] + j] = qd_d[j]
        x[offsets[2] + j] = qdd_d[j]
    for j in range(subject.shape[0]):
        x[offsets[3] + j] = subject[j]
    mlp_forward(flat, shapes, x, work, ff)
    for j in range(n):
        fb[j] = kp[j] * (q_d[j] - q[j]) + kv[j] * (qd_d[j] - v[j])
        tau[j] = ff[j] + fb[j]
    return True


class FusedMLP:
    """Single-sample inference through :func:`mlp_forward` (same numbers as the torch module to 1e-6).

    ``f(x)`` writes into and returns an internal buffer; ``f(x, out)`` writes into ``out``.
    With the input layout's block ``offsets`` (:attr:`exo_pin.features.Layout.offsets`),
    :meth:`hybrid` is the hybrid controller's whole tick, :func:`hybrid_tick`
    (:class:`exo_pin.networks.base.TickKernel`).

    Parameters
    ----------
    W, b : list of arrays
        The layers' weights (out x in) and biases, scalers folded in
        (:func:`exo_pin.networks.mlp.folded_layers`).
    offsets : array of int, optional
        First columns of the q, qd, qdd and subject blocks of the input row; needed by :meth:`hybrid`.
    """

    def __init__(self, W: list[NDArray], b: list[NDArray], offsets: NDArray | None = None) -> None:
        self.flat, self.shapes = pack(W, b)
        self.work = np.zeros((2, int(self.shapes[:, 0].max())))
        self.out = np.empty(int(self.shapes[-1, 0]))
        self.n_inputs = int(self.shapes[0, 1])
        self.offsets = offsets
        self._tick = None  # hybrid_tick's entry point, made on the first tick (numba_cache.entry_point)

    def __call__(self, x: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        return mlp_forward(self.flat, self.shapes, x, self.work, self.out if out is None else out)

    def hybrid(self, q_d: NDArray, qd_d: NDArray, qdd_d: NDArray, subject: NDArray, q: NDArray, v: NDArray,
               kp: NDArray, kv: NDArray, x: NDArray, ff: NDArray, fb: NDArray, tau: NDArray) -> bool:
        """One hybrid tick, network and PD in one compiled call (:func:`hybrid_tick`); fills x, ff, fb, tau.

        Returns False, computing nothing, for arrays the kernel does not read as they are (another
        dtype, not contiguous, another size): convert them and call again.

        Parameters
        ----------
        q_d, qd_d, qdd_d, subject, q, v, kp, kv, x, ff, fb, tau : ndarray
            As :meth:`exo_pin.networks.base.TickKernel.hybrid`; needs the constructor's ``offsets``.
        """
        if self._tick is None:
            self._tick = entry_point(hybrid_tick, self.flat, self.shapes, self.offsets, q_d, qd_d, qdd_d, subject, q, v,
                                     kp, kv, x, self.work, ff, fb, tau)
        try:
            return self._tick(self.flat, self.shapes, self.offsets, q_d, qd_d, qdd_d, subject, q, v, kp, kv, x,
                              self.work, ff, fb, tau)
        except TypeError:  # another dtype, or not an array
            return False

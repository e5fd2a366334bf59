"""The fused, allocation-free single-sample path of the control loop, compiled with numba.

One compiled call evaluates the whole network (scalers folded into the first and last layers,
as :class:`~exo_pin.networks.mlp.FastMLP`) and, for the hybrid controller, the PD feedback too:
``tau = net([q_d, qd_d, qdd_d, height, mass]) + Kp (q_d - q) + Kv (qd_d - qd)``. A numpy
version costs one interpreter round trip per matrix product, bias and tanh (11 calls for the
paper's 4 layers, about 6 us); the fused kernel does the 973 multiply-adds in one call.
Compiled on first use and cached on disk (``cache=True``) in the user's cache directory
(:func:`exo_pin.util.numba_cache.numba_cache_dir`), never inside the installed package.
"""

from __future__ import annotations

from functools import partial

import numpy as np
from numpy.typing import NDArray

from ..util.numba_cache import entry_point, numba_cache_dir
from .tick import HybridTick, hybrid_buffers

numba_cache_dir()  # before the kernels below are decorated
# numba is imported after its cache directory is set:
from numba import njit  # noqa: E402

__all__ = ["pack", "pack_transposed", "mlp_forward", "forward_t", "hybrid_tick", "FusedMLP"]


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
def _forward_t(flat_t, index, x, work, out):  # pragma: no cover - compiled
    """:func:`mlp_forward` on the transposed layout :func:`pack_transposed` makes; ``index`` holds the
    layers' (out, in) from position 4 on. Each output is summed in the same order (bias, then
    input 0, 1, ...), so the bits are :func:`mlp_forward`'s (tested), but the inner loop runs over a
    contiguous row of W^T and the outputs, which vectorises without reordering a sum."""
    n_layers = (index.shape[0] - 4) // 2
    off = 0
    src = 0
    acc = work[2]
    for layer in range(n_layers):
        n_out = index[4 + 2 * layer]
        n_in = index[5 + 2 * layer]
        bias = off + n_out * n_in
        for i in range(n_out):
            acc[i] = flat_t[bias + i]
        for k in range(n_in):
            xk = x[k] if layer == 0 else work[src, k]
            w = flat_t[off + k * n_out:off + (k + 1) * n_out]
            for i in range(n_out):
                acc[i] += w[i] * xk
        if layer == n_layers - 1:
            for i in range(n_out):
                out[i] = acc[i]
        else:
            for i in range(n_out):
                work[1 - src, i] = np.tanh(acc[i])
        off = bias + n_out
        src = 1 - src


@njit(cache=True, nogil=True, fastmath=False)
def forward_t(flat_t, index, x, work, out):  # pragma: no cover - compiled
    """The network's torque for one input row into ``out`` (:func:`_forward_t`); returns ``out``."""
    _forward_t(flat_t, index, x, work, out)
    return out


@njit(cache=True, nogil=True, fastmath=False, _nrt=False)  # allocates nothing: no reference counting of its arrays
def hybrid_tick(flat_t, index, K, buf, q_d, qd_d, qdd_d, q, v):  # pragma: no cover - compiled
    """The hybrid controller's torque in one call: network feedforward + PD.

    ``flat_t``, ``index``: the network (:func:`pack_transposed`; ``index[:4]`` the first columns of
    the q, qd, qdd and subject blocks of its input row, :attr:`exo_pin.features.Layout.offsets`);
    ``K``: (2, n), Kp and Kd; ``buf``: rows ff, fb, tau, the input row (its subject block already
    written), then three rows of scratch. Fills ff, fb and tau = ff + fb.

    Returns False, computing nothing, when a vector is not a contiguous vector of the joints'
    number (the entry point the tick calls does not check).
    """
    n = K.shape[1]
    for a in (q_d, qd_d, qdd_d, q, v):
        if a.shape[0] != n or a.strides[0] != 8:  # not a contiguous vector of n: the caller converts it
            return False
    x = buf[3]
    for j in range(n):
        x[index[0] + j] = q_d[j]
        x[index[1] + j] = qd_d[j]
        x[index[2] + j] = qdd_d[j]
    ff = buf[0]
    _forward_t(flat_t, index, x, buf[4:], ff)
    kp = K[0]
    kv = K[1]
    fb = buf[1]
    tau = buf[2]
    for j in range(n):
        fb[j] = kp[j] * (q_d[j] - q[j]) + kv[j] * (qd_d[j] - v[j])
        tau[j] = ff[j] + fb[j]
    return True


def pack_transposed(W: list[NDArray], b: list[NDArray]) -> NDArray[np.float64]:
    """:func:`pack` with each layer's weights transposed (W1^T row-major, b1, W2^T, b2, ...), the
    layout of :func:`forward_t` and :func:`hybrid_tick`.

    Parameters
    ----------
    W, b : list of ndarray
        Per layer, the weights (out, in) and the biases (out,).

    Returns
    -------
    ndarray of float64
    """
    return np.concatenate([np.concatenate([np.asarray(w).T.ravel(), np.ravel(bb)]) for w, bb in zip(W, b)]).astype(np.float64)


class FusedMLP:
    """Single-sample inference through :func:`forward_t` (same numbers as the torch module to 1e-6,
    the same bits as :func:`mlp_forward`).

    ``f(x)`` writes into and returns an internal buffer; ``f(x, out)`` writes into ``out``.
    With the input layout's block ``offsets`` (:attr:`exo_pin.features.Layout.offsets`),
    :meth:`bind` gives the hybrid controller's whole tick, :func:`hybrid_tick`
    (:class:`exo_pin.networks.base.TickKernel`).

    Parameters
    ----------
    W, b : list of arrays
        The layers' weights (out x in) and biases, scalers folded in
        (:func:`exo_pin.networks.mlp.folded_layers`).
    offsets : array of int, optional
        First columns of the q, qd, qdd and subject blocks of the input row; needed by :meth:`bind`.
    """

    def __init__(self, W: list[NDArray], b: list[NDArray], offsets: NDArray | None = None) -> None:
        self.shapes = np.array([np.shape(w) for w in W], dtype=np.int64)  # each layer's (out, in), as pack's
        self.flat_t = pack_transposed(W, b)
        self.width = int(self.shapes[:, 0].max())
        self.work = np.zeros((3, self.width))
        self.out = np.empty(int(self.shapes[-1, 0]))
        self.n_inputs = int(self.shapes[0, 1])
        self.offsets = offsets
        head = np.zeros(4) if offsets is None else np.asarray(offsets)
        self.index = np.concatenate([head, self.shapes.ravel()]).astype(np.int64)

    def __call__(self, x: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        return forward_t(self.flat_t, self.index, x, self.work, self.out if out is None else out)

    def bind(self, subject: NDArray, kp: NDArray, kv: NDArray) -> HybridTick:
        """The hybrid's tick for one subject and one set of gains (copied), one compiled call
        (:func:`hybrid_tick`; :meth:`exo_pin.networks.base.TickKernel.bind`); needs the constructor's ``offsets``.

        Parameters
        ----------
        subject : ndarray, shape (2,)
            ``[height_m, mass_kg]``.
        kp, kv : ndarray, shape (nv,)
            The PD's gains, N m/rad and N m s/rad.

        Returns
        -------
        HybridTick
        """
        if self.offsets is None:
            raise ValueError("FusedMLP.bind: made without the input layout's offsets")
        n = int(self.shapes[-1, 0])
        K, buf = hybrid_buffers(n, 7, max(self.width, self.n_inputs, n), int(self.offsets[3]), subject, kp, kv)
        z = np.zeros(n)
        fn = entry_point(hybrid_tick, self.flat_t, self.index, K, buf, z, z, z, z, z, contiguous=(0, 1, 2, 3))
        return HybridTick(partial(fn, self.flat_t, self.index, K, buf), buf[:3, :n])

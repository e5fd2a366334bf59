"""A test-only copy of ``exo_pin.networks.lagrangian_kernel`` as it was before the kernel took one
directional derivative along qd and one reverse pass (it propagated all n directions dh/dq through
the trunk and built dL/dq as an (n, n, n) tensor), kept to show that the torques did not change
(tests/networks/test_lagrangian_kernel.py). Do not edit: it is the reference."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from exo_pin.features import pack_into
from exo_pin.util.numba_cache import numba_cache_dir

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["FusedLagrangian", "lagrangian_forward"]

_SQRT_2E = math.sqrt(2.0 * math.e)


@njit(cache=True, nogil=True)
def _softplus(z):  # pragma: no cover - compiled
    return z + math.log1p(math.exp(-z)) if z > 0 else math.log1p(math.exp(z))


@njit(cache=True, nogil=True)
def _sigmoid(z):  # pragma: no cover - compiled
    return 1.0 / (1.0 + math.exp(-z)) if z >= 0 else math.exp(z) / (1.0 + math.exp(z))


@njit(cache=True, nogil=True)
def _weighted_jacobian(w, pos, count, dh, src, acc):  # pragma: no cover - compiled
    """acc[k] = sum_j w[pos + j] dh[src, j, k] over j < count: one output's row of the Jacobian."""
    for k in range(acc.shape[0]):
        acc[k] = 0.0
    for j in range(count):
        wj = w[pos + j]
        for k in range(acc.shape[0]):
            acc[k] += wj * dh[src, j, k]


@njit(cache=True, nogil=True)
def _transpose_times(A, v, out):  # pragma: no cover - compiled
    """out[j] = sum_i A[i, j] v[i] (A^T v)."""
    for j in range(out.shape[0]):
        acc = 0.0
        for i in range(v.shape[0]):
            acc += A[i, j] * v[i]
        out[j] = acc


@njit(cache=True, nogil=True, fastmath=False)
def lagrangian_forward(flat, shapes, heads, scal, arm, sub_mean, sub_sd, fric, low_rows, low_cols, offsets, x,
                       h, dh, L, dL, Ld, tmp, out):  # pragma: no cover - compiled
    """Torque for one row ``x`` = (q, qd, qdd, height, mass) into ``out``.

    ``offsets``: the first columns of the q, qd, qdd and subject blocks of ``x``
    (:attr:`exo_pin.features.Layout.offsets`); ``flat``/``shapes``: the trunk's layers packed
    (W row-major, then b), :func:`exo_pin.networks.mlp_kernel.pack`;
    ``heads``: Wd (n x H), bd, Wl (m x H), bl, Wv (H), bv, packed in that order; ``scal``: m_scale,
    v_scale, min_diag; ``fric``: (4, n) T_brk, T_C, f, omega_brk. Scratch: ``h`` (2, H), ``dh``
    (2, H, n), ``L`` and ``Ld`` (n, n), ``dL`` (n, n, n), ``tmp`` (6, n).
    """
    n = arm.shape[0]
    q = x[offsets[0]:offsets[0] + n]
    qd = x[offsets[1]:offsets[1] + n]
    qdd = x[offsets[2]:offsets[2] + n]
    for k in range(n):
        tmp[3, k] = math.sin(q[k])
        tmp[4, k] = math.cos(q[k])
    n_layers = shapes.shape[0]
    off = 0
    src = 0
    for layer in range(n_layers):
        n_out = shapes[layer, 0]
        n_in = shapes[layer, 1]
        bias = off + n_out * n_in
        for i in range(n_out):
            row = off + i * n_in
            z = flat[bias + i]
            if layer == 0:
                for k in range(n):
                    z += flat[row + k] * tmp[3, k] + flat[row + n + k] * tmp[4, k]
                for k in range(2):
                    z += flat[row + n + n + k] * (x[offsets[3] + k] - sub_mean[k]) / sub_sd[k]
            else:
                for j in range(n_in):
                    z += flat[row + j] * h[src, j]
            s = _sigmoid(z)
            h[1 - src, i] = _softplus(z)
            if layer == 0:
                for k in range(n):
                    dh[1 - src, i, k] = s * (flat[row + k] * tmp[4, k] - flat[row + n + k] * tmp[3, k])
            else:
                _weighted_jacobian(flat, row, n_in, dh, src, tmp[5])
                for k in range(n):
                    dh[1 - src, i, k] = s * tmp[5, k]
        off = bias + n_out
        src = 1 - src
    H = shapes[n_layers - 1, 0]
    m = low_rows.shape[0]
    root = math.sqrt(scal[0])
    # heads: diagonal, strictly lower part, potential
    for a in range(n):
        for b in range(n):
            L[a, b] = 0.0
            for k in range(n):
                dL[a, b, k] = 0.0
    pos = 0
    bd = n * H
    for i in range(n):
        z = heads[bd + i]
        for j in range(H):
            z += heads[pos + i * H + j] * h[src, j]
        s = _sigmoid(z)
        L[i, i] = root * (_softplus(z) + scal[2])
        _weighted_jacobian(heads, pos + i * H, H, dh, src, tmp[5])
        for k in range(n):
            dL[i, i, k] = root * s * tmp[5, k]
    pos = bd + n
    bl = pos + m * H
    for r in range(m):
        z = heads[bl + r]
        for j in range(H):
            z += heads[pos + r * H + j] * h[src, j]
        a, b = low_rows[r], low_cols[r]
        L[a, b] = root * z
        _weighted_jacobian(heads, pos + r * H, H, dh, src, tmp[5])
        for k in range(n):
            dL[a, b, k] = root * tmp[5, k]
    pos = bl + m
    # tmp[0] = y = L^T qd; tmp[1] = Ld^T qd; tmp[2] = dV/dq
    _weighted_jacobian(heads, pos, H, dh, src, tmp[2])
    for k in range(n):
        tmp[2, k] *= scal[1]
    _transpose_times(L, qd, tmp[0])
    for i in range(n):
        for j in range(n):
            ld = 0.0
            for k in range(n):
                ld += dL[i, j, k] * qd[k]
            Ld[i, j] = ld
    _transpose_times(Ld, qd, tmp[1])
    for i in range(n):
        # (L L^T + J_m) qdd
        acc = arm[i] * qdd[i]
        for j in range(n):
            lq = 0.0
            for c in range(n):
                lq += L[j, c] * L[i, c]
            acc += lq * qdd[j]
        # dM/dt qd = Ld y + L (Ld^T qd)
        for j in range(n):
            acc += Ld[i, j] * tmp[0, j] + L[i, j] * tmp[1, j]
        # - d(qd^T M qd / 2)/dq_i = - sum_ab qd_a dL[a, b, i] y_b
        dt = 0.0
        for a in range(n):
            for b in range(n):
                dt += qd[a] * dL[a, b, i] * tmp[0, b]
        acc += tmp[2, i] - dt
        # friction, eq (41)
        w_st = math.sqrt(2.0) * fric[3, i]
        xs = qd[i] / w_st
        acc += (_SQRT_2E * (fric[0, i] - fric[1, i]) * math.exp(-xs * xs) * xs
                + fric[1, i] * math.tanh(qd[i] / (fric[3, i] / 10.0)) + fric[2, i] * qd[i])
        out[i] = acc
    return out


class FusedLagrangian:
    """Single-sample inference of a :class:`~exo_pin.networks.lagrangian.LagrangianNet` through
    :func:`lagrangian_forward`; ``f(x)`` writes into and returns an internal buffer, ``f(x, out)``
    into ``out``; :meth:`hybrid` adds the hybrid's PD (:class:`exo_pin.networks.base.TickKernel`).
    The weights are copied (float64): the torch module is not kept.

    Parameters
    ----------
    net : LagrangianNet
        The model.
    """

    def __init__(self, net) -> None:
        import torch

        from exo_pin.networks.mlp_kernel import pack

        with torch.no_grad():
            W = [layer.weight.double().numpy().copy() for layer in net.trunk]
            b = [layer.bias.double().numpy().copy() for layer in net.trunk]
            self.flat, self.shapes = pack(W, b)
            self.heads = np.concatenate([t.double().numpy().ravel() for t in (
                net.head_diag.weight, net.head_diag.bias, net.head_low.weight, net.head_low.bias,
                net.head_v.weight, net.head_v.bias)])
            p = net.friction_parameters()
            self.fric = np.stack([p[k].double().numpy() for k in ("breakaway_torque", "coulomb_torque", "viscous",
                                                                  "breakaway_velocity")])
            self.scal = net.scales.double().numpy().copy()
            self.arm = net.armature.double().numpy().copy()
            self.sub_mean = net.subject_mean.double().numpy().copy()
            self.sub_sd = net.subject_sd.double().numpy().copy()
            self.low_rows = net.low_rows.numpy().astype(np.int64)
            self.low_cols = net.low_cols.numpy().astype(np.int64)
        n, H = net.n, int(self.shapes[:, 0].max())
        self.offsets = net.layout.offsets
        self.n_inputs = net.layout.n_inputs
        self.h, self.dh = np.zeros((2, H)), np.zeros((2, H, n))
        self.L, self.Ld, self.dL, self.tmp = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n, n)), np.zeros((6, n))
        self.out = np.empty(n)

    def __call__(self, x: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        return lagrangian_forward(self.flat, self.shapes, self.heads, self.scal, self.arm, self.sub_mean, self.sub_sd,
                                  self.fric, self.low_rows, self.low_cols, self.offsets, x, self.h, self.dh, self.L, self.dL,
                                  self.Ld, self.tmp, self.out if out is None else out)

    def hybrid(self, q_d: NDArray, qd_d: NDArray, qdd_d: NDArray, subject: NDArray, q: NDArray, v: NDArray,
               kp: NDArray, kv: NDArray, x: NDArray, ff: NDArray, fb: NDArray, tau: NDArray) -> None:
        """One hybrid tick: the model's kernel on the packed input row, then the PD; fills x, ff, fb, tau.

        Parameters
        ----------
        q_d, qd_d, qdd_d, subject, q, v, kp, kv, x, ff, fb, tau : ndarray
            As :meth:`exo_pin.networks.base.TickKernel.hybrid`.
        """
        pack_into(x, q_d, qd_d, qdd_d, subject)
        self(x, ff)
        np.subtract(q_d, q, out=fb)
        fb *= kp
        fb += kv * (qd_d - v)
        np.add(ff, fb, out=tau)

"""The Lagrangian model's allocation-free single-sample path, compiled with numba.

:func:`lagrangian_forward` evaluates :class:`~exo_pin.networks.lagrangian.LagrangianNet` for one input
row in one call, into preallocated buffers; :func:`hybrid_tick` adds the hybrid's PD, one compiled
call per control tick. Same numbers as the torch module to 1e-9 in float64 (tested).

The torque takes one forward directional derivative along qd (dL/dt = sum_k dL/dq_k qd_k, hence
dM/dt qd) and one reverse pass (the gradient of |L^T qd|^2 / 2 - V w.r.t. q, which is
d(qd^T M qd / 2)/dq - dV/dq; the armature does not depend on q): two passes of about one network
evaluation each, where the full Jacobian dL/dq takes n directions and an (n, n, n) tensor. The
matrix products are axpy loops over contiguous weights (stored transposed for the forward pass
and as they are for the reverse one), which vectorise without reordering a sum (no ``fastmath``).
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
from numpy.typing import NDArray

from ..leg.friction_kernels import stribeck_terms
from ..util.numba_cache import entry_point, numba_cache_dir
from .tick import HybridTick, hybrid_buffers

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["FusedLagrangian", "lagrangian_forward", "hybrid_tick"]



# index: the sizes, the input row's blocks, where each part of params starts, then the trunk's
# shapes (out, in per layer) and L's strictly lower entries (rows, then columns)
_N, _M, _LAYERS = 0, 1, 2
_OFFSETS = 3  # 4 entries: the first columns of q, qd, qdd and the subject in x
_FWD, _REV, _HEADS_T, _HEADS, _SCAL, _ARM, _SUB_MEAN, _SUB_SD = 7, 8, 9, 10, 11, 12, 13, 14
_T_BRK, _T_C, _VISCOUS, _W_BRK = 15, 16, 17, 18  # the friction's parameters, n each
_SHAPES = 19
# rows of work: (h, dh/dt) of two layers in turn, the gradient w.r.t. a layer's output and input,
# the heads' values, derivatives along qd and cotangents, the trunk's input (sin q, cos q,
# subject) and its derivative along qd, y = L^T qd, yd = (dL/dt)^T qd, r = L^T qdd, L and dL/dt
# (row-major), then each layer's softplus' slope
_G0, _HZ, _HT, _HG, _U, _DU, _Y, _YD, _R, _L, _LD, _SLOPE = 4, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16


@njit(cache=True, nogil=True, fastmath=False)
def lagrangian_forward(params, index, x, work, out):  # pragma: no cover - compiled
    """Torque for one row ``x`` = (q, qd, qdd, height, mass) into ``out``: one forward pass with its
    directional derivative along qd (L and dL/dt, hence M qdd and dM/dt qd), one reverse pass for
    the gradient of |L^T qd|^2 / 2 - V w.r.t. q (the rest of the Euler-Lagrange torque), the friction.

    ``params`` and ``index``: the weights and sizes as :meth:`FusedLagrangian.pack` lays them out
    (the trunk's and the heads' weights both transposed, for the forward pass, and as they are,
    for the reverse one); ``work``: scratch, (16 + layers, max(H, n + m + 1, 2 n + 2, n^2)).
    """
    n = index[_N]
    m = index[_M]
    n_layers = index[_LAYERS]
    P = n + m + 1
    H = index[_SHAPES + 2 * (n_layers - 1)]
    rows = index[_SHAPES + 2 * n_layers:_SHAPES + 2 * n_layers + m]
    cols = index[_SHAPES + 2 * n_layers + m:_SHAPES + 2 * n_layers + 2 * m]
    scal = params[index[_SCAL]:index[_SCAL] + 3]
    arm = params[index[_ARM]:index[_ARM] + n]
    sub_mean = params[index[_SUB_MEAN]:index[_SUB_MEAN] + 2]
    sub_sd = params[index[_SUB_SD]:index[_SUB_SD] + 2]
    t_brk = params[index[_T_BRK]:index[_T_BRK] + n]
    t_c = params[index[_T_C]:index[_T_C] + n]
    viscous = params[index[_VISCOUS]:index[_VISCOUS] + n]
    w_brk = params[index[_W_BRK]:index[_W_BRK] + n]
    q = x[index[_OFFSETS]:index[_OFFSETS] + n]
    qd = x[index[_OFFSETS + 1]:index[_OFFSETS + 1] + n]
    qdd = x[index[_OFFSETS + 2]:index[_OFFSETS + 2] + n]
    sub = x[index[_OFFSETS + 3]:index[_OFFSETS + 3] + 2]
    u = work[_U]
    du = work[_DU]
    for k in range(n):
        s = math.sin(q[k])
        c = math.cos(q[k])
        u[k] = s
        u[n + k] = c
        du[k] = c * qd[k]
        du[n + k] = -s * qd[k]
    for k in range(2):
        u[2 * n + k] = (sub[k] - sub_mean[k]) / sub_sd[k]
        du[2 * n + k] = 0.0
    # forward through the trunk, with the derivative along qd; the weights as W^T, then b
    off = index[_FWD]
    src = 0
    for layer in range(n_layers):
        n_out = index[_SHAPES + 2 * layer]
        n_in = index[_SHAPES + 2 * layer + 1]
        bias = off + n_in * n_out
        z = work[2 * (1 - src)]
        t = work[2 * (1 - src) + 1]
        for i in range(n_out):
            z[i] = params[bias + i]
            t[i] = 0.0
        for c in range(n_in):
            if layer == 0:
                uc = u[c]
                tc = du[c]
            else:
                uc = work[2 * src, c]
                tc = work[2 * src + 1, c]
            w = params[off + c * n_out:off + (c + 1) * n_out]  # a view: plain indices vectorise
            for i in range(n_out):
                z[i] += w[i] * uc
                t[i] += w[i] * tc
        slope = work[_SLOPE + layer]
        for i in range(n_out):
            zi = z[i]
            e = math.exp(-abs(zi))
            s = 1.0 / (1.0 + e) if zi >= 0 else e / (1.0 + e)
            slope[i] = s
            z[i] = max(zi, 0.0) + math.log1p(e)
            t[i] *= s
        off = bias + n_out
        src = 1 - src
    # the heads (L's diagonal, L's strictly lower part, V), stacked: H x P transposed, then biases
    h = work[2 * src]
    dh = work[2 * src + 1]
    hz = work[_HZ]
    ht = work[_HT]
    hg = work[_HG]
    off = index[_HEADS_T]
    for p in range(P):
        hz[p] = params[off + H * P + p]
        ht[p] = 0.0
    for j in range(H):
        hj = h[j]
        tj = dh[j]
        w = params[off + j * P:off + (j + 1) * P]
        for p in range(P):
            hz[p] += w[p] * hj
            ht[p] += w[p] * tj
    # L, dL/dt; y = L^T qd, yd = (dL/dt)^T qd, r = L^T qdd; the heads' cotangents of |y|^2 / 2 - V
    root = math.sqrt(scal[0])
    L = work[_L]
    Ld = work[_LD]
    for a in range(n * n):
        L[a] = 0.0
        Ld[a] = 0.0
    for i in range(n):
        zi = hz[i]
        e = math.exp(-abs(zi))
        s = 1.0 / (1.0 + e) if zi >= 0 else e / (1.0 + e)
        L[i * n + i] = root * (max(zi, 0.0) + math.log1p(e) + scal[2])
        Ld[i * n + i] = root * s * ht[i]
        hg[i] = root * s  # times qd_i y_i below
    for r in range(m):
        L[rows[r] * n + cols[r]] = root * hz[n + r]
        Ld[rows[r] * n + cols[r]] = root * ht[n + r]
    y = work[_Y]
    yd = work[_YD]
    rq = work[_R]
    for b in range(n):
        acc = 0.0
        accd = 0.0
        accq = 0.0
        for a in range(b, n):
            acc += L[a * n + b] * qd[a]
            accd += Ld[a * n + b] * qd[a]
            accq += L[a * n + b] * qdd[a]
        y[b] = acc
        yd[b] = accd
        rq[b] = accq
    for i in range(n):
        # (L L^T + J_m) qdd + dM/dt qd, dM/dt qd = dL/dt y + L (dL/dt)^T qd
        acc = arm[i] * qdd[i]
        for j in range(i + 1):
            acc += L[i * n + j] * (rq[j] + yd[j]) + Ld[i * n + j] * y[j]
        out[i] = acc
        hg[i] *= qd[i] * y[i]
    for r in range(m):
        hg[n + r] = root * qd[rows[r]] * y[cols[r]]
    hg[n + m] = -scal[1]
    # reverse: the cotangent through the heads (P x H), then down the trunk (W, out x in, per layer)
    g = work[_G0]
    for j in range(H):
        g[j] = 0.0
    off = index[_HEADS]
    for p in range(P):
        gp = hg[p]
        w = params[off + p * H:off + (p + 1) * H]
        for j in range(H):
            g[j] += w[j] * gp
    off = index[_REV]
    for layer in range(n_layers):
        off += index[_SHAPES + 2 * layer] * index[_SHAPES + 2 * layer + 1]
    gs = _G0
    for layer in range(n_layers - 1, -1, -1):
        n_out = index[_SHAPES + 2 * layer]
        width = index[_SHAPES + 2 * layer + 1]
        n_in = width if layer > 0 else 2 * n  # no gradient w.r.t. the subject
        off -= n_out * width
        g = work[gs]
        gi = work[2 * _G0 + 1 - gs]  # the two gradient rows in turn
        slope = work[_SLOPE + layer]
        for j in range(n_in):
            gi[j] = 0.0
        for i in range(n_out):
            gz = g[i] * slope[i]
            w = params[off + i * width:off + i * width + n_in]
            for j in range(n_in):
                gi[j] += w[j] * gz
        gs = 2 * _G0 + 1 - gs
    gu = work[gs]
    for i in range(n):
        # - d(|L^T qd|^2 / 2 - V)/dq_i through (sin q_i, cos q_i), and the friction, eq (41)
        hump, coulomb, visc = stribeck_terms(t_brk[i], t_c[i], viscous[i], w_brk[i], qd[i])
        out[i] += -(gu[i] * u[n + i] - gu[n + i] * u[i]) + hump + coulomb + visc
    return out


@njit(cache=True, nogil=True, fastmath=False, _nrt=False)  # allocates nothing: no reference counting of its arrays
def hybrid_tick(params, index, K, work, buf, q_d, qd_d, qdd_d, q, v):  # pragma: no cover - compiled
    """The hybrid controller's torque in one call: :func:`lagrangian_forward` on the input row, then
    the PD (``params``, ``index``, ``work`` as :func:`lagrangian_forward`; ``K``: (2, n), Kp and Kd;
    ``buf``: rows ff, fb, tau, then the input row, its subject block already written). Fills ff,
    fb and tau = ff + fb.

    Returns False, computing nothing, when a vector is not a contiguous vector of the joints'
    number (the entry point the tick calls does not check).
    """
    n = index[_N]
    for a in (q_d, qd_d, qdd_d, q, v):
        if a.shape[0] != n or a.strides[0] != 8:  # not a contiguous vector of n: the caller converts it
            return False
    x = buf[3]
    for j in range(n):
        x[index[_OFFSETS] + j] = q_d[j]
        x[index[_OFFSETS + 1] + j] = qd_d[j]
        x[index[_OFFSETS + 2] + j] = qdd_d[j]
    ff = buf[0]
    lagrangian_forward(params, index, x, work, ff)
    kp = K[0]
    kv = K[1]
    fb = buf[1]
    tau = buf[2]
    for j in range(n):
        fb[j] = kp[j] * (q_d[j] - q[j]) + kv[j] * (qd_d[j] - v[j])
        tau[j] = ff[j] + fb[j]
    return True


class FusedLagrangian:
    """Single-sample inference of a :class:`~exo_pin.networks.lagrangian.LagrangianNet` through
    :func:`lagrangian_forward`; ``f(x)`` writes into and returns an internal buffer, ``f(x, out)``
    into ``out``; :meth:`bind` gives the hybrid's whole tick in one compiled call, :func:`hybrid_tick`
    (:class:`exo_pin.networks.base.TickKernel`). The weights are copied (float64): the torch
    module is not kept.

    Parameters
    ----------
    net : LagrangianNet
        The model.

    Attributes
    ----------
    params, index : ndarray
        The weights (float64) and the sizes (int64), as :meth:`pack` lays them out.
    offsets : ndarray of int64
        The first columns of the q, qd, qdd and subject blocks of the input row.
    n_inputs : int
        The input row's width.
    """

    def __init__(self, net) -> None:
        self.params, self.index = self.pack(net)
        n, n_layers = int(self.index[_N]), int(self.index[_LAYERS])
        self.offsets = self.index[_OFFSETS:_OFFSETS + 4].copy()
        self.n_inputs = net.layout.n_inputs
        widths = self.index[_SHAPES:_SHAPES + 2 * n_layers:2]
        width = max(int(widths.max()), n + int(self.index[_M]) + 1, 2 * n + 2, n * n)
        self.work = np.zeros((_SLOPE + n_layers, width))
        self.out = np.empty(n)

    @staticmethod
    def pack(net) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """The model's weights in one float64 buffer and its sizes in one int64 array (few arguments
        to pass: each costs a compiled call's dispatch time).

        ``params``: per trunk layer W^T (in x out, row-major) then b; per layer W (out x in); the heads'
        stacked weights (P = n + m + 1 rows: L's diagonal, L's m strictly lower entries, V) transposed
        (H x P) then their biases; the same weights as they are (P x H); m_scale, v_scale, min_diag;
        the armature; the subject's mean and SD; the friction's T_brk, T_C, f and omega_brk (n each).
        ``index``: n, m, the layers; the input row's block offsets; where each part of ``params``
        starts; each layer's (out, in); the rows, then the columns, of L's strictly lower entries.

        Parameters
        ----------
        net : LagrangianNet
            The model.

        Returns
        -------
        params : ndarray of float64
        index : ndarray of int64
        """
        import torch

        def f64(t):
            return t.detach().double().cpu().numpy()

        with torch.no_grad():
            W = [f64(layer.weight) for layer in net.trunk]
            b = [f64(layer.bias) for layer in net.trunk]
            Wh = np.concatenate([f64(net.head_diag.weight), f64(net.head_low.weight), f64(net.head_v.weight)])
            bh = np.concatenate([f64(net.head_diag.bias), f64(net.head_low.bias), f64(net.head_v.bias)])
            fr = net.friction_parameters()
            parts = [np.concatenate([np.concatenate([w.T.ravel(), bb]) for w, bb in zip(W, b)]),
                     np.concatenate([w.ravel() for w in W]),
                     np.concatenate([Wh.T.ravel(), bh]), Wh.ravel(), f64(net.scales), f64(net.armature),
                     f64(net.subject_mean), f64(net.subject_sd),
                     *(f64(fr[k]) for k in ("breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity"))]
            rows, cols = net.low_rows.cpu().numpy(), net.low_cols.cpu().numpy()
        starts = np.cumsum([0] + [p.size for p in parts[:-1]])  # _FWD ... _W_BRK
        head = [net.n, rows.size, len(W), *net.layout.offsets, *starts]
        index = np.concatenate([head, np.ravel([w.shape for w in W]), rows, cols]).astype(np.int64)
        return np.concatenate(parts).astype(np.float64), index

    def __call__(self, x: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        return lagrangian_forward(self.params, self.index, x, self.work, self.out if out is None else out)

    def bind(self, subject: NDArray, kp: NDArray, kv: NDArray) -> HybridTick:
        """The hybrid's tick for one subject and one set of gains (copied), one compiled call
        (:func:`hybrid_tick`; :meth:`exo_pin.networks.base.TickKernel.bind`).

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
        n = int(self.index[_N])
        K, buf = hybrid_buffers(n, 4, max(self.n_inputs, n), int(self.offsets[3]), subject, kp, kv)
        work = np.zeros_like(self.work)  # a tick's own scratch: two bound ticks may interleave
        z = np.zeros(n)
        fn = entry_point(hybrid_tick, self.params, self.index, K, work, buf, z, z, z, z, z, contiguous=(0, 1, 2, 3, 4))
        return HybridTick(partial(fn, self.params, self.index, K, work, buf), buf[:3, :n])

"""A Lagrangian-structured inverse-dynamics model (Deep Lagrangian Networks; Lutter, Ritter and
Peters, ICLR 2019), for the leg and any subject.

From (q, height, mass) one network gives the Cholesky factor L(q) of the mass matrix (positive
diagonal) and a potential V(q); the torque is the Euler-Lagrange equation of
T = qd^T M qd / 2 with M = L L^T + J_m (the motors' armature, known) and V, plus a learned
per-joint friction curve of eqs 41-43's form:

.. math::

    \\tau = M\\ddot q + \\dot M \\dot q - \\tfrac12 \\partial_q(\\dot q^T M \\dot q) + \\partial_q V
            + \\tau_f(\\dot q)

so torque is linear in qdd and quadratic in qd by construction, and M is symmetric positive
definite for every input. The torque needs no full Jacobian dL/dq: dM/dt qd = dL/dt (L^T qd) +
L (dL/dt^T qd) takes one directional derivative along qd, propagated with the forward pass
(dL/dt = sum_k dL/dq_k qd_k), and d(qd^T M qd / 2)/dq - dV/dq one reverse pass, the gradient of
|L^T qd|^2 / 2 - V (:meth:`LagrangianNet.terms` takes one for each), all in closed form, layer by
layer: no nested autograd, and the model exports to TorchScript and ONNX. A training step takes
about a third of the time the n-direction Jacobian took (batch 2048, float32 or float64).
:meth:`LagrangianNet.cholesky` still gives the whole Jacobian dL/dq (n directions).

Inputs: sin q and cos q (the joint angles enter periodically) and the standardised subject
(height, mass). Trunk: softplus layers; heads: L's diagonal (softplus + ``min_diag``), L's strictly
lower part, V. Scales (``m_scale`` kg m^2, ``v_scale`` N m) set the heads' units so a network at
initialisation is within an order of magnitude of a leg.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from ..errors import ExoPinError
from ..features import Layout
from .base import InverseDynamicsModel

__all__ = ["LagrangianNet", "LagrangianTerms"]


def _softplus(z: torch.Tensor) -> torch.Tensor:
    """log(1 + e^z), stably, from elementary ops (onnxruntime has no float64 Softplus)."""
    return torch.clamp(z, min=0.0) + torch.log1p(torch.exp(-z.abs()))


class LagrangianTerms(dict):
    """The model's terms at a batch: ``tau``, ``M``, ``Mdot_qd`` (dM/dt qd), ``dT_dq``
    (d(qd^T M qd / 2)/dq), ``dV_dq``, ``friction``, ``V``; tensors with the batch first."""


class LagrangianNet(InverseDynamicsModel):
    """tau = M(q) qdd + C(q, qd) qd + dV/dq + friction(qd), M = L L^T + armature (kind ``lagrangian``).

    Parameters
    ----------
    n : int, optional
        Number of joints.
    hidden : tuple of int, optional
        Widths of the softplus trunk.
    armature : float or array_like, shape (n,), optional
        J_m per joint, kg m^2 (added to L L^T; known, not learned).
    m_scale : float, optional
        Scale of L's entries squared, kg m^2 (M's order of magnitude).
    v_scale : float, optional
        Scale of the potential, J (gravity torque's order of magnitude, N m).
    min_diag : float, optional
        Floor of L's diagonal (times sqrt(m_scale)): M >= min_diag^2 m_scale + armature.
    subject_mean, subject_sd : tuple of 2 floats, optional
        Standardisation of (height m, mass kg).

    Raises
    ------
    ExoPinError
        ``n`` below 1 or a width that is not positive.
    """

    kind = "lagrangian"
    separates_terms = True
    fixed_architecture = {"activation": "softplus"}
    positive_tensors = ("y_scale", "subject_sd", "scales")
    non_negative_tensors = ("armature",)
    predict_batch = 1 << 14  # each row holds n x n matrices (L and dL/dt): a quarter of the MLP's batch

    def __init__(self, n: int = 7, hidden: tuple[int, ...] = (64, 64), armature=0.0, m_scale: float = 0.1,
                 v_scale: float = 50.0, min_diag: float = 1e-2, subject_mean=(1.75, 75.0), subject_sd=(0.1, 15.0)):
        super().__init__()
        if n < 1 or not hidden or any(h < 1 for h in hidden):
            raise ExoPinError(f"lagrangian: need n >= 1 and positive widths, got n={n}, hidden={hidden}")
        self.n = n
        self.hidden = tuple(int(h) for h in hidden)
        sizes = (2 * n + 2, *self.hidden)
        self.trunk = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.head_diag = nn.Linear(self.hidden[-1], n)
        self.head_low = nn.Linear(self.hidden[-1], n * (n - 1) // 2)
        self.head_v = nn.Linear(self.hidden[-1], 1)
        # eqs 41-43 per joint, positive through softplus: T_C, T_brk - T_C, f; omega_brk through exp
        self.fr_coulomb = nn.Parameter(torch.full((n,), -2.0))
        self.fr_stribeck = nn.Parameter(torch.full((n,), -3.0))
        self.fr_viscous = nn.Parameter(torch.full((n,), -2.0))
        self.fr_log_vbrk = nn.Parameter(torch.full((n,), math.log(0.01)))
        arm = torch.as_tensor(np.broadcast_to(np.asarray(armature, dtype=float), (n,)).copy())
        self.register_buffer("armature", arm)
        self.register_buffer("subject_mean", torch.as_tensor(np.asarray(subject_mean, dtype=float)))
        self.register_buffer("subject_sd", torch.as_tensor(np.asarray(subject_sd, dtype=float)))
        self.register_buffer("scales", torch.tensor([float(m_scale), float(v_scale), float(min_diag)]))
        rows, cols = torch.tril_indices(n, n, offset=-1)
        self.register_buffer("low_rows", rows)
        self.register_buffer("low_cols", cols)
        low_map = torch.zeros(rows.numel(), n, n, dtype=torch.float64)
        low_map[torch.arange(rows.numel()), rows, cols] = 1.0
        self.register_buffer("low_map", low_map, persistent=False)
        self.register_buffer("eye", torch.eye(n, dtype=torch.float64), persistent=False)
        with torch.no_grad():  # start near a diagonal M of m_scale and no potential
            self.head_low.weight.mul_(0.1)
            self.head_low.bias.zero_()
            self.head_v.weight.mul_(0.1)

        self.layout = Layout(n)
        # training's output scaling: y_n = y * y_scale (1 / each joint's torque SD), no offset
        self.register_buffer("y_scale", torch.ones(n, dtype=torch.float64))

    @classmethod
    def create(cls, n_joints: int, hidden: tuple[int, ...], *, scaler: str = "standard",
               armature: float | np.ndarray = 0.0) -> LagrangianNet:
        """A fresh model for ``n_joints`` joints with the motors' ``armature`` (it has no ``scaler`` choice).

        Parameters
        ----------
        n_joints : int
            Joints of the robot.
        hidden : tuple of int
            Widths of the softplus trunk.
        scaler : str, optional
            Ignored.
        armature : float or array, optional
            J_m per joint, kg m^2.

        Returns
        -------
        LagrangianNet
        """
        return cls(n_joints, hidden, armature=armature)

    @classmethod
    def from_architecture(cls, arch: dict) -> LagrangianNet:
        """The model ``arch`` records (its sizes and the armature)."""
        return cls(int(arch["n_outputs"]), tuple(arch["hidden"]), armature=arch["armature"])

    def architecture(self) -> dict:
        """``kind`` lagrangian, the sizes, the structure in words and the armature."""
        return {"kind": "lagrangian", "n_inputs": self.n_inputs, "hidden": list(self.hidden), "n_outputs": self.n_outputs,
                **self.fixed_architecture, "n_parameters": self.n_parameters(),
                "structure": "tau = M qdd + dM/dt qd - d(qd^T M qd / 2)/dq + dV/dq + friction(qd), M = L L^T + armature; "
                             "L and V from (sin q, cos q, standardised height and mass); eqs 41-43 friction",
                "armature": self.armature.tolist()}

    @property
    def scaler_statistics(self) -> str:
        """``moments``: the subject's standardisation and each joint's torque SD."""
        return "moments"

    def fused(self):
        """The compiled single-sample kernel (:class:`~exo_pin.networks.lagrangian_kernel.FusedLagrangian`)."""
        from .lagrangian_kernel import FusedLagrangian

        return FusedLagrangian(self)

    def fit_scalers(self, stats: dict[str, np.ndarray]) -> None:
        """From column statistics (``x_mean``, ``x_sd``, ``y_sd``; :meth:`Dataset.moments`): the
        subject's standardisation, the loss's output scale, and the heads' units: m_scale the median
        of SD(tau_j) / SD(qdd_j) (an inertia, kg m^2), v_scale the largest torque SD (N m).

        Parameters
        ----------
        stats : dict
            ``x_mean``, ``x_sd``, ``y_sd`` per column (:meth:`~exo_pin.dataset.reader.Dataset.moments`).
        """
        cols = self.layout.slices()
        x_mean, x_sd, y_sd = (np.asarray(stats[k], dtype=np.float64) for k in ("x_mean", "x_sd", "y_sd"))
        sub_sd = x_sd[cols["subject"]]
        self.subject_mean.copy_(torch.as_tensor(x_mean[cols["subject"]]))
        self.subject_sd.copy_(torch.as_tensor(np.where(sub_sd > 0, sub_sd, 1.0)))
        self.y_scale.copy_(torch.as_tensor(np.where(y_sd > 0, 1.0 / np.where(y_sd > 0, y_sd, 1.0), 1.0)))
        qdd_sd = x_sd[cols["qdd"]]
        ratio = y_sd[qdd_sd > 0] / qdd_sd[qdd_sd > 0]
        self.scales[0] = float(np.median(ratio)) if ratio.size else 0.1
        self.scales[1] = float(y_sd.max()) if y_sd.size else 50.0

    def normalize_inputs(self, x: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        """The inputs as they are (the model standardises the subject itself), in ``dtype``.

        Parameters
        ----------
        x : torch.Tensor, shape (n, n_inputs)
            Inputs in physical units.
        dtype : torch.dtype, optional
            Of the result (default the weights').

        Returns
        -------
        torch.Tensor, shape (n, n_inputs)
        """
        return x.to(dtype or self.trunk[0].weight.dtype)

    def normalize_outputs(self, y: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        """Torques over each joint's SD, in ``dtype`` (what training fits).

        Parameters
        ----------
        y : torch.Tensor, shape (n, n_outputs)
            Torques, N m.
        dtype : torch.dtype, optional
            Of the result (default the weights').

        Returns
        -------
        torch.Tensor, shape (n, n_outputs)
        """
        return (y.to(torch.float64) * self.y_scale).to(dtype or self.trunk[0].weight.dtype)

    def forward_normalized(self, xn: torch.Tensor) -> torch.Tensor:
        """The torques over each joint's SD, from physical inputs (:meth:`normalize_inputs`)."""
        return self(xn) * self.y_scale.to(xn.dtype)

    def friction_parameters(self) -> dict[str, torch.Tensor]:
        """The learned eqs 41-43 parameters: ``breakaway_torque``, ``coulomb_torque``, ``viscous``,
        ``breakaway_velocity`` (per joint)."""
        tc = _softplus(self.fr_coulomb)
        return {"breakaway_torque": tc + _softplus(self.fr_stribeck), "coulomb_torque": tc,
                "viscous": _softplus(self.fr_viscous), "breakaway_velocity": torch.exp(self.fr_log_vbrk)}

    def friction(self, qd: torch.Tensor) -> torch.Tensor:
        """Eq (41) with the learned parameters (omega_St = sqrt 2 omega_brk, omega_Coul = omega_brk / 10)."""
        p = self.friction_parameters()
        w_st = math.sqrt(2.0) * p["breakaway_velocity"]
        x = qd / w_st
        return (math.sqrt(2.0 * math.e) * (p["breakaway_torque"] - p["coulomb_torque"]) * torch.exp(-x * x) * x
                + p["coulomb_torque"] * torch.tanh(qd / (p["breakaway_velocity"] / 10.0)) + p["viscous"] * qd)

    def _trunk(self, q: torch.Tensor, subject: torch.Tensor):
        """Last hidden layer h (B, H) and its Jacobian dh/dq (B, H, n), forward mode."""
        s, c = torch.sin(q), torch.cos(q)
        sub = (subject - self.subject_mean.to(q.dtype)) / self.subject_sd.to(q.dtype)
        x = torch.cat([s, c, sub], dim=-1)
        first = self.trunk[0]
        z = first(x)
        # dz/dq_k = W_sin[:, k] cos q_k - W_cos[:, k] sin q_k
        w_sin, w_cos, _ = torch.split(first.weight, [self.n, self.n, first.weight.shape[1] - 2 * self.n], dim=1)
        dz = w_sin.unsqueeze(0) * c.unsqueeze(1) - w_cos.unsqueeze(0) * s.unsqueeze(1)
        h, dh = _softplus(z), torch.sigmoid(z).unsqueeze(-1) * dz
        for layer in self.trunk[1:]:
            z = layer(h)
            dz = torch.einsum("ij,bjk->bik", layer.weight, dh)
            h, dh = _softplus(z), torch.sigmoid(z).unsqueeze(-1) * dz
        return h, dh

    def cholesky(self, q: torch.Tensor, subject: torch.Tensor):
        """(L, dL/dq, V, dV/dq): L (B, n, n) lower triangular with positive diagonal, dL/dq (B, n, n, n)
        with dL[b, i, j, k] = dL_ij / dq_k, V (B,), dV/dq (B, n).

        Parameters
        ----------
        q : torch.Tensor, shape (B, n)
            Joint positions, rad.
        subject : torch.Tensor, shape (B, 2)
            Height, m, and mass, kg.

        Returns
        -------
        L : torch.Tensor, shape (B, n, n)
            sqrt(kg) m.
        dL : torch.Tensor, shape (B, n, n, n)
            Per rad.
        V : torch.Tensor, shape (B,)
            J.
        dV : torch.Tensor, shape (B, n)
            N m.
        """
        m_scale, v_scale, min_diag = self.scales.to(q.dtype)
        root = torch.sqrt(m_scale)
        h, dh = self._trunk(q, subject)
        zd = self.head_diag(h)
        diag = root * (_softplus(zd) + min_diag)
        ddiag = root * torch.sigmoid(zd).unsqueeze(-1) * torch.einsum("ij,bjk->bik", self.head_diag.weight, dh)
        low = root * self.head_low(h)
        dlow = root * torch.einsum("ij,bjk->bik", self.head_low.weight, dh)
        # L and dL/dq from their entries through constant one-hot maps (traceable and ONNX-exportable)
        eye, E = self.eye.to(q.dtype), self.low_map.to(q.dtype)
        L = diag.unsqueeze(-1) * eye + torch.einsum("bm,mij->bij", low, E)
        dL = torch.einsum("bik,ij->bijk", ddiag, eye) + torch.einsum("bmk,mij->bijk", dlow, E)
        V = v_scale * self.head_v(h).squeeze(-1)
        dV = v_scale * torch.einsum("j,bjk->bk", self.head_v.weight[0], dh)
        return L, dL, V, dV

    def _trunk_along(self, q: torch.Tensor, qd: torch.Tensor, subject: torch.Tensor):
        """Last hidden layer h (B, H), its derivative along qd, dh/dt = dh/dq qd (B, H), each layer's
        softplus' slope (for :meth:`_trunk_gradient`), sin q and cos q."""
        n = self.n
        s, c = torch.sin(q), torch.cos(q)
        sub = (subject - self.subject_mean.to(q.dtype)) / self.subject_sd.to(q.dtype)
        first = self.trunk[0]
        z = first(torch.cat([s, c, sub], dim=-1))
        # d(sin q, cos q)/dt = (cos q qd, -sin q qd); the subject does not move
        dz = torch.cat([c * qd, -s * qd], dim=-1) @ first.weight[:, :2 * n].T
        slope = torch.sigmoid(z)
        h, dh, slopes = _softplus(z), slope * dz, [slope]
        for layer in self.trunk[1:]:
            z = layer(h)
            dz = dh @ layer.weight.T
            slope = torch.sigmoid(z)
            h, dh = _softplus(z), slope * dz
            slopes.append(slope)
        return h, dh, slopes, s, c

    def _trunk_gradient(self, g: torch.Tensor, slopes: list, s: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """The reverse pass: from the gradient of a scalar per row w.r.t. the last hidden layer
        (..., B, H) to its gradient w.r.t. q (..., B, n)."""
        n = self.n
        for layer, slope in zip(reversed(self.trunk[1:]), reversed(slopes[1:])):
            g = (g * slope) @ layer.weight
        gx = (g * slopes[0]) @ self.trunk[0].weight[:, :2 * n]
        return gx[..., :n] * c - gx[..., n:] * s

    def _euler_lagrange(self, q: torch.Tensor, qd: torch.Tensor, qdd: torch.Tensor, subject: torch.Tensor,
                        terms: bool):
        """The torque (``terms`` False) or every term (True: d(qd^T M qd / 2)/dq and dV/dq each
        from its reverse pass), from one forward pass with its derivative along qd."""
        m_scale, v_scale, min_diag = self.scales.to(q.dtype)
        root = torch.sqrt(m_scale)
        h, dh, slopes, s, c = self._trunk_along(q, qd, subject)
        zd = self.head_diag(h)
        sd = torch.sigmoid(zd)
        diag = root * (_softplus(zd) + min_diag)
        ddiag = root * sd * (dh @ self.head_diag.weight.T)
        low = root * self.head_low(h)
        dlow = root * (dh @ self.head_low.weight.T)
        # L and dL/dt from their entries through constant one-hot maps (traceable and ONNX-exportable)
        eye, E = self.eye.to(q.dtype), self.low_map.to(q.dtype)
        L = diag.unsqueeze(-1) * eye + torch.einsum("bm,mij->bij", low, E)
        Ld = ddiag.unsqueeze(-1) * eye + torch.einsum("bm,mij->bij", dlow, E)
        y = torch.einsum("bji,bj->bi", L, qd)  # L^T qd
        Mdot_qd = torch.einsum("bij,bj->bi", Ld, y) + torch.einsum("bij,bj->bi", L, torch.einsum("bji,bj->bi", Ld, qd))
        # the gradient of T = |L^T qd|^2 / 2 at the heads: dT/dL_ab = qd_a y_b; of V: v_scale w_v
        g_diag = root * sd * qd * y
        g_low = root * qd[:, self.low_rows] * y[:, self.low_cols]
        g_T = g_diag @ self.head_diag.weight + g_low @ self.head_low.weight
        g_V = v_scale * self.head_v.weight
        fr = self.friction(qd)
        arm = self.armature.to(q.dtype)
        if not terms:  # one reverse pass, for T - V
            Mqdd = torch.einsum("bij,bj->bi", L, torch.einsum("bji,bj->bi", L, qdd)) + arm * qdd
            return Mqdd + Mdot_qd - self._trunk_gradient(g_T - g_V, slopes, s, c) + fr
        dT, dV = self._trunk_gradient(torch.stack([g_T, g_V.expand_as(g_T)]), slopes, s, c).unbind(0)
        M = L @ L.transpose(1, 2) + arm * eye
        V = v_scale * self.head_v(h).squeeze(-1)
        tau = torch.einsum("bij,bj->bi", M, qdd) + Mdot_qd - dT + dV + fr
        return LagrangianTerms(tau=tau, M=M, Mdot_qd=Mdot_qd, dT_dq=dT, dV_dq=dV, friction=fr, V=V)

    def terms(self, q: torch.Tensor, qd: torch.Tensor, qdd: torch.Tensor, subject: torch.Tensor) -> LagrangianTerms:
        """Every term of the model at a batch (see :class:`LagrangianTerms`): dM/dt qd from the
        derivative along qd, d(qd^T M qd / 2)/dq and dV/dq from one reverse pass each.

        Parameters
        ----------
        q, qd, qdd : torch.Tensor, shape (B, n)
            Joint positions (rad), velocities (rad/s) and accelerations (rad/s^2).
        subject : torch.Tensor, shape (B, 2)
            Height, m, and mass, kg.

        Returns
        -------
        LagrangianTerms
        """
        return self._euler_lagrange(q, qd, qdd, subject, terms=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Torques (B, n), N m, from the layout's inputs (q, qd, qdd, height, mass); computed in the
        weights' dtype, returned in the input's: one forward pass with its derivative along qd, and
        one reverse pass for d(qd^T M qd / 2 - V)/dq."""
        cols = self.layout.slices()
        xw = x.to(self.trunk[0].weight.dtype)
        tau = self._euler_lagrange(*(xw[:, cols[k]] for k in ("q", "qd", "qdd", "subject")), terms=False)
        return tau.to(x.dtype)

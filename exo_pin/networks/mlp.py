"""The paper's inverse-dynamics network: the 23-21-14-7-7 tanh MLP (Figs 6-7), and wider ones.

Inputs (23): desired q, qd, qdd of the seven joints (SI) and the subject's height (m) and mass
(kg); outputs (7): joint torques (N m). Three tanh hidden layers of 21, 14 and 7 neurons and a
linear output layer: 973 weights and biases (the paper's "224" is a typo; docs/paper-notes.md). The
input and output scaling is part of the model, as MATLAB's ``feedforwardnet`` does it, so callers
pass and get physical units: ``minmax`` (MATLAB's ``mapminmax`` to [-1, 1], the paper's) or
``standard`` (zero mean, unit SD per column: one scaling that serves data sets whose families
have very different ranges, where one min-max range lets the widest family squeeze the others).

Three inference paths give the same numbers (tested to 1e-6 relative):

* :class:`InverseDynamicsNet` — torch, batched, CPU or CUDA; what is trained.
* :class:`FastMLP` — numpy float64 for one sample per control tick, with every buffer
  preallocated (no allocation per call); :meth:`InverseDynamicsNet.fused`, the compiled kernel
  (:mod:`exo_pin.networks.mlp_kernel`).
* ONNX and TorchScript exports (:func:`exo_pin.networks.checkpoint.export_onnx`,
  :func:`~exo_pin.networks.checkpoint.export_torchscript`).
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from ..errors import ExoPinError
from ..features import LEG, layout_for
from ..paper import PAPER_HIDDEN
from .base import InverseDynamicsModel

__all__ = ["SCALERS", "InverseDynamicsNet", "FastMLP", "folded_layers"]

SCALERS = ("standard", "minmax")
_SCALING_TEXT = {"minmax": "mapminmax [-1, 1] (inside the model)",
                 "standard": "standardise: zero mean, unit SD (inside the model)"}


class InverseDynamicsNet(InverseDynamicsModel):
    """The paper's network with its input/output scaling inside (kind ``mlp``).

    Parameters
    ----------
    hidden : tuple of int, optional
        Hidden layer sizes (the paper's 21, 14, 7).
    n_inputs, n_outputs : int, optional
        The input layout's sizes (:mod:`exo_pin.features`; 23 and 7 for the leg).
    scaler : {"minmax", "standard"}, optional
        :data:`SCALERS`: which ``set_*_scalers`` fits it (default ``minmax``, the paper's).

    Raises
    ------
    ExoPinError
        An unknown scaler, or sizes that are not a layout's ``3 nv + 2 -> nv``.
    """

    kind = "mlp"
    lm_applies = True
    fixed_architecture = {"activation": "tanh", "output": "linear"}
    positive_tensors = ("x_scale", "y_scale")

    def __init__(self, hidden: tuple[int, ...] = PAPER_HIDDEN, n_inputs: int = LEG.n_inputs,
                 n_outputs: int = LEG.n_outputs, scaler: str = "minmax") -> None:
        super().__init__()
        if scaler not in SCALERS:
            raise ExoPinError(f"scaler: expected one of {', '.join(SCALERS)}, got {scaler!r}")
        self.scaler = scaler
        self.layout = layout_for(n_inputs, n_outputs)
        self.hidden = tuple(int(h) for h in hidden)
        sizes = (n_inputs, *self.hidden, n_outputs)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        # mapminmax: x_n = 2 (x - x_min) / (x_max - x_min) - 1, stored as scale and offset.
        self.register_buffer("x_scale", torch.ones(n_inputs, dtype=torch.float64))
        self.register_buffer("x_offset", torch.zeros(n_inputs, dtype=torch.float64))
        self.register_buffer("y_scale", torch.ones(n_outputs, dtype=torch.float64))
        self.register_buffer("y_offset", torch.zeros(n_outputs, dtype=torch.float64))

    @classmethod
    def create(cls, n_joints: int, hidden: tuple[int, ...], *, scaler: str = "standard",
               armature: float | NDArray = 0.0) -> InverseDynamicsNet:
        """A fresh MLP for ``n_joints`` joints (``armature`` is not an MLP's business).

        Parameters
        ----------
        n_joints : int
            Joints of the robot (the layout's ``nv``).
        hidden : tuple of int
            Hidden layer widths.
        scaler : {"standard", "minmax"}, optional
            Input and output scaling.
        armature : float or array, optional
            Ignored.

        Returns
        -------
        InverseDynamicsNet
        """
        from ..features import Layout

        layout = Layout(n_joints)
        return cls(hidden, layout.n_inputs, layout.n_outputs, scaler=scaler)

    @classmethod
    def from_architecture(cls, arch: dict) -> InverseDynamicsNet:
        """The MLP ``arch`` records (checkpoints from before the scaler choice: ``minmax``)."""
        return cls(tuple(arch["hidden"]), int(arch["n_inputs"]), int(arch["n_outputs"]), scaler=arch.get("scaler", "minmax"))

    def architecture(self) -> dict:
        """``kind`` mlp, the sizes, the activation and the scaler."""
        return {"kind": "mlp", "n_inputs": self.n_inputs, "hidden": list(self.hidden), "n_outputs": self.n_outputs,
                **self.fixed_architecture, "n_parameters": self.n_parameters(),
                "scaler": self.scaler, "scaling": _SCALING_TEXT[self.scaler]}

    @property
    def scaler_statistics(self) -> str:
        """``ranges`` for ``minmax``, ``moments`` for ``standard``."""
        return "ranges" if self.scaler == "minmax" else "moments"

    def fused(self):
        """The compiled kernel of :mod:`exo_pin.networks.mlp_kernel`, scalers folded in, with the hybrid's PD."""
        from .mlp_kernel import FusedMLP

        return FusedMLP(*folded_layers(self), offsets=self.layout.offsets)

    def set_scalers(self, x_min: NDArray, x_max: NDArray, y_min: NDArray, y_max: NDArray) -> None:
        """mapminmax to [-1, 1] from data ranges; a constant column maps to 0.

        Parameters
        ----------
        x_min, x_max : array_like, shape (n_inputs,)
            Input ranges, physical units.
        y_min, y_max : array_like, shape (n_outputs,)
            Torque ranges, N m.
        """
        def scale_offset(lo, hi):
            lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
            span = np.where(hi > lo, hi - lo, 2.0)
            scale = 2.0 / span
            return scale, -1.0 - lo * scale + np.where(hi > lo, 0.0, 1.0)

        self._set_affine(scale_offset(x_min, x_max), scale_offset(y_min, y_max))
        self.scaler = "minmax"

    def set_standard_scalers(self, x_mean: NDArray, x_sd: NDArray, y_mean: NDArray, y_sd: NDArray) -> None:
        """Standardisation x_n = (x - mean) / sd per column; a constant column (sd 0) maps to 0.

        Parameters
        ----------
        x_mean, x_sd : array_like, shape (n_inputs,)
            Input means and SDs, physical units.
        y_mean, y_sd : array_like, shape (n_outputs,)
            Torque means and SDs, N m.
        """
        def scale_offset(mean, sd):
            mean, sd = np.asarray(mean, dtype=np.float64), np.asarray(sd, dtype=np.float64)
            scale = np.where(sd > 0, 1.0 / np.where(sd > 0, sd, 1.0), 1.0)
            return scale, -mean * scale

        self._set_affine(scale_offset(x_mean, x_sd), scale_offset(y_mean, y_sd))
        self.scaler = "standard"

    def fit_scalers(self, stats: dict[str, NDArray]) -> None:
        """Set the scalers of this network's kind from column statistics (keys x_min, x_max, y_min,
        y_max for minmax; x_mean, x_sd, y_mean, y_sd for standard)."""
        if self.scaler == "minmax":
            self.set_scalers(stats["x_min"], stats["x_max"], stats["y_min"], stats["y_max"])
        else:
            self.set_standard_scalers(stats["x_mean"], stats["x_sd"], stats["y_mean"], stats["y_sd"])

    def _set_affine(self, x: tuple[NDArray, NDArray], y: tuple[NDArray, NDArray]) -> None:
        for (s, o), name in ((x, "x"), (y, "y")):
            getattr(self, f"{name}_scale").copy_(torch.as_tensor(s))
            getattr(self, f"{name}_offset").copy_(torch.as_tensor(o))

    def normalize_inputs(self, x: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        """Scaled inputs, in ``dtype`` (default: the weights' dtype); computed in float64.

        Parameters
        ----------
        x : torch.Tensor, shape (n, n_inputs)
            Inputs in physical units.
        dtype : torch.dtype, optional
            Of the result.

        Returns
        -------
        torch.Tensor, shape (n, n_inputs)
        """
        dtype = dtype or self.layers[0].weight.dtype
        return (x.to(self.x_scale.dtype) * self.x_scale + self.x_offset).to(dtype)

    def normalize_outputs(self, y: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        """Scaled targets, in ``dtype`` (default: the weights' dtype); computed in float64.

        Parameters
        ----------
        y : torch.Tensor, shape (n, n_outputs)
            Torques, N m.
        dtype : torch.dtype, optional
            Of the result.

        Returns
        -------
        torch.Tensor, shape (n, n_outputs)
        """
        dtype = dtype or self.layers[0].weight.dtype
        return (y.to(self.y_scale.dtype) * self.y_scale + self.y_offset).to(dtype)

    def denormalize_outputs(self, yn: torch.Tensor) -> torch.Tensor:
        return (yn.to(self.y_scale.dtype) - self.y_offset) / self.y_scale

    def forward_normalized(self, xn: torch.Tensor) -> torch.Tensor:
        """The network on scaled inputs, giving scaled outputs (what training fits)."""
        h = xn
        for layer in self.layers[:-1]:
            h = torch.tanh(layer(h))
        return self.layers[-1](h)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Joint torques (N m, float64) for inputs ``(..., 23)`` in physical units."""
        return self.denormalize_outputs(self.forward_normalized(self.normalize_inputs(x)))


def folded_layers(net: InverseDynamicsNet) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """The network's float64 weights and biases with the scalers folded into the first and last layers.

    Parameters
    ----------
    net : InverseDynamicsNet
        The network.

    Returns
    -------
    W : list of ndarray
        Per layer, (out, in), C-contiguous.
    b : list of ndarray
        Per layer, (out,).
    """
    Ws = [layer.weight.detach().double().cpu().numpy() for layer in net.layers]
    bs = [layer.bias.detach().double().cpu().numpy() for layer in net.layers]
    xs, xo = net.x_scale.cpu().double().numpy(), net.x_offset.cpu().double().numpy()
    ys, yo = net.y_scale.cpu().double().numpy(), net.y_offset.cpu().double().numpy()
    # Fold x_n = xs * x + xo into layer 1, and y = (y_n - yo) / ys into the last layer.
    bs[0] = bs[0] + Ws[0] @ xo
    Ws[0] = Ws[0] * xs
    Ws[-1] = Ws[-1] / ys[:, None]
    bs[-1] = (bs[-1] - yo) / ys
    return [np.ascontiguousarray(w) for w in Ws], bs


class FastMLP:
    """Allocation-free float64 inference of one sample, for the control loop.

    ``mlp(x)`` writes into and returns an internal buffer (copy it to keep it); ``mlp(x, out)``
    writes into ``out``. The scalers are folded into the first and last layers.
    ``backend="numba"`` (default) runs one fused compiled call (:mod:`exo_pin.networks.mlp_kernel`);
    ``"numpy"`` one ``np.dot``/add/``tanh`` per layer, into preallocated buffers.

    Parameters
    ----------
    net : InverseDynamicsNet
        The network; its weights are copied.
    backend : {"numba", "numpy"}, optional
        The inference path.

    Raises
    ------
    ExoPinError
        An unknown backend.
    """

    def __init__(self, net: InverseDynamicsNet, backend: str = "numba") -> None:
        if backend not in ("numba", "numpy"):
            raise ExoPinError(f"backend: expected 'numba' or 'numpy', got {backend!r}")
        self.backend = backend
        self.W, self.b = folded_layers(net)
        self.h = [np.empty(w.shape[0]) for w in self.W]
        if backend == "numba":
            from .mlp_kernel import FusedMLP

            self._fused = FusedMLP(self.W, self.b)

    def __call__(self, x: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        if self.backend == "numba":
            return self._fused(x, out)
        h_prev = x
        last = len(self.W) - 1
        for i, (W, b, h) in enumerate(zip(self.W, self.b, self.h)):
            target = out if (i == last and out is not None) else h
            np.dot(W, h_prev, out=target)
            target += b
            if i < last:
                np.tanh(target, out=target)
            h_prev = target
        return h_prev

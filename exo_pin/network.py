"""The neural inverse-dynamics model: the paper's 23-21-14-7-7 tanh network (Figs 6-7).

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
  preallocated (no allocation per call).
* ONNX and TorchScript exports (:func:`export_onnx`, :func:`export_torchscript`).

Checkpoints (:func:`save`, :func:`load`) are a ``model.safetensors`` file (tensors only: no
pickle, safe to load from a stranger) and a ``model.json`` sidecar with the architecture, the
data set it was trained on, the package version, the metrics and the SHA-256 of the tensors;
a corrupt, tampered or mismatched checkpoint is refused with a message saying why.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from . import __version__
from .errors import ExoPinError
from .features import LEG, layout_for
from .paper import PAPER_HIDDEN

__all__ = [
    "PAPER_HIDDEN",
    "SCALERS",
    "InverseDynamicsNet",
    "FastMLP",
    "folded_layers",
    "save",
    "load",
    "load_pretrained",
    "load_network",
    "SHIPPED",
    "MODELS",
    "DEFAULT_NETWORK",
    "PRETRAINED_DIR",
    "CheckpointError",
    "export_onnx",
    "export_torchscript",
]

FORMAT = "exo_pin inverse-dynamics network v1"
SCALERS = ("standard", "minmax")
_SCALING_TEXT = {"minmax": "mapminmax [-1, 1] (inside the model)",
                 "standard": "standardise: zero mean, unit SD (inside the model)"}
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


class CheckpointError(ExoPinError):
    """A checkpoint that cannot be loaded: missing, corrupt, tampered with or mismatched."""


class InverseDynamicsNet(nn.Module):
    """The paper's network with its input/output scaling inside.

    Args:
        hidden: hidden layer sizes (the paper's 21, 14, 7).
        n_inputs, n_outputs: the input layout's sizes (:mod:`exo_pin.features`; 23 and 7 for the leg).
        scaler: ``minmax`` or ``standard`` (:data:`SCALERS`): which ``set_*_scalers`` fits it.
    """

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

    @property
    def n_inputs(self) -> int:
        return self.layers[0].in_features

    @property
    def n_outputs(self) -> int:
        return self.layers[-1].out_features

    def n_parameters(self) -> int:
        """Weights and biases (973 for the paper's architecture)."""
        return sum(p.numel() for p in self.parameters())

    def set_scalers(self, x_min: NDArray, x_max: NDArray, y_min: NDArray, y_max: NDArray) -> None:
        """mapminmax to [-1, 1] from data ranges; a constant column maps to 0."""
        def scale_offset(lo, hi):
            lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
            span = np.where(hi > lo, hi - lo, 2.0)
            scale = 2.0 / span
            return scale, -1.0 - lo * scale + np.where(hi > lo, 0.0, 1.0)

        self._set_affine(scale_offset(x_min, x_max), scale_offset(y_min, y_max))
        self.scaler = "minmax"

    def set_standard_scalers(self, x_mean: NDArray, x_sd: NDArray, y_mean: NDArray, y_sd: NDArray) -> None:
        """Standardisation x_n = (x - mean) / sd per column; a constant column (sd 0) maps to 0."""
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
        """Scaled inputs, in ``dtype`` (default: the weights' dtype); computed in float64."""
        dtype = dtype or self.layers[0].weight.dtype
        return (x.to(self.x_scale.dtype) * self.x_scale + self.x_offset).to(dtype)

    def normalize_outputs(self, y: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        """Scaled targets, in ``dtype`` (default: the weights' dtype); computed in float64."""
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

    @torch.no_grad()
    def predict(self, x: NDArray, device: str | torch.device = "cpu", batch_size: int = 1 << 16) -> NDArray[np.float64]:
        """Batched prediction on numpy inputs ``(n, n_inputs)`` or ``(n_inputs,)``, on ``device`` (cpu, cuda).

        The network itself stays where it is: on another device a copy runs.
        """
        x = np.asarray(x, dtype=np.float64)
        single = x.ndim == 1
        xs = np.atleast_2d(x)
        if xs.shape[-1] != self.n_inputs:
            raise ExoPinError(f"x: expected shape (n, {self.n_inputs}) or ({self.n_inputs},), got {x.shape}")
        device = torch.device(device)
        here = self.x_scale.device
        same = here.type == device.type and (device.index is None or here.index == device.index)
        model = self if same else copy.deepcopy(self).to(device)
        out = np.empty((xs.shape[0], self.n_outputs))
        for s in range(0, xs.shape[0], batch_size):
            out[s:s + batch_size] = model(torch.as_tensor(xs[s:s + batch_size], device=device)).cpu().numpy()
        return out[0] if single else out


def folded_layers(net: InverseDynamicsNet) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """The network's float64 weights and biases with the scalers folded into the first and last layers."""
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
    ``backend="numba"`` (default) runs one fused compiled call (:mod:`exo_pin.fastpath`);
    ``"numpy"`` one ``np.dot``/add/``tanh`` per layer, into preallocated buffers.
    """

    def __init__(self, net: InverseDynamicsNet, backend: str = "numba") -> None:
        if backend not in ("numba", "numpy"):
            raise ExoPinError(f"backend: expected 'numba' or 'numpy', got {backend!r}")
        self.backend = backend
        self.W, self.b = folded_layers(net)
        self.h = [np.empty(w.shape[0]) for w in self.W]
        if backend == "numba":
            from .fastpath import FusedMLP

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


def _tensors(net: InverseDynamicsNet) -> dict[str, torch.Tensor]:
    return {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}


def _architecture(net) -> dict:
    """The sidecar's description of ``net``'s architecture (what :func:`load` rebuilds it from)."""
    from .lagrangian import LagrangianNet

    if isinstance(net, LagrangianNet):
        return {"kind": "lagrangian", "n_inputs": net.n_inputs, "hidden": list(net.hidden), "n_outputs": net.n_outputs,
                "activation": "softplus", "n_parameters": net.n_parameters(),
                "structure": "tau = M qdd + dM/dt qd - d(qd^T M qd / 2)/dq + dV/dq + friction(qd), M = L L^T + armature; "
                             "L and V from (sin q, cos q, standardised height and mass); eqs 41-43 friction",
                "armature": net.armature.tolist()}
    return {"kind": "mlp", "n_inputs": net.n_inputs, "hidden": list(net.hidden), "n_outputs": net.n_outputs,
            "activation": "tanh", "output": "linear", "n_parameters": net.n_parameters(),
            "scaler": net.scaler, "scaling": _SCALING_TEXT[net.scaler]}


def save(net: InverseDynamicsNet, directory: str | Path, metadata: dict[str, Any] | None = None) -> Path:
    """Write ``model.safetensors`` and ``model.json`` into ``directory`` (an MLP or a
    :class:`~exo_pin.lagrangian.LagrangianNet`)."""
    from safetensors.torch import save_file

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    weights = out / "model.safetensors"
    save_file(_tensors(net), str(weights))
    sidecar = {
        "format": FORMAT,
        "architecture": _architecture(net),
        "input_names": list(net.layout.input_names),
        "output_names": list(net.layout.output_names),
        "package_version": __version__,
        "sha256": hashlib.sha256(weights.read_bytes()).hexdigest(),
        **(metadata or {}),
    }
    (out / "model.json").write_text(json.dumps(sidecar, indent=2), encoding="utf-8")
    return out


def load(directory: str | Path, device: str | torch.device = "cpu") -> tuple[InverseDynamicsNet, dict]:
    """Load a checkpoint written by :func:`save`; returns (network, sidecar).

    Raises:
        CheckpointError: missing files, wrong format, architecture mismatch, tensors that do not
            match the sidecar's hash (corrupt or tampered) or the architecture, non-finite weights
            (even with a matching hash: a diverged training run saves its NaNs faithfully).
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    d = Path(directory)
    meta_path, weights = d / "model.json", d / "model.safetensors"
    if not meta_path.is_file() or not weights.is_file():
        raise CheckpointError(f"model: {d} needs model.json and model.safetensors")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"model: {meta_path} is not valid JSON: {exc}") from None
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"model: {meta_path} is not an exo_pin network checkpoint (format {meta.get('format')!r})")
    digest = hashlib.sha256(weights.read_bytes()).hexdigest()
    if digest != meta.get("sha256"):
        raise CheckpointError(f"model: {weights} does not match the hash in model.json (corrupt or modified)")
    arch = meta.get("architecture", {})
    try:
        layout = layout_for(int(arch["n_inputs"]), int(arch["n_outputs"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"model: {meta_path} declares no valid input layout: {exc}") from None
    if meta.get("input_names") != list(layout.input_names) or meta.get("output_names") != list(layout.output_names):
        raise CheckpointError(f"model: its inputs or outputs are not exo_pin's {layout.n_inputs} inputs and "
                              f"{layout.n_outputs} torques (exo_pin.features)")
    try:
        if arch.get("kind", "mlp") == "lagrangian":
            from .lagrangian import LagrangianNet

            net = LagrangianNet(int(arch["n_outputs"]), tuple(arch["hidden"]), armature=arch["armature"])
        else:
            net = InverseDynamicsNet(tuple(arch["hidden"]), int(arch["n_inputs"]), int(arch["n_outputs"]),
                                     scaler=arch.get("scaler", "minmax"))  # checkpoints before the choice: minmax
        tensors = load_file(str(weights))
        net.load_state_dict(tensors, strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError, SafetensorError) as exc:
        raise CheckpointError(f"model: {d} does not match its declared architecture: {str(exc).splitlines()[0]}") from None
    bad = [name for name, t in tensors.items() if t.is_floating_point() and not bool(torch.isfinite(t).all())]
    if bad:
        raise CheckpointError(f"model: {weights} holds non-finite values (NaN or inf) in {', '.join(sorted(bad))}")
    return net.to(device).eval(), meta


MODELS = {"paper": PAPER_HIDDEN, "wide": (128, 128), "lagrangian": (64, 64)}
"""Hidden layer sizes by name (``train --model``, ``--hidden``): the paper's 23-21-14-7-7 MLP, a wider
MLP, and the trunk of the Lagrangian-structured model (:mod:`exo_pin.lagrangian`)."""
SHIPPED = ("paper", "wide", "lagrangian")
"""The shipped networks (``exo_pin/pretrained/NAME``): the paper's 23-21-14-7-7 MLP, a wider MLP and
the Lagrangian-structured model (:mod:`exo_pin.lagrangian`), all trained on the paper grid, the
walking families and random states (README: how to reproduce)."""
DEFAULT_NETWORK = "lagrangian"
"""The network ``--network`` defaults to: the shipped model whose hybrid tracks walking best, measured
(docs/results.md, *The hybrid with each network on walking*: the lowest maximum error on both real
walking classes and the normative motions for both held-out subjects; `wide` is lower on the random,
sprint-like gait motions)."""


def load_pretrained(name: str = DEFAULT_NETWORK, device: str | torch.device = "cpu") -> tuple[InverseDynamicsNet, dict]:
    """A network shipped inside the package: ``paper``, ``wide`` or ``lagrangian`` (:data:`SHIPPED`).

    Raises:
        CheckpointError: an unknown name, or this installation does not ship that network.
    """
    if name not in SHIPPED:
        raise CheckpointError(f"network: expected one of {', '.join(SHIPPED)} or a checkpoint folder, got {name!r}")
    d = PRETRAINED_DIR / name
    if not (d / "model.json").is_file():
        raise CheckpointError(f"network: this installation of exo_pin does not ship the {name!r} network "
                              f"({d} is missing); train one with `exo-pin train` and pass its folder")
    return load(d, device)


def load_network(network: str | Path = DEFAULT_NETWORK, device: str | torch.device = "cpu") -> tuple[InverseDynamicsNet, dict]:
    """A shipped network by name (:data:`SHIPPED`) or a checkpoint folder written by :func:`save`."""
    if isinstance(network, str) and network in SHIPPED:
        return load_pretrained(network, device)
    d = Path(network)
    if not d.is_dir():
        raise CheckpointError(f"network: {network!r} is neither a shipped network ({', '.join(SHIPPED)}) nor a folder")
    return load(d, device)


def _cpu_eval_copy(net: InverseDynamicsNet) -> InverseDynamicsNet:
    """A CPU copy in evaluation mode, so exports never move or switch the caller's network."""
    return copy.deepcopy(net).cpu().eval()


def export_torchscript(net: InverseDynamicsNet, path: str | Path) -> Path:
    """TorchScript export (traced; float64 in, float64 out). ``net`` is left as it is (a CPU copy is traced)."""
    path = Path(path)
    traced = torch.jit.trace(_cpu_eval_copy(net), torch.zeros(1, net.n_inputs, dtype=torch.float64))
    traced.save(str(path))
    return path


def export_onnx(net: InverseDynamicsNet, path: str | Path) -> Path:
    """ONNX export with a dynamic batch dimension (float64 in, float64 out). ``net`` is left as it is."""
    path = Path(path)
    net = _cpu_eval_copy(net)
    torch.onnx.export(net, (torch.zeros(1, net.n_inputs, dtype=torch.float64),), str(path),
                      input_names=["inputs"], output_names=["torques"],
                      dynamic_axes={"inputs": {0: "batch"}, "torques": {0: "batch"}}, dynamo=False)
    return path

"""Learned inverse-dynamics models: one interface, two kinds, their kernels and checkpoints.

Below the controllers and the training wing, above the model side's ground floor; it imports
neither Pinocchio nor xacro (only :mod:`.inspection` does, when it runs).

* :mod:`.base` — :class:`InverseDynamicsModel`, the interface every kind implements, and the
  single-sample :class:`~exo_pin.networks.base.TickKernel` it hands the hybrid controller;
* :mod:`.registry` — the kinds (:data:`KINDS`) and the named architectures (:data:`MODELS`);
* :mod:`.mlp`, :mod:`.mlp_kernel` — the paper's tanh MLP (Figs 6-7) and its compiled kernel;
* :mod:`.lagrangian`, :mod:`.lagrangian_kernel` — the Lagrangian-structured model and its kernel;
* :mod:`.checkpoint` — save, the shipped networks, :func:`resolve` (the one loader), exports;
* :mod:`.inspection` — a structured model's terms beside Pinocchio's (``exo-pin inspect``).

The names below load their module on first use.
"""

from __future__ import annotations

import importlib

_NAMES = {
    "InverseDynamicsModel": "base", "TickKernel": "base",
    "KINDS": "registry", "MODELS": "registry", "ModelSpec": "registry", "build": "registry", "model_class": "registry",
    "from_architecture": "registry",
    "InverseDynamicsNet": "mlp", "FastMLP": "mlp", "SCALERS": "mlp",
    "LagrangianNet": "lagrangian",
    "save": "checkpoint", "resolve": "checkpoint", "SHIPPED": "checkpoint", "DEFAULT_NETWORK": "checkpoint",
    "PRETRAINED_DIR": "checkpoint",
    "export_onnx": "checkpoint", "export_torchscript": "checkpoint",
    "inspect_network": "inspection",
}

__all__ = list(_NAMES)


def __getattr__(name: str):
    if name not in _NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_NAMES[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_NAMES})

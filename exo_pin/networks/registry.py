"""The model kinds and the named architectures: the one place that knows which kinds exist.

A kind is a subclass of :class:`~exo_pin.networks.base.InverseDynamicsModel`; :data:`KINDS`
lists them by their checkpoint name, :data:`MODELS` the architectures ``exo-pin train --model``
names. Adding a kind: its module, and one line in each.
"""

from __future__ import annotations

from typing import NamedTuple

from numpy.typing import NDArray

from ..errors import CheckpointError, ExoPinError
from ..paper import PAPER_HIDDEN
from .base import InverseDynamicsModel
from .lagrangian import LagrangianNet
from .mlp import InverseDynamicsNet

__all__ = ["KINDS", "MODELS", "ModelSpec", "model_class", "build", "from_architecture"]

KINDS: dict[str, type[InverseDynamicsModel]] = {
    "mlp": InverseDynamicsNet,
    "lagrangian": LagrangianNet,
}
"""Model classes by ``architecture.kind`` (a checkpoint without one is an MLP: the first format had none)."""


class ModelSpec(NamedTuple):
    """A named architecture: its kind (a :data:`KINDS` key) and hidden widths.

    Parameters
    ----------
    kind : str
        A :data:`KINDS` key.
    hidden : tuple of int
        Hidden layer widths.
    """

    kind: str
    hidden: tuple[int, ...]


MODELS: dict[str, ModelSpec] = {
    "paper": ModelSpec("mlp", PAPER_HIDDEN),
    "wide": ModelSpec("mlp", (128, 128)),
    "lagrangian": ModelSpec("lagrangian", (64, 64)),
}
"""Architectures by name (``train --model``): the paper's 23-21-14-7-7 MLP, a wider MLP, and the trunk
of the Lagrangian-structured model (:mod:`exo_pin.networks.lagrangian`)."""


def model_class(model: str) -> type[InverseDynamicsModel]:
    """The class of the named architecture ``model``.

    Parameters
    ----------
    model : str
        A :data:`MODELS` key.

    Returns
    -------
    type
        A subclass of :class:`~exo_pin.networks.base.InverseDynamicsModel`.

    Raises
    ------
    ExoPinError
        An unknown name.
    """
    if model not in MODELS:
        raise ExoPinError(f"model: expected one of {', '.join(MODELS)}, got {model!r}")
    return KINDS[MODELS[model].kind]


def build(model: str, n_joints: int, hidden: tuple[int, ...] | None = None, *, scaler: str = "standard",
          armature: float | NDArray = 0.0) -> InverseDynamicsModel:
    """A fresh, untrained model of the named architecture.

    Parameters
    ----------
    model : str
        A :data:`MODELS` key.
    n_joints : int
        Joints of the robot.
    hidden : tuple of int, optional
        Hidden widths instead of the architecture's own.
    scaler : str, optional
        The MLP's scaling, ``standard`` or ``minmax``.
    armature : float or array, optional
        The motors' reflected inertia per joint, kg m^2 (the Lagrangian model's M includes it).

    Returns
    -------
    InverseDynamicsModel
    """
    cls = model_class(model)
    return cls.create(n_joints, tuple(hidden) if hidden else MODELS[model].hidden, scaler=scaler, armature=armature)


def from_architecture(arch: dict) -> InverseDynamicsModel:
    """An untrained model of a checkpoint's architecture record.

    Parameters
    ----------
    arch : dict
        A sidecar's ``architecture``.

    Returns
    -------
    InverseDynamicsModel

    Raises
    ------
    CheckpointError
        An unknown kind.
    """
    kind = arch.get("kind", "mlp")
    if kind not in KINDS:
        raise CheckpointError(f"model: unknown network kind {kind!r}; this exo_pin knows {', '.join(KINDS)}")
    return KINDS[kind].from_architecture(arch)

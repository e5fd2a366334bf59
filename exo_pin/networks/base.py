"""The one interface every learned inverse-dynamics model implements.

A model maps the input layout of :mod:`exo_pin.features` (desired q, qd, qdd and the subject)
to joint torques. Training (:mod:`exo_pin.training`), checkpoints
(:mod:`exo_pin.networks.checkpoint`), the hybrid controller (:class:`~exo_pin.controllers.Hybrid`)
and the benchmark use a model only through :class:`InverseDynamicsModel`; which kinds exist is
the registry's business (:mod:`exo_pin.networks.registry`), so adding a kind is one module and
one registry line.
"""

from __future__ import annotations

import abc
import copy
from typing import ClassVar, Protocol

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from ..errors import ExoPinError
from .tick import HybridTick

__all__ = ["InverseDynamicsModel", "TickKernel"]


class TickKernel(Protocol):
    """A model's allocation-free single-sample path, with the hybrid controller's PD fused to it.

    ``kernel(x, out)`` writes the torques for one input row ``x`` into ``out`` and returns it;
    :meth:`bind` gives the hybrid control tick of one subject and one set of gains (eq 44's
    feedforward from the model, then the PD of Figs 12-13), one compiled call each.
    """

    def __call__(self, x: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        ...

    def bind(self, subject: NDArray, kp: NDArray, kv: NDArray) -> HybridTick:
        """The hybrid tick for ``subject`` with the PD's gains (all three copied).

        Parameters
        ----------
        subject : ndarray, shape (2,)
            ``[height_m, mass_kg]`` (:func:`exo_pin.features.subject_row`).
        kp, kv : ndarray, shape (nv,)
            The PD's gains, N m/rad and N m s/rad.

        Returns
        -------
        HybridTick
            ``tick(q_d, qd_d, qdd_d, q, v)`` and the rows it fills (feedforward, feedback, torque).
        """
        ...


class InverseDynamicsModel(nn.Module, metaclass=abc.ABCMeta):
    """A learned inverse-dynamics model: torch module, batched predictor and single-sample kernel.

    Class attributes a kind sets:

    * ``kind`` — its name in the checkpoint's ``architecture.kind`` and in the registry;
    * ``lm_applies`` — whether Levenberg-Marquardt (:func:`exo_pin.training.optimizers.train_lm`)
      can fit it (a plain layer stack of tanh layers);
    * ``separates_terms`` — whether it gives M, gravity and friction as separate terms
      (``exo-pin inspect``);
    * ``fixed_architecture`` — the entries of :meth:`architecture` the kind cannot vary (its activation):
      a checkpoint whose ``model.json`` says otherwise is refused, not run with this kind's;
    * ``positive_tensors``, ``non_negative_tensors`` — the state-dict entries (scales, SDs) that must be
      above zero (a divisor) or at least zero (an armature) for the model to mean anything, checked on load;
    * ``predict_batch`` — the rows per forward pass :meth:`predict` takes by default.

    Every instance has a ``layout`` (:class:`exo_pin.features.Layout`) and ``hidden`` (its hidden
    widths), and says where it came from (:func:`exo_pin.networks.resolve` sets both):

    * ``network_name`` — the shipped network's name (``paper``, ``wide``, ``lagrangian``) or the
      checkpoint folder as the caller gave it, a str; None for a model built in code;
    * ``metadata`` — the checkpoint's ``model.json`` sidecar (architecture, provenance, metrics);
      None for a model built in code. A shipped network's is shared with every caller: read it, do
      not change it.
    """

    kind: ClassVar[str]
    lm_applies: ClassVar[bool] = False
    separates_terms: ClassVar[bool] = False
    fixed_architecture: ClassVar[dict[str, str]] = {}
    positive_tensors: ClassVar[tuple[str, ...]] = ()
    non_negative_tensors: ClassVar[tuple[str, ...]] = ()
    predict_batch: ClassVar[int] = 1 << 16
    network_name: str | None = None
    metadata: dict | None = None

    @classmethod
    @abc.abstractmethod
    def create(cls, n_joints: int, hidden: tuple[int, ...], *, scaler: str = "standard",
               armature: float | NDArray = 0.0) -> InverseDynamicsModel:
        """A fresh, untrained model.

        Parameters
        ----------
        n_joints : int
            Joints of the robot (the layout's ``nv``).
        hidden : tuple of int
            Hidden layer widths.
        scaler : str, optional
            Input and output scaling, for kinds that have a choice (the MLP: ``standard`` or ``minmax``).
        armature : float or array, optional
            The motors' reflected inertia per joint, kg m^2, for kinds that use it.

        Returns
        -------
        InverseDynamicsModel
        """

    @classmethod
    @abc.abstractmethod
    def from_architecture(cls, arch: dict) -> InverseDynamicsModel:
        """An untrained model of the architecture record ``arch`` (as :meth:`architecture` writes it).

        Parameters
        ----------
        arch : dict
            A checkpoint sidecar's ``architecture``.

        Returns
        -------
        InverseDynamicsModel
        """

    @abc.abstractmethod
    def architecture(self) -> dict:
        """The architecture record a checkpoint stores (``kind``, sizes, and what rebuilds it).

        Returns
        -------
        dict
        """

    @property
    @abc.abstractmethod
    def scaler_statistics(self) -> str:
        """What :meth:`fit_scalers` needs of a data set: ``ranges`` or ``moments``."""

    @abc.abstractmethod
    def fit_scalers(self, stats: dict[str, NDArray]) -> None:
        """Set the scaling from column statistics.

        Parameters
        ----------
        stats : dict
            ``x_min``, ``x_max``, ``y_min``, ``y_max`` (``ranges``) or ``x_mean``, ``x_sd``,
            ``y_mean``, ``y_sd`` (``moments``), per column.
        """

    @abc.abstractmethod
    def normalize_inputs(self, x: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        """The inputs as :meth:`forward_normalized` takes them, in ``dtype`` (default :attr:`weights_dtype`).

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

    @abc.abstractmethod
    def normalize_outputs(self, y: torch.Tensor, dtype: torch.dtype | None = None) -> torch.Tensor:
        """Torques as :meth:`forward_normalized` gives them (what training fits), in ``dtype``.

        Parameters
        ----------
        y : torch.Tensor, shape (n, n_outputs)
            Torques, N m.
        dtype : torch.dtype, optional
            Of the result (default :attr:`weights_dtype`).

        Returns
        -------
        torch.Tensor, shape (n, n_outputs)
        """

    @abc.abstractmethod
    def forward_normalized(self, xn: torch.Tensor) -> torch.Tensor:
        """The model on normalised inputs, giving normalised outputs."""

    @abc.abstractmethod
    def fused(self) -> TickKernel:
        """The compiled single-sample path (a copy of the weights: later training does not reach it).

        Returns
        -------
        TickKernel
        """

    @property
    def n_inputs(self) -> int:
        """Inputs of the layout (23 for the leg)."""
        return self.layout.n_inputs

    @property
    def n_outputs(self) -> int:
        """Torques (7 for the leg)."""
        return self.layout.n_outputs

    @property
    def weights_dtype(self) -> torch.dtype:
        """The dtype the weights are stored and trained in."""
        return next(self.parameters()).dtype

    def n_parameters(self) -> int:
        """Trained parameters (weights, biases and any physical parameters)."""
        return sum(p.numel() for p in self.parameters())

    @torch.no_grad()
    def predict(self, x: NDArray, device: str | torch.device = "cpu", batch_size: int | None = None) -> NDArray[np.float64]:
        """Batched prediction on numpy inputs, float64, without gradients: one method for every kind.

        The two kinds' copies had drifted; this one keeps the MLP's device handling (the model stays where
        it is: on another device a copy runs, where the Lagrangian model's copy needed the model already
        on ``device``) and its inputs (handed to :meth:`forward` in float64, which casts them to the weights'
        dtype as it needs: the MLP scales them in float64 first), and each kind's own default batch
        (:attr:`predict_batch`), so every kind's numbers are what its own copy gave, bit for bit.

        Parameters
        ----------
        x : array, shape (n, n_inputs) or (n_inputs,)
            Inputs in physical units (:mod:`exo_pin.features`).
        device : str or torch.device, optional
            Where to run (``cpu``, ``cuda``); the model itself stays where it is.
        batch_size : int, optional
            Rows per forward pass; default the kind's :attr:`predict_batch`.

        Returns
        -------
        ndarray of float64, shape (n, n_outputs) or (n_outputs,)
            Torques, N m.

        Raises
        ------
        ExoPinError
            ``x`` of the wrong width.

        Examples
        --------
        >>> import numpy as np, torch
        >>> from exo_pin.networks.mlp import InverseDynamicsNet
        >>> _ = torch.manual_seed(0)
        >>> net = InverseDynamicsNet()  # the paper's 23-21-14-7-7 MLP, untrained
        >>> x = np.zeros((5, net.n_inputs))
        >>> net.predict(x).shape, net.predict(x).dtype, net.predict(x[0]).shape
        ((5, 7), dtype('float64'), (7,))
        >>> bool(np.allclose(net.predict(x[0]), net.predict(x)[0]))  # one row, or a batch of them
        True
        >>> net.predict_batch  # rows per forward pass by default: the MLP's (the Lagrangian model's is 16384)
        65536
        """
        x = np.asarray(x, dtype=np.float64)
        single = x.ndim == 1
        xs = np.atleast_2d(x)
        if xs.shape[-1] != self.n_inputs:
            raise ExoPinError(f"x: expected shape (n, {self.n_inputs}) or ({self.n_inputs},), got {x.shape}")
        batch = self.predict_batch if batch_size is None else int(batch_size)
        device = torch.device(device)
        here = next(self.parameters()).device
        same = here.type == device.type and (device.index is None or here.index == device.index)
        model = self if same else copy.deepcopy(self).to(device)
        out = np.empty((xs.shape[0], self.n_outputs))
        for s in range(0, xs.shape[0], batch):
            out[s:s + batch] = model(torch.as_tensor(xs[s:s + batch], device=device)).double().cpu().numpy()
        return out[0] if single else out

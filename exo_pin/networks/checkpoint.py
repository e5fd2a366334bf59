"""Checkpoints: saving and loading any model kind, the shipped networks, one resolver, exports.

A checkpoint (:func:`save`, :func:`load`) is a ``model.safetensors`` file (tensors only: no
pickle, safe to load from a stranger) and a ``model.json`` sidecar with the architecture
(:meth:`~exo_pin.networks.base.InverseDynamicsModel.architecture`), the data set it was trained on,
the package version, the metrics and the SHA-256 of the tensors; a corrupt, tampered or
mismatched checkpoint is refused with a :class:`~exo_pin.errors.CheckpointError` saying why.

A network is named by a *spec*: a shipped network's name (:data:`SHIPPED`) or a checkpoint
folder. :func:`load_network` turns a spec into the network and its sidecar; :func:`resolve`
into the network alone, loading each shipped network once per process and passing a model
object through. Nothing else reads specs.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

import torch

from .._version import __version__
from ..errors import CheckpointError
from ..features import layout_for
from ..writing import replacing, write_text
from .base import InverseDynamicsModel
from .registry import from_architecture

__all__ = ["FORMAT", "save", "load", "load_pretrained", "load_network", "resolve", "SHIPPED", "DEFAULT_NETWORK",
           "PRETRAINED_DIR", "export_onnx", "export_torchscript"]

FORMAT = "exo_pin inverse-dynamics network v1"
PRETRAINED_DIR = Path(__file__).resolve().parent.parent / "pretrained"
"""Where the shipped networks live: ``exo_pin/pretrained/NAME``."""


def _tensors(net: InverseDynamicsModel) -> dict[str, torch.Tensor]:
    return {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}


def save(net: InverseDynamicsModel, directory: str | Path, metadata: dict[str, Any] | None = None) -> Path:
    """Write ``model.safetensors`` and ``model.json`` into ``directory`` (an MLP or a
    :class:`~exo_pin.networks.lagrangian.LagrangianNet`).

    Parameters
    ----------
    net : InverseDynamicsModel
        The network.
    directory : str or Path
        The checkpoint folder (created; files in it replaced).
    metadata : dict, optional
        More sidecar entries (the data set, metrics, provenance).

    Returns
    -------
    Path
        ``directory``.

    Raises
    ------
    WriteError
        The file system refused a write (:mod:`exo_pin.writing`); the folder keeps its previous files.
    """
    from safetensors.torch import save as serialise

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    blob = serialise(_tensors(net))  # the bytes save_file writes, hashed before they reach the disk
    sidecar = {
        "format": FORMAT,
        "architecture": net.architecture(),
        "input_names": list(net.layout.input_names),
        "output_names": list(net.layout.output_names),
        "package_version": __version__,
        "sha256": hashlib.sha256(blob).hexdigest(),
        **(metadata or {}),
    }
    text = json.dumps(sidecar, indent=2)
    # Both files are written in full under temporary names before either is renamed into place: a
    # full disk or a file-size limit leaves the previous checkpoint (or none), never half of one.
    with replacing(out / "model.safetensors") as tmp:
        with open(tmp, "wb") as f:
            f.write(blob)
            f.flush()
            os.fsync(f.fileno())
        write_text(out / "model.json", text)
    return out


def load(directory: str | Path, device: str | torch.device = "cpu") -> tuple[InverseDynamicsModel, dict]:
    """Load a checkpoint written by :func:`save`; returns (network, sidecar).

    Parameters
    ----------
    directory : str or Path
        The checkpoint folder.
    device : str or torch.device, optional
        Where the network goes.

    Returns
    -------
    net : InverseDynamicsModel
        In evaluation mode, on ``device``.
    sidecar : dict
        ``model.json``.

    Raises
    ------
    CheckpointError
        Missing files, wrong format, architecture mismatch, tensors that do not match the
        sidecar's hash (corrupt or tampered) or the architecture, non-finite weights (even with
        a matching hash: a diverged training run saves its NaNs faithfully).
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
        net = from_architecture(arch)
        tensors = load_file(str(weights))
        net.load_state_dict(tensors, strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError, SafetensorError) as exc:
        raise CheckpointError(f"model: {d} does not match its declared architecture: {str(exc).splitlines()[0]}") from None
    bad = [name for name, t in tensors.items() if t.is_floating_point() and not bool(torch.isfinite(t).all())]
    if bad:
        raise CheckpointError(f"model: {weights} holds non-finite values (NaN or inf) in {', '.join(sorted(bad))}")
    return net.to(device).eval(), meta


SHIPPED = ("paper", "wide", "lagrangian")
"""The shipped networks (``exo_pin/pretrained/NAME``): the paper's 23-21-14-7-7 MLP, a wider MLP and
the Lagrangian-structured model (:mod:`exo_pin.networks.lagrangian`), all trained on the paper grid, the
walking families and random states (README: how to reproduce)."""
DEFAULT_NETWORK = "lagrangian"
"""The network ``--network`` defaults to: the shipped model whose hybrid tracks walking best, measured
(docs/results.md, *The hybrid with each network on walking*: the lowest maximum error on both real
walking classes and the normative motions for both held-out subjects; `wide` is lower on the random,
sprint-like gait motions)."""


def load_pretrained(name: str = DEFAULT_NETWORK, device: str | torch.device = "cpu") -> tuple[InverseDynamicsModel, dict]:
    """A network shipped inside the package: ``paper``, ``wide`` or ``lagrangian`` (:data:`SHIPPED`).

    Parameters
    ----------
    name : str, optional
        A name of :data:`SHIPPED`; default :data:`DEFAULT_NETWORK` (``lagrangian``).
    device : str or torch.device, optional
        Where the network goes.

    Returns
    -------
    net : InverseDynamicsModel
        In evaluation mode, a fresh copy.
    sidecar : dict
        ``model.json``.

    Raises
    ------
    CheckpointError
        An unknown name, or this installation does not ship that network (or it cannot be loaded).
    """
    if name not in SHIPPED:
        raise CheckpointError(f"network: expected one of {', '.join(SHIPPED)} or a checkpoint folder, got {name!r}")
    d = PRETRAINED_DIR / name
    if not (d / "model.json").is_file():
        raise CheckpointError(f"network: this installation of exo_pin does not ship the {name!r} network "
                              f"({d} is missing); train one with `exo-pin train` and pass its folder")
    return load(d, device)


def load_network(network: str | Path = DEFAULT_NETWORK, device: str | torch.device = "cpu") -> tuple[InverseDynamicsModel, dict]:
    """A shipped network by name (:data:`SHIPPED`) or a checkpoint folder written by :func:`save`.

    Parameters
    ----------
    network : str or Path, optional
        A name of :data:`SHIPPED` or a folder; default :data:`DEFAULT_NETWORK` (``lagrangian``).
    device : str or torch.device, optional
        Where the network goes.

    Returns
    -------
    net : InverseDynamicsModel
        In evaluation mode, a fresh copy.
    sidecar : dict
        ``model.json``.

    Raises
    ------
    CheckpointError
        Neither a shipped network nor a folder, or a checkpoint that cannot be loaded.
    """
    if isinstance(network, str) and network in SHIPPED:
        return load_pretrained(network, device)
    d = Path(network)
    if not d.is_dir():
        raise CheckpointError(f"network: {network!r} is neither a shipped network ({', '.join(SHIPPED)}) nor a folder")
    return load(d, device)


@lru_cache(maxsize=4)
def _shipped(name: str) -> InverseDynamicsModel:
    return load_pretrained(name)[0]


def resolve(network: str | Path | InverseDynamicsModel | None = None) -> InverseDynamicsModel:
    """The network a spec names: a shipped network (loaded once per process), a checkpoint folder,
    or a model object, returned as it is.

    Parameters
    ----------
    network : str, Path, InverseDynamicsModel or None
        A name of :data:`SHIPPED`, a folder written by :func:`save`, or a model; None:
        :data:`DEFAULT_NETWORK`.

    Returns
    -------
    InverseDynamicsModel
        On the CPU, in evaluation mode (a model object: as given). A shipped network is shared
        by every caller: copy it before training it.

    Raises
    ------
    CheckpointError
        An unknown name, a missing folder or a checkpoint that cannot be loaded.
    """
    if isinstance(network, InverseDynamicsModel):
        return network
    network = DEFAULT_NETWORK if network is None else network
    if isinstance(network, str) and network in SHIPPED:
        return _shipped(network)
    return load_network(network)[0]


def _cpu_eval_copy(net: InverseDynamicsModel) -> InverseDynamicsModel:
    """A CPU copy in evaluation mode, so exports never move or switch the caller's network."""
    return copy.deepcopy(net).cpu().eval()


def export_torchscript(net: InverseDynamicsModel, path: str | Path) -> Path:
    """TorchScript export (traced; float64 in, float64 out). ``net`` is left as it is (a CPU copy is traced).

    Parameters
    ----------
    net : InverseDynamicsModel
        The network.
    path : str or Path
        The file to write.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    traced = torch.jit.trace(_cpu_eval_copy(net), torch.zeros(1, net.n_inputs, dtype=torch.float64))
    traced.save(str(path))
    return path


def export_onnx(net: InverseDynamicsModel, path: str | Path) -> Path:
    """ONNX export with a dynamic batch dimension (float64 in, float64 out). ``net`` is left as it is.

    Parameters
    ----------
    net : InverseDynamicsModel
        The network.
    path : str or Path
        The file to write; inputs ``inputs``, outputs ``torques``.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    net = _cpu_eval_copy(net)
    torch.onnx.export(net, (torch.zeros(1, net.n_inputs, dtype=torch.float64),), str(path),
                      input_names=["inputs"], output_names=["torques"],
                      dynamic_axes={"inputs": {0: "batch"}, "torques": {0: "batch"}}, dynamo=False)
    return path

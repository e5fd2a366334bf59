"""Checkpoints: saving and loading any model kind, the shipped networks, one resolver, exports.

A checkpoint (:func:`save`, read back by :func:`resolve`) is a ``model.safetensors`` file (tensors only: no
pickle, safe to load from a stranger) and a ``model.json`` sidecar with the architecture
(:meth:`~exo_pin.networks.base.InverseDynamicsModel.architecture`), the data set it was trained on,
the package version, the metrics and the SHA-256 of the tensors; a corrupt, tampered or
mismatched checkpoint is refused with a :class:`~exo_pin.errors.CheckpointError` saying why.

A network is named by a *spec*: a shipped network's name (:data:`SHIPPED`) or a checkpoint
folder. :func:`resolve`, the one loader, turns a spec into the network, which carries its name
(``network_name``) and its sidecar (``metadata``); it loads each shipped network once per process
and passes a model object through. Nothing else reads specs.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

import torch

from .._version import __version__
from ..errors import CheckpointError, ExoPinError
from ..features import layout_for
from ..util.reading import read_bytes, read_json, shown
from ..util.writing import replacing, write_text
from .base import InverseDynamicsModel
from .registry import from_architecture

__all__ = ["FORMAT", "save", "resolve", "SHIPPED", "DEFAULT_NETWORK", "PRETRAINED_DIR", "CHECKPOINT_FILES", "export_onnx",
           "export_torchscript"]

FORMAT = "exo_pin inverse-dynamics network v1"
CHECKPOINT_FILES = ("model.json", "model.safetensors")
"""A checkpoint folder's two files: the sidecar and the tensors."""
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
        The file system refused a write (:mod:`exo_pin.util.writing`); the folder keeps its previous files.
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


def _load(directory: str | Path) -> tuple[InverseDynamicsModel, dict]:
    """Read a checkpoint written by :func:`save` (:func:`resolve`'s reader); returns (network, sidecar).

    Everything is checked before a tensor is allocated: ``model.json`` is a JSON object of bounded size
    and nesting (:func:`~exo_pin.util.reading.read_json`), its architecture's fields are what its kind can be
    (sizes, the activation), and every tensor's shape and dtype in the safetensors header is what the
    architecture builds (a sidecar claiming 60000-wide layers over 16-wide tensors allocates nothing).

    Parameters
    ----------
    directory : str or Path
        The checkpoint folder.

    Returns
    -------
    net : InverseDynamicsModel
        In evaluation mode, on the CPU.
    sidecar : dict
        ``model.json``.

    Raises
    ------
    CheckpointError
        Missing files, wrong format, architecture mismatch (a field of ``architecture`` the kind cannot
        have, such as another ``activation``), tensors that do not match the sidecar's hash (corrupt or
        tampered) or the architecture (shape or dtype: integer weights), non-finite weights (even with a
        matching hash: a diverged training run saves its NaNs faithfully), or a scale that is not positive.
    """
    from safetensors import SafetensorError
    from safetensors.torch import load as deserialise

    d = Path(directory)
    meta_path, weights = (d / name for name in CHECKPOINT_FILES)
    if not meta_path.exists() or not weights.exists():
        raise CheckpointError(f"model: {d} needs model.json and model.safetensors", file=d)
    meta = _read(lambda: read_json(meta_path, "model"), d)
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"model: {meta_path} is not an exo_pin network checkpoint (format "
                              f"{shown(meta.get('format'))})", file=d)
    blob = _read(lambda: read_bytes(weights, "model", WEIGHTS_MAX_BYTES), d)
    if hashlib.sha256(blob).hexdigest() != meta.get("sha256"):
        raise CheckpointError(f"model: {weights} does not match the hash in model.json (corrupt or modified)", file=d)
    arch = _architecture(meta, meta_path)
    net = _built(arch, _header(blob, weights), d)
    try:
        tensors = deserialise(blob)
        _same_indices(net, tensors, d)
        net.load_state_dict(tensors, strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError, SafetensorError) as exc:
        raise CheckpointError(f"model: {d} does not match its declared architecture: {str(exc).splitlines()[0]}",
                              file=d) from None
    _check_values(net, tensors, weights)
    return net.to("cpu").eval(), meta


WEIGHTS_MAX_BYTES = 1 << 30
"""The largest ``model.safetensors`` read (the shipped ones are below 100 kB; the wide MLP 80 kB)."""
MAX_JOINTS = 64
"""The most joints (outputs) a checkpoint may declare."""
MAX_LAYERS = 32
"""The most hidden layers a checkpoint may declare."""
_FLOAT_DTYPES = ("F16", "BF16", "F32", "F64")
_ITEM_BYTES = {"BOOL": 1, "U8": 1, "I8": 1, "F8_E5M2": 1, "F8_E4M3": 1, "I16": 2, "U16": 2, "F16": 2, "BF16": 2,
               "I32": 4, "U32": 4, "F32": 4, "I64": 8, "U64": 8, "F64": 8}


def _read(reader, d: Path):
    """``reader()``, its :class:`~exo_pin.errors.ExoPinError` (not a regular file, too large, not JSON) a
    :class:`~exo_pin.errors.CheckpointError` naming the folder."""
    try:
        return reader()
    except CheckpointError:
        raise
    except ExoPinError as exc:
        raise CheckpointError(str(exc), option="model", file=d) from None


def _architecture(meta: dict, meta_path: Path) -> dict:
    """``meta['architecture']``, its sizes checked: whole numbers in range, a layout of exo_pin's."""
    arch = meta.get("architecture")
    where = f"model: {meta_path}: architecture"
    if not isinstance(arch, dict):
        raise CheckpointError(f"{where}: expected an object, got {shown(arch)}", option="model", file=meta_path.parent)

    def whole(value, field: str, least: int, most: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not least <= value <= most:
            raise CheckpointError(f"{where}.{field}: expected a whole number from {least} to {most}, got {shown(value)}",
                                  option="model", file=meta_path.parent)
        return value

    n_out = whole(arch.get("n_outputs"), "n_outputs", 1, MAX_JOINTS)
    n_in = whole(arch.get("n_inputs"), "n_inputs", 1, 3 * MAX_JOINTS + 2)
    hidden = arch.get("hidden")
    if not isinstance(hidden, list) or not 1 <= len(hidden) <= MAX_LAYERS:
        raise CheckpointError(f"{where}.hidden: expected a list of 1 to {MAX_LAYERS} layer widths, got {shown(hidden)}",
                              option="model", file=meta_path.parent)
    for h in hidden:
        whole(h, "hidden", 1, 1 << 20)
    try:
        layout = layout_for(n_in, n_out)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"model: {meta_path} declares no valid input layout: {exc}", file=meta_path.parent) from None
    if meta.get("input_names") != list(layout.input_names) or meta.get("output_names") != list(layout.output_names):
        raise CheckpointError(f"model: its inputs or outputs are not exo_pin's {layout.n_inputs} inputs and "
                              f"{layout.n_outputs} torques (exo_pin.features)", file=meta_path.parent)
    return arch


def _header(blob: bytes, weights: Path) -> dict[str, tuple[str, tuple[int, ...]]]:
    """The safetensors header of ``blob``: each tensor's dtype and shape, read without loading a tensor."""
    bad = CheckpointError(f"model: {weights} is not a safetensors file (its header does not parse)", file=weights.parent)
    if len(blob) < 8:
        raise bad
    n = int.from_bytes(blob[:8], "little")
    if n > min(len(blob) - 8, 100 << 20):
        raise bad
    try:
        header = json.loads(blob[8:8 + n])
    except (ValueError, RecursionError):
        raise bad from None
    if not isinstance(header, dict):
        raise bad
    out, total = {}, 0
    for name, entry in header.items():
        if name == "__metadata__":
            continue
        shape = entry.get("shape") if isinstance(entry, dict) else None
        dtype = entry.get("dtype") if isinstance(entry, dict) else None
        if (not isinstance(shape, list) or not all(isinstance(k, int) and k >= 0 for k in shape)
                or dtype not in _ITEM_BYTES):
            raise bad
        out[name] = (dtype, tuple(shape))
        total += math.prod(shape) * _ITEM_BYTES[dtype]
    if total > len(blob) - 8 - n:  # shapes the data cannot hold: refused before anything is allocated
        raise CheckpointError(f"model: {weights}: its header declares {total} bytes of tensors in a file of "
                              f"{len(blob)}", file=weights.parent)
    return out


def _built(arch: dict, header: dict, d: Path) -> InverseDynamicsModel:
    """The network of ``arch``, built once its kind's fixed fields and every tensor's shape and dtype
    (built first on the meta device: nothing allocated) agree with the file's header."""
    try:
        with torch.device("meta"):
            shell = from_architecture(arch)
    except CheckpointError:
        raise
    except (KeyError, TypeError, ValueError, RuntimeError, OverflowError) as exc:
        raise CheckpointError(f"model: {d} does not match its declared architecture: {str(exc).splitlines()[0]}",
                              file=d) from None
    for field, value in type(shell).fixed_architecture.items():
        if arch.get(field, value) != value:
            raise CheckpointError(f"model: {d}/model.json: architecture.{field} is {shown(arch[field])}; a "
                                  f"{shell.kind} network has {value!r} (this exo_pin cannot run another)",
                                  option="model", file=d)
    want = shell.state_dict()
    for name in sorted(set(want) | set(header)):
        if name not in want or name not in header:
            where = "model.safetensors has no" if name not in header else "model.json's architecture has no"
            raise CheckpointError(f"model: {d} does not match its declared architecture: {where} tensor {name}", file=d)
        dtype, shape = header[name]
        if shape != tuple(want[name].shape):
            raise CheckpointError(f"model: {d} does not match its declared architecture: {name} is "
                                  f"{list(shape)} in model.safetensors, {list(want[name].shape)} by model.json", file=d)
        floating = want[name].is_floating_point()
        if floating != (dtype in _FLOAT_DTYPES):
            raise CheckpointError(f"model: {d}/model.safetensors: {name} holds {shown(dtype)} values; a "
                                  f"{shell.kind} network's {name} is {'floating point' if floating else 'integer'}",
                                  option="model", file=d)
    return from_architecture(arch)


def _same_indices(net: InverseDynamicsModel, tensors: dict[str, torch.Tensor], d: Path) -> None:
    """Integer tensors (index tables) are the architecture's own: a tampered one would index out of bounds."""
    for name, fresh in net.state_dict().items():
        if not fresh.is_floating_point() and not torch.equal(tensors[name].to(fresh.dtype), fresh):
            raise CheckpointError(f"model: {d}/model.safetensors: {name} is not the {net.kind} network's index table",
                                  option="model", file=d)


def _check_values(net: InverseDynamicsModel, tensors: dict[str, torch.Tensor], weights: Path) -> None:
    """Refuse non-finite weights, and scales or SDs that are not positive (armatures below zero)."""
    bad = [name for name, t in tensors.items() if t.is_floating_point() and not bool(torch.isfinite(t).all())]
    if bad:
        raise CheckpointError(f"model: {weights} holds non-finite values (NaN or inf) in {', '.join(sorted(bad))}",
                              option="model", file=weights.parent)
    for names, ok, what in ((net.positive_tensors, lambda t: t > 0, "above 0"),
                            (net.non_negative_tensors, lambda t: t >= 0, "0 or more")):
        for name in names:
            t = tensors[name]
            if not bool(ok(t).all()):
                i = int(torch.nonzero(~ok(t).reshape(-1))[0])
                raise CheckpointError(f"model: {weights}: {name}[{i}] is {float(t.reshape(-1)[i]):g}; a {net.kind} "
                                      f"network's {name} must be {what} (a damaged or hand-edited checkpoint)",
                                      option="model", file=weights.parent)


SHIPPED = ("paper", "wide", "lagrangian")
"""The shipped networks (``exo_pin/pretrained/NAME``): the paper's 23-21-14-7-7 MLP, a wider MLP and
the Lagrangian-structured model (:mod:`exo_pin.networks.lagrangian`), all trained on the paper grid, the
walking families and random states (README: how to reproduce)."""
DEFAULT_NETWORK = "lagrangian"
"""The network ``--network`` defaults to: the shipped model whose hybrid tracks walking best, measured
(docs/results.md, *The hybrid with each network on walking*: the lowest maximum error on both real
walking classes and the normative motions for both held-out subjects; `wide` is lower on the random,
sprint-like gait motions)."""


def _checkpoint_dir(network: str | Path) -> Path:
    """The folder a spec names: a shipped network's (refused where this installation lacks it) or the spec."""
    if isinstance(network, str) and network in SHIPPED:
        d = PRETRAINED_DIR / network
        if not (d / "model.json").is_file():
            raise CheckpointError(f"network: this installation of exo_pin does not ship the {network!r} network "
                                  f"({d} is missing); train one with `exo-pin train` and pass its folder")
        return d
    d = Path(network)
    if not d.is_dir():
        raise CheckpointError(f"network: {network!r} is neither a shipped network ({', '.join(SHIPPED)}) nor a folder")
    return d


def _named(network: str | Path) -> InverseDynamicsModel:
    """The network read from the spec's folder, knowing its name (the spec, a str) and its sidecar."""
    net, meta = _load(_checkpoint_dir(network))
    net.network_name, net.metadata = str(network), meta
    return net


@lru_cache(maxsize=len(SHIPPED) + 1)
def _shipped(name: str) -> InverseDynamicsModel:
    return _named(name)


def resolve(network: str | Path | InverseDynamicsModel | None = None, copy: bool = False) -> InverseDynamicsModel:
    """The network a spec names: a shipped network (loaded once per process), a checkpoint folder,
    or a model object, returned as it is. The one way to load a network.

    A loaded network knows where it came from: ``network_name`` (the shipped name, or the folder
    as given, a str) and ``metadata`` (its ``model.json``: architecture, provenance, metrics).

    Parameters
    ----------
    network : str, Path, InverseDynamicsModel or None
        A name of :data:`SHIPPED`, a folder written by :func:`save`, or a model; None:
        :data:`DEFAULT_NETWORK`.
    copy : bool, optional
        True: a copy of the caller's own, to train, move or convert (a shipped network or a model
        object is otherwise shared; a folder is read afresh either way).

    Returns
    -------
    InverseDynamicsModel
        On the CPU, in evaluation mode (a model object: as given). A shipped network is shared
        by every caller unless ``copy``: never train, move or convert it in place.

    Raises
    ------
    CheckpointError
        An unknown name, a shipped network this installation lacks, a missing folder, or a
        checkpoint that cannot be loaded (missing files, a wrong format, tensors that do not match
        the sidecar's hash or its architecture, non-finite weights).

    Examples
    --------
    >>> from exo_pin.networks import resolve
    >>> net = resolve("paper")  # the paper's 23-21-14-7-7 MLP, shipped
    >>> net.network_name, net.kind, net.hidden, net.n_parameters()
    ('paper', 'mlp', (21, 14, 7), 973)
    >>> net.metadata["architecture"]["n_inputs"], resolve("paper") is net  # loaded once per process
    (23, True)
    >>> resolve("paper", copy=True) is net, resolve(net) is net  # a copy of one's own; a model as given
    (False, True)
    >>> DEFAULT_NETWORK  # what resolve() loads
    'lagrangian'
    """
    if isinstance(network, InverseDynamicsModel):
        return _copied(network) if copy else network
    network = DEFAULT_NETWORK if network is None else network
    if isinstance(network, str) and network in SHIPPED:
        net = _shipped(network)
        return _copied(net) if copy else net
    return _named(network)


def _copied(net: InverseDynamicsModel) -> InverseDynamicsModel:
    """A deep copy, its sidecar too (the shared one stays as loaded)."""
    return copy.deepcopy(net)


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

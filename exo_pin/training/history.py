"""A training run's history and its resumable state file (``train_state_*.pt``).

:class:`History` holds the losses per epoch; :func:`_save_state` writes an optimiser's whole
state after every epoch (atomically, :mod:`exo_pin.util.writing`) and :func:`_load_state` reads it back when
it is of the same run, so an interrupted ``exo-pin train`` resumes; a state of another run is refused, never
overwritten (:mod:`exo_pin.training.checks` names the option that differs, before any work).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from ..errors import ExoPinError, TrainingDiverged
from ..util.writing import write_bytes

STATE_MAX_BYTES = 1 << 30
"""The largest training state read: a state holds the weights, the best weights and the optimiser's moments, far less for ours."""

if TYPE_CHECKING:
    import numpy as np

    from ..networks.base import InverseDynamicsModel

__all__ = ["History", "read_state"]


@dataclass
class History:
    """MSE (on scaled outputs) per epoch, as Fig 11 plots it.

    Parameters
    ----------
    train, val, test : list of float, optional
        Per epoch (the first entry: before training), the losses of the three splits.
    seconds : list of float, optional
        Per epoch, the elapsed time, s.
    stop_reason : str, optional
        Why training stopped.
    """

    train: list[float] = field(default_factory=list)
    val: list[float] = field(default_factory=list)
    test: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    stop_reason: str = ""


def _history_state(hist: History) -> dict:
    return {"h_train": list(hist.train), "h_val": list(hist.val), "h_test": list(hist.test), "h_seconds": list(hist.seconds)}


def _restore_history(hist: History, state: dict) -> None:
    hist.train, hist.val = list(state["h_train"]), list(state["h_val"])
    hist.test, hist.seconds = list(state["h_test"]), list(state["h_seconds"])


def _save_state(path: str | Path | None, state: dict) -> None:
    """Write a training state atomically: a kill or a full disk mid-write leaves the previous one
    (:func:`~exo_pin.util.writing.write_bytes`; a refused write is a :class:`~exo_pin.errors.WriteError`)."""
    if path is None:
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Serialised in memory, then written whole: torch reports a failed file write as a RuntimeError, not the
    # OSError (ENOSPC, EFBIG) that exo_pin.util.writing turns into one line naming the file.
    tmp_bytes = io.BytesIO()
    torch.save(state, tmp_bytes)
    write_bytes(path, tmp_bytes.getvalue())


def read_state(path: str | Path) -> dict:
    """A training state file, read safely (tensors and plain values only, no pickle).

    Parameters
    ----------
    path : str or Path
        A ``train_state_*.pt`` file.

    Returns
    -------
    dict

    Raises
    ------
    ExoPinError
        A file that is not a training state exo_pin can read (``file``: the path).
    """
    from ..util.reading import regular_file

    regular_file(path, "--output", STATE_MAX_BYTES)  # not a FIFO, a device or a file no training writes
    try:
        state = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:  # torch raises its own kinds for a foreign or damaged file
        raise ExoPinError(f"--output: {path} is not a training state exo_pin can read ({type(exc).__name__}); "
                          "remove it to start again, or choose another --output", option="--output", file=path) from None
    if not isinstance(state, dict):
        raise ExoPinError(f"--output: {path} is not a training state; remove it to start again, or choose another --output",
                          option="--output", file=path)
    return state


def _load_state(path: str | Path | None, expect: dict) -> dict | None:
    """The saved state at ``path`` (None if there is none); one of another run (``expect``'s keys differ)
    is refused, never started over: it is someone's work."""
    if path is None or not Path(path).is_file():
        return None
    state = read_state(path)
    for key, value in expect.items():
        if state.get(key) != value:
            raise ExoPinError(f"checkpoint: {path} is the state of another run ({key} {state.get(key)!r}, this run "
                              f"{value!r}); remove it to start again, or give another file", option="checkpoint", file=path)
    return state


def _check_finite(losses: dict[str, float], epoch: int, checkpoint: str | Path | None, hint: str) -> None:
    """Raise :class:`~exo_pin.errors.TrainingDiverged` if a loss of the epoch (by split name) is not finite:
    the state of the last finite epoch stays in ``checkpoint`` (a state is written only after a finite epoch)."""
    bad = [(name, v) for name, v in losses.items() if not math.isfinite(v)]
    if not bad:
        return
    kept = (f"the state of epoch {epoch - 1}, the last finite one, is kept in {checkpoint}" if checkpoint is not None
            else "nothing was saved")
    raise TrainingDiverged(f"training diverged: the {bad[0][0]} loss is {bad[0][1]} after epoch {epoch}; {kept}; {hint}")


def _adam_resume(state: dict, net: InverseDynamicsModel, opt: torch.optim.Optimizer, rng: np.random.Generator,
                 hist: History) -> tuple[int, int, tuple[float, dict]]:
    """Restore a saved Adam run into ``net``, ``opt``, ``rng``, torch's generator and ``hist``;
    returns (steps done, epochs done, (best validation loss, its weights))."""
    net.load_state_dict(state["net"])
    opt.load_state_dict(state["opt"])
    rng.bit_generator.state = state["rng"]
    torch.set_rng_state(state["torch_rng"])
    _restore_history(hist, state)
    return int(state["step"]), int(state["epoch"]), (float(state["best_val"]), state["best"])

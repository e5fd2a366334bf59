"""A training run's history and its resumable state file (``train_state_*.pt``).

:class:`History` holds the losses per epoch; :func:`_save_state` writes an optimiser's whole
state after every epoch (atomically) and :func:`_load_state` reads it back when it matches the run
(other options or data: ignored, with a warning), so an interrupted ``exo-pin train`` resumes.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import torch

__all__ = ["History"]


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
    """Write a training state atomically (a kill mid-write leaves the previous one)."""
    if path is None:
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    torch.save(state, tmp)
    os.replace(tmp, path)


def _load_state(path: str | Path | None, expect: dict) -> dict | None:
    """The saved state at ``path`` if it is of the same run (``expect``'s keys equal), else None."""
    if path is None or not Path(path).is_file():
        return None
    try:
        state = torch.load(path, weights_only=True)
    except Exception as exc:  # a truncated or foreign file: start again rather than fail
        print(f"exo-pin: warning: cannot resume from {path} ({type(exc).__name__}); starting again", file=sys.stderr)
        return None
    if any(state.get(k) != v for k, v in expect.items()):
        print(f"exo-pin: warning: {path} is from another run; starting again", file=sys.stderr)
        return None
    return state

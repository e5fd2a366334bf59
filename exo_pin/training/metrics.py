"""Scoring a trained network: per-joint RMSE and NMSE, and the training curves (Fig 11)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..networks.base import InverseDynamicsModel
from ..util.writing import save_figure
from .history import History

__all__ = ["evaluate", "nmse_normaliser", "plot_curves"]


def nmse_normaliser(ds, seed: int = 0) -> dict:
    """The per-joint torque variance that NMSE divides by: the paper grid's test split.

    One normaliser per joint for every evaluation set, so a joint that barely moves in a set
    (real walking has no ankle inversion) keeps a meaningful figure. From the rows of ``ds``'s
    ``paper`` family in its test split (seed ``seed``); a store without that family, or whose paper
    family's test rows do not vary (none, or one): its whole test split; a store whose test rows do not
    vary (a few rows in all): its training split (``what`` says which; where no split varies, the first
    that has rows).

    Parameters
    ----------
    ds : Dataset
        The training set.
    seed : int, optional
        Of the split.

    Returns
    -------
    dict
        ``what``, ``config_sha256`` (the store's) and ``torque_variance`` (per joint, N^2 m^2).

    Raises
    ------
    ExoPinError
        No rows in the test or the training split.
    """
    fams = ds.families()
    sub, what = (ds.select("paper"), "paper grid, test split") if "paper" in fams else (ds, "whole store, test split")
    tried = [(sub, "test", what)] + ([(ds, "test", "whole store, test split (its paper family's test rows do not vary)")]
                                     if sub is not ds else [])
    tried.append((ds, "train", "whole store, training split (its test rows do not vary: a store of a few rows)"))
    found = None
    for part, split, said in tried:  # a store too small for a split (no rows, or one): the next serves
        try:
            sd = part.moments(split, seed)[3]
        except ExoPinError:
            if split == "train" and found is None:
                raise
            continue
        found = found or (said, sd)
        if (sd > 0).any():
            found = (said, sd)
            break
    what, sd = found
    return {"what": what, "config_sha256": ds.config_sha256, "torque_variance": (sd ** 2).tolist()}


def evaluate(net: InverseDynamicsModel, x: NDArray, y: NDArray, normaliser: NDArray | None = None) -> dict:
    """Per-joint RMSE (N m) and normalised MSE on (x, y).

    NMSE divides each joint's MSE by ``normaliser`` (a torque variance per joint, N^2 m^2: the
    paper grid's test split, :func:`nmse_normaliser`), or by the
    variance of ``y`` itself when none is given (``nmse_by`` says which).

    Parameters
    ----------
    net : InverseDynamicsModel
        The network.
    x : ndarray, shape (n, n_inputs)
        Inputs in physical units.
    y : ndarray, shape (n, n_outputs)
        The true torques, N m.
    normaliser : ndarray, shape (n_outputs,), optional
        Per joint, the torque variance NMSE divides by, N^2 m^2.

    Returns
    -------
    dict
        ``nmse_by``, ``n`` (rows), ``rmse_nm`` and ``nmse`` (each by output name).
    """
    names = net.layout.output_names
    pred = net.predict(x)
    err = pred - np.asarray(y, dtype=np.float64)
    mse = (err ** 2).mean(axis=0)
    var = np.asarray(y, dtype=np.float64).var(axis=0) if normaliser is None else np.asarray(normaliser, dtype=np.float64)
    return {
        "nmse_by": "own variance" if normaliser is None else "reference variance",
        "n": int(x.shape[0]),
        "rmse_nm": dict(zip(names, np.sqrt(mse).round(6).tolist())),
        "nmse": dict(zip(names, np.where(var > 0, mse / np.where(var > 0, var, 1), np.nan).round(6).tolist())),
    }


def plot_curves(hist: History, path, title: str = "Training (Fig 11)") -> None:
    """Train/validation/test MSE per epoch, log scale, as the paper's Figure 11.

    Parameters
    ----------
    hist : History
        The losses.
    path : str or Path
        The PNG to write.
    title : str, optional
        The figure's title.

    Raises
    ------
    WriteError
        The file system refused the write (:func:`~exo_pin.util.writing.save_figure`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for series, label in ((hist.train, "train"), (hist.val, "validation"), (hist.test, "test")):
        if series and not all(math.isnan(v) for v in series):
            ax.semilogy(range(len(series)), series, marker="o", ms=3, label=label)
    if hist.val and not all(math.isnan(v) for v in hist.val):
        best = int(np.nanargmin(hist.val))
        ax.axvline(best, color="0.5", ls=":", label=f"best validation (epoch {best})")
    ax.set_xlabel("epoch")
    ax.set_ylabel("mean squared error (scaled outputs)")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    try:
        save_figure(fig, path, dpi=120)  # to a temporary name, renamed into place: never half a PNG
    finally:
        plt.close(fig)

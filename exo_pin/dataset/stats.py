"""The paper's input-output correlation analysis, from moments accumulated run by run.

Each task stores, per run, the moments Z'Z of its rows z = [1, inputs, torques]; summed over the
runs they give every Pearson r of an input with a torque without a second pass over the data.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..features import LEG, Layout
from ..util.report import markdown_table

__all__ = ["run_moments", "correlation_from_moments", "correlation_table"]


def run_moments(reference: NDArray, subjects: NDArray, torques: NDArray, layout: Layout = LEG) -> NDArray[np.float64]:
    """Per run, the moments Z'Z of the rows z = [1, inputs, torques], as stored (float32 inputs).

    The reference block ``(n, 3 nv)`` is shared by the task's ``K`` runs and the subject columns
    ``(K, 2)`` are constants, so only the torque blocks ``(n, K, nv)`` are per run. Each run's
    products are taken on its own contiguous block, so its moments do not depend on which other
    runs shared its task (a store's bytes do not depend on how its tasks were split).

    Parameters
    ----------
    reference : ndarray, shape (n, 3 nv)
        The task's reference block.
    subjects : ndarray, shape (K, 2)
        ``[height_m, mass_kg]`` per run.
    torques : ndarray, shape (n, K, nv)
        The labels, N m.
    layout : Layout, optional
        The input and output columns.

    Returns
    -------
    ndarray of float64, shape (K, 1 + n_inputs + nv, 1 + n_inputs + nv)
    """
    n, K = reference.shape[0], subjects.shape[0]
    r, s, o = layout.n_reference, subjects.shape[1], layout.n_outputs
    size = 1 + r + s + o
    X = np.empty((n, 1 + r))
    X[:, 0] = 1.0
    X[:, 1:] = reference
    XtX = X.T @ X                                         # (1+r, 1+r)
    out = np.empty((K, size, size))
    iu = np.triu_indices(size, 1)
    a, b = 1 + r, 1 + r + s                               # subject columns a:b, torques b:
    for k in range(K):
        # One run's torques as their own contiguous (n, o) block: the same products, in the same
        # order, whichever runs share the task (a store's bytes do not depend on how it was split).
        Y = np.ascontiguousarray(torques[:, k], dtype=np.float64)
        XtY = X.T @ Y                                     # (1+r, o); row 0: the torques' column sums
        sub = subjects[k].astype(np.float64)
        M = out[k]
        M[:a, :a] = XtX
        M[:a, a:b] = np.outer(XtX[0], sub)
        M[a:b, a:b] = np.outer(sub, sub) * n
        M[:a, b:] = XtY
        M[a:b, b:] = np.outer(sub, XtY[0])
        M[b:, b:] = Y.T @ Y
        M[iu[1], iu[0]] = M[iu]
    return out


def correlation_from_moments(m: NDArray[np.float64], layout: Layout = LEG) -> NDArray[np.float64]:
    """Pearson r of each input (rows) with each torque (columns) from summed moments of [1, x, y].

    A column that does not vary (one subject's height, say) has no correlation: NaN, not a number.

    Parameters
    ----------
    m : ndarray, shape (1 + n_inputs + nv, 1 + n_inputs + nv)
        Summed moments (:func:`run_moments`, summed over the runs).
    layout : Layout, optional
        The input and output columns.

    Returns
    -------
    ndarray, shape (n_inputs, nv)
    """
    n = m[0, 0]
    mean = m[0, 1:] / n
    cov = m[1:, 1:] / n - np.outer(mean, mean)
    var = np.clip(np.diag(cov), 0, None)
    sd = np.sqrt(var)
    # Constant columns: their variance is rounding noise around zero (1e308 r's otherwise).
    scale = np.abs(np.diag(m[1:, 1:]) / n)
    sd = np.where(var > 1e-12 * np.maximum(scale, 1e-300), sd, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = cov / np.outer(sd, sd)
    return r[:layout.n_inputs, layout.n_inputs:]


def correlation_table(corr: ArrayLike, layout: Layout = LEG) -> str:
    """The paper's input-output correlation analysis as a Markdown table (Pearson r).

    Parameters
    ----------
    corr : array_like, shape (n_inputs, nv)
        :func:`correlation_from_moments`'s result.
    layout : Layout, optional
        The input and output columns (the table's row and column names).

    Returns
    -------
    str
    """
    corr = np.asarray(corr, dtype=float)
    rows = [[name, *corr[i]] for i, name in enumerate(layout.input_names)]
    return markdown_table(["input", *layout.output_names], rows, digits=3)

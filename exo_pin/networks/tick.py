"""The hybrid controller's compiled tick as a network's kernel hands it over (:meth:`exo_pin.networks.base.TickKernel.bind`).

A module of its own, with no torch and no numba, so that the kernels' modules and the protocol
can both import it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["HybridTick", "hybrid_buffers"]


class HybridTick(NamedTuple):
    """One subject's hybrid tick, its gains bound (Figs 12-13: the model's feedforward + PD).

    Parameters
    ----------
    tick : callable
        ``tick(q_d, qd_d, qdd_d, q, v) -> bool``: one compiled call that fills ``out``, from float64
        vectors only: it does not check what it is handed (an int64 array is read as float64 bits,
        an array of two dimensions overruns the record of a vector; other objects raise
        ``TypeError``), as :func:`exo_pin.controllers.base.readable` tells. For another length or
        a strided view it computes nothing and returns False (convert them to contiguous float64
        vectors of nv and call again).
    out : ndarray, shape (3, nv)
        Rows: the model's torque (feedforward), the PD's, their sum; N m. Overwritten by each tick.
    """

    tick: Callable[[NDArray, NDArray, NDArray, NDArray, NDArray], bool]
    out: NDArray[np.float64]


def hybrid_buffers(n: int, rows: int, width: int, subject_at: int, subject: NDArray, kp: NDArray,
                   kv: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """What a kernel's ``bind`` hands its compiled tick: the gains, copied, and the tick's buffer.

    Parameters
    ----------
    n : int
        Joints.
    rows, width : int
        The buffer's shape: rows ff, fb, tau, the input row, then the kernel's own.
    subject_at : int
        The first column of the subject block in the input row.
    subject : ndarray, shape (2,)
        ``[height_m, mass_kg]``, written into the input row once.
    kp, kv : float or ndarray, shape (nv,)
        The PD's gains.

    Returns
    -------
    K : ndarray, shape (2, n)
        Kp and Kd.
    buf : ndarray, shape (rows, width)
    """
    K = np.array([np.broadcast_to(kp, (n,)), np.broadcast_to(kv, (n,))], dtype=np.float64)
    buf = np.zeros((rows, width))
    subject = np.asarray(subject, dtype=np.float64)
    buf[3, subject_at:subject_at + subject.size] = subject
    return K, buf

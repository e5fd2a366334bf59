"""The inverse-dynamics networks' input and output layout: the one place that spells it.

Ground floor (imports nothing from the package). The paper's network (Figs 6-7) maps 23 inputs,
the desired motion of the seven joints and the subject, to seven joint torques:

====================  =======  ==========================================
inputs                units    columns
====================  =======  ==========================================
``q1_d .. q7_d``      rad      desired positions
``qd1_d .. qd7_d``    rad/s    desired velocities
``qdd1_d .. qdd7_d``  rad/s^2  desired accelerations
``height_m``          m        subject height
``mass_kg``           kg       subject body mass
====================  =======  ==========================================

outputs ``tau1 .. tau7`` in N m. For a robot of ``nv`` joints the same layout has ``3 nv + 2``
inputs (:class:`Layout`); the leg's is :data:`LEG`. Everything that builds, reads or checks a
network input row (the data set, the networks, the fused tick, the hybrid, bench, training)
goes through this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ExoPinError

__all__ = ["Layout", "LEG", "INPUT_NAMES", "OUTPUT_NAMES", "INPUT_UNITS", "OUTPUT_UNIT", "N_INPUTS", "N_OUTPUTS",
           "SUBJECT_NAMES", "pack", "pack_into", "layout_for", "subject_row"]

SUBJECT_NAMES: tuple[str, ...] = ("height_m", "mass_kg")


@dataclass(frozen=True)
class Layout:
    """Input layout ``[q_d (nv), qd_d (nv), qdd_d (nv), height_m, mass_kg]`` -> ``tau (nv)``.

    Parameters
    ----------
    nv : int, optional
        Joints of the robot (7 for the leg).

    Raises
    ------
    ExoPinError
        ``nv`` is not a positive whole number.
    """

    nv: int = 7

    def __post_init__(self) -> None:
        if int(self.nv) != self.nv or self.nv < 1:
            raise ExoPinError(f"nv: expected a positive whole number of joints, got {self.nv!r}")

    @property
    def n_inputs(self) -> int:
        return 3 * self.nv + len(SUBJECT_NAMES)

    @property
    def n_outputs(self) -> int:
        return self.nv

    @property
    def n_reference(self) -> int:
        """Columns of the reference block (q_d, qd_d, qdd_d)."""
        return 3 * self.nv

    @cached_property
    def input_names(self) -> tuple[str, ...]:
        j = range(1, self.nv + 1)
        return tuple([f"q{i}_d" for i in j] + [f"qd{i}_d" for i in j] + [f"qdd{i}_d" for i in j]) + SUBJECT_NAMES

    @cached_property
    def output_names(self) -> tuple[str, ...]:
        return tuple(f"tau{i}" for i in range(1, self.nv + 1))

    @cached_property
    def input_units(self) -> tuple[str, ...]:
        return ("rad",) * self.nv + ("rad/s",) * self.nv + ("rad/s^2",) * self.nv + ("m", "kg")

    @cached_property
    def offsets(self) -> NDArray[np.int64]:
        """First column of each block, ``[q, qd, qdd, subject]``: what compiled kernels index with."""
        return np.array([0, self.nv, 2 * self.nv, 3 * self.nv], dtype=np.int64)

    def slices(self) -> dict[str, slice]:
        """Column ranges of each block: ``q``, ``qd``, ``qdd``, ``subject``."""
        n = self.nv
        return {"q": slice(0, n), "qd": slice(n, 2 * n), "qdd": slice(2 * n, 3 * n),
                "subject": slice(3 * n, 3 * n + len(SUBJECT_NAMES))}

    def pack(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, height_m: ArrayLike, mass_kg: ArrayLike,
             dtype=np.float64) -> NDArray:
        """Input rows from a reference (``(nv,)`` or ``(n, nv)`` each) and a subject (scalars or ``(n,)``).

        Parameters
        ----------
        q, qd, qdd : array_like, shape (nv,) or (n, nv)
            Desired positions (rad), velocities (rad/s) and accelerations (rad/s^2).
        height_m, mass_kg : float or array_like, shape (n,)
            The subject: height, m, and body mass, kg.
        dtype : numpy dtype, optional
            Of the rows.

        Returns
        -------
        ndarray, shape (n_inputs,) or (n, n_inputs)

        Raises
        ------
        ExoPinError
            A reference block of the wrong shape.
        """
        q, qd, qdd = (np.asarray(a, dtype=np.float64) for a in (q, qd, qdd))
        for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
            if a.shape[-1:] != (self.nv,) or a.ndim > 2:
                raise ExoPinError(f"{name}: expected shape ({self.nv},) or (n, {self.nv}), got {a.shape}")
        lead = np.broadcast_shapes(q.shape[:-1], qd.shape[:-1], qdd.shape[:-1], np.shape(height_m), np.shape(mass_kg))
        out = np.empty(lead + (self.n_inputs,), dtype=dtype)
        s = self.slices()
        out[..., s["q"]], out[..., s["qd"]], out[..., s["qdd"]] = q, qd, qdd
        out[..., 3 * self.nv] = height_m
        out[..., 3 * self.nv + 1] = mass_kg
        return out

    def reference_block(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, dtype=np.float32) -> NDArray:
        """The reference columns ``(n, 3 nv)`` of a trajectory, shared by every subject's rows.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n, nv)
            Desired positions (rad), velocities (rad/s) and accelerations (rad/s^2).
        dtype : numpy dtype, optional
            Of the block.

        Returns
        -------
        ndarray, shape (n, 3 nv)
        """
        return np.hstack([np.atleast_2d(q), np.atleast_2d(qd), np.atleast_2d(qdd)]).astype(dtype)

    def pack_reference(self, reference: NDArray, subjects: NDArray, dtype=np.float32) -> NDArray:
        """Rows for ``K`` subjects along one reference: ``(n, 3 nv)`` and ``(K, 2)`` -> ``(K, n, n_inputs)``.

        Parameters
        ----------
        reference : ndarray, shape (n, 3 nv)
            The reference block (:meth:`reference_block`).
        subjects : ndarray, shape (K, 2)
            ``[height_m, mass_kg]`` per subject.
        dtype : numpy dtype, optional
            Of the rows.

        Returns
        -------
        ndarray, shape (K, n, n_inputs)

        Raises
        ------
        ExoPinError
            A block of the wrong shape.
        """
        reference, subjects = np.asarray(reference), np.asarray(subjects)
        if reference.ndim != 2 or reference.shape[1] != self.n_reference:
            raise ExoPinError(f"reference: expected shape (n, {self.n_reference}), got {reference.shape}")
        if subjects.ndim != 2 or subjects.shape[1] != len(SUBJECT_NAMES):
            raise ExoPinError(f"subjects: expected shape (K, {len(SUBJECT_NAMES)}), got {subjects.shape}")
        out = np.empty((subjects.shape[0], reference.shape[0], self.n_inputs), dtype=dtype)
        out[:, :, :self.n_reference] = reference
        out[:, :, self.n_reference:] = subjects[:, None, :]
        return out


def pack_into(x: NDArray[np.float64], q: NDArray, qd: NDArray, qdd: NDArray, subject: NDArray) -> NDArray[np.float64]:
    """Fill a preallocated input row ``x`` (no allocation; the control loop's path).

    Parameters
    ----------
    x : ndarray, shape (3 nv + 2,)
        The row to fill.
    q, qd, qdd : ndarray, shape (nv,)
        Desired positions (rad), velocities (rad/s) and accelerations (rad/s^2).
    subject : ndarray, shape (2,)
        ``[height_m, mass_kg]`` (:func:`subject_row`).

    Returns
    -------
    ndarray
        ``x``.
    """
    n = q.shape[0]
    x[:n] = q
    x[n:2 * n] = qd
    x[2 * n:3 * n] = qdd
    x[3 * n:] = subject
    return x


def subject_row(subject) -> NDArray[np.float64]:
    """The subject columns ``[height_m, mass_kg]`` of a :class:`~exo_pin.leg.subject.Subject`.

    Parameters
    ----------
    subject : Subject
        Anything with ``height_m`` (m) and ``mass_kg`` (kg).

    Returns
    -------
    ndarray, shape (2,)
    """
    return np.array([getattr(subject, name) for name in SUBJECT_NAMES], dtype=np.float64)


def layout_for(n_inputs: int, n_outputs: int) -> Layout:
    """The layout of a network with these sizes; refuses sizes that are not ``3 nv + 2 -> nv``.

    Parameters
    ----------
    n_inputs, n_outputs : int
        The network's input and output widths.

    Returns
    -------
    Layout

    Raises
    ------
    ExoPinError
        Sizes that are not ``3 nv + 2 -> nv``.
    """
    layout = Layout(int(n_outputs))
    if layout.n_inputs != n_inputs:
        raise ExoPinError(f"network: {n_inputs} inputs for {n_outputs} torques; the layout needs "
                         f"3 x {n_outputs} + {len(SUBJECT_NAMES)} = {layout.n_inputs}")
    return layout


LEG = Layout(7)
"""The leg's layout: 23 inputs, 7 torques."""
INPUT_NAMES: tuple[str, ...] = LEG.input_names
OUTPUT_NAMES: tuple[str, ...] = LEG.output_names
INPUT_UNITS: tuple[str, ...] = LEG.input_units
OUTPUT_UNIT = "N m"
N_INPUTS = LEG.n_inputs
N_OUTPUTS = LEG.n_outputs


def pack(reference, subject, dtype=np.float64) -> NDArray:
    """Network inputs from a reference (anything with ``q``, ``qd``, ``qdd``) and a subject.

    Parameters
    ----------
    reference : Reference or Trajectory
        Anything with ``q``, ``qd``, ``qdd``: one sample ``(nv,)`` or a trajectory ``(n, nv)``.
    subject : Subject or tuple of 2 floats
        Has ``height_m`` and ``mass_kg`` (a :class:`~exo_pin.leg.subject.Subject`) or is a
        ``(height_m, mass_kg)`` pair.
    dtype : numpy dtype, optional
        Of the rows.

    Returns
    -------
    ndarray, shape (3 nv + 2,) or (n, 3 nv + 2)

    Raises
    ------
    ExoPinError
        A reference of the wrong shape.
    """
    h, m = subject_row(subject) if hasattr(subject, "height_m") else subject
    q = np.asarray(reference.q)
    return Layout(q.shape[-1]).pack(q, reference.qd, reference.qdd, h, m, dtype=dtype)

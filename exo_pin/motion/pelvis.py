"""A trial's pelvis motion from its OpenSim IK file: the moving base of the stance leg (beyond the paper).

OpenSim's models place the pelvis in the ground with ``pelvis_tilt``, ``pelvis_list``, ``pelvis_rotation``
(the planar models: tilt only) and ``pelvis_tx``, ``pelvis_ty``, ``pelvis_tz``: the pelvis frame's rotation is
R = Rz(tilt) Rx(list) Ry(rotation) in OpenSim's axes (X forward, Y up, Z right), its origin at (tx, ty, tz).
The stance hip's centre is that origin plus R h, with h the hip joint's offset in the pelvis frame (the
model's ``location_in_parent``; right hip at +Z). Each coordinate is the project's cross-validated quintic
spline (:func:`exo_pin.motion.smoothing.fit_joint`), differentiated exactly: the angular velocity and
acceleration follow from the angles' rates through the rotation sequence, the hip centre's velocity and
acceleration through omega x (R h). Everything is then turned into the leg's world frame (REP-103: x forward,
y left, z up; :data:`exo_pin.motion.grf.OPENSIM_TO_LEG`), where :class:`exo_pin.leg.loads.BaseMotion` takes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import TrajectoryFileError
from ..leg.dynamics import _vec
from ..leg.loads import BaseMotion
from .grf import OPENSIM_TO_LEG
from .labfiles import LabTable, storage_table
from .lowpass import lowpass
from .smoothing import fit_joint

__all__ = ["PelvisMotion", "pelvis_motion", "pelvis_from_storage", "pelvis_from_table", "ANGLES", "TRANSLATIONS"]

ANGLES = ("pelvis_tilt", "pelvis_list", "pelvis_rotation")
"""OpenSim's pelvis rotations, applied in this order about Z, X, Y; a model without one holds it at 0."""
TRANSLATIONS = ("pelvis_tx", "pelvis_ty", "pelvis_tz")

Vector = NDArray[np.float64]
_X, _Y, _Z = np.eye(3)




@dataclass(frozen=True, eq=False)
class PelvisMotion:
    """The stance hip's centre and the pelvis's orientation over a trial, in the leg's world frame.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times, s.
    rotation : ndarray, shape (n, 3, 3)
        The leg's base frame axes in the world.
    position, velocity, acceleration : ndarray, shape (n, 3)
        The hip centre, m, m/s, m/s^2.
    angular_velocity, angular_acceleration : ndarray, shape (n, 3)
        rad/s and rad/s^2, world axes.
    """

    t: Vector
    rotation: NDArray
    position: Vector
    velocity: Vector
    acceleration: Vector
    angular_velocity: Vector
    angular_acceleration: Vector

    def at(self, k: int) -> BaseMotion:
        """Sample ``k`` as the moving base of :meth:`exo_pin.leg.loads.MovingBase.inverse_dynamics`.

        Parameters
        ----------
        k : int
            The sample.

        Returns
        -------
        BaseMotion
        """
        return BaseMotion(self.rotation[k], self.position[k], self.velocity[k], self.angular_velocity[k],
                          self.acceleration[k], self.angular_acceleration[k])


def pelvis_motion(t: ArrayLike, angles: ArrayLike, translations: ArrayLike, hip_offset: ArrayLike,
                  at: ArrayLike | None = None, lowpass_hz: float | None = None) -> PelvisMotion:
    """The pelvis's motion from OpenSim's pelvis coordinates (module docstring), smoothed and differentiated.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times, s, strictly increasing, at least 6.
    angles : array_like, shape (n, 3)
        Tilt, list and rotation, rad.
    translations : array_like, shape (n, 3)
        The pelvis origin in the ground, OpenSim axes, m.
    hip_offset : array_like, shape (3,)
        The stance hip's centre in the pelvis frame, OpenSim axes, m.
    at : array_like, shape (m,), optional
        The times to give the motion at (default ``t``), inside ``t``'s span.
    lowpass_hz : float, optional
        OpenSim's coordinate low-pass and interpolating spline (:mod:`exo_pin.motion.lowpass`) instead of the
        cross-validated spline.

    Returns
    -------
    PelvisMotion
    """
    t = np.asarray(t, dtype=float)
    s = t if at is None else np.asarray(at, dtype=float)
    series = np.column_stack([np.asarray(angles, dtype=float), np.asarray(translations, dtype=float)])
    if lowpass_hz is None:
        fits = [fit_joint(t, series[:, j]).spline for j in range(6)]
        d = [np.column_stack([f(s, k) for f in fits]) for k in range(3)]  # value, rate, second rate: (m, 6) each
    else:
        from scipy.interpolate import make_interp_spline

        spline = make_interp_spline(*lowpass(t, series, lowpass_hz), k=5)
        d = [spline(s, k) for k in range(3)]
    (a, b, c), (da, db, dc), (dda, ddb, ddc) = (x[:, :3].T for x in d)
    from scipy.spatial.transform import Rotation

    Ra = Rotation.from_euler("Z", a[:, None]).as_matrix()  # intrinsic: Rz(tilt), then Rx(list), then Ry(rotation)
    Rab = Rotation.from_euler("ZX", np.column_stack([a, b])).as_matrix()
    R = Rotation.from_euler("ZXY", np.column_stack([a, b, c])).as_matrix()
    ex = Ra @ _X  # the list axis after the tilt
    ey = Rab @ _Y  # the rotation axis after both
    w_a = da[:, None] * _Z
    w_ab = w_a + db[:, None] * ex
    w = w_ab + dc[:, None] * ey
    alpha = (dda[:, None] * _Z + ddb[:, None] * ex + db[:, None] * np.cross(w_a, ex)
             + ddc[:, None] * ey + dc[:, None] * np.cross(w_ab, ey))
    r = R @ _vec(hip_offset, 3, "hip_offset")
    p = d[0][:, 3:] + r
    v = d[1][:, 3:] + np.cross(w, r)
    acc = d[2][:, 3:] + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
    T = OPENSIM_TO_LEG
    return PelvisMotion(s, T @ R @ T.T, p @ T.T, v @ T.T, acc @ T.T, w @ T.T, alpha @ T.T)


def pelvis_from_storage(path: str | Path, hip_offset: ArrayLike, at: ArrayLike | None = None,
                        lowpass_hz: float | None = None) -> PelvisMotion:
    """The pelvis's motion from an OpenSim IK ``.mot``/``.sto`` (its pelvis columns; angles in the file's units).

    Parameters
    ----------
    path : str or Path
        The IK file.
    hip_offset : array_like, shape (3,)
        The stance hip's centre in the pelvis frame, OpenSim axes, m (the model's hip ``location_in_parent``).
    at : array_like, optional
        The times to give the motion at (default the file's).
    lowpass_hz : float, optional
        As :func:`pelvis_motion`.

    Returns
    -------
    PelvisMotion

    Raises
    ------
    TrajectoryFileError
        A file without ``pelvis_tilt`` or without ``pelvis_tx`` and ``pelvis_ty``, or a non-numeric pelvis cell.
    """
    return pelvis_from_table(storage_table(path, option="--trajectory"), hip_offset, at, lowpass_hz)


def pelvis_from_table(table: LabTable, hip_offset: ArrayLike, at: ArrayLike | None = None,
                      lowpass_hz: float | None = None) -> PelvisMotion:
    """:func:`pelvis_from_storage` on a Storage file already read (:func:`exo_pin.motion.labfiles.storage_table`).

    Parameters
    ----------
    table : LabTable
        The IK file's columns.
    hip_offset : array_like, shape (3,)
        The stance hip's centre in the pelvis frame, OpenSim axes, m.
    at : array_like, optional
        The times to give the motion at (default the file's).
    lowpass_hz : float, optional
        As :func:`pelvis_motion`.

    Returns
    -------
    PelvisMotion

    Raises
    ------
    TrajectoryFileError
        As :func:`pelvis_from_storage`.
    """
    where = table.where
    for needed in ("pelvis_tilt", "pelvis_tx", "pelvis_ty"):
        if needed not in table.columns:
            raise TrajectoryFileError(f"{where}: no {needed!r} column: the pelvis's motion needs the pelvis "
                                      f"coordinates of an OpenSim model", file=where, column=needed)
    zero = np.zeros(table.t.size)
    cols = [table.read(c) if c in table.columns else zero for c in (*ANGLES, *TRANSLATIONS)]
    data = np.column_stack(cols)
    bad = np.flatnonzero(~np.isfinite(data).all(axis=1))
    if bad.size:
        raise TrajectoryFileError(f"{where}: {table.row_word} {int(table.rows[bad[0]])}: a pelvis coordinate is not "
                                  "a number", file=where, row=int(table.rows[bad[0]]))
    scale = math.pi / 180.0 if table.in_degrees else 1.0
    return pelvis_motion(table.t, data[:, :3] * scale, data[:, 3:], hip_offset, at, lowpass_hz)

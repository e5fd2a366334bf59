"""A gait trial's joint moments: what the exoskeleton's joints must deliver under the trial's ground reaction
and with its pelvis moving (beyond the paper; OpenSim's Inverse Dynamics tool's question, on the exo's leg).

:func:`trial_moments` reads the trial's IK file (the leg's joints: :func:`exo_pin.motion.spec.reference_from_spec`,
the pelvis: :func:`exo_pin.motion.pelvis.pelvis_from_storage`), its ground reaction
(:func:`exo_pin.motion.grf.read_ground_reaction`) and the model's hip offset (a number, or the lab's ``.osim``:
:func:`exo_pin.motion.osim.hip_offset`), and runs the leg's RNEA on a free-flyer pelvis
(:class:`exo_pin.leg.loads.MovingBase`) with the ground reaction on the foot at every sample of the IK file.

The coordinates are differentiated as OpenSim's Inverse Dynamics tool does by default in its examples: a 6 Hz
low-pass, then the interpolating quintic spline (:mod:`exo_pin.motion.lowpass`); ``lowpass_hz=None`` takes the
project's cross-validated spline instead (:mod:`exo_pin.motion.smoothing`). The ground reaction is not filtered
(OpenSim's tool does not filter it either).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, TrajectoryFileError
from ..leg.loads import BaseMotion
from ..motion.gaitlab import read_gaitlab
from ..motion.grf import OPENSIM_TO_LEG, read_ground_reaction
from ..motion.insole import is_insole_csv, read_insole_csv
from ..motion.labfiles import storage_table
from ..motion.lowpass import OPENSIM_CUTOFF_HZ
from ..motion.osim import hip_offset as osim_hip_offset
from ..motion.pelvis import pelvis_from_table
from ..motion.pelvis_markers import pelvis_from_c3d, pelvis_markers
from .load import StanceLoad

__all__ = ["TrialMoments", "trial_moments", "trial_load", "STANCE_THRESHOLD_N", "GENERIC_HIP_OFFSET_M", "generic_hip_offset"]

STANCE_THRESHOLD_N = 20.0
"""A sample is in stance where the vertical ground reaction exceeds this, N."""

GENERIC_HIP_OFFSET_M = (-0.0707, -0.0661, 0.0835)
"""The right hip's centre in the pelvis frame of OpenSim's generic gait2392 model (1.80 m), OpenSim axes, m."""

Vector = NDArray[np.float64]


def generic_hip_offset(height_m: float) -> Vector:
    """:data:`GENERIC_HIP_OFFSET_M` scaled by the subject's height over the generic model's 1.80 m: the hip centre
    where no scaled model is given (subject01's scaled gait10dof18musc puts it within 2.5 mm of this at 1.80 m).

    Parameters
    ----------
    height_m : float

    Returns
    -------
    ndarray, shape (3,)
    """
    return np.asarray(GENERIC_HIP_OFFSET_M) * (height_m / 1.80)


@dataclass(frozen=True, eq=False)
class TrialMoments:
    """A trial's joint torques on the exo's leg, with what they came from.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times, s (the IK file's samples).
    q, qd, qdd : ndarray, shape (n, 7)
        The leg's motion, rad, rad/s, rad/s^2.
    tau : ndarray, shape (n, 7)
        The joint torques, N m, the leg's joint order and signs.
    stance : ndarray of bool, shape (n,)
        The foot loaded (vertical ground reaction above :data:`STANCE_THRESHOLD_N`).
    force : ndarray, shape (n, 3)
        The ground reaction on the foot, N, the leg's world axes (x forward, y left, z up).
    about : dict, optional
        What they came from: the files, the side, the filter, the pelvis (for ``moments.json``).
    """

    t: Vector
    q: Vector
    qd: Vector
    qdd: Vector
    tau: Vector
    stance: NDArray[np.bool_]
    force: Vector
    about: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Per phase (``trial``, ``stance``, ``swing``; a phase without samples is left out): its duration, and
        per joint the peak |torque| and RMS torque, N m, and peak |power| (torque times joint speed), W.

        Returns
        -------
        dict
        """
        dt = float(np.median(np.diff(self.t))) if self.t.size > 1 else 0.0
        out = {"samples": int(self.t.size), "stance_samples": int(self.stance.sum()), "phases": {}}
        for name, keep in (("trial", np.ones_like(self.stance)), ("stance", self.stance), ("swing", ~self.stance)):
            if not keep.any():
                continue
            tau, qd = self.tau[keep], self.qd[keep]
            out["phases"][name] = {"duration_s": float(keep.sum() * dt),
                                   "peak_abs_torque_nm": np.abs(tau).max(axis=0).tolist(),
                                   "rms_torque_nm": np.sqrt(np.mean(tau ** 2, axis=0)).tolist(),
                                   "peak_abs_power_w": np.abs(tau * qd).max(axis=0).tolist()}
        return out


def trial_moments(robot, ik: str | Path, grf: str | Path, hip: ArrayLike | str | Path | None = None, side: str = "right",
                  pelvis_moving: bool = True, lowpass_hz: float | None = OPENSIM_CUTOFF_HZ) -> TrialMoments:
    """The joint torques the exo's leg needs along a gait trial (module docstring).

    Parameters
    ----------
    robot : Robot
        The subject's leg (:func:`exo_pin.load_subject`; its friction, if any, is added).
    ik : str or Path
        The trial's OpenSim IK ``.mot``/``.sto`` (the leg's and the pelvis's coordinates), or a C3D with Plug-in
        Gait angles and pelvis markers (:func:`exo_pin.motion.pelvis_markers.pelvis_from_c3d`).
    grf : str or Path
        Its ground reaction: an ExternalLoads ``.xml``, a ground-reaction ``.mot``/``.sto``, a C3D's force
        platforms (:mod:`exo_pin.motion.platforms`), or an insole CSV in the sole frame (:mod:`exo_pin.motion.insole`,
        applied on the ``heel`` frame in its own axes).
    hip : array_like, shape (3,), or str or Path, optional
        The stance hip's centre in the pelvis frame (m, OpenSim axes), or the scaled model's ``.osim`` to read it
        from; default :func:`generic_hip_offset` (a C3D: its markers' Harrington hip, and ``hip`` must be None).
    side : {"right", "left"}, optional
        The leg of the trial the exo's (right) leg takes.
    pelvis_moving : bool, optional
        True (default): the pelvis's accelerations reach the joints; False: it is held still at its pose at each
        sample (to show what its motion does).
    lowpass_hz : float or None, optional
        The coordinates' low-pass cut-off (default 6 Hz, OpenSim's examples'); None: the cross-validated spline.

    Returns
    -------
    TrialMoments

    Raises
    ------
    TrajectoryFileError
        A ground reaction whose times do not cover the motion, or that never loads the foot, and what the readers
        refuse (a missing pelvis column or marker, an unknown model, a platform without calibration, a bad file).
    ExoPinError
        A ``hip`` given with a C3D trial.
    """
    traj, load, about = trial_load(robot, ik, grf, hip, side, lowpass_hz)
    t = traj.t
    at = load.sampled(robot, t)
    F = at.wrench[0]
    if not (F[:, 2] > STANCE_THRESHOLD_N).any():
        raise TrajectoryFileError(f"--grf: {about['grf']} never loads the {side} foot (its vertical force never "
                                  f"exceeds {STANCE_THRESHOLD_N:g} N over the motion)", option="--grf", file=str(grf))
    tau = np.empty_like(traj.q)
    for k in range(t.size):
        now = at.base_motion(k)
        if not pelvis_moving:
            now = BaseMotion(now.rotation, now.position)
        tau[k] = at.base.inverse_dynamics(now, traj.q[k], traj.qd[k], traj.qdd[k], at.wrenches(k), friction=robot.friction)
    about["pelvis"] = "moving" if pelvis_moving else "still"
    return TrialMoments(t, traj.q, traj.qd, traj.qdd, tau, F[:, 2] > STANCE_THRESHOLD_N, F, about)


def trial_load(robot, ik: str | Path, grf: str | Path, hip: ArrayLike | str | Path | None = None, side: str = "right",
               lowpass_hz: float | None = OPENSIM_CUTOFF_HZ) -> tuple:
    """A trial's motion and its load on the leg (the pelvis's motion, the ground reaction): what
    :func:`trial_moments` computes the moments of, and what a plant under stance carries
    (:class:`exo_pin.stance.load.StanceLoad`).

    Parameters
    ----------
    robot : Robot
        The subject's leg.
    ik, grf, hip, side, lowpass_hz
        As :func:`trial_moments`.

    Returns
    -------
    traj : RecordedTrajectory
        The leg's motion at the IK file's samples.
    load : StanceLoad
        The pelvis (evaluable at any times in the trial) and the ground reaction at its own samples.
    about : dict
        What they came from.

    Raises
    ------
    TrajectoryFileError, ExoPinError
        As :func:`trial_moments` (but a foot never loaded, which is :func:`trial_moments`' to refuse).
    """
    c3d = Path(ik).suffix.lower() == ".c3d"
    if c3d and hip is not None:
        raise ExoPinError("--hip/--model: a C3D trial's hip centre comes from its pelvis markers (Harrington et al. "
                          "2007); give neither", option="--hip")
    traj = read_gaitlab(ik, side=side, limits_margin_rad=None, progress=False, option="--trajectory",
                        lowpass_hz=lowpass_hz)
    t = traj.t
    sole = is_insole_csv(grf)
    reaction = read_insole_csv(grf, option="--grf") if sole else read_ground_reaction(grf, side=side)
    span = (reaction.t[0], reaction.t[-1])
    if span[0] > t[0] + 1e-6 or span[1] < t[-1] - 1e-6:
        raise TrajectoryFileError(f"--grf: {reaction.source} covers {span[0]:g}-{span[1]:g} s; the motion "
                                  f"runs {t[0]:g}-{t[-1]:g} s", option="--grf", file=str(grf))
    if sole:
        load = (reaction.force, reaction.point, reaction.moment)
    else:
        T = OPENSIM_TO_LEG
        load = tuple(x @ T.T for x in (reaction.force, reaction.point, reaction.torque))
    if c3d:
        offset = pelvis_markers(ik, side).hip_offset
        pelvis_at = partial(_c3d_pelvis, ik, side, lowpass_hz)
    else:
        if hip is None:
            offset = generic_hip_offset(robot.subject.height_m)
        else:
            offset = osim_hip_offset(hip, side) if isinstance(hip, (str, Path)) else np.asarray(hip, dtype=float)
        pelvis_at = partial(_table_pelvis, storage_table(ik, option="--trajectory"), offset, lowpass_hz)
    stance = StanceLoad(pelvis_at, reaction.t, *load, frame="heel" if sole else "foot", world=not sole)
    about = {"trajectory": str(ik), "grf": reaction.source, "side": side,
             "load_on": "heel (an insole: the sole frame)" if sole else f"foot (OpenSim's {reaction.body})",
             "hip_offset_m": np.asarray(offset).tolist(), "lowpass_hz": lowpass_hz,
             "reading": traj.source.describe() if traj.source is not None else ""}
    return traj, stance, about


def _table_pelvis(table, offset, lowpass_hz, times):
    return pelvis_from_table(table, offset, at=times, lowpass_hz=lowpass_hz)


def _c3d_pelvis(path, side, lowpass_hz, times):
    return pelvis_from_c3d(path, side, at=times, lowpass_hz=lowpass_hz)

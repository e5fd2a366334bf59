"""A gait trial's joint moments: what the exoskeleton's joints must deliver under the trial's ground reaction
and with its pelvis moving (beyond the paper; OpenSim's Inverse Dynamics tool's question, on the exo's leg).

:func:`trial_moments` reads the trial's IK file (the leg's joints: :func:`exo_pin.motion.spec.reference_from_spec`,
the pelvis: :func:`exo_pin.motion.pelvis.pelvis_from_storage`), its ground reaction
(:func:`exo_pin.motion.grf.read_ground_reaction`) and the model's hip offset (a number, or the lab's ``.osim``:
:func:`exo_pin.motion.osim.hip_offset`), and runs the leg's RNEA on a free-flyer pelvis
(:class:`exo_pin.leg.loads.MovingBase`) with the ground reaction on the foot at every sample of the IK file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import TrajectoryFileError
from ..leg.loads import BaseMotion, MovingBase, Wrench
from ..motion.grf import OPENSIM_TO_LEG, read_ground_reaction
from ..motion.labfiles import storage_table
from ..motion.osim import hip_offset as osim_hip_offset
from ..motion.pelvis import pelvis_from_table
from ..motion.spec import reference_from_spec

__all__ = ["TrialMoments", "trial_moments", "STANCE_THRESHOLD_N"]

STANCE_THRESHOLD_N = 20.0
"""A sample is in stance where the vertical ground reaction exceeds this, N."""

Vector = NDArray[np.float64]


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
    """

    t: Vector
    q: Vector
    qd: Vector
    qdd: Vector
    tau: Vector
    stance: NDArray[np.bool_]
    force: Vector

    def summary(self) -> dict:
        """Per joint: peak |torque| and RMS over the trial and over stance, N m, and peak |power|, W.

        Returns
        -------
        dict
        """
        power = np.abs(self.tau * self.qd)
        out = {"samples": int(self.t.size), "stance_samples": int(self.stance.sum()),
               "peak_abs_torque_nm": np.abs(self.tau).max(axis=0).tolist(),
               "rms_torque_nm": np.sqrt(np.mean(self.tau ** 2, axis=0)).tolist(),
               "peak_abs_power_w": power.max(axis=0).tolist()}
        if self.stance.any():
            out["stance_peak_abs_torque_nm"] = np.abs(self.tau[self.stance]).max(axis=0).tolist()
        return out


def _at(t: Vector, ts: Vector, x: Vector) -> Vector:
    return np.column_stack([np.interp(t, ts, x[:, j]) for j in range(x.shape[1])])


def trial_moments(robot, ik: str | Path, grf: str | Path, hip: ArrayLike | str | Path, side: str = "right",
                  pelvis_moving: bool = True) -> TrialMoments:
    """The joint torques the exo's leg needs along a gait trial (module docstring).

    Parameters
    ----------
    robot : Robot
        The subject's leg (:func:`exo_pin.load_subject`; its friction, if any, is added).
    ik : str or Path
        The trial's OpenSim IK ``.mot``/``.sto`` (the leg's and the pelvis's coordinates).
    grf : str or Path
        Its ground reaction: an ExternalLoads ``.xml`` or a ground-reaction ``.mot``/``.sto``.
    hip : array_like, shape (3,), or str or Path
        The stance hip's centre in the pelvis frame (m, OpenSim axes), or the scaled model's ``.osim`` to read it from.
    side : {"right", "left"}, optional
        The leg of the trial the exo's (right) leg takes.
    pelvis_moving : bool, optional
        True (default): the pelvis's accelerations reach the joints; False: it is held still at its pose at each
        sample (to show what its motion does).

    Returns
    -------
    TrialMoments

    Raises
    ------
    TrajectoryFileError
        A ground reaction whose times do not cover the motion, or that never loads the foot, and what the readers
        refuse (a missing pelvis column, an unknown model, a bad file).
    """
    table = storage_table(ik, option="--trajectory")
    rate = 1.0 / float(np.median(np.diff(table.t)))
    traj = reference_from_spec(str(ik), rate_hz=rate, subject=robot.subject, check_limits=False, side=side)
    t = traj.t
    reaction = read_ground_reaction(grf, side=side)
    if reaction.t[0] > t[0] + 1e-6 or reaction.t[-1] < t[-1] - 1e-6:
        raise TrajectoryFileError(f"--grf: {reaction.source} covers {reaction.t[0]:g}-{reaction.t[-1]:g} s; the motion "
                                  f"runs {t[0]:g}-{t[-1]:g} s", option="--grf", file=str(grf))
    if not reaction.loaded(STANCE_THRESHOLD_N).any():
        raise TrajectoryFileError(f"--grf: {reaction.source} never loads the {side} foot (its vertical force never "
                                  f"exceeds {STANCE_THRESHOLD_N:g} N)", option="--grf", file=str(grf))
    offset = osim_hip_offset(hip, side) if isinstance(hip, (str, Path)) else np.asarray(hip, dtype=float)
    pelvis = pelvis_from_table(table, offset, at=t)  # the file read once for its rate and its pelvis
    T = OPENSIM_TO_LEG
    F, P, M = (_at(t, reaction.t, x) @ T.T for x in (reaction.force, reaction.point, reaction.torque))
    base = MovingBase(robot)
    tau = np.empty_like(traj.q)
    for k in range(t.size):
        now = pelvis.at(k)
        if not pelvis_moving:
            now = BaseMotion(now.rotation, now.position)
        tau[k] = base.inverse_dynamics(now, traj.q[k], traj.qd[k], traj.qdd[k], [Wrench("foot", F[k], P[k], M[k])],
                                       friction=robot.friction)
    return TrialMoments(t, traj.q, traj.qd, traj.qdd, tau, F[:, 2] > STANCE_THRESHOLD_N, F)

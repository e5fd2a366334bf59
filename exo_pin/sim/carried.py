"""What the plant carries besides the drives' torque, at a run's samples: the stance load (:mod:`exo_pin.stance.load`),
the wearer's share of the motion's torques (``Plant.human_share``), and the ideal torques the run is judged against."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..motion.trajectory import Trajectory
from .plant import Plant

__all__ = ["sampled_load", "human_torques", "ideal_torques"]

Vector = NDArray[np.float64]


def sampled_load(plant: Plant, traj: Trajectory):
    """The plant's stance load at the run's samples (None without one), with the plant's inertias.

    Parameters
    ----------
    plant : Plant
    traj : Trajectory
        The run's reference at its samples.

    Returns
    -------
    SampledLoad or None
    """
    if plant.load is None:
        return None
    return plant.load.sampled(plant.robot, traj.t, None if plant.model is plant.robot.model else plant.model)


def human_torques(plant: Plant, traj: Trajectory, load) -> Vector | None:
    """The wearer's torque at each sample: ``human_share`` of the reference's own inverse dynamics (with the stance
    load, without friction); None for a wearer who does not help.

    Parameters
    ----------
    plant : Plant
    traj : Trajectory
        The run's reference at its samples.
    load : SampledLoad or None
        :func:`sampled_load`'s.

    Returns
    -------
    ndarray, shape (n, nv), or None
        N m.
    """
    if not plant.human_share:
        return None
    model, data = plant.model, plant.model.createData()
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(traj.q, traj.qd, traj.qdd)]).reshape(traj.q.shape)
    if load is not None:
        tau = tau + np.array([load.bias(k, a, b) for k, (a, b) in enumerate(zip(traj.q, traj.qd))])
    return plant.human_share * tau


def ideal_torques(plant: Plant, q: Vector, qd: Vector, qdd: Vector, load=None) -> Vector:
    """rnea(q_d, qd_d, qdd_d) + friction(qd_d) on the plant (and the stance load at the reference's state): the
    open-loop, ideal labels.

    Parameters
    ----------
    plant : Plant
    q, qd, qdd : ndarray, shape (n, nv)
        The reference at the run's samples.
    load : SampledLoad, optional
        :func:`sampled_load`'s.

    Returns
    -------
    ndarray, shape (n, nv)
        N m.
    """
    model, data = plant.model, plant.model.createData()
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)]).reshape(q.shape)
    if load is not None:
        tau = tau + np.array([load.bias(k, a, b) for k, (a, b) in enumerate(zip(q, qd))]).reshape(q.shape)
    return tau if plant.friction is None else tau + plant.friction.torque(qd)

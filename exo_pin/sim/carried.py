"""What the plant carries besides the drives' torque, at a run's samples: the stance load (:mod:`exo_pin.stance.load`),
the wearer's share of the motion's torques (``Plant.human_share``), and the ideal torques the run is judged against."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..motion.trajectory import Trajectory
from ..stance.load import inverse_dynamics_along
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
    return plant.human_share * inverse_dynamics_along(plant.model, traj.q, traj.qd, traj.qdd, load)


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
    tau = inverse_dynamics_along(plant.model, q, qd, qdd, load)
    return tau if plant.friction is None else tau + plant.friction.torque(qd)

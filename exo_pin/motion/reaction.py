"""One foot's ground reaction over a trial, in the laboratory's ground frame: the type every ground-reaction reader
returns (:mod:`exo_pin.motion.grf` for OpenSim's files, :mod:`exo_pin.motion.platforms` for a C3D's force platforms).

Axes are OpenSim's (X forward, Y up, Z right), units SI. :data:`OPENSIM_TO_LEG` turns them into the leg's base
frame's (REP-103: x forward, y left, z up). It lives below the readers so that :mod:`exo_pin.motion.grf`'s table of
formats can name every reader without an import cycle; :mod:`exo_pin.motion.grf` re-exports both names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["GroundReaction", "OPENSIM_TO_LEG"]

OPENSIM_TO_LEG = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""OpenSim's ground axes (X forward, Y up, Z right) into the leg's base frame's (x forward, y left, z up):
a vector's leg coordinates are ``OPENSIM_TO_LEG @ v``."""


@dataclass(frozen=True, eq=False)
class GroundReaction:
    """One foot's ground reaction over a trial, in the ground frame (OpenSim axes: X forward, Y up, Z right).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    force : ndarray, shape (n, 3)
        The force the ground applies to the foot, N.
    point : ndarray, shape (n, 3)
        Its point of application (the centre of pressure), m.
    torque : ndarray, shape (n, 3)
        The free moment about that point, N m.
    body : str
        The body OpenSim applies it to (``calcn_r``).
    source : str
        The file(s) it came from, for messages.
    """

    t: NDArray[np.float64]
    force: NDArray[np.float64]
    point: NDArray[np.float64]
    torque: NDArray[np.float64]
    body: str
    source: str

    def in_leg_frame(self, hip_centre: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Force, point and free moment in the leg's base frame (REP-103: x forward, y left, z up) with the hip
        centre at ``hip_centre`` (ground coordinates, OpenSim axes) and the pelvis upright and still: OpenSim's
        X, Y, Z are the leg's x, z and -y; the point is taken relative to the hip centre.

        Parameters
        ----------
        hip_centre : array_like, shape (3,) or (n, 3)
            The stance hip's centre in the ground frame, m (one point, or one a sample).

        Returns
        -------
        force, point, moment : ndarray, shape (n, 3)
            N, m and N m, in the leg's axes.
        """
        hip = np.broadcast_to(np.asarray(hip_centre, dtype=float), self.point.shape)
        return self.force @ OPENSIM_TO_LEG.T, (self.point - hip) @ OPENSIM_TO_LEG.T, self.torque @ OPENSIM_TO_LEG.T

    def loaded(self, threshold_n: float = 20.0) -> NDArray[np.bool_]:
        """The samples where the foot is loaded: the vertical force above ``threshold_n`` (the stance phase).

        Parameters
        ----------
        threshold_n : float, optional
            The vertical force that counts as contact, N (default 20, the issue's stance threshold).

        Returns
        -------
        ndarray of bool, shape (n,)
        """
        return self.force[:, 1] > threshold_n

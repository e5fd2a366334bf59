"""The one controller interface: time, measured state and reference in, joint torques out.

Every controller (``hybrid``, ``ctc``, ``mrctc``, ``smc``, ``adaptive``, ``lqr``, ``pd``,
``pd_gravity``: :data:`exo_pin.controllers.CONTROLLERS`) implements :meth:`Controller.compute` and
:meth:`Controller.reset`. The simulator (:mod:`exo_pin.sim.simulator`) runs any of them without
controller-specific code.

Two optional hooks serve the simulator:

* :meth:`Controller.feedback_jacobian` returns d tau/dq and d tau/dv at a state. The implicit
  integrator uses it to treat stiff feedback (the hybrid's joint-space PD on the light foot)
  implicitly; the controller itself is not changed. Controllers without it get a
  finite-difference Jacobian.
* :meth:`Controller.advance` integrates a controller's own state, once per tick; ``compute``
  is a pure function of (t, state, reference) and the controller's state.
* :attr:`Controller.last_split` holds (feedforward, feedback) torques of the last call for
  controllers that have such a split (Figs 16 and 19), else ``None``.
* :attr:`Controller.estimate` holds an adaptive controller's current parameter estimate (the
  regressor's order, 10 per link), else ``None``.
* :meth:`Controller.record` gives what the simulator records of the controller itself at each tick
  (an adaptive controller: its estimate; default nothing), and :meth:`Controller.run_record` what a
  run's files keep of it (:class:`RunRecord`: its metrics and its columns), so that neither the
  simulator nor the run's record knows any controller by name.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError

__all__ = ["Reference", "Controller", "RunRecord", "tick_vectors"]

Vector = NDArray[np.float64]


class Reference(NamedTuple):
    """The desired motion at one instant: q_d, qd_d, qdd_d.

    Parameters
    ----------
    q : ndarray, shape (nv,)
        Desired positions, rad.
    qd : ndarray, shape (nv,)
        Desired velocities, rad/s.
    qdd : ndarray, shape (nv,)
        Desired accelerations, rad/s^2.
    """

    q: Vector
    qd: Vector
    qdd: Vector


@dataclass(frozen=True, eq=False)
class RunRecord:
    """What a controller recorded of itself over a run (:meth:`Controller.run_record`), as the run keeps it.

    Parameters
    ----------
    values : ndarray, shape (n, m)
        :meth:`Controller.record` at each sample.
    reference : ndarray, shape (m,), optional
        What the values are compared with on the plant (an adaptive controller: the plant's own parameters).
    error : ndarray, shape (n,), optional
        The values' distance from ``reference`` at each sample.
    metrics : dict
        Keys joined to the run's ``metrics.json``.
    columns : tuple of str
        Names of the columns joined to the run's ``timeseries.csv``.
    table : ndarray, shape (n, len(columns))
        Those columns' values.
    """

    values: Vector
    reference: Vector | None = None
    error: Vector | None = None
    metrics: dict = field(default_factory=dict)
    columns: tuple[str, ...] = ()
    table: Vector | None = None


class Controller(abc.ABC):
    """Maps (t, q, v, reference) to joint torques; owns its own ``pin.Data``."""

    name: str = "controller"
    takes_network: bool = False
    """Whether the class is built with a network (``net=``, an :class:`~exo_pin.networks.base.InverseDynamicsModel`):
    the studies and the command line resolve one for it, and only for it."""
    adds_load: bool = False
    """Whether the controller adds a sensed stance load's known terms in closed form (its model's; the model-based
    controllers and the hybrid), where a stance run senses one (``--grf-sensing``)."""
    torque_pd: bool = False
    """Whether the feedback is a joint PD in torque units (Kp in N m/rad, Kv in N m s/rad, the paper's 3000 and 250 by
    default), whose sampled loop :func:`exo_pin.stability.continuous.check_control_rate` bounds."""

    def __init__(self) -> None:
        self.last_split: tuple[Vector, Vector] | None = None
        self.estimate: Vector | None = None

    def reset(self) -> None:
        """Forget internal state before a new run (integrators, adaptive estimates, ...)."""
        self.last_split = None

    def carry_load(self, tau: Vector) -> None:  # noqa: B027 (optional hook)
        """The stance load's known terms of this tick, given before :meth:`compute` by the wrapper that adds them
        (:class:`exo_pin.sim.sensing.LoadAware`); default: not used (``smc`` sizes its switching gain with them).

        Parameters
        ----------
        tau : ndarray, shape (nv,)
            N m.
        """

    def record(self) -> Vector | None:
        """The controller's own state the simulator records at this tick, beside the torque (default: nothing).

        Returns
        -------
        ndarray or None
            A vector of the same size at every tick of a run, or None.
        """
        return None

    def run_record(self, values: Vector, plant_model) -> RunRecord:
        """What a run keeps of :meth:`record`'s ``values`` (one row a sample) on the plant ``plant_model``
        (default: the values alone, no metric and no column).

        Parameters
        ----------
        values : ndarray, shape (n, m)
            The recorded rows.
        plant_model : pinocchio.Model
            The plant's model (what an estimate is compared with).

        Returns
        -------
        RunRecord
        """
        return RunRecord(values)

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:  # noqa: B027 (optional hook)
        """Integrate the controller's own state over one control period (default: none).

        :meth:`compute` must not change the controller's state: the simulator may evaluate it
        more than once per tick (the implicit scheme looks at the end of the step). A
        controller with dynamics of its own (integral action, adaptive estimates) updates
        them here, once per tick, from the sample's measurement.

        Parameters
        ----------
        dt : float
            The control period, s.
        t : float
            Time of the sample, s.
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion at ``t``.
        """

    @abc.abstractmethod
    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """Joint torques, N m, for measured positions ``q`` and velocities ``v`` at time ``t``.

        Parameters
        ----------
        t : float
            Time, s.
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion at ``t``.

        Returns
        -------
        ndarray, shape (nv,)
            The torques, N m.
        """

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        """(d tau/dq, d tau/dv) at a state. Default: central finite differences of :meth:`compute`.

        Override with the analytic form where the controller has one; it only has to capture
        the stiff part (the simulator's implicit step is exact for linear feedback).

        Parameters
        ----------
        t : float
            Time, s.
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion at ``t``.

        Returns
        -------
        dtau_dq : ndarray, shape (nv, nv)
            N m/rad.
        dtau_dv : ndarray, shape (nv, nv)
            N m s/rad.
        """
        n = q.size
        dq, dv = np.empty((n, n)), np.empty((n, n))
        split = self.last_split
        for j in range(n):
            e = np.zeros(n)
            e[j] = h = 1e-6 * max(1.0, abs(q[j]))
            dq[:, j] = (self.compute(t, q + e, v, ref) - self.compute(t, q - e, v, ref)) / (2 * h)
            e[j] = h = 1e-6 * max(1.0, abs(v[j]))
            dv[:, j] = (self.compute(t, q, v + e, ref) - self.compute(t, q, v - e, ref)) / (2 * h)
        self.last_split = split
        return dq, dv


F8 = np.dtype(np.float64)
"""float64, the dtype the kernels' entry points read (numpy's own instance: ``a.dtype is F8`` for a native float64 array)."""


def readable(q: Vector, v: Vector, ref: Reference) -> bool:
    """Whether the kernels' entry points may be handed these arrays as they are: numpy arrays of one
    dimension, float64.

    An entry point (:func:`exo_pin.util.numba_cache.entry_point`) does not check what it unboxes: an
    int64 array would be read as float64 and an array of more dimensions overrun the argument's
    record. The kernels check lengths and strides themselves. About 0.2 us.

    Parameters
    ----------
    q, v : array_like
        The measured state.
    ref : Reference
        The desired motion.

    Returns
    -------
    bool
    """
    try:
        rq, rqd, rqdd = ref
        return (q.ndim == v.ndim == rq.ndim == rqd.ndim == rqdd.ndim == 1
                and q.dtype is v.dtype is rq.dtype is rqd.dtype is rqdd.dtype is F8)
    except (AttributeError, TypeError, ValueError):  # not arrays, or ref not three of them
        return False


def tick_vectors(shape: tuple[int], q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector, Reference]:
    """The tick's arrays as the compiled kernels read them: float64 vectors of ``shape``.

    The kernels' entry points (:func:`exo_pin.util.numba_cache.entry_point`) check sizes and strides
    themselves and return False for anything else; the tick then comes here, where the arrays
    are converted to contiguous float64, or refused with the shapes they have.

    Parameters
    ----------
    shape : tuple of int
        ``(nv,)``.
    q, v : array_like
        The measured state.
    ref : Reference
        The desired motion.

    Returns
    -------
    q, v : ndarray
    ref : Reference

    Raises
    ------
    ExoPinError
        An array of another shape.
    """
    try:
        rq, rqd, rqdd = ref
    except (TypeError, ValueError):
        raise ExoPinError(f"controller: ref: expected a Reference (q, qd, qdd), got {type(ref).__name__}") from None
    names, given = ("q", "v", "ref.q", "ref.qd", "ref.qdd"), (q, v, rq, rqd, rqdd)
    if any(x is None for x in given):  # np.asarray(None) is a nan of shape (1,) here: say what was passed
        raise ExoPinError(f"controller: expected vectors of shape {shape}, got "
                          f"{', '.join(f'{k} None' for k, x in zip(names, given) if x is None)}")
    try:
        arrays = [np.ascontiguousarray(x, dtype=float) for x in given]
    except (TypeError, ValueError):
        raise ExoPinError(f"controller: expected vectors of shape {shape} of numbers") from None
    bad = [f"{k} {a.shape}" for k, a in zip(names, arrays) if a.shape != shape]
    if bad:
        raise ExoPinError(f"controller: expected vectors of shape {shape}, got {', '.join(bad)}")
    return arrays[0], arrays[1], Reference(*arrays[2:])

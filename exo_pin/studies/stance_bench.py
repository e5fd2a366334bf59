"""The stance load's tick (beyond the paper; issue 36): what the sensed load's known terms and the residual observer
cost a controller per tick, timed beside the controller alone (``bench.json``: ``ctc_stance_tick``,
``hybrid_stance_tick``).

The case is a leg under half the body's weight on the sole, its pelvis moving and turning uniformly (a load that
engages every term: the insole's wrench, the IMU's pelvis, the observer's residual), at a sample well into the run so
that the insole's readings are in steady state. A tick is :meth:`~exo_pin.controllers.base.Controller.compute` and
:meth:`~exo_pin.controllers.base.Controller.advance`: the observer's update runs once per tick in ``advance``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["stance_tick_cases", "bench_load"]


def bench_load(robot, duration_s: float = 1.0, rate_hz: float = 1000.0):
    """A plant under a steady stance load and its reference (the leg held at its neutral posture).

    Parameters
    ----------
    robot : Robot
        The leg.
    duration_s, rate_hz : float, optional
        The run's length and rate.

    Returns
    -------
    tuple
        ``(plant, reference)``: a :class:`~exo_pin.sim.plant.Plant` carrying the load and a
        :class:`~exo_pin.motion.trajectory.Trajectory`.
    """
    import pinocchio as pin

    from ..motion.pelvis import PelvisMotion
    from ..motion.trajectory import Trajectory
    from ..sim.plant import Plant
    from ..stance.load import StanceLoad

    n = int(round(duration_s * rate_hz)) + 1
    t = np.linspace(0.0, duration_s, n)
    R = pin.rpy.rpyToMatrix(0.05, -0.1, 0.2)

    def pelvis_at(times):
        m = np.size(times)
        rep = lambda x: np.tile(np.asarray(x, dtype=float), (m, 1))  # noqa: E731
        return PelvisMotion(np.asarray(times, dtype=float), np.tile(R, (m, 1, 1)), rep((0.0, 0.0, 0.9)),
                            rep((1.2, 0.0, 0.05)), rep((0.3, 0.0, 1.5)), rep((0.2, -0.4, 0.3)), rep((2.0, -3.0, 1.0)))

    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, pin.neutral(robot.model))
    heel = data.oMf[robot.model.getFrameId("heel")].translation
    point = np.tile(R @ (heel + np.array([0.08, 0.0, 0.0])) + np.array([0.0, 0.0, 0.9]), (n, 1))
    weight = 0.5 * robot.subject.mass_kg * 9.81 if robot.subject is not None else 300.0
    force = np.tile(np.array([30.0, -10.0, weight]), (n, 1))
    load = StanceLoad(pelvis_at, t, force, point, np.zeros((n, 3)))
    z = np.zeros((n, robot.nv))
    return Plant(robot, load=load), Trajectory(t, np.tile(pin.neutral(robot.model), (n, 1)), z, z)


def stance_tick_cases(robot, controllers: dict) -> dict[str, Callable[[], object]]:
    """``NAME_stance_tick`` for each controller: its tick with the insole's known terms and the 50 Hz observer.

    Parameters
    ----------
    robot : Robot
        The leg.
    controllers : dict of str to Controller
        By name (``ctc``, ``hybrid``), each one that adds the load.

    Returns
    -------
    dict of str to callable
        A tick each (no argument).
    """
    from ..controllers.base import Reference
    from ..sim.sensing import load_aware

    plant, ref = bench_load(robot)
    k = ref.t.size // 2
    t, dt = float(ref.t[k]), float(ref.t[1] - ref.t[0])
    q, v = ref.q[k] + 0.01, np.full(robot.nv, 0.05)
    r = Reference(ref.q[k], ref.qd[k], ref.qdd[k])
    cases = {}
    for name, ctl in controllers.items():
        aware = load_aware(ctl, plant, ref, 1.0 / dt, "insole")
        aware.reset()
        for j in range(k):  # the readings and the observer in steady state
            aware.compute(float(ref.t[j]), q, v, r)
            aware.advance(dt, float(ref.t[j]), q, v, r)

        def tick(c=aware):
            c.compute(t, q, v, r)
            c.advance(dt, t, q, v, r)
        cases[f"{name}_stance_tick"] = tick
    return cases

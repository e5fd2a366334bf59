"""The controller interface (exo_pin.controllers.base): the Reference, what a controller must and may
implement, and the default finite-difference feedback Jacobian."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.controllers.base import Controller, Reference


class Linear(Controller):
    """tau = A (q_d - q) + B (qd_d - v) + q^T q e_1 (a quadratic term, so the Jacobian depends on q)."""

    name = "linear"

    def __init__(self, A, B):
        super().__init__()
        self.A, self.B = A, B

    def compute(self, t, q, v, ref):
        tau = self.A @ (ref.q - q) + self.B @ (ref.qd - v)
        tau[0] += q @ q
        self.last_split = (np.zeros_like(tau), tau.copy())
        return tau


def test_a_reference_is_q_qd_qdd():
    ref = Reference(np.zeros(3), np.ones(3), np.full(3, 2.0))
    assert Reference._fields == ("q", "qd", "qdd") and ref.qd[0] == 1.0 and ref[2][0] == 2.0
    q, qd, qdd = ref
    assert qdd is ref.qdd


def test_compute_is_the_one_method_a_controller_must_have():
    with pytest.raises(TypeError, match="abstract"):
        Controller()

    c = Linear(np.eye(2), np.eye(2))
    assert (c.name, c.last_split, c.estimate) == ("linear", None, None)
    assert Controller.name == "controller"
    ref = Reference(np.ones(2), np.zeros(2), np.zeros(2))
    c.advance(1e-3, 0.0, np.zeros(2), np.zeros(2), ref)  # no state of its own: nothing happens
    assert c.last_split is None
    c.compute(0.0, np.zeros(2), np.zeros(2), ref)
    assert c.last_split is not None
    c.reset()
    assert c.last_split is None


def test_the_default_jacobian_is_central_differences_and_leaves_the_split_alone(rng):
    A, B = rng.normal(size=(2, 4, 4))
    c = Linear(A, B)
    q, v = rng.normal(size=(2, 4))
    ref = Reference(rng.normal(size=4), rng.normal(size=4), np.zeros(4))
    c.compute(0.0, q, v, ref)
    split = c.last_split
    kq, kv = c.feedback_jacobian(0.0, q, v, ref)
    expected_q = -A.copy()
    expected_q[0] += 2 * q  # d(q^T q)/dq
    np.testing.assert_allclose(kq, expected_q, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(kv, -B, rtol=1e-7, atol=1e-7)
    assert c.last_split is split  # the probing calls do not replace the last real call's split


class Counting(Linear):
    """A controller with state of its own to record: the ticks it advanced, and a metric and a column of it."""

    name = "counting"

    def reset(self):
        super().reset()
        self.ticks = 0.0

    def advance(self, dt, t, q, v, ref):
        self.ticks += 1.0

    def record(self):
        return np.array([self.ticks])

    def run_record(self, values, plant_model):
        from exo_pin.controllers.base import RunRecord

        return RunRecord(values, metrics={"ticks": float(values[-1, 0])}, columns=("ticks",), table=values)


def test_a_controller_records_itself_through_its_hooks_and_the_run_keeps_what_it_says(tmp_path):
    """The simulator and the run's files know no controller by name: what is recorded each tick is
    ``record()``, what the run keeps of it (metrics, columns) is ``run_record()``; the default records nothing."""
    import json

    from exo_pin.leg.model import load_urdf
    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.sim import Plant, simulate
    from tests.stability.test_digital import ONE_JOINT

    robot = load_urdf(ONE_JOINT, geometry=False)
    t = np.arange(0.0, 0.0505, 1e-3)
    z = np.zeros((t.size, 1))
    motion = Trajectory(t, z, z, z)
    plain = simulate(Linear(np.eye(1), np.eye(1)), Plant(robot), motion)
    assert plain.record is None and plain.estimate is None and plain.parameter_error() is None
    assert Linear(np.eye(1), np.eye(1)).record() is None
    run = simulate(Counting(np.eye(1), np.eye(1)), Plant(robot), motion)
    np.testing.assert_array_equal(run.estimate[:, 0], np.arange(t.size))  # recorded before each advance
    assert run.metrics()["ticks"] == t.size - 1
    run.write(tmp_path)
    header = (tmp_path / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[-1] == "ticks" and json.loads((tmp_path / "metrics.json").read_text())["ticks"] == t.size - 1

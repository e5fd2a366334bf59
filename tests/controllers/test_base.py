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

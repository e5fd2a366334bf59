"""The compiled ticks (exo_pin.controllers.kernels) against the numpy code they replaced, to 1e-12.

The reference implementations below are the controllers' previous ``compute`` and
``feedback_jacobian``, written with numpy and Pinocchio from eq (44), the PD of Figs 12-13
and eqs (41)-(43); the compiled paths must give the same torques at random states, with bad
inputs refused or converted as before. Measured worst against TOL (2-core Xeon, numba for the host):
8.4e-16 of the scale (the CTC tick, eq 44), a margin of 1,000. (The closed-loop parity of compiled
and numpy ticks, to a tolerance measured from the loop's growth, is test_baseline_kernels.py's.)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import exo_pin.networks
from exo_pin.controllers import PD, ComputedTorque, ModelReferenceCTC, PDGravity, Reference, make_controller
from exo_pin.errors import ExoPinError
from exo_pin.leg.dynamics import mass_matrix

TOL = 1e-12


def close(a, b, tol=TOL):
    a, b = np.asarray(a), np.asarray(b)
    scale = np.maximum(1.0, np.abs(b))
    return float(np.max(np.abs(a - b) / scale)) <= tol


def states(robot, count=25, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = rng.uniform(-1.5, 1.5, robot.nv)
        v = rng.normal(scale=2.0, size=robot.nv)
        # velocities on every branch of eq (41): zero, inside the Stribeck bump, far out
        v[:3] = (0.0, 1e-3 * rng.normal(), 30.0 * rng.normal())
        ref = Reference(q + rng.normal(scale=0.05, size=robot.nv), v + rng.normal(scale=0.2, size=robot.nv),
                        rng.normal(scale=20.0, size=robot.nv))
        yield q, v, ref


def ref_ctc(ctl, q, v, ref, friction=True):
    a = ref.qdd + ctl.kv * (ref.qd - v) + ctl.kp * (ref.q - q)
    tau = pin.rnea(ctl.model, ctl.model.createData(), q, v, a).copy()
    return tau + ctl.friction.torque(v) if friction else tau


@pytest.mark.parametrize("friction", [True, False])
def test_ctc_tick_and_jacobian(robot, friction):
    ctl = ComputedTorque(robot, compensate_friction=friction)
    for q, v, ref in states(robot):
        assert close(ctl.compute(0.0, q, v, ref), ref_ctc(ctl, q, v, ref, friction))
        kq, kv = ctl.feedback_jacobian(0.0, q, v, ref)
        M = mass_matrix(robot.model, robot.model.createData(), q)
        dv = -M * ctl.kv + (np.diag(robot.friction.dtorque_dv(v)) if friction else 0.0)
        assert close(kq, -M * ctl.kp) and close(kv, dv)


def test_mrctc_tick_follows_its_reference_model(robot):
    ctl = ModelReferenceCTC(robot)
    h = 1e-3
    for k, (q, v, ref) in enumerate(states(robot, 12)):
        # the previous implementation: eq (44) on the model's output, by its numpy methods
        expected = ref_ctc(ctl, q, v, ctl.model_reference(q, v, ref)) if k else ref_ctc(ctl, q, v, ref)
        assert close(ctl.compute(0.0, q, v, ref), expected)
        ctl.advance(h, k * h, q, v, ref)
    assert ctl.e_m is not None


def test_pd_ticks(robot):
    for cls in (PD, PDGravity):
        ctl = cls(robot)
        for q, v, ref in states(robot):
            ff = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q) if cls is PDGravity \
                else np.zeros(7)
            fb = ctl.kp * (ref.q - q) + ctl.kv * (ref.qd - v)
            tau = ctl.compute(0.0, q, v, ref)
            assert close(tau, ff + fb)
            assert close(ctl.last_split[0], ff) and close(ctl.last_split[1], fb)


def test_hybrid_tick_matches_the_network_and_pd(robot):
    from exo_pin.networks import resolve

    paper_net = resolve("paper")
    ctl = make_controller("hybrid", robot, net=paper_net)
    from exo_pin.features import Layout

    for q, v, ref in states(robot, 10):
        x = Layout(7).pack(ref.q, ref.qd, ref.qdd, robot.subject.height_m, robot.subject.mass_kg)
        ff = paper_net.fused()(x.copy(), np.empty(7))
        fb = ctl.kp * (ref.q - q) + ctl.kv * (ref.qd - v)
        assert close(ctl.compute(0.0, q, v, ref), ff + fb, 1e-9)


@pytest.mark.parametrize("name", ["ctc", "mrctc", "pd", "pd_gravity"])
def test_ticks_take_lists_views_and_refuse_bad_shapes(robot, name):
    ctl = make_controller(name, robot)
    q, v, ref = next(states(robot, 1))
    qd32 = ref.qd.astype(np.float32)  # another dtype: converted
    expected = ctl.compute(0.0, q, v, Reference(ref.q, qd32.astype(float), ref.qdd))
    ctl.reset()
    wide = np.stack([q, np.zeros(7)], axis=1)  # q as a strided column view
    as_lists = Reference(list(ref.q), qd32, ref.qdd)
    assert close(ctl.compute(0.0, wide[:, 0], list(v), as_lists), expected)
    ctl.reset()
    with pytest.raises((ExoPinError, ValueError, TypeError)):
        ctl.compute(0.0, q[:5], v, ref)
    with pytest.raises((ExoPinError, ValueError, TypeError)):
        ctl.compute(0.0, np.tile(q, (2, 1)), v, ref)


@pytest.mark.parametrize("name", ["ctc", "mrctc", "pd", "pd_gravity", "hybrid"])
def test_integer_arrays_are_read_as_their_values_and_columns_refused(robot, name):
    """An entry point does not check what it unboxes (an int64 array would be read as float64 bits, an
    (n, 1) array overrun the record of a vector): the controllers hand it only float64 vectors, convert
    integer ones (the float64 vectors' torques) and refuse columns with their shapes."""
    kw = {"net": exo_pin.networks.resolve("paper")} if name == "hybrid" else {}
    ctl = make_controller(name, robot, **kw)
    q = np.array([0, 1, 0, -1, 0, 0, 1])
    v = np.array([1, 0, 2, 0, -1, 0, 0])
    ref = Reference(np.zeros(7, dtype=np.int64), np.ones(7, dtype=np.int64), np.full(7, 3, dtype=np.int64))
    as_float = Reference(*(x.astype(float) for x in ref))
    expected = ctl.compute(0.0, q.astype(float), v.astype(float), as_float)
    ctl.reset()
    assert close(ctl.compute(0.0, q, v, ref), expected)
    ctl.reset()
    with pytest.raises(ExoPinError, match=r"\(7, 1\)"):
        ctl.compute(0.0, q.astype(float)[:, None], v.astype(float), as_float)


def test_ticks_return_new_arrays(robot):
    q, v, ref = next(states(robot, 1))
    for name in ("ctc", "mrctc", "pd", "pd_gravity"):
        ctl = make_controller(name, robot)
        a = ctl.compute(0.0, q, v, ref)
        b = ctl.compute(0.0, q + 0.1, v, ref)
        assert not np.shares_memory(a, b) and not np.array_equal(a, b)

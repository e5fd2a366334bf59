"""Per-call cost of the dynamics wrappers against bare Pinocchio, on the leg and the Panda.

    python -m pytest benchmarks --benchmark-only

Set-up happens outside the timed call; compare ratios within one run, not absolute times.
"""

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.leg import dynamics as dyn

ROBOTS = {
    "leg": lambda: exo_pin.load_subject(geometry=False),
    "panda": lambda: exo_pin.load_example_robot("panda", geometry=False),
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def setup(request):
    robot = ROBOTS[request.param]()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
    return robot.model, robot.create_data(), q, v, a


def test_pin_rnea(benchmark, setup):
    model, data, q, v, a = setup
    benchmark(pin.rnea, model, data, q, v, a)


def test_wrapped_inverse_dynamics(benchmark, setup):
    model, data, q, v, a = setup
    benchmark(dyn.inverse_dynamics, model, data, q, v, a)


def test_pin_crba_nle(benchmark, setup):
    model, data, q, v, _ = setup
    benchmark(lambda: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, v)))


def test_pin_aba(benchmark, setup):
    model, data, q, v, a = setup
    tau = pin.rnea(model, data, q, v, a).copy()
    benchmark(pin.aba, model, data, q, v, tau)


def test_wrapped_forward_dynamics(benchmark, setup):
    model, data, q, v, a = setup
    tau = pin.rnea(model, data, q, v, a).copy()
    benchmark(dyn.forward_dynamics, model, data, q, v, tau)

"""The plant: mass mismatch, limits and the drives' saturation."""

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.leg.model import load_subject
from exo_pin.sim.plant import Plant, mismatched_model


def test_mismatch_scales_masses_and_keeps_armature():
    robot = load_subject(geometry=False, actuators="default")
    m = mismatched_model(robot.model, 1.2)
    for i in range(1, m.njoints):
        assert m.inertias[i].mass == pytest.approx(1.2 * robot.model.inertias[i].mass)
    assert np.array_equal(np.asarray(m.armature), robot.armature)
    with pytest.raises(ExoPinError):
        mismatched_model(robot.model, 0.0)


def test_deliver_is_the_identity_without_drives_and_the_envelope_with():
    paper = Plant(load_subject(geometry=False))
    tau, v = np.full(7, 500.0), np.full(7, 4.0)
    assert paper.deliver(tau, v) is tau
    exo = Plant(load_subject(geometry=False, actuators="default"))
    assert np.array_equal(exo.deliver(tau, v), exo.actuators.saturate(tau, v))
    assert np.all(np.abs(exo.deliver(tau, v)) <= exo.actuators.peak_torque)

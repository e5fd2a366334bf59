"""exo_pin.sim.carried: the wearer's share of the motion's torques on the plant, and the ideal torques with the load."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sampling import Sampling
from exo_pin.sim.carried import human_torques, ideal_torques, sampled_load
from exo_pin.sim.plant import Plant
from exo_pin.sim.simulator import simulate
from tests.sim.test_sensing import N, T, standing
from tests.stance.test_load import Constant, Q


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(exo_pin.Subject(height_m=1.75, mass_kg=70.0), "winter", geometry=False, friction=None)


@pytest.mark.parametrize("scheme", ["implicit", "zoh", "radau"])
def test_a_wearer_who_does_it_all_holds_the_standing_leg_with_the_drives_idle(leg, scheme):
    load, tau = standing(leg)
    ref = Trajectory(T, np.tile(Q, (N, 1)), np.zeros((N, 7)), np.zeros((N, 7)))
    plant = Plant(leg, friction=None, load=load, human_share=1.0)
    np.testing.assert_allclose(human_torques(plant, ref, sampled_load(plant, ref))[0], tau, rtol=1e-9, atol=1e-9)
    run = simulate(Constant(np.zeros(7)), plant, ref, Sampling(1000.0, scheme=scheme))
    assert np.abs(run.q - Q).max() < 1e-6 and np.abs(run.tau).max() == 0.0
    half = simulate(Constant(0.5 * tau), Plant(leg, friction=None, load=load, human_share=0.5), ref,
                    Sampling(1000.0, scheme=scheme))
    assert np.abs(half.q - Q).max() < 1e-6  # the drives' half and the wearer's half
    np.testing.assert_allclose(ideal_torques(plant, ref.q, ref.qd, ref.qdd, sampled_load(plant, ref))[0], tau,
                               rtol=1e-9, atol=1e-9)


def test_no_share_and_a_share_out_of_range(leg):
    ref = Trajectory(T, np.tile(Q, (N, 1)), np.zeros((N, 7)), np.zeros((N, 7)))
    assert human_torques(Plant(leg), ref, None) is None
    with pytest.raises(exo_pin.ExoPinError, match="human_share"):
        Plant(leg, human_share=1.5)

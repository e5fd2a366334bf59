"""exo_pin.motion.reaction: the ground reaction every reader returns, and its turn into the leg's axes."""

from __future__ import annotations

import numpy as np

from exo_pin.motion import grf
from exo_pin.motion.reaction import OPENSIM_TO_LEG, GroundReaction


def test_the_readers_module_re_exports_the_type_and_the_axes():
    assert grf.GroundReaction is GroundReaction and grf.OPENSIM_TO_LEG is OPENSIM_TO_LEG


def test_loaded_is_the_vertical_force_over_the_threshold_and_the_leg_frame_a_rotation_about_the_hip():
    t = np.linspace(0.0, 1.0, 5)
    force = np.column_stack([10 * t, [0.0, 15.0, 400.0, 21.0, 5.0], -3 * t])
    point = np.column_stack([0.1 + t, 0 * t, 0.08 + 0 * t])
    torque = np.column_stack([0 * t, 2 * t, 0 * t])
    r = GroundReaction(t, force, point, torque, "calcn_r", "test")
    assert r.loaded().tolist() == [False, False, True, True, False] and r.loaded(10.0).sum() == 3
    f, p, m = r.in_leg_frame([0.1, 0.9, 0.08])
    np.testing.assert_allclose(f[:, 2], force[:, 1]) and np.testing.assert_allclose(f[:, 1], -force[:, 2])
    np.testing.assert_allclose(p[:, 2], -0.9) and np.testing.assert_allclose(m[:, 2], torque[:, 1])

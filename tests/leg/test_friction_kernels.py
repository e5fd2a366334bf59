"""exo_pin.leg.friction_kernels: eq (41) compiled once, equal to the numpy friction and to its own derivative."""

import numpy as np

from exo_pin.leg.friction import leg_friction
from exo_pin.leg.friction_kernels import friction_into, friction_slope_into


def test_the_compiled_friction_is_the_numpy_friction_and_its_slope_its_derivative():
    fr = leg_friction()
    v = np.concatenate([np.linspace(-5.0, 5.0, 7), [0.0, -1e-9, 1e-3, 60.0, -300.0, 1e5]])
    for w in v.reshape(-1, 1) * np.ones(fr.packed.shape[1]):
        out = friction_into(np.ascontiguousarray(w), fr.packed, np.empty(w.size))
        np.testing.assert_allclose(out, fr.torque(w), rtol=1e-14, atol=1e-15)  # one order of operations, numpy's libm
        slope = friction_slope_into(np.ascontiguousarray(w), fr.packed, np.empty(w.size))
        np.testing.assert_allclose(slope, fr.dtorque_dv(w), rtol=1e-14, atol=1e-15)
        h = 1e-6 * np.maximum(1.0, np.abs(w))
        fd = (fr.torque(w + h) - fr.torque(w - h)) / (2 * h)
        np.testing.assert_allclose(slope, fd, rtol=1e-5, atol=1e-6 * np.abs(fr.packed).max())

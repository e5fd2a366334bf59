"""exo_pin.leg.friction_kernels: eq (41) compiled once, equal to the numpy friction and to its own derivative."""

import numpy as np

from exo_pin.leg.friction import leg_friction
from exo_pin.leg.friction_kernels import friction_into, friction_slope_into

RTOL = 1e-12
"""The compiled kernels against numpy: one order of operations, but libm's exp and tanh against numpy's SIMD ones, whose
last bits differ by CPU. Measured over 4,000 random speeds here (generic numba too): the slope's worst 2.5e-15
relative, 400 times below this."""


def test_the_compiled_friction_is_the_numpy_friction_and_its_slope_its_derivative(rng=np.random.default_rng(0)):
    """Every branch of eq (41): zero, inside the Stribeck bump, far out (the kernels' numpy twin is
    StribeckFriction.torque; tests/controllers/test_kernels.py holds the ticks that call them)."""
    fr = leg_friction()
    v = np.concatenate([np.linspace(-5.0, 5.0, 7), [0.0, -1e-9, 1e-3, 60.0, -300.0, 1e5], rng.normal(scale=1e-2, size=7),
                        rng.normal(scale=5.0, size=7)])
    for w in v.reshape(-1, 1) * np.ones(fr.packed.shape[1]):
        out = friction_into(np.ascontiguousarray(w), fr.packed, np.empty(w.size))
        np.testing.assert_allclose(out, fr.torque(w), rtol=RTOL, atol=1e-15)
        slope = friction_slope_into(np.ascontiguousarray(w), fr.packed, np.empty(w.size))
        np.testing.assert_allclose(slope, fr.dtorque_dv(w), rtol=RTOL, atol=1e-15)
        h = 1e-6 * np.maximum(1.0, np.abs(w))
        fd = (fr.torque(w + h) - fr.torque(w - h)) / (2 * h)
        np.testing.assert_allclose(slope, fd, rtol=1e-5, atol=1e-6 * np.abs(fr.packed).max())

"""The lockstep's compiled element-wise steps (exo_pin.sim.stack_kernels) against the numpy operations they
replaced, bit for bit: eq (44)'s command with the running largest error (NaN kept, as np.maximum keeps
it), and the integrator, with one step per coordinate."""

from __future__ import annotations

import numpy as np

from exo_pin.sim.stack_kernels import command, integrate


def test_the_command_is_the_numpy_operations_bits():
    rng = np.random.default_rng(5)
    n = 1000
    qr, vr, ar, q, v = rng.normal(size=(5, n)) * np.array([[1.0], [3.0], [40.0], [1.0], [3.0]])
    max_err = np.abs(rng.normal(size=n)) * 0.5
    q[3], max_err[7] = np.nan, np.nan  # an error or a record that is NaN stays NaN
    kp, kv = 1234.5678, 67.891
    want_max = np.maximum(max_err, np.abs(qr - q))
    a = vr - v
    a *= kv
    a += ar
    a += (qr - q) * kp
    got_max, got = max_err.copy(), np.empty(n)
    command(qr, vr, ar, q, v, kp, kv, got_max, got)
    np.testing.assert_array_equal(got_max, want_max)
    np.testing.assert_array_equal(got, a)
    assert np.isnan(got_max[3]) and np.isnan(got_max[7])


def test_the_integrator_is_the_numpy_operations_bits():
    rng = np.random.default_rng(6)
    n = 1000
    q, v, acc = rng.normal(size=(3, n)) * np.array([[1.0], [3.0], [500.0]])
    h = np.where(np.arange(n) < 500, 1e-3, 1.0 / 3000.0)
    half_h2 = 0.5 * h * h
    t1 = v * h
    t1 += q
    want_q = t1 + acc * half_h2
    want_v = v + acc * h
    integrate(q, v, acc, h, half_h2)
    np.testing.assert_array_equal(q, want_q)
    np.testing.assert_array_equal(v, want_v)

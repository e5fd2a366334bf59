"""The trajectory type (exo_pin.motion.trajectory): validation, its summaries, quintic Hermite
interpolation and resampling."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.motion.trajectory import N_JOINTS, Trajectory, check_rate


def test_resample_is_exact_at_samples_and_for_quintics():
    t = np.linspace(0, 1, 11)
    c = np.array([0.1, -0.3, 0.5, 0.2, -0.4, 0.3])
    poly = np.polynomial.Polynomial(c)
    q = np.tile(poly(t)[:, None], (1, 7))
    tr = Trajectory(t, q, np.tile(poly.deriv(1)(t)[:, None], (1, 7)), np.tile(poly.deriv(2)(t)[:, None], (1, 7)))
    fine = tr.resample(1000.0)
    np.testing.assert_allclose(fine.q[:, 0], poly(fine.t), atol=1e-12)
    np.testing.assert_allclose(fine.qdd[:, 0], poly.deriv(2)(fine.t), atol=1e-9)
    np.testing.assert_allclose(fine.q[::100], tr.q, atol=1e-12)


def _line(n: int = 5, joints: int = N_JOINTS) -> Trajectory:
    """q = 2 t + j per joint j on t = 0, 0.25, ..., (n - 1) / 4."""
    t = np.arange(n) / 4.0
    q = 2.0 * t[:, None] + np.arange(joints)
    return Trajectory(t, q, np.full_like(q, 2.0), np.zeros_like(q), name="line")


@pytest.mark.parametrize(("t", "q", "qd", "pattern"), [
    ([0.0], np.zeros((1, 7)), np.zeros((1, 7)), r"^t: needs at least two samples$"),
    ([0.0, 0.0, 1.0], np.zeros((3, 7)), np.zeros((3, 7)), r"^t: must be finite and strictly increasing$"),
    ([0.0, np.nan], np.zeros((2, 7)), np.zeros((2, 7)), r"^t: must be finite and strictly increasing$"),
    ([0.0, 1.0, 2.0], np.zeros((2, 7)), np.zeros((3, 7)), r"^q: expected shape \(3, n_joints\), got \(2, 7\)$"),
    ([0.0, 1.0], np.zeros(2), np.zeros((2, 7)), r"^q: expected shape \(2, n_joints\), got \(2,\)$"),
    ([0.0, 1.0], np.zeros((2, 7)), [[0.0] * 7, [np.inf] + [0.0] * 6], r"^qd: must be finite$"),
    ([0.0, 1.0], np.zeros((2, 7)), np.zeros((2, 6)), r"^q, qd, qdd: must have the same shape$"),
])
def test_bad_trajectories_are_refused_naming_the_array(t, q, qd, pattern):
    with pytest.raises(ExoPinError, match=pattern) as info:
        Trajectory(t, q, qd, np.zeros((len(t), 7)))
    assert isinstance(info.value, ValueError)


def test_size_duration_and_peak_speed():
    tr = _line(5)
    assert N_JOINTS == 7 and tr.n == 5 and tr.duration == 1.0 and tr.name == "line"
    np.testing.assert_array_equal(tr.peak_speed(), np.full(7, 2.0))
    t = np.array([1.0, 1.5, 3.0])  # starting after zero, non-uniform
    qd = np.array([[0.0, -3.0], [1.0, 2.0], [-4.0, 0.5]])
    other = Trajectory(t.tolist(), np.zeros((3, 2)), qd, np.zeros((3, 2)))  # another robot's two joints
    assert other.duration == 2.0 and other.t.dtype == np.float64
    np.testing.assert_array_equal(other.peak_speed(), [4.0, 3.0])


def test_evaluate_is_the_samples_at_the_samples_and_clamps_outside():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.1, 0.3, 8))
    q, qd, qdd = rng.normal(size=(3, 8, 7))
    tr = Trajectory(t, q, qd, qdd)
    for got, want in zip(tr.evaluate(t), (q, qd, qdd)):
        # At s = 1 the quintic sums coefficients that cancel: measured 3.6e-13 (a third of the old 1e-12);
        # elementwise IEEE operations, the same bits on any CPU, but a margin of 30 costs nothing here.
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-11)
    before, after = tr.evaluate([t[0] - 5.0, t[-1] + 5.0])[0]
    np.testing.assert_array_equal(before, q[0])
    np.testing.assert_allclose(after, q[-1], atol=1e-12)
    # between samples the interpolant's velocity is the derivative of its positions
    s = np.linspace(t[0], t[-1], 4001)[1:-1]
    h = 1e-6
    fd = (tr.evaluate(s + h)[0] - tr.evaluate(s - h)[0]) / (2 * h)
    np.testing.assert_allclose(fd, tr.evaluate(s)[1], rtol=1e-5, atol=1e-5)


def test_resample_grid_and_bad_rates():
    tr = _line(5)
    fine = tr.resample(10.0)
    np.testing.assert_allclose(fine.t, np.arange(11) / 10.0, atol=1e-15)
    np.testing.assert_allclose(fine.q, 2.0 * fine.t[:, None] + np.arange(7), atol=1e-12)  # a line stays a line
    assert fine.name == "line"
    for bad, message in BAD_RATES:
        with pytest.raises(ExoPinError, match=f"^rate_hz: {message}$"):
            tr.resample(bad)


BAD_RATES = [(0.0, r"must be > 0, got 0\.0"), (-1.0, r"must be > 0, got -1\.0"), (float("inf"), "must be finite, got inf"),
             (float("nan"), "must be finite, got nan"), (True, "expected a number, got bool True"),
             ("100", "expected a number, got str '100'"), (None, "expected a number, got NoneType None")]
"""What every rate of the motion wing refuses (issue 34: resample took True as 1 Hz), and the message's tail."""


def test_check_rate_is_the_one_rule_and_names_its_parameter():
    assert check_rate(np.int64(200)) == 200.0 and type(check_rate(np.int64(200))) is float
    assert check_rate(1e-3, "--control-rate") == 1e-3
    for bad, message in BAD_RATES:
        with pytest.raises(ExoPinError, match=f"^--control-rate: {message}$") as info:
            check_rate(bad, "--control-rate")
        assert info.value.option == "--control-rate"


def test_a_resample_that_overflows_says_so_rather_than_must_be_finite():
    t = np.linspace(0.0, 1.0, 11)
    q, qd, qdd = np.zeros((11, N_JOINTS)), np.zeros((11, N_JOINTS)), np.zeros((11, N_JOINTS))
    qd[5, 2] = 1e308  # finite, but the quintic's coefficients pass the largest double
    with pytest.raises(ExoPinError, match=r"^trajectory big: its qd+ overflows when resampled at 1000 Hz \(its "
                                          r"velocities or accelerations reach 1e\+308 rad/s or rad/s\^2\): not a "
                                          r"joint's motion$"):
        Trajectory(t, q, qd, qdd, name="big").resample(1000.0)

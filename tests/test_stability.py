"""Stability analysis: Table 3's Routh array, eq (48)'s poles, the sampled loop's rate bound."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from exo_pin.stability import (SampledStabilityWarning, check_control_rate, continuous_poles, min_stable_rate,
                               routh_table, sampled_spectral_radius, stability_report)


def test_routh_table_of_eq48_is_table3():
    assert routh_table([1.0, 250.0, 3000.0]) == [[1.0, 3000.0], [250.0, 0.0], [3000.0, 0.0]]


def test_routh_table_shows_the_sign_changes_of_an_unstable_polynomial():
    # s^4 + 2 s^3 + 3 s^2 + 4 s + 5: two roots in the right half plane, two sign changes
    first = [row[0] for row in routh_table([1, 2, 3, 4, 5])]
    assert first == pytest.approx([1, 2, 1, -6, 5])
    assert sum(np.sign(a) != np.sign(b) for a, b in zip(first, first[1:])) == 2
    assert (np.roots([1, 2, 3, 4, 5]).real > 0).sum() == 2


def test_continuous_poles_are_the_roots_of_eq48():
    p = continuous_poles(3000.0, 250.0)
    np.testing.assert_allclose(np.sort(p.real), np.sort(np.roots([1, 250, 3000]).real), rtol=1e-10)
    assert np.all(p.real < 0)
    # with an inertia: m s^2 + Kv s + Kp
    np.testing.assert_allclose(np.sort(continuous_poles(3000.0, 250.0, 0.5).real),
                               np.sort(np.roots([0.5, 250, 3000]).real), rtol=1e-10)


def test_sampled_rate_bound_of_the_velocity_loop():
    """The velocity loop of a sampled PD needs m > Kv T / 2: for m = 0.01 kg m^2, Kv = 250, T < 80 us."""
    m = 0.01
    rate = min_stable_rate(3000.0, 250.0, m)
    assert rate == pytest.approx(250.0 / (2 * m), rel=0.01)
    assert sampled_spectral_radius(3000.0, 250.0, m, 1000.0) > 1.0  # 1 kHz: unstable
    assert sampled_spectral_radius(3000.0, 250.0, m, 2 * rate) < 1.0


def test_the_leg_at_1khz_is_flagged_and_at_20khz_not(robot):
    with pytest.warns(SampledStabilityWarning, match="unstable at 1000 Hz"):
        need = check_control_rate(robot, 1000.0)
    assert 1000.0 < need < 20_000.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", SampledStabilityWarning)
        check_control_rate(robot, 20_000.0)


def test_stability_report_matches_the_errata_at_1khz(robot):
    """The errata page: at 1 kHz the hybrid's sampled PD is unstable on all joints but hip and knee flexion."""
    rep = stability_report(robot, rate_hz=1000.0, samples=64)
    unstable = [j["joint"] for j in rep["joints"] if j["spectral_radius"] >= 1.0]
    assert unstable == [1, 3, 5, 6, 7]
    assert rep["routh"][0] == [1.0, 3000.0]

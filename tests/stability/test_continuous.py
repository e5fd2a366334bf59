"""Stability analysis: Table 3's Routh array, eq (48)'s poles, the sampled loop's rate bound."""

from __future__ import annotations

import inspect
import warnings

import numpy as np
import pytest

from exo_pin.errors import SampledStabilityWarning
from exo_pin.paper import HYBRID_KP, HYBRID_KV, TABLE3
from exo_pin.stability.continuous import (
    check_control_rate,
    continuous_poles,
    inertia_range,
    min_stable_rate,
    routh_table,
    sampled_spectral_radius,
    sampling_box,
    stability_report,
)


def test_routh_table_of_eq48_is_table3():
    assert routh_table([1.0, 250.0, 3000.0]) == [[1.0, 3000.0], [250.0, 0.0], [3000.0, 0.0]]


def test_routh_table_with_the_hybrids_gains_has_table3s_structure():
    """Table 3 (symbolic: rows s^2, s^1, s^0 of 1, Kp / Kd / Kp) with section 3's Kp, Kd substituted."""
    value = {"1": 1.0, "Kp": HYBRID_KP, "Kd": HYBRID_KV, "": 0.0}
    table = routh_table([1.0, HYBRID_KV, HYBRID_KP])  # eq (48): s^2 + Kd s + Kp
    assert [row[0] for row in TABLE3] == ["s^2", "s^1", "s^0"] and len(table) == len(TABLE3)
    assert table == [[value[c] for c in row[1:]] for row in TABLE3]
    assert all(row[0] > 0 for row in table)  # no sign change in the first column: stable


@pytest.mark.parametrize("fn", [stability_report, check_control_rate])
def test_default_gains_are_the_hybrids(fn):
    params = inspect.signature(fn).parameters
    assert (params["kp"].default, params["kv"].default) == (HYBRID_KP, HYBRID_KV) == (3000.0, 250.0)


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


def test_stability_report_matches_the_paper_notes_at_1khz(robot):
    """docs/paper-notes.md: at 1 kHz the hybrid's sampled PD is unstable on all joints but hip and knee flexion."""
    rep = stability_report(robot, rate_hz=1000.0, samples=64)
    unstable = [j["joint"] for j in rep["joints"] if j["spectral_radius"] >= 1.0]
    assert unstable == [1, 3, 5, 6, 7]
    assert rep["routh"][0] == [1.0, 3000.0]


def test_the_legs_sampling_box_is_its_range_of_motion(robot):
    from exo_pin.util.resources import rom_limits

    lo, hi = sampling_box(robot)
    np.testing.assert_array_equal(lo, rom_limits()[0])
    np.testing.assert_array_equal(hi, rom_limits()[1])


def test_stability_report_runs_on_the_panda(panda):
    """Any robot: the Panda's nine joints (two fingers included) within its own URDF limits."""
    lo, hi = sampling_box(panda)
    np.testing.assert_array_equal(lo, panda.model.lowerPositionLimit)
    np.testing.assert_array_equal(hi, panda.model.upperPositionLimit)
    rep = stability_report(panda, rate_hz=1000.0, samples=16)
    assert [j["joint"] for j in rep["joints"]] == list(range(1, panda.nv + 1))
    for j in rep["joints"]:
        assert 0 < j["m_min"] <= j["m_max"] and j["min_rate_hz"] > 0 and j["spectral_radius"] > 0
        assert all(p.real < 0 for p in j["continuous_poles"])
    assert 0 < rep["coupled"]["lambda_min"] <= min(j["m_min"] for j in rep["joints"]) + 1e-12
    assert rep["routh"] == routh_table([1.0, HYBRID_KV, HYBRID_KP])


def test_postures_stay_within_the_limits_and_unlimited_joints_get_a_turn(panda):
    import copy

    rng = inertia_range(panda, samples=32)
    assert np.all(rng["q_lambda_min"] >= panda.model.lowerPositionLimit)
    assert np.all(rng["q_lambda_min"] <= panda.model.upperPositionLimit)
    model = copy.deepcopy(panda.model)  # joint 1 without a limit (Pinocchio's unset value)
    model.lowerPositionLimit[0], model.upperPositionLimit[0] = -np.finfo(float).max, np.inf
    unlimited = type(panda)(model, None, None, panda.urdf)
    lo, hi = sampling_box(unlimited)
    assert (lo[0], hi[0]) == pytest.approx((-np.pi, np.pi)) and np.all(np.isfinite(lo) & np.isfinite(hi))
    assert inertia_range(unlimited, samples=8)["lambda_min"] > 0

"""Joint friction, eqs (41)-(43): oddness, continuity, breakaway point, batching, Fig 4."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from exo_pin import StribeckFriction, leg_friction, paper_demo_friction
from exo_pin.leg.friction import plot_figure4
from exo_pin.paper import FIG4_FRICTION
from exo_pin.util.resources import leg_table

FRICTIONS = [paper_demo_friction(), leg_friction()]


@pytest.mark.parametrize("fr", FRICTIONS, ids=["paper_demo", "leg"])
def test_odd_in_velocity(fr):
    w = np.linspace(-5, 5, 2001)[:, None] * np.ones(fr.n)
    np.testing.assert_allclose(fr.torque(-w), -fr.torque(w), atol=1e-12)
    np.testing.assert_array_equal(fr.torque(np.zeros(fr.n)), 0.0)


@pytest.mark.parametrize("fr", FRICTIONS, ids=["paper_demo", "leg"])
def test_continuous_through_zero(fr):
    # Lipschitz with the steepest slope, T_C/omega_Coul + Stribeck + f: no jump anywhere.
    w = np.linspace(-0.05, 0.05, 200001)[:, None] * np.ones(fr.n)
    jumps = np.abs(np.diff(fr.torque(w), axis=0)).max(axis=0)
    slope = fr.coulomb_torque / fr.coulomb_velocity + 2 * fr.breakaway_torque / fr.stribeck_velocity + fr.viscous
    assert np.all(jumps <= slope * (w[1, 0] - w[0, 0]) * 1.0001)


@pytest.mark.parametrize("fr", FRICTIONS, ids=["paper_demo", "leg"])
def test_breakaway_point(fr):
    """At omega_brk, Stribeck + Coulomb = T_brk up to tanh(10): T = T_brk - T_C (1 - tanh 10) + f omega_brk."""
    wb = fr.breakaway_velocity
    expected = fr.breakaway_torque - fr.coulomb_torque * (1 - math.tanh(10.0)) + fr.viscous * wb
    np.testing.assert_allclose(fr.torque(wb), expected, rtol=1e-13)
    np.testing.assert_allclose(fr.torque(wb), fr.breakaway_torque + fr.viscous * wb, rtol=1e-8)


def test_paper_demo_values():
    fr = paper_demo_friction()
    assert (fr.breakaway_torque[0], fr.coulomb_torque[0], fr.viscous[0], fr.breakaway_velocity[0]) == (15.0, 10.0, 5.0, 0.01)
    p = FIG4_FRICTION  # the same numbers, from the paper's module
    assert fr.breakaway_torque[0] == pytest.approx(p["breakaway_fraction"] * p["peak_torque_nm"], rel=1e-15)
    assert fr.coulomb_torque[0] == pytest.approx(p["coulomb_fraction"] * p["peak_torque_nm"], rel=1e-15)
    assert (fr.viscous[0], fr.breakaway_velocity[0]) == (p["viscous_nm_s_per_rad"], p["breakaway_velocity_rad_s"])
    # Hand-computed from eq (41) at 100 rad/s: Stribeck term vanishes, tanh saturates.
    assert fr.torque([100.0])[0] == pytest.approx(10.0 + 500.0, rel=1e-12)
    # Stribeck peak: local maximum of the total near omega_brk.
    w = np.linspace(0.001, 0.05, 4901)
    assert abs(w[np.argmax(fr.torque(w[:, None])[:, 0])] - 0.01) < 0.002


@given(st.floats(-20, 20, allow_nan=False))
def test_derivative_matches_finite_difference(w):
    fr = leg_friction()
    h = 1e-7
    v = np.full(7, w)
    fd = (fr.torque(v + h) - fr.torque(v - h)) / (2 * h)
    np.testing.assert_allclose(fr.dtorque_dv(v), fd, rtol=1e-4, atol=1e-3)


def test_vectorised_over_batches_and_joints():
    fr = leg_friction()
    batch = np.random.default_rng(1).normal(size=(4, 5, 7))
    out = fr.torque(batch)
    assert out.shape == (4, 5, 7)
    for j in range(7):
        single = StribeckFriction(fr.breakaway_torque[j], fr.coulomb_torque[j], fr.viscous[j], fr.breakaway_velocity[j])
        np.testing.assert_allclose(out[..., j], single.torque(batch[..., j:j + 1])[..., 0], rtol=1e-14)


def test_leg_yaml_ratios_are_fig4s():
    """leg.yaml applies Fig 4's ratios to each joint's torque scale: they must agree with exo_pin.paper."""
    r, p = leg_table()["friction_ratios"], FIG4_FRICTION
    assert r["coulomb"] == p["coulomb_fraction"] and r["breakaway"] == p["breakaway_fraction"]
    assert r["viscous_per_rad_s"] == pytest.approx(p["viscous_nm_s_per_rad"] / p["peak_torque_nm"], rel=1e-15)
    assert r["breakaway_velocity"] == p["breakaway_velocity_rad_s"]


def test_leg_parameters_follow_fig4_ratios():
    fr = leg_friction()
    np.testing.assert_allclose(fr.breakaway_torque / fr.coulomb_torque, 1.5)
    np.testing.assert_allclose(fr.viscous / fr.coulomb_torque, 0.5)
    assert fr.coulomb_torque[1] > fr.coulomb_torque[6]  # hip flexion's scale above the subtalar joint's


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="coulomb_torque"):
        StribeckFriction(1.0, -1.0, 0.0, 0.01)
    with pytest.raises(ValueError, match="breakaway_velocity: must be > 0"):
        StribeckFriction(1.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="viscous"):
        StribeckFriction(1.0, 1.0, math.nan, 0.01)


def test_figure4_png(tmp_path):
    assert inspect.signature(plot_figure4).parameters["sweep"].default == FIG4_FRICTION["sweep_rad_s"] == 100.0
    path = plot_figure4(tmp_path / "fig4.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000

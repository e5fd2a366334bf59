"""Anthropometry: hand computation from the paper's equations, Winter's fractions, the coefficient sets."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from exo_pin import COEFFICIENT_SETS, CoefficientSet, Subject, compute_anthropometry
from exo_pin.util.resources import coefficient_file

TABLE2_HEIGHTS_IN = (50, 55, 60, 70, 75)
TABLE2_WEIGHTS_LB = tuple(range(150, 251, 10))
WINTER_FRACTIONS = {"thigh": 0.100, "shank": 0.0465, "foot": 0.0145}  # Winter (2009) Table 4.1


def paper_by_hand(height_in: float, weight_lb: float) -> dict:
    """Eqs (15)-(35) as printed, in inches and pounds, with docs/paper-notes.md's readings:
    B_d a specific gravity, eqs (16)-(18) as offsets from B_d, eq (19) in consistent units."""
    H, W = height_in, weight_lb
    C = H * W ** (-1 / 3)
    Bd = 0.6905 + 0.0297 * C                                      # (15)
    dens = {"thigh": 1.035 + 0.814 * (Bd - 1), "shank": 1.065 + (Bd - 1), "foot": 1.071 + (Bd - 1)}  # (16)-(18)
    mass_kg = W * 0.45359237
    Bv = mass_kg / (Bd * 1000.0)                                  # (19), m^3
    vol = {"thigh": 0.0922 * Bv, "shank": 0.0464 * Bv, "foot": 0.0124 * Bv}      # (20)-(22)
    m = {s: vol[s] * dens[s] * 1000.0 for s in vol}                # (23)-(25), kg
    L = {s: k * H * 0.0254 for s, k in (("thigh", 0.245), ("shank", 0.285), ("foot", 0.152))}  # (26)-(28), m
    com = {"thigh": 0.41 * L["thigh"], "shank": 0.393 * L["shank"], "foot": 0.445 * L["foot"]}  # (30)-(32)
    I = {  # (33)-(35) onto link axes (x, y, z): the smallest radius on the long axis
        "thigh": [m["thigh"] * (k * L["thigh"]) ** 2 for k in (0.267, 0.267, 0.124)],
        "shank": [m["shank"] * (k * L["shank"]) ** 2 for k in (0.281, 0.275, 0.114)],
        "foot": [m["foot"] * (k * L["foot"]) ** 2 for k in (0.124, 0.245, 0.257)],
    }
    return {"Bd": Bd, "dens": dens, "m": m, "L": L, "com": com, "I": I, "ankle": 0.043 * H * 0.0254}


def test_default_subject_matches_hand_computation(subject):
    an = compute_anthropometry(subject)
    ref = paper_by_hand(70, 170)
    assert an.body_density == pytest.approx(ref["Bd"], rel=1e-12)
    assert 1.06 < an.body_density < 1.07  # a specific gravity, not lb/ft^3
    for seg in an.segments:
        assert seg.density == pytest.approx(ref["dens"][seg.name], rel=1e-12)
        assert seg.mass == pytest.approx(ref["m"][seg.name], rel=1e-12)
        assert seg.length == pytest.approx(ref["L"][seg.name], rel=1e-12)
        assert seg.com == pytest.approx(ref["com"][seg.name], rel=1e-12)
        np.testing.assert_allclose(seg.inertia, ref["I"][seg.name], rtol=1e-12)
    assert an.ankle_height == pytest.approx(ref["ankle"], rel=1e-12)
    # Spot values, hand-rounded: thigh 7.26 kg, shank 3.80 kg, foot 1.02 kg for 77.1 kg.
    assert (round(an.thigh.mass, 2), round(an.shank.mass, 2), round(an.foot.mass, 2)) == (7.26, 3.80, 1.02)


def test_urdf_inertials_are_the_anthropometry(robot):
    an = robot.anthropometry
    for seg in an.segments:
        inertia = robot.model.inertias[robot.model.getJointId({"thigh": "hip_rotation", "shank": "knee_rotation",
                                                               "foot": "ankle_inversion"}[seg.name])]
        assert inertia.mass == pytest.approx(seg.mass, rel=1e-14)
        np.testing.assert_allclose(np.diag(inertia.inertia), seg.inertia, rtol=1e-12)


@pytest.mark.parametrize("height_in", TABLE2_HEIGHTS_IN)
def test_paper_mass_fractions_within_25_percent_of_winter_over_table2(height_in):
    for weight_lb in TABLE2_WEIGHTS_LB:
        an = compute_anthropometry(Subject.from_imperial(height_in, weight_lb))
        for seg, frac in an.mass_fractions().items():
            assert abs(frac / WINTER_FRACTIONS[seg] - 1) < 0.25, (height_in, weight_lb, seg, frac)
        assert 0.9 < an.body_density < 1.15


def test_literal_density_reading_would_be_unphysiological():
    """Why the offset reading: eq (16) read literally gives a thigh denser than bone."""
    Bd = paper_by_hand(70, 170)["Bd"]
    literal = 1.035 + 0.814 * Bd
    assert literal > 1.8
    assert 0.0922 * literal / Bd > 0.16  # about 17 % of body mass


def test_winter_and_de_leva_sets_reproduce_their_tables(subject):
    winter = compute_anthropometry(subject, "winter")
    for seg, frac in winter.mass_fractions().items():
        assert frac == pytest.approx(WINTER_FRACTIONS[seg], rel=1e-12)
    assert winter.thigh.com / winter.thigh.length == pytest.approx(0.433)
    assert winter.shank.inertia[0] == pytest.approx(winter.shank.mass * (0.302 * winter.shank.length) ** 2)
    leva = compute_anthropometry(subject, "de_leva")
    assert leva.mass_fractions() == pytest.approx({"thigh": 0.1416, "shank": 0.0433, "foot": 0.0137}, rel=1e-12)
    assert leva.thigh.com / leva.thigh.length == pytest.approx(0.4095)
    assert leva.shank.com / leva.shank.length == pytest.approx(0.4459)


def test_every_coefficient_has_a_source():
    assert set(COEFFICIENT_SETS) == {"paper", "winter", "de_leva"}
    for name in COEFFICIENT_SETS:
        cset = CoefficientSet.load(name)
        coeffs = [cset.body_density_a, cset.body_density_b, cset.ankle_height_fraction, cset.subtalar_fraction]
        coeffs += [getattr(s, f) for s in cset.segments.values() for f in vars(s)]
        assert all(c.source.strip() for c in coeffs)


def test_custom_coefficient_file(tmp_path, subject):
    raw = yaml.safe_load(coefficient_file("paper").read_text())
    raw["segments"]["thigh"]["volume_fraction"]["value"] = 0.1
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(raw))
    mine = compute_anthropometry(subject, path)
    base = compute_anthropometry(subject)
    assert mine.thigh.mass == pytest.approx(base.thigh.mass * 0.1 / 0.0922, rel=1e-12)
    assert mine.shank == base.shank


def test_bad_coefficient_sets_are_refused(tmp_path, subject):
    with pytest.raises(ValueError, match="coefficients: unknown coefficient set 'nope'"):
        compute_anthropometry(subject, "nope")
    raw = yaml.safe_load(coefficient_file("paper").read_text())
    del raw["segments"]["foot"]["com_fraction"]
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ValueError, match="segments.foot.com_fraction"):
        compute_anthropometry(subject, path)
    raw = yaml.safe_load(coefficient_file("paper").read_text())
    raw["body_density"]["a"]["value"] = "heavy"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ValueError, match="body_density.a.value must be a finite number"):
        compute_anthropometry(subject, path)


def test_measured_lengths_replace_the_sets_fractions_and_nothing_else(tmp_path):
    from exo_pin.errors import ExoPinError
    from exo_pin.leg.anthropometry import with_lengths

    subject = Subject(height_m=1.8, mass_kg=72.6)
    path = with_lengths("winter", 1.8, tmp_path / "lab.yaml", {"thigh": 0.454, "shank": 0.425, "ankle_height": 0.0467},
                        "subject01.osim")
    lab, base = compute_anthropometry(subject, path), compute_anthropometry(subject, "winter")
    assert (lab.thigh.length, lab.shank.length, lab.ankle_height) == pytest.approx((0.454, 0.425, 0.0467), rel=1e-12)
    assert lab.foot.length == base.foot.length and lab.thigh.mass == pytest.approx(base.thigh.mass, rel=1e-12)
    assert lab.thigh.com / lab.thigh.length == pytest.approx(base.thigh.com / base.thigh.length, rel=1e-12)
    assert "subject01.osim" in lab.coefficients
    with pytest.raises(ExoPinError, match="no length 'femur'"):
        with_lengths("winter", 1.8, tmp_path / "x.yaml", {"femur": 0.4}, "x")

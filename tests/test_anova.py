"""ANOVA: known effects are detected, absent ones are not; our tables agree with scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import f_oneway

from exo_pin.anova import format_one_way, one_way, two_way


def test_one_way_detects_a_known_effect_and_agrees_with_scipy(rng):
    groups = [rng.normal(loc=mu, scale=1.0, size=500) for mu in (0.0, 0.0, 0.3, 0.0)]
    t = one_way(groups)
    ref = f_oneway(*groups)
    assert t["columns"]["F"] == pytest.approx(t["columns"]["MS"] / t["error"]["MS"], rel=1e-9)
    assert t["columns"]["F"] == pytest.approx(ref.statistic, rel=1e-9)
    assert t["columns"]["df"] == 3 and t["error"]["df"] == 1996 and t["total"]["df"] == 1999
    assert t["total"]["SS"] == pytest.approx(((np.concatenate(groups) - np.concatenate(groups).mean()) ** 2).sum())
    assert t["columns"]["p"] < 1e-6


def test_one_way_without_an_effect_does_not_detect_one():
    rng = np.random.default_rng(7)
    t = one_way([rng.normal(size=500) for _ in range(6)])
    assert t["columns"]["p"] > 0.05
    assert "| Columns |" in format_one_way(t, 1)


def test_two_way_separates_main_effect_from_interaction():
    rng = np.random.default_rng(3)
    A, B = np.repeat([0, 1, 2], 400), np.tile(np.repeat([0, 1], 200), 3)
    y = 0.5 * (A == 2) + rng.normal(size=A.size)  # an effect of A only
    t = two_way(y, A, B, ("height", "weight"))
    assert t["height"]["p"] < 1e-6
    assert t["weight"]["p"] > 0.01
    assert t["height x weight"]["p"] > 0.01
    assert t["height"]["df"] == 2 and t["weight"]["df"] == 1 and t["height x weight"]["df"] == 2
    y2 = y + 1.0 * ((A == 1) & (B == 1))  # now an interaction too
    assert two_way(y2, A, B)["height x weight"]["p"] < 1e-4


def test_one_way_refuses_degenerate_input():
    with pytest.raises(ValueError, match="at least two groups"):
        one_way([np.ones(5)])

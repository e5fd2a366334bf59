"""ANOVA: known effects are detected, absent ones are not; our tables agree with scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import f_oneway

from exo_pin.studies.anova import anova_report, format_one_way, one_way, summary_table, two_way, write_report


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


def synthetic_tables(n_joints: int = 2, n: int = 50) -> dict:
    """What anova_tables returns, from random errors instead of simulations (2 heights x 2 weights)."""
    rng = np.random.default_rng(11)
    heights, weights = [60.0, 70.0], [150.0, 200.0]
    errs = {(h, w): rng.normal(size=(n, n_joints)) for h in heights for w in weights}
    a = np.repeat([h for h, _ in errs], n)
    b = np.repeat([w for _, w in errs], n)
    return {"fixed_height_in": 70.0, "fixed_weight_lb": 150.0, "heights_in": heights, "weights_lb": weights,
            "samples_per_group": n,
            "table4_weight": [one_way([errs[(70.0, w)][:, j] for w in weights]) for j in range(n_joints)],
            "table5_height": [one_way([errs[(h, 150.0)][:, j] for h in heights]) for j in range(n_joints)],
            "two_way": [two_way(np.concatenate([e[:, j] for e in errs.values()]), a, b) for j in range(n_joints)],
            "group_max_abs_error_deg": {}}


def test_format_one_way_is_the_papers_layout():
    t = {"columns": {"SS": 1.73913e-67, "df": 5, "MS": 3.47826e-68, "F": 1.31794e-61, "p": 1.0},
         "error": {"SS": 0.0316700001, "df": 24000, "MS": 1.31957e-06}, "total": {"SS": 0.03167, "df": 24005}}
    assert format_one_way(t, 5).splitlines() == [
        "Joint 5:", "",
        "| Source | SS | df | MS | F | Prob>F |", "|---|---|---|---|---|---|",
        "| Columns | 1.73913e-67 | 5 | 3.47826e-68 | 1.31794e-61 | 1 |",
        "| Error | 0.03167 | 24000 | 1.31957e-06 | | |",
        "| Total | 0.03167 | 24005 | | | |",
    ]


def test_anova_report_has_every_table():
    t = synthetic_tables()
    text = anova_report(t, "pd_gravity", "sequential", 60.0)
    assert text.startswith("# ANOVA of the pd_gravity controller's tracking error (sequential, 60 deg/s)")
    assert "## Table 4: across weights 150, 200 lb at 70 in" in text
    assert "## Table 5: across heights 60, 70 in at 150 lb" in text
    assert text.count("| Columns |") == 4 and text.count("| height x weight |") == 2
    summary = summary_table(t).splitlines()
    assert len(summary) == 2 + 2 and summary[2].startswith("| 1 | ") and summary[0].count("|") == 12


def test_write_report_writes_what_it_returns(tmp_path):
    import json

    t = synthetic_tables()
    text = write_report(t, tmp_path / "a", "hybrid", "simultaneous", 100.0)
    assert (tmp_path / "a" / "anova.md").read_text() == text == anova_report(t, "hybrid", "simultaneous", 100.0)
    assert json.loads((tmp_path / "a" / "anova.json").read_text())["samples_per_group"] == 50

"""Robustness beyond the paper (exo_pin.studies.robustness): the movements, the scenarios and their models,
a run per scenario, and its two tables."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.leg.subject import HELD_OUT_SUBJECTS, Subject
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.motion.walking import leg_length_m, walking_motion
from exo_pin.studies.robustness import (
    COMPARE_MODES,
    ROBUSTNESS_SCENARIOS,
    Scenario,
    estimate_table,
    movement_trajectories,
    robustness_movements,
    robustness_table,
    run_robustness,
    scenario_robots,
)


def test_the_movements():
    assert COMPARE_MODES == ("sequential", "simultaneous", "walking")
    assert robustness_movements(("sequential", "simultaneous")) == ("simultaneous",)
    assert robustness_movements(COMPARE_MODES) == ("simultaneous", "walking_slow", "walking_fast")
    subject = Subject.from_imperial(60, 150)
    walks = movement_trajectories("walking", subject, control_rate_hz=500.0, walking_seconds=0.5)
    assert list(walks) == ["walking_slow", "walking_fast", "walking_cgm23_spont"]
    leg = leg_length_m(subject.height_m)
    for c in ("slow", "fast", "cgm23_spont"):
        np.testing.assert_array_equal(walks[f"walking_{c}"].q, walking_motion(c, 0.5, 500.0, leg).q)  # the subject's leg
    assert list(movement_trajectories("walking_fast", subject, walking_seconds=0.5)) == ["walking_fast"]
    seq = movement_trajectories("sequential", subject, speed_deg_s=80.0, control_rate_hz=200.0)
    np.testing.assert_array_equal(seq["sequential"].q, paper_motion("sequential", 80.0, 200.0).q)
    for bad in (0.0, -1.0, float("inf")):
        with pytest.raises(ExoPinError, match="^walking_seconds: must be positive"):
            movement_trajectories("walking", subject, walking_seconds=bad)


def test_the_scenarios_and_their_models():
    names = [sc.name for sc in ROBUSTNESS_SCENARIOS]
    assert names == ["nominal", "mass+20", "mass-20", "noise", "torque_limits", "subject_65_195", "subject_72_155"]
    by = {sc.name: sc for sc in ROBUSTNESS_SCENARIOS}
    assert by["nominal"].plant == {} and by["mass+20"].plant == {"mass_scale": 1.2} and by["mass-20"].plant == {"mass_scale": 0.8}
    assert by["torque_limits"].plant == {"torque_limit": True}
    assert [by[f"subject_{h:g}_{w:g}"].subject for h, w in HELD_OUT_SUBJECTS] == [Subject.from_imperial(h, w)
                                                                                 for h, w in HELD_OUT_SUBJECTS]
    again = Scenario("again", "the same subject", subject=by["subject_65_195"].subject)
    robots = scenario_robots(ROBUSTNESS_SCENARIOS + (again,))
    assert list(robots) == [Subject.from_imperial(h, w) for h, w in HELD_OUT_SUBJECTS]  # each once, in order
    assert all(r.subject == s and r.visual_model is None and r.is_exo_leg for s, r in robots.items())
    assert scenario_robots(ROBUSTNESS_SCENARIOS[:5]) == {}


def test_a_run_per_scenario_on_the_scenarios_models(robot):
    t = np.arange(101) / 1000.0
    q = 0.2 * np.sin(np.outer(t * 10, np.ones(7)))
    traj = Trajectory(t, q, 2.0 * np.cos(np.outer(t * 10, np.ones(7))), -20.0 * np.sin(np.outer(t * 10, np.ones(7))))
    held = Subject.from_imperial(65, 195)
    scenarios = (Scenario("plain", "", trajectory=traj), Scenario("heavy", "", {"mass_scale": 1.5}, trajectory=traj),
                 Scenario("held", "", subject=held, trajectory=traj))
    rob = run_robustness(robot, scenarios, controllers=("ctc",), progress=False, robots=scenario_robots(scenarios[2:]))
    assert list(rob) == ["plain", "heavy", "held"] and all(list(by) == ["ctc"] for by in rob.values())
    err = {k: max(by["ctc"]["max_abs_error_deg"]) for k, by in rob.items()}
    assert err["heavy"] > 10 * err["plain"]  # the plant changed, the controller's model did not
    assert rob["held"]["ctc"]["subject"] == pytest.approx({"height_m": held.height_m, "mass_kg": held.mass_kg})
    assert rob["plain"]["ctc"]["subject"] == pytest.approx({"height_m": robot.subject.height_m,
                                                            "mass_kg": robot.subject.mass_kg})
    with pytest.raises(ExoPinError, match="^mode: the robustness study runs one movement; name walking_slow or walking_fast$"):
        run_robustness(robot, scenarios, mode="walking", progress=False)


def test_the_tables_read_the_worst_joint_or_when_it_diverged():
    rob = {"nominal": {"ctc": {"max_abs_error_deg": [0.1, 0.3], "diverged": False, "duration_s": 2.0},
                       "adaptive": {"max_abs_error_deg": [0.2, 0.1], "diverged": True, "duration_s": 0.123,
                                    "parameter_error": {"initial": 0.2, "final": 0.05, "max": 0.25},
                                    "estimate_physically_consistent": True}},
           "heavy": {"ctc": {"max_abs_error_deg": [1.5, 0.5], "diverged": False, "duration_s": 2.0},
                     "adaptive": {"max_abs_error_deg": [0.4, 0.2], "diverged": False, "duration_s": 2.0}}}
    assert robustness_table(rob).splitlines() == ["| scenario | ctc | adaptive |", "|---|---|---|",
                                                  "| nominal | 0.3 | diverged at 0.123 s |", "| heavy | 1.5 | 0.4 |"]
    assert estimate_table(rob).splitlines() == [
        "| scenario | initial | final | largest | physically consistent | diverged |", "|---|---|---|---|---|---|",
        "| nominal | 0.2 | 0.05 | 0.25 | yes | diverged at 0.123 s |"]  # heavy has no estimate: no row
    assert estimate_table(rob, controller="ctc") is None

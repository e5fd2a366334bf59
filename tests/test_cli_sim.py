"""`exo-pin track` and `exo-pin generate` from the shell."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from exo_pin.leg.model import load_subject
from exo_pin.leg.subject import Subject
from exo_pin.motion.files import write_csv
from exo_pin.motion.movements import random_motion
from exo_pin.sampling import Sampling


def run(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "exo_pin.cli", *args], capture_output=True, text=True, timeout=timeout)


# hybrid: the shipped network (paper grid only) on a gait-family motion, outside its training: the PD carries it
@pytest.mark.parametrize(("controller", "bound_deg", "columns"), [("ctc", 0.5, 22), ("hybrid", 5.0, 36)])
def test_track_a_csv(tmp_path, controller, bound_deg, columns):
    path = write_csv(random_motion(1, 1.0, rate_hz=200.0), tmp_path / "walk.csv", derivatives=False)
    res = run("track", "--controller", controller, "--trajectory", str(path), "--height-in", "66", "--weight-lb", "185",
              "--output", str(tmp_path / "run"))
    assert res.returncode == 0, res.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["controller"] == controller and not m["diverged"] and m["control_rate_hz"] == 1000.0
    assert m["subject"]["height_m"] == pytest.approx(66 * 0.0254)
    assert max(m["max_abs_error_deg"]) < bound_deg
    data = np.loadtxt(tmp_path / "run" / "timeseries.csv", delimiter=",", skiprows=1)
    assert data.shape == (1001, columns)


def test_track_builtin_motion_and_options(tmp_path):
    res = run("track", "--controller", "pd_gravity", "--trajectory", "paper:simultaneous:100", "--control-rate", "500",
              "--mass-scale", "1.1", "--torque-limits", "--output", str(tmp_path / "r"))
    assert res.returncode == 0, res.stderr
    assert "hip gimbal singularity" in res.stderr  # hip flexion to 120 deg passes the gimbal at 90 deg
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert m["scheme"] == "implicit" and m["control_rate_hz"] == 500.0
    header = (tmp_path / "r" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[-14:] == [f"tau_ff{j}" for j in range(1, 8)] + [f"tau_fb{j}" for j in range(1, 8)]


def test_track_refuses_an_explicit_step_that_would_blow_up(tmp_path):
    """CTC with the comparison's gains (3000/m_j on the foot) is stiff: explicit integration at 1 kHz is refused."""
    res = run("track", "--controller", "ctc", "--trajectory", "paper:simultaneous:100", "--scheme", "explicit",
              "--output", str(tmp_path / "r"))
    assert res.returncode == 2 and "use scheme='implicit'" in res.stderr


def test_track_warns_of_an_unstable_sampled_rate(tmp_path):
    res = run("track", "--controller", "pd", "--trajectory", "paper:simultaneous:100", "--scheme", "zoh",
              "--output", str(tmp_path / "zoh"))
    assert "unstable at 1000 Hz" in res.stderr and "the coupled leg needs at least" in res.stderr
    assert res.returncode == 1 and json.loads((tmp_path / "zoh" / "metrics.json").read_text())["diverged"]


def test_compare_writes_tables_figures_and_report(tmp_path):
    out = tmp_path / "report"
    res = run("compare", "--controllers", "hybrid,ctc,pd_gravity", "--modes", "simultaneous", "--speed", "100",
              "--no-robustness", "--no-progress", "--output", str(out))
    assert res.returncode == 0, res.stderr
    assert "paper (Table 7)" in res.stdout and "| hybrid | ours |" in res.stdout
    report = (out / "report.md").read_text()
    for needle in ("Table 7", "RMS tracking error", "Peak absolute torque", "lowest stable rate", "fig16_hybrid_torque_split"):
        assert needle in report
    for f in ("fig14_hybrid_tracking_simultaneous.png", "fig15_hybrid_error_simultaneous.png",
              "fig16_hybrid_torque_split_simultaneous.png", "fig22_tracking_simultaneous.png", "fig23_torques_hybrid.png",
              "fig24_torques_ctc.png", "torques_pd_gravity.png"):
        assert (out / f).stat().st_size > 10_000, f
    summary = json.loads((out / "results.json").read_text())
    hyb = summary["runs"]["simultaneous"]["hybrid"]
    assert not hyb["diverged"] and hyb["mean_tick_us"] > 0
    assert (out / "runs" / "simultaneous" / "ctc" / "timeseries.csv").exists()


def test_compare_robustness_with_a_trajectory_file(tmp_path):
    from exo_pin.motion.files import read_csv
    from exo_pin.studies.robustness import Scenario, robustness_table, run_robustness

    path = write_csv(random_motion(4, 0.5, rate_hz=100.0), tmp_path / "walk.csv", derivatives=False)
    scenarios = (Scenario("mass+20", "", {"mass_scale": 1.2}), Scenario("walk", "", trajectory=read_csv(path)))
    rob = run_robustness(load_subject(geometry=False), scenarios, controllers=("ctc", "pd"), speed_deg_s=100.0,
                         progress=False)
    assert set(rob) == {"mass+20", "walk"} and set(rob["walk"]) == {"ctc", "pd"}
    assert rob["walk"]["ctc"]["duration_s"] == pytest.approx(0.5)
    # a heavier plant hurts PD without a model more than CTC with one
    assert max(rob["mass+20"]["pd"]["max_abs_error_deg"]) > max(rob["mass+20"]["ctc"]["max_abs_error_deg"])
    assert "| mass+20 |" in robustness_table(rob)


def test_robustness_on_walking_reports_divergence_with_its_time(monkeypatch):
    """Walking robustness rows, scaled to each scenario's subject, with the adaptive estimate's
    table; a diverged entry is reported with its time, never as a number. The models come from
    the caller: the study renders none of its own."""
    import exo_pin.studies.robustness as robustness
    from exo_pin.studies.robustness import Scenario, estimate_table, robustness_table, run_robustness, scenario_robots

    scenarios = (Scenario("mass+20", "", {"mass_scale": 1.2}),
                 Scenario("subject_72_155", "", subject=Subject.from_imperial(72, 155)))
    robot, robots = load_subject(geometry=False), scenario_robots(scenarios)
    monkeypatch.setattr(robustness, "load_subject", lambda *a, **k: pytest.fail("a model rendered again"))
    rob = run_robustness(robot, scenarios, controllers=("adaptive", "smc"), mode="walking_fast", walking_seconds=0.6,
                         progress=False, robots=robots)
    assert rob["mass+20"]["adaptive"]["duration_s"] == pytest.approx(0.6)
    assert rob["subject_72_155"]["smc"]["subject"]["height_m"] == pytest.approx(72 * 0.0254)
    assert max(rob["mass+20"]["smc"]["max_abs_error_deg"]) < 2.0
    est = estimate_table(rob)
    assert est is not None and "| mass+20 |" in est and "yes" in est
    table = robustness_table({"x": {"pd": {"diverged": True, "duration_s": 0.25, "max_abs_error_deg": [99.0] * 7}}})
    assert "diverged at 0.25 s" in table and "99" not in table
    with pytest.raises(ValueError, match="walking_slow or walking_fast"):
        run_robustness(robot, scenarios, controllers=("ctc",), mode="walking", progress=False)


def test_the_robustness_scenarios_hold_the_held_out_subjects():
    from exo_pin.dataset.evalsets import HELD_OUT_SUBJECTS as EVALSETS_SUBJECTS
    from exo_pin.leg.subject import HELD_OUT_SUBJECTS
    from exo_pin.studies.robustness import ROBUSTNESS_SCENARIOS

    assert EVALSETS_SUBJECTS is HELD_OUT_SUBJECTS  # one definition
    held = [sc for sc in ROBUSTNESS_SCENARIOS if sc.subject is not None]
    assert [sc.name for sc in held] == ["subject_65_195", "subject_72_155"]
    assert [sc.subject for sc in held] == [Subject.from_imperial(h, w) for h, w in HELD_OUT_SUBJECTS]


def test_the_comparison_study_renders_each_subject_once(monkeypatch, tmp_path):
    """The study takes the subject's model and renders only the held-out subjects', once for every movement."""
    import exo_pin.studies.robustness as robustness
    from exo_pin.studies.compare import comparison_study

    rendered = []
    render = robustness.load_subject
    monkeypatch.setattr(robustness, "load_subject", lambda s, *a, **k: rendered.append(s) or render(s, *a, **k))
    study = comparison_study(load_subject(geometry=False), tmp_path / "c", ("pd",), ("simultaneous", "walking"),
                             sampling=Sampling(200.0), walking_seconds=0.2, plots=False, progress=False)
    assert rendered == [sc.subject for sc in robustness.ROBUSTNESS_SCENARIOS if sc.subject]
    assert set(study.robustness) == {"simultaneous", "walking_slow", "walking_fast"} and not study.diverged
    settings = json.loads((tmp_path / "c" / "results.json").read_text())["settings"]
    assert settings["network"] is None and settings["walking_seconds"] == 0.2 and study.report.is_file()


def test_anova_from_the_command_line(tmp_path):
    res = run("anova", "--heights-in", "60,70", "--weights-lb", "150,200", "--speed", "100", "--controller", "pd_gravity",
              "--no-progress", "--output", str(tmp_path / "a"))
    assert res.returncode == 0, res.stderr
    md = (tmp_path / "a" / "anova.md").read_text()
    assert md.count("| Columns |") == 14 and md.count("| height x weight |") == 7
    t = json.loads((tmp_path / "a" / "anova.json").read_text())
    assert t["table4_weight"][0]["columns"]["df"] == 1 and t["samples_per_group"] == 6283


@pytest.mark.parametrize(("command", "args", "needle"), [
    ("compare", ["--controllers", "hybrid,foo"], "--controllers: unknown foo"),
    ("compare", ["--speed", "-5"], "argument --speed: expected a positive finite number, got '-5'"),
    ("anova", ["--heights-in", "70"], "need at least two levels"),
    ("anova", ["--heights-in", "10,70"], "outside the validity"),
])
def test_compare_and_anova_bad_input(tmp_path, command, args, needle):
    res = run(command, *args, "--output", str(tmp_path / "x"))
    assert res.returncode == 2 and needle in res.stderr and len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--controller", "magic", "--trajectory", "paper:sequential:10"], "invalid choice: 'magic'"),
        (["--controller", "ctc", "--trajectory", "paper:zigzag:10"], "--trajectory: unknown mode 'zigzag'"),
        (["--controller", "ctc", "--trajectory", "nope.csv"], "nope.csv: cannot read"),
    ],
)
def test_track_bad_input(tmp_path, args, needle):
    res = run("track", *args, "--output", str(tmp_path / "x"))
    assert res.returncode == 2 and needle in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_track_refuses_a_malformed_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q1,q2,q3,q4,q5,q6,q7\n0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,0\n0.3,0,0,0,0,0,0,0\n"
                   "0.4,0,0,0,0,0,0,0\n0.5,0,0,0,0,0,0,0\n")
    res = run("track", "--controller", "ctc", "--trajectory", str(bad), "--output", str(tmp_path / "x"))
    assert res.returncode == 2 and "bad.csv: row 4, column t" in res.stderr


def test_generate_small_grid(tmp_path):
    out = tmp_path / "g.zarr"
    res = run("generate", "--speeds-deg-s", "100", "--heights-in", "60,70", "--weights-lb", "150",
              "--modes", "simultaneous", "--gait-motions", "1", "--gait-duration", "0.5", "--output", str(out))
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout[:res.stdout.index("\n}\n") + 2])
    assert summary["complete"] and summary["runs"] == 4
    assert "| q1_d |" in res.stdout and "generate" in res.stderr
    again = run("generate", "--speeds-deg-s", "100", "--heights-in", "60,70", "--weights-lb", "150",
                "--modes", "simultaneous", "--gait-motions", "1", "--gait-duration", "0.5", "--output", str(out))
    assert again.returncode == 0 and json.loads(again.stdout[:again.stdout.index("\n}\n") + 2])["rows_computed"] == 0


def test_generate_bad_input(tmp_path):
    res = run("generate", "--modes", "zigzag", "--output", str(tmp_path / "x.zarr"))
    assert res.returncode == 2 and "modes: unknown mode" in res.stderr
    res = run("generate", "--speeds-deg-s", "fast", "--output", str(tmp_path / "x.zarr"))
    assert res.returncode == 2 and "expected comma-separated numbers" in res.stderr


def test_train_lm_and_adam_from_the_command_line(tmp_path):
    data = tmp_path / "d.zarr"
    assert run("generate", "--speeds-deg-s", "100", "--heights-in", "60,70", "--weights-lb", "150",
               "--modes", "simultaneous", "--output", str(data), "--no-progress").returncode == 0
    res = run("train", "--data", str(data), "--output", str(tmp_path / "lm"), "--epochs", "3", "--lm-samples", "500",
              "--eval", f"again={data}", "--no-progress")
    assert res.returncode == 0, res.stderr
    metrics = json.loads((tmp_path / "lm" / "metrics.json").read_text())
    assert set(metrics) == {"test", "again"} and set(metrics["test"]["nmse"]) == {f"tau{j}" for j in range(1, 8)}
    assert (tmp_path / "lm" / "curves.png").stat().st_size > 10_000
    from exo_pin.networks.checkpoint import resolve

    meta = resolve(tmp_path / "lm").metadata
    assert meta["options"]["optimizer"] == "lm" and len(meta["history"]["val"]) >= 2
    assert meta["history"]["train"][-1] < meta["history"]["train"][0]
    res = run("train", "--data", str(data), "--output", str(tmp_path / "adam"), "--optimizer", "adam",
              "--epochs", "2", "--no-progress")
    assert res.returncode == 0, res.stderr
    again = run("train", "--data", str(data), "--output", str(tmp_path / "ft"), "--init", str(tmp_path / "lm"),
                "--epochs", "2", "--lm-samples", "500", "--no-progress")
    assert again.returncode == 0, again.stderr
    meta2 = resolve(tmp_path / "ft").metadata
    # Continuing from the checkpoint starts where it ended, not from scratch.
    assert meta2["history"]["val"][0] == pytest.approx(min(meta["history"]["val"]), rel=0.05)
    bad = run("train", "--data", str(data), "--output", str(tmp_path / "x"), "--eval", "nonsense")
    assert bad.returncode == 2 and "--eval: expected NAME=STORE.zarr" in bad.stderr


def test_shipped_networks_and_clear_errors(monkeypatch, tmp_path):
    from functools import lru_cache

    from exo_pin.errors import CheckpointError
    from exo_pin.networks import checkpoint as network
    from exo_pin.networks.checkpoint import resolve

    assert resolve("paper").n_parameters() == 973
    assert resolve("wide").hidden == (128, 128)
    with pytest.raises(CheckpointError, match="'huge' is neither a shipped network"):
        resolve("huge")
    with pytest.raises(CheckpointError, match="neither a shipped network"):
        resolve(str(tmp_path / "none"))
    monkeypatch.setattr(network, "PRETRAINED_DIR", tmp_path)
    monkeypatch.setattr(network, "_shipped", lru_cache(network._shipped.__wrapped__))  # none loaded yet, none kept
    with pytest.raises(CheckpointError, match="does not ship the 'wide' network"):
        resolve("wide")


# --- track --limits: a reference outside the range of motion -------------------------------------

def ankle_past_its_limit(path, past_deg=14.0):
    """0.4 s at 1000 Hz: the ankle's dorsiflexion rises to ``past_deg`` above its upper limit and back."""
    import math

    from exo_pin.motion.trajectory import Trajectory
    from exo_pin.util.resources import JOINT_NAMES, rom_limits

    j = JOINT_NAMES.index("ankle_dorsiflexion")
    hi = rom_limits()[1][j]
    t = np.arange(401) / 1000.0
    w, amp = math.pi / 0.4, hi + math.radians(past_deg)
    q, qd, qdd = np.zeros((t.size, 7)), np.zeros((t.size, 7)), np.zeros((t.size, 7))
    q[:, 3] = 0.3  # knee flexed, inside its 0 .. 135 deg
    q[:, j], qd[:, j], qdd[:, j] = amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)
    return write_csv(Trajectory(t, q, qd, qdd), path), j


@pytest.mark.parametrize("option", [[], ["--limits", "refuse"]])
def test_track_refuses_a_reference_far_outside_by_default(tmp_path, option):
    path, j = ankle_past_its_limit(tmp_path / "ankle.csv")
    res = run("track", "--controller", "ctc", "--trajectory", str(path), *option, "--output", str(tmp_path / "x"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert f"ankle.csv: row 140, column q{j + 1}: 0.5244 rad is far outside the joint limits" in res.stderr
    assert not (tmp_path / "x" / "metrics.json").exists()


def test_track_limits_warn_tracks_the_reference_as_given(tmp_path):
    import math

    from exo_pin.util.resources import rom_limits

    path, j = ankle_past_its_limit(tmp_path / "ankle.csv")
    res = run("track", "--controller", "ctc", "--trajectory", str(path), "--limits", "warn", "--output", str(tmp_path / "w"))
    assert res.returncode == 0, res.stderr
    warnings = [line for line in res.stderr.splitlines() if line.startswith("exo-pin: warning:")]
    assert len(warnings) == 1  # one joint outside, one line
    assert f"q{j + 1} (ankle_dorsiflexion" in warnings[0] and "14.00 deg beyond its upper limit" in warnings[0]
    m = json.loads((tmp_path / "w" / "metrics.json").read_text())
    assert m["controller"] == "ctc" and not m["diverged"] and len(m["max_abs_error_deg"]) == 7
    lim = m["reference_limits"]
    assert lim["mode"] == "warn" and set(lim["joints"]) == {f"q{j + 1}"}
    entry = lim["joints"][f"q{j + 1}"]
    assert entry["name"] == "ankle_dorsiflexion" and entry["max_excess_deg"] == pytest.approx(14.0)
    assert entry["upper_deg"] == pytest.approx(20.0) and 0.2 < entry["duration_s"] < 0.3
    data = np.loadtxt(tmp_path / "w" / "timeseries.csv", delimiter=",", skiprows=1)
    assert math.degrees(data[:, 1 + j].max() - rom_limits()[1][j]) == pytest.approx(14.0, abs=0.01)  # not clipped


@pytest.mark.parametrize("derivatives", [True, False])  # False: velocities from read_csv's spline, clipped after it
def test_track_limits_clip_saturates_the_reference_inside(tmp_path, derivatives):
    from exo_pin.motion.files import read_csv
    from exo_pin.util.resources import rom_limits

    path, j = ankle_past_its_limit(tmp_path / "ankle.csv")
    if not derivatives:
        path = write_csv(read_csv(path, limits_margin_rad=None), tmp_path / "pos.csv", derivatives=False)
    res = run("track", "--controller", "ctc", "--trajectory", str(path), "--limits", "clip", "--output", str(tmp_path / "c"))
    assert res.returncode == 0, res.stderr
    said = [line for line in res.stderr.splitlines() if "--limits clip" in line]
    assert len(said) == 1 and f"q{j + 1} (ankle_dorsiflexion" in said[0] and "cut by up to 14.00 deg" in said[0]
    m = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert {"controller", "subject", "max_abs_error_deg", "rms_error_deg", "peak_abs_torque_nm", "mean_tick_us",
            "diverged", "message"} <= set(m) and not m["diverged"]
    lim = m["reference_limits"]
    assert lim["mode"] == "clip" and set(lim["joints"]) == {f"q{j + 1}"} and lim["margin_deg"] == pytest.approx(2.0)
    entry = lim["joints"][f"q{j + 1}"]
    assert entry["max_cut_deg"] == pytest.approx(14.0, abs=0.01) and 0.2 < entry["fraction"] < 0.8
    assert entry["samples"] > 0 and 0.2 < entry["duration_s"] < 0.3
    lo, hi = rom_limits()
    q_ref = np.loadtxt(tmp_path / "c" / "timeseries.csv", delimiter=",", skiprows=1)[:, 1:8]
    assert np.all(q_ref >= lo - 1e-9) and np.all(q_ref <= hi + 1e-9)  # 1e-9: the file's 10 digits
    assert q_ref[:, j].max() > hi[j] - 1e-4  # saturated at the limit, not short of it
    assert max(m["max_abs_error_deg"]) < 0.5  # the smooth reference is tracked


def test_track_limits_bad_value(tmp_path):
    res = run("track", "--controller", "ctc", "--trajectory", "paper:sequential:100", "--limits", "bogus",
              "--output", str(tmp_path / "x"))
    assert res.returncode == 2 and "argument --limits: invalid choice: 'bogus'" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("mode", ["refuse", "clip", "warn"])
def test_track_limits_on_a_builtin_motion_inside_the_range(tmp_path, mode):
    res = run("track", "--controller", "ctc", "--trajectory", "gait:1:0.3", "--limits", mode, "--control-rate", "500",
              "--output", str(tmp_path / "g"))
    assert res.returncode == 0, res.stderr
    assert "--limits" not in res.stderr and "beyond" not in res.stderr  # nothing outside, nothing said
    lim = json.loads((tmp_path / "g" / "metrics.json").read_text())["reference_limits"]
    assert lim["mode"] == mode and lim["joints"] == {}

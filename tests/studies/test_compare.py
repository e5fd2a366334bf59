"""The controller comparison (exo_pin.studies.compare): every controller on the same plant and motion, the
tables beside the paper's, the study's report and its divergence flag."""

from __future__ import annotations

import json

import numpy as np
import pytest

from exo_pin.controllers import ComputedTorque, make_controller
from exo_pin.paper import TABLE6
from exo_pin.sampling import Sampling
from exo_pin.sim.simulator import Plant, simulate
from exo_pin.studies.compare import ComparisonStudy, comparison_study, max_error_table, metric_table
from exo_pin.studies.robustness import movement_trajectories
from exo_pin.util.report import fmt


@pytest.fixture(scope="module")
def study(robot, tmp_path_factory):
    """The whole study on two controllers and 0.2 s of each walking class (no robustness, no figures)."""
    return comparison_study(robot, tmp_path_factory.mktemp("compare"), controllers=("ctc", "pd"), modes=("walking",),
                            walking_seconds=0.2, robustness=False, plots=False, progress=False)


def test_every_controller_runs_on_the_same_plant_and_motion(study, robot):
    assert isinstance(study, ComparisonStudy) and study.robustness is None and not study.diverged
    assert list(study.results) == ["walking_slow", "walking_fast", "walking_cgm23_spont"]
    assert all(list(by) == ["ctc", "pd"] for by in study.results.values())
    traj = movement_trajectories("walking_fast", robot.subject, walking_seconds=0.2)["walking_fast"]
    alone = simulate(make_controller("pd", robot), Plant(robot), traj)  # the same run outside the study
    np.testing.assert_array_equal(study.results["walking_fast"]["pd"].q, alone.q)
    assert study.results["walking_fast"]["ctc"].controller == "ctc" and study.results["walking_fast"]["pd"].t[-1] == 0.2
    assert study.stability["kp"] == 3000.0 and len(study.stability["joints"]) == 7


def test_the_report_holds_the_settings_tables_and_stability(study):
    report = study.report.read_text()
    assert study.report.name == "report.md"
    assert "walking_seconds = 0.2" in report and "network = None" in report  # no hybrid: no network
    assert "## Walking slow movement (normative walking, not in the paper)" in report
    assert "## Walking fast movement" in report and "## Stability of the hybrid's PD" in report
    assert max_error_table(study.results["walking_slow"], "walking_slow") in report


def test_max_error_table_puts_ours_beside_the_papers(study):
    results = study.results["walking_slow"]
    lines = max_error_table(results, "sequential").splitlines()  # as if it were Table 6's movement
    assert lines[0] == "| controller | source | joint 1 | joint 2 | joint 3 | joint 4 | joint 5 | joint 6 | joint 7 |"
    ours = results["ctc"].metrics()["max_abs_error_deg"]
    assert lines[2] == "| ctc | ours | " + " | ".join(fmt(x) for x in ours) + " |"
    assert lines[3] == "| | paper (Table 6) | " + " | ".join(fmt(x) for x in TABLE6["ctc"]) + " |"
    assert lines[4].startswith("| pd | ours | ") and len(lines) == 5  # pd is not in the paper's tables
    assert "paper" not in max_error_table(results, "walking_slow")  # walking: ours only


def test_metric_table_and_a_diverged_run(study, robot):
    results = study.results["walking_fast"]
    table = metric_table(results, "rms_error_deg", extra=("mean_tick_us",)).splitlines()
    assert table[0].endswith("| joint 7 | mean_tick_us |") and len(table) == 4
    assert table[3] == "| pd | " + " | ".join(fmt(x) for x in results["pd"].metrics()["rms_error_deg"]) + \
        f" | {fmt(results['pd'].metrics()['mean_tick_us'])} |"
    traj = movement_trajectories("walking_fast", robot.subject, walking_seconds=0.02)["walking_fast"]
    far = simulate(ComputedTorque(robot), Plant(robot), traj, q0=traj.q[0] - 0.1, runaway_error_rad=0.05)
    assert far.diverged
    assert "| ctc (diverged) | ours |" in max_error_table({"ctc": far}, "walking_fast")
    assert ComparisonStudy({"walking_fast": {"ctc": far}}, None, {}, study.report).diverged


def test_a_digital_comparison_reports_its_setting_designs_and_velocity_estimates(tmp_path):
    from exo_pin.leg.model import load_subject
    from exo_pin.sampling import DigitalLoop
    from exo_pin.studies.compare import comparison_study

    robot = load_subject(geometry=False, actuators="default")
    study = comparison_study(robot, tmp_path / "rep", controllers=("ctc", "pd_gravity"), modes=("walking",),
                             walking_seconds=0.6, sampling=Sampling(digital=DigitalLoop()), robustness=False, progress=False)
    assert not study.diverged
    text = study.report.read_text()
    assert "### The digital loop" in text and "GM / PM light" in text
    assert (tmp_path / "rep" / "velocity_estimate_walking_fast.png").stat().st_size > 10_000
    settings = json.loads((tmp_path / "rep" / "results.json").read_text())["settings"]
    assert settings["digital"]["delay_ticks"] == 1 and settings["actuators"]["name"] == "default"
    for by in study.results.values():
        for r in by.values():
            assert r.digital is not None and r.v_est is not None


# ---------------------------------------------------------------- issue 33: a comparison replaces the earlier one whole
def _tree(folder) -> dict:
    """Every file under ``folder`` (its bytes) and folder, hidden ones included."""
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"dir" for p in sorted(folder.rglob("*"))}


def _subject(folder) -> str:
    return json.loads((folder / "results.json").read_text())["settings"]["subject"]


def test_an_interrupted_report_leaves_the_earlier_comparison_whole(study, tmp_path, monkeypatch):
    from exo_pin.sim.results import SimResult
    from exo_pin.studies.compare import write_report

    out = tmp_path / "cmp"
    write_report(study.results, out, settings={"subject": "earlier"}, plots=False)
    summary = json.loads((out / "results.json").read_text())
    summary["figures"] = ["fig14_old.png"]  # an earlier comparison's figure: replaced with it
    (out / "results.json").write_text(json.dumps(summary))
    (out / "fig14_old.png").write_bytes(b"old figure")
    (out / "notes.txt").write_text("the user's")
    before = _tree(out)
    real, calls = SimResult.write, []

    def interrupted(self, output, extra=None):
        calls.append(output)
        if len(calls) == 3:
            raise KeyboardInterrupt  # Ctrl-C while the third run is written
        return real(self, output, extra)

    monkeypatch.setattr(SimResult, "write", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_report(study.results, out, settings={"subject": "later"}, plots=False)
    assert _tree(out) == before and len(calls) == 3
    monkeypatch.setattr(SimResult, "write", real)
    assert write_report(study.results, out, settings={"subject": "later"}, plots=False) == out / "report.md"
    assert _subject(out) == "later" and "Settings: subject = later." in (out / "report.md").read_text()
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "report.md", "results.json", "runs"]


def test_a_compare_killed_midway_leaves_one_comparison_never_a_mix(tmp_path):
    """SIGKILL while the runs are written: the folder holds the earlier subject's comparison whole (or, if the kill
    came late, the new one whole); the next compare sweeps what the killed one left."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from exo_pin.cli import main

    out = tmp_path / "cmp"
    args = ["compare", "--controllers", "ctc,pd", "--modes", "walking", "--walking-seconds", "2", "--no-robustness",
            "--no-plots", "--no-progress", "--output", str(out)]
    assert main([*args, "--height-in", "60"]) == 0
    (out / "notes.txt").write_text("the user's")
    earlier = _tree(out)
    proc = subprocess.Popen([sys.executable, "-m", "exo_pin.cli", *args, "--height-in", "75"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline, stage = time.monotonic() + 240, None
        while proc.poll() is None and time.monotonic() < deadline:
            stage = next((p for p in out.iterdir() if p.name.startswith(".comparison.") and p.name.endswith(".tmp")),
                         None)
            if stage is not None and any(stage.rglob("timeseries.csv")):
                os.kill(proc.pid, signal.SIGKILL)
                break
            time.sleep(0.002)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    now = {k: v for k, v in _tree(out).items() if not k.startswith(".comparison.")}
    if proc.returncode == -signal.SIGKILL:
        assert now == earlier  # the earlier comparison, whole, and the user's file
        assert _subject(out).startswith("1.524 m")  # 60 in
    else:  # the kill came after the move into place: the new one, whole
        assert proc.returncode == 0 and "1.905 m" in _subject(out)
    assert main([*args, "--height-in", "75"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "report.md", "results.json", "runs"]
    assert _subject(out).startswith("1.905 m")
    heights = [json.loads(m.read_text())["subject"]["height_m"] for m in (out / "runs").rglob("metrics.json")]
    assert len(heights) == 6 and heights == pytest.approx([1.905] * 6)

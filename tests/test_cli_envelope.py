"""`exo-pin track --envelope` and `compare --envelope`: a reference's own inverse dynamics against the drives, refused
before any simulation, warned of, or run into saturation; ignored without drives."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

FAST = "random:1:0.2"
"""The random gait motion's first 0.2 s: up to 201 N m at the hip of a 110 N m drive (hip adduction, flexion and
rotation beyond), short enough that the saturated loop still follows."""
QUICK = ("--controller", "ctc", "--trajectory", FAST, "--control-rate", "200")


def run(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "exo_pin.cli", *args], capture_output=True, text=True, timeout=timeout)


def envelope_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "--envelope" in line]


def test_track_envelope_refuse_is_one_line_before_any_simulation(tmp_path):
    res = run("track", *QUICK, "--actuators", "default", "--envelope", "refuse", "-o", str(tmp_path / "r"))
    assert res.returncode == 2 and res.stdout == ""
    (line,) = res.stderr.splitlines()
    assert line.startswith(f"exo-pin: error: --envelope: --trajectory {FAST} asks more than the default drives deliver: "
                           "hip_flexion needs up to ")
    assert "of a drive of 110 N m peak; beyond its torque-speed envelope for" in line and "from t = " in line
    assert "2 more joints beyond: hip_adduction, hip_rotation" in line and "--envelope warn or run" in line
    assert not (tmp_path / "r").exists()


def test_track_envelope_warn_is_the_default_one_line_per_joint_then_runs(tmp_path):
    res = run("track", *QUICK, "--digital", "-o", str(tmp_path / "w"))
    assert res.returncode == 0, res.stderr
    lines = envelope_lines(res.stderr)
    assert [line.split(": ")[4].split()[0] for line in lines] == ["hip_adduction", "hip_flexion", "hip_rotation"]
    assert all(line.startswith(f"exo-pin: warning: --envelope: --trajectory {FAST}: ") and
               line.endswith("tracked into saturation (--envelope warn)") for line in lines)
    rec = json.loads((tmp_path / "w" / "metrics.json").read_text())["reference_envelope"]
    assert rec["mode"] == "warn" and rec["checked"] and rec["actuators"] == "default"
    assert rec["exceeding"] == ["hip_adduction", "hip_flexion", "hip_rotation"]
    hip = rec["joints"]["hip_flexion"]
    assert hip["envelope_exceeded"] and hip["peak_abs_torque_nm"] > 200 and hip["peak_torque_nm"] == 110.0
    assert not rec["joints"]["ankle_inversion"]["exceeds"] and rec["joints"]["ankle_inversion"]["envelope_first_s"] is None


def test_track_envelope_run_is_silent_and_recorded(tmp_path):
    res = run("track", *QUICK, "--actuators", "default", "--envelope", "run", "-o", str(tmp_path / "s"))
    assert res.returncode == 0, res.stderr
    assert envelope_lines(res.stderr) == [] and "N m" not in res.stderr
    rec = json.loads((tmp_path / "s" / "metrics.json").read_text())["reference_envelope"]
    assert rec["mode"] == "run" and rec["exceeding"] == ["hip_adduction", "hip_flexion", "hip_rotation"]


def test_track_without_drives_has_nothing_to_check(tmp_path):
    res = run("track", *QUICK, "--actuators", "none", "--envelope", "refuse", "-o", str(tmp_path / "n"))
    assert res.returncode == 0, res.stderr
    assert envelope_lines(res.stderr) == []
    rec = json.loads((tmp_path / "n" / "metrics.json").read_text())["reference_envelope"]
    assert rec == {"mode": "refuse", "checked": False,
                   "reason": "no actuator set (--actuators none): the paper's ideal torque sources have no envelope"}


def test_track_envelope_bad_value():
    res = run("track", *QUICK, "--envelope", "clip", "-o", "unused")
    assert res.returncode == 2 and "argument --envelope: invalid choice: 'clip'" in res.stderr


def test_compare_envelope_refuse_names_the_movement_before_any_run(tmp_path):
    """Fig 10's simultaneous movement at 400 deg/s asks 268 N m of the hip adduction's 110 N m drive."""
    res = run("compare", "--controllers", "pd", "--modes", "simultaneous", "--speed", "400", "--actuators", "default",
              "--envelope", "refuse", "--no-robustness", "--no-plots", "--no-progress", "-o", str(tmp_path / "c"))
    assert res.returncode == 2
    (line,) = res.stderr.splitlines()
    assert line.startswith("exo-pin: error: --envelope: the simultaneous movement asks more than the default drives "
                           "deliver: hip_adduction needs up to 268.")
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("mode", ["warn", "run"])
def test_compare_checks_each_reference_and_records_it_in_results_json(tmp_path, mode):
    """The movement within the drives; a --trajectory (the robustness table's) beyond them."""
    res = run("compare", "--controllers", "pd", "--modes", "simultaneous", "--control-rate", "200", "--actuators",
              "default", "--trajectory", FAST, "--envelope", mode, "--no-plots", "--no-progress",
              "-o", str(tmp_path / "c"), timeout=600)
    assert res.returncode in (0, 1), res.stderr  # a robustness run may diverge
    lines = envelope_lines(res.stderr)
    assert len(lines) == (3 if mode == "warn" else 0)
    assert all(f"--envelope: --trajectory {FAST}: hip_" in line for line in lines)
    rec = json.loads((tmp_path / "c" / "results.json").read_text())["reference_envelope"]
    assert rec["mode"] == mode and rec["checked"]
    assert {k: v["exceeding"] for k, v in rec["movements"].items()} == {
        "the simultaneous movement": [], f"--trajectory {FAST}": ["hip_adduction", "hip_flexion", "hip_rotation"]}

"""The command line's drives and digital loop: --actuators, --digital and the firmware options."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import exo_pin


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "exo_pin.cli", *args], capture_output=True, text=True)


def one_line(res) -> str:
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert len(lines) == 1, res.stderr
    return lines[0]


def test_track_digital_records_the_setting_and_the_velocity_estimate(tmp_path):
    out = tmp_path / "run"
    res = run("track", "--controller", "ctc", "--trajectory", "walking:fast:1", "--digital", "-o", str(out))
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["scheme"] == "zoh" and m["digital"]["delay_ticks"] == 1 and m["digital"]["encoder_bits"] == 17
    assert m["digital"]["velocity_filter_hz"] == 200.0 and m["actuators"]["name"] == "default"
    assert max(m["max_abs_error_deg"]) < 0.3 and not m["diverged"]
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert "v_est1" in header and "v7" in header
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    v, v_est = data[:, header.index("v4")], data[:, header.index("v_est4")]
    assert 0 < np.abs(v - v_est).max() < 0.5  # an estimate: close, not the truth


def test_one_firmware_option_alone_asks_for_only_that_part(tmp_path):
    out = tmp_path / "run"
    res = run("track", "--controller", "pd_gravity", "--trajectory", "walking:slow:1", "--delay-ticks", "2",
              "-o", str(out))
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["digital"]["delay_ticks"] == 2 and m["digital"]["encoder_bits"] is None
    assert m["digital"]["velocity"] == "true" and "actuators" not in m  # the paper's leg unless asked


def test_the_paper_setting_records_nothing_new(tmp_path):
    out = tmp_path / "run"
    assert run("track", "--controller", "ctc", "--trajectory", "walking:slow:1", "-o", str(out)).returncode == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["scheme"] == "implicit" and "digital" not in m and "actuators" not in m
    assert "v_est1" not in (out / "timeseries.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("extra, message", [
    (["--digital", "--scheme", "implicit"], "--scheme: the digital loop is sampled"),
    (["--encoder-bits", "40"], "--encoder-bits"),
    (["--velocity-filter-hz", "-5"], "--velocity-filter-hz"),
    (["--delay-ticks", "one"], "--delay-ticks"),
    (["--actuators", "no_such_set.yaml"], "no such file"),
])
def test_bad_digital_options_are_one_line(tmp_path, extra, message):
    res = run("track", "--controller", "pd", "--trajectory", "walking:slow:1", "-o", str(tmp_path / "r"), *extra)
    assert res.returncode == 2 and message in one_line(res)
    assert not (tmp_path / "r" / "metrics.json").exists()


def test_urdf_with_the_default_actuators(tmp_path):
    out = tmp_path / "leg.urdf"
    res = run("urdf", "--actuators", "default", "-o", str(out))
    assert res.returncode == 0, res.stderr
    robot = exo_pin.load_urdf(out, geometry=False)
    drives = exo_pin.leg.actuators.load_actuators("default")
    assert np.allclose(robot.armature, drives.reflected_inertia)
    assert np.allclose(robot.model.effortLimit, drives.peak_torque)
    res = run("urdf", "--actuators", "default", "--armature", "0.1")
    assert res.returncode == 2 and "not both" in one_line(res)


# ---- Issue 33: the rates and ranges the digital loop takes, checked up front ----

def test_track_digital_at_20_khz_runs(tmp_path):
    """Was refused as "no stable PD" (the margins' grid lost every digit near z = 1) while 10 kHz worked."""
    out = tmp_path / "run"
    res = run("track", "--controller", "ctc", "--trajectory", "walking:slow:0.3", "--digital", "--control-rate",
              "20000", "-o", str(out))
    assert res.returncode == 0, res.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["digital"]["control_rate_hz"] == 20000.0 and not m["diverged"] and max(m["max_abs_error_deg"]) < 1.0


@pytest.mark.parametrize("extra, message", [
    (["--delay-ticks", "1000"], "exo-pin: error: --delay-ticks: expected a whole number 0-64 (at most 10 ms"),
    (["--delay-ticks", "11"], "exo-pin: error: --delay-ticks: 11 ticks are 11 ms at 1000 Hz; give 0-10"),
    (["--delay-ticks", "21", "--control-rate", "2000"], "--delay-ticks: 21 ticks are 10.5 ms at 2000 Hz; give 0-20"),
    (["--encoder-bits", "1"], "argument --encoder-bits: expected 10-32 bits (coarser diverges) or none, got '1'"),
    (["--encoder-bits", "9"], "argument --encoder-bits: expected 10-32 bits"),
    (["--encoder-bits", "1" * 5000], "argument --encoder-bits: expected 10-32 bits"),
])
def test_a_delay_or_encoder_out_of_range_is_one_line_before_any_work(tmp_path, extra, message):
    """--delay-ticks 1000 was refused after 82 s without naming the option; --encoder-bits 1 ran and diverged."""
    import time

    t0 = time.perf_counter()
    res = run("track", "--controller", "pd", "--trajectory", "walking:slow:1", "--digital", "-o", str(tmp_path / "r"),
              *extra)
    line = one_line(res)
    assert res.returncode == 2 and message in line and len(line) < 300
    assert time.perf_counter() - t0 < 30 and not (tmp_path / "r").exists()  # a process start, not a design


def test_hostile_actuator_sets_are_one_line(tmp_path):
    """gear_ratio 1e200 read "(34, 'Numerical result out of range')"; 1e10 and rotor_inertia 1e300 a LinAlgError
    from the design; an anchor bomb took a minute and 3 GB."""
    import time

    import yaml

    from exo_pin.leg.actuators import ACTUATOR_DIR

    cases = []
    for field, value in (("gear_ratio", 1e200), ("gear_ratio", 1e10), ("rotor_inertia", 1e300)):
        doc = yaml.safe_load((ACTUATOR_DIR / "default.yaml").read_text())
        doc["joints"]["knee_flexion"][field] = value
        p = tmp_path / f"{field}_{value:g}.yaml"
        p.write_text(yaml.safe_dump(doc))
        cases.append((p, f"knee_flexion: {field}: must be > 0"))
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n"
                    + "".join(f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
                    + "joints: *i\n")
    cases.append((bomb, "expand to more than 10,000 values"))
    for path, message in cases:
        t0 = time.perf_counter()
        res = run("track", "--controller", "pd", "--trajectory", "walking:slow:1", "--digital", "--actuators", str(path),
                  "-o", str(tmp_path / "r"))
        line = one_line(res)
        assert res.returncode == 2 and line.startswith("exo-pin: error: --actuators: ") and message in line, line
        assert time.perf_counter() - t0 < 30 and not (tmp_path / "r").exists()

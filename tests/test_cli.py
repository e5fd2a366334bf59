"""The command line: `exo-pin urdf` and `exo-pin demo`; bad input is one line and status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import exo_pin


def run(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "exo_pin.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_urdf_to_stdout_and_file(tmp_path):
    res = run("urdf", "--height-m", "1.8", "--mass-kg", "80")
    assert res.returncode == 0 and res.stdout.lstrip().startswith("<?xml")
    robot = exo_pin.load_urdf(res.stdout, geometry=False)
    assert robot.joint_names == exo_pin.JOINT_NAMES
    out = tmp_path / "deep" / "s.urdf"
    res = run("urdf", "--height-in", "60", "--weight-lb", "200", "--coefficients", "de_leva", "--armature", "0.05",
              "-o", str(out))
    assert res.returncode == 0, res.stderr
    robot = exo_pin.load_urdf(out, geometry=False)
    thigh = robot.model.inertias[robot.model.getJointId("hip_rotation")]
    assert thigh.mass == pytest.approx(0.1416 * 200 * 0.45359237)
    assert robot.armature.tolist() == pytest.approx([0.05] * 7)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--height-in", "0"], "height_in: must be a positive finite number"),
        (["--height-in", "nan"], "height_in: must be a positive finite number"),
        (["--weight-lb", "inf"], "weight_lb: must be a positive finite number"),
        (["--height-m", "5"], "height_m: 5 m is outside the validity of the anthropometric formulas (1 to 2.3 m)"),
        (["--mass-kg", "1000"], "mass_kg: 1000 kg is outside the validity"),
        (["--coefficients", "nope"], "unknown coefficient set 'nope'"),
        (["--height-in", "abc"], "argument --height-in: invalid float value: 'abc'"),
        (["--height-in", "70", "--height-m", "1.7"], "not allowed with argument"),
        (["--armature", "-1"], "armature: values must be finite and >= 0"),
        (["--armature", "1 2"], "armature: takes one value or 7"),
        (["--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_input_is_one_line_and_status_2(args, needle):
    res = run("urdf", *args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert needle in lines[0] and "Traceback" not in res.stderr
    assert res.stdout == ""


def test_an_argument_argparse_echoes_is_cut_in_the_message():
    """argparse quotes what it refuses; a 100 kB argument gives a line of at most 400 characters."""
    for args in (["--height-in", "9" * 100_000 + "x"], ["--coefficients", "x" * 100_000]):  # Linux: 128 kB an argument
        res = run("urdf", *args)
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr[:200]
        assert len(res.stderr) < 450 and ("characters)" in res.stderr or "..." in res.stderr), res.stderr


def test_no_command_is_a_usage_error():
    res = run()
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("command", ["urdf", "demo", "compare", "track"])
def test_help(command):
    res = run(command, "--help")
    assert res.returncode == 0 and "--height-in" in res.stdout and "--coefficients" in res.stdout


def test_demo_writes_its_outputs(tmp_path):
    res = run("demo", "--no-robustness", "--no-digital", "--no-stance", "--no-progress", "--output", str(tmp_path / "demo"))
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["min_eig_M_hip_flexion_90deg"] == pytest.approx(0.01, rel=1e-6)
    assert summary["forward_inverse_roundtrip_max_error"] < 1e-8
    assert (tmp_path / "demo" / "figure4_friction.png").stat().st_size > 20_000
    assert exo_pin.load_urdf(tmp_path / "demo" / "subject.urdf", geometry=False).is_exo_leg
    assert "[9/9]" in res.stdout and "[8/9]" not in res.stdout and "comparison_stance" not in summary  # --no-stance
    assert "paper (Table 6)" in res.stdout and "paper (Table 7)" in res.stdout
    comp = summary["comparison"]
    assert set(comp) == {"sequential", "simultaneous", "walking_slow", "walking_fast", "walking_cgm23_spont"}
    assert len(comp["sequential"]) == 8
    assert not any(m["diverged"] for by in comp.values() for m in by.values())
    report = (tmp_path / "demo" / "report" / "report.md").read_text()
    assert "## Sequential movement (Table 6)" in report and "fig23_torques_hybrid.png" in report
    assert "## Walking slow movement (normative walking" in report and "hybrid_torque_split_walking_fast.png" in report
    # Walking: the hybrid's feedforward carries the hip and knee flexion torque (the PD's share is reported).
    share = comp["walking_fast"]["hybrid"]["feedback_rms_share"]
    assert len(share) == 7 and all(0 <= s for s in share)
    assert "## Walking cgm23 spont movement (another laboratory's walking, never trained on" in report
    for mode in ("sequential", "simultaneous", "walking_slow", "walking_fast", "walking_cgm23_spont"):
        assert (tmp_path / "demo" / f"replay_hybrid_{mode}.html").stat().st_size > 500_000


@pytest.mark.parametrize("command", ["urdf", "track", "generate", "evalsets", "train", "reproduce", "evaluate", "compare",
                                     "anova", "bench", "view", "demo", "inspect"])
def test_every_conventions_command_has_help(command):
    res = run(command, "--help")
    assert res.returncode == 0 and res.stdout.startswith(f"usage: exo-pin {command}")


def test_evaluate_scores_a_network_on_stores(tmp_path):
    """`exo-pin evaluate`: per-joint NMSE and RMSE tables of the shipped network, and the same numbers as the library."""
    from exo_pin.dataset import GenerationConfig, generate, open_dataset
    from exo_pin.networks.checkpoint import resolve
    from exo_pin.training.metrics import evaluate

    store = tmp_path / "s.zarr"
    generate(GenerationConfig(speeds_deg_s=(50.0,), modes=("simultaneous",), heights_in=(70.0,), weights_lb=(170.0,),
                              labels="ideal"), store, workers=1, progress=False)
    res = run("evaluate", "--test", str(store), "--eval", f"whole={store}", "--output", str(tmp_path / "m.json"))
    assert res.returncode == 0, res.stderr
    assert "| test |" in res.stdout and "| whole |" in res.stdout and "tau7" in res.stdout
    got = json.loads((tmp_path / "m.json").read_text())["metrics"]
    net = resolve()
    expected = evaluate(net, *open_dataset(store).load(max_rows=200_000), net.metadata["nmse_normaliser"]["torque_variance"])
    assert got["whole"]["nmse"] == pytest.approx(expected["nmse"], rel=1e-6)
    assert got["test"]["n"] < got["whole"]["n"]
    for bad, needle in ((["--eval", "nonsense"], "--eval: expected NAME=STORE.zarr"),
                        (["--test", str(store), "--max-rows", "0"], "argument --max-rows: expected a whole number >= 1"),
                        ([], "give --test STORE.zarr and/or --eval")):
        res = run("evaluate", *bad)
        assert res.returncode == 2 and needle in res.stderr and len(res.stderr.strip().splitlines()) == 1

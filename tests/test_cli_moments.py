"""`exo-pin moments`: the trial's moments written, and bad input refused with exit 2 and one line before any work."""

from __future__ import annotations

import json

import numpy as np
import pytest

from exo_pin.cli import main
from tests.motion.test_grf import write_grf
from tests.stance.test_moments import grf_rows
from tests.stance.test_outputs import walk


def run(capsys, *argv):
    code = main(["moments", *map(str, argv)])
    return code, capsys.readouterr().err


def test_moments_writes_its_folder(tmp_path, capsys):
    ik, grf = walk(tmp_path)
    code, err = run(capsys, "--trajectory", ik, "--grf", grf, "--mass-kg", 70, "--height-m", 1.75, "--output",
                    tmp_path / "out")
    assert code == 0, err
    doc = json.loads((tmp_path / "out" / "moments.json").read_text())
    assert doc["coefficients"] == "winter" and doc["hip_offset_from"].startswith("gait2392's generic hip")
    assert doc["hip_offset_m"] == pytest.approx(np.array([-0.0707, -0.0661, 0.0835]) * 1.75 / 1.80)
    assert (tmp_path / "out" / "drives.csv").is_file()
    code, err = run(capsys, "--trajectory", ik, "--grf", grf, "--lowpass", "none", "--pelvis", "still",
                    "--hip=-0.07,-0.066,0.083", "--actuators", "none", "--output", tmp_path / "plain")
    assert code == 0, err
    doc = json.loads((tmp_path / "plain" / "moments.json").read_text())
    assert doc["lowpass_hz"] is None and doc["pelvis"] == "still" and "drives" not in doc


def test_the_lab_models_hip_and_segment_lengths(tmp_path, capsys):
    from tests.motion.test_osim import hand_made_leg

    ik, grf = walk(tmp_path)
    model = tmp_path / "lab.osim"
    # hip_offset reads the joint hip_r with its coordinates, as OpenSim's models name it
    model.write_text(hand_made_leg().replace('name="hip">', 'name="hip_r"><coordinates/>'))
    code, err = run(capsys, "--trajectory", ik, "--grf", grf, "--model", model, "--height-m", 1.75, "--mass-kg", 70,
                    "--actuators", "none", "--output", tmp_path / "lab")
    assert code == 0, err
    doc = json.loads((tmp_path / "lab" / "moments.json").read_text())
    assert doc["hip_offset_m"] == pytest.approx([-0.07, -0.066, 0.083])
    assert (doc["segment_lengths"]["thigh_m"], doc["segment_lengths"]["shank_m"]) == pytest.approx((0.4, 0.43))
    assert "lab.osim's lengths" in doc["coefficients"] and (tmp_path / "lab" / "coefficients.yaml").is_file()
    code, err = run(capsys, "--trajectory", ik, "--grf", grf, "--model", model, "--segments", "coefficients",
                    "--actuators", "none", "--output", tmp_path / "set")
    assert code == 0, err
    doc = json.loads((tmp_path / "set" / "moments.json").read_text())
    assert doc["coefficients"] == "winter" and not (tmp_path / "set" / "coefficients.yaml").exists()


def _one_line(code, err):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("exo-pin")
    return lines[0]


def test_bad_input_exits_2_with_one_line_before_any_work(tmp_path, capsys):
    from tests.motion.test_platforms import corners, feet, static, write_trial

    ik, grf = walk(tmp_path)
    uncalibrated = write_trial(tmp_path / "plates.c3d", [{"corners": corners((300.0, 200.0)), "load": static(),
                                                          "type": 4, "cal_matrix": False}], markers=feet())
    t = np.linspace(0.0, 1.0, 51)
    short = write_grf(tmp_path / "short.mot", t, grf_rows(t, [0, 700.0, 0], [0.1, 0, 0.1], [0, 0, 0]))
    idle = write_grf(tmp_path / "idle.mot", np.linspace(0, 2.2, 51),
                     grf_rows(np.linspace(0, 2.2, 51), [0, 5.0, 0], [0.1, 0, 0.1], [0, 0, 0]))
    bare = tmp_path / "bare.mot"
    bare.write_text(ik.read_text().replace("pelvis_tilt", "lumbar_bending"))
    cases = {"covers 0-1 s; the motion runs 0-2.2 s": ["--grf", short],
             "never loads the right foot": ["--grf", idle],
             "no 'pelvis_tilt' column": ["--trajectory", bare],
             "--hip: expected three numbers": ["--hip", "0.1,0.2"],
             "--lowpass": ["--lowpass", "-3"],
             "a platform without calibration": ["--grf", uncalibrated],
             "--segments model: needs the lab's scaled model": ["--segments", "model"],
             "a C3D trial's hip centre comes from its pelvis markers": ["--trajectory", tmp_path / "x.c3d", "--hip",
                                                                        "0.1,0.2,0.3"]}
    for expected, change in cases.items():
        args = {"--trajectory": ik, "--grf": grf, "--output": tmp_path / "never"}
        args.update(dict(zip(change[::2], change[1::2])))
        line = _one_line(*run(capsys, *[x for kv in args.items() for x in kv]))
        assert expected in line, line
        assert not (tmp_path / "never").exists()


def test_a_c3d_trial_its_angles_pelvis_markers_and_platform(tmp_path, capsys):
    """One C3D for the motion and the load: Plug-in Gait angles, a still pelvis's markers (Harrington's hip centre) and
    a platform under the right foot; still, so the moments are the fixed leg's under the plate's wrench about the hip."""
    import exo_pin
    from exo_pin.leg.loads import Wrench, loaded_inverse_dynamics
    from exo_pin.motion.gaitlab import read_gaitlab
    from exo_pin.motion.grf import OPENSIM_TO_LEG
    from exo_pin.motion.pelvis_markers import pelvis_markers
    from exo_pin.motion.platforms import LAB_TO_OPENSIM, read_c3d_platforms
    from tests.motion.test_pelvis_markers import LOCAL
    from tests.motion.test_platforms import N_FRAMES, corners, feet, static, write_trial

    origin = np.array([0.3, 0.95, 0.1])  # OpenSim axes, m; the pelvis upright
    marks = {n: np.tile((origin + np.array(LOCAL[n])) @ LAB_TO_OPENSIM * 1000.0, (N_FRAMES, 1))
             for n in ("LASI", "RASI", "LPSI", "RPSI")}
    marks.update(feet(right=(310.0, 180.0), left=(310.0, 900.0)))
    for name, x in (("RHipAngles", 15.0), ("RKneeAngles", 25.0), ("RAnkleAngles", 5.0)):
        marks[name] = np.tile([x, 0.0, 0.0], (N_FRAMES, 1))
    trial = write_trial(tmp_path / "trial.c3d", [{"corners": corners((310.0, 180.0)), "load": static()}], markers=marks)
    code, err = run(capsys, "--trajectory", trial, "--grf", trial, "--height-m", 1.75, "--mass-kg", 70, "--actuators",
                    "none", "--lowpass", "none", "--output", tmp_path / "c3d")
    assert code == 0, err
    doc = json.loads((tmp_path / "c3d" / "moments.json").read_text())
    assert doc["hip_offset_from"].startswith("the C3D's pelvis markers") and doc["load_on"].startswith("foot")
    got = np.loadtxt(tmp_path / "c3d" / "moments.csv", delimiter=",", skiprows=1)
    leg = exo_pin.load_subject(exo_pin.Subject(height_m=1.75, mass_kg=70.0), "winter", geometry=False, friction=None,
                               armature=0.0)
    q = read_gaitlab(trial, limits_margin_rad=None, progress=False).q[0]
    hip = origin + pelvis_markers(trial).hip_offset
    grf = read_c3d_platforms(trial)
    T = OPENSIM_TO_LEG
    wrench = Wrench("foot", T @ grf.force[0], T @ (grf.point[0] - hip), T @ grf.torque[0])
    want = loaded_inverse_dynamics(leg.model, leg.create_data(), q, np.zeros(7), np.zeros(7), [wrench])
    np.testing.assert_allclose(got[:, 1:], np.broadcast_to(want, got[:, 1:].shape), rtol=1e-6, atol=1e-4)
    assert abs(want[5]) > 10.0  # the plate's load on the ankle, not a leg hanging free


def test_track_carries_the_trials_load_which_the_controller_does_not_know(tmp_path, capsys):
    """`track --grf`: the plant under the trial's ground reaction and pelvis motion; CTC not knowing the load tracks
    worse than on the hanging leg, knowing it exactly as well, through the insole between; metrics.json says what the
    plant carried and what the controller knew."""
    ik, grf = walk(tmp_path)
    runs = {}
    for name, extra in (("hanging", []), ("stance", ["--grf", grf, "--grf-sensing", "none"]),
                        ("insole", ["--grf", grf]), ("exact", ["--grf", grf, "--grf-sensing", "exact"])):
        code = main(["track", "--controller", "ctc", "--trajectory", str(ik), "--limits", "warn", "--output",
                     str(tmp_path / name), *map(str, extra)])
        assert code == 0, capsys.readouterr().err
        runs[name] = json.loads((tmp_path / name / "metrics.json").read_text())
    assert runs["hanging"].get("stance") is None
    assert runs["stance"]["stance"]["sensing"] == "none" and runs["insole"]["stance"]["sensing"] == "insole"
    assert runs["exact"]["stance"]["known_terms"] and not runs["stance"]["stance"]["known_terms"]
    worst = {name: max(r["max_abs_error_deg"]) for name, r in runs.items()}
    assert worst["stance"] > 5 * worst["hanging"]  # the load, unknown, is a disturbance
    assert worst["exact"] < 0.02 * worst["stance"]  # known exactly (its q-dependence not in the implicit step's Jacobian)
    assert worst["exact"] <= worst["insole"] < worst["stance"]  # the insole sees only the force normal to the sole
    assert not any(r["diverged"] for r in runs.values())
    assert runs["exact"]["human_share"] == 0.0
    code = main(["track", "--controller", "ctc", "--trajectory", str(ik), "--limits", "warn", "--grf", str(grf),
                 "--grf-sensing", "exact", "--human-share", "0.5", "--output", str(tmp_path / "half")])
    assert code == 0
    half = json.loads((tmp_path / "half" / "metrics.json").read_text())
    assert half["human_share"] == 0.5  # a wearer the controller does not know of: CTC's feedback takes it
    assert max(half["max_abs_error_deg"]) > worst["exact"]
    capsys.readouterr()
    code = main(["track", "--controller", "ctc", "--trajectory", "walking:slow:1", "--grf", str(grf), "--output",
                 str(tmp_path / "never")])
    assert code == 2 and "--grf: needs the trial's own motion" in capsys.readouterr().err


def test_the_envelope_check_of_a_stance_run_includes_the_load(tmp_path, capsys):
    """`track --grf --envelope refuse` with the default drives: the trial's ankle under the body's weight asks more
    than the drive, where the same motion hanging does not."""
    ik, grf = walk(tmp_path)
    common = ["track", "--controller", "ctc", "--trajectory", str(ik), "--limits", "warn", "--actuators", "default",
              "--envelope", "refuse"]
    assert main([*common, "--output", str(tmp_path / "hanging")]) == 0
    capsys.readouterr()
    assert main([*common, "--grf", str(grf), "--output", str(tmp_path / "stance")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--envelope:" in err[0] and "ankle_dorsiflexion" in err[0]


def test_track_stance_puts_the_built_in_walking_on_the_ground(tmp_path, capsys):
    """`track --trajectory walking:CLASS --stance`: the normative stance on the plant; CTC with the insole and the
    observer within its 0.3 deg, without them (none) several times worse; the ideal torques carry the body's weight at
    the ankle; the wrong combinations are one line and status 2."""
    runs = {}
    for name, extra in (("hanging", []), ("insole", ["--stance"]), ("none", ["--stance", "--grf-sensing", "none"])):
        code = main(["track", "--controller", "ctc", "--trajectory", "walking:slow:1.5", *extra, "--output",
                     str(tmp_path / name)])
        assert code == 0, capsys.readouterr().err
        runs[name] = json.loads((tmp_path / name / "metrics.json").read_text())
    assert runs["hanging"]["stance"] is None
    assert "normative stance" in runs["insole"]["stance"]["grf"] and runs["insole"]["stance"]["observer_hz"] == 50.0
    assert runs["none"]["stance"]["observer_hz"] == 0.0 and not runs["none"]["stance"]["known_terms"]
    worst = {k: max(m["max_abs_error_deg"]) for k, m in runs.items()}
    assert worst["insole"] < 0.3 and worst["none"] > 5 * worst["insole"]
    assert runs["insole"]["reference_ideal_peak_nm"][5] > 5 * runs["hanging"]["reference_ideal_peak_nm"][5]
    ik, grf = walk(tmp_path)
    for argv, message in (
            (["--trajectory", str(ik), "--stance"], "--stance: the normative stance is for the built-in walking"),
            (["--trajectory", "walking:slow:1", "--stance", "--grf", str(grf)], "--stance: the built-in walking's"),
            (["--trajectory", "walking:slow:1", "--observer-hz", "20"], "--observer-hz: applies to a stance run"),
            (["--trajectory", "walking:slow:1", "--stance", "--scheme", "radau"], "--scheme radau: integrates without")):
        capsys.readouterr()
        code = main(["track", "--controller", "ctc", *argv, "--output", str(tmp_path / "bad")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and message in err[0], err
    for argv, message in ((["--modes", "sequential", "--stance"], "--stance: puts the walking runs on the ground"),
                          (["--grf-sensing", "exact"], "--grf-sensing: applies to the walking runs on the ground"),
                          (["--modes", "walking", "--stance", "--actuators", "default", "--envelope", "refuse",
                            "--walking-seconds", "1.5"], "--envelope: the walking_slow movement asks more")):
        code = main(["compare", *argv, "--no-robustness", "--output", str(tmp_path / "bad_compare")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and message in err[0], err

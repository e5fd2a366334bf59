"""Gait-lab files as the leg's trajectory (exo_pin.motion.gaitlab): OpenSim Storage and C3D angles in, with the
models' signs, sides and gaps. Every file is written by the test, its angles known in closed form; the helpers
here write them for tests/motion/test_labfiles.py, test_mappings.py and tests/test_cli_gaitlab.py too."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.gaitlab import (
    MAX_GAP_S,
    RecordedTrajectory,
    detect_model,
    read_c3d,
    read_gaitlab,
    read_storage,
)
from exo_pin.motion.spec import reference_from_spec
from exo_pin.util.resources import JOINT_NAMES

RATE = 100.0
T = np.arange(0.0, 1.0 + 1e-9, 1.0 / RATE)  # 101 samples, 1 s
W = 2 * math.pi


def angles_deg(t, phase=0.0):
    """Anatomical angles of a walking-like motion, degrees, each in closed form."""
    return {
        "hip_flexion": 15 + 20 * np.sin(W * t + phase),
        "hip_adduction": 3 + 5 * np.sin(W * t + 0.5 + phase),
        "hip_rotation": -2 + 6 * np.sin(W * t + 1.0 + phase),
        "knee_flexion": 35 + 25 * np.sin(W * t + 1.5 + phase),
        "ankle_dorsiflexion": -5 + 10 * np.sin(W * t + 2.0 + phase),
        "ankle_inversion": 4 + 3 * np.sin(W * t + 2.5 + phase),
    }


def rad(deg):
    return np.radians(deg)


def opensim_columns(model, side="r", phase=0.0):
    """Columns of an IK .mot of ``model``: the OpenSim coordinates, the knee in the model's own sign."""
    a = angles_deg(T, phase)
    s = side
    knee_sign = 1 if model == "rajagopal" else -1
    cols = {f"hip_flexion_{s}": a["hip_flexion"], f"knee_angle_{s}": knee_sign * a["knee_flexion"],
            f"ankle_angle_{s}": a["ankle_dorsiflexion"]}
    if model != "planar":
        cols.update({f"hip_adduction_{s}": a["hip_adduction"], f"hip_rotation_{s}": a["hip_rotation"],
                     f"subtalar_angle_{s}": a["ankle_inversion"], f"mtp_angle_{s}": np.zeros_like(T)})
    if model == "rajagopal":
        cols[f"knee_angle_{s}_beta"] = 0.02 * a["knee_flexion"]
    return cols


PELVIS = {"pelvis_tilt": 5 + np.sin(W * T), "pelvis_list": np.cos(W * T), "pelvis_rotation": 2 * np.sin(W * T),
          "pelvis_tx": 0.5 + 1.2 * T, "pelvis_ty": 0.95 + 0.01 * np.sin(2 * W * T), "pelvis_tz": 0.01 * np.sin(W * T)}
LUMBAR = {"lumbar_extension": -10 + np.sin(W * T), "lumbar_bending": np.sin(W * T), "lumbar_rotation": np.cos(W * T)}
ARMS = {"arm_flex_r": 10 * np.sin(W * T), "elbow_flex_r": 20 + 5 * np.sin(W * T)}


def write_storage(path, columns, header=None, sep="\t", newline="\n", fmt="{:.10f}", t=T):
    """An OpenSim Storage file as the IK tool writes it (``header`` replaces its key lines)."""
    names = list(columns)
    if header is None:
        header = ["Coordinates", "version=1", f"nRows={t.size}", f"nColumns={len(names) + 1}", "inDegrees=yes", "",
                  "Units are S.I. units (second, meters, Newtons, ...)",
                  "If the header above contains a line with 'inDegrees', this indicates whether rotational values "
                  "are in degrees (yes) or radians (no).", ""]
    lines = [*header, "endheader", sep.join(["time", *names])]
    for i, ti in enumerate(t):
        lines.append(sep.join([fmt.format(ti)] + [fmt.format(columns[c][i]) for c in names]))
    path.write_bytes((newline.join(lines) + newline).encode())
    return path


def expected(a, planar=False, t=T):
    """The leg's q (rad) at ``t`` for the anatomical angles ``a`` (deg): knee_rotation always 0, and in the planar
    model the frontal and transverse joints too."""
    q = np.zeros((len(t), 7))
    for j, name in enumerate(JOINT_NAMES):
        if name in a and not (planar and name in ("hip_adduction", "hip_rotation", "ankle_inversion")):
            q[:, j] = rad(a[name])
    return q


# ---------------------------------------------------------------- the models
def test_gait2392_knee_negative_in_flexion_reads_as_positive_flexion(tmp_path):
    cols = {**PELVIS, **opensim_columns("gait2392"), **opensim_columns("gait2392", "l", phase=math.pi), **LUMBAR}
    tr = read_storage(write_storage(tmp_path / "walk.mot", cols))
    assert isinstance(tr, RecordedTrajectory) and tr.name == "walk"
    knee = JOINT_NAMES.index("knee_flexion")
    assert tr.q[:, knee].min() > math.radians(9)  # flexion 10..60 deg, positive; the file had -10..-60
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)
    np.testing.assert_allclose(tr.qd[:, knee], rad(25 * W * np.cos(W * T + 1.5)), rtol=0, atol=0.02)
    line = tr.source.describe()
    assert line.startswith("trajectory walk.mot: OpenSim gait2392/gait2354 (right leg, inDegrees=yes): ")
    assert "knee_angle_r -> knee_flexion (x -1)" in line and "hip_adduction_r -> hip_adduction," in line
    assert "subtalar_angle_r -> ankle_inversion" in line
    assert "; held at 0: knee_rotation;" in line
    # pelvis (6), the right mtp, the left leg (7) and the lumbar joint (3) are ignored, and counted
    assert "ignored: pelvis_tilt, pelvis_list" in line and line.endswith("(17 columns)")
    assert tr.source.held == ("knee_rotation",) and "lumbar_rotation" in tr.source.ignored


@pytest.mark.parametrize(("extra", "model", "knee_sign"), [
    ({**ARMS}, "gait2392", -1),       # Hamner 2010's full body: arms, Delp's knee (negative in flexion)
    ({"knee_angle_r_beta": None}, "rajagopal2015", 1),
])
def test_rajagopal_is_told_apart_by_its_patellar_coordinate_not_by_arms(tmp_path, extra, model, knee_sign):
    base = opensim_columns("rajagopal" if model == "rajagopal2015" else "gait2392")
    cols = {**PELVIS, **base, **{k: v for k, v in extra.items() if v is not None}}
    assert detect_model(cols) == model
    tr = read_storage(write_storage(tmp_path / "run.mot", cols))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)
    sign = " (x -1)" if knee_sign < 0 else ","
    assert f"knee_angle_r -> knee_flexion{sign}" in tr.source.describe()


def test_planar_gait10dof18musc_holds_the_frontal_and_transverse_joints_at_zero(tmp_path):
    cols = {"pelvis_tilt": PELVIS["pelvis_tilt"], "pelvis_tx": PELVIS["pelvis_tx"], "pelvis_ty": PELVIS["pelvis_ty"],
            **opensim_columns("planar"), **opensim_columns("planar", "l"), "lumbar_extension": LUMBAR["lumbar_extension"]}
    tr = read_storage(write_storage(tmp_path / "planar.mot", cols))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T), planar=True), atol=1e-7)
    assert tr.source.held == ("hip_adduction", "hip_rotation", "knee_rotation", "ankle_inversion")
    assert "OpenSim gait10dof18musc (planar)" in tr.source.describe()


@pytest.mark.parametrize("unit", ["deg", "rad"])
def test_a_rajagopal_file_without_its_patellar_column_gets_its_knee_sign_from_the_data(tmp_path, unit):
    cols = {**PELVIS, **opensim_columns("rajagopal")}
    del cols["knee_angle_r_beta"]  # the columns are gait2392's now, whose knee is negative in flexion
    header = None
    if unit == "rad":  # OpenSim's radians, as an IK .sto without inDegrees is read
        cols = {k: np.radians(v) for k, v in cols.items()}
        header = ["Coordinates", "version=1", f"nRows={T.size}", f"nColumns={len(cols) + 1}", "inDegrees=no"]
    tr = read_storage(write_storage(tmp_path / "r.mot", cols, header=header, fmt="{:.15g}"))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)  # flexion 10 .. 60 deg, positive
    line = tr.source.describe()
    assert "knee_angle_r -> knee_flexion," in line  # no (x -1)
    assert ("; knee positive in flexion from the data (knee_angle_r spans 10 .. 60 deg; the other sign would "
            "hyperextend the knee beyond 10 deg in 100 % of the samples);") in line
    assert ", its knee as Rajagopal 2015's (" in line
    # the same columns with gait2392's knee read negative, and said why
    g = read_storage(write_storage(tmp_path / "g.mot", {**PELVIS, **opensim_columns("gait2392")}))
    np.testing.assert_allclose(g.q, expected(angles_deg(T)), atol=1e-7)
    assert "knee negative in flexion from the data (knee_angle_r spans -60 .. -10 deg;" in g.source.describe()


def test_the_knee_sign_rule_on_hard_cases():
    from exo_pin.motion.mappings import knee_sign

    rng = np.random.default_rng(1)
    walk = 35 + 25 * np.sin(W * T)  # 10 .. 60 deg
    assert knee_sign(walk, "k", -1)[0] == 1 and knee_sign(-walk, "k", 1)[0] == -1
    # mostly within +-10 deg, with a large excursion one way: that way is flexion
    swing = np.where(np.sin(W * T) > 0.8, 50 * (np.sin(W * T) - 0.8) / 0.2, rng.uniform(-5, 5, T.size))
    assert knee_sign(swing, "k", -1) == (1, "knee positive in flexion from the data (k spans -5 .. 50 deg; its large "
                                            "excursion is positive)")
    assert knee_sign(-swing, "k", 1)[0] == -1
    # a knee that hardly moves keeps the model's sign, and says so
    still = rng.uniform(-3, 3, T.size)
    assert knee_sign(still, "k", -1)[0] == -1 and "the model's sign" in knee_sign(still, "k", -1)[1]
    assert knee_sign(still, "k", 1)[0] == 1


def test_a_rajagopal_file_whose_knee_reads_hyperextended_is_refused_as_a_wrong_guess(tmp_path):
    cols = {**PELVIS, **opensim_columns("gait2392"), "knee_angle_r_beta": np.zeros_like(T)}  # gait2392's knee
    with pytest.raises(TrajectoryFileError, match=r"column knee_angle_r: read as OpenSim Rajagopal 2015 .*"
                                                  r"hyperextended .* 100 % .*--mapping") as err:
        read_storage(write_storage(tmp_path / "r.mot", cols))
    assert err.value.column == "knee_angle_r"


# ---------------------------------------------------------------- sides and gaps
def test_side_left_reads_the_left_columns_with_the_right_signs(tmp_path):
    cols = {**PELVIS, **opensim_columns("gait2392", "r"), **opensim_columns("gait2392", "l", phase=math.pi)}
    path = write_storage(tmp_path / "both.mot", cols)
    left = read_storage(path, side="left")
    np.testing.assert_allclose(left.q, expected(angles_deg(T, phase=math.pi)), atol=1e-7)
    line = left.source.describe()
    assert "(left leg, " in line and "knee_angle_l -> knee_flexion (x -1)" in line and "hip_flexion_r" in line
    only_left = write_storage(tmp_path / "left.mot", opensim_columns("gait2392", "l"))
    with pytest.raises(TrajectoryFileError, match="no column hip_flexion_r .* use --side left"):
        read_storage(only_left)
    with pytest.raises(ExoPinError, match="side: expected one of right, left"):
        read_storage(only_left, side="l")


def test_gaps_in_a_storage_file_follow_gaps(tmp_path):
    cols = opensim_columns("gait2392")
    cols["hip_flexion_r"] = cols["hip_flexion_r"].copy()
    cols["hip_flexion_r"][40:43] = np.nan
    path = write_storage(tmp_path / "gap.mot", cols)
    with pytest.raises(TrajectoryFileError, match=r"rows 52-54, column hip_flexion_r: missing \(a gap of 3 samples\)"):
        read_storage(path)
    tr = read_storage(path, gaps="fill")
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=rad(0.05))
    assert "gaps filled: 1 gap, 3 samples, the longest 0.04 s (hip_flexion_r rows 52-54)" in tr.source.describe()


# ---------------------------------------------------------------- C3D
def write_c3d(path, side="R", prefix="Pat:", gaps=(), units=None, first_frame=0, extra=True, n=T.size, suffix="",
              more_sets=()):
    """A C3D with Plug-in Gait angle points (X flexion, Y adduction, Z internal rotation) known in closed form;
    ``gaps``: (label, first frame index, count) marked invalid (residual -1); ``suffix`` on every angle label;
    ``more_sets``: other suffixes, each a copy of the angles 7 deg off (so reading one shows)."""
    import ezc3d

    t = (first_frame + np.arange(n)) / RATE
    a = angles_deg(t)
    knee_rot = 4 * np.sin(W * t + 3.0)
    values = {f"{side}HipAngles{suffix}": (a["hip_flexion"], a["hip_adduction"], a["hip_rotation"]),
              f"{side}KneeAngles{suffix}": (a["knee_flexion"], 2 * np.sin(W * t), knee_rot),
              f"{side}AnkleAngles{suffix}": (a["ankle_dorsiflexion"], a["ankle_inversion"], 3 * np.cos(W * t))}
    for other in more_sets:
        values.update({k.replace(f"Angles{suffix}", f"Angles{other}"): tuple(c + 7.0 for c in v)
                       for k, v in list(values.items())[:3]})
    if extra:
        values["LASI"] = (np.full(n, 120.0), np.full(n, 80.0), np.full(n, 900.0))
    if units == "rad":
        values = {k: tuple(np.radians(c) for c in v) if "Angles" in k else v for k, v in values.items()}
    labels = [(prefix if "Angles" in k else "") + k for k in values]
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [RATE]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    points = np.ones((4, len(labels), n))
    for k, comps in enumerate(values.values()):
        points[:3, k, :] = np.vstack(comps)
    residuals = np.zeros((1, len(labels), n))
    for label, start, count in gaps:
        k = [x.rpartition(":")[2] for x in labels].index(label)
        residuals[0, k, start:start + count] = -1.0
    c["data"]["points"] = points
    c["data"]["meta_points"] = {"residuals": residuals, "camera_masks": np.zeros((7, len(labels), n), dtype=bool)}
    if units is not None:
        c.add_parameter("POINT", "ANGLE_UNITS", units)
    c["header"]["points"]["first_frame"] = first_frame
    c.write(str(path))
    q = np.zeros((n, 7))
    for name in ("hip_flexion", "hip_adduction", "hip_rotation", "knee_flexion", "ankle_dorsiflexion"):
        q[:, JOINT_NAMES.index(name)] = rad(a[name])
    q[:, JOINT_NAMES.index("knee_rotation")] = rad(knee_rot)
    return path, t, q


def test_c3d_plug_in_gait_angles_are_the_known_radians_at_the_known_times(tmp_path):
    path, t, q = write_c3d(tmp_path / "walk.c3d", first_frame=20)
    tr = read_c3d(path)
    np.testing.assert_allclose(tr.t, t, rtol=0, atol=1e-12)
    assert tr.t[0] == pytest.approx(0.2)  # from the header's first frame
    np.testing.assert_allclose(tr.q, q, atol=1e-6)
    line = tr.source.describe()
    assert line.startswith("trajectory walk.c3d: C3D Plug-in Gait angles (right leg, degrees (no POINT:ANGLE_UNITS)): ")
    assert "RHipAngles.Y -> hip_adduction, RHipAngles.X -> hip_flexion" in line and "RKneeAngles.Z -> knee_rotation" in line
    assert "held at 0: ankle_inversion; ignored: LASI (1 column)" in line


def test_c3d_left_side_and_radian_units(tmp_path):
    path, _, q = write_c3d(tmp_path / "left.c3d", side="L", prefix="", units="rad")
    tr = read_gaitlab(path, side="left")
    np.testing.assert_allclose(tr.q, q, atol=1e-6)
    assert "(left leg, POINT:ANGLE_UNITS rad)" in tr.source.describe()
    with pytest.raises(TrajectoryFileError, match=r"no Plug-in Gait/CGM angle points for the right side .* the file has "
                                                  r"the left side's: use --side left; its angle points: LHipAngles, "
                                                  r"LKneeAngles, LAnkleAngles; or give --mapping"):
        read_c3d(path)


def test_c3d_gaps_are_refused_then_filled(tmp_path):
    path, _, q = write_c3d(tmp_path / "gaps.c3d", gaps=[("RKneeAngles", 40, 5), ("RHipAngles", 70, 2)])
    with pytest.raises(TrajectoryFileError, match=r"frames 41-45, column RKneeAngles.X: missing \(a gap of 5 samples\) "
                                                  r"\(4 more gaps after it\); --gaps fill") as err:
        read_c3d(path)
    assert (err.value.row, err.value.column) == (41, "RKneeAngles.X")
    tr = read_c3d(path, gaps="fill")
    np.testing.assert_allclose(tr.q, q, atol=rad(0.1))  # a cubic through the valid frames, across 60 ms
    assert "gaps filled: 5 gaps, 16 samples, the longest 0.06 s (RKneeAngles.X frames 41-45)" in tr.source.describe()
    # a gap at an end, or a gap longer than MAX_GAP_S, is refused even with fill
    path, _, _ = write_c3d(tmp_path / "start.c3d", gaps=[("RHipAngles", 0, 3)])
    with pytest.raises(TrajectoryFileError, match=r"frames 1-3, column RHipAngles.Y: missing at the start"):
        read_c3d(path, gaps="fill")
    long = int(MAX_GAP_S * RATE) + 1
    path, _, _ = write_c3d(tmp_path / "long.c3d", gaps=[("RAnkleAngles", 30, long)])
    with pytest.raises(TrajectoryFileError, match=rf"column RAnkleAngles.X: a gap of 0.12 s, longer than the {MAX_GAP_S:g} s"):
        read_c3d(path, gaps="fill")


def test_c3d_user_mapping_by_label_and_component(tmp_path):
    path, _, q = write_c3d(tmp_path / "m.c3d")
    tr = read_c3d(path, mapping={"RKneeAngles.X": {"joint": "knee_flexion"},
                                 "RAnkleAngles.Y": {"joint": "ankle_inversion", "sign": -1}})
    knee, inv = JOINT_NAMES.index("knee_flexion"), JOINT_NAMES.index("ankle_inversion")
    np.testing.assert_allclose(tr.q[:, knee], q[:, knee], atol=1e-6)
    np.testing.assert_allclose(tr.q[:, inv], -rad(angles_deg(T)["ankle_inversion"]), atol=1e-6)
    assert "RAnkleAngles.Y -> ankle_inversion (x -1)" in tr.source.describe()


def test_c3d_angles_with_a_suffix_are_read_one_set_at_a_time_and_the_set_is_said(tmp_path):
    path, _, q = write_c3d(tmp_path / "v.c3d", suffix="V")  # Vicon Nexus: RHipAnglesV, RKneeAnglesV, ...
    tr = read_c3d(path)
    np.testing.assert_allclose(tr.q, q, atol=1e-6)
    line = tr.source.describe()
    assert "RHipAnglesV.X -> hip_flexion" in line and "RKneeAnglesV.Z -> knee_rotation" in line
    assert "(right leg, degrees (no POINT:ANGLE_UNITS), angle points RHipAnglesV, RKneeAnglesV, RAnkleAnglesV " \
           "(suffix V))" in line
    # two sets: the unsuffixed one is taken (the other is 7 deg off), and the line says which and what else is there
    path, _, q = write_c3d(tmp_path / "two.c3d", more_sets=("V",))
    tr = read_c3d(path)
    np.testing.assert_allclose(tr.q, q, atol=1e-6)
    assert ("angle points RHipAngles, RKneeAngles, RAnkleAngles taken, of 2 sets (also RHipAnglesV, RKneeAnglesV, "
            "RAnkleAnglesV: --mapping takes another)") in tr.source.describe()
    assert "ignored: RHipAnglesV, RKneeAnglesV, RAnkleAnglesV, LASI" in tr.source.describe()
    # a complete set is preferred to an incomplete one, and the two are never mixed
    import ezc3d

    c = ezc3d.c3d(str(path))
    c["parameters"]["POINT"]["LABELS"]["value"] = ("RHipAngles_x", "RKneeAngles_x", "RAnkleAngles_x", "RHipAnglesV",
                                                    "RKneeAnglesV", "LKneeAngles", "LASI")  # _x: 3 points, V: 2
    c.write(str(tmp_path / "mixed.c3d"))
    tr = read_c3d(tmp_path / "mixed.c3d")
    np.testing.assert_allclose(tr.q, q, atol=1e-6)
    assert "RKneeAngles_x.X -> knee_flexion" in tr.source.describe()
    # the left side's set, with a suffix, points the right side's refusal at --side left
    path, _, q = write_c3d(tmp_path / "left.c3d", side="L", suffix="V")
    np.testing.assert_allclose(read_c3d(path, side="left").q, q, atol=1e-6)
    with pytest.raises(TrajectoryFileError, match=r"right side .*: use --side left; its angle points: LHipAnglesV, "
                                                  r"LKneeAnglesV, LAnkleAnglesV; or give --mapping"):
        read_c3d(path)


def test_c3d_without_plug_in_gait_angles_is_refused_naming_its_angle_points_and_read_by_a_mapping(tmp_path):
    import ezc3d

    path, _, q = write_c3d(tmp_path / "m.c3d", prefix="Pat:")
    c = ezc3d.c3d(str(path))
    c["parameters"]["POINT"]["LABELS"]["value"] = ("Pat:R_Hip_Angle", "Pat:R_Knee_Angle", "Pat:R_Ankle_Angle", "LASI")
    c.write(str(tmp_path / "lab.c3d"))
    with pytest.raises(TrajectoryFileError, match=r"no Plug-in Gait/CGM angle points for the right side .*; its angle "
                                                  r"points: R_Hip_Angle, R_Knee_Angle, R_Ankle_Angle; or give --mapping"):
        read_c3d(tmp_path / "lab.c3d")
    # a mapping names C3D labels, with or without the subject prefix, the axis in either case
    tr = read_c3d(tmp_path / "lab.c3d", mapping={"Pat:R_Knee_Angle.x": {"joint": "knee_flexion"},
                                                  "R_Hip_Angle.X": {"joint": "hip_flexion"}})
    for name in ("knee_flexion", "hip_flexion"):
        j = JOINT_NAMES.index(name)
        np.testing.assert_allclose(tr.q[:, j], q[:, j], atol=1e-6)
    assert "R_Knee_Angle.X -> knee_flexion" in tr.source.describe()
    for column, needle in [("R_Knee_Angle", r"not in the file; a C3D column is LABEL.X, LABEL.Y or LABEL.Z; its angle "
                                            r"points: R_Hip_Angle, R_Knee_Angle, R_Ankle_Angle"),
                           ("RKneeAngles.X", r"column RKneeAngles.X \(in the mapping\) is not in the file; its angle")]:
        with pytest.raises(TrajectoryFileError, match=needle):
            read_c3d(tmp_path / "lab.c3d", mapping={column: {"joint": "knee_flexion"}})


# ---------------------------------------------------------------- the spec
def test_the_spec_picks_the_reader_by_extension_and_refuses_options_that_do_not_apply(tmp_path):
    cols = {**PELVIS, **opensim_columns("gait2392")}
    mot = write_storage(tmp_path / "Walk.MOT", cols)
    tr = reference_from_spec(str(mot), what="--trajectory")
    assert isinstance(tr, RecordedTrajectory) and tr.name == "Walk"
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)
    from exo_pin.motion.files import write_csv

    csv = write_csv(tr, tmp_path / "walk.csv", derivatives=False)
    for kw, needle in [({"side": "left"}, "--side: --side left applies only to gait-lab files"),
                       ({"mapping": "m.yaml"}, "--mapping: --mapping m.yaml applies only"),
                       ({"gaps": "fill"}, "--gaps: --gaps fill applies only")]:
        with pytest.raises(ExoPinError, match=needle + r".*is a trajectory CSV"):
            reference_from_spec(str(csv), what="--trajectory", **kw)
    with pytest.raises(ExoPinError, match=r"^side: side left applies only .* paper:sequential:100 is a built-in motion"):
        reference_from_spec("paper:sequential:100", side="left")


def test_a_gait_lab_file_is_refused_by_its_own_column_and_row_for_a_step_or_too_short(tmp_path):
    from exo_pin.errors import DerivativeCheckError

    cols = {**PELVIS, **opensim_columns("gait2392")}
    cols["hip_flexion_r"] = np.where(T < 0.5, 10.0, 60.0)  # a 50 deg step between two samples
    path = write_storage(tmp_path / "step.mot", cols)
    first = path.read_text().splitlines().index("endheader") + 3
    with pytest.raises(DerivativeCheckError, match=rf"step.mot: column hip_flexion_r \(hip_flexion\): a step: it jumps "
                                                   rf"by 50 deg between rows {first + 49} and {first + 50}") as err:
        read_storage(path)
    assert err.value.column == "hip_flexion_r (hip_flexion)" and "please report" not in str(err.value)
    short = {k: v[:9] for k, v in cols.items()}  # 0.08 s: refused as too short before anything is derived
    with pytest.raises(TrajectoryFileError, match=r"short.mot: lasts 0.08 s \(9 samples\); a movement takes at least "
                                                  r"0.1 s$"):
        read_storage(write_storage(tmp_path / "short.mot", short, t=T[:9]))

"""exo_pin.motion.grf: one foot's ground reaction from an OpenSim ExternalLoads .xml and its Storage file, or
from the Storage file alone with OpenSim's example column names; the wrong foot, frame or file refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.grf import GROUND_REACTION_FORMATS, read_external_loads, read_grf_storage, read_ground_reaction

LABELS = ["time"] + [f"{p}ground_force_{k}{a}" for p in ("", "1_") for k in ("v", "p") for a in "xyz"] + [
    f"{p}ground_torque_{a}" for p in ("", "1_") for a in "xyz"]


def write_grf(path, t, rows, version: int = 1):
    head = (f"{path.name}\nversion={version}\nnRows={len(t)}\nnColumns={len(LABELS)}\ninDegrees=yes\nendheader\n")
    lines = ["\t".join(LABELS)] + ["\t".join(f"{x:.10g}" for x in [ti, *r]) for ti, r in zip(t, rows)]
    path.write_text(head + "\n".join(lines) + "\n")
    return path


def sample(n: int = 11):
    """Right foot: a loaded stance (force up to 800 N, CoP rolling forward), left foot: unloaded then loaded."""
    t = np.linspace(0.0, 1.0, n)
    fy = 800.0 * np.sin(np.pi * t)
    right_f = np.column_stack([0.1 * fy, fy, -0.05 * fy])
    right_p = np.column_stack([0.1 + 0.2 * t, np.zeros(n), 0.08 + 0 * t])
    left_f = np.column_stack([0 * t, np.where(t > 0.5, 300.0, 0.0), 0 * t])
    left_p = np.column_stack([0.9 + 0 * t, np.zeros(n), -0.08 + 0 * t])
    right_m = np.column_stack([0 * t, 5.0 * t, 0 * t])
    left_m = np.column_stack([0 * t, -2.0 + 0 * t, 0 * t])
    return t, np.hstack([right_f, right_p, left_f, left_p, right_m, left_m]), (right_f, right_p, right_m, left_f)


XML = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="30000">
  <ExternalLoads name="loads">
    <objects>
      <ExternalForce name="right">
        <applied_to_body>calcn_r</applied_to_body>
        <force_expressed_in_body>{frame}</force_expressed_in_body>
        <point_expressed_in_body>ground</point_expressed_in_body>
        <force_identifier>ground_force_v</force_identifier>
        <point_identifier>ground_force_p</point_identifier>
        <torque_identifier>ground_torque_</torque_identifier>
      </ExternalForce>
      <ExternalForce name="left">
        <applied_to_body>calcn_l</applied_to_body>
        <force_identifier>1_ground_force_v</force_identifier>
        <point_identifier>1_ground_force_p</point_identifier>
        <torque_identifier>1_ground_torque_</torque_identifier>
      </ExternalForce>
    </objects>
    <datafile>{datafile}</datafile>
  </ExternalLoads>
</OpenSimDocument>
"""


def test_the_storage_file_alone_gives_each_foot_its_columns(tmp_path):
    t, rows, (rf, rp, rm, lf) = sample()
    path = write_grf(tmp_path / "walk_grf.mot", t, rows)
    right, left = read_grf_storage(path), read_grf_storage(path, "left")
    np.testing.assert_allclose(right.t, t)
    np.testing.assert_allclose(right.force, rf, rtol=1e-9)
    np.testing.assert_allclose(right.point, rp, rtol=1e-9)
    np.testing.assert_allclose(right.torque, rm, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(left.force, lf, rtol=1e-9)
    assert (right.body, left.body) == ("calcn_r", "calcn_l")
    assert right.loaded().tolist() == (rf[:, 1] > 20.0).tolist() and not right.loaded()[0]  # 0 N at t = 0
    assert left.loaded().sum() == 5


def test_the_external_loads_file_names_its_data_relative_to_itself(tmp_path):
    t, rows, (rf, rp, rm, lf) = sample()
    (tmp_path / "data").mkdir()
    write_grf(tmp_path / "data" / "trial.mot", t, rows)
    xml = tmp_path / "loads.xml"
    xml.write_text(XML.format(frame="ground", datafile="data/trial.mot"))
    for reader in (read_external_loads, read_ground_reaction):
        right, left = reader(xml), reader(xml, side="left")
        np.testing.assert_allclose(right.force, rf, rtol=1e-9)
        np.testing.assert_allclose(right.point, rp, rtol=1e-9)
        np.testing.assert_allclose(left.force, lf, rtol=1e-9)
        assert right.body == "calcn_r" and "trial.mot" in right.source
    np.testing.assert_allclose(read_ground_reaction(tmp_path / "data" / "trial.mot").force, rf, rtol=1e-9)
    assert GROUND_REACTION_FORMATS.suffixes() == (".xml", ".mot", ".sto", ".c3d")


def test_a_foot_frame_or_file_that_cannot_be_read_is_refused_by_name(tmp_path):
    t, rows, _ = sample()
    write_grf(tmp_path / "trial.mot", t, rows)
    xml = tmp_path / "loads.xml"
    xml.write_text(XML.format(frame="calcn_r", datafile="trial.mot"))
    with pytest.raises(TrajectoryFileError, match=r"<force_expressed_in_body> is 'calcn_r'; only forces and points "
                                                  r"expressed in ground are read"):
        read_external_loads(xml)
    xml.write_text(XML.format(frame="ground", datafile="trial.mot").replace("calcn_l", "platform2"))
    with pytest.raises(TrajectoryFileError, match=r"0 ExternalForce elements act on a left foot .*calcn_r, platform2$"):
        read_external_loads(xml, "left")
    xml.write_text(XML.format(frame="ground", datafile="missing.mot"))
    with pytest.raises(ExoPinError, match="missing.mot"):
        read_external_loads(xml)
    xml.write_text("<OpenSimDocument><Model/></OpenSimDocument>")
    with pytest.raises(TrajectoryFileError, match=r"no <ExternalLoads> element"):
        read_external_loads(xml)
    xml.write_text("<ExternalLoads><objects>")
    with pytest.raises(TrajectoryFileError, match=r"not an XML file"):
        read_external_loads(xml)
    (tmp_path / "ik.mot").write_text("ik\nversion=1\nnRows=2\nnColumns=2\ninDegrees=yes\nendheader\n"
                                     "time\tknee_angle_r\n0\t1\n0.01\t2\n")
    with pytest.raises(TrajectoryFileError, match=r"no column 'ground_force_vx' \(its columns: knee_angle_r\)"):
        read_grf_storage(tmp_path / "ik.mot")
    with pytest.raises(ExoPinError, match=r"not a ground-reaction file \(\.xml, \.mot, \.sto, \.c3d\)"):
        read_ground_reaction(tmp_path / "trial.csv")
    with pytest.raises(ExoPinError, match=r"^--side: expected one of right, left, got 'both'$"):
        read_grf_storage(tmp_path / "trial.mot", "both")


def test_the_reaction_in_the_legs_frame_turns_opensim_axes_and_measures_from_the_hip(tmp_path):
    """OpenSim's Y up is the leg's z, its Z right the leg's -y (the right foot's CoP at +Z is at -y, outside the
    hip); a rotation, so lengths and the moment about the hip are kept."""
    from exo_pin.motion.grf import OPENSIM_TO_LEG

    t, rows, (rf, rp, rm, _) = sample()
    right = read_grf_storage(write_grf(tmp_path / "walk_grf.mot", t, rows))
    hip = np.array([0.15, 0.93, 0.08])
    f, p, m = right.in_leg_frame(hip)
    np.testing.assert_allclose(f[:, 2], rf[:, 1])
    np.testing.assert_allclose(f[:, 1], -rf[:, 2])
    np.testing.assert_allclose(p[:, 2], rp[:, 1] - 0.93, atol=1e-12)  # the CoP 0.93 m below the hip
    np.testing.assert_allclose(p[:, 1], -(rp[:, 2] - 0.08), atol=1e-12)
    np.testing.assert_allclose(m[:, 1], -rm[:, 2], atol=1e-12)
    assert np.allclose(OPENSIM_TO_LEG @ OPENSIM_TO_LEG.T, np.eye(3)) and np.linalg.det(OPENSIM_TO_LEG) == 1.0
    about_hip = np.cross(p, f) + m  # the same moment, seen in either frame
    np.testing.assert_allclose(about_hip, (np.cross(rp - hip, rf) + rm) @ OPENSIM_TO_LEG.T, atol=1e-9)


def test_a_c3d_is_read_for_its_force_platforms_by_its_suffix_in_any_case(tmp_path):
    """The table's .c3d row is exo_pin.motion.platforms' reader (tests/motion/test_platforms.py has the details)."""
    from exo_pin.motion.platforms import read_c3d_platforms
    from tests.motion.test_platforms import corners, feet, static, write_trial

    path = write_trial(tmp_path / "stand.c3d", [{"corners": corners((300.0, 200.0)), "load": static()}], markers=feet())
    path = path.rename(tmp_path / "stand.C3D")  # (ezc3d writes a .c3d name)
    assert GROUND_REACTION_FORMATS.lookup(path).reader is read_c3d_platforms
    right, left = read_ground_reaction(path), read_ground_reaction(path, side="left")
    np.testing.assert_allclose(right.force[0], [30.0, 700.0, 20.0], atol=1e-9)
    assert right.body == "calcn_r" and left.body == "calcn_l" and not left.loaded().any()
    assert ".c3d: a C3D file's force platforms (computed by ezc3d)" in GROUND_REACTION_FORMATS.describe()

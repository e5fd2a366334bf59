"""The xacro template: the conventions' joints and links, limits, armature, xacro parity."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import exo_pin
from exo_pin.util.resources import TEMPLATE, leg_table

XACRO = str(Path(sys.executable).with_name("xacro"))

CONVENTION = {  # docs/conventions.md: name -> axis in zero pose
    "hip_adduction": (1, 0, 0),
    "hip_flexion": (0, -1, 0),
    "hip_rotation": (0, 0, 1),
    "knee_flexion": (0, 1, 0),
    "knee_rotation": (0, 0, 1),
    "ankle_dorsiflexion": (0, -1, 0),
    "ankle_inversion": (1, 0, 0),
}


def strip_comments(xml: str) -> str:
    return re.sub(r"<!--.*?-->\s*", "", xml, flags=re.S)


def test_joints_follow_the_conventions(robot):
    root = ET.fromstring(robot.urdf)
    joints = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in joints] == list(CONVENTION)
    assert exo_pin.JOINT_NAMES == tuple(CONVENTION)
    table = {j["name"]: j for j in leg_table()["joints"]}
    for j in joints:
        name = j.get("name")
        assert tuple(float(x) for x in j.find("axis").get("xyz").split()) == CONVENTION[name]
        lim = j.find("limit")
        assert float(lim.get("lower")) == pytest.approx(math.radians(table[name]["lower_deg"]))
        assert float(lim.get("upper")) == pytest.approx(math.radians(table[name]["upper_deg"]))
        assert float(lim.get("effort")) == pytest.approx(table[name]["effort_per_kg"] * robot.subject.mass_kg)
        assert float(lim.get("velocity")) > 5.0
    links = {link.get("name") for link in root.iter("link")}
    assert {"pelvis", "thigh", "shank", "foot"} <= links
    np.testing.assert_allclose(robot.model.gravity.linear, [0, 0, -9.81])


def test_hip_range_of_motion_includes_the_gimbal(robot):
    lo, hi = robot.position_limits
    assert lo[1] < 0 < math.pi / 2 < hi[1]  # hip flexion to 120 deg: the singularity is reachable


def test_visual_geometry_for_every_segment(robot):
    parents = {robot.model.frames[g.parentFrame].name for g in robot.visual_model.geometryObjects}
    assert {"pelvis", "thigh", "shank", "foot"} <= parents


@pytest.mark.parametrize(
    ("armature", "expected"),
    [(None, [0.01] * 7), (0.0, [0.0] * 7), (0.02, [0.02] * 7),
     ([0.001 * (i + 1) for i in range(7)], [0.001 * (i + 1) for i in range(7)])],
)
def test_armature_round_trips_through_the_urdf(subject, armature, expected):
    robot = exo_pin.load_subject(subject, armature=armature, geometry=False)
    np.testing.assert_allclose(robot.armature, expected, rtol=1e-14)
    reloaded = exo_pin.load_urdf(robot.urdf, geometry=False)
    np.testing.assert_allclose(reloaded.armature, expected, rtol=1e-14)


def test_armature_override_is_checked(subject):
    with pytest.raises(ValueError, match="armature: takes one value or 7, got 2"):
        exo_pin.render_urdf(subject, armature=[0.1, 0.2])
    with pytest.raises(ValueError, match="armature: values must be finite and >= 0"):
        exo_pin.render_urdf(subject, armature=-1.0)


def test_xacro_command_line_gives_the_same_urdf(tmp_path):
    by_xacro = subprocess.run([XACRO, str(TEMPLATE), "height_in:=70", "weight_lb:=170"],
                              capture_output=True, text=True, check=True).stdout
    by_xacro_si = subprocess.run([XACRO, str(TEMPLATE), f"height_m:={70 * 0.0254!r}", f"mass_kg:={170 * 0.45359237!r}"],
                                 capture_output=True, text=True, check=True).stdout
    out = tmp_path / "subject.urdf"
    subprocess.run([sys.executable, "-m", "exo_pin.cli", "urdf", "--height-in", "70", "--weight-lb", "170",
                    "--output", str(out)], check=True, capture_output=True)
    by_exo_pin = out.read_text()
    assert strip_comments(by_xacro) == strip_comments(by_exo_pin) == strip_comments(by_xacro_si)
    assert strip_comments(by_exo_pin) == strip_comments(exo_pin.render_urdf())
    # ... and differs for another subject.
    assert strip_comments(exo_pin.render_urdf(exo_pin.Subject.from_imperial(60, 200))) != strip_comments(by_exo_pin)


def test_xacro_refuses_subjects_outside_the_formulas():
    res = subprocess.run([XACRO, str(TEMPLATE), "height_in:=20"], capture_output=True, text=True)
    assert res.returncode != 0
    assert "outside the validity of the anthropometric formulas" in res.stderr


def test_template_selects_coefficient_sets(subject):
    paper = exo_pin.load_subject(subject, geometry=False)
    winter = exo_pin.load_subject(subject, "winter", geometry=False)
    thigh = paper.model.getJointId("hip_rotation")
    assert winter.model.inertias[thigh].mass == pytest.approx(0.100 * subject.mass_kg)
    assert paper.model.inertias[thigh].mass != winter.model.inertias[thigh].mass

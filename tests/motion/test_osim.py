"""exo_pin.motion.osim: the hip centre in the pelvis frame from an OpenSim 4 or 3 model; a model without it refused."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.osim import hip_offset

OSIM4 = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="m"><JointSet><objects>
  <PinJoint name="hip_{s}">
    <socket_parent_frame>pelvis_offset</socket_parent_frame>
    <socket_child_frame>femur_offset</socket_child_frame>
    <coordinates><Coordinate name="hip_flexion_{s}"/></coordinates>
    <frames>
      <PhysicalOffsetFrame name="pelvis_offset"><socket_parent>/bodyset/{on}</socket_parent>
        <translation>-0.07 -0.066 {z}</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
      <PhysicalOffsetFrame name="femur_offset"><socket_parent>/bodyset/femur_{s}</socket_parent>
        <translation>0 0 0</translation></PhysicalOffsetFrame>
    </frames>
  </PinJoint>
</objects></JointSet></Model></OpenSimDocument>"""
OSIM3 = """<OpenSimDocument Version="30000"><Model><BodySet><objects><Body name="femur_r"><Joint>
  <CustomJoint name="hip_r"><parent_body>pelvis</parent_body><location_in_parent>-0.0707 -0.0661 0.0835</location_in_parent>
  <coordinates><Coordinate name="hip_flexion_r"/></coordinates></CustomJoint></Joint></Body></objects></BodySet></Model>
</OpenSimDocument>"""


def test_the_hip_offset_is_read_from_either_format_and_side(tmp_path):
    four, three = tmp_path / "four.osim", tmp_path / "three.osim"
    four.write_text(OSIM4.format(s="l", on="pelvis", z="-0.0835"))
    three.write_text(OSIM3)
    np.testing.assert_allclose(hip_offset(four, "left"), [-0.07, -0.066, -0.0835])
    np.testing.assert_allclose(hip_offset(three), [-0.0707, -0.0661, 0.0835])
    with pytest.raises(TrajectoryFileError, match=r"no joint 'hip_r': not an OpenSim model with a right hip"):
        hip_offset(four)
    four.write_text(OSIM4.format(s="r", on="torso", z="0.08"))
    with pytest.raises(TrajectoryFileError, match=r"hip_r's parent frame is on '/bodyset/torso', not the pelvis"):
        hip_offset(four)
    four.write_text(OSIM4.format(s="r", on="pelvis", z="x"))
    with pytest.raises(TrajectoryFileError, match=r"hip_r's parent frame translation is '-0.07 -0.066 x', not three"):
        hip_offset(four)
    with pytest.raises(ExoPinError, match=r"^--side: expected one of right, left, got 'both'$"):
        hip_offset(three, "both")
    four.write_text("<Model")
    with pytest.raises(TrajectoryFileError, match=r"not an XML file"):
        hip_offset(four)

"""exo_pin.motion.osim: the hip centre in the pelvis frame and the leg's segment lengths from an OpenSim 4 or 3 model
(the lengths checked against OpenSim itself where it is installed); a model without them refused."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.osim import _spline, hip_offset, segment_lengths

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


# --- segment_lengths -------------------------------------------------------------------------------------------

def _frame(name, parent, t="0 0 0", o="0 0 0"):
    return (f'<PhysicalOffsetFrame name="{name}"><socket_parent>{parent}</socket_parent>'
            f'<translation>{t}</translation><orientation>{o}</orientation></PhysicalOffsetFrame>')


def _axis(name, coordinate, axis, function, legacy=False):
    if legacy:
        return (f'<TransformAxis name="{name}"><function>{function}</function><coordinates>{coordinate}</coordinates>'
                f'<axis>{axis}</axis></TransformAxis>')
    return f'<TransformAxis name="{name}"><coordinates>{coordinate}</coordinates><axis>{axis}</axis>{function}</TransformAxis>'


def _fn(kind, body, scale=None):
    inner = f'<{kind} name="function">{body}</{kind}>'
    if scale is None:
        return inner
    return f'<MultiplierFunction name="function"><function>{inner}</function><scale>{scale}</scale></MultiplierFunction>'


KNEE_X = "<x>-2.0944 -1.74533 -1.39626 -1.0472 -0.698132 -0.349066 -0.174533 0.197344 0.337395 0.490178 1.52146 2.0944</x>"
KNEE_X += "<y>-0.0032 0.00179 0.00411 0.0041 0.00212 -0.001 -0.0031 -0.005227 -0.005435 -0.005574 -0.005435 -0.00525</y>"
KNEE_Y = "<x>-2.0944 -1.22173 -0.523599 -0.349066 -0.174533 0.159149 2.0944</x>"
KNEE_Y += "<y>-0.4226 -0.4082 -0.399 -0.3976 -0.3966 -0.395264 -0.396</y>"


def _knee_axes(c, legacy=False):
    """A gait2392 knee, a little twisted: constant rotations at 0, a non-unit axis, the SimmSplines scaled."""
    return "".join(_axis(*a, legacy=legacy) for a in (
        ("rotation1", c, "0 0 1", _fn("LinearFunction", "<coefficients>1 0</coefficients>")),
        ("rotation2", "", "0 1 0", _fn("Constant", "<value>0.1</value>")),
        ("rotation3", "", "1 0 0", _fn("Constant", "<value>-0.2</value>")),
        ("translation1", c, "1 0 0", _fn("SimmSpline", KNEE_X, 1.14724)),
        ("translation2", c, "0 2 0", _fn("SimmSpline", KNEE_Y, 1.14724)),
        ("translation3", "", "0 0 1", _fn("Constant", "<value>0.003</value>", 1.1))))


def _ankle_axes(c, legacy=False):
    """Translations at 0 from a polynomial, a piecewise-linear function past its end and a "natural" spline (a SimmSpline
    to OpenSim)."""
    return "".join(_axis(*a, legacy=legacy) for a in (
        ("rotation1", c, "-0.105 -0.174 0.979", _fn("LinearFunction", "<coefficients>1 0</coefficients>")),
        ("rotation2", "", "0 1 0", _fn("Constant", "<value>0</value>")),
        ("rotation3", "", "1 0 0", _fn("Constant", "<value>0</value>")),
        ("translation1", c, "1 0 0", _fn("PolynomialFunction", "<coefficients>0.5 0.2 0.004</coefficients>")),
        ("translation2", c, "0 1 0", _fn("PiecewiseLinearFunction", "<x>-1 -0.5</x><y>0.01 0.006</y>")),
        ("translation3", c, "0 0 1", _fn("NaturalCubicSpline", "<x>-1 -0.3 0.4 1</x><y>0.002 -0.001 0.004 0</y>"))))


def _osim4(s="r", joints=None):
    bodies = "".join(f'<Body name="{b}"><mass>1</mass><inertia>0.1 0.1 0.1 0 0 0</inertia></Body>'
                     for b in ("pelvis", f"femur_{s}", f"tibia_{s}", f"talus_{s}", f"calcn_{s}"))

    def joint(kind, name, coordinate, parent, child, frames, axes=""):
        coordinates = f'<Coordinate name="{coordinate}"><default_value>0.3</default_value></Coordinate>' if coordinate else ""
        axes = f"<SpatialTransform>{axes}</SpatialTransform>" if axes else ""
        return (f'<{kind} name="{name}"><socket_parent_frame>{parent}</socket_parent_frame><socket_child_frame>{child}'
                f'</socket_child_frame><coordinates>{coordinates}</coordinates><frames>{"".join(frames)}</frames>{axes}'
                f'</{kind}>')

    joints = joints or [
        joint("WeldJoint", "ground_pelvis", "", "g", "/bodyset/pelvis", [_frame("g", "/ground", "0 0.9 0", "0.1 -0.2 0.3")]),
        joint("PinJoint", "hip", f"hip_flexion_{s}", "p", "f",
              [_frame("p", "/bodyset/pelvis", "-0.07 -0.066 0.083", "0.2 0 -0.1"),
               _frame("f", f"/bodyset/femur_{s}", "0.01 0.02 -0.005", "0 0.3 0")]),
        joint("CustomJoint", "knee", f"knee_angle_{s}", "f", "t",
              [_frame("f", f"/bodyset/femur_{s}", "0.002 -0.01 0.001", "0 0 0.15"),
               _frame("t", f"/bodyset/tibia_{s}", "0 0.01 0")], _knee_axes(f"knee_angle_{s}")),
        joint("CustomJoint", "ankle", f"ankle_angle_{s}", "t2", "a", [_frame("t1", f"/bodyset/tibia_{s}", "0 -0.2 0", "0.05 0 0"),
              _frame("t2", "../t1", "0.001 -0.23 0", "0 0 -0.1"), _frame("a", f"/bodyset/talus_{s}", "0.003 0 0")],
              _ankle_axes(f"ankle_angle_{s}")),
        joint("WeldJoint", "subtalar", "", "a", "c", [_frame("a", f"/bodyset/talus_{s}", "-0.05 -0.045 0.009", "0.1 0.2 -0.3"),
              _frame("c", f"/bodyset/calcn_{s}", "0.01 0 0.002", "0 0 0.2")])]
    return (f'<?xml version="1.0" encoding="UTF-8" ?><OpenSimDocument Version="40000"><Model name="m4"><Ground name="ground"/>'
            f'<BodySet name="bodyset"><objects>{bodies}</objects></BodySet>'
            f'<JointSet name="jointset"><objects>{"".join(joints)}</objects></JointSet></Model></OpenSimDocument>')


def _osim3():
    def body(name, kind, joint, parent, t, o, coordinate="", axes=""):
        coordinates = f'<CoordinateSet><objects><Coordinate name="{coordinate}"/></objects></CoordinateSet>' if coordinate else ""
        axes = f"<SpatialTransform>{axes}</SpatialTransform>" if axes else ""
        return (f'<Body name="{name}"><mass>1</mass><inertia_xx>0.1</inertia_xx><inertia_yy>0.1</inertia_yy>'
                f'<inertia_zz>0.1</inertia_zz><Joint><{kind} name="{joint}"><parent_body>{parent}</parent_body>'
                f'<location_in_parent>{t}</location_in_parent><orientation_in_parent>{o}</orientation_in_parent>'
                f'<location>0 0 0</location><orientation>0 0 0</orientation>{coordinates}{axes}</{kind}></Joint></Body>')

    bodies = "".join((
        '<Body name="ground"><mass>0</mass><Joint/></Body>',
        body("pelvis", "WeldJoint", "ground_pelvis", "ground", "0 0.9 0", "0.1 -0.2 0.3"),
        body("femur_r", "PinJoint", "hip_r", "pelvis", "-0.07 -0.066 0.083", "0.2 0 -0.1", "hip_flexion_r"),
        body("tibia_r", "CustomJoint", "knee_r", "femur_r", "0.002 -0.01 0.001", "0 0 0.15", "knee_angle_r",
             _knee_axes("knee_angle_r", legacy=True)),
        body("talus_r", "CustomJoint", "ankle_r", "tibia_r", "0.001 -0.43 0", "0.05 0 -0.1", "ankle_angle_r",
             _ankle_axes("ankle_angle_r", legacy=True)),
        body("calcn_r", "WeldJoint", "subtalar_r", "talus_r", "-0.05 -0.045 0.009", "0.1 0.2 -0.3")))
    return (f'<?xml version="1.0" encoding="UTF-8" ?><OpenSimDocument Version="30000"><Model name="m3"><BodySet><objects>'
            f'{bodies}</objects></BodySet></Model></OpenSimDocument>')


def _opensim_lengths(opensim, path, side, origins):
    """OpenSim's own: every coordinate at 0, the joints' child frames (or the bodies' origins) in the ground."""
    model = opensim.Model(str(path))
    state = model.initSystem()
    for coordinate in model.getCoordinateSet():
        coordinate.setValue(state, 0.0, False)
    model.realizePosition(state)
    child = {j.getChildFrame().findBaseFrame().getName(): j.getChildFrame() for j in model.getJointSet()}
    frames = [model.getBodySet().get(f"{b}_{side}") if origins else child[f"{b}_{side}"] for b in ("femur", "tibia", "talus")]
    hip, knee, ankle = (np.array(f.getPositionInGround(state).to_numpy()) for f in frames)
    heel = np.array(model.getBodySet().get(f"calcn_{side}").getPositionInGround(state).to_numpy())
    return np.linalg.norm(knee - hip), np.linalg.norm(ankle - knee), ankle[1] - heel[1]


def test_segment_lengths_agree_with_opensim_in_either_format(tmp_path):
    opensim = pytest.importorskip("opensim", reason="the check against OpenSim needs the opensim package")
    opensim.Logger.setLevelString("error")
    four, three, left = tmp_path / "four.osim", tmp_path / "three.osim", tmp_path / "left.osim"
    four.write_text(_osim4())
    three.write_text(_osim3())
    left.write_text(_osim4("l"))
    for path, side, origins in ((four, "r", False), (three, "r", True), (three, "r", False), (left, "l", False)):
        got = segment_lengths(path, "right" if side == "r" else "left")
        want = _opensim_lengths(opensim, path, side, origins)
        np.testing.assert_allclose((got.thigh_m, got.shank_m, got.ankle_height_m), want, rtol=0, atol=1e-9)
    assert 0.4 < got.thigh_m < 0.5 and 0.4 < got.shank_m < 0.5 and 0.02 < got.ankle_height_m < 0.07


def test_the_simm_spline_is_opensims(tmp_path):
    opensim = pytest.importorskip("opensim", reason="the check against OpenSim needs the opensim package")
    x = np.array([-2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944])
    y = np.array([-0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396])
    for n in (2, 3, 4, 7):
        spline = opensim.SimmSpline()
        for a, b in zip(x[:n], y[:n]):
            spline.addPoint(float(a), float(b))
        for at in (-3.0, x[0], -1.0, -0.4, x[1], 0.0, 0.1, 1.5, x[n - 1], 3.0):
            assert _spline(x[:n], y[:n], at) == pytest.approx(spline.calcValue(opensim.Vector(1, at)),
                                                                              abs=1e-12)


def _joint(kind, name, parent, child, t):
    return (f'<{kind} name="{name}"><socket_parent_frame>p</socket_parent_frame><socket_child_frame>{child}'
            f'</socket_child_frame><frames>{_frame("p", parent, t)}</frames></{kind}>')


def hand_made_leg(s="r", calcn=True, knee_on="femur", kind="PinJoint"):
    """An OpenSim 4 model's text: thigh 0.4 m, shank 0.43 m, ankle height 0.04 m, hip at (-0.07, -0.066, 0.083)."""
    joint = _joint
    joints = [joint("FreeJoint", "ground_pelvis", "/ground", "/bodyset/pelvis", "0 0.9 0"),
              joint("BallJoint", "hip", "/bodyset/pelvis", f"/bodyset/femur_{s}", "-0.07 -0.066 0.083"),
              joint(kind, "knee", f"/bodyset/{knee_on}_{s}" if knee_on != "pelvis" else "/bodyset/pelvis",
                    f"/bodyset/tibia_{s}", "0 -0.4 0"),
              joint("PinJoint", "ankle", f"/bodyset/tibia_{s}", f"/bodyset/talus_{s}", "0 -0.43 0")]
    if calcn:
        joints.append(joint("WeldJoint", "subtalar", f"/bodyset/talus_{s}", f"/bodyset/calcn_{s}", "-0.05 -0.04 0.01"))
    return _osim4(s, joints)


def test_segment_lengths_of_a_hand_made_leg(tmp_path):
    leg = hand_made_leg
    path = tmp_path / "leg.osim"
    for s, side in (("r", "right"), ("l", "left")):
        path.write_text(leg(s))
        got = segment_lengths(path, side)
        assert (got.thigh_m, got.shank_m, got.ankle_height_m) == pytest.approx((0.4, 0.43, 0.04), abs=1e-15)
        assert got.thigh_from == f"{path}: joint 'hip' (femur_{s}) to joint 'knee' (tibia_{s}), centres"
    assert got.ankle_height_from == (f"{path}: joint 'ankle' (talus_l) centre above the origin of calcn_l "
                                      f"(through joint 'subtalar'), ground Y")
    with pytest.raises(TrajectoryFileError,
                       match=r"no joint has the body 'femur_r' as its child: not an OpenSim model with a right leg"):
        segment_lengths(path)
    path.write_text(leg("r", calcn=False))
    with pytest.raises(TrajectoryFileError, match=r"leg.osim: no joint has the body 'calcn_r' as its child") as err:
        segment_lengths(path)
    assert err.value.option == "--model" and err.value.file == str(path)
    path.write_text(leg("r", knee_on="pelvis"))
    with pytest.raises(TrajectoryFileError, match=r"the joint 'knee' of 'tibia_r' hangs from 'pelvis', not 'femur_r'"):
        segment_lengths(path)
    path.write_text(leg("r", kind="EllipsoidJoint"))
    with pytest.raises(TrajectoryFileError, match=r"joint 'knee' is a EllipsoidJoint, whose pose at 0 is not read"):
        segment_lengths(path)
    path.write_text(leg("r").replace("/bodyset/talus_r</socket_parent>", "/bodyset/astragalus</socket_parent>", 1))
    with pytest.raises(TrajectoryFileError, match=r"frame 'p''s parent '/bodyset/astragalus' is not a component"):
        segment_lengths(path)
    path.write_text(_osim4().replace('<SimmSpline name="function">', '<GCVSpline name="function">', 1)
                    .replace("</SimmSpline></function><scale>1.14724", "</GCVSpline></function><scale>1.14724", 1))
    with pytest.raises(TrajectoryFileError, match=r"joint 'knee''s translation1 is a GCVSpline, not one of Constant"):
        segment_lengths(path)
    path.write_text(_osim4().replace("<x>-1 -0.5</x>", "<x>-1 -1</x>"))
    with pytest.raises(TrajectoryFileError, match=r"PiecewiseLinearFunction needs two or more points with x increasing"):
        segment_lengths(path)
    with pytest.raises(ExoPinError, match=r"^--side: expected one of right, left, got 'both'$"):
        segment_lengths(path, "both")
    path.write_text("<Model")
    with pytest.raises(TrajectoryFileError, match=r"not an XML file"):
        segment_lengths(path)

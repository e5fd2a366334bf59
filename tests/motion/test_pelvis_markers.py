"""exo_pin.motion.pelvis_markers: the pelvis frame from LASI, RASI and the PSIS (or SACR) markers of a C3D, its
OpenSim angles, the Harrington hip centre, through pelvis_motion; a missing marker or an unbridgeable gap refused."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.grf import OPENSIM_TO_LEG
from exo_pin.motion.pelvis import pelvis_motion
from exo_pin.motion.pelvis_markers import harrington_hip, pelvis_from_c3d, pelvis_markers
from exo_pin.motion.platforms import LAB_TO_OPENSIM

RATE, N = 100.0, 120
T = np.arange(N) / RATE
W, D = 0.25, 0.16  # pelvis width and depth, m
LOCAL = {"LASI": (0.0, 0.0, -W / 2), "RASI": (0.0, 0.0, W / 2), "LPSI": (-D, 0.0, -0.045), "RPSI": (-D, 0.0, 0.045),
         "SACR": (-D, 0.0, 0.0)}  # in the pelvis frame (OpenSim axes), the PSIS midpoint on -X


def motion(t):
    """Tilt 10 deg, list 5 deg and a slow rotation, each swaying; the pelvis walking forward at 1.2 m/s."""
    angles = np.radians(np.column_stack([10 + 3 * np.sin(2 * np.pi * t), 5 + 2 * np.cos(2 * np.pi * t),
                                         4 * np.sin(np.pi * t)]))
    origin = np.column_stack([0.3 + 1.2 * t, 0.95 + 0.02 * np.sin(4 * np.pi * t), 0.01 * np.sin(2 * np.pi * t)])
    return angles, origin


def write_pelvis(path, names=tuple(LOCAL), gaps=(), prefix="Pat:", units="mm"):
    """A C3D of the pelvis markers in the lab (Z up: the lab's vector is LAB_TO_OPENSIM.T @ OpenSim's), ``gaps``:
    (label, first frame index, count) marked invalid."""
    import ezc3d
    from scipy.spatial.transform import Rotation

    angles, origin = motion(T)
    R = Rotation.from_euler("ZXY", angles).as_matrix()
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [RATE]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(prefix + n for n in names)
    c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    scale = {"mm": 1000.0, "m": 1.0}[units]
    pts = np.ones((4, len(names), N))
    for k, name in enumerate(names):
        ground = origin + R @ np.array(LOCAL[name.upper()])
        pts[:3, k, :] = (ground @ LAB_TO_OPENSIM).T * scale
    residuals = np.zeros((1, len(names), N))
    for label, start, count in gaps:
        residuals[0, list(names).index(label), start:start + count] = -1.0
    c["data"]["points"] = pts
    c["data"]["meta_points"] = {"residuals": residuals, "camera_masks": np.zeros((7, len(names), N), dtype=bool)}
    c.write(str(path))
    return path


def test_the_markers_give_the_pelvis_rotation_and_harringtons_hip_centre(tmp_path):
    m = pelvis_markers(write_pelvis(tmp_path / "walk.c3d"))
    angles, origin = motion(T)
    np.testing.assert_allclose(m.t, T, atol=1e-12)
    np.testing.assert_allclose(m.angles, angles, atol=2e-6)  # float32 marker coordinates (mm): 4e-7 rad measured
    np.testing.assert_allclose(m.origin, origin, atol=1e-7)
    assert m.width == pytest.approx(W, abs=1e-6) and m.depth == pytest.approx(D, abs=1e-6)
    hip = np.array([-0.24 * D - 0.0099, -0.30 * W - 0.0109, 0.33 * W + 0.0073])  # Harrington et al. 2007, in m
    np.testing.assert_allclose(m.hip_offset, hip, atol=1e-6)
    np.testing.assert_allclose(harrington_hip(W, D, "left"), hip * [1, 1, -1])
    assert "pelvis from LASI, RASI, LPSI, RPSI; hip by Harrington et al. 2007" in m.source


def test_pelvis_from_c3d_is_pelvis_motion_of_the_markers_angles(tmp_path):
    """The same path as an IK file's pelvis: the motion equals pelvis_motion of the exact angles and origin (the
    splines' smoothing of 1e-6 m marker rounding aside), the hip centre at origin + R h in the leg's axes."""
    from scipy.spatial.transform import Rotation

    path = write_pelvis(tmp_path / "walk.c3d")
    at = T[10:-10]
    got = pelvis_from_c3d(path, at=at)
    angles, origin = motion(T)
    hip = harrington_hip(W, D)
    ref = pelvis_motion(T, angles, origin, hip, at)
    np.testing.assert_allclose(got.rotation, ref.rotation, atol=1e-6)  # 2e-7, 3e-8 m, 4e-6 m/s measured
    np.testing.assert_allclose(got.position, ref.position, atol=1e-6)
    np.testing.assert_allclose(got.velocity, ref.velocity, atol=1e-4)
    a, o = motion(at)
    R = Rotation.from_euler("ZXY", a).as_matrix()
    np.testing.assert_allclose(got.position, (o + R @ hip) @ OPENSIM_TO_LEG.T, atol=1e-6)
    left = pelvis_from_c3d(path, side="left", at=at)
    np.testing.assert_allclose(left.position, (o + R @ (hip * [1, 1, -1])) @ OPENSIM_TO_LEG.T, atol=1e-5)


def test_sacr_stands_for_the_psis_and_a_missing_marker_is_refused_by_name(tmp_path):
    sacr = pelvis_markers(write_pelvis(tmp_path / "sacr.c3d", names=("LASI", "RASI", "sacr")))
    np.testing.assert_allclose(sacr.angles, motion(T)[0], atol=1e-6)
    assert "LASI, RASI, SACR" in sacr.source
    with pytest.raises(TrajectoryFileError, match=r"no RASI marker: the pelvis needs LASI, RASI and LPSI with RPSI, "
                                                  r"or SACR") as err:
        pelvis_markers(write_pelvis(tmp_path / "a.c3d", names=("LASI", "LPSI", "RPSI")))
    assert err.value.column == "RASI" and err.value.file.endswith("a.c3d") and "\n" not in str(err.value)
    with pytest.raises(TrajectoryFileError, match=r"no RPSI marker \(nor SACR\)"):
        pelvis_markers(write_pelvis(tmp_path / "b.c3d", names=("LASI", "RASI", "LPSI")))
    metres = write_pelvis(tmp_path / "m.c3d", units="m")  # then called mm: a pelvis a thousandth the size
    _set_units(metres, "mm")
    with pytest.raises(TrajectoryFileError, match=r"a pelvis width of 0.00025 m, outside 0.1-0.5 m: .*POINT:UNITS"):
        pelvis_markers(metres)
    with pytest.raises(ExoPinError, match="^gaps: expected one of refuse, fill, trim"):
        pelvis_markers(metres, gaps="bridge")


def _set_units(path, units):
    import ezc3d

    c = ezc3d.c3d(str(path))
    c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    c.write(str(path))


def test_a_short_gap_is_bridged_and_a_long_one_refused_naming_the_marker_and_frames(tmp_path):
    short = pelvis_markers(write_pelvis(tmp_path / "short.c3d", gaps=[("RPSI", 40, 3)]))
    np.testing.assert_allclose(short.angles, motion(T)[0], atol=1e-4)
    assert "gaps filled: 3 gaps, 9 samples, the longest 0.04 s (RPSI.X frames 41-43)" in short.source  # X, Y, Z
    path = write_pelvis(tmp_path / "long.c3d", gaps=[("LASI", 40, 20)])
    with pytest.raises(TrajectoryFileError, match=r"frames 41-60, column LASI.X: a gap of 0.21 s, longer than the "
                                                  r"0.1 s --gaps fill bridges") as err:
        pelvis_from_c3d(path)
    assert err.value.column == "LASI.X" and err.value.row == 41
    with pytest.raises(TrajectoryFileError, match=r"frames 41-60, column LASI.X: missing"):
        pelvis_markers(path, gaps="refuse")
    trimmed = pelvis_markers(path, gaps="trim")
    np.testing.assert_allclose(trimmed.t, T[60:], atol=1e-12)

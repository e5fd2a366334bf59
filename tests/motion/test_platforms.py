"""exo_pin.motion.platforms: a C3D's force platforms as ezc3d computes them, each contact given to a foot by its
markers or by the gait events, a foot on two platforms combined, and what cannot be read refused in one line.

The files are written here with ezc3d: each platform's analog channels are what a plate measures (the action of
the foot on it, in the plate's own axes, moments about its transducer), built from a known reaction in the lab."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.platforms import LAB_TO_OPENSIM, read_c3d_platforms

RATE, RATIO = 100.0, 10
N_FRAMES = 100
NA = N_FRAMES * RATIO
TA = np.arange(NA) / (RATE * RATIO)
CAL4 = np.array([[2.0, 0.1, 0, 0, 0, 0], [0.05, 1.5, 0, 0, 0, 0], [0, 0, 3.0, 0, 0, 0.02],
                 [0, 0, 0, 1.2, 0.1, 0], [0, 0, 0.01, 0, 0.9, 0], [0, 0, 0, 0, 0, 1.1]])


def _int(c, group, name, value):
    import ezc3d

    c.add_parameter(group, name, np.asarray(value, dtype=float))
    c["parameters"][group][name]["type"] = ezc3d.ezc3d.INT
    c["parameters"][group][name]["value"] = np.asarray(value, dtype=int)


def corners(centre, size=(600.0, 400.0), down=True):
    """A plate's corners in the lab (mm): C3D's order, corner 1 in the plate's +x +y quadrant; ``down``: the
    plate's z points down (x along the lab's X, y along -Y), as AMTI's and Kistler's."""
    (cx, cy), (hx, hy) = centre, (size[0] / 2, size[1] / 2)
    xy = [(cx + hx, cy - hy), (cx - hx, cy - hy), (cx - hx, cy + hy), (cx + hx, cy + hy)] if down else [
        (cx + hx, cy + hy), (cx - hx, cy + hy), (cx - hx, cy - hy), (cx + hx, cy - hy)]
    return np.array([[x, y, 0.0] for x, y in xy]).T


def channels(plate, force, cop, free):
    """The analog channels of a plate whose foot gets ``force`` (N) at ``cop`` (mm) with free moment ``free``
    (N mm about the lab's Z), ezc3d's model inverted: the plate measures the opposite, in its axes."""
    c = plate["corners"]
    x, y = c[:, 0] - c[:, 1], c[:, 0] - c[:, 3]
    z = np.cross(x, y)
    y = np.cross(z, x)
    R = np.column_stack([v / np.linalg.norm(v) for v in (x, y, z)])  # the plate's axes in the lab
    f = -force @ R
    p = (cop - c.mean(axis=1)) @ R
    p[:, 2] = 0.0
    m = np.cross(p, f) + (np.column_stack([0 * free, 0 * free, -free]) @ R)
    origin = np.asarray(plate.get("origin", (0.0, 0.0, 40.0)))
    origin = -origin if origin[2] > 0 else origin
    data = np.column_stack([f, m - np.cross(f, origin)])
    if plate.get("type", 2) == 4:
        data = data @ np.linalg.inv(plate.get("cal", CAL4)).T
    return data


def write_trial(path, plates, markers=None, events=(), point_units="mm", analog_units=None, fp_group=True,
                first_frame=0):
    """A C3D of ``N_FRAMES`` at ``RATE`` with analogs at ``RATIO`` times it: each plate a dict (``corners``,
    ``type``, ``load``: force, cop, free per analog sample; ``cal``; ``cal_matrix``: False for none), ``markers``
    label -> (N_FRAMES, 3) mm, ``events`` (context, label, time)."""
    import ezc3d

    c = ezc3d.c3d()
    markers = markers or {"PAD": np.ones((N_FRAMES, 3))}
    c["parameters"]["POINT"]["RATE"]["value"] = [RATE]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(markers)
    c["parameters"]["POINT"]["UNITS"]["value"] = [point_units]
    pts = np.ones((4, len(markers), N_FRAMES))
    for k, xyz in enumerate(markers.values()):
        pts[:3, k, :] = np.asarray(xyz, dtype=float).T
    c["data"]["points"] = pts
    data = [channels(p, *p["load"]) for p in plates]
    analogs = np.hstack(data) if data else np.zeros((NA, 1))
    c["parameters"]["ANALOG"]["RATE"]["value"] = [RATE * RATIO]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(f"A{i + 1}" for i in range(analogs.shape[1]))
    c["parameters"]["ANALOG"]["UNITS"]["value"] = list(analog_units or (["N"] * 3 + ["Nmm"] * 3) * len(plates) or ["V"])
    c["data"]["analogs"] = analogs.T[None]
    if not plates:
        _int(c, "FORCE_PLATFORM", "USED", [0])
    else:
        _int(c, "FORCE_PLATFORM", "USED", [len(plates)])
        _int(c, "FORCE_PLATFORM", "TYPE", [p.get("type", 2) for p in plates])
        c.add_parameter("FORCE_PLATFORM", "CORNERS", np.stack([p["corners"] for p in plates], axis=2))
        c.add_parameter("FORCE_PLATFORM", "ORIGIN", np.array([p.get("origin", (0.0, 0.0, 40.0)) for p in plates]).T)
        _int(c, "FORCE_PLATFORM", "CHANNEL", np.arange(1, 6 * len(plates) + 1).reshape(len(plates), 6).T)
        if any(p.get("type", 2) == 4 and p.get("cal_matrix", True) for p in plates):
            c.add_parameter("FORCE_PLATFORM", "CAL_MATRIX", np.stack([p.get("cal", CAL4) for p in plates], axis=2))
    c["header"]["points"]["first_frame"] = first_frame
    for context, label, time in events:
        c.add_event([0, float(time)], context=context, label=label)
    c.write(str(path))
    if not fp_group:  # ezc3d writes the group always: rename it in the parameter section
        raw = path.read_bytes()
        assert raw.count(b"FORCE_PLATFORM") == 1
        path.write_bytes(raw.replace(b"FORCE_PLATFORM", b"FORCE_PLATFORX"))
    return path


def static(force=(30.0, -20.0, 700.0), cop=(310.0, 180.0, 0.0), free=5000.0, on=None):
    on = np.ones(NA, dtype=bool) if on is None else on
    f = np.where(on[:, None], np.asarray(force, float), 0.0)
    p = np.broadcast_to(np.asarray(cop, float), (NA, 3)).copy()
    return f, p, np.where(on, free, 0.0)


def feet(right=(310.0, 180.0), left=(310.0, 900.0), height=50.0):
    """Heel, toe and ankle markers of each foot, the foot 200 mm long along X, its middle at the given point."""
    out = {}
    for side, (x, y) in (("R", right), ("L", left)):
        for name, dx, z in (("HEE", -100.0, height), ("TOE", 100.0, height / 2), ("ANK", -60.0, 2 * height)):
            out[f"{side}{name}"] = np.tile([x + dx, y, z], (N_FRAMES, 1))
    return out


def test_a_static_load_on_a_type_2_platform_reads_back_in_opensims_axes_and_si(tmp_path):
    """The force, centre of pressure and free moment put in come back (exactly here: the channels' float32 holds
    them), turned into OpenSim's axes (X_os = X_lab, Y_os = Z_lab, Z_os = -Y_lab) and mm into m."""
    plate = {"corners": corners((300.0, 200.0)), "load": static()}
    path = write_trial(tmp_path / "stand.c3d", [plate], markers=feet())
    grf = read_c3d_platforms(path)
    assert grf.body == "calcn_r" and "platform 1 under the right foot, by the markers" in grf.source
    np.testing.assert_allclose(grf.t, TA, atol=1e-12)
    np.testing.assert_allclose(grf.force, np.tile([30.0, 700.0, 20.0], (NA, 1)), atol=1e-9)
    np.testing.assert_allclose(grf.point, np.tile([0.310, 0.0, -0.180], (NA, 1)), atol=1e-12)
    np.testing.assert_allclose(grf.torque, np.tile([0.0, 5.0, 0.0], (NA, 1)), atol=1e-9)
    assert np.allclose(LAB_TO_OPENSIM @ [0, 0, 1], [0, 1, 0]) and np.linalg.det(LAB_TO_OPENSIM) == 1.0
    left = read_c3d_platforms(path, "left")
    assert left.body == "calcn_l" and not left.loaded().any() and np.all(left.torque == 0)


def test_a_plate_whose_z_is_up_reads_the_same_and_times_start_at_the_first_frame(tmp_path):
    plate = {"corners": corners((300.0, 200.0), down=False), "load": static(), "origin": (0.0, 0.0, -35.0)}
    grf = read_c3d_platforms(write_trial(tmp_path / "up.c3d", [plate], markers=feet(), first_frame=20))
    np.testing.assert_allclose(grf.t, 0.2 + TA, atol=1e-12)  # frame 21 at 0.2 s, as c3d_table's points
    np.testing.assert_allclose(grf.force[0], [30.0, 700.0, 20.0], atol=1e-4)
    np.testing.assert_allclose(grf.point[0], [0.310, 0.0, -0.180], atol=1e-6)
    np.testing.assert_allclose(grf.torque[0], [0.0, 5.0, 0.0], atol=1e-5)


def test_a_type_4_platform_goes_through_its_calibration_matrix(tmp_path):
    plate = {"corners": corners((300.0, 200.0)), "type": 4, "load": static((-40.0, 25.0, 650.0), (250.0, 260.0, 0.0),
                                                                             -3000.0)}
    grf = read_c3d_platforms(write_trial(tmp_path / "cal.c3d", [plate], markers=feet(right=(250.0, 260.0))))
    # the raw channels' float32 rounding, through the matrix: 1e-5 N, 3e-9 m, 2e-7 N m measured
    np.testing.assert_allclose(grf.force, np.tile([-40.0, 650.0, -25.0], (NA, 1)), atol=1e-4)
    np.testing.assert_allclose(grf.point, np.tile([0.250, 0.0, -0.260], (NA, 1)), atol=1e-8)
    np.testing.assert_allclose(grf.torque, np.tile([0.0, -3.0, 0.0], (NA, 1)), atol=1e-6)


def walk():
    """Right foot on plate 1 (0-0.55 s), left on plate 2 (0.4-0.99 s), each COP rolling forward."""
    p1, p2 = corners((300.0, 200.0)), corners((900.0, 400.0))
    r_on, l_on = TA < 0.55, TA >= 0.4
    s = np.clip(TA / 0.55, 0, 1)
    r = (np.column_stack([40 * np.sin(np.pi * s), 0 * s, 300 + 500 * np.sin(np.pi * s)]) * r_on[:, None],
         np.column_stack([220 + 160 * s, 200 + 0 * s, 0 * s]), 2000 * s * r_on)
    u = np.clip((TA - 0.4) / 0.59, 0, 1)
    left = (np.column_stack([30 * np.sin(np.pi * u), 10 + 0 * u, 300 + 450 * np.sin(np.pi * u)]) * l_on[:, None],
            np.column_stack([820 + 160 * u, 400 + 0 * u, 0 * u]), -1500 * u * l_on)
    marks = feet(right=(300.0, 200.0), left=(900.0, 400.0))
    events = [("Right", "Foot Strike", 0.0), ("Left", "Foot Strike", 0.4), ("Right", "Foot Off", 0.55)]
    return [{"corners": p1, "load": r}, {"corners": p2, "load": left}], marks, events, (r_on, r), (l_on, left)


@pytest.mark.parametrize("how", ["markers", "events"])
def test_two_feet_on_two_platforms_each_get_their_own_by_markers_or_by_events(tmp_path, how):
    plates, marks, events, (r_on, r), (l_on, left) = walk()
    path = write_trial(tmp_path / "walk.c3d", plates, markers=marks if how == "markers" else None,
                       events=events if how == "events" else ())
    for side, on, (f, p, tz) in (("right", r_on, r), ("left", l_on, left)):
        grf = read_c3d_platforms(path, side)
        assert f"by the {how}" in grf.source
        loaded = on & (f[:, 2] > 20.0)
        np.testing.assert_array_equal(grf.loaded(), loaded)
        np.testing.assert_allclose(grf.force[loaded], f[loaded] @ LAB_TO_OPENSIM.T, atol=1e-3)
        np.testing.assert_allclose(grf.point[loaded], p[loaded] @ LAB_TO_OPENSIM.T / 1000, atol=1e-6)
        np.testing.assert_allclose(grf.torque[loaded, 1], tz[loaded] / 1000, atol=1e-5)
        assert np.all(grf.force[~loaded] == 0) and np.all(np.isfinite(grf.point))
        first = np.flatnonzero(loaded)[0]
        np.testing.assert_allclose(grf.point[:first], np.tile(grf.point[first], (first, 1)))  # held, not at 0
    with pytest.raises(ExoPinError, match="^assign: expected one of auto, markers, events"):
        read_c3d_platforms(path, assign="nearest")


def test_a_foot_on_two_platforms_is_one_wrench_its_cop_on_the_floor(tmp_path):
    """Heel on plate 1, forefoot on plate 2: the sum of the forces, at a COP on the floor about which the two
    platforms' moments leave only a free moment about the vertical (N m, OpenSim's Y)."""
    f1, c1, t1 = np.array([20.0, 5.0, 400.0]), np.array([560.0, 200.0, 0.0]), 1000.0
    f2, c2, t2 = np.array([-10.0, 8.0, 300.0]), np.array([640.0, 210.0, 0.0]), -400.0
    plates = [{"corners": corners((300.0, 200.0)), "load": static(f1, c1, t1)},
              {"corners": corners((900.0, 200.0)), "load": static(f2, c2, t2)}]
    marks = feet(right=(600.0, 205.0), left=(300.0, 700.0))
    grf = read_c3d_platforms(write_trial(tmp_path / "straddle.c3d", plates, markers=marks))
    assert "platforms 1, 2 under the right foot" in grf.source
    L = LAB_TO_OPENSIM
    np.testing.assert_allclose(grf.force[0], L @ (f1 + f2), atol=1e-3)
    P, M = grf.point[0], grf.torque[0]
    assert P[1] == pytest.approx(0.0, abs=1e-9) and M[0] == M[2] == 0.0  # on the floor; a vertical free moment
    about_origin = np.cross(P, grf.force[0]) + M
    expected = L @ (np.cross(c1, f1) + [0, 0, t1] + np.cross(c2, f2) + [0, 0, t2]) / 1000
    np.testing.assert_allclose(about_origin, expected, atol=1e-5)
    assert 0.56 < P[0] < 0.64  # between the two COPs


def test_contacts_no_foot_can_be_told_for_are_refused_naming_why(tmp_path):
    plates, marks, events, *_ = walk()
    bare = write_trial(tmp_path / "bare.c3d", plates)
    with pytest.raises(TrajectoryFileError, match=r"no RHEE/RTOE/RANK marker for the right foot and no LHEE/LTOE/LANK "
                                                  r"marker for the left foot and no Foot Strike/Foot Off events"):
        read_c3d_platforms(bare)
    one = write_trial(tmp_path / "one.c3d", plates, markers={k: v for k, v in marks.items() if k.startswith("R")})
    with pytest.raises(TrajectoryFileError, match="no LHEE/LTOE/LANK marker for the left foot: cannot tell which foot"):
        read_c3d_platforms(one, assign="markers")
    with pytest.raises(TrajectoryFileError, match="^.*one.c3d: no Foot Strike/Foot Off events .*: cannot tell") as err:
        read_c3d_platforms(one, assign="events")
    assert err.value.option == "--grf" and err.value.file == str(one) and "\n" not in str(err.value)
    far = write_trial(tmp_path / "far.c3d", plates, markers={k: v * 1000 for k, v in marks.items()})  # m as mm
    with pytest.raises(TrajectoryFileError, match=r"platform 1 at 0.000-0.549 s: the centre of pressure is .* m from "
                                                  r"the nearest foot's markers"):
        read_c3d_platforms(far)
    f, cop, tz = static()
    cop[:, 1] = np.where(TA < 0.5, 120.0, 280.0)  # the load passes from one foot to the other on one platform
    both = {"corners": corners((300.0, 200.0)), "load": (f, cop, tz)}
    marks = feet(right=(300.0, 120.0), left=(300.0, 280.0))
    with pytest.raises(TrajectoryFileError, match="two feet on one platform cannot be told apart"):
        read_c3d_platforms(write_trial(tmp_path / "both.c3d", [both], markers=marks))


@pytest.mark.parametrize("change, message", [
    ({"fp_group": False}, r"no force platforms \(no FORCE_PLATFORM group, or its USED is 0\)"),
    ({"plates": []}, r"no force platforms \(no FORCE_PLATFORM group, or its USED is 0\)"),
    ({"type": 4, "cal_matrix": False}, r"platform 1 \(TYPE 4\) has no FORCE_PLATFORM:CAL_MATRIX: a platform without "
                                       "calibration"),
    ({"type": 5}, "platform 1 is of TYPE 5, which ezc3d cannot compute"),
    ({"analog_units": ["N"] * 3 + ["Nm"] * 3}, r"platform 1: analog channel 4 is in 'Nm', ezc3d reads it in Nmm"),
    ({"point_units": "in"}, "POINT:UNITS is 'in'; expected mm, cm or m"),
    ({"load": static(force=(10.0, 700.0, 30.0))}, r"platform 1's loaded force is not along the lab's Z but mostly its "
                                                  r"Y \(median \|Fz\|/\|F\| 0.04\): exo_pin takes the lab's Z as up"),
])
def test_a_file_whose_platforms_cannot_be_read_is_refused_in_one_line(tmp_path, change, message):
    plate = {"corners": corners((300.0, 200.0)), "load": change.pop("load", static())}
    plate.update({k: change.pop(k) for k in ("type", "cal_matrix") if k in change})
    plates = change.pop("plates", [plate])
    path = write_trial(tmp_path / "bad.c3d", plates, markers=feet(), **change)
    with pytest.raises(TrajectoryFileError, match=message) as err:
        read_c3d_platforms(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value) and err.value.option == "--grf"


def test_a_platform_whose_analog_channels_are_missing_is_refused(tmp_path):
    import ezc3d

    path = write_trial(tmp_path / "short.c3d", [{"corners": corners((300.0, 200.0)), "load": static()}],
                       markers=feet())
    c = ezc3d.c3d(str(path))
    c["parameters"]["FORCE_PLATFORM"]["CHANNEL"]["value"] = np.array([[1], [2], [3], [4], [5], [9]])
    c.write(str(path))
    with pytest.raises(TrajectoryFileError, match=r"platform 1: its analog channels are missing \(FORCE_PLATFORM:"
                                                  r"CHANNEL names channel 9, the file has 6\)"):
        read_c3d_platforms(path)
    with pytest.raises(TrajectoryFileError, match="no such file"):
        read_c3d_platforms(tmp_path / "none.c3d")
    (tmp_path / "text.c3d").write_text("not a c3d\n")
    with pytest.raises(TrajectoryFileError, match="not a C3D file ezc3d can read"):
        read_c3d_platforms(tmp_path / "text.c3d")


def test_a_type_3_platform_with_a_calibration_ezc3d_would_not_apply_is_refused(tmp_path):
    import ezc3d

    plate = {"corners": corners((300.0, 200.0)), "load": static()}
    path = write_trial(tmp_path / "kistler.c3d", [plate, dict(plate)], markers=feet())  # 12 channels
    c = ezc3d.c3d(str(path))
    fp = c["parameters"]["FORCE_PLATFORM"]
    fp["USED"]["value"], fp["TYPE"]["value"] = np.array([1]), np.array([3])
    fp["CHANNEL"]["value"] = np.arange(1, 9)[:, None]
    c.add_parameter("FORCE_PLATFORM", "CAL_MATRIX", (2.0 * np.eye(8))[:, :, None])
    c.write(str(path))
    with pytest.raises(TrajectoryFileError, match=r"platform 1 \(TYPE 3\) has a CAL_MATRIX other than the identity, "
                                                  r"which ezc3d does not apply"):
        read_c3d_platforms(path)

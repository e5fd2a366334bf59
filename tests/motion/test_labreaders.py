"""A gait-lab table as the leg's trajectory (exo_pin.motion.labreaders): the readers the trajectory table and
exo_pin.motion.gaitlab hand on, and the one line that says how a file was read. The files' readings in full are
tests/motion/test_gaitlab.py's."""

from __future__ import annotations

import numpy as np
import pytest

import exo_pin.motion.gaitlab as gaitlab
from exo_pin.errors import ExoPinError
from exo_pin.motion.formats import trajectory_format
from exo_pin.motion.labreaders import SIDES, GaitLabSource, RecordedTrajectory, read_c3d, read_storage
from exo_pin.motion.mappings import Channel
from exo_pin.util.resources import JOINT_NAMES

from .test_gaitlab import T, angles_deg, expected, opensim_columns, write_c3d, write_storage


def test_one_implementation_behind_the_door_and_the_table():
    """gaitlab re-exports these very objects, and the table reads with them: no second copy to drift."""
    assert (gaitlab.read_storage, gaitlab.read_c3d, gaitlab.GaitLabSource, gaitlab.RecordedTrajectory, gaitlab.SIDES) \
        == (read_storage, read_c3d, GaitLabSource, RecordedTrajectory, SIDES)
    assert trajectory_format("w.sto").reader is read_storage and trajectory_format("w.C3D").reader is read_c3d


def test_read_storage_and_read_c3d_give_the_known_angles(tmp_path):
    tr = read_storage(write_storage(tmp_path / "walk.mot", opensim_columns("gait2392")))
    assert isinstance(tr, RecordedTrajectory) and tr.name == "walk" and tr.source.side == "right"
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)
    path, t, q = write_c3d(tmp_path / "walk.c3d")
    c3d = read_c3d(path)
    np.testing.assert_allclose(c3d.t, t, atol=1e-12)
    np.testing.assert_allclose(c3d.q, q, atol=1e-5)  # the file's float32
    assert c3d.source.reading == "C3D Plug-in Gait angles" and c3d.source.held == ("ankle_inversion",)


@pytest.mark.parametrize("read", [read_storage, read_c3d])
def test_a_bad_side_or_gaps_is_refused_before_the_file_is_opened(read, tmp_path):
    missing = tmp_path / "absent.mot"
    with pytest.raises(ExoPinError, match=r"^side: expected one of right, left, got 'both'$"):
        read(missing, side="both")
    with pytest.raises(ExoPinError, match=r"^gaps: expected one of refuse, fill, trim, got 'mend'$"):
        read(missing, gaps="mend")


def _source(channels, ignored=(), **more):
    held = tuple(j for j in JOINT_NAMES if j not in {c.joint for c in channels})
    return GaitLabSource("w.mot", "OpenSim gait2392/gait2354", "right", tuple(channels), held, tuple(ignored),
                         "inDegrees=yes", **more)


def test_the_line_names_each_column_or_says_by_name_and_counts_what_it_ignores():
    identity = [Channel(j, j, 1) for j in JOINT_NAMES]
    assert _source(identity).describe() == ("trajectory w.mot: OpenSim gait2392/gait2354 (right leg, inDegrees=yes): "
                                            "7 joints by name")
    knee = [Channel("knee_angle_r", "knee_flexion", -1, 5.0)]
    line = _source(knee, ignored=[f"c{i}" for i in range(10)], gaps="gaps filled: 1 gap").describe(max_ignored=3)
    assert line == ("trajectory w.mot: OpenSim gait2392/gait2354 (right leg, inDegrees=yes): knee_angle_r -> "
                    "knee_flexion (x -1) (+5 deg); held at 0: hip_adduction, hip_flexion, hip_rotation, knee_rotation, "
                    "ankle_dorsiflexion, ankle_inversion; ignored: c0, c1, c2, ... (10 columns); gaps filled: 1 gap")
    assert _source([], ignored=["pelvis_tx"]).describe().endswith("no joint; held at 0: " + ", ".join(JOINT_NAMES)
                                                                  + "; ignored: pelvis_tx (1 column)")

"""A gait-lab file's missing samples (exo_pin.motion.gaps): refused, filled, or trimmed to the longest span without
one, what was cut said in frames and seconds. The filling is also tested with the readers, in test_gaitlab.py."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import TrajectoryFileError
from exo_pin.motion.gaitlab import read_c3d, read_storage
from exo_pin.motion.gaps import GAP_MODES

from .test_gaitlab import T, angles_deg, expected, opensim_columns, write_c3d, write_storage


def test_the_modes():
    assert GAP_MODES == ("refuse", "fill", "trim")


def test_gaps_trim_keeps_the_longest_gap_free_span_and_says_what_was_cut(tmp_path):
    # the angles start late (12 frames) and the knee ends early (6 frames), as Nexus writes them
    path, t, q = write_c3d(tmp_path / "late.c3d", gaps=[("RHipAngles", 0, 12), ("RKneeAngles", 95, 6)])
    with pytest.raises(TrajectoryFileError, match=r"frames 1-12, column RHipAngles.Y: missing .*--gaps trim keeps"):
        read_c3d(path)
    with pytest.raises(TrajectoryFileError, match=r"missing at the start of the recording, .*; --gaps trim keeps"):
        read_c3d(path, gaps="fill")
    tr = read_c3d(path, gaps="trim")
    np.testing.assert_allclose(tr.t, t[12:95], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.q, q[12:95], atol=1e-6)
    assert ("gaps trimmed: cut frames 1-12 (0.12 s) at the start and frames 96-101 (0.06 s) at the end, kept "
            "frames 13-95 (0.82 s), the longest span without a gap (18 frames with one)") in tr.source.describe()
    # too little left: refused, saying how much there is and what a movement needs
    path, _, _ = write_c3d(tmp_path / "holes.c3d", gaps=[("RHipAngles", 0, 46), ("RAnkleAngles", 53, 48)])
    with pytest.raises(TrajectoryFileError, match=r"--gaps trim: the longest span without a gap, frames 47-53 "
                                                  r"\(0.06 s, 7 samples\), is too short: a movement takes at least 0.1 s"):
        read_c3d(path, gaps="trim")
    # a Storage file's nan rows the same way
    cols = opensim_columns("gait2392")
    cols["hip_flexion_r"] = cols["hip_flexion_r"].copy()
    cols["hip_flexion_r"][:5] = np.nan
    tr = read_storage(write_storage(tmp_path / "gap.mot", cols), gaps="trim")
    np.testing.assert_allclose(tr.q, expected(angles_deg(T))[5:], atol=1e-7)
    assert "gaps trimmed: cut rows 12-16 (0.05 s) at the start, kept rows 17-112 (0.95 s)" in tr.source.describe()

"""exo_pin.motion.insole: an insole's reaction in the sole (heel) frame read from its CSV, applied as the leg's
Wrench in the frame's own axes, each bad file refused by row and column."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.leg.loads import Wrench
from exo_pin.motion.insole import INSOLE_FORMATS, SoleReaction, is_insole_csv, read_insole_csv


def stance(n: int = 21):
    t = np.linspace(0.0, 0.6, n)
    fz = 750.0 * np.sin(np.pi * t / 0.6)
    force = np.column_stack([0.15 * fz * np.cos(np.pi * t / 0.6), -0.03 * fz, fz])
    cop = np.column_stack([0.03 + 0.2 * t / 0.6, 0.01 * np.sin(t), 0.0 * t])
    mz = 0.004 * fz
    return t, force, cop, mz


def write_insole(path, columns, rows):
    lines = [",".join(columns)] + [",".join(f"{x:.17g}" if isinstance(x, float) else str(x) for x in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_an_insole_csv_reads_back_in_the_heel_frame_and_applies_as_a_local_wrench(tmp_path):
    t, force, cop, mz = stance()
    cols = ["t", "fx", "fy", "fz", "cop_x", "cop_y", "mz"]
    rows = np.column_stack([t, force, cop[:, :2], mz]).tolist()
    sole = read_insole_csv(write_insole(tmp_path / "insole.csv", cols, rows))
    np.testing.assert_array_equal(sole.t, t)
    np.testing.assert_array_equal(sole.force, force)  # 17 digits: exact
    np.testing.assert_array_equal(sole.point, cop)
    np.testing.assert_array_equal(sole.moment, np.column_stack([0 * t, 0 * t, mz]))
    assert sole.frame == "heel" and sole.source.endswith("insole.csv")
    f, p, m = sole.at(0.15)
    k = 5  # t = 0.15 s is a sample
    np.testing.assert_allclose(f, force[k]) and np.testing.assert_allclose(p, cop[k])
    w = sole.wrench(0.15)
    assert isinstance(w, Wrench) and w.frame == "heel" and w.world is False
    np.testing.assert_allclose(w.moment, [0.0, 0.0, mz[k]])
    f, _, _ = sole.at([0.0, 0.015])
    np.testing.assert_allclose(f[1], (force[0] + force[1]) / 2)  # linear between samples
    with pytest.raises(ExoPinError, match=r"^t: .*insole.csv covers 0-0.6 s; asked at 0.7-0.7 s"):
        sole.at(0.7)


def test_optional_columns_any_order_and_case_are_read(tmp_path):
    t, force, cop, mz = stance(6)
    cols = ["MZ", " cop_y", "cop_x", "fz", "fy", "fx", "t", "cop_z", "mx", "my"]
    rows = [[mz[i], cop[i, 1], cop[i, 0], *force[i, ::-1], t[i], 0.002, 1.5, -0.5] for i in range(6)]
    sole = read_insole_csv(write_insole(tmp_path / "full.csv", cols, rows))
    np.testing.assert_array_equal(sole.force, force)
    np.testing.assert_array_equal(sole.point[:, 2], 0.002)
    np.testing.assert_array_equal(sole.moment, np.column_stack([np.full(6, 1.5), np.full(6, -0.5), mz]))


def test_an_insole_csv_is_told_from_a_trajectory_csv_by_its_header(tmp_path):
    t, force, cop, mz = stance(4)
    insole = write_insole(tmp_path / "a.csv", ["t", "fx", "fy", "fz", "cop_x", "cop_y", "mz"],
                          np.column_stack([t, force, cop[:, :2], mz]).tolist())
    traj = tmp_path / "b.csv"
    traj.write_text("t,q1,q2,q3,q4,q5,q6,q7\n0,0,0,0,0,0,0,0\n")
    assert is_insole_csv(insole) and not is_insole_csv(traj) and not is_insole_csv(tmp_path)
    assert not is_insole_csv(tmp_path / "missing.csv")
    assert INSOLE_FORMATS.lookup("walk.CSV").reader is read_insole_csv


@pytest.mark.parametrize("header, body, message", [
    ("t,fx,fy,fz,cop_x,cop_y", "0,1,2,3,4,5\n", r"row 1 \(header\): column 'mz' missing"),
    ("t,fx,fy,fz,cop_x,cop_y,mz,force", "0,1,2,3,4,5,6,7\n", r"row 1 \(header\): column 'force' unknown"),
    ("t,fx,fy,fz,cop_x,cop_y,mz,fx", "0,1,2,3,4,5,6,7\n", r"row 1 \(header\): column 'fx' given twice"),
    ("t,fx,fy,fz,cop_x,cop_y,mz", "0,1,2,3,4,5,6\n0.01,1,2,nan,4,5,6\n", r"row 3, column fz: nan is not finite"),
    ("t,fx,fy,fz,cop_x,cop_y,mz", "0,1,2,3,4,5,6\n0.01,1,2,x,4,5,6\n", r"row 3, column fz: not a number: 'x'"),
    ("t,fx,fy,fz,cop_x,cop_y,mz", "0,1,2,3,4,5,6\n0,1,2,3,4,5,6\n", r"row 3, column t: time 0.0 does not increase"),
    ("t,fx,fy,fz,cop_x,cop_y,mz", "0,1,2,3,4,5,6\n", r"1 rows; an insole recording needs at least 2"),
    ("", "", r"empty file, expected a header t, fx, fy, fz, cop_x, cop_y, mz"),
])
def test_each_bad_insole_file_is_refused_by_row_and_column(tmp_path, header, body, message):
    path = tmp_path / "bad.csv"
    path.write_text(header + "\n" + body if header else "")
    with pytest.raises(TrajectoryFileError, match=message) as err:
        read_insole_csv(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)
    assert err.value.option == "--insole" and err.value.file == str(path)


def test_a_missing_or_oversized_file_is_refused_before_reading(tmp_path, monkeypatch):
    with pytest.raises(TrajectoryFileError, match="no such file"):
        read_insole_csv(tmp_path / "none.csv")
    import exo_pin.motion.texttables as tt

    path = write_insole(tmp_path / "big.csv", ["t", "fx", "fy", "fz", "cop_x", "cop_y", "mz"], [[0] * 7, [1] * 7])
    monkeypatch.setattr(tt, "TEXT_MAX_BYTES", 10)
    monkeypatch.setattr(tt.read_file, "__defaults__", (10,))
    with pytest.raises(TrajectoryFileError, match="larger than"):
        read_insole_csv(path)
    assert SoleReaction(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3))).frame == "heel"

"""Gait-lab file formats (exo_pin.motion.labfiles): OpenSim Storage headers, layouts, units and counts as OpenSim
writes them, malformed files refused by row and column, C3D points, and the Storage writer's round trip."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.gaitlab import read_gaitlab, read_storage
from exo_pin.motion.labfiles import storage_table, write_mot
from exo_pin.motion.movements import random_motion
from exo_pin.util.resources import JOINT_NAMES

from .test_gaitlab import PELVIS, T, angles_deg, expected, opensim_columns, write_storage


def test_a_storage_table_is_the_files_columns_in_its_own_units(tmp_path):
    cols = {**PELVIS, **opensim_columns("gait2392")}
    table = storage_table(write_storage(tmp_path / "walk.mot", cols))
    assert table.columns == list(cols) and table.in_degrees and table.units == "inDegrees=yes"
    np.testing.assert_allclose(table.t, T, atol=1e-12)
    np.testing.assert_allclose(table.read("knee_angle_r"), cols["knee_angle_r"], atol=1e-9)  # degrees, as written
    assert list(table.rows[:2]) == [12, 13] and table.row_word == "row"  # the file's line numbers


def test_extra_header_keys_in_any_order_and_crlf_with_spaces(tmp_path):
    cols = opensim_columns("gait2392")
    header = ["my trial", "DataType=double", "inDegrees=yes", f"nColumns={len(cols) + 1}", "OpenSimVersion=4.4",
              "version=1", "range 0 1", f"nRows={T.size}", "# a comment"]
    path = write_storage(tmp_path / "crlf.sto", cols, header=header, sep="   ", newline="\r\n")
    assert b"\r\n" in path.read_bytes() and b"\t" not in path.read_bytes()
    tr = read_gaitlab(path)
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)


def test_in_degrees_no_is_radians(tmp_path):
    cols = {k: np.radians(v) for k, v in opensim_columns("gait2392").items()}
    header = ["Coordinates", "version=1", f"nRows={T.size}", f"nColumns={len(cols) + 1}", "inDegrees=no"]
    tr = read_storage(write_storage(tmp_path / "rad.sto", cols, header=header, fmt="{:.15g}"))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-9)
    assert "inDegrees=no" in tr.source.describe()


def test_in_degrees_absent_is_what_opensim_assumes_and_said(tmp_path):
    deg = opensim_columns("gait2392")
    # version 1 without inDegrees: OpenSim reads radians (Storage::setNull); so do we, and say so
    header = ["Coordinates", "version=1", f"nRows={T.size}", f"nColumns={len(deg) + 1}"]
    rad_cols = {k: np.radians(v) for k, v in deg.items()}
    tr = read_storage(write_storage(tmp_path / "v1.sto", rad_cols, header=header, fmt="{:.15g}"))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-9)
    assert "no inDegrees: radians assumed, as OpenSim reads a version-1 file" in tr.source.describe()
    # ... and a file in degrees read so is refused, not taken as 57 times the motion
    with pytest.raises(TrajectoryFileError, match=r"row 7, column hip_flexion_r: 15 is beyond 2 pi: .* inDegrees=yes"):
        read_storage(write_storage(tmp_path / "v1deg.sto", deg, header=header))
    # a version-0 (SIMM) .mot is in degrees, as OpenSim reads it
    simm = ["first trial", f"nRows={T.size}", f"nColumns={len(deg) + 1}", "", "# SIMM Motion File Header:",
            "name first trial", f"datacolumns {len(deg) + 1}", f"datarows {T.size}", "otherdata 1", "range 0 1"]
    tr = read_storage(write_storage(tmp_path / "simm.mot", deg, header=simm))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)
    assert "degrees assumed, as OpenSim reads a version-0 (SIMM) .mot" in tr.source.describe()


@pytest.mark.parametrize("off", [1, -2, 300])
def test_the_rows_are_those_the_file_holds_whatever_nrows_says_as_opensim_reads_them(tmp_path, off):
    # OpenSim 4.6's Storage and TimeSeriesTable read every row there is (its Hamner running example's
    # ground reaction says datarows 901 over 601 rows): the same here, with the difference noted
    cols = opensim_columns("gait2392")
    header = ["Coordinates", "version=1", f"nRows={T.size + off}", f"nColumns={len(cols) + 1}", "inDegrees=yes"]
    tr = read_storage(write_storage(tmp_path / "rows.mot", cols, header=header))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)
    assert f"nRows={T.size + off} in the header, {T.size} read" in tr.source.describe()
    simm = ["name trial", f"datacolumns {len(cols) + 1}", f"datarows {T.size + off}", "range 0 1"]
    table = storage_table(write_storage(tmp_path / "simm.mot", cols, header=simm))
    assert table.t.size == T.size


@pytest.mark.parametrize("key", ["nColumns"])
def test_header_counts_off_by_one_are_taken_from_the_data_and_more_is_refused(tmp_path, key):
    cols = opensim_columns("gait2392")
    real = {"nColumns": len(cols) + 1, "nRows": T.size}

    def header(off):
        counts = {**real, key: real[key] + off}
        return ["Coordinates", "version=1", f"nRows={counts['nRows']}", f"nColumns={counts['nColumns']}", "inDegrees=yes"]

    tr = read_storage(write_storage(tmp_path / "one.mot", cols, header=header(1)))
    np.testing.assert_allclose(tr.q, expected(angles_deg(T)), atol=1e-7)
    assert f"{key}={real[key] + 1} in the header, {real[key]} read" in tr.source.describe()
    row = 3 if key == "nRows" else 4
    with pytest.raises(TrajectoryFileError, match=rf"row {row}, column {key}: says {real[key] - 2}") as err:
        read_storage(write_storage(tmp_path / "two.mot", cols, header=header(-2)))
    assert (err.value.row, err.value.column) == (row, key)


def test_malformed_files_are_refused_by_row_and_column(tmp_path):
    cols = opensim_columns("gait2392")
    path = write_storage(tmp_path / "bad.mot", cols)
    lines = path.read_text().splitlines()
    labels_row = lines.index("endheader") + 2
    names = lines[labels_row - 1].split("\t")
    # a ragged row: the 5th data row lost its last two values
    ragged = list(lines)
    ragged[labels_row + 4] = "\t".join(ragged[labels_row + 4].split("\t")[:-2])
    path.write_text("\n".join(ragged) + "\n")
    with pytest.raises(TrajectoryFileError, match=rf"row {labels_row + 5}, column {names[-2]}: {len(names) - 2} values"):
        read_storage(path)
    # a cell that is not a number
    bad = list(lines)
    cells = bad[labels_row + 9].split("\t")
    cells[3] = "12,5"
    bad[labels_row + 9] = "\t".join(cells)
    path.write_text("\n".join(bad) + "\n")
    with pytest.raises(TrajectoryFileError, match=rf"row {labels_row + 10}, column {names[3]}: not a number: '12,5'") as e:
        read_storage(path)
    assert (e.value.row, e.value.column) == (labels_row + 10, names[3])
    # no endheader; no time column; a time that goes back
    path.write_text("\n".join(x for x in lines if x != "endheader") + "\n")
    with pytest.raises(TrajectoryFileError, match="no 'endheader' line"):
        read_storage(path)
    path.write_text("\n".join(lines).replace("time\t", "frame\t") + "\n")
    with pytest.raises(TrajectoryFileError, match=r"\(labels\): no 'time' column"):
        read_storage(path)
    back = list(lines)
    cells = back[labels_row + 20].split("\t")
    cells[0] = "0.05"
    back[labels_row + 20] = "\t".join(cells)
    path.write_text("\n".join(back) + "\n")
    with pytest.raises(TrajectoryFileError, match=rf"row {labels_row + 21}, column time: time 0.05 does not increase"):
        read_storage(path)


def test_a_column_named_twice_is_refused_only_if_it_is_used(tmp_path):
    cols = opensim_columns("gait2392")
    path = write_storage(tmp_path / "dup.mot", {**cols, "ground_force_vx": T})
    text = path.read_text().replace("ground_force_vx", "ground_force_vx\tground_force_vx", 1)
    lines = text.splitlines()
    start = lines.index("endheader") + 2
    lines[start:] = [row + "\t0.0" for row in lines[start:]]
    path.write_text("\n".join(lines).replace(f"nColumns={len(cols) + 2}", f"nColumns={len(cols) + 3}") + "\n")
    tr = read_storage(path)  # OpenSim's own IK output names ground_force_vx twice; unused, it is fine
    assert tr.source.ignored.count("ground_force_vx") == 1
    path.write_text(path.read_text().replace("ground_force_vx\tground_force_vx", "knee_angle_r\tknee_angle_r"))
    with pytest.raises(TrajectoryFileError, match="column knee_angle_r appears more than once"):
        read_storage(path)


def test_write_mot_reads_back_to_a_nanoradian(tmp_path):
    tr = random_motion(3, 1.0, rate_hz=100.0)
    path = write_mot(tr.t, tr.q, tmp_path / "exo.mot")
    head = path.read_text().splitlines()[:7]
    assert head == ["exo", "version=1", "nRows=101", "nColumns=8", "inDegrees=yes", "endheader",
                    "\t".join(["time", *JOINT_NAMES])]
    back = read_storage(path)
    np.testing.assert_allclose(back.t, tr.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.q, tr.q, rtol=0, atol=1e-9)
    assert back.source.describe() == "trajectory exo.mot: exo_pin's own joints (write_mot) (inDegrees=yes): 7 joints by name"
    rad_path = write_mot(tr.t, tr.q, tmp_path / "exo_rad.sto", in_degrees=False)
    np.testing.assert_allclose(read_storage(rad_path).q, tr.q, rtol=0, atol=1e-9)
    with pytest.raises(ExoPinError, match="holds exo_pin's joints, which are the right leg's"):
        read_storage(path, side="left")
    with pytest.raises(ExoPinError, match=r"expected t \(n,\) and q \(n, 7\)"):
        write_mot(tr.t, tr.q[:, :6], tmp_path / "bad.mot")


# ---------------------------------------------------------------- rows as the file numbers them
def test_storage_rows_are_the_files_lines_across_blank_lines_and_old_mac_line_ends(tmp_path):
    cols = opensim_columns("gait2392")
    path = write_storage(tmp_path / "w.mot", cols)
    lines = path.read_text().splitlines()
    first = lines.index("endheader") + 3  # the first data row's line
    spaced = lines[:first + 9] + ["", "   "] + lines[first + 9:]  # two blank lines after the 10th data row
    cells = spaced[first + 30].split("\t")
    cells[2] = "x1"
    spaced[first + 30] = "\t".join(cells)
    for name, newline in (("lf.mot", "\n"), ("cr.mot", "\r"), ("crlf.mot", "\r\n")):
        bad = tmp_path / name
        bad.write_bytes(newline.join(spaced).encode() + newline.encode())
        with pytest.raises(TrajectoryFileError, match=rf"row {first + 31}, column {spaced[first - 2].split()[2]}: not a "
                                                      r"number: 'x1'"):
            read_storage(bad)
    cells[2] = "1e999"  # parsed, it is infinite
    spaced[first + 30] = "\t".join(cells)
    path.write_text("\r".join(spaced) + "\r")
    with pytest.raises(TrajectoryFileError, match=rf"row {first + 31}, column .*: inf is not finite"):
        read_storage(path)
    del spaced[first + 30]
    path.write_text("\r".join(spaced) + "\r")
    table = storage_table(path)  # 100 rows, numbered as the file numbers its lines
    assert list(table.rows[8:11]) == [first + 8, first + 9, first + 12]
    np.testing.assert_allclose(table.read("knee_angle_r"), np.delete(cols["knee_angle_r"], 29), atol=1e-9)

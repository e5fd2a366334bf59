"""The numbers of a text table (exo_pin.motion.texttables): numpy's reader on the file's bytes, each row numbered as
the file numbers its lines, and a bad cell, a ragged row or an infinite value named by row and column."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import TrajectoryFileError
from exo_pin.motion.texttables import numbers, read_file, split_lines


def test_rows_are_numbered_as_the_file_numbers_its_lines():
    raw = b"time a b\n0 1 2\n\n   \n1 3 4\n2 5 nan\n"
    data, rows = numbers(raw, raw.index(b"\n") + 1, 2, ["time", "a", "b"], "f.mot", allow_nan=True)
    np.testing.assert_array_equal(data[:2], [[0, 1, 2], [1, 3, 4]])
    assert np.isnan(data[2, 2]) and list(rows) == [2, 5, 6]
    data, rows = numbers(b"0 1 2\n1 3 4", 0, 7, ["time", "a", "b"], "f.mot")  # no last line end
    assert list(rows) == [7, 8] and data.shape == (2, 3)
    assert numbers(b"", 0, 3, ["time", "a"], "f.mot")[0].shape == (0, 2)


@pytest.mark.parametrize(("raw", "needle"), [
    (b"0 1 2\n1 3\n", r"^f.mot: row 3, column b: 2 values, the labels on row 1 name 3 columns$"),
    (b"0 1 2\n1 3 4 5\n", r"row 3, column \(extra value '5'\): 4 values"),
    (b"0 1 2\n1 3 x\n", r"row 3, column b: not a number: 'x'$"),
    (b"0 1 2\n1 3 1_0\n", r"row 3, column b: not a number: '1_0'$"),  # Python's float reads it; numpy does not
    (b"0 1 2\n1 3 -inf\n", r"row 3, column b: -inf is not finite$"),
    (b"0 1 2\n1 3 " + b"7" * 100_000 + b"x\n", r"row 3, column b: not a number: '7777"),
])
def test_a_bad_row_is_named_by_row_and_column_in_a_bounded_message(raw, needle):
    with pytest.raises(TrajectoryFileError, match=needle) as err:
        numbers(raw, 0, 2, ["time", "a", "b"], "f.mot", allow_nan=True)
    assert len(str(err.value)) < 200


def test_csv_cells_quoted_or_in_columns_not_read():
    raw = b't,note,q1\n0,"a, b",1\n\n1,,2\n'
    data, rows = numbers(raw, raw.index(b"\n") + 1, 2, ["t", "q1"], "f.csv", delimiter=",", usecols=[0, 2])
    np.testing.assert_array_equal(data, [[0, 1], [1, 2]])
    assert list(rows) == [2, 4]
    with pytest.raises(TrajectoryFileError, match=r"row 3, column q1: nan is not finite"):
        numbers(b"0,x,1\n1,y,nan\n", 0, 2, ["t", "q1"], "f.csv", delimiter=",", usecols=[0, 2])
    with pytest.raises(TrajectoryFileError, match=r"row 3, column q1: not a number: ''"):
        numbers(b"0,x,1\n1,y\n", 0, 2, ["t", "q1"], "f.csv", delimiter=",", usecols=[0, 2])


def test_read_file_makes_old_mac_line_ends_newlines_and_refuses_what_is_not_a_file(tmp_path):
    path = tmp_path / "m.mot"
    path.write_bytes(b"a\rb\r\nc\r")
    raw = read_file(path, "--trajectory", str(path))
    assert raw == b"a\nb\nc\n" and split_lines(raw.decode()) == ["a", "b", "c"]
    with pytest.raises(TrajectoryFileError, match=r"none.mot: cannot read: no such file"):
        read_file(tmp_path / "none.mot", "--trajectory", "none.mot")
    with pytest.raises(TrajectoryFileError, match=r"^--trajectory: .* is a folder; give a regular file$"):
        read_file(tmp_path, "--trajectory", str(tmp_path))
    with pytest.raises(TrajectoryFileError, match=r"is 0.0 MiB, larger than the 0 MiB"):
        read_file(path, "--trajectory", str(path), max_bytes=4)

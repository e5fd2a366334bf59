"""The files by suffix (exo_pin.motion.formats): one table, its lookup in any case, the refusal of a suffix it lacks,
and every place that dispatches a trajectory file by suffix reading the same table (issue 34)."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.motion.files import read_csv, write_csv
from exo_pin.motion.formats import (
    GAITLAB_SUFFIXES,
    TRAJECTORY_FORMATS,
    FileFormat,
    FormatTable,
    suffix_of,
    trajectory_format,
)
from exo_pin.motion.gaitlab import read_c3d, read_gaitlab, read_storage, write_mot
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.spec import reference_from_spec


def test_the_trajectory_table_rows_in_order():
    rows = {row.suffix: (row.reader, row.gaitlab) for row in TRAJECTORY_FORMATS.formats}
    assert rows == {".csv": (read_csv, False), ".mot": (read_storage, True), ".sto": (read_storage, True),
                    ".c3d": (read_c3d, True)}
    assert TRAJECTORY_FORMATS.suffixes() == (".csv", ".mot", ".sto", ".c3d")
    assert TRAJECTORY_FORMATS.suffixes(gaitlab=True) == GAITLAB_SUFFIXES == (".mot", ".sto", ".c3d")
    assert TRAJECTORY_FORMATS.suffixes(gaitlab=False) == (".csv",)
    assert all(row.what and "\n" not in row.what for row in TRAJECTORY_FORMATS.formats)  # one line each


@pytest.mark.parametrize(("path", "suffix"), [("walk.MOT", ".mot"), ("dir.x/run.Sto", ".sto"), ("a.csv.c3d", ".c3d"),
                                              ("M.CSV", ".csv")])
def test_lookup_is_by_the_last_suffix_in_any_case(path, suffix):
    assert suffix_of(path) == suffix
    assert trajectory_format(path).suffix == suffix
    assert TRAJECTORY_FORMATS.find(path) is trajectory_format(path)


@pytest.mark.parametrize("path", ["notes.txt", "run", "walk.mot.bak", "walk.", ".mot"])
def test_a_suffix_the_table_lacks_is_refused_naming_the_path_and_the_suffixes(path):
    assert TRAJECTORY_FORMATS.find(path) is None
    with pytest.raises(ExoPinError) as info:
        trajectory_format(path)
    assert str(info.value) == f"{path}: not a trajectory file (.csv, .mot, .sto, .c3d)"
    assert info.value.file == path
    assert trajectory_format(path, otherwise=".csv").reader is read_csv  # what spec does with it
    with pytest.raises(ExoPinError, match=r"^otherwise: '\.txt' is not a trajectory suffix \(\.csv, \.mot, \.sto, \.c3d\)$"):
        trajectory_format(path, otherwise=".txt")


def test_another_kind_of_file_gets_its_own_table_the_same_way():
    """The next issue's ground-reaction files: a table of their own, its own word in the refusal."""
    def read_loads(path):
        return f"loads of {path}"

    loads = FormatTable("ground-reaction", (FileFormat(".xml", "OpenSim ExternalLoads", read_loads, gaitlab=True),
                                            FileFormat(".csv", "insole forces", read_loads)))
    assert loads.lookup("walk.XML").reader("w") == "loads of w" and loads.suffixes(gaitlab=True) == (".xml",)
    with pytest.raises(ExoPinError, match=r"^walk\.mot: not a ground-reaction file \(\.xml, \.csv\)$"):
        loads.lookup("walk.mot")
    assert loads.metavar("LOADS") == "LOADS.xml|LOADS.csv"
    assert loads.describe() == ".xml: OpenSim ExternalLoads; .csv: insole forces"
    assert TRAJECTORY_FORMATS.find("walk.xml") is None  # the tables are apart


@pytest.mark.parametrize("suffix", [".MOT", "mot", ".tar.gz", ".", ""])
def test_a_table_refuses_a_suffix_it_could_not_match(suffix):
    with pytest.raises(ExoPinError, match="is not a lower-case .name"):
        FormatTable("x", (FileFormat(suffix, "x", print),))


def test_a_table_refuses_a_suffix_twice():
    with pytest.raises(ExoPinError, match=r"suffix '\.mot' .* given twice"):
        FormatTable("x", (FileFormat(".mot", "a", print), FileFormat(".mot", "b", print)))


def test_the_command_lines_metavar_and_help_are_the_tables():
    from exo_pin.cli.view import register_view

    sub = argparse.ArgumentParser().add_subparsers()
    register_view(sub)
    source = next(a for a in sub.choices["view"]._actions if a.dest == "source")
    assert source.metavar == "RUN_DIR|FILE.csv|FILE.mot|FILE.sto|FILE.c3d" == "RUN_DIR|" + TRAJECTORY_FORMATS.metavar()
    assert all(f"{row.suffix}: {row.what}" in source.help for row in TRAJECTORY_FORMATS.formats)


def test_spec_and_read_gaitlab_dispatch_by_the_table_in_any_case(tmp_path):
    motion = paper_motion("simultaneous", 100.0, 200.0)
    mot = write_mot(motion.t, motion.q, tmp_path / "walk.MOT")
    via_spec, direct = reference_from_spec(str(mot)), read_storage(mot)
    assert via_spec.source == direct.source and read_gaitlab(mot).source == direct.source
    for key in ("t", "q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(via_spec, key), getattr(direct, key))  # bit for bit
    txt = write_csv(motion, tmp_path / "m.txt")  # any other suffix is a CSV to spec, as before
    np.testing.assert_array_equal(reference_from_spec(str(txt)).q, read_csv(txt).q)
    with pytest.raises(ExoPinError, match=r"^side: side left applies only to gait-lab files \(\.mot, \.sto, \.c3d\), and "
                                          r".*m\.txt is a trajectory CSV"):
        reference_from_spec(str(txt), side="left")
    with pytest.raises(ExoPinError, match=r"m\.txt: not a gait-lab file \(\.mot, \.sto, \.c3d\)$"):
        read_gaitlab(txt)

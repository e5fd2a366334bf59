"""Every exception and warning of exo_pin (exo_pin.errors): the two roots, the hierarchy, and the
attributes that say where the fault is (option, file, row, column)."""

from __future__ import annotations

import inspect
import warnings
from pathlib import Path

import pytest

from exo_pin import errors
from exo_pin.errors import (
    CheckpointError,
    ConfigurationError,
    DerivativeCheckError,
    ExoPinError,
    ExoPinWarning,
    SampledStabilityWarning,
    SingularConfigurationError,
    SingularityWarning,
    TrajectoryFileError,
    UsageError,
)


def test_every_exception_is_an_exo_pin_error_and_every_warning_an_exo_pin_warning():
    classes = [getattr(errors, name) for name in errors.__all__]
    assert all(inspect.isclass(c) for c in classes) and len(classes) == 15
    failures = [c for c in classes if issubclass(c, errors.RunFailed)]  # valid input, a run that could not finish
    exceptions = [c for c in classes if not issubclass(c, Warning) and c not in failures]
    warns = [c for c in classes if issubclass(c, Warning)]
    assert set(failures) == {errors.RunFailed, errors.TrainingDiverged}
    assert all(issubclass(c, RuntimeError) and not issubclass(c, ExoPinError) for c in failures)
    assert all(issubclass(c, ExoPinError) and issubclass(c, ValueError) for c in exceptions)
    assert all(issubclass(c, ExoPinWarning) and issubclass(c, UserWarning) for c in warns)
    assert set(warns) == {ExoPinWarning, SingularityWarning, SampledStabilityWarning}
    assert not any(issubclass(c, ExoPinError) for c in warns) and not issubclass(ExoPinError, Warning)
    # everything the module defines is listed
    defined = {n for n, o in vars(errors).items() if inspect.isclass(o) and o.__module__ == errors.__name__}
    assert defined == set(errors.__all__)


def test_the_hierarchy():
    assert issubclass(SingularConfigurationError, ConfigurationError)
    assert issubclass(SingularConfigurationError, RuntimeError)  # as it was before it joined ExoPinError
    assert issubclass(DerivativeCheckError, TrajectoryFileError)
    for cls in (UsageError, ConfigurationError, TrajectoryFileError, CheckpointError, errors.StoreError, errors.WriteError):
        assert cls.__bases__ == (ExoPinError,)
    assert errors.ResourceError.__bases__ == (ConfigurationError,)
    assert errors.WriteError("x", path="/a/b").file == "/a/b"
    assert not issubclass(ConfigurationError, RuntimeError) and not issubclass(TrajectoryFileError, RuntimeError)
    with pytest.raises(RuntimeError, match="singular"):  # caught as a RuntimeError ...
        raise SingularConfigurationError("forward dynamics: M(q) is singular")
    with pytest.raises(ValueError):  # ... and as a ValueError
        raise SingularConfigurationError("forward dynamics: M(q) is singular")


@pytest.mark.parametrize(("message", "option"), [
    ("scaler: expected one of standard, minmax", "scaler"),
    ("--trajectory: expected paper:MODE:SPEED_DEG_S", "--trajectory"),
    ("-o: not a folder", "-o"),
    ("segments.foot.com_fraction: missing", "segments.foot.com_fraction"),
    ("family weight: expected FAMILY=W", None),  # two words: not an option's name
    ("no colon here", None),
    ("scaler:no space", None),
    ("", None),
])
def test_the_option_defaults_to_the_messages_leading_name(message, option):
    err = ExoPinError(message)
    assert err.option == option and str(err) == message
    assert (err.file, err.row, err.column) == (None, None, None)


def test_given_attributes_win_and_a_file_is_a_string():
    err = ExoPinError("q: bad", option="--reference")
    assert err.option == "--reference"
    err = TrajectoryFileError("m.csv: row 3, column q2: bad", file=Path("dir") / "m.csv", row=3, column="q2")
    assert err.file == str(Path("dir") / "m.csv") and isinstance(err.file, str)
    assert (err.row, err.column) == (3, "q2")
    assert err.option is None  # a file is named: the message's leading name is not an option


def test_a_bad_cell_carries_its_file_row_and_column(tmp_path):
    from exo_pin.motion.files import read_csv

    path = tmp_path / "bad.csv"
    rows = [[0.1 * i] + [0.0] * 7 for i in range(6)]
    rows[2][3] = "abc"  # row 4 of the file (the header is row 1), column q3
    path.write_text("t," + ",".join(f"q{j}" for j in range(1, 8)) + "\n" + "\n".join(",".join(map(str, r)) for r in rows))
    with pytest.raises(TrajectoryFileError) as info:
        read_csv(path)
    err = info.value
    assert (err.file, err.row, err.column) == (str(path), 4, "q3")
    assert str(err) == f"{path}: row 4, column q3: not a number: 'abc'"
    assert isinstance(err, ExoPinError) and isinstance(err, ValueError)


def test_the_warnings_can_all_be_made_fatal_at_once():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("error", ExoPinWarning)
        for cls in (SingularityWarning, SampledStabilityWarning):
            with pytest.raises(cls, match="careful"):
                warnings.warn("careful", cls, stacklevel=1)
        warnings.warn("not ours", UserWarning, stacklevel=1)  # other warnings are not affected
    assert [str(w.message) for w in caught] == ["not ours"]

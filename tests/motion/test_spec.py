"""Trajectory specs (exo_pin.motion.spec), as `exo-pin track --trajectory` takes them: built-in motions,
CSV files, and errors that name the option."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.motion.files import read_csv, write_csv
from exo_pin.motion.movements import paper_motion, random_motion
from exo_pin.motion.spec import reference_from_spec

from .test_trajectory import BAD_RATES


def test_spec_paper_and_random_motions():
    tr = reference_from_spec("paper:sequential:50", 500.0)
    np.testing.assert_array_equal(tr.q, paper_motion("sequential", 50.0, 500.0).q)
    assert tr.t[1] == pytest.approx(1 / 500.0)
    np.testing.assert_array_equal(reference_from_spec("random:3:1.5", 200.0).q, random_motion(3, 1.5, 200.0).q)
    assert reference_from_spec("random:3", 100.0).duration == pytest.approx(random_motion(3, rate_hz=100.0).duration)
    np.testing.assert_array_equal(reference_from_spec("gait:3:1.5", 200.0).q, random_motion(3, 1.5, 200.0).q)  # its alias
    with pytest.raises(ExoPinError, match=r"expected random:SEED\[:SECONDS\], got 'random:x'"):
        reference_from_spec("random:x")


def test_spec_csv_file(tmp_path):
    path = write_csv(paper_motion("simultaneous", 80.0, 200.0), tmp_path / "m.csv")
    tr = reference_from_spec(str(path), 1000.0)  # a file keeps its own samples
    np.testing.assert_array_equal(tr.q, read_csv(path).q)
    assert tr.name == "m"


@pytest.mark.parametrize(("spec", "pattern"), [
    ("paper:sequential", r"--trajectory: expected paper:MODE:SPEED_DEG_S, got 'paper:sequential'"),
    ("paper:sequential:fast", r"--trajectory: bad speed in 'paper:sequential:fast'"),
    ("paper:zigzag:10", r"--trajectory: unknown mode 'zigzag' in 'paper:zigzag:10'; expected sequential or simultaneous"),
    ("paper:sequential:-1", r"--trajectory: the speed in 'paper:sequential:-1' must be a positive finite number"),
    ("paper:sequential:inf", r"--trajectory: the speed in 'paper:sequential:inf' must be a positive"),
    ("gait:x", r"--trajectory: expected gait:SEED\[:SECONDS\], got 'gait:x'"),
    ("gait:", r"--trajectory: expected gait:SEED"),
    ("gait:0:0.2:9", r"--trajectory: expected gait:SEED\[:SECONDS\], got 'gait:0:0.2:9'"),
    ("gait:-1", r"--trajectory: the seed in 'gait:-1' must be a whole number >= 0"),
    ("gait:1:0", r"--trajectory: the duration in 'gait:1:0' must be a positive"),
    ("nope.csv", r"nope.csv: cannot read"),
])
def test_spec_errors_name_the_option(spec, pattern):
    with pytest.raises(ValueError, match=pattern):
        reference_from_spec(spec, 1000.0, what="--trajectory")


def test_cli_load_reference_is_the_library_function():
    from exo_pin.cli import load_reference

    np.testing.assert_array_equal(load_reference("paper:simultaneous:100", 250.0).q,
                                  reference_from_spec("paper:simultaneous:100", 250.0).q)
    with pytest.raises(ValueError, match="^--trajectory: expected paper"):
        load_reference("paper:x", 250.0)


@pytest.mark.parametrize(("bad", "message"), BAD_RATES)
def test_the_rate_is_refused_by_the_one_rule_under_its_name(bad, message):
    """The message names the rate as the caller does (the command line: --control-rate), before the spec is read."""
    with pytest.raises(ExoPinError, match=f"^rate_hz: {message}$"):
        reference_from_spec("paper:sequential:100", rate_hz=bad)
    with pytest.raises(ExoPinError, match=f"^--control-rate: {message}$") as info:
        reference_from_spec("no/such/file.mot", rate_hz=bad, rate_what="--control-rate")
    assert info.value.option == "--control-rate"

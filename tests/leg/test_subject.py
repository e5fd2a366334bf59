"""A subject (exo_pin.leg.subject): SI inside, the paper's inches and pounds at the edge, checked against the
formulas' validity with errors that name the parameter."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from exo_pin.leg.subject import (
    DEFAULT_HEIGHT_IN,
    DEFAULT_SUBJECT,
    DEFAULT_WEIGHT_LB,
    HELD_OUT_SUBJECTS,
    INCH,
    POUND,
    Subject,
    validity_range,
)
from exo_pin.paper import TABLE2_HEIGHTS_IN, TABLE2_WEIGHTS_LB


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"height_m": 0.0, "mass_kg": 70.0}, "height_m: must be a positive finite number"),
        ({"height_m": -1.7, "mass_kg": 70.0}, "height_m: must be a positive"),
        ({"height_m": math.nan, "mass_kg": 70.0}, "height_m: must be a positive finite"),
        ({"height_m": 1.7, "mass_kg": math.inf}, "mass_kg: must be a positive finite"),
        ({"height_m": 3.0, "mass_kg": 70.0}, r"height_m: 3 m is outside the validity .* \(1 to 2.3 m\)"),
        ({"height_m": 1.7, "mass_kg": 400.0}, r"mass_kg: 400 kg is outside the validity .* \(25 to 250 kg\)"),
        ({"height_m": "tall", "mass_kg": 70.0}, "height_m: expected a number"),
    ],
)
def test_subject_refuses_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Subject(**kwargs)


def test_imperial_units():
    s = Subject.from_imperial(70, 170)
    assert s.height_m == 70 * 0.0254 and s.mass_kg == 170 * 0.45359237
    assert s.height_in == pytest.approx(70) and s.weight_lb == pytest.approx(170)
    with pytest.raises(ValueError, match="weight_lb: must be a positive"):
        Subject.from_imperial(70, -5)
    with pytest.raises(ValueError, match="height_in: 20 in is outside"):
        Subject.from_imperial(20, 170)


def test_the_envelope_is_leg_yamls_and_inclusive():
    assert validity_range() == {"height_m": (1.0, 2.3), "mass_kg": (25.0, 250.0)}
    assert Subject(1.0, 25.0).height_m == 1.0 and Subject(2.3, 250.0).mass_kg == 250.0
    with pytest.raises(ValueError, match=r"^height_m: 0.999 m is outside the validity of the anthropometric formulas "
                                         r"\(1 to 2.3 m\)$"):
        Subject(0.999, 70.0)


def test_from_options_si_wins_and_missing_values_take_the_default():
    assert (INCH, POUND) == (0.0254, 0.45359237)
    assert DEFAULT_SUBJECT == Subject.from_options() == Subject.from_imperial(DEFAULT_HEIGHT_IN, DEFAULT_WEIGHT_LB)
    assert (DEFAULT_HEIGHT_IN, DEFAULT_WEIGHT_LB) == (70.0, 170.0)
    s = Subject.from_options(height_in=60.0, height_m=1.5, weight_lb=200.0)
    assert s.height_m == 1.5 and s.mass_kg == 200.0 * POUND
    s = Subject.from_options(mass_kg=80.0)
    assert s.height_m == 70.0 * INCH and s.mass_kg == 80.0
    with pytest.raises(ValueError, match=r"^weight_lb: 600 lb is outside the validity .*\(55.1156 to 551.156 lb\)$"):
        Subject.from_options(weight_lb=600.0)
    with pytest.raises(ValueError, match=r"^height_in: expected a number, got str 'tall'$"):
        Subject.from_options(height_in="tall")


def test_a_subject_is_a_frozen_value_with_a_readable_name():
    s = Subject.from_imperial(70, 170)
    assert s == Subject(70 * INCH, 170 * POUND) and hash(s) == hash(Subject(70 * INCH, 170 * POUND))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.height_m = 2.0
    assert str(s) == "1.778 m / 77.11 kg (70 in / 170 lb)"
    assert type(Subject(np.float32(1.7), np.int64(70)).height_m) is float  # numpy numbers are numbers
    for text, flag in (("1.7", True), (True, 70)):  # text and bools are not (True would be a 1 m subject)
        with pytest.raises(ValueError, match="expected a number, got (str|bool)"):
            Subject(text, flag if flag is not True else 70)


def test_the_held_out_subjects_are_valid_and_off_table2s_grid():
    assert HELD_OUT_SUBJECTS == ((65.0, 195.0), (72.0, 155.0))
    for h, w in HELD_OUT_SUBJECTS:
        s = Subject.from_imperial(h, w)
        assert s.height_in == pytest.approx(h) and s.weight_lb == pytest.approx(w)
        assert not (h in TABLE2_HEIGHTS_IN and w in TABLE2_WEIGHTS_LB)
        assert min(TABLE2_HEIGHTS_IN) <= h <= max(TABLE2_HEIGHTS_IN)  # inside the grid's envelope, between its points
        assert min(TABLE2_WEIGHTS_LB) <= w <= max(TABLE2_WEIGHTS_LB)

"""The networks' input layout (exo_pin.features): names, units, blocks, and every way a row is packed."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError
from exo_pin.features import (
    INPUT_NAMES,
    INPUT_UNITS,
    LEG,
    N_INPUTS,
    N_OUTPUTS,
    OUTPUT_NAMES,
    OUTPUT_UNIT,
    SUBJECT_NAMES,
    Layout,
    layout_for,
    pack,
    pack_into,
    subject_row,
)
from exo_pin.leg.subject import Subject


def test_the_legs_layout_is_the_papers_23_inputs_and_7_torques():
    assert LEG == Layout(7) and (N_INPUTS, N_OUTPUTS) == (23, 7) == (LEG.n_inputs, LEG.n_outputs)
    assert INPUT_NAMES[:2] == ("q1_d", "q2_d") and INPUT_NAMES[7] == "qd1_d" and INPUT_NAMES[20] == "qdd7_d"
    assert INPUT_NAMES[21:] == SUBJECT_NAMES == ("height_m", "mass_kg") and len(set(INPUT_NAMES)) == 23
    assert OUTPUT_NAMES == tuple(f"tau{j}" for j in range(1, 8)) and OUTPUT_UNIT == "N m"
    assert INPUT_UNITS == ("rad",) * 7 + ("rad/s",) * 7 + ("rad/s^2",) * 7 + ("m", "kg")
    assert LEG.n_reference == 21
    np.testing.assert_array_equal(LEG.offsets, [0, 7, 14, 21])
    assert LEG.slices() == {"q": slice(0, 7), "qd": slice(7, 14), "qdd": slice(14, 21), "subject": slice(21, 23)}


def test_another_robots_layout():
    two = Layout(2)
    assert (two.n_inputs, two.n_outputs, two.n_reference) == (8, 2, 6)
    assert two.input_names == ("q1_d", "q2_d", "qd1_d", "qd2_d", "qdd1_d", "qdd2_d", "height_m", "mass_kg")
    np.testing.assert_array_equal(two.offsets, [0, 2, 4, 6])
    assert layout_for(8, 2) == two and layout_for(23, 7) == LEG


@pytest.mark.parametrize("nv", [0, -1, 2.5])
def test_a_layout_needs_a_positive_whole_number_of_joints(nv):
    with pytest.raises(ExoPinError, match=rf"^nv: expected a positive whole number of joints, got {nv!r}$"):
        Layout(nv)


def test_layout_for_refuses_sizes_that_are_no_layout():
    with pytest.raises(ExoPinError, match=r"^network: 22 inputs for 7 torques; the layout needs 3 x 7 \+ 2 = 23$") as info:
        layout_for(22, 7)
    assert info.value.option == "network"


def test_pack_one_sample_and_a_batch():
    q, qd, qdd = np.arange(7.0), np.arange(7.0) + 10, np.arange(7.0) + 20
    row = LEG.pack(q, qd, qdd, 1.8, 80.0)
    np.testing.assert_array_equal(row, np.r_[q, qd, qdd, 1.8, 80.0])
    assert row.shape == (23,) and row.dtype == np.float64
    batch = LEG.pack(np.tile(q, (3, 1)), np.tile(qd, (3, 1)), np.tile(qdd, (3, 1)), [1.5, 1.6, 1.7], 70.0, dtype=np.float32)
    assert batch.shape == (3, 23) and batch.dtype == np.float32
    np.testing.assert_array_equal(batch[:, 21], np.float32([1.5, 1.6, 1.7]))
    np.testing.assert_array_equal(batch[:, 22], 70.0)
    np.testing.assert_array_equal(batch[1, :21], np.r_[q, qd, qdd])
    for bad, name in ((np.zeros(6), "q"), (np.zeros((2, 2, 7)), "q")):
        with pytest.raises(ExoPinError, match=rf"^{name}: expected shape \(7,\) or \(n, 7\), got "):
            LEG.pack(bad, qd, qdd, 1.8, 80.0)
    with pytest.raises(ExoPinError, match=r"^qdd: expected shape \(7,\) or \(n, 7\), got \(8,\)$"):
        LEG.pack(q, qd, np.zeros(8), 1.8, 80.0)


def test_pack_reference_repeats_one_reference_for_each_subject():
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.normal(size=(3, 5, 7))
    ref = LEG.reference_block(q, qd, qdd)
    assert ref.shape == (5, 21) and ref.dtype == np.float32
    np.testing.assert_array_equal(ref, np.hstack([q, qd, qdd]).astype(np.float32))
    subjects = np.array([[1.5, 60.0], [1.9, 110.0]])
    rows = LEG.pack_reference(ref, subjects)
    assert rows.shape == (2, 5, 23) and rows.dtype == np.float32
    for k in range(2):
        np.testing.assert_array_equal(rows[k, :, :21], ref)
        np.testing.assert_array_equal(rows[k, :, 21:], np.broadcast_to(subjects[k], (5, 2)).astype(np.float32))
        np.testing.assert_array_equal(rows[k, 3], LEG.pack(q[3], qd[3], qdd[3], *subjects[k], dtype=np.float32))
    with pytest.raises(ExoPinError, match=r"^reference: expected shape \(n, 21\), got \(5, 20\)$"):
        LEG.pack_reference(ref[:, :20], subjects)
    with pytest.raises(ExoPinError, match=r"^subjects: expected shape \(K, 2\), got \(2,\)$"):
        LEG.pack_reference(ref, subjects[0])


def test_pack_into_fills_the_callers_row():
    x = np.full(23, np.nan)
    q, qd, qdd, s = np.ones(7), 2 * np.ones(7), 3 * np.ones(7), np.array([1.7, 65.0])
    assert pack_into(x, q, qd, qdd, s) is x
    np.testing.assert_array_equal(x, LEG.pack(q, qd, qdd, 1.7, 65.0))
    small = np.empty(8)
    pack_into(small, np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0]), s)
    np.testing.assert_array_equal(small, [1, 2, 3, 4, 5, 6, 1.7, 65.0])


def test_pack_a_reference_with_a_subject_or_a_pair():
    class Ref:  # anything with q, qd, qdd
        q, qd, qdd = np.zeros(7), np.ones(7), np.full(7, 2.0)

    subject = Subject.from_imperial(70, 170)
    np.testing.assert_array_equal(subject_row(subject), [subject.height_m, subject.mass_kg])
    assert subject_row(subject).dtype == np.float64
    np.testing.assert_array_equal(pack(Ref, subject), np.r_[Ref.q, Ref.qd, Ref.qdd, subject.height_m, subject.mass_kg])
    np.testing.assert_array_equal(pack(Ref, (1.2, 40.0))[21:], [1.2, 40.0])

    class Two:  # another robot's two joints, three samples
        q = qd = qdd = np.zeros((3, 2))

    assert pack(Two, (1.2, 40.0), dtype=np.float32).shape == (3, 8)

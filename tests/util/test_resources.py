"""The shipped templates and tables (exo_pin.util.resources): where they are, the coefficient sets by name or
path, the leg table, its ranges of motion and joint names, and the YAML cache that rereads an edited file."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import yaml

from exo_pin.errors import ExoPinError
from exo_pin.util.resources import (
    COEFFICIENT_SETS,
    JOINT_NAMES,
    TEMPLATE,
    URDF_DIR,
    coefficient_file,
    leg_table,
    load_coefficients,
    rom_limits,
)


def test_the_shipped_files_are_found():
    assert TEMPLATE == URDF_DIR / "exo_leg.urdf.xacro" and TEMPLATE.is_file()
    for name in ("anthropometry.xacro", "leg.yaml"):
        assert (URDF_DIR / name).is_file()
    assert COEFFICIENT_SETS == ("de_leva", "paper", "winter")  # sorted
    for name in COEFFICIENT_SETS:
        assert coefficient_file(name) == URDF_DIR / "coefficients" / f"{name}.yaml" and coefficient_file(name).is_file()


def test_a_coefficient_file_by_path_and_what_is_refused(tmp_path, monkeypatch):
    mine = tmp_path / "mine.yaml"
    mine.write_text("a: 1\n")
    assert coefficient_file(mine) == mine.resolve()
    monkeypatch.chdir(tmp_path)
    assert coefficient_file("mine.yaml") == mine.resolve()  # relative to the working directory
    (tmp_path / "mine.yml").write_text("a: 1\n")
    for bad in ("nope", "mine.yml", str(tmp_path / "missing.yaml"), str(tmp_path)):
        with pytest.raises(ExoPinError, match=rf"^coefficients: unknown coefficient set {bad!r}; choose one of "
                                              r"de_leva, paper, winter or give the path of a .yaml set$") as info:
            coefficient_file(bad)
        assert info.value.option == "coefficients"


def test_load_coefficients_is_the_yaml_and_rereads_an_edited_file(tmp_path):
    assert load_coefficients("paper") == yaml.safe_load(coefficient_file("paper").read_text())
    path = tmp_path / "set.yaml"
    path.write_text("value: 1\n")
    assert load_coefficients(path) == {"value": 1}
    assert load_coefficients(path) is load_coefficients(path)  # cached ...
    path.write_text("value: 22\n")
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))  # ... until the file changes
    assert load_coefficients(path) == {"value": 22}
    with pytest.raises(ExoPinError, match="coefficients: unknown coefficient set"):
        load_coefficients("nope")


def test_the_leg_table_its_limits_and_joint_names():
    table = leg_table()
    assert table is leg_table() and table["validity"] == {"height_m": [1.0, 2.3], "mass_kg": [25.0, 250.0]}
    assert JOINT_NAMES == ("hip_adduction", "hip_flexion", "hip_rotation", "knee_flexion", "knee_rotation",
                           "ankle_dorsiflexion", "ankle_inversion")
    assert JOINT_NAMES == tuple(j["name"] for j in table["joints"])
    lo, hi = rom_limits()
    assert lo.shape == hi.shape == (7,) and np.all(lo < hi)
    assert (lo[0], hi[0]) == pytest.approx((math.radians(-45.0), math.radians(30.0)), rel=1e-15)  # hip adduction, AAOS
    np.testing.assert_allclose(np.degrees(lo), [j["lower_deg"] for j in table["joints"]], rtol=1e-14)
    np.testing.assert_allclose(np.degrees(hi), [j["upper_deg"] for j in table["joints"]], rtol=1e-14)
    assert hi[JOINT_NAMES.index("hip_flexion")] > math.pi / 2  # the gimbal is reachable
    rom_limits()[0][0] = 99.0  # a fresh array each call
    assert rom_limits()[0][0] == lo[0]


def test_coefficient_sets_are_read_bounded_and_without_expanding_aliases(tmp_path):
    """Issue 33: coefficient sets go through exo_pin.util.reading (as actuator sets and mappings do): an anchor bomb
    and a FIFO are refused at once, naming line and column for YAML; 1e300 is a float, as YAML 1.2 reads it."""
    import time

    bomb = tmp_path / "bomb.yaml"
    lines = ["a: &a [x, x, x, x, x, x, x, x, x]"] + [f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]"
                                                      for p, c in zip("abcdefgh", "bcdefghi")]
    bomb.write_text("\n".join(lines) + "\n")
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    with pytest.raises(ExoPinError, match=r"^coefficients: .*bomb.yaml, line \d+, column \d+: not valid YAML: aliases .* expand"):
        load_coefficients(bomb)
    with pytest.raises(ExoPinError, match="coefficients: unknown coefficient set"):  # not a regular .yaml file
        load_coefficients(fifo)
    assert time.perf_counter() - t0 < 1.0
    big = tmp_path / "big.yaml"
    big.write_text("value: 1e300\n")
    assert load_coefficients(big) == {"value": 1e300}
    with pytest.raises(ExoPinError, match=r"unknown coefficient set 'xxxx.*\.\.\.") as info:
        load_coefficients("x" * 100_000)
    assert len(str(info.value)) < 300

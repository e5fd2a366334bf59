"""exo_pin.util.reading: what a user names as an input is a regular file of a bounded size, parsed safely."""

from __future__ import annotations

import os
import time

import pytest

from exo_pin.errors import ExoPinError
from exo_pin.util.reading import MiB, read_bytes, read_json, read_text, read_yaml, regular_file, shown

BOMB = """a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
"""


def test_a_fifo_a_device_and_a_folder_are_refused_without_reading(tmp_path):
    fifo = tmp_path / "pipe.mot"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    for path, kind in ((fifo, "FIFO"), ("/dev/zero", "device"), (tmp_path, "folder")):
        with pytest.raises(ExoPinError, match=kind) as err:
            read_text(path, "--trajectory", MiB)
        assert err.value.option == "--trajectory" and str(path) in str(err.value)
    assert time.perf_counter() - t0 < 1.0  # nothing blocked on the FIFO


def test_a_missing_file_is_named_and_a_large_one_refused_by_its_size(tmp_path):
    with pytest.raises(ExoPinError, match="cannot read .*nothing.yaml"):
        regular_file(tmp_path / "nothing.yaml", "--mapping", MiB)
    big = tmp_path / "big.yaml"
    big.write_bytes(b"x" * (MiB + 1))
    with pytest.raises(ExoPinError, match=r"1\.0 MiB, larger than the 1 MiB"):
        read_bytes(big, "--actuators", MiB)
    assert read_bytes(big, "--actuators", 2 * MiB) == b"x" * (MiB + 1)


def test_text_that_is_not_utf8_names_the_byte(tmp_path):
    p = tmp_path / "latin.yaml"
    p.write_bytes(b"a: caf\xe9\n")
    with pytest.raises(ExoPinError, match="not UTF-8 text .* at byte offset 6"):
        read_text(p, "--mapping", MiB)


@pytest.mark.parametrize("text, match", [
    ("[1, 2]", "expected an object at the top level of the JSON, got a list"),
    ('"x"', "got a string"),
    ('{"a":' * 64 + "1" + "}" * 64, None),
    ("[" * 100_000 + "]" * 100_000, "nested deeper than Python can parse"),
    ('{"a":' * 65 + "1" + "}" * 65, "nested more than 64 levels"),
    ('{"a": 1,}', "not JSON: .* line 1, column 9"),
])
def test_json_of_the_wrong_shape_or_depth_is_one_message_not_a_traceback(tmp_path, text, match):
    p = tmp_path / "model.json"
    p.write_text(text)
    if match is None:
        assert isinstance(read_json(p, "--network", max_depth=64), dict)
        return
    with pytest.raises(ExoPinError, match=match):
        read_json(p, "--network")


def test_a_yaml_bomb_is_refused_at_its_first_expanding_alias_quickly(tmp_path):
    p = tmp_path / "bomb.yaml"
    p.write_text(BOMB)
    t0 = time.perf_counter()
    with pytest.raises(ExoPinError, match=r"line 5, column \d+: .*aliases \(\*d and before\) expand to more than 10,000") as err:
        read_yaml(p, "--mapping")
    assert time.perf_counter() - t0 < 1.0 and len(str(err.value)) < 300


def test_yaml_keeps_aliases_that_do_not_expand_and_reads_exponents_as_numbers(tmp_path):
    p = tmp_path / "ok.yaml"
    p.write_text("big: 1e300\nsmall: -2E-3\nplain: 1.5\nint: 1_000\nword: 1e\nname: &n hip\nsame: *n\nlist: [1e3, 2]\n"
                 "hip: &drive {gear_ratio: 100, rotor_inertia: 1e-5}\nknee: *drive\n")
    doc = read_yaml(p, "--actuators")
    drive = {"gear_ratio": 100, "rotor_inertia": 1e-5}
    assert doc == {"big": 1e300, "small": -2e-3, "plain": 1.5, "int": 1000, "word": "1e", "name": "hip",
                   "same": "hip", "list": [1000.0, 2], "hip": drive, "knee": drive}
    assert isinstance(doc["big"], float)


def test_a_yaml_syntax_error_names_its_line_and_column(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("a: 1\nb: [1, 2\n")
    with pytest.raises(ExoPinError, match=r"--coefficients: .*bad.yaml, line 3, column 1: not valid YAML") as err:
        read_yaml(p, "--coefficients")
    assert err.value.row == 3


def test_shown_is_bounded_whatever_the_value():
    nested: list = []
    for _ in range(1000):
        nested = [nested, nested]
    for value in (list(range(10**6)), "x" * 10**6, nested, {str(k): k for k in range(10**5)}):
        t0 = time.perf_counter()
        text = shown(value)
        assert len(text) <= 60 and time.perf_counter() - t0 < 0.1
    assert shown(3.5) == "3.5" and shown("1e300") == "'1e300'"

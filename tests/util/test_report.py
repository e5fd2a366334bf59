"""The one Markdown table builder and its number format (exo_pin.util.report)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exo_pin.util.report import fmt, markdown_table


@pytest.mark.parametrize(("x", "text"), [
    (0.01642, "0.01642"),      # Table 6's odd entry keeps its five decimals
    (0.0558, "0.0558"),
    (0.0240, "0.024"),         # trailing zeros dropped
    (4e-6, "4e-06"),           # never "0.0000"
    (1.2345e-5, "1.234e-05"),  # four significant digits below 1e-4: scientific
    (1e-4, "0.0001"),
    (1234.5, "1234"),          # half to even, still four digits in fixed notation
    (9999.4, "9999"),
    (12345.6, "1.235e+04"),    # from 10**digits: scientific
    (3000.0, "3000"),          # an integral float: no decimal point
    (-0.1115, "-0.1115"),
    (0.0, "0"),
    (-0.0, "0"),
    (math.nan, "n/a"),
    (math.inf, "inf"),
    (-math.inf, "-inf"),
])
def test_fmt_floats(x, text):
    assert fmt(x) == text


def test_fmt_integers_bools_strings_none():
    assert fmt(1996) == "1996"
    assert fmt(43_560_880) == "43560880"  # integers in full, whatever digits
    assert fmt(np.int64(24005)) == "24005"
    assert fmt(True) == "True" and fmt(np.bool_(False)) == "False"  # not 1 / 0
    assert fmt("diverged") == "diverged" and fmt("1,234") == "1,234"
    assert fmt(None) == ""


def test_fmt_numpy_floats_and_digits():
    assert fmt(np.float32(0.5)) == "0.5"
    assert fmt(np.float64(np.nan)) == "n/a"
    assert fmt(1.73913e-67, digits=6) == "1.73913e-67"  # MATLAB's anova1 table, as Tables 4-5 print
    assert fmt(123456.7, digits=6) == "123457"
    assert fmt(0.123456, digits=2) == "0.12"
    with pytest.raises(ValueError, match="digits: must be at least 1"):
        fmt(1.0, digits=0)


def test_fmt_never_rounds_a_nonzero_value_to_zero():
    for x in np.geomspace(1e-300, 1e300, 601):
        for v in (x, -x):
            assert float(fmt(v)) != 0.0
            assert float(fmt(v)) == pytest.approx(v, rel=5e-4)  # four significant digits


def test_markdown_table_layout():
    text = markdown_table(["controller", "joint 1", "diverged"], [["hybrid", 0.0558, False], ["lqr", 4e-6, True]])
    assert text.splitlines() == [
        "| controller | joint 1 | diverged |",
        "|---|---|---|",
        "| hybrid | 0.0558 | False |",
        "| lqr | 4e-06 | True |",
    ]


def test_markdown_table_empty_cells_digits_and_escaping():
    text = markdown_table(["Source", "SS", "F"], [["Error", 0.0652123456, None], ["Total", 0.0652123456, ""]], digits=6)
    assert text.splitlines()[2:] == ["| Error | 0.0652123 | |", "| Total | 0.0652123 | |"]
    assert markdown_table(["a|b"], [["x|y\nz"]]).splitlines() == ["| a\\|b |", "|---|", "| x\\|y z |"]
    assert markdown_table(["a"], []) == "| a |\n|---|"


def test_markdown_table_refuses_ragged_rows():
    with pytest.raises(ValueError, match=r"rows\[1\]: has 1 cells, the header 2"):
        markdown_table(["a", "b"], [[1, 2], [3]])
    with pytest.raises(ValueError, match="header: needs at least one column"):
        markdown_table([], [])


class _Run:
    """Stands in for a SimResult: the tables read only ``metrics()``."""

    def __init__(self, max_err, diverged=False):
        self._m = {"max_abs_error_deg": list(max_err), "rms_error_deg": [x / 3 for x in max_err],
                   "peak_abs_torque_nm": [120.5] * 7, "mean_tick_us": 12.3456, "diverged": diverged,
                   "duration_s": 0.153 if diverged else 6.0}

    def metrics(self):
        return self._m


def test_comparison_tables_use_the_builder():
    from exo_pin.paper import TABLE7
    from exo_pin.studies.compare import max_error_table, metric_table
    from exo_pin.studies.robustness import robustness_table

    runs = {"hybrid": _Run([4e-6, 0.0123, 0.1, 1.0, 2.5, 0.5, 0.25]), "pd": _Run([1.0] * 7, diverged=True)}
    lines = max_error_table(runs, "simultaneous").splitlines()
    assert lines[0] == "| controller | source | " + " | ".join(f"joint {j}" for j in range(1, 8)) + " |"
    assert lines[2] == "| hybrid | ours | 4e-06 | 0.0123 | 0.1 | 1 | 2.5 | 0.5 | 0.25 |"
    assert lines[3] == "| | paper (Table 7) | " + " | ".join(fmt(x) for x in TABLE7["hybrid"]) + " |"
    assert lines[4].startswith("| pd (diverged) | ours | 1 |") and len(lines) == 5  # no paper row for pd
    assert metric_table(runs, "rms_error_deg", ("mean_tick_us",)).splitlines()[2].endswith("| 12.35 |")
    rob = {"nominal": {c: r.metrics() for c, r in runs.items()}}
    assert robustness_table(rob).splitlines()[2] == "| nominal | 2.5 | diverged at 0.153 s |"  # never a number


def test_exact_numbers_read_back_to_the_same_doubles():
    import numpy as np

    from exo_pin.util.report import exact_number, exact_numbers

    rng = np.random.default_rng(0)
    x = np.concatenate([rng.standard_normal(200) * 10.0 ** rng.integers(-12, 6, 200), [0.0, -0.0, 1.0, -3.0]])
    assert [float(t) for t in exact_numbers(x).split()] == x.tolist()
    assert (exact_number(1.0), exact_number(-0.0), exact_numbers([[1.5, 0.0], [2.0, -4.25]])) == ("1", "0", "1.5 0 2 -4.25")

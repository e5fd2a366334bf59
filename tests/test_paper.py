"""exo_pin.paper: the paper's printed numbers, consistent with each other and used where they apply."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from exo_pin import paper

PACKAGE = Path(paper.__file__).parent


def test_ground_floor_imports_nothing_from_the_package():
    tree = ast.parse(Path(paper.__file__).read_text(encoding="utf-8"))
    imports = [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert all(isinstance(n, ast.ImportFrom) and n.module == "__future__" for n in imports)


def test_table2_grid():
    assert paper.TABLE2_SPEEDS_DEG_S == tuple(float(s) for s in range(10, 101, 10))
    assert paper.TABLE2_HEIGHTS_IN == (50.0, 55.0, 60.0, 70.0, 75.0)
    assert len(paper.TABLE2_WEIGHTS_LB) == 11 and paper.TABLE2_WEIGHTS_LB[0] == 150.0
    assert paper.TABLE2_MODES == ("sequential", "simultaneous")


def test_section2_numbers():
    assert paper.PAPER_SAMPLES // 10 == 4_356_088  # "downsampled by a factor of ten": the printed count
    assert math.isclose(sum(paper.PAPER_SPLIT), 1.0)
    sizes = (23, *paper.PAPER_HIDDEN, 7)
    n_params = sum(a * b + b for a, b in zip(sizes, sizes[1:]))
    assert n_params == 973 != paper.PAPER_N_PARAMETERS_PRINTED  # the printed 224 is a typo


def test_tables_6_and_7_cover_every_compared_controller():
    assert set(paper.TABLES_6_7) == set(paper.TABLE2_MODES)
    assert paper.TABLES_6_7["sequential"] == ("Table 6", paper.TABLE6)
    assert paper.TABLES_6_7["simultaneous"] == ("Table 7", paper.TABLE7)
    for table in (paper.TABLE6, paper.TABLE7):
        assert set(table) == set(paper.CONTROLLER_NAMES)
        assert all(len(row) == 7 and all(0 < x < 1 for x in row) for row in table.values())
    assert paper.TABLE6["hybrid"][1] == 0.01642  # kept as printed


def test_the_package_takes_the_papers_numbers_from_paper():
    """The modules that use a printed number read it from exo_pin.paper (one definition)."""
    from exo_pin.controllers import pd
    from exo_pin.motion import movements as motions
    from exo_pin.studies import compare

    assert compare.PAPER_TABLE6 is paper.TABLE6 and compare.PAPER_TABLE7 is paper.TABLE7
    assert motions.TABLE2_SPEEDS_DEG_S is paper.TABLE2_SPEEDS_DEG_S and motions.MODES is paper.TABLE2_MODES
    assert (pd.PAPER_KP, pd.PAPER_KV) == (paper.HYBRID_KP, paper.HYBRID_KV)


@pytest.mark.parametrize("module", ["motion/movements.py", "studies/compare.py", "stability/continuous.py", "leg/friction.py",
                                    "studies/anova.py", "studies/robustness.py",
                                    "controllers/tuning.py"])
def test_no_copy_of_a_printed_table_or_gain(module):
    """No literal copy of Tables 6-7's rows, or of the hybrid's gains as code (docstrings may cite them)."""
    tree = ast.parse((PACKAGE / module).read_text(encoding="utf-8"))
    docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                  if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef)) and n.body
                  and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    numbers = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and id(n) not in docstrings
               and isinstance(n.value, float)]
    assert 3000.0 not in numbers and 250.0 not in numbers
    assert not {0.0558, 0.01642, 0.1181, 0.3240, 0.6450} & set(numbers)

"""Every docstring example of the package runs and prints what it shows (after python-control's doctest run).

Scope
-----
* Modules: every ``.py`` file under ``exo_pin/``, imported by name, except ``exo_pin.cli.__main__``
  (running it is running the command line). The README's examples are run by ``tests/test_readme.py``.
* Docstrings: what :class:`doctest.DocTestFinder` finds in each module: the module's own, its
  classes, functions, methods, properties and nested classes, each in the module that defines it
  (a name a package face re-exports is run once, at home). A docstring without ``>>>`` is no case.
* Each docstring is one case, ``module.qualname``, run by :class:`doctest.DocTestRunner` with
  ``ELLIPSIS | NORMALIZE_WHITESPACE`` in a fresh copy of its module's globals, from a temporary
  working directory; a failure shows the runner's report.

Rules for examples: they write nowhere but a temporary directory (:mod:`tempfile`), and they print
what does not depend on the CPU (shapes, names, booleans such as ``np.allclose``, values rounded to
a few digits), since the test runs on any x86-64 machine. :func:`test_entry_points_have_examples`
holds the main entry points to an ``Examples`` section with at least one example.
"""

from __future__ import annotations

import copy
import doctest
import importlib
import inspect
import io
from pathlib import Path

import pytest
from numpydoc.docscrape import NumpyDocString

PACKAGE = Path(__file__).resolve().parent.parent / "exo_pin"
SKIPPED_MODULES = ("exo_pin.cli.__main__",)
OPTIONFLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE

ENTRY_POINTS = (
    "exo_pin.leg.model.load_subject",
    "exo_pin.leg.model.load_urdf",
    "exo_pin.leg.dynamics",  # a module: every name of its __all__
    "exo_pin.leg.subject.Subject",
    "exo_pin.leg.template.render_urdf",
    "exo_pin.leg.anthropometry.compute_anthropometry",
    "exo_pin.controllers.make_controller",
    "exo_pin.sim.simulator.simulate",
    "exo_pin.motion.spec.reference_from_spec",
    "exo_pin.motion.gaitlab.read_gaitlab",
    "exo_pin.networks.resolve",
)
"""What a user calls first; each has an ``Examples`` section with at least one doctest."""


def module_names() -> list[str]:
    """The package's modules by dotted name, from the files under ``exo_pin/``."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if name not in SKIPPED_MODULES:
            out.append(name)
    return out


def collect() -> tuple[dict[str, doctest.DocTest], dict[str, str]]:
    """The docstrings with examples, by ``module.qualname``, and the modules that failed to import."""
    finder = doctest.DocTestFinder()
    tests: dict[str, doctest.DocTest] = {}
    errors: dict[str, str] = {}
    for name in module_names():
        try:
            module = importlib.import_module(name)
        except Exception as exc:  # one failing case; the other modules are still collected
            errors[name] = f"{type(exc).__name__}: {exc}"
            continue
        for test in finder.find(module, name):
            if test.examples:
                tests.setdefault(test.name, test)
    return dict(sorted(tests.items())), errors


def run_doctest(test: doctest.DocTest) -> tuple[doctest.TestResults, str]:
    """Run one docstring's examples on a fresh copy of its globals: the results and the runner's report."""
    test = copy.copy(test)
    test.globs = dict(test.globs)  # the runner clears the globals it ran in; the collected ones stay whole
    report = io.StringIO()
    runner = doctest.DocTestRunner(verbose=False, optionflags=OPTIONFLAGS)
    results = runner.run(test, out=report.write)
    return results, report.getvalue()


def resolve_name(dotted: str) -> object:
    """The object a dotted name names: its longest importable module, then attributes."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def entry_points() -> list[str]:
    """:data:`ENTRY_POINTS`, a module expanded into the names of its ``__all__``."""
    out = []
    for dotted in ENTRY_POINTS:
        try:
            obj = resolve_name(dotted)
        except (ImportError, AttributeError):  # a name that is gone fails its own case
            obj = None
        out += [f"{dotted}.{n}" for n in obj.__all__] if inspect.ismodule(obj) else [dotted]
    return out


def example_problems(obj: object, where: str) -> list[str]:
    """Why ``obj``'s docstring fails the entry-point rule: no docstring, no ``Examples`` section, or one without ``>>>``."""
    doc = inspect.getdoc(obj)
    if not doc:
        return [f"{where}: no docstring"]
    section = "\n".join(NumpyDocString(doc)["Examples"])
    if not section.strip():
        return [f"{where}: no Examples section"]
    if not doctest.DocTestParser().get_examples(section):
        return [f"{where}: its Examples section has no doctest (>>> lines)"]
    return []


TESTS, IMPORT_ERRORS = collect()


# ---------------------------------------------------------------------------------------------
# The tests
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(TESTS))
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a relative path an example writes lands in a temporary directory
    results, report = run_doctest(TESTS[name])
    assert results.failed == 0, f"{name}: {results.failed} of {results.attempted} examples failed\n{report}"


def test_every_module_imports():
    assert not IMPORT_ERRORS, "\n".join(f"{m}: {e}" for m, e in IMPORT_ERRORS.items())


def test_the_scope_is_the_package():
    names = module_names()
    assert "exo_pin" in names and "exo_pin.leg.dynamics" in names and "exo_pin.cli.model" in names
    assert "exo_pin.cli.__main__" not in names
    for name in ("exo_pin", "exo_pin.util.faces.lazy_face", "exo_pin.leg.model.load_subject",
                 "exo_pin.leg.dynamics.mass_matrix", "exo_pin.leg.subject.Subject"):
        assert name in TESTS, name  # module, function and class docstrings are all collected
    assert len(TESTS) >= 15, list(TESTS)


@pytest.mark.parametrize("where", entry_points())
def test_entry_points_have_examples(where):
    problems = example_problems(resolve_name(where), where)
    assert not problems, "\n".join(problems)


def test_dynamics_entry_points_are_its_wrappers():
    names = entry_points()
    for wrapper in ("mass_matrix", "inverse_dynamics", "forward_dynamics", "nonlinear_effects", "gravity"):
        assert f"exo_pin.leg.dynamics.{wrapper}" in names, wrapper


# --- the self-test: a planted wrong example fails, a right one passes, a missing section is seen ---

def _planted(docstring: str) -> doctest.DocTest:
    return doctest.DocTestParser().get_doctest(docstring, {}, "planted", "planted.py", 0)


def test_runner_reports_a_wrong_example():
    results, report = run_doctest(_planted(">>> 1 + 1\n3\n"))
    assert results.failed == 1 and results.attempted == 1
    assert "Expected:\n    3\nGot:\n    2" in report


def test_runner_reports_an_exception():
    results, report = run_doctest(_planted(">>> import math\n>>> math.sqrt(-1)\n0.0\n"))
    assert results.failed == 1 and "ValueError: math domain error" in report


def test_runner_passes_a_right_example_with_its_flags():
    results, report = run_doctest(_planted(">>> list(range(20))\n[0, 1,\n 2, ..., 19]\n"))
    assert results.failed == 0 and results.attempted == 1, report


def _no_examples() -> None:
    """Summary.

    Notes
    -----
    Words, no example.
    """


def _prose_examples() -> None:
    """Summary.

    Examples
    --------
    Call it.
    """


def _with_examples() -> None:
    """Summary.

    Examples
    --------
    >>> _with_examples()
    """


def test_example_rule_catches_what_is_missing():
    assert "no Examples section" in example_problems(_no_examples, "f")[0]
    assert "no doctest" in example_problems(_prose_examples, "f")[0]
    assert example_problems(_with_examples, "f") == []
    assert "no docstring" in example_problems(lambda: None, "f")[0]

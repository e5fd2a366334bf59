"""Every public signature agrees with its numpydoc docstring (after python-control's ``docstrings_test.py``).

Scope
-----
* Modules: every ``.py`` file under ``exo_pin/`` except ``exo_pin/cli/`` (a command line; its
  options are documented by ``--help``).
* The public API is each module's ``__all__``. A name that a package ``__init__`` re-exports
  (eagerly, or lazily through ``_NAMES`` / ``__getattr__``) is checked once, in the module that
  defines it (``obj.__module__``); a name re-exported from outside ``exo_pin`` is not checked.
  Every module that defines a public top-level function or class has an ``__all__``, so nothing
  falls out of scope unseen.
* Only functions and classes are checked (constants document themselves in the attribute
  docstring below them). Compiled numba kernels (``@njit``, numba dispatchers) are skipped:
  their arguments are preallocated buffers, documented in their module.
* A module that fails to import fails :func:`test_every_module_imports`; the others are still
  checked.

Rules (docstrings parsed by :class:`numpydoc.docscrape.NumpyDocString`)
------------------------------------------------------------------------
* Functions in ``__all__`` (a ``functools.cache`` wrapper is checked as the function it wraps):
  every parameter of the signature appears in the ``Parameters`` section, and every documented
  parameter is in the signature; ``a, b : float`` groups several. ``*args`` / ``**kwargs`` must be
  documented, under their starred names (``**options``; a backslash-escaped ``\\*\\*options``
  counts too). A function whose return annotation is not ``None`` (or, unannotated, one that
  returns a value or yields) has a ``Returns`` or ``Yields`` section.
* Classes in ``__all__``: the class docstring's ``Parameters`` section documents the
  constructor, under the function rule. For a dataclass or a named tuple the constructor is the
  generated one: its ``init`` fields are documented in ``Parameters`` (``Attributes`` is for
  anything else: non-init fields, properties, state). A class that inherits its constructor
  documents only what it adds (the parameters are documented where the constructor is
  defined), and protocols have no constructor to document.
* Public methods (defined in the class, not starting with ``_``, properties excluded) with two
  or more parameters besides ``self`` / ``cls`` are held to the function rule. A method
  without a docstring of its own inherits its base's (:func:`inspect.getdoc`), which must then
  fit its signature. Every other public method is held to the parts that can go stale: no
  documented parameter absent from its signature.
* Every checked docstring parses without numpydoc warnings and carries no Google-style section
  header (``Args:``, ``Returns:``, ``Raises:`` ...): those sections are numpydoc's.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import textwrap
import warnings
from pathlib import Path

import pytest
from numpydoc.docscrape import NumpyDocString

PACKAGE = Path(__file__).resolve().parent.parent / "exo_pin"
SKIPPED_PACKAGES = ("exo_pin.cli",)
GOOGLE_HEADERS = {"Args:", "Arguments:", "Parameters:", "Params:", "Returns:", "Return:", "Yields:", "Yield:", "Raises:",
                  "Attributes:", "Example:", "Examples:", "Note:", "Notes:", "Warns:", "See Also:", "Keyword Args:",
                  "Keyword Arguments:", "Other Parameters:", "References:", "Todo:"}
NO_RETURN = {"None", "NoReturn", "Never", "typing.NoReturn"}


# ---------------------------------------------------------------------------------------------
# The scope
# ---------------------------------------------------------------------------------------------

def module_names() -> list[str]:
    """The library's modules by dotted name, from the files under ``exo_pin/``."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if not any(name == p or name.startswith(p + ".") for p in SKIPPED_PACKAGES):
            out.append(name)
    return out


def is_numba_kernel(obj) -> bool:
    return hasattr(obj, "py_func") and type(obj).__module__.startswith("numba")


def as_function(obj):
    """The plain function behind ``obj`` (a function, or a ``functools`` cache wrapper), or None."""
    if is_numba_kernel(obj):
        return None
    if inspect.isfunction(obj):
        return obj
    wrapped = getattr(obj, "__wrapped__", None)
    return wrapped if callable(obj) and inspect.isfunction(wrapped) else None


IMPORT_ERRORS: dict[str, str] = {}
"""Modules that failed to import while the scope was collected (one test reports them)."""


def public_api() -> dict[str, object]:
    """Every function and class the ``__all__`` lists offer, by ``module.qualname`` of its definition."""
    api: dict[str, object] = {}
    for name in module_names():
        try:
            module = importlib.import_module(name)
        except Exception as exc:  # reported by test_every_module_imports; the others are still checked
            IMPORT_ERRORS[name] = f"{type(exc).__name__}: {exc}"
            continue
        for attr in getattr(module, "__all__", ()):
            obj = getattr(module, attr)
            if not (inspect.isclass(obj) or as_function(obj) is not None):
                continue
            home = getattr(obj, "__module__", "") or ""
            if not home.startswith("exo_pin") or any(home == p or home.startswith(p + ".") for p in SKIPPED_PACKAGES):
                continue
            api.setdefault(f"{home}.{obj.__qualname__}", obj)
    return dict(sorted(api.items()))


def public_methods(cls: type) -> dict[str, tuple[object, bool]]:
    """The public methods ``cls`` defines itself: name -> (function, whether its first parameter is bound)."""
    out = {}
    for name, raw in vars(cls).items():
        if name.startswith("_") or isinstance(raw, property):
            continue
        if isinstance(raw, staticmethod):
            func, bound = raw.__func__, False
        elif isinstance(raw, classmethod):
            func, bound = raw.__func__, True
        else:
            func, bound = as_function(raw), True
        if func is not None and inspect.isfunction(func):
            out[name] = (func, bound)
    return out


# ---------------------------------------------------------------------------------------------
# The checkers: each returns its problems, an empty list when the docstring fits
# ---------------------------------------------------------------------------------------------

def parse(doc: str | None, where: str) -> tuple[NumpyDocString | None, list[str]]:
    """The parsed docstring and the problems of its form (missing, numpydoc warnings, Google headers)."""
    if not doc or not doc.strip():
        return None, [f"{where}: no docstring"]
    problems = [f"{where}: Google-style section {line.strip()!r}; use a numpydoc section"
                for line in doc.splitlines() if line.strip() in GOOGLE_HEADERS]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            parsed = NumpyDocString(doc)
        except Exception as exc:  # numpydoc raises ValueError on, e.g., a repeated section
            return None, problems + [f"{where}: numpydoc cannot parse it: {exc}"]
    problems += [f"{where}: numpydoc: {w.message}" for w in caught]
    return parsed, problems


def documented_names(parsed: NumpyDocString) -> list[str]:
    """The names of the ``Parameters`` section, groups (``a, b : float``) split, escapes removed."""
    names = []
    for param in parsed["Parameters"]:
        names += [n.strip().replace("\\", "") for n in param.name.split(",") if n.strip()]
    return names


def signature_names(sig: inspect.Signature, bound: bool) -> list[str]:
    """The parameters a docstring must name, ``*args`` / ``**kwargs`` starred; a bound first one dropped."""
    params = list(sig.parameters.values())[1 if bound else 0:]
    star = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}
    return [star.get(p.kind, "") + p.name for p in params]


def parameter_problems(parsed: NumpyDocString, expected: list[str], where: str, *, require: bool = True) -> list[str]:
    """Signature against ``Parameters``: undocumented (when ``require``), absent and repeated names."""
    documented = documented_names(parsed)
    problems = []
    if require:
        problems += [f"{where}: parameter {n!r} is not documented" for n in expected if n not in documented]
    known = set(expected) | {n.lstrip("*") for n in expected}
    problems += [f"{where}: documented parameter {n!r} is not in the signature" for n in documented if n not in known]
    problems += [f"{where}: parameter {n!r} is documented twice" for n in sorted(set(documented))
                 if documented.count(n) > 1]
    return problems


def _returns_a_value(func) -> bool:
    """Whether an unannotated function returns a value or yields (its own body, nested defs not counted)."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return False
    body = tree.body[0]
    stack = list(ast.iter_child_nodes(body))
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
        stack.extend(ast.iter_child_nodes(node))
    return False


def returns_something(func) -> bool:
    annotation = inspect.signature(func).return_annotation
    if annotation is inspect.Signature.empty:
        return _returns_a_value(func)
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", repr(annotation))
    return text.strip("'\"") not in NO_RETURN and annotation is not None


def check_function(func, where: str, *, bound: bool = False) -> list[str]:
    """The function rule: parameters both ways, and a ``Returns``/``Yields`` section when it returns a value."""
    func = as_function(func) or func
    parsed, problems = parse(inspect.getdoc(func), where)
    if parsed is None:
        return problems
    problems += parameter_problems(parsed, signature_names(inspect.signature(func), bound), where)
    if returns_something(func) and not (parsed["Returns"] or parsed["Yields"]):
        problems.append(f"{where}: returns a value but has no Returns section")
    return problems


def check_method(func, where: str, *, bound: bool = True) -> list[str]:
    """A public method: the function rule with two or more parameters besides self, else only what can go stale."""
    names = signature_names(inspect.signature(func), bound)
    if len(names) >= 2:
        return check_function(func, where, bound=bound)
    parsed, problems = parse(inspect.getdoc(func), where)
    if parsed is None:
        return []  # a method of one parameter needs no docstring here
    return problems + parameter_problems(parsed, names, where, require=False)


def _constructor_is_own(cls: type) -> bool:
    if dataclasses.is_dataclass(cls) or (issubclass(cls, tuple) and hasattr(cls, "_fields")):
        return True
    return "__init__" in vars(cls) or "__new__" in vars(cls)


def check_class(cls: type, where: str) -> list[str]:
    """The class rule: the constructor against the class docstring's ``Parameters``; then its public methods."""
    parsed, problems = parse(inspect.getdoc(cls), where)
    if parsed is not None and not getattr(cls, "_is_protocol", False):
        try:
            names = signature_names(inspect.signature(cls), bound=False)
        except (TypeError, ValueError):  # a builtin's constructor (an exception, a warning, a dict)
            names = []
        problems += parameter_problems(parsed, names, where, require=_constructor_is_own(cls))
    for name, (func, bound) in public_methods(cls).items():
        problems += check_method(func, f"{where}.{name}", bound=bound)
    return problems


def check(obj, where: str) -> list[str]:
    return check_class(obj, where) if inspect.isclass(obj) else check_function(obj, where)


API = public_api()


def count_checked() -> tuple[int, int, int]:
    """How many functions, classes and fully checked methods (two or more parameters) the test holds."""
    functions = sum(1 for o in API.values() if not inspect.isclass(o))
    classes = [o for o in API.values() if inspect.isclass(o)]
    methods = sum(1 for c in classes for f, b in public_methods(c).values()
                  if len(signature_names(inspect.signature(f), b)) >= 2)
    return functions, len(classes), methods


# ---------------------------------------------------------------------------------------------
# The tests
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("where", list(API))
def test_docstring_fits_the_signature(where):
    problems = check(API[where], where)
    assert not problems, "\n".join(problems)


def test_the_scope_is_the_library():
    names = module_names()
    assert "exo_pin.leg.dynamics" in names and "exo_pin.networks.checkpoint" in names
    assert not any(n.startswith("exo_pin.cli") for n in names)
    functions, classes, methods = count_checked()
    assert functions > 100 and classes > 30 and methods > 10, (functions, classes, methods)
    assert "exo_pin.networks.mlp_kernel.mlp_forward" not in API  # a numba kernel
    assert "exo_pin.motion.walking.gait_table" in API  # a functools.cache wrapper, checked as its function
    assert "exo_pin.controllers.make_controller" in API  # defined in a package __init__


def test_every_module_imports():
    assert not IMPORT_ERRORS, "\n".join(f"{m}: {e}" for m, e in IMPORT_ERRORS.items())


def test_every_module_with_public_definitions_has_all():
    missing = []
    for name in module_names():
        if name in IMPORT_ERRORS:
            continue
        module = importlib.import_module(name)
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        public = [n.name for n in tree.body
                  if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and not n.name.startswith("_")]
        if public and not hasattr(module, "__all__"):
            missing.append(f"{name}: {public}")
    assert not missing, "modules without __all__: " + "; ".join(missing)


# --- the self-test: a planted mismatch of each kind is caught, a correct docstring passes ---

def _undocumented(a: int, b: float) -> None:
    """Summary.

    Parameters
    ----------
    a : int
        Documented; ``b`` is not.
    """


def _ghost(a: int) -> None:
    """Summary.

    Parameters
    ----------
    a : int
        Real.
    c : float
        Not in the signature.
    """


def _correct(a: int, b: float, *args, key: str = "x", **options) -> float:
    """Summary.

    Parameters
    ----------
    a, b : int and float
        Grouped.
    *args
        Starred.
    key : str, optional
        Keyword-only.
    \\*\\*options
        Escaped, as numpydoc writes it.

    Returns
    -------
    float
        Something.
    """
    return 0.0


def _no_returns(a: int):
    """Summary.

    Parameters
    ----------
    a : int
        Real.
    """
    return a + 1


def _google(a: int) -> None:
    """Summary.

    Args:
        a: Google style.
    """


class _UndocumentedClass:
    """Summary.

    Parameters
    ----------
    a : int
        Only ``a``.
    """

    def __init__(self, a: int, b: int) -> None:
        self.a, self.b = a, b

    def method(self, x: float, y: float) -> float:
        """Summary; neither parameter documented, no Returns."""
        return x + y


@dataclasses.dataclass
class _GhostField:
    """Summary.

    Parameters
    ----------
    a : int
        A field.
    gone : int
        A field that was removed.
    """

    a: int


@dataclasses.dataclass
class _CorrectClass:
    """Summary.

    Parameters
    ----------
    a : int
        A field.
    """

    a: int
    cache: dict = dataclasses.field(default_factory=dict, init=False)

    def method(self, x: float, y: float) -> float:
        """Summary.

        Parameters
        ----------
        x, y : float
            Added.

        Returns
        -------
        float
            The sum.
        """
        return x + y

    def one(self, x: float) -> float:
        """One parameter: no sections required."""
        return x


def test_the_checker_finds_planted_mismatches():
    problems = check_function(_undocumented, "undocumented")
    assert problems == ["undocumented: parameter 'b' is not documented"]
    problems = check_function(_ghost, "ghost")
    assert problems == ["ghost: documented parameter 'c' is not in the signature"]
    assert check_function(_correct, "correct") == []
    assert check_function(_no_returns, "no_returns") == ["no_returns: returns a value but has no Returns section"]
    problems = check_function(_google, "google")
    assert any("Google-style section 'Args:'" in p for p in problems) and any("'a' is not documented" in p for p in problems)

    problems = check_class(_UndocumentedClass, "Cls")
    assert "Cls: parameter 'b' is not documented" in problems
    assert {"Cls.method: parameter 'x' is not documented", "Cls.method: parameter 'y' is not documented",
            "Cls.method: returns a value but has no Returns section"} <= set(problems)
    assert check_class(_GhostField, "Ghost") == ["Ghost: documented parameter 'gone' is not in the signature"]
    assert check_class(_CorrectClass, "Correct") == []

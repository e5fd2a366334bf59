"""The package's layers: no import cycle, a reader of networks imports no controller, one input layout."""

from __future__ import annotations

import ast
import io
import re
import subprocess
import sys
import tokenize
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "exo_pin"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    base = module.split(".") if is_package else module.split(".")[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def import_graph() -> dict[str, set[str]]:
    """Edges module -> package modules it imports, lazy (function-level) imports included.

    Importing ``a.b.c`` runs ``a.b``'s ``__init__`` too (the way the old hidden cycle arose), so
    that edge is added for every package below the top level.
    """
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.ImportFrom):
                base = _resolve(mod, is_pkg, node.level, node.module) if node.level else (node.module or "")
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in mods else base)
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                if t not in mods:
                    continue
                parts = t.split(".")
                for i in range(2, len(parts) + 1):  # the package __init__s on the way, then the module
                    dep = ".".join(parts[:i])
                    if dep in mods and dep != mod and not mod.startswith(dep + "."):
                        graph[mod].add(dep)
                if t == "exo_pin" and mod != "exo_pin":
                    graph[mod].add("exo_pin")
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_the_package_has_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_a_planted_cycle():
    graph = import_graph()
    graph["exo_pin.features"].add("exo_pin.networks.mlp")  # network imports features
    assert find_cycle(graph) is not None
    assert {"exo_pin.sim", "exo_pin.sim.lockstep"} <= graph["exo_pin.dataset.worker"]  # package __init__ too


WINGS = [  # (rank, wing, module prefixes): a module imports its own wing or lower ranks only; one line a folder
    (0, "base", ("exo_pin.errors", "exo_pin._version", "exo_pin.paper")),  # the package's own files: errors, constants
    (1, "util", ("exo_pin.util",)),
    (2, "vocabulary", ("exo_pin.features", "exo_pin.sampling")),  # the input layout, the loop setting
    (3, "leg", ("exo_pin.leg",)),
    (4, "motion", ("exo_pin.motion",)),
    (4, "networks", ("exo_pin.networks",)),
    (4, "stability", ("exo_pin.stability",)),
    (5, "controllers", ("exo_pin.controllers",)),
    (5, "stance", ("exo_pin.stance",)),
    (6, "sim", ("exo_pin.sim",)),
    (7, "dataset", ("exo_pin.dataset",)),
    (8, "training", ("exo_pin.training",)),
    (9, "studies", ("exo_pin.studies",)),
    (10, "cli", ("exo_pin.cli",)),
    (11, "face", ("exo_pin",)),
]


def wing_of(module: str) -> tuple[int, str]:
    best = max((p for _, _, ps in WINGS for p in ps if module == p or module.startswith(p + ".")), key=len, default=None)
    assert best is not None, f"{module} is in no wing of WINGS: place it"
    return next((rank, wing) for rank, wing, ps in WINGS if best in ps)


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Edges to a higher rank, or to another wing of the same rank."""
    bad = []
    for mod, deps in graph.items():
        (r, w) = wing_of(mod)
        for dep in deps:
            (rd, wd) = wing_of(dep)
            if rd > r or (rd == r and wd != w):
                bad.append(f"{mod} ({w}) -> {dep} ({wd})")
    return sorted(bad)


def test_no_module_imports_a_layer_above_it():
    """The wings' order (WINGS), lazy imports included: ground, then the model side and motions, networks,
    controllers, simulation, data, training, studies, the command line; the package face loads lazily."""
    assert upward_imports(import_graph()) == []


def test_the_layer_check_finds_a_planted_upward_import():
    graph = import_graph()
    graph["exo_pin.networks.mlp"].add("exo_pin.controllers.pd")   # a network reading a controller
    graph["exo_pin.motion.spec"].add("exo_pin.networks.mlp")      # a peer wing of the same rank
    graph["exo_pin.motion.gaps"].add("exo_pin.leg.model")         # a wing below: allowed
    assert upward_imports(graph) == ["exo_pin.motion.spec (motion) -> exo_pin.networks.mlp (networks)",
                                     "exo_pin.networks.mlp (networks) -> exo_pin.controllers.pd (controllers)"]


@pytest.mark.parametrize("module, forbidden", [
    ("exo_pin.features", ("pinocchio", "xacro", "torch")),
    ("exo_pin.errors", ("pinocchio", "xacro", "torch", "numpy")),
    ("exo_pin.networks", ("pinocchio", "xacro")),
])
def test_light_modules_import_without_the_heavy_libraries(module, forbidden):
    """``import exo_pin.features, exo_pin.errors`` loads neither Pinocchio nor xacro (the package face is
    lazy), and the networks wing, a shipped network resolved and run included, needs no Pinocchio."""
    run = (f"import {module} as m; from exo_pin.networks import resolve; import numpy as np; "
           "resolve('lagrangian').predict(np.zeros(23)); resolve('paper').predict(np.zeros(23))"
           if module == "exo_pin.networks" else f"import {module}")
    code = f"import sys; {run}; print(' '.join(m.split('.')[0] for m in sys.modules))"
    loaded = set(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split())
    assert not loaded & set(forbidden), f"import {module} loads {sorted(loaded & set(forbidden))}"


MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80


def _compiled(node: ast.AST) -> bool:
    """A numba kernel (``@njit``/``@numba.njit(...)``): written as one loop nest for the compiler."""
    for d in getattr(node, "decorator_list", []):
        target = d.func if isinstance(d, ast.Call) else d
        if (target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")) in ("njit", "jit"):
            return True
    return False


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """Functions longer than ``limit`` lines, signature and body, their docstring aside (a numpydoc
    Parameters section for a dozen options is documentation, not code to read through)."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _compiled(node):
            n = node.end_lineno - node.lineno + 1
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                n -= first.end_lineno - first.lineno + 1
            if n > limit:
                out.append((node.name, n))
    return out


def test_no_module_over_500_lines_and_no_function_over_80():
    lines = {m: len(p.read_text(encoding="utf-8").splitlines()) for m, p in _modules().items()}
    long_modules = {m: n for m, n in lines.items() if n > MAX_MODULE_LINES}
    long_funcs = {m: f for m, p in _modules().items() if (f := long_functions(p.read_text(encoding="utf-8")))}
    assert not long_modules, f"modules over {MAX_MODULE_LINES} lines: {long_modules}"
    assert not long_funcs, f"functions over {MAX_FUNCTION_LINES} lines (docstrings and compiled kernels aside): {long_funcs}"


def test_the_length_check_counts_lines_and_spares_kernels():
    body = "\n".join(f"    x = {i}" for i in range(80))
    assert long_functions(f"def f():\n{body}\n") == [("f", 81)]
    assert long_functions(f"@njit(cache=True)\ndef f():\n{body}\n") == []
    assert long_functions(f"def f():\n{body[:-10]}\n") == []
    doc = '    """Summary.\n\n' + "    more\n" * 30 + '    """\n'
    assert long_functions(f"def f():\n{doc}{body[:-10]}\n") == []        # the docstring is not counted
    assert long_functions(f"def f():\n{doc}{body}\n") == [("f", 81)]


KIND_NAMES = ("mlp", "lagrangian")
KIND_CLASSES = ("InverseDynamicsNet", "LagrangianNet")


def kind_questions(source: str) -> list[str]:
    """Where code asks which kind a network is: a comparison with a kind's name, ``isinstance`` with a
    kind's class, or a comparison of a ``.kind``."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            parts = [node.left, *node.comparators]
            consts = [c.value for p in parts for c in ast.walk(p) if isinstance(c, ast.Constant)]
            if any(v in KIND_NAMES for v in consts) or any(isinstance(p, ast.Attribute) and p.attr == "kind" for p in parts):
                out.append(f"line {node.lineno}: comparison")
        elif isinstance(node, ast.Call) and getattr(node.func, "id", "") in ("isinstance", "issubclass"):
            names = {getattr(n, "id", getattr(n, "attr", "")) for n in ast.walk(node.args[1])} if len(node.args) > 1 else set()
            if names & set(KIND_CLASSES):
                out.append(f"line {node.lineno}: isinstance")
    return out


def test_only_the_registry_asks_which_kind_a_network_is():
    """Kinds differ through the interface (exo_pin.networks.base) and are listed in exo_pin.networks.registry."""
    found = {m: q for m, p in _modules().items() if m != "exo_pin.networks.registry"
             and (q := kind_questions(p.read_text(encoding="utf-8")))}
    assert not found, f"'is it Lagrangian?' asked outside the registry: {found}"


@pytest.mark.parametrize("source", [
    "if opts.model == 'lagrangian':\n    pass\n",
    "ok = isinstance(net, LagrangianNet)\n",
    "ok = net.kind != other\n",
    "ok = arch.get('kind', 'mlp') in ('mlp',)\n",
])
def test_the_kind_check_catches_each_question(source):
    assert kind_questions(source)
    assert not kind_questions("kind = 'lagrangian'\nx = net.lm_applies and y\n")


def _code_tokens(path: Path) -> str:
    """The module's code with comments and strings (docstrings included) removed."""
    out = []
    for tok in tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline):
        if tok.type in (tokenize.COMMENT, tokenize.STRING):
            continue
        out.append(tok.string)
    return " ".join(out)


LAYOUT_SPELLINGS = [
    re.compile(r"(?<![\w.])(?<!: )23(?![\w.])"),             # the leg's input count (not a dict value: Fig 23)
    re.compile(r"\b3 \* (\w+ \. )*(n|nv)\b"),                 # 3 nv + 2 written out
    re.compile(r"\[ (\w+ \. )*(n|nv) : 2 \* (\w+ \. )*(n|nv) \]"),  # the qd block sliced by hand
    re.compile(r"\[ (\w+ \. )*height_m , (\w+ \. )*mass_kg \]"),  # the subject columns built by hand
]
SUBJECT_NAMES_SPELLED = re.compile(r"[\"']height_m[\"']\s*,\s*[\"']mass_kg[\"']")


def test_only_features_spells_the_input_layout():
    """In the package, the benchmarks and the docs' scripts (tests may spell it: they check it)."""
    root = PACKAGE.parent
    files = {mod: path for mod, path in _modules().items() if mod != "exo_pin.features"}
    files |= {str(p.relative_to(root)): p for d in ("benchmarks", "docs", "examples") for p in sorted((root / d).glob("*.py"))}
    offenders = []
    for mod, path in files.items():
        code = _code_tokens(path)
        offenders += [f"{mod}: {p.pattern}" for p in LAYOUT_SPELLINGS if p.search(code)]
        if SUBJECT_NAMES_SPELLED.search(path.read_text(encoding="utf-8")):
            offenders.append(f"{mod}: the subject column names")
    assert not offenders, "the input layout is spelled outside exo_pin.features: " + "; ".join(offenders)


@pytest.mark.parametrize("source, caught", [
    ("x = np.zeros(23)\n", 0),
    ("def f(x, n):\n    return x[3 * n:]\n", 1),
    ("def f(x, nv):\n    return x[nv:2 * nv]\n", 2),
    ("s = np.array([r.subject.height_m, r.subject.mass_kg])\n", 3),
    ("fig = {'hybrid': 23}  # Fig 23, a comment with 23\n", -1),
])
def test_the_layout_check_catches_each_spelling(tmp_path, source, caught):
    fake = tmp_path / "fake.py"
    fake.write_text(source, encoding="utf-8")
    code = _code_tokens(fake)
    hits = [i for i, p in enumerate(LAYOUT_SPELLINGS) if p.search(code)]
    assert hits == ([] if caught == -1 else [caught])
    assert SUBJECT_NAMES_SPELLED.search('names = ("height_m", "mass_kg")')


EXEMPT_FROM_OWN_TESTS = {"exo_pin", "exo_pin._version", "exo_pin.cli.__main__", "exo_pin.motion", "exo_pin.studies",
                         "exo_pin.training", "exo_pin.leg", "exo_pin.sim", "exo_pin.stability", "exo_pin.util",
                         "exo_pin.stance"}
"""The package face (tests/test_packaging.py), the version, packages whose __init__ is a docstring, and the lazy
faces of leg, sim, stability, util and stance (each a table of names: tests/util/test_faces.py loads every name)."""


def own_tests_path(module: str) -> Path:
    """Where a module's tests live: exo_pin/X.py -> tests/test_X.py, exo_pin/P/Y.py -> tests/P/test_Y.py,
    a package's __init__ -> tests/P/test_init.py; the command line's modules -> tests/test_cli*.py."""
    parts = module.split(".")[1:]
    tests = PACKAGE.parent / "tests"
    if parts[0] == "cli":
        return tests / "test_cli.py"
    if _modules()[module].name == "__init__.py":
        return tests.joinpath(*parts, "test_init.py")
    return tests.joinpath(*parts[:-1], f"test_{parts[-1]}.py")


def test_each_library_module_has_its_own_test_file():
    missing = [f"{m} -> {own_tests_path(m).relative_to(PACKAGE.parent)}" for m in _modules()
               if m not in EXEMPT_FROM_OWN_TESTS and not own_tests_path(m).is_file()]
    assert not missing, "modules without their test file: " + "; ".join(missing)
    assert own_tests_path("exo_pin.networks.checkpoint").parts[-2:] == ("networks", "test_checkpoint.py")
    assert own_tests_path("exo_pin.controllers").parts[-2:] == ("controllers", "test_init.py")


# ---------------------------------------------------------------- every write is whole (issue 22)
def _is_tmp(arg: ast.AST) -> bool:
    """``tmp`` or ``str(tmp)``: the temporary path :func:`exo_pin.util.writing.replacing` yields."""
    if isinstance(arg, ast.Call) and isinstance(arg.func, ast.Name) and arg.func.id == "str" and arg.args:
        arg = arg.args[0]
    return isinstance(arg, ast.Name) and arg.id.startswith("tmp")


def direct_writes(source: str, name: str = "<src>") -> list[str]:
    """Calls that write a file in place rather than through :mod:`exo_pin.util.writing`: ``X.write_text(...)``,
    ``fig.savefig(...)``, ``np.savetxt(...)``, ``torch.save(...)``, ``save_file(...)``, ``json.dump(...)``
    and ``open(..., "w")``; a call given the temporary path of ``replacing`` (``tmp``) is whole."""
    methods = {"write_text", "write_bytes", "savefig", "savetxt", "to_csv", "to_json"}
    modules = {"save": ("torch", "np", "numpy"), "dump": ("json", "yaml", "pickle")}
    bad = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call) or any(_is_tmp(a) for a in node.args):
            continue
        f = node.func
        owner = f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) else None
        if isinstance(f, ast.Name) and f.id == "open":
            mode = node.args[1] if len(node.args) > 1 else next((k.value for k in node.keywords if k.arg == "mode"), None)
            if isinstance(mode, ast.Constant) and isinstance(mode.value, str) and set(mode.value) & set("wax+"):
                bad.append(f"{name}:{node.lineno} open(..., {mode.value!r})")
        elif (isinstance(f, ast.Attribute) and (f.attr in methods or owner in modules.get(f.attr, ()))) or (
                isinstance(f, ast.Name) and f.id == "save_file"):
            bad.append(f"{name}:{node.lineno} {ast.unparse(f)}(...)")
    return bad


def test_every_file_the_package_writes_goes_through_writing():
    """A write in place leaves half a file behind on a full disk or a kill; exo_pin.util.writing renames whole files
    into place."""
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "writing.py":
            continue
        bad += direct_writes(path.read_text(encoding="utf-8"), str(path.relative_to(PACKAGE)))
    assert bad == []


def test_the_write_check_finds_planted_writes():
    src = ("p.write_text('x')\nfig.savefig(out / 'a.png')\nnp.savetxt(path, a)\ntorch.save(s, p)\nopen(p, 'w')\n"
           "json.dump(d, f)\nnp.savetxt(tmp, a)\nopen(p)\nsave_file(t, str(tmp))\nckpt.save(net, d)\n")
    assert [b.split(" ", 1)[1] for b in direct_writes(src)] == [
        "p.write_text(...)", "fig.savefig(...)", "np.savetxt(...)", "torch.save(...)", "open(..., 'w')", "json.dump(...)"]


# ---------------------------------------------------------------- a controller or network is asked, not named (issue 34)
def _registry_names() -> tuple[set[str], set[str]]:
    from exo_pin.controllers import CONTROLLERS
    from exo_pin.networks.checkpoint import SHIPPED

    return set(CONTROLLERS), set(SHIPPED)


NAME_REGISTRIES = {"exo_pin.controllers", "exo_pin.networks.checkpoint", "exo_pin.networks.registry"}
"""Where a controller's or a shipped network's name may be compared: the registries that map names to classes."""


NAME_HOLDERS = re.compile(r"controller|ctl|network|(^|_)net($|_)|^name$", re.I)
"""Identifiers that hold a controller's or a network's name (or a collection of them)."""


def _holds_names(node: ast.AST) -> bool:
    while isinstance(node, ast.Subscript):
        node = node.value
    ident = node.id if isinstance(node, ast.Name) else node.attr if isinstance(node, ast.Attribute) else None
    return ident is not None and bool(NAME_HOLDERS.search(ident))


def name_questions(source: str, names: set[str]) -> list[str]:
    """Comparisons (``==``, ``!=``, ``in``, ``not in``) of a controller or network name held in a variable
    (:data:`NAME_HOLDERS`: ``name``, ``controller``, ``args.network`` ...) with a constant that is one of ``names``,
    alone or in a literal tuple, list or set: the code asks *which* controller or network it has instead of what it
    does. (A data set's ``labels == "ctc"`` or a grid named ``paper`` are other names that happen to be spelled alike.)"""
    out = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Compare):
            continue
        parts = (node.left, *node.comparators)
        if not any(_holds_names(p) for p in parts):
            continue
        for part in parts:
            elts = part.elts if isinstance(part, (ast.Tuple, ast.List, ast.Set)) else [part]
            hits = [e.value for e in elts if isinstance(e, ast.Constant) and isinstance(e.value, str) and e.value in names]
            if hits:
                out.append(f"line {node.lineno}: {hits[0]!r}")
                break
    return out


def test_no_code_compares_with_a_controller_or_network_name_outside_the_registries():
    """"Does this controller take a network?" is Controller.takes_network, "is its feedback the paper's torque PD?"
    Controller.torque_pd; a network's kind and name are the network's (exo_pin.networks.base)."""
    controllers, networks = _registry_names()
    found = {m: q for m, p in _modules().items() if m not in NAME_REGISTRIES
             and (q := name_questions(p.read_text(encoding="utf-8"), controllers | networks))}
    assert not found, f"a controller or network asked by its name: {found}"


@pytest.mark.parametrize("source", [
    "if name == 'hybrid':\n    pass\n",
    "net = resolve(x) if 'hybrid' in controllers else None\n",
    "ok = args.controller in ('hybrid', 'pd', 'pd_gravity')\n",
    "ok = network != 'lagrangian'\n",
])
def test_the_name_check_catches_each_question(source):
    controllers, networks = _registry_names()
    assert name_questions(source, controllers | networks)
    assert not name_questions("opts = {'net': net}\nr = by_ctl.get('hybrid')\nok = labels == 'ctc' and grid != 'paper'\n",
                              controllers | networks)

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
    assert {"exo_pin.controllers", "exo_pin.controllers.ctc"} <= graph["exo_pin.dataset.worker"]  # package __init__ too


@pytest.mark.parametrize("module, forbidden", [
    ("exo_pin.networks.mlp", ("exo_pin.controllers", "exo_pin.dataset")),
    ("exo_pin.dataset.store", ("exo_pin.controllers",)),
    ("exo_pin.training.optimizers", ("exo_pin.controllers",)),
    ("exo_pin.features", ("exo_pin.dataset", "exo_pin.controllers", "exo_pin.networks.mlp")),
])
def test_importing_a_layer_does_not_import_the_layers_above(module, forbidden):
    code = f"import sys, {module}; print(' '.join(m for m in sys.modules if m.startswith('exo_pin')))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert module in loaded
    bad = [m for m in loaded if any(m == f or m.startswith(f + ".") for f in forbidden)]
    assert not bad, f"import {module} loads {bad}"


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

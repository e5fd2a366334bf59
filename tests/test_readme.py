"""The README's two commands, its tour and its links stay true."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def fenced(lang: str = "", text: str = README) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def readme_commands() -> list[str]:
    block = README.split("<!-- readme-commands -->")[1].split("<!-- /readme-commands -->")[0]
    return [line for b in fenced(text=block) for line in b.splitlines() if line.startswith("python3 -m venv")]


def test_the_two_commands_demo_then_tests():
    demo, tests = readme_commands()
    assert "pip install . " in demo and "exo-pin demo" in demo
    assert "pip install -e '.[test]'" in tests and "pytest" in tests


def test_ci_runs_the_readme_commands_in_order():
    """.ci/run reads the two commands from the README's markers and runs them in order, then ruff."""
    ci = (ROOT / ".ci" / "run").read_text()
    assert "readme-commands" in ci and 'bash -c "${COMMANDS[0]}"' in ci and 'bash -c "${COMMANDS[1]}"' in ci
    assert ci.index("COMMANDS[0]}\"") < ci.index("COMMANDS[1]}\"") < ci.index("ruff check")
    extracted = subprocess.run(
        ["bash", "-c", "sed -n '/<!-- readme-commands -->/,/<!-- \\/readme-commands -->/p' README.md | grep '^python3 -m venv'"],
        cwd=ROOT, capture_output=True, text=True, check=True).stdout.splitlines()
    assert extracted == readme_commands()


def test_readme_is_an_entry_point():
    assert len(README.splitlines()) < 250
    for needle in ("shared/", "errata", "main job", "the target was"):
        assert needle not in README, needle


def test_every_relative_link_resolves():
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#:]+)(?:#[^)]*)?\)", doc.read_text()):
            assert (doc.parent / target).exists(), f"{doc.name}: broken link {target}"


def test_readme_tour_runs(tmp_path):
    blocks = fenced("python")  # the model tour, then the controller tour that uses its `robot`
    assert len(blocks) == 2
    res = subprocess.run([sys.executable, "-c", "\n".join(blocks)], capture_output=True, text=True, cwd=tmp_path,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "hybrid_run" / "metrics.json").is_file()
    assert (tmp_path / "hybrid_run" / "replay.html").stat().st_size > 500_000


def equation_index_names(text: str) -> list[str]:
    """The ``exo_pin.…`` names in docs/guide.md's "Where each equation lives" table."""
    section = text.split("## Where each equation lives", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"`(exo_pin(?:\.\w+)+)`", section)


def resolve_name(dotted: str):
    """The object a dotted name names: the longest importable module, then attributes."""
    import importlib

    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


def test_the_equation_index_names_what_exists():
    """Every function the guide's equation index points to exists, and every equation group the
    code cites is in it, so the index cannot go stale."""
    guide = (ROOT / "docs" / "guide.md").read_text()
    names = equation_index_names(guide)
    assert len(names) > 30
    for name in names:
        obj = resolve_name(name)
        assert callable(obj) or type(obj).__name__ == "module", name
    section = guide.split("## Where each equation lives", 1)[1].split("\n## ", 1)[0]
    for cited in ("(15)-(35)", "(36)", "(37)", "(38)", "(41)-(43)", "(44)", "(45)-(48)", "Tables 4-5", "Tables 6-7"):
        assert cited in section, cited


def test_the_index_check_fails_on_a_name_that_does_not_exist():
    import pytest

    fake = ("## Where each equation lives\n\n"
            "| eq (36) | M | `exo_pin.leg.dynamics.mass_matrix`, `exo_pin.leg.dynamics.no_such_thing` |\n")
    names = equation_index_names(fake)
    assert names == ["exo_pin.leg.dynamics.mass_matrix", "exo_pin.leg.dynamics.no_such_thing"]
    assert callable(resolve_name(names[0]))
    with pytest.raises(AttributeError):
        resolve_name(names[1])

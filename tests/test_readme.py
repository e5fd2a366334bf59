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

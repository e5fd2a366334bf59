"""The README's two commands and its tour stay true."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def fenced(lang: str = "") -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_ci_runs_the_readme_test_command():
    commands = [b.strip() for b in fenced() if "pytest" in b and "venv" in b]
    assert len(commands) == 1
    assert commands[0] in (ROOT / ".ci" / "run").read_text()


def test_readme_main_command_runs_the_demo():
    assert any("exo-pin demo" in b and "pip install ." in b for b in fenced())


def test_readme_tour_runs(tmp_path):
    blocks = fenced("python")  # the model tour, then the controller tour that uses its `robot`
    assert len(blocks) == 2
    res = subprocess.run([sys.executable, "-c", "\n".join(blocks)], capture_output=True, text=True, cwd=tmp_path,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "hybrid_run" / "metrics.json").is_file()
    assert (tmp_path / "hybrid_run" / "replay.html").stat().st_size > 500_000

"""Where a result came from (exo_pin.util.provenance): the package's version and git commit, and the machine."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import exo_pin
from exo_pin._version import __version__
from exo_pin.util.provenance import machine_info, package_provenance

ROOT = Path(exo_pin.__file__).resolve().parent.parent


def test_a_checkout_records_its_commit():
    p = package_provenance()
    assert set(p) == {"version", "commit"} and p["version"] == __version__
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        pytest.skip("not a git checkout")
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?", p["commit"]), p["commit"]
    assert p["commit"].removesuffix("+dirty") == head


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
@pytest.mark.parametrize("inside_a_repository", [False, True])
def test_an_installed_copy_records_no_commit(tmp_path, inside_a_repository):
    """A copy outside any checkout, or inside somebody else's repository (a venv in a project), has no commit of ours."""
    if inside_a_repository:
        subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    site = tmp_path / "site"
    (site / "exo_pin" / "util").mkdir(parents=True)
    for name in ("__init__.py", "util/__init__.py"):
        (site / "exo_pin" / name).write_text("")
    for name in ("util/provenance.py", "_version.py"):
        shutil.copy(ROOT / "exo_pin" / name, site / "exo_pin" / name)
    (site / "pyproject.toml").write_text("")  # even with a pyproject beside it
    code = "from exo_pin.util.provenance import package_provenance; print(package_provenance())"
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path, env=env)
    assert out.stdout.strip() == str({"version": __version__, "commit": None})


def test_machine_info_names_the_cpu_cores_and_library_versions():
    import onnxruntime
    import pinocchio
    import torch

    m = machine_info()
    assert set(m) == {"cpu", "cores", "torch_threads", "cuda", "python", "numpy", "pinocchio", "torch", "onnxruntime",
                      "numba"}
    assert m["cores"] == os.cpu_count() and m["torch_threads"] == torch.get_num_threads() >= 1
    assert m["numpy"] == np.__version__ and m["torch"] == torch.__version__ and m["pinocchio"] == pinocchio.__version__
    assert m["onnxruntime"] == onnxruntime.__version__ and m["python"] == ".".join(map(str, sys.version_info[:3]))
    assert isinstance(m["cpu"], str) and m["cpu"]
    assert (m["cuda"] is None) == (not torch.cuda.is_available())

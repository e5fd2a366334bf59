"""What `pip install .` (not editable) ships: every subpackage, the templates and the model."""

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parent.parent


def test_every_subpackage_is_listed_for_the_wheel():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "exo_pin").rglob("__init__.py")}
    assert found <= listed, f"missing from [tool.setuptools] packages: {sorted(found - listed)}"
    assert config["package-dir"]["exo_pin.urdf"] == "urdf"


def test_data_files_are_declared():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "coefficients/*.yaml" in config["exo_pin.urdf"] and "*.xacro" in config["exo_pin.urdf"]
    # Every shipped network and the gait tables (with their licence notice) match a declared pattern.
    for name in ("paper", "wide", "lagrangian", "paper-grid"):
        assert {p.name for p in (ROOT / "exo_pin" / "pretrained" / name).glob("*")} >= {"model.json", "model.safetensors"}
    files = [p for sub in ("pretrained", "data") for p in (ROOT / "exo_pin" / sub).rglob("*") if p.is_file()]
    assert any(p.name == "README.md" and "gait" in p.parts for p in files)
    for f in files:
        rel = f.relative_to(ROOT / "exo_pin")
        assert any(rel.match(pattern) for pattern in config["exo_pin"]), f"{rel} is not declared in package-data"


def test_the_benchmark_suites_import():
    """benchmarks/ stays out of the default run; it must still import against the current package."""
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-m", "pytest", "benchmarks", "--collect-only", "-q", "-p", "no:cacheprovider"],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-2000:]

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
    shipped = {p.name for p in (ROOT / "exo_pin" / "pretrained").glob("*")}
    if shipped:
        assert {"model.json", "model.safetensors"} <= shipped
        assert any(pattern.startswith("pretrained/") for pattern in config["exo_pin"])


def test_the_benchmark_suites_import():
    """benchmarks/ stays out of the default run; it must still import against the current package."""
    import subprocess
    import sys

    res = subprocess.run([sys.executable, "-m", "pytest", "benchmarks", "--collect-only", "-q", "-p", "no:cacheprovider"],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-2000:]

"""What `pip install .` (not editable) ships: every subpackage, the templates and the model."""

import tomllib
from pathlib import Path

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

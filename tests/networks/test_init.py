"""The networks package's face (exo_pin/networks/__init__.py): every name loads from its module on first
use, and nothing else is there."""

from __future__ import annotations

import subprocess
import sys

import pytest

import exo_pin.networks as networks


def test_every_name_is_its_modules_object():
    from exo_pin.networks import base, checkpoint, inspection, lagrangian, mlp, registry

    modules = {"base": base, "registry": registry, "mlp": mlp, "lagrangian": lagrangian, "checkpoint": checkpoint,
               "inspection": inspection}
    assert set(networks.__all__) == set(networks._NAMES)
    for name, module in networks._NAMES.items():
        assert getattr(networks, name) is getattr(modules[module], name), name
    assert set(networks.__all__) <= set(dir(networks))


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'exo_pin.networks' has no attribute 'Transformer'"):
        networks.Transformer  # noqa: B018
    assert not hasattr(networks, "train_lm")  # training lives in exo_pin.training


def test_importing_the_package_loads_none_of_its_modules():
    code = ("import sys, exo_pin.networks; mods = [m for m in sys.modules if m.startswith('exo_pin.networks.') "
            "or m == 'torch']; assert not mods, mods")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr

"""exo_pin.util.faces: every package face offers each of its names, loads nothing before one is used, and refuses
a name it does not have."""

import importlib
import subprocess
import sys

import pytest

FACES = ["exo_pin", "exo_pin.leg", "exo_pin.sim", "exo_pin.stability", "exo_pin.util", "exo_pin.stance"]


@pytest.mark.parametrize("face", FACES)
def test_every_name_of_a_face_is_the_defining_modules_own(face):
    pkg = importlib.import_module(face)
    for name in pkg.__all__:
        value = getattr(pkg, name)
        assert value is not None and name in dir(pkg)
        if name in pkg._NAMES:
            assert value is getattr(importlib.import_module(f"{face}.{pkg._NAMES[name]}"), name)
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        pkg.no_such_name  # noqa: B018


@pytest.mark.parametrize("face", FACES[1:])
def test_a_face_loads_no_module_before_a_name_is_used(face):
    code = f"import sys, {face}; print(' '.join(m for m in sys.modules if m.startswith('{face}.')))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert loaded in ([], [f"{face}.faces"])

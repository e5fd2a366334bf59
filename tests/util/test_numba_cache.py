"""Where numba caches the compiled kernels (exo_pin.util.numba_cache): $NUMBA_CACHE_DIR if set, else the
user's cache, else a private temporary folder; never beside the installed package."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exo_pin.util import numba_cache
from exo_pin.util.numba_cache import numba_cache_dir


def test_numba_caches_outside_the_package(tmp_path):
    """The compiled kernels are cached in the user's cache, never beside the installed package
    (leftover files there once shadowed a later editable install of the same environment)."""
    import exo_pin.networks.mlp_kernel

    package = Path(exo_pin.networks.mlp_kernel.__file__).parent
    before = set(package.rglob("*.nb[ic]"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | {"XDG_CACHE_HOME": str(tmp_path)}
    code = ("import numpy as np; from exo_pin.networks.mlp_kernel import FusedMLP; "
            "f = FusedMLP([np.ones((3, 2)), np.ones((1, 3))], [np.zeros(3), np.zeros(1)]); print(f(np.ones(2))[0])")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert float(out.stdout) == pytest.approx(3 * np.tanh(2.0))
    assert list((tmp_path / "exo_pin" / "numba").rglob("*.nbi")), "no numba cache in the user's cache directory"
    assert set(package.rglob("*.nb[ic]")) == before


def test_an_explicit_cache_dir_is_kept(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert numba_cache_dir() == tmp_path / "mine"
    assert os.environ["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")


@pytest.mark.skipif(sys.platform in ("win32", "darwin"), reason="the Linux user cache ($XDG_CACHE_HOME, ~/.cache)")
def test_the_user_cache_is_xdg_cache_home_or_dot_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert numba_cache._user_cache_base() == tmp_path
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert numba_cache._user_cache_base() == tmp_path / "home" / ".cache"


def test_a_private_folder_is_made_ours_and_a_blocked_one_refused(tmp_path):
    made = tmp_path / "a" / "b"
    assert numba_cache._private(made) and made.is_dir()
    assert made.stat().st_mode & 0o777 == 0o700
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert not numba_cache._private(blocker / "numba")


def test_an_unusable_user_cache_falls_back_to_a_private_temporary_folder(tmp_path):
    """XDG_CACHE_HOME is a file: the cache goes to a fresh 0700 folder under the temporary directory."""
    blocker = tmp_path / "cache"
    blocker.write_text("not a folder")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | {"XDG_CACHE_HOME": str(blocker),
                                                                              "TMPDIR": str(tmp_path)}
    code = ("import os; from exo_pin.util.numba_cache import numba_cache_dir; p = numba_cache_dir(); "
            "print(p, oct(p.stat().st_mode & 0o777), os.environ['NUMBA_CACHE_DIR'] == str(p))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout.split()
    path = Path(out[0])
    assert path.parent == tmp_path and path.name.startswith("exo_pin-numba-") and out[1:] == ["0o700", "True"]

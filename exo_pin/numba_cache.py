"""Where numba caches exo_pin's compiled kernels (ground floor: imports nothing from the package).

Every module that compiles with numba calls :func:`numba_cache_dir` before it imports numba, so
the kernels are cached in the user's cache directory and never inside the installed package.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

__all__ = ["numba_cache_dir"]


def _user_cache_base() -> Path | None:
    """The platform's per-user cache folder, or None where there is no home."""
    try:
        if sys.platform == "win32":
            return Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
        if sys.platform == "darwin":
            return Path.home() / "Library" / "Caches"
        return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    except (KeyError, RuntimeError, OSError):  # no home directory (a container with an arbitrary uid)
        return None


def _private(path: Path) -> bool:
    """``path`` exists or was made, is ours and writable (a shared /tmp name could be someone else's)."""
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
        st = path.stat()
        owner_ok = not hasattr(os, "getuid") or st.st_uid == os.getuid()
        return owner_ok and os.access(path, os.W_OK | os.X_OK)
    except OSError:
        return False


def numba_cache_dir() -> Path:
    """Where numba caches the compiled kernels: ``$NUMBA_CACHE_DIR`` if set, else the user's cache.

    ``exo_pin/numba`` in the platform's user cache (``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux,
    ``~/Library/Caches`` on macOS, ``%LOCALAPPDATA%`` on Windows); failing that, a private
    temporary folder of this process. Never the installed package: numba's default, a
    ``__pycache__`` beside this file, leaves files pip did not install, and a later
    ``pip install -e`` of the same environment then finds an ``exo_pin`` folder that shadows the
    editable package.

    Returns
    -------
    Path
        The folder, also set as ``$NUMBA_CACHE_DIR`` (and numba's configuration reloaded where
        numba was already imported).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    base = _user_cache_base()
    path = base / "exo_pin" / "numba" if base is not None else None
    if path is None or not _private(path):
        path = Path(tempfile.mkdtemp(prefix="exo_pin-numba-"))  # ours alone, 0700; not kept across runs
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    if "numba" in sys.modules:  # imported before us: make it read the variable again
        sys.modules["numba"].core.config.reload_config()
    return path

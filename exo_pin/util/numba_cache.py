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


def entry_point(dispatcher, *example, contiguous: tuple[int, ...] = ()):
    """``dispatcher``'s compiled code for the types of ``example``, callable without numba's dispatch.

    numba's dispatcher resolves the argument types on every call (about 0.15 us an array here),
    as long as a 7-joint control tick's arithmetic for a kernel of ten arguments. The entry point
    of one compiled signature skips that, and with it the type check: it refuses what it cannot
    unbox at all (not an array, float32: ``TypeError``), but reads an int64 array as float64 bits
    and an array of more dimensions past the record of the one it was compiled for, so a caller
    must pass the dtype and dimensions compiled (the controllers check them first,
    :func:`exo_pin.controllers.base.readable`). Arrays
    are compiled with layout ``A`` (any strides), so a strided view is read correctly, except those
    at the positions ``contiguous``: a kernel's own weights and scratch, which keep their C layout
    (a loop over them vectorises only where numba knows them contiguous; about 1.8x the time otherwise).

    Parameters
    ----------
    dispatcher : numba dispatcher
        An ``@njit`` function.
    *example
        Arguments of the types it will be called with (it is called once with them).
    contiguous : tuple of int, optional
        Positions of arrays that are always C-contiguous (the caller's own, never a user's).

    Returns
    -------
    callable
        The entry point, or ``dispatcher`` itself where this numba does not expose one.
    """
    from numba import typeof, types

    sig = tuple(t.copy(layout="A") if isinstance(t, types.Array) and i not in contiguous else t
                for i, t in enumerate(map(typeof, example)))
    try:
        dispatcher.compile(sig)
        return dispatcher.overloads[sig].entry_point
    except (AttributeError, KeyError, TypeError):  # another numba's internals: the dispatcher still works
        return dispatcher

"""The fused, allocation-free single-sample path of the control loop, compiled with numba.

One compiled call evaluates the whole network (scalers folded into the first and last layers,
as :class:`~exo_pin.network.FastMLP`) and, for the hybrid controller, the PD feedback too:
``tau = net([q_d, qd_d, qdd_d, height, mass]) + Kp (q_d - q) + Kv (qd_d - qd)``. A numpy
version costs one interpreter round trip per matrix product, bias and tanh (11 calls for the
paper's 4 layers, about 6 us); the fused kernel does the 973 multiply-adds in one call.
Compiled on first use and cached on disk (``cache=True``) in the user's cache directory
(:func:`numba_cache_dir`), never inside the installed package.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray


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


numba_cache_dir()  # before the kernels below are decorated
# numba is imported after its cache directory is set:
from numba import njit  # noqa: E402

__all__ = ["pack", "mlp_forward", "hybrid_tick", "FusedMLP", "numba_cache_dir"]


def pack(W: list[NDArray], b: list[NDArray]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Flatten layers into one float64 buffer (W1 row-major, b1, W2, b2, ...) and their shapes."""
    flat = np.concatenate([np.concatenate([w.ravel(), bb.ravel()]) for w, bb in zip(W, b)]).astype(np.float64)
    shapes = np.array([w.shape for w in W], dtype=np.int64)
    return flat, shapes


@njit(cache=True, nogil=True, fastmath=False)
def mlp_forward(flat, shapes, x, work, out):  # pragma: no cover - compiled
    """tanh hidden layers, linear last layer; ``work`` is (2, max width) scratch."""
    n_layers = shapes.shape[0]
    off = 0
    src = 0
    for layer in range(n_layers):
        n_out = shapes[layer, 0]
        n_in = shapes[layer, 1]
        bias = off + n_out * n_in
        last = layer == n_layers - 1
        for i in range(n_out):
            acc = flat[bias + i]
            row = off + i * n_in
            if layer == 0:
                for k in range(n_in):
                    acc += flat[row + k] * x[k]
            else:
                for k in range(n_in):
                    acc += flat[row + k] * work[src, k]
            if last:
                out[i] = acc
            else:
                work[1 - src, i] = np.tanh(acc)
        off = bias + n_out
        src = 1 - src
    return out


@njit(cache=True, nogil=True, fastmath=False)
def hybrid_tick(flat, shapes, offsets, q_d, qd_d, qdd_d, subject, q, v, kp, kv, x, work, ff, fb, tau):  # pragma: no cover
    """The hybrid controller's torque in one call: network feedforward + PD; fills x, ff, fb, tau.

    ``offsets`` are the first columns of the q, qd, qdd and subject blocks of the network's
    input row (:attr:`exo_pin.features.Layout.offsets`); this kernel does not know the layout.
    """
    n = q.shape[0]
    for j in range(n):
        x[offsets[0] + j] = q_d[j]
        x[offsets[1] + j] = qd_d[j]
        x[offsets[2] + j] = qdd_d[j]
    for j in range(subject.shape[0]):
        x[offsets[3] + j] = subject[j]
    mlp_forward(flat, shapes, x, work, ff)
    for j in range(n):
        fb[j] = kp[j] * (q_d[j] - q[j]) + kv[j] * (qd_d[j] - v[j])
        tau[j] = ff[j] + fb[j]
    return tau


class FusedMLP:
    """Single-sample inference through :func:`mlp_forward` (same numbers as the torch module to 1e-6).

    ``f(x)`` writes into and returns an internal buffer; ``f(x, out)`` writes into ``out``.
    """

    def __init__(self, W: list[NDArray], b: list[NDArray]) -> None:
        self.flat, self.shapes = pack(W, b)
        self.work = np.zeros((2, int(self.shapes[:, 0].max())))
        self.out = np.empty(int(self.shapes[-1, 0]))
        self.n_inputs = int(self.shapes[0, 1])

    def __call__(self, x: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        return mlp_forward(self.flat, self.shapes, x, self.work, self.out if out is None else out)

"""The tolerance audit (issue 33): with ``EXO_PIN_TOL_AUDIT=DIR`` set, every ``np.testing.assert_allclose``,
``np.allclose`` and module-level ``assert_close`` called from a test records, per call site, the largest
ratio of the difference it saw to the difference it allows; ``DIR/audit-WORKER.json`` holds them. A site
whose ratio is near 1 passes by luck of the CPU; one far below 1 has its margin. Off by default."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

_SITES: dict[str, float] = {}
_TESTS = str(Path(__file__).resolve().parent)


def _site() -> str | None:
    f = sys._getframe(2)
    while f is not None:
        name = f.f_code.co_filename
        if name.startswith(_TESTS) and not name.endswith("_tolerance_audit.py"):
            return f"{os.path.relpath(name, _TESTS)}:{f.f_lineno}"
        f = f.f_back
    return None


def _ratio(a, b, rtol: float, atol: float) -> float:
    try:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        a, b = np.broadcast_arrays(a, b)
    except (TypeError, ValueError):
        return float("nan")
    finite = np.isfinite(a) & np.isfinite(b)
    if not finite.any():
        return 0.0
    diff = np.abs(a - b)[finite]
    allow = atol + rtol * np.abs(b)[finite]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(allow > 0, diff / np.where(allow > 0, allow, 1.0), np.where(diff > 0, np.inf, 0.0))
    return float(r.max()) if r.size else 0.0


def _record(site: str | None, ratio: float, rtol: float, atol: float) -> None:
    if site is None:
        return
    key = f"{site} rtol={rtol:g} atol={atol:g}"
    if not ratio <= _SITES.get(key, -1.0):
        _SITES[key] = ratio


def install() -> None:
    real_allclose, real_assert = np.allclose, np.testing.assert_allclose

    def allclose(a, b, rtol=1e-05, atol=1e-08, equal_nan=False):
        _record(_site(), _ratio(a, b, rtol, atol), rtol, atol)
        return real_allclose(a, b, rtol=rtol, atol=atol, equal_nan=equal_nan)

    def assert_allclose(actual, desired, rtol=1e-07, atol=0, *args, **kw):
        _record(_site(), _ratio(actual, desired, rtol, atol), rtol, atol)
        return real_assert(actual, desired, rtol, atol, *args, **kw)

    np.allclose, np.testing.assert_allclose = allclose, assert_allclose


def wrap_module(mod) -> None:
    fn, tol = getattr(mod, "assert_close", None), getattr(mod, "TOL", None)
    if fn is None or tol is None or getattr(fn, "_audited", False):
        return

    def assert_close(*args, **kw):
        err = fn(*args, **kw)
        if isinstance(err, float):
            _record(_site(), err / tol, tol, 0.0)
        return err

    def failing(*args, **kw):
        try:
            return assert_close(*args, **kw)
        except AssertionError:
            _record(_site(), float("inf"), tol, 0.0)
            raise

    failing._audited = True
    mod.assert_close = failing


def dump(folder: str) -> None:
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    Path(folder).mkdir(parents=True, exist_ok=True)
    (Path(folder) / f"audit-{worker}-{os.getpid()}.json").write_text(json.dumps(_SITES, indent=1))

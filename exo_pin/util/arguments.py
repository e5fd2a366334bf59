"""Checks of the public entry points' arguments: a wrong one is an :class:`~exo_pin.errors.ExoPinError`
naming the parameter, never an ``AttributeError`` from deep inside, nor a string or a bool taken for a number."""

from __future__ import annotations

import math
import numbers
from typing import Any

from ..errors import ExoPinError
from .reading import shown

__all__ = ["real", "of_type", "is_whole"]


def real(name: str, value: Any, lo: float | None = None, lo_open: bool = False, hi: float | None = None) -> float:
    """``value`` as a finite float in [lo, hi] (above ``lo`` if ``lo_open``); strings and bools are refused.

    Parameters
    ----------
    name : str
        The parameter, for the message.
    value : Any
        What was passed.
    lo, hi : float, optional
        Bounds.
    lo_open : bool
        Refuse ``lo`` itself.

    Returns
    -------
    float

    Raises
    ------
    ExoPinError
        Not a real number (``"1.8"``, ``True``, None), not finite, or out of bounds.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ExoPinError(f"{name}: expected a number, got {type(value).__name__} {shown(value)}", option=name)
    x = float(value)
    if not math.isfinite(x):
        raise ExoPinError(f"{name}: must be finite, got {shown(value)}", option=name)
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise ExoPinError(f"{name}: must be {'>' if lo_open else '>='} {lo:g}, got {shown(value)}", option=name)
    if hi is not None and x > hi:
        raise ExoPinError(f"{name}: must be <= {hi:g}, got {shown(value)}", option=name)
    return x


def of_type(name: str, value: Any, cls: type | tuple[type, ...], what: str | None = None) -> Any:
    """``value`` if it is an instance of ``cls``, else bad input naming ``name``.

    Parameters
    ----------
    name : str
        The parameter.
    value : Any
        What was passed.
    cls : type or tuple of type
        What it must be.
    what : str, optional
        How the message words what was expected (default the class names).

    Returns
    -------
    Any
        ``value``.

    Raises
    ------
    ExoPinError
        ``value`` is of another type.
    """
    if not isinstance(value, cls):
        names = what or " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
        raise ExoPinError(f"{name}: expected {names}, got {type(value).__name__} {shown(value)}", option=name)
    return value


def is_whole(value: Any) -> bool:
    """Whether ``value`` is a whole number: a Python or numpy integer, not a bool (nor a float that happens to be whole).

    Parameters
    ----------
    value : Any
        What was passed.

    Returns
    -------
    bool
    """
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)

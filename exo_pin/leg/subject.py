"""A subject: height and body mass, in SI, checked against the formulas' validity.

The paper parametrises everything by height (inches) and weight (pounds), Table 2; inside
exo_pin a subject is SI. :meth:`Subject.from_imperial` converts with the exact definitions of
the inch (0.0254 m) and the avoirdupois pound (0.45359237 kg), the same products the xacro
template computes, so both routes give bit-identical models.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from ..errors import ExoPinError
from ..util.resources import leg_table

__all__ = ["Subject", "DEFAULT_SUBJECT", "DEFAULT_HEIGHT_IN", "DEFAULT_WEIGHT_LB", "HELD_OUT_SUBJECTS", "INCH", "POUND",
           "validity_range"]

DEFAULT_HEIGHT_IN = 70.0
"""The default subject's height (the conventions), inches."""
DEFAULT_WEIGHT_LB = 170.0
"""The default subject's weight, pounds."""
HELD_OUT_SUBJECTS = ((65.0, 195.0), (72.0, 155.0))
"""The held-out subjects, (height in, weight lb): off Table 2's grid (65 in is not a printed height;
195 and 155 lb are between its weights). The evaluation sets and the robustness study use them."""

INCH = 0.0254
"""Metres per inch (exact)."""
POUND = 0.45359237
"""Kilograms per avoirdupois pound (exact)."""


def validity_range() -> dict[str, tuple[float, float]]:
    """The height (m) and mass (kg) envelope of the anthropometric formulas (``leg.yaml``).

    Returns
    -------
    dict of str to (float, float)
        ``height_m`` and ``mass_kg``: (lowest, highest), m and kg.
    """
    v = leg_table()["validity"]
    return {"height_m": tuple(v["height_m"]), "mass_kg": tuple(v["mass_kg"])}


def _check(name: str, value: float, unit: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # "1.8" and True are not heights
        raise ExoPinError(f"{name}: expected a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ExoPinError(f"{name}: must be a positive finite number, got {value!r}")
    if not lo <= value <= hi:
        raise ExoPinError(
            f"{name}: {value:g} {unit} is outside the validity of the anthropometric formulas "
            f"({lo:g} to {hi:g} {unit})"
        )
    return value


@dataclass(frozen=True)
class Subject:
    """A person to fit the exoskeleton model to.

    Parameters
    ----------
    height_m : float
        Standing height, m (valid 1.0 to 2.3 m; Table 2 spans 1.27 to 1.91 m).
    mass_kg : float
        Body mass, kg (valid 25 to 250 kg; Table 2 spans 68 to 113 kg).

    Raises
    ------
    ExoPinError
        A value is not a positive finite number or lies outside the envelope over which the
        anthropometric regressions are physiological (:func:`validity_range`). The message
        names the parameter.

    Examples
    --------
    A subject in SI, or in the paper's inches and pounds:

    >>> from exo_pin.leg.subject import Subject
    >>> subject = Subject(height_m=1.78, mass_kg=77.0)
    >>> round(subject.height_in, 2), round(subject.weight_lb, 2)
    (70.08, 169.76)
    >>> print(Subject.from_imperial(70, 170))
    1.778 m / 77.11 kg (70 in / 170 lb)
    >>> Subject(height_m=3.0, mass_kg=77.0)
    Traceback (most recent call last):
    ...
    exo_pin.errors.ExoPinError: height_m: 3 m is outside the validity of the anthropometric formulas (1 to 2.3 m)
    """

    height_m: float
    mass_kg: float

    def __post_init__(self) -> None:
        v = validity_range()
        object.__setattr__(self, "height_m", _check("height_m", self.height_m, "m", *v["height_m"]))
        object.__setattr__(self, "mass_kg", _check("mass_kg", self.mass_kg, "kg", *v["mass_kg"]))

    @classmethod
    def from_imperial(cls, height_in: float, weight_lb: float) -> Subject:
        """A subject from the paper's units (Table 2): height in inches, weight in pounds.

        Parameters
        ----------
        height_in : float
            Standing height, in.
        weight_lb : float
            Body weight, lb.

        Returns
        -------
        Subject
            The subject in SI (exact inch and pound).

        Raises
        ------
        ExoPinError
            A value out of the envelope, named ``height_in`` or ``weight_lb``.
        """
        return cls.from_options(height_in=height_in, weight_lb=weight_lb)

    @classmethod
    def from_options(
        cls,
        height_in: float | None = None,
        weight_lb: float | None = None,
        height_m: float | None = None,
        mass_kg: float | None = None,
    ) -> Subject:
        """A subject from whichever units were given (SI wins); missing ones take the default.

        This is what the command line's ``--height-in/--height-m`` and ``--weight-lb/--mass-kg``
        map to; errors name the option's parameter.

        Parameters
        ----------
        height_in, weight_lb : float, optional
            Height, in, and weight, lb; used where the SI value is not given (default 70 in,
            170 lb: :data:`DEFAULT_HEIGHT_IN`, :data:`DEFAULT_WEIGHT_LB`).
        height_m, mass_kg : float, optional
            Height, m, and mass, kg; take precedence over the imperial values.

        Returns
        -------
        Subject
            The subject.

        Raises
        ------
        ExoPinError
            A value out of the envelope; the message names the parameter given.
        """
        v = validity_range()
        if height_m is None:
            lo, hi = (x / INCH for x in v["height_m"])
            height_m = _check("height_in", DEFAULT_HEIGHT_IN if height_in is None else height_in, "in", lo, hi) * INCH
        if mass_kg is None:
            lo, hi = (x / POUND for x in v["mass_kg"])
            mass_kg = _check("weight_lb", DEFAULT_WEIGHT_LB if weight_lb is None else weight_lb, "lb", lo, hi) * POUND
        return cls(height_m, mass_kg)

    @property
    def height_in(self) -> float:
        """Height in inches."""
        return self.height_m / INCH

    @property
    def weight_lb(self) -> float:
        """Weight in pounds."""
        return self.mass_kg / POUND

    def __str__(self) -> str:
        return f"{self.height_m:.4g} m / {self.mass_kg:.4g} kg ({self.height_in:.4g} in / {self.weight_lb:.4g} lb)"


DEFAULT_SUBJECT = Subject.from_options()
"""The conventions' default subject: 70 in, 170 lb."""

"""A subject: height and body mass, in SI, checked against the formulas' validity.

The paper parametrises everything by height (inches) and weight (pounds), Table 2; inside
exo_pin a subject is SI. :meth:`Subject.from_imperial` converts with the exact definitions of
the inch (0.0254 m) and the avoirdupois pound (0.45359237 kg), the same products the xacro
template computes, so both routes give bit-identical models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ExoPinError
from .resources import leg_table

__all__ = ["Subject", "DEFAULT_SUBJECT", "DEFAULT_HEIGHT_IN", "DEFAULT_WEIGHT_LB", "INCH", "POUND", "validity_range"]

DEFAULT_HEIGHT_IN = 70.0
"""The default subject's height (the conventions), inches."""
DEFAULT_WEIGHT_LB = 170.0
"""The default subject's weight, pounds."""

INCH = 0.0254
"""Metres per inch (exact)."""
POUND = 0.45359237
"""Kilograms per avoirdupois pound (exact)."""


def validity_range() -> dict[str, tuple[float, float]]:
    """The height (m) and mass (kg) envelope of the anthropometric formulas (``leg.yaml``)."""
    v = leg_table()["validity"]
    return {"height_m": tuple(v["height_m"]), "mass_kg": tuple(v["mass_kg"])}


def _check(name: str, value: float, unit: str, lo: float, hi: float) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ExoPinError(f"{name}: expected a number, got {value!r}") from None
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

    Attributes:
        height_m: standing height, m (valid 1.0 to 2.3 m; Table 2 spans 1.27 to 1.91 m).
        mass_kg: body mass, kg (valid 25 to 250 kg; Table 2 spans 68 to 113 kg).

    Raises:
        ValueError: a value is not a positive finite number or lies outside the envelope
            over which the anthropometric regressions are physiological. The message names
            the parameter.
    """

    height_m: float
    mass_kg: float

    def __post_init__(self) -> None:
        v = validity_range()
        object.__setattr__(self, "height_m", _check("height_m", self.height_m, "m", *v["height_m"]))
        object.__setattr__(self, "mass_kg", _check("mass_kg", self.mass_kg, "kg", *v["mass_kg"]))

    @classmethod
    def from_imperial(cls, height_in: float, weight_lb: float) -> Subject:
        """A subject from the paper's units (Table 2): height in inches, weight in pounds."""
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

"""Controllers behind one interface (:class:`Controller`), and a registry by name."""

from __future__ import annotations

from ..model import Robot
from .base import Controller, Reference
from .ctc import ComputedTorque

__all__ = ["Controller", "Reference", "ComputedTorque", "CONTROLLERS", "make_controller"]

CONTROLLERS: dict[str, type[Controller]] = {"ctc": ComputedTorque}
"""Controller classes by their command-line name."""


def make_controller(name: str, robot: Robot, **options) -> Controller:
    """A controller by name (``ctc``, ...) on the controller's model ``robot``."""
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller: unknown controller {name!r}; available: {', '.join(sorted(CONTROLLERS))}") from None
    return cls(robot, **options)

"""Where the shipped templates and tables live, and how to read them.

The xacro templates and YAML tables sit in the repository's top-level ``urdf/`` folder and are
installed as the data package ``exo_pin.urdf``, so both an installed and an editable checkout
find them through :mod:`importlib.resources`.
"""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from .reading import read_yaml, shown

__all__ = [
    "URDF_DIR",
    "TEMPLATE",
    "COEFFICIENT_SETS",
    "coefficient_file",
    "load_coefficients",
    "leg_table",
    "rom_limits",
    "JOINT_NAMES",
]

def _urdf_dir() -> Path:
    try:
        return Path(str(resources.files("exo_pin.urdf")))
    except ModuleNotFoundError:  # a source checkout on sys.path without an install
        return Path(__file__).resolve().parents[2] / "urdf"


URDF_DIR: Path = _urdf_dir()
"""Folder holding ``exo_leg.urdf.xacro``, ``anthropometry.xacro``, ``leg.yaml`` and ``coefficients/``."""

TEMPLATE: Path = URDF_DIR / "exo_leg.urdf.xacro"
"""The subject-parametric leg template."""

COEFFICIENT_SETS: tuple[str, ...] = tuple(sorted(p.stem for p in (URDF_DIR / "coefficients").glob("*.yaml")))
"""Names of the shipped anthropometric coefficient sets (``paper``, ``winter``, ``de_leva``)."""


def coefficient_file(coefficients: str | Path) -> Path:
    """Resolve a coefficient-set name or a YAML path to an absolute file path.

    Parameters
    ----------
    coefficients : str or Path
        A shipped set's name (:data:`COEFFICIENT_SETS`) or the path of a ``.yaml`` set.

    Returns
    -------
    Path

    Raises
    ------
    ExoPinError
        (a ``ValueError``) ``coefficients`` is neither a shipped set nor an existing ``.yaml`` file.
    """
    text = str(coefficients)
    if text in COEFFICIENT_SETS:
        return URDF_DIR / "coefficients" / f"{text}.yaml"
    path = Path(text).expanduser()
    if path.suffix == ".yaml" and path.is_file():
        return path.resolve()
    raise ExoPinError(
        f"coefficients: unknown coefficient set {repr(text) if len(text) <= 300 else shown(text)}; choose one of "
        f"{', '.join(COEFFICIENT_SETS)} or give the path of a .yaml set"
    )


@functools.lru_cache(maxsize=64)
def _load_yaml_cached(path: Path, _mtime_ns: int, _size: int) -> Any:
    return read_yaml(path, "coefficients")  # a regular file, bounded, no expanding aliases; errors by line and column


def _load_yaml(path: Path) -> Any:
    try:
        st = path.stat()  # the key includes the file's state, so an edited file is read again
    except OSError as exc:
        raise ExoPinError(f"coefficients: cannot read {path}: {exc.strerror or exc}", option="coefficients",
                          file=path) from None
    return _load_yaml_cached(path, st.st_mtime_ns, st.st_size)


def leg_table() -> dict[str, Any]:
    """The parsed ``leg.yaml``: validity envelope, joints (limits, actuators, friction scale).

    Returns
    -------
    dict
        As PyYAML reads it; cached, so not to be modified.
    """
    return _load_yaml(URDF_DIR / "leg.yaml")


def rom_limits() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower and upper range of motion per joint, rad, in Table 1's order (``leg.yaml``; AAOS 1965).

    These are also the leg URDF's joint limits, and the waypoints of Fig 10's range-of-motion
    movements (:func:`exo_pin.motion.movements.paper_motion`).

    Returns
    -------
    lower, upper : ndarray, shape (7,)
        rad.
    """
    joints = leg_table()["joints"]
    return (np.radians([j["lower_deg"] for j in joints]), np.radians([j["upper_deg"] for j in joints]))


def load_coefficients(coefficients: str | Path) -> dict[str, Any]:
    """The parsed YAML of a coefficient set (see :func:`coefficient_file`).

    Parameters
    ----------
    coefficients : str or Path
        A shipped set's name or the path of a ``.yaml`` set.

    Returns
    -------
    dict
        As PyYAML reads it, unvalidated (:meth:`~exo_pin.leg.anthropometry.CoefficientSet.load` validates).

    Raises
    ------
    ExoPinError
        (a ``ValueError``) Neither a shipped set nor an existing ``.yaml`` file.
    """
    return _load_yaml(coefficient_file(coefficients))


JOINT_NAMES: tuple[str, ...] = tuple(j["name"] for j in leg_table()["joints"])
"""The seven joint names, in Table 1's order (``hip_adduction`` ... ``ankle_inversion``)."""

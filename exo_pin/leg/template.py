"""Rendering the xacro templates in ``urdf/`` with the ``xacro`` package (no ROS needed).

``render_urdf`` produces exactly what a ROS user gets from
``xacro urdf/exo_leg.urdf.xacro height_m:=... mass_kg:=...``: the same template, the same
engine. Only the banner comment naming the input file differs when the paths differ.
"""

from __future__ import annotations

import math
import re
import threading
import xml.dom.minidom
from collections.abc import Mapping, Sequence
from pathlib import Path

import xacro

from ..errors import ExoPinError
from ..util.resources import JOINT_NAMES, TEMPLATE, URDF_DIR, coefficient_file
from .subject import DEFAULT_SUBJECT, Subject

__all__ = ["render_urdf", "run_xacro", "subject_mappings", "armature_argument"]

_LOCK = threading.Lock()  # xacro keeps its file stack and symbol tables in module globals


def armature_argument(armature: float | Sequence[float] | None) -> str:
    """Format an armature override for the template's ``armature`` argument.

    Parameters
    ----------
    armature : float, sequence of float or None
        ``None`` (the defaults of ``leg.yaml``), one value in kg m^2 for every joint, or seven
        values in joint order.

    Returns
    -------
    str
        Space-separated values; empty for ``None``.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) Wrong count, or a negative or non-finite value.
    """
    if armature is None:
        return ""
    values = [armature] if isinstance(armature, (int, float)) else list(armature)
    if len(values) not in (1, len(JOINT_NAMES)):
        raise ExoPinError(f"armature: takes one value or {len(JOINT_NAMES)}, got {len(values)}")
    out = []
    for v in values:
        v = float(v)
        if not math.isfinite(v) or v < 0.0:
            raise ExoPinError(f"armature: values must be finite and >= 0 kg m^2, got {v!r}")
        out.append(repr(v))
    return " ".join(out)


def subject_mappings(
    subject: Subject = DEFAULT_SUBJECT,
    coefficients: str | Path = "paper",
    armature: float | Sequence[float] | None = None,
    actuators=None,
) -> dict[str, str]:
    """The xacro arguments (``name:=value``) that select one subject model.

    Parameters
    ----------
    subject : Subject, optional
        Height and mass (SI).
    coefficients : str or Path, optional
        ``"paper"`` (default), ``"winter"``, ``"de_leva"`` or a YAML path.
    armature : float, sequence of float or None, optional
        Reflected rotor inertia override, kg m^2 (see :func:`armature_argument`).
    actuators : ActuatorSet, optional
        The joints' drive trains (:mod:`exo_pin.leg.actuators`); None for the paper's leg.

    Returns
    -------
    dict of str to str
        ``height_m``, ``mass_kg``, ``coefficients``, ``armature`` and ``actuators``.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) An unknown coefficient set or a malformed armature.
    """
    path = coefficient_file(coefficients)
    name = path.stem if path.parent == URDF_DIR / "coefficients" else str(path)
    return {
        "height_m": repr(float(subject.height_m)),
        "mass_kg": repr(float(subject.mass_kg)),
        "coefficients": name,
        "armature": armature_argument(armature),
        "actuators": "" if actuators is None else str(actuators.path),
    }


def run_xacro(template: str | Path, mappings: Mapping[str, str]) -> xml.dom.minidom.Document:
    """Process one xacro file with the given arguments and return the DOM.

    Parameters
    ----------
    template : str or Path
        The xacro file.
    mappings : mapping of str to str
        Its arguments (``name:=value``).

    Returns
    -------
    xml.dom.minidom.Document

    Raises
    ------
    ExoPinError
        (a ``ValueError``) The template refused the arguments; the message is xacro's, cleaned.
    """
    with _LOCK:
        try:
            return xacro.process_file(str(template), mappings=dict(mappings), verbosity=0)
        except xacro.XacroException as exc:
            raise ExoPinError(_clean_xacro_message(str(exc))) from None
        finally:
            xacro.all_includes.clear()


def _clean_xacro_message(message: str) -> str:
    # The templates abort with float('<message>'), which Python reports as
    # "could not convert string to float: '<message>'": keep the message only.
    match = re.search(r"could not convert string to float: '([^']+)'", message)
    return match.group(1) if match else message.splitlines()[0]


def render_urdf(
    subject: Subject = DEFAULT_SUBJECT,
    coefficients: str | Path = "paper",
    armature: float | Sequence[float] | None = None,
    actuators=None,
) -> str:
    """The URDF text of one subject's leg, from ``urdf/exo_leg.urdf.xacro``.

    Parameters
    ----------
    subject : Subject, optional
        Height and mass (SI).
    coefficients : str or Path, optional
        ``"paper"`` (default), ``"winter"``, ``"de_leva"`` or a YAML path.
    armature : float, sequence of float or None, optional
        Reflected rotor inertia override, kg m^2 (see :func:`armature_argument`).
    actuators : ActuatorSet, optional
        The joints' drive trains (:mod:`exo_pin.leg.actuators`); None for the paper's leg.

    Returns
    -------
    str

    Raises
    ------
    ExoPinError
        (a ``ValueError``) An unknown coefficient set, a malformed armature, or a subject the
        template refuses.

    Examples
    --------
    >>> from exo_pin.leg.subject import Subject
    >>> from exo_pin.leg.template import render_urdf
    >>> urdf = render_urdf(Subject.from_imperial(70, 170))
    >>> urdf.splitlines()[0]
    '<?xml version="1.0" ?>'
    >>> urdf.count("<link "), urdf.count('type="revolute"')
    (10, 7)
    >>> from exo_pin.leg.model import load_urdf
    >>> armature = load_urdf(render_urdf(armature=0.05), geometry=False).armature  # written as transmissions
    >>> armature.round(4).tolist()
    [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
    """
    doc = run_xacro(TEMPLATE, subject_mappings(subject, coefficients, armature, actuators))
    return doc.toprettyxml(indent="  ")

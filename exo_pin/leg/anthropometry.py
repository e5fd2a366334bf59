"""Segment parameters of the leg from height and weight: the paper's eqs (15)-(35).

The formulas live once, in ``urdf/anthropometry.xacro``; this module evaluates that file with
the xacro engine (through ``urdf/anthropometry_report.xacro``) and returns frozen dataclasses
in SI. The URDF template includes the same file, so the Python numbers and the URDF's
inertials cannot drift apart.

Readings of the paper (see docs/paper-notes.md):

* eq (15)'s B_d is Contini's body density as a specific gravity (g/cm^3), not lb/ft^3;
* eqs (16)-(18) are offsets from body density, rho = base + slope (B_d - 1): read literally
  the thigh would be denser than bone and weigh 17 % of the body;
* eq (19) is evaluated in consistent units (kg over kg/m^3);
* in eqs (33)-(35) the smallest radius of gyration belongs to the segment's long axis.

Coefficient sets are data (``urdf/coefficients/*.yaml``): ``paper`` (default), ``winter``
(Winter 2009, Table 4.1) and ``de_leva`` (de Leva 1996, male), each value with its source.
"""

from __future__ import annotations

import functools
import math
import tempfile
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ..errors import ExoPinError
from ..util.resources import URDF_DIR, coefficient_file, load_coefficients
from ..util.writing import write_text
from .subject import DEFAULT_SUBJECT, Subject
from .template import run_xacro, subject_mappings

__all__ = [
    "Coefficient",
    "SegmentCoefficients",
    "CoefficientSet",
    "Segment",
    "Anthropometry",
    "compute_anthropometry",
    "SEGMENT_NAMES",
    "with_lengths",
]

SEGMENT_NAMES: tuple[str, ...] = ("thigh", "shank", "foot")


@dataclass(frozen=True)
class Coefficient:
    """One coefficient and where it comes from.

    Parameters
    ----------
    value : float
        The number; dimensionless unless its key says otherwise (eq 15's regression takes in and lb).
    source : str
        Where it comes from (paper equation, table or reference).
    """

    value: float
    source: str


@dataclass(frozen=True)
class SegmentCoefficients:
    """Coefficients of one segment (eqs 16-18, 20-22, 26-28, 30-35).

    Parameters
    ----------
    density_base, density_slope : Coefficient
        Segment density as a specific gravity, ``base + slope (B_d - 1)`` (eqs 16-18, offset reading).
    volume_fraction : Coefficient
        Segment volume over body volume (eqs 20-22).
    length_fraction : Coefficient
        Segment length over height (eqs 26-28).
    com_fraction : Coefficient
        COM distance from the proximal joint over segment length (eqs 30-32).
    gyration_long, gyration_x, gyration_y : Coefficient
        Radii of gyration over segment length: the long axis (the smallest) and the two
        transverse axes (eqs 33-35).
    """

    density_base: Coefficient
    density_slope: Coefficient
    volume_fraction: Coefficient
    length_fraction: Coefficient
    com_fraction: Coefficient
    gyration_long: Coefficient
    gyration_x: Coefficient
    gyration_y: Coefficient


# The range each kind of coefficient must lie in (by the key's last part), as (lo, hi, lo_open, hi_open).
_RANGES = {
    "com_fraction": (0.0, 1.0, True, True),        # the COM lies between the segment's joints
    "subtalar_fraction": (0.0, 1.0, False, False),  # joint 7 between the ankle axis and the sole
    "density_base": (0.0, math.inf, True, True),    # a specific gravity
}
_FRACTION = (0.0, 1.0, True, False)  # any other *_fraction and every radius of gyration: (0, 1]


def _coefficient(raw: Any, where: str) -> Coefficient:
    """One coefficient: a finite number (YAML's ``1.0e300``, which PyYAML reads as a string, too)
    within the range its kind allows; the message names the key."""
    if not isinstance(raw, dict) or "value" not in raw or "source" not in raw:
        raise ExoPinError(f"coefficients: {where} must be a mapping with 'value' and 'source'")
    value = raw["value"]
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ExoPinError(f"coefficients: {where}.value must be a finite number, got {raw['value']!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ExoPinError(f"coefficients: {where}.value must be a finite number, got {value!r}")
    key = where.rsplit(".", 1)[-1]
    rng = _RANGES.get(key) or (_FRACTION if key.endswith("_fraction") or key.startswith("gyration") else None)
    if rng is not None:
        lo, hi, lo_open, hi_open = rng
        if value < lo or value > hi or (lo_open and value == lo) or (hi_open and value == hi):
            interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
            raise ExoPinError(f"coefficients: {where}.value must lie in {interval}, got {value!r}")
    return Coefficient(float(value), str(raw["source"]))


def check_segment(seg: Segment, where: str = "") -> None:
    """A physical segment: positive finite mass, length and principal inertias, the COM between
    its ends, and inertias that satisfy the triangle inequality (as a real body's must)."""
    name = where or seg.name
    for label, v in (("mass", seg.mass), ("length", seg.length), ("density", seg.density), ("volume", seg.volume)):
        if not (math.isfinite(v) and v > 0):
            raise ExoPinError(f"coefficients: segment {name}: {label} {v!r} is not a positive finite number")
    if not 0 < seg.com < seg.length:
        raise ExoPinError(f"coefficients: segment {name}: COM {seg.com:.4g} m is not between its joints "
                          f"(length {seg.length:.4g} m)")
    a, b, c = seg.inertia
    if not all(math.isfinite(x) and x > 0 for x in (a, b, c)):
        raise ExoPinError(f"coefficients: segment {name}: principal inertias {seg.inertia} must be positive")
    tol = 1e-12 * (a + b + c)
    if a + b < c - tol or b + c < a - tol or a + c < b - tol:
        raise ExoPinError(f"coefficients: segment {name}: principal inertias {seg.inertia} violate the triangle "
                          "inequality (no rigid body has them)")


@dataclass(frozen=True)
class CoefficientSet:
    """A complete anthropometric coefficient set, as read from its YAML file.

    Parameters
    ----------
    name, description : str
        The set's name (``paper``, ``winter``, ``de_leva`` or the file's) and what it is.
    path : Path
        The YAML file it was read from.
    body_density_a, body_density_b : Coefficient
        Eq (15)'s regression, ``B_d = a + b H_in W_lb^(-1/3)``, a specific gravity.
    segments : dict of str to SegmentCoefficients
        ``thigh``, ``shank`` and ``foot``.
    ankle_height_fraction : Coefficient
        Ankle axis to sole over height (eq 29).
    subtalar_fraction : Coefficient
        Table 1's a1 (joint 7's axis below the ankle axis) over the ankle height.
    foot_breadth_fraction : Coefficient
        Foot breadth over height (visual geometry only).
    """

    name: str
    description: str
    path: Path
    body_density_a: Coefficient
    body_density_b: Coefficient
    segments: dict[str, SegmentCoefficients]
    ankle_height_fraction: Coefficient
    subtalar_fraction: Coefficient
    foot_breadth_fraction: Coefficient

    @classmethod
    def load(cls, coefficients: str | Path = "paper") -> CoefficientSet:
        """Read and validate a set by name (``paper``, ``winter``, ``de_leva``) or YAML path.

        Parameters
        ----------
        coefficients : str or Path, optional
            A shipped set's name, or the path of a YAML set.

        Returns
        -------
        CoefficientSet

        Raises
        ------
        ExoPinError
            (a ``ValueError``) Unknown name, or a file that lacks a coefficient or holds a
            non-numeric or out-of-range one; the message says which.
        """
        path = coefficient_file(coefficients)
        raw = load_coefficients(path)
        if not isinstance(raw, dict):
            raise ExoPinError(f"coefficients: {path} does not hold a mapping")
        try:
            bd = raw["body_density"]
            segments = {}
            for seg in SEGMENT_NAMES:
                s = raw["segments"][seg]
                segments[seg] = SegmentCoefficients(
                    **{f.name: _coefficient(s.get(f.name), f"segments.{seg}.{f.name}") for f in fields(SegmentCoefficients)}
                )
            return cls(
                name=str(raw.get("name", path.stem)),
                description=str(raw.get("description", "")),
                path=path,
                body_density_a=_coefficient(bd.get("a"), "body_density.a"),
                body_density_b=_coefficient(bd.get("b"), "body_density.b"),
                segments=segments,
                ankle_height_fraction=_coefficient(raw.get("ankle_height_fraction"), "ankle_height_fraction"),
                subtalar_fraction=_coefficient(raw.get("subtalar_fraction"), "subtalar_fraction"),
                foot_breadth_fraction=_coefficient(raw.get("foot_breadth_fraction"), "foot_breadth_fraction"),
            )
        except (KeyError, TypeError, AttributeError) as exc:
            raise ExoPinError(f"coefficients: {path} lacks {exc}") from None


@dataclass(frozen=True)
class Segment:
    """Mass properties of one segment, SI, in its URDF link frame.

    Parameters
    ----------
    name : str
        ``thigh``, ``shank`` or ``foot``.
    mass : float
        kg (eqs 23-25).
    length : float
        m (eqs 26-28; the foot's is heel to toe).
    com : float
        Distance of the centre of mass from the proximal joint, m (eqs 30-32): down the
        long axis for thigh and shank, forward for the foot.
    inertia : tuple of 3 floats
        Principal moments about the COM, (ixx, iyy, izz) in link axes, kg m^2 (eqs 33-35).
    density : float
        g/cm^3 (eqs 16-18, offset reading).
    volume : float
        m^3 (eqs 20-22).
    """

    name: str
    mass: float
    length: float
    com: float
    inertia: tuple[float, float, float]
    density: float
    volume: float


@dataclass(frozen=True)
class Anthropometry:
    """The subject's leg: body density and volume, three segments and the foot's heights.

    Parameters
    ----------
    subject : Subject
        The subject these were computed for.
    coefficients : str
        Name of the coefficient set.
    body_density : float
        Specific gravity, g/cm^3 (eq 15).
    body_volume : float
        m^3 (eq 19).
    thigh, shank, foot : Segment
        Segment parameters.
    ankle_height : float
        Ankle axis to sole, m (eq 29).
    subtalar_drop : float
        Table 1's a1, joint 7's axis below the ankle axis, m.
    foot_breadth : float
        m (visual geometry only).
    """

    subject: Subject
    coefficients: str
    body_density: float
    body_volume: float
    thigh: Segment
    shank: Segment
    foot: Segment
    ankle_height: float
    subtalar_drop: float
    foot_breadth: float

    @property
    def segments(self) -> tuple[Segment, Segment, Segment]:
        """Thigh, shank, foot."""
        return (self.thigh, self.shank, self.foot)

    def mass_fractions(self) -> dict[str, float]:
        """Segment mass over body mass."""
        return {s.name: s.mass / self.subject.mass_kg for s in self.segments}

    def table(self) -> str:
        """A plain-text table of the segment parameters."""
        lines = [
            f"subject {self.subject}, coefficients {self.coefficients}: "
            f"body density {self.body_density:.4f} g/cm^3, body volume {self.body_volume * 1e3:.2f} L",
            f"{'segment':8s} {'mass kg':>8s} {'% body':>7s} {'length m':>9s} {'COM m':>7s} "
            f"{'Ixx kg m2':>10s} {'Iyy kg m2':>10s} {'Izz kg m2':>10s}",
        ]
        for s in self.segments:
            lines.append(
                f"{s.name:8s} {s.mass:8.3f} {100 * s.mass / self.subject.mass_kg:7.2f} {s.length:9.4f} "
                f"{s.com:7.4f} {s.inertia[0]:10.3e} {s.inertia[1]:10.3e} {s.inertia[2]:10.3e}"
            )
        lines.append(f"ankle height {self.ankle_height:.4f} m, joint 7 axis {self.subtalar_drop:.4f} m below the ankle")
        return "\n".join(lines)


def resolve_coefficients(coefficients: str | Path) -> str | Path:
    """A coefficient set ready for xacro, validated (:meth:`CoefficientSet.load`): a shipped set's
    name as it is; a user's YAML as its path or, where PyYAML read a number as a string
    (``1.0e300``), a copy with numbers, so that xacro computes with what was checked."""
    return _for_xacro(CoefficientSet.load(coefficients), coefficients)


def _for_xacro(cset: CoefficientSet, given: str | Path) -> str | Path:
    if cset.path.parent == URDF_DIR / "coefficients":
        return given
    raw = load_coefficients(cset.path)
    clean = _numbers(raw)
    if clean == raw:
        return cset.path
    import hashlib

    import yaml

    text = yaml.safe_dump(clean, sort_keys=False)
    out = _private_dir() / f"{cset.path.stem}-{hashlib.sha256(text.encode()).hexdigest()[:16]}.yaml"
    if not out.is_file():
        write_text(out, text)
    return out


def _numbers(node: Any) -> Any:
    """``node`` with every string ``value`` as a float (already validated by :func:`_coefficient`)."""
    if isinstance(node, dict):
        return {k: float(v) if k == "value" and isinstance(v, str) else _numbers(v) for k, v in node.items()}
    return node


@functools.lru_cache(maxsize=1)
def _private_dir() -> Path:
    """A folder of this process alone (``mkdtemp``, mode 0700): nobody else can plant a file there."""
    return Path(tempfile.mkdtemp(prefix="exo_pin-coefficients-"))


def compute_anthropometry(subject: Subject = DEFAULT_SUBJECT, coefficients: str | Path = "paper") -> Anthropometry:
    """Evaluate eqs (15)-(35) for a subject with a coefficient set.

    Parameters
    ----------
    subject : Subject, optional
        Height and mass (SI); default :data:`~exo_pin.leg.subject.DEFAULT_SUBJECT`.
    coefficients : str or Path, optional
        ``"paper"`` (default), ``"winter"``, ``"de_leva"`` or the path of a YAML set.

    Returns
    -------
    Anthropometry

    Raises
    ------
    ExoPinError
        (a ``ValueError``) Unknown or malformed coefficient set, or one that gives a
        non-physical segment.

    Examples
    --------
    >>> from exo_pin.leg.anthropometry import compute_anthropometry
    >>> from exo_pin.leg.subject import Subject
    >>> anthropometry = compute_anthropometry(Subject.from_imperial(70, 170))
    >>> [segment.name for segment in anthropometry.segments]
    ['thigh', 'shank', 'foot']
    >>> round(anthropometry.thigh.mass, 2), round(anthropometry.thigh.length, 3)  # kg, m
    (7.26, 0.436)
    >>> {name: round(fraction, 3) for name, fraction in anthropometry.mass_fractions().items()}
    {'thigh': 0.094, 'shank': 0.049, 'foot': 0.013}
    >>> compute_anthropometry(coefficients="winter").coefficients
    'winter'
    """
    cset = CoefficientSet.load(coefficients)  # validates before xacro sees it
    doc = run_xacro(URDF_DIR / "anthropometry_report.xacro", subject_mappings(subject, _for_xacro(cset, coefficients)))
    root = doc.documentElement
    top = {q.getAttribute("name"): float(q.getAttribute("value")) for q in root.childNodes
           if getattr(q, "tagName", None) == "quantity"}
    segments = {}
    for seg in root.getElementsByTagName("segment"):
        values = {q.getAttribute("name"): float(q.getAttribute("value")) for q in seg.getElementsByTagName("quantity")}
        name = seg.getAttribute("name")
        segments[name] = Segment(
            name=name,
            mass=values["mass"],
            length=values["length"],
            com=values["com"],
            inertia=(values["ixx"], values["iyy"], values["izz"]),
            density=values["density"],
            volume=values["volume"],
        )
        check_segment(segments[name])
    return Anthropometry(
        subject=subject,
        coefficients=cset.name,
        body_density=top["body_density"],
        body_volume=top["body_volume"],
        ankle_height=top["ankle_height"],
        subtalar_drop=top["subtalar_drop"],
        foot_breadth=top["foot_breadth"],
        **segments,
    )


def with_lengths(coefficients: str | Path, height_m: float, path: str | Path, lengths: dict[str, float],
                 source: str) -> Path:
    """A coefficient set with some of its lengths measured (a lab's scaled model's), written to ``path`` as YAML.

    Each measured length replaces its fraction of height (``thigh``, ``shank``: ``length_fraction``;
    ``ankle_height``: ``ankle_height_fraction``) by ``length / height_m``, its source saying where it came from;
    masses, centres of mass (as fractions of the segment's length) and radii of gyration stay the set's.

    Parameters
    ----------
    coefficients : str or Path
        The set to start from (a shipped name or a YAML path).
    height_m : float
        The subject's height, m.
    path : str or Path
        The YAML to write.
    lengths : dict of str to float
        Metres, by ``thigh``, ``shank``, ``ankle_height``.
    source : str
        Where the lengths come from (``subject01.osim``), for each replaced coefficient's ``source``.

    Returns
    -------
    Path
        ``path``, validated as a set (:meth:`CoefficientSet.load`).

    Raises
    ------
    ExoPinError
        An unknown length, or a set the new lengths make unphysical.
    """
    import copy

    import yaml

    raw = copy.deepcopy(load_coefficients(coefficient_file(coefficients)))
    for key, metres in lengths.items():
        if key not in ("thigh", "shank", "ankle_height"):
            raise ExoPinError(f"coefficients: no length {key!r} to replace (thigh, shank, ankle_height)")
        entry = {"value": float(metres) / height_m, "source": f"{source}: {metres:.5f} m over {height_m:g} m"}
        if key == "ankle_height":
            raw["ankle_height_fraction"] = entry
        else:
            raw["segments"][key]["length_fraction"] = entry
    raw["name"] = f"{raw.get('name', Path(str(coefficients)).stem)} with {source}'s lengths"
    write_text(path, yaml.safe_dump(raw, sort_keys=False))
    CoefficientSet.load(path)
    return Path(path)

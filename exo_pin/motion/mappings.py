"""Which gait-lab column is which of the leg's joints: the models' tables, user mappings, the model rule.

A mapping gives, per file column, the exo joint (:data:`exo_pin.util.resources.JOINT_NAMES`), a sign and
an offset: ``q = sign * value + offset`` (radians, after the file's units are converted). The tables:

* :data:`MODELS` — OpenSim's models, each column a coordinate of the model's IK output (sources in
  the comments: the models' own ``.osim`` files and the inverse-kinematics results shipped with them);
* :data:`PLUG_IN_GAIT` — the angle points Plug-in Gait and the Conventional Gait Model write into a
  C3D file (Vicon, "Lower body angles as output from Plug-in Gait": the point's X, Y, Z are flexion,
  adduction, internal rotation at the hip; flexion, varus, internal rotation at the knee;
  dorsiflexion, inversion, internal rotation at the ankle, positive the same way on both sides).
  The ankle's inversion of Plug-in Gait's two-marker foot is not a measured subtalar angle, so
  ``ankle_inversion`` is held at zero (a user mapping can take it).

**The model rule** (:func:`detect_model`), the first that applies to a Storage file's columns:

1. a column named after one of the exo's joints (``hip_adduction`` ..., what
   :func:`exo_pin.motion.labfiles.write_mot` writes): ``exo_pin``, the identity;
2. ``knee_angle_r_beta`` or ``knee_angle_l_beta`` (Rajagopal's patellar coupler coordinate):
   ``rajagopal2015`` (Rajagopal et al. 2016 and the models built on it), knee positive in flexion;
3. ``hip_flexion_r`` or ``_l`` without a ``hip_adduction_`` column: the planar ``gait10dof18musc``;
4. ``hip_flexion_r`` or ``_l`` with ``hip_adduction_``: the ``gait2392`` family (gait2392, gait2354
   and the models that kept Delp's 1990 leg, Hamner 2010's full body among them: its arms do not
   make it Rajagopal's), knee negative in flexion.

**The left leg.** The ``_l`` columns (C3D: the ``L`` points) map with the right ones' signs:
OpenSim's models mirror the left leg's joint axes (gait2392's ``hip_adduction_l`` turns about -x
where ``hip_adduction_r`` turns about +x, ``hip_rotation_l`` about -y; the flexion axes are the
same), so each left coordinate has the right one's anatomical sense, and Plug-in Gait's angles are
positive the same way on both sides. A left leg is thus read as its mirror image on the right leg.

**What a name-to-name mapping does not do.** It maps joint angle to joint angle, as the normative
walking data's (:mod:`exo_pin.motion.walking`). Where the file's Euler order differs from the leg's
(OpenSim's and Plug-in Gait's hip: flexion, adduction, rotation; the exo's: adduction, flexion,
rotation), the thigh's orientation is reproduced exactly only in single-plane motion: up to 2-4 deg
apart at the peaks of ordinary walking, about 7 deg at 40 deg of flexion with 10 deg of adduction and 10 deg of
internal rotation. OpenSim's subtalar axis is oblique, the exo's inversion axis is the foot's x.

**A user mapping** (:func:`load_mapping`: a YAML file, or the same as a dict) names the file's
columns itself, C3D points as ``LABEL.X``, ``LABEL.Y``, ``LABEL.Z`` (the label without a subject
prefix)::

    knee_angle_r: {joint: knee_flexion, sign: -1}
    hip_flexion_r: {joint: hip_flexion, sign: 1, offset_deg: 0}
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ExoPinError
from ..util.reading import shown
from ..util.resources import JOINT_NAMES

__all__ = ["Channel", "MODELS", "PLUG_IN_GAIT", "load_mapping", "detect_model", "model_channels", "MAX_OFFSET_DEG",
           "angle_points", "plug_in_gait_channels", "knee_sign"]

MAX_OFFSET_DEG = 180.0
"""The largest offset a mapping may add, deg: any angle is within half a turn of any other."""


@dataclass(frozen=True)
class Channel:
    """One file column feeding one of the exo's joints: ``q = sign * value + offset`` (radians).

    Parameters
    ----------
    column : str
        The file's column (a C3D point as ``LABEL.X``, ``.Y``, ``.Z``).
    joint : str
        The exo's joint (one of :data:`exo_pin.util.resources.JOINT_NAMES`).
    sign : int
        +1 or -1.
    offset_deg : float, optional
        Added after the sign, degrees.
    """

    column: str
    joint: str
    sign: int
    offset_deg: float = 0.0

    def describe(self) -> str:
        """``column -> joint``, with the sign and offset where they are not the identity.

        Returns
        -------
        str
        """
        text = f"{self.column} -> {self.joint}"
        if self.sign < 0:
            text += " (x -1)"
        if self.offset_deg:
            text += f" ({self.offset_deg:+g} deg)"
        return text


# Each model: (title, channels as (column with {s} for the side's suffix, joint, sign, offset_deg)).
# Signs, from the models' own files (opensim-org/opensim-models) and their inverse-kinematics outputs:
# * gait2392 (Models/Gait2392_Simbody/gait2392_*.osim; Delp et al. 1990 leg): knee_angle_r turns the tibia
#   about the femur's +z (pointing right) with range -2.0944 .. 0.17453 rad (-120 .. 10 deg), so flexion is
#   negative (subject01_walk1_ik.mot: -19.9 deg at its first frame); hip_flexion_r about +z (the knee moves
#   forward: flexion positive), hip_adduction_r about +x (the knee moves medially: adduction positive),
#   hip_rotation_r about +y (the toes turn medially: internal rotation positive); ankle_angle_r about
#   (-0.105, -0.174, 0.979), nearly +z (toes up: dorsiflexion positive); subtalar_angle_r about
#   (0.787, 0.605, -0.121) (the sole turns medially: inversion positive). gait2354 is the same skeleton.
#   Hamner 2010's full-body model (Pipelines/Hamner/.../subject02_running_ik.mot) has arms but this knee
#   (knee_angle_r down to -103 deg in swing), so arms do not tell Rajagopal's model apart.
# * rajagopal2015 (Models/RajagopalModel/Rajagopal2015.osim; Rajagopal et al. 2016, IEEE TBME 63:2068): knee
#   positive in flexion (Pipelines/Rajagopal/.../subject01_run_IK.mot: knee_angle_l 92-107 deg in swing,
#   knee_angle_r 37-51 deg in stance); hip, ankle and subtalar as gait2392's. Its knee_angle_r_beta (the patella's coupled
#   coordinate) is what no gait2392 file has.
# * gait10dof18musc (Models/Gait10dof18musc; planar, pelvis_tilt/tx/ty, hip_flexion, knee_angle, ankle_angle
#   per leg, lumbar_extension): gait2392's sagittal joints, knee negative in flexion (the tutorial's
#   subject01_walk_IK.mot: knee_angle_r down to -69 deg in swing).
# Left columns (_l) have the right ones' anatomical sense: the models mirror the left leg's axes
# (gait2392's hip_adduction_l turns about -x, hip_rotation_l about -y, while hip_flexion_l and knee_angle_l keep +z
# and knee_angle_l the same -120 .. 10 deg range; the left ankle and subtalar axes are the right ones mirrored).
_OPENSIM_LEG = (("hip_adduction_{s}", "hip_adduction", 1, 0.0), ("hip_flexion_{s}", "hip_flexion", 1, 0.0),
                ("hip_rotation_{s}", "hip_rotation", 1, 0.0))
MODELS: dict[str, tuple[str, tuple[tuple[str, str, int, float], ...]]] = {
    "exo_pin": ("exo_pin's own joints (write_mot)", tuple((j, j, 1, 0.0) for j in JOINT_NAMES)),
    "rajagopal2015": ("OpenSim Rajagopal 2015", _OPENSIM_LEG + (
        ("knee_angle_{s}", "knee_flexion", 1, 0.0), ("ankle_angle_{s}", "ankle_dorsiflexion", 1, 0.0),
        ("subtalar_angle_{s}", "ankle_inversion", 1, 0.0))),
    "gait2392": ("OpenSim gait2392/gait2354", _OPENSIM_LEG + (
        ("knee_angle_{s}", "knee_flexion", -1, 0.0), ("ankle_angle_{s}", "ankle_dorsiflexion", 1, 0.0),
        ("subtalar_angle_{s}", "ankle_inversion", 1, 0.0))),
    "gait10dof18musc": ("OpenSim gait10dof18musc (planar)", (
        ("hip_flexion_{s}", "hip_flexion", 1, 0.0), ("knee_angle_{s}", "knee_flexion", -1, 0.0),
        ("ankle_angle_{s}", "ankle_dorsiflexion", 1, 0.0))),
}
"""The OpenSim models' coordinates as the exo's joints: model -> (title, channels), each channel
(column, joint, sign, offset_deg) with ``{s}`` for the side (``r``, ``l``). Sources in the comments above."""

# Vicon Nexus, "Lower body angles as output from Plug-in Gait" (docs.vicon.com): components 1, 2, 3 of
# RHipAngles are flexion, adduction, internal rotation (YXZ Cardan); of RKneeAngles flexion,
# varus/adduction, internal rotation; of RAnkleAngles dorsiflexion, inversion/adduction, internal rotation
# (YZX); the left side's directions are mirrored so that each angle is positive the same way. The C3D point
# stores component 1 as X, 2 as Y, 3 as Z.
PLUG_IN_GAIT: tuple[tuple[str, str, int, float], ...] = (
    ("{S}HipAngles.Y", "hip_adduction", 1, 0.0), ("{S}HipAngles.X", "hip_flexion", 1, 0.0),
    ("{S}HipAngles.Z", "hip_rotation", 1, 0.0), ("{S}KneeAngles.X", "knee_flexion", 1, 0.0),
    ("{S}KneeAngles.Z", "knee_rotation", 1, 0.0), ("{S}AnkleAngles.X", "ankle_dorsiflexion", 1, 0.0))
"""Plug-in Gait's (and the CGM's) angle points as the exo's joints, ``{S}`` the side (``R``, ``L``)."""


def load_mapping(mapping: str | Path | Mapping, what: str = "mapping") -> tuple[Channel, ...]:
    """A user mapping, checked field by field: file column -> exo joint, sign, offset in degrees.

    Parameters
    ----------
    mapping : str, Path or mapping
        A YAML file, or the same content as a dict: ``{column: {joint: NAME, sign: 1 or -1,
        offset_deg: 0}}``; ``sign`` defaults to 1 and ``offset_deg`` to 0; each joint at most once.
    what : str, optional
        Prefixes the messages (the command line: ``--mapping``).

    Returns
    -------
    tuple of Channel
        In the exo's joint order.

    Raises
    ------
    ExoPinError
        A missing or unreadable file, YAML that is not valid, an entry that is not a mapping, a
        joint unknown or mapped twice, a sign other than +-1, an offset that is not a finite number,
        or an unknown field; the message names the file, the column and the field.
    """
    from ..util.reading import read_yaml

    if isinstance(mapping, Mapping):
        doc, where, file = mapping, what, None
    else:
        path = Path(mapping)
        where, file = f"{what}: {path}", path
        if not os.path.lexists(path):
            raise ExoPinError(f"{where}: no such file (a YAML mapping: column: {{joint: NAME, sign: 1|-1, "
                              "offset_deg: DEG}})", file=path, option=what)
        doc = read_yaml(path, what)
    if not isinstance(doc, Mapping) or not doc:
        raise ExoPinError(f"{where}: expected a mapping of file columns, each {{joint: NAME, sign: 1|-1, "
                          f"offset_deg: DEG}}; got {type(doc).__name__}", file=file)
    channels, taken = [], {}
    for column, entry in doc.items():
        col = str(column)
        at = f"{where}: column {col if len(col) <= 60 else col[:57] + '...'}"
        if not isinstance(entry, Mapping):
            raise ExoPinError(f"{at}: expected {{joint: NAME, sign: 1|-1, offset_deg: DEG}}, got {shown(entry)}", file=file,
                              column=col)
        unknown = sorted(str(k) for k in entry if k not in ("joint", "sign", "offset_deg"))
        if unknown:
            raise ExoPinError(f"{at}: unknown field {shown(unknown[0])} (fields: joint, sign, offset_deg)", file=file,
                              column=col)
        joint = entry.get("joint")
        if joint not in JOINT_NAMES:
            raise ExoPinError(f"{at}, field joint: {'missing' if joint is None else shown(joint)}; expected one of "
                              f"{', '.join(JOINT_NAMES)}", file=file, column=col)
        if joint in taken:
            raise ExoPinError(f"{at}, field joint: {joint} is already fed by column {taken[joint]}", file=file,
                              column=col)
        sign = entry.get("sign", 1)
        if isinstance(sign, bool) or sign not in (1, -1):
            raise ExoPinError(f"{at}, field sign: expected 1 or -1, got {shown(sign)}", file=file, column=col)
        offset = entry.get("offset_deg", 0.0)
        if isinstance(offset, bool) or not isinstance(offset, (int, float)) or not math.isfinite(offset):
            raise ExoPinError(f"{at}, field offset_deg: expected a finite number of degrees, got {shown(offset)}",
                              file=file, column=col)
        if abs(offset) > MAX_OFFSET_DEG:
            raise ExoPinError(f"{at}, field offset_deg: {offset:.4g} deg is more than half a turn; an offset lies within "
                              f"+-{MAX_OFFSET_DEG:g} deg", file=file, column=col)
        taken[joint] = col
        channels.append(Channel(col, joint, int(sign), float(offset)))
    return tuple(sorted(channels, key=lambda c: JOINT_NAMES.index(c.joint)))


def detect_model(columns: Sequence[str]) -> str | None:
    """The OpenSim model a Storage file's columns come from (the rule in the module docstring).

    Parameters
    ----------
    columns : sequence of str
        The file's column labels.

    Returns
    -------
    str or None
        A key of :data:`MODELS`, or None when no rule applies.
    """
    cols = set(columns)
    if cols & set(JOINT_NAMES):
        return "exo_pin"
    if cols & {"knee_angle_r_beta", "knee_angle_l_beta"}:
        return "rajagopal2015"
    if cols & {"hip_flexion_r", "hip_flexion_l"}:
        return "gait2392" if cols & {"hip_adduction_r", "hip_adduction_l"} else "gait10dof18musc"
    return None


def model_channels(spec: Sequence[tuple[str, str, int, float]], **side: str) -> tuple[Channel, ...]:
    """A table's channels (:data:`MODELS`, :data:`PLUG_IN_GAIT`) for one side.

    Parameters
    ----------
    spec : sequence of (str, str, int, float)
        (column template, joint, sign, offset_deg) per channel.
    **side : str
        The templates' fields: ``s`` (``r``, ``l``) for OpenSim's, ``S`` (``R``, ``L``) for Plug-in Gait's.

    Returns
    -------
    tuple of Channel
    """
    return tuple(Channel(c.format(**side), j, s, o) for c, j, s, o in spec)


_ANGLE_POINT = re.compile(r"^([LR])(Hip|Knee|Ankle)Angles(.*)$")


def angle_points(labels: Sequence[str]) -> list[str]:
    """The labels of ``labels`` that name an angle (``...Angle...``, any case): what a refusal lists.

    Parameters
    ----------
    labels : sequence of str
        A C3D file's point labels.

    Returns
    -------
    list of str
    """
    return [x for x in labels if "angle" in x.lower()]


def plug_in_gait_channels(labels: Sequence[str], side: str) -> tuple[tuple[Channel, ...], str]:
    """The side's Plug-in Gait/CGM angle points among a C3D file's point labels, with or without a suffix.

    Vicon Nexus writes the angles of some model versions with a suffix (``RHipAnglesV``, ``RKneeAnglesV``,
    ...). A set is the side's ``Hip``, ``Knee`` and ``AnkleAngles`` points with one suffix; the set taken is
    the most complete, then the unsuffixed one (Plug-in Gait's own names), then the shortest suffix, then
    the first in alphabetical order; its points are never mixed with another set's.

    Parameters
    ----------
    labels : sequence of str
        The file's point labels (without a subject prefix).
    side : {"R", "L"}
        The side's letter.

    Returns
    -------
    channels : tuple of Channel
        The set's channels (:data:`PLUG_IN_GAIT`, the label suffixed); empty where the side has no set.
    note : str
        Which set was taken where the file holds more than one, or one with a suffix ('' otherwise).
    """
    sets: dict[str, set[str]] = {}
    for label in labels:
        found = _ANGLE_POINT.match(label)
        if found and found.group(1) == side:
            sets.setdefault(found.group(3), set()).add(found.group(2))
    if not sets:
        return (), ""
    order = sorted(sets, key=lambda x: (-len(sets[x]), x != "", len(x), x))
    suffix = order[0]
    channels = tuple(Channel(c.column.replace("Angles.", f"Angles{suffix}."), c.joint, c.sign, c.offset_deg)
                     for c in model_channels(PLUG_IN_GAIT, S=side)
                     if c.column.partition("Angles")[0][1:] in sets[suffix])

    def named(x: str) -> str:
        return ", ".join(f"{side}{part}Angles{x}" for part in ("Hip", "Knee", "Ankle") if part in sets[x])

    note = ""
    if len(order) > 1:
        others = "; ".join(named(x) for x in order[1:4]) + ("; ..." if len(order) > 4 else "")
        note = f"angle points {named(suffix)} taken, of {len(order)} sets (also {others}: --mapping takes another)"
    elif suffix:
        note = f"angle points {named(suffix)} (suffix {suffix})"
    return channels, note


def knee_sign(values_deg, column: str, default: int, hyperextension_deg: float = 10.0) -> tuple[int, str]:
    """The sign that makes a knee column flexion, from its samples: for a model the column table cannot tell.

    OpenSim's gait2392 family writes the knee negative in flexion, Rajagopal 2015's positive, and a file
    without Rajagopal's ``knee_angle_r_beta`` has the same columns as gait2392's. A knee flexes through a
    large excursion (some 60 deg in the swing of walking, more in running or squatting) and hyperextends
    by a few degrees at most, so the sign is the one under which the samples are mostly above
    ``-hyperextension_deg``; where both are (a knee that stays within that band), the one whose large
    excursion is positive; where it hardly moves, ``default``.

    Parameters
    ----------
    values_deg : array_like, shape (n,)
        The column's samples, degrees.
    column : str
        Its name, for the reason.
    default : int
        The model's sign, +1 or -1.
    hyperextension_deg : float, optional
        The most a knee hyperextends in most samples.

    Returns
    -------
    sign : int
        +1 or -1: flexion is ``sign * value``.
    reason : str
        Which sign and why, for the reading's line.
    """
    import numpy as np

    x = np.asarray(values_deg, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return default, ""
    lo, hi = float(np.percentile(x, 2)), float(np.percentile(x, 98))
    spans = f"{column} spans {lo:.0f} .. {hi:.0f} deg"
    hyper = {1: float(np.mean(x < -hyperextension_deg)), -1: float(np.mean(x > hyperextension_deg))}
    plausible = [s for s in (1, -1) if hyper[s] <= 0.5]
    if len(plausible) == 1:
        sign = plausible[0]
        why = (f"the other sign would hyperextend the knee beyond {hyperextension_deg:g} deg in "
               f"{100 * hyper[-sign]:.0f} % of the samples")
    elif hi - lo < hyperextension_deg:
        sign, why = default, "it hardly moves: the model's sign"
    else:
        sign = 1 if hi >= -lo else -1
        why = f"its large excursion is {'positive' if sign > 0 else 'negative'}"
    return sign, f"knee {'positive' if sign > 0 else 'negative'} in flexion from the data ({spans}; {why})"

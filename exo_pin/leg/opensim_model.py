"""The leg for OpenSim (an OpenSim 4 ``.osim`` model): ``exo-pin urdf --format osim``.

:func:`model_to_osim` writes the Pinocchio model itself, number by number, so the OpenSim model has the
same rigid-body dynamics by construction (``tests/leg/test_opensim_model.py``: OpenSim's
``InverseDynamicsSolver`` against Pinocchio's RNEA, with and without a ground reaction on the foot, on a
welded and on a free pelvis, to 1e-6 N m). What the file holds:

* **Bodies.** One ``Body`` per Pinocchio link that a joint moves (``hip_adduction_link`` ...
  ``foot``, the massless links between coincident joints included, with mass 0), plus ``pelvis``.
  Each body's frame is its joint's frame; its ``mass``, ``mass_center`` and ``inertia`` (about the
  COM, in the body's axes: Ixx Iyy Izz Ixy Ixz Iyz, the tensor's entries) are Pinocchio's
  ``model.inertias``, written in the shortest form that reads back to the same double.
* **Joints.** Each of the exo's joints is a ``CustomJoint`` with one rotational coordinate of the
  joint's name (so OpenSim's inverse dynamics writes ``hip_flexion_moment`` ...), its ``rotation1``
  axis the joint's axis as Pinocchio has it (``0 -1 0`` for hip flexion), ``LinearFunction`` 1 0: the
  coordinate is the exo's q, same sign, same zero. A ``CustomJoint`` rather than a ``PinJoint``:
  the axis is written as it is, with no offset frames turning Z onto it on both sides (two more
  rotations, and Euler angles for each, to get the same thing). The parent side is an offset frame
  at the joint's placement (``<parent>_offset``); the child side is the body itself. Ranges are the
  model's position limits (rad), ``clamped`` true (OpenSim's IK keeps the exo inside them).
* **Frames.** Pinocchio's other fixed frames on a link (``toe`` and ``heel`` on ``foot``) are
  ``PhysicalOffsetFrame`` components of that body (``/bodyset/foot/toe``), at the same placement.
  An ``ExternalForce`` acts on a body: apply a ground reaction to ``foot`` with its point in ground.
* **Pelvis and ground.** OpenSim's ground has Y up: gravity is (0, -g, 0), with Pinocchio's g.
  The pelvis's frame is the leg's base frame (x forward, y left, z up): its joint's parent frame
  ``ground_offset`` on ground turns OpenSim's axes (X forward, Y up, Z right) into the leg's, the
  rotation ``OPENSIM_TO_LEG.T`` (orientation -pi/2 0 0). ``pelvis="welded"``: a ``WeldJoint``
  ``ground_pelvis`` at ground's origin (Pinocchio's fixed base). ``pelvis="free"``: ``ground_pelvis``
  is a ``CustomJoint`` with six coordinates relative to ``ground_offset``, so in the leg's world
  axes (x forward, y left, z up): ``pelvis_rx``, ``pelvis_ry``, ``pelvis_rz`` the body-fixed X-Y-Z
  Euler angles of the pelvis's rotation, R = Rx(rx) Ry(ry) Rz(rz) (``BaseMotion.rotation``), then
  ``pelvis_tx``, ``pelvis_ty``, ``pelvis_tz`` the hip centre's position along the world's x, y, z
  (``BaseMotion.position``). Each coordinate's speed is its time derivative (the Euler angles'
  rates, not the angular velocity; the translations' are ``BaseMotion.velocity``), as in OpenSim's
  gait models' ``ground_pelvis``; the angles are singular at ``pelvis_ry`` = +-90 deg. Not a
  ``FreeJoint``: OpenSim 4.6's tree builder refuses a massless body on a six-degree-of-freedom joint
  whose child is massless too (``growTree(): ... terminal massless body (/bodyset/pelvis)``), and
  Pinocchio's pelvis and hip links carry no mass; the ``CustomJoint`` builds (OpenSim's graph
  heuristic sees it without mobilities) and keeps every body's mass as Pinocchio has it.

What it does not hold: **muscles**, actuators and effort limits; **friction** (OpenSim's joints
have none: eqs 41-43 and an actuator set's reducer friction are not in the file); **armature**
(the reflected rotor inertia of ``model.armature``: an OpenSim coordinate carries no rotor inertia,
so add ``armature * udot`` to OpenSim's inverse dynamics to get exo_pin's torques); velocity limits;
geometry. The XML comment at the top of the file says the same.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._version import __version__
from ..errors import ExoPinError
from ..util.report import exact_number, exact_numbers
from .subject import DEFAULT_SUBJECT, Subject

__all__ = ["render_osim", "model_to_osim", "OPENSIM_TO_LEG", "PELVIS_JOINTS", "FREE_COORDINATES"]

OPENSIM_TO_LEG = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""OpenSim's ground axes (X forward, Y up, Z right) into the leg's (x forward, y left, z up), as
:data:`exo_pin.motion.grf.OPENSIM_TO_LEG` (the leg's layer cannot import the motion layer)."""
PELVIS_JOINTS = ("welded", "free")
"""The pelvis's joint to ground: a ``WeldJoint``, or a six-coordinate ``CustomJoint``."""
FREE_COORDINATES = ("pelvis_rx", "pelvis_ry", "pelvis_rz", "pelvis_tx", "pelvis_ty", "pelvis_tz")
"""The free pelvis's coordinates, in order: body-fixed X-Y-Z Euler angles, then the hip centre's position, all in
the leg's world axes (see the module)."""
OSIM_VERSION = "40000"
_REVOLUTE = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


def render_osim(subject: Subject = DEFAULT_SUBJECT, coefficients: str | Path = "paper", pelvis: str = "welded") -> str:
    """The OpenSim model of one subject's leg: :func:`~exo_pin.leg.model.load_subject`, then :func:`model_to_osim`.

    Parameters
    ----------
    subject : Subject, optional
        Height and mass (SI).
    coefficients : str or Path, optional
        ``"paper"`` (default), ``"winter"``, ``"de_leva"`` or a YAML path.
    pelvis : {"welded", "free"}, optional
        The pelvis welded to ground (default) or free, on six coordinates (see the module).

    Returns
    -------
    str
        An OpenSim 4 model (``OpenSimDocument``) that ``opensim.Model(path)`` loads.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) What :func:`~exo_pin.leg.model.load_subject` refuses, or an unknown ``pelvis``.

    Examples
    --------
    >>> from exo_pin.leg.opensim_model import render_osim
    >>> text = render_osim(pelvis="free")
    >>> '<Coordinate name="hip_flexion">' in text, '<Coordinate name="pelvis_tz">' in text
    (True, True)
    """
    from .model import load_subject

    _check_pelvis(pelvis)
    robot = load_subject(subject, coefficients, geometry=False, friction=None)
    note = f"subject {subject}, coefficients {Path(str(coefficients)).stem}, pelvis {pelvis}"
    return model_to_osim(robot.model, pelvis, note=note)


def model_to_osim(model: pin.Model, pelvis: str = "welded", *, name: str = "exo_leg", note: str = "") -> str:
    """An OpenSim 4 model of a fixed-base Pinocchio chain of revolute joints, body for body (see the module).

    Parameters
    ----------
    model : pin.Model
        The leg's model (fixed base; every joint revolute with one coordinate).
    pelvis : {"welded", "free"}, optional
        The base welded to ground (default) or free, on six coordinates.
    name : str, optional
        The model's name.
    note : str, optional
        A line for the file's header comment (what the model is).

    Returns
    -------
    str
        The ``.osim`` text.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) An unknown ``pelvis``, or a joint that is not revolute with one coordinate.
    """
    _check_pelvis(pelvis)
    links = _links(model)
    gravity = exact_numbers(OPENSIM_TO_LEG.T @ np.asarray(model.gravity.linear, dtype=float))
    frames = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.name not in links]
    root = ET.Element("OpenSimDocument", Version=OSIM_VERSION)
    root.append(ET.Comment(_header(note, gravity, pelvis, frames)))
    osim = ET.SubElement(root, "Model", name=name)
    ET.SubElement(osim, "gravity").text = gravity
    ET.SubElement(osim, "length_units").text = "meters"
    ET.SubElement(osim, "force_units").text = "N"
    ET.SubElement(osim, "Ground", name="ground")
    bodies = ET.SubElement(ET.SubElement(osim, "BodySet", name="bodyset"), "objects")
    joints = ET.SubElement(ET.SubElement(osim, "JointSet", name="jointset"), "objects")
    for j, link in enumerate(links):
        inertia = model.inertias[j]
        body = _body(bodies, link, inertia.mass, inertia.lever, inertia.inertia)
        _offset_frames(body, model, j, link)
    joints.append(_pelvis_joint(pelvis, links[0]))
    for j in range(1, model.njoints):
        joints.append(_custom_joint(model, j, links))
    ET.SubElement(ET.SubElement(osim, "ForceSet", name="forceset"), "objects")
    ET.indent(root, space="\t")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _check_pelvis(pelvis: str) -> None:
    if pelvis not in PELVIS_JOINTS:
        raise ExoPinError(f"pelvis: expected {' or '.join(PELVIS_JOINTS)}, got {pelvis!r}", option="--pelvis")


# ---------------------------------------------------------------- numbers


def _euler_xyz(R: np.ndarray) -> np.ndarray:
    """OpenSim's ``orientation``: body-fixed X-Y-Z angles (R = Rx(a) Ry(b) Rz(c)); exact zeros for the identity."""
    R = np.asarray(R, dtype=float)
    if np.array_equal(R, np.eye(3)):
        return np.zeros(3)
    b = math.asin(max(-1.0, min(1.0, R[0, 2])))
    return np.array([math.atan2(-R[1, 2], R[2, 2]), b, math.atan2(-R[0, 1], R[0, 0])])


# ---------------------------------------------------------------- the model's pieces
def _links(model: pin.Model) -> list[str]:
    """Per joint (the universe first), the name of the link it moves: its first ``BODY`` frame."""
    for j in range(1, model.njoints):
        if model.joints[j].nq != 1 or model.joints[j].nv != 1 or _axis(model.joints[j]) is None:
            raise ExoPinError(f"model: joint {model.names[j]!r} ({model.joints[j].shortname()}) is not a revolute joint "
                              "with one coordinate; the OpenSim export writes those only (a fixed base)")
    links = []
    for j in range(model.njoints):
        body = next((f for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY), None)
        if body is None or not body.placement.isIdentity():
            raise ExoPinError(f"model: joint {model.names[j]!r} has no link whose frame is the joint's")
        links.append(body.name)
    return links


def _axis(joint) -> tuple[float, float, float] | None:
    kind = joint.shortname()
    if kind in _REVOLUTE:
        return _REVOLUTE[kind]
    if kind == "JointModelRevoluteUnaligned":
        return tuple(float(a) for a in joint.extract().axis)
    return None


def _body(bodies: ET.Element, name: str, mass: float, com, inertia) -> ET.Element:
    I = np.asarray(inertia, dtype=float)
    body = ET.SubElement(bodies, "Body", name=name)
    ET.SubElement(body, "mass").text = exact_number(mass)
    ET.SubElement(body, "mass_center").text = exact_numbers(com)
    ET.SubElement(body, "inertia").text = exact_numbers([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    return body


def _offset(parent_path: str, name: str, placement: pin.SE3) -> ET.Element:
    frame = ET.Element("PhysicalOffsetFrame", name=name)
    ET.SubElement(frame, "socket_parent").text = parent_path
    ET.SubElement(frame, "translation").text = exact_numbers(placement.translation)
    ET.SubElement(frame, "orientation").text = exact_numbers(_euler_xyz(placement.rotation))
    return frame


def _offset_frames(body: ET.Element, model: pin.Model, j: int, link: str) -> None:
    """The joint's other ``BODY`` frames (``toe``, ``heel``) as offset frames of its body."""
    frames = [f for f in model.frames if f.parentJoint == j and f.type == pin.FrameType.BODY and f.name != link]
    if frames:
        components = ET.SubElement(body, "components")
        for f in frames:
            components.append(_offset("..", f.name, f.placement))


def _coordinate(name: str, lo: float, hi: float, clamped: bool) -> ET.Element:
    coord = ET.Element("Coordinate", name=name)
    ET.SubElement(coord, "default_value").text = exact_number(min(max(0.0, lo), hi))  # Pinocchio's neutral, 0, if in range
    ET.SubElement(coord, "default_speed_value").text = "0"
    ET.SubElement(coord, "range").text = exact_numbers((lo, hi))
    ET.SubElement(coord, "clamped").text = "true" if clamped else "false"
    ET.SubElement(coord, "locked").text = "false"
    return coord


def _pelvis_joint(pelvis: str, link: str) -> ET.Element:
    """``ground_pelvis`` from ``ground_offset`` (the leg's world axes) to the pelvis: a weld, or a six-coordinate
    ``CustomJoint`` (rotations about x, y, z body-fixed, then translations along the world's x, y, z)."""
    joint = ET.Element("WeldJoint" if pelvis == "welded" else "CustomJoint", name="ground_pelvis")
    ET.SubElement(joint, "socket_parent_frame").text = "ground_offset"
    ET.SubElement(joint, "socket_child_frame").text = f"/bodyset/{link}"
    if pelvis == "free":
        coords = ET.SubElement(joint, "coordinates")
        for k, name in enumerate(FREE_COORDINATES):
            lo, hi = (-math.pi, math.pi) if k < 3 else (-100.0, 100.0)
            coords.append(_coordinate(name, lo, hi, clamped=False))
    frames = ET.SubElement(joint, "frames")
    frames.append(_offset("/ground", "ground_offset", pin.SE3(OPENSIM_TO_LEG.T.copy(), np.zeros(3))))
    if pelvis == "free":
        axes = np.eye(3)
        _spatial_transform(joint, list(zip(axes, FREE_COORDINATES[:3])), list(zip(axes, FREE_COORDINATES[3:])))
    return joint


def _perpendicular(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``axis`` to a right-handed orthonormal basis (the unused rotations' axes)."""
    a = axis / np.linalg.norm(axis)
    seed = np.eye(3)[int(np.argmin(np.abs(a)))]
    b = seed - (seed @ a) * a
    b /= np.linalg.norm(b)
    return b, np.cross(a, b)


def _transform_axis(parent: ET.Element, name: str, axis, coordinate: str | None) -> None:
    ta = ET.SubElement(parent, "TransformAxis", name=name)
    ET.SubElement(ta, "coordinates").text = coordinate or ""
    ET.SubElement(ta, "axis").text = exact_numbers(axis)
    if coordinate:
        ET.SubElement(ET.SubElement(ta, "LinearFunction", name="function"), "coefficients").text = "1 0"
    else:
        ET.SubElement(ET.SubElement(ta, "Constant", name="function"), "value").text = "0"


def _spatial_transform(joint: ET.Element, rotations: list, translations: list) -> None:
    """A ``SpatialTransform``: ``rotation1..3`` and ``translation1..3`` as (axis, coordinate) pairs, each with
    ``LinearFunction`` 1 0 of its coordinate; the unused ones ``Constant`` 0, their rotation axes completing
    the first to an orthonormal basis."""
    st = ET.SubElement(joint, "SpatialTransform")
    if len(rotations) == 1:
        rotations = [rotations[0], *((ax, None) for ax in _perpendicular(np.asarray(rotations[0][0], dtype=float)))]
    translations = translations or [(ax, None) for ax in np.eye(3)]
    for kind, pairs in (("rotation", rotations), ("translation", translations)):
        for k, (axis, coordinate) in enumerate(pairs):
            _transform_axis(st, f"{kind}{k + 1}", axis, coordinate)


def _custom_joint(model: pin.Model, j: int, links: list[str]) -> ET.Element:
    """Joint ``j`` as a ``CustomJoint``: one rotation about its axis, its coordinate the joint's q."""
    name, parent = model.names[j], links[model.parents[j]]
    iq = model.joints[j].idx_q
    joint = ET.Element("CustomJoint", name=name)
    ET.SubElement(joint, "socket_parent_frame").text = f"{parent}_offset"
    ET.SubElement(joint, "socket_child_frame").text = f"/bodyset/{links[j]}"
    coords = ET.SubElement(joint, "coordinates")
    coords.append(_coordinate(name, model.lowerPositionLimit[iq], model.upperPositionLimit[iq], clamped=True))
    frames = ET.SubElement(joint, "frames")
    frames.append(_offset(f"/bodyset/{parent}", f"{parent}_offset", model.jointPlacements[j]))
    _spatial_transform(joint, [(_axis(model.joints[j]), name)], [])
    return joint


def _header(note: str, gravity: str, pelvis: str, frames: list[str]) -> str:
    lines = [
        f"exo_pin {__version__}: {note}" if note else f"exo_pin {__version__}",
        "Written by exo_pin.leg.opensim_model from the Pinocchio model: one Body per link (mass, mass_center,",
        "inertia about the COM in the body's axes), one CustomJoint per exo joint with one rotational",
        "coordinate of the joint's name (the exo's q: same axis, sign and zero; range = the position limits).",
        f"Ground: OpenSim's axes (X forward, Y up, Z right), gravity {gravity}. The pelvis's frame is the",
        "leg's base frame (x forward, y left, z up): ground_offset on ground turns ground's axes into it",
        "(orientation -pi/2 0 0).",
    ]
    if pelvis == "free":
        lines += [f"The pelvis is free: ground_pelvis, a CustomJoint from ground_offset, {', '.join(FREE_COORDINATES[:3])}",
                  f"body-fixed X-Y-Z Euler angles, then {', '.join(FREE_COORDINATES[3:])} the hip centre's position,",
                  "all in the leg's world axes (x forward, y left, z up); each speed is its coordinate's rate."]
    else:
        lines.append("The pelvis is welded to ground_offset (ground_pelvis, a WeldJoint): Pinocchio's fixed base.")
    if frames:
        lines.append(f"{', '.join(frames)}: PhysicalOffsetFrames of their links, at Pinocchio's placements.")
    lines += [
        "Not written: muscles, actuators, effort and velocity limits, geometry; friction (OpenSim's joints",
        "have none: eqs 41-43 are not here); armature (an OpenSim coordinate has no rotor inertia: add",
        "armature * udot to OpenSim's inverse dynamics for exo_pin's torques).",
    ]
    return "\n  " + "\n  ".join(lines) + "\n"

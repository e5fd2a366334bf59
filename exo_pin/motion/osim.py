"""What the stance leg needs of a laboratory's scaled OpenSim model (``.osim``): the hip centre in the pelvis
and the leg's segment lengths.

The IK file places the pelvis's origin; the stance hip's centre is that origin plus the hip joint's offset in
the pelvis frame. In an OpenSim 4 model (``Version`` 40000 and later) the hip joint (``hip_r``, ``hip_l``)
names its parent frame (``socket_parent_frame``, a ``PhysicalOffsetFrame`` on ``/bodyset/pelvis`` among the
joint's ``frames``) and the offset is that frame's ``translation``; in an OpenSim 3 model the joint's
``location_in_parent``. Both are in the pelvis frame, OpenSim axes (X forward, Y up, Z right), metres.

:func:`segment_lengths` places the model in its default pose (every coordinate at 0) by the XML alone: each
joint's parent frame in its parent body (OpenSim 4: the ``PhysicalOffsetFrame`` chain its socket names;
OpenSim 3: ``location_in_parent``, ``orientation_in_parent``), the joint's motion at 0 (a ``CustomJoint``'s
``SpatialTransform``: rotations about its axes in turn, body-fixed, then translations along its axes in the
parent frame, each axis's function evaluated at 0; every other joint type is the identity at 0) and its child
frame in the child body. Orientations are body-fixed X-Y-Z angles, as OpenSim writes them.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import TrajectoryFileError
from ..util.reading import read_bytes
from .labreaders import check_side

__all__ = ["hip_offset", "segment_lengths", "SegmentLengths", "OSIM_MAX_BYTES", "LEG_BODIES"]

OSIM_MAX_BYTES = 64 << 20
"""The largest ``.osim`` read (OpenSim's full-body models are a few MB)."""

LEG_BODIES = ("femur", "tibia", "talus", "calcn")
"""The bodies :func:`segment_lengths` finds the leg's joints by (``femur_r`` ... for the right side)."""

_IDENTITY_JOINTS = frozenset({"PinJoint", "WeldJoint", "UniversalJoint", "BallJoint", "GimbalJoint", "FreeJoint",
                              "SliderJoint", "PlanarJoint"})
_LISTS = ("objects", "frames", "components")
_GROUND = "/ground"
_Transform = tuple[NDArray[np.float64], NDArray[np.float64]]
_ONE: _Transform = (np.eye(3), np.zeros(3))


def _vector(text: str | None, where: str, what: str, option: str | None = None) -> NDArray[np.float64]:
    try:
        v = np.array([float(x) for x in (text or "").split()])
    except ValueError:
        v = np.zeros(0)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise TrajectoryFileError(f"{where}: {what} is {(text or '').strip()[:60]!r}, not three numbers",
                                  option=option, file=where)
    return v


def _numbers(elem: ET.Element, tag: str, where: str, what: str) -> NDArray[np.float64]:
    text = elem.findtext(tag)
    try:
        v = np.array([float(x) for x in (text or "").split()])
    except ValueError:
        v = np.zeros(0)
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise TrajectoryFileError(f"{where}: {what}'s {tag} is {(text or '').strip()[:60]!r}, not numbers",
                                  option="--model", file=where)
    return v


def _parse(path: str | Path, option: str) -> ET.Element:
    where = str(path)
    try:
        return ET.fromstring(read_bytes(path, option, OSIM_MAX_BYTES))
    except ET.ParseError as exc:
        raise TrajectoryFileError(f"{where}: not an XML file ({exc})", option=option, file=where) from None


def hip_offset(path: str | Path, side: str = "right") -> NDArray[np.float64]:
    """The hip centre of ``side`` in the pelvis frame of an OpenSim model (module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.osim`` file.
    side : {"right", "left"}, optional
        The hip: the joint ``hip_r`` (``hip_l``).

    Returns
    -------
    ndarray, shape (3,)
        m, OpenSim axes.

    Raises
    ------
    TrajectoryFileError
        Not XML, no such hip joint, a parent frame that is not on the pelvis, or an offset that is not three
        numbers.
    """
    where = str(path)
    check_side(side, "--side")
    root = _parse(path, "--osim")
    name = "hip_r" if side == "right" else "hip_l"
    joint = next((j for j in root.iter() if j.get("name") == name and j.find("coordinates") is not None), None)
    if joint is None:
        raise TrajectoryFileError(f"{where}: no joint {name!r}: not an OpenSim model with a {side} hip", file=where)
    legacy = joint.find("location_in_parent")
    if legacy is not None:
        return _vector(legacy.text, where, f"{name}'s location_in_parent")
    parent = (joint.findtext("socket_parent_frame") or "").strip()
    frame = next((f for f in joint.iter("PhysicalOffsetFrame") if f.get("name") == parent), None)
    if frame is None:
        raise TrajectoryFileError(f"{where}: {name}'s parent frame {parent!r} is not among its frames", file=where)
    on = (frame.findtext("socket_parent") or "").strip()
    if not on.endswith("pelvis"):
        raise TrajectoryFileError(f"{where}: {name}'s parent frame is on {on!r}, not the pelvis", file=where)
    return _vector(frame.findtext("translation"), where, f"{name}'s parent frame translation")


@dataclass(frozen=True)
class SegmentLengths:
    """The leg's segment lengths in an OpenSim model's default pose (:func:`segment_lengths`).

    Parameters
    ----------
    thigh_m : float
        The hip joint's centre to the knee joint's centre (m).
    shank_m : float
        The knee joint's centre to the ankle joint's centre (m).
    ankle_height_m : float
        The ankle joint's centre above the calcaneus's origin, along the ground's Y (m).
    thigh_from, shank_from, ankle_height_from : str
        Where each came from: the joints (and body) by name, and the file.
    """

    thigh_m: float
    shank_m: float
    ankle_height_m: float
    thigh_from: str
    shank_from: str
    ankle_height_from: str


def _turn(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """The rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _body_fixed_xyz(angles: NDArray[np.float64]) -> NDArray[np.float64]:
    e = np.eye(3)
    return _turn(e[0], angles[0]) @ _turn(e[1], angles[1]) @ _turn(e[2], angles[2])


def _then(a: _Transform, b: _Transform) -> _Transform:
    return a[0] @ b[0], a[1] + a[0] @ b[1]


def _inverse(a: _Transform) -> _Transform:
    return a[0].T, -(a[0].T @ a[1])


def _spline(x: NDArray[np.float64], y: NDArray[np.float64], at: float) -> float:
    """OpenSim's ``SimmSpline`` through (x, y) at ``at``: linear beyond the ends, with the end's slope.

    A cubic spline (Forsythe, Malcolm and Moler), not a natural one: the third derivative at each end is that of
    the cubic through the four points there (three points: a parabola; two: a line). OpenSim reads a
    ``NaturalCubicSpline`` as a ``SimmSpline`` (it renames the type), and so does this.
    """
    n, h = x.size, np.diff(x)
    slope = np.diff(y) / h
    s = np.zeros(n)  # a sixth of the second derivative at each point
    if n > 2:
        a, r = np.zeros((n, n)), np.zeros(n)
        for i in range(1, n - 1):
            a[i, i - 1:i + 2] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
            r[i] = slope[i] - slope[i - 1]
        a[0, :2], a[-1, -2:] = (-h[0], h[0]), (h[-1], -h[-1])
        if n > 3:
            curve = np.diff(slope) / (x[2:] - x[:-2])
            r[0] = h[0] ** 2 * (curve[1] - curve[0]) / (x[3] - x[0])
            r[-1] = -h[-1] ** 2 * (curve[-1] - curve[-2]) / (x[-1] - x[-4])
        s = np.linalg.solve(a, r)
    if at < x[0]:
        return float(y[0] + (at - x[0]) * (slope[0] - h[0] * (s[1] + 2.0 * s[0])))
    if at > x[-1]:
        return float(y[-1] + (at - x[-1]) * (slope[-1] + h[-1] * (s[-2] + 2.0 * s[-1])))
    k = int(np.clip(np.searchsorted(x, at, side="right") - 1, 0, n - 2))
    dx = at - x[k]
    b = slope[k] - h[k] * (s[k + 1] + 2.0 * s[k])
    return float(y[k] + dx * (b + dx * (3.0 * s[k] + dx * (s[k + 1] - s[k]) / h[k])))


_FUNCTIONS = frozenset({"Constant", "LinearFunction", "PolynomialFunction", "PiecewiseLinearFunction",
                        "SimmSpline", "NaturalCubicSpline", "MultiplierFunction"})


def _function_of(elem: ET.Element) -> ET.Element | None:
    """The function element of a ``TransformAxis`` or ``MultiplierFunction`` (itself, or in ``<function>``)."""
    for child in elem:
        if child.tag == "function":
            return next(iter(child), None)
    return next((c for c in elem if c.tag in _FUNCTIONS or c.get("name") == "function"), None)


def _at_zero(fn: ET.Element, where: str, what: str, depth: int = 0) -> float:
    """The value at 0 of an OpenSim function element."""
    kind = fn.tag
    if kind == "Constant":
        return float(_numbers(fn, "value", where, what)[0])
    if kind in ("LinearFunction", "PolynomialFunction"):  # slope, intercept; highest power first
        return float(_numbers(fn, "coefficients", where, what)[-1])
    if kind == "MultiplierFunction" and depth < 8:
        inner = _function_of(fn)
        if inner is None:
            raise TrajectoryFileError(f"{where}: {what}'s MultiplierFunction wraps no function",
                                      option="--model", file=where)
        return float(_numbers(fn, "scale", where, what)[0]) * _at_zero(inner, where, what, depth + 1)
    if kind in ("SimmSpline", "NaturalCubicSpline", "PiecewiseLinearFunction"):
        x, y = _numbers(fn, "x", where, what), _numbers(fn, "y", where, what)
        if x.size != y.size or x.size < 2 or np.any(np.diff(x) <= 0):
            raise TrajectoryFileError(f"{where}: {what}'s {kind} needs two or more points with x increasing, "
                                      f"got {x.size} x and {y.size} y", option="--model", file=where)
        if kind == "PiecewiseLinearFunction":
            k = int(np.clip(np.searchsorted(x, 0.0, side="right") - 1, 0, x.size - 2))
            return float(y[k] - x[k] * (y[k + 1] - y[k]) / (x[k + 1] - x[k]))
        return _spline(x, y, 0.0)
    raise TrajectoryFileError(f"{where}: {what} is a {kind}, not one of {', '.join(sorted(_FUNCTIONS))}",
                              option="--model", file=where)


def _motion_at_zero(joint: ET.Element, where: str) -> _Transform:
    """The joint's child frame in its parent frame with every coordinate at 0 (module docstring)."""
    name = joint.get("name")
    if joint.tag in _IDENTITY_JOINTS:
        return _ONE
    transform = joint.find("SpatialTransform")
    if joint.tag != "CustomJoint" or transform is None:
        raise TrajectoryFileError(f"{where}: joint {name!r} is a {joint.tag}, whose pose at 0 is not read "
                                  f"(a CustomJoint or one of {', '.join(sorted(_IDENTITY_JOINTS))})",
                                  option="--model", file=where)
    if (joint.findtext("reverse") or "").strip().lower() == "true":
        raise TrajectoryFileError(f"{where}: joint {name!r} is reversed, which is not read",
                                  option="--model", file=where)
    turn, shift = np.eye(3), np.zeros(3)
    axes = {a.get("name"): a for a in transform.iter("TransformAxis")}
    for kind in ("rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"):
        axis_elem = axes.get(kind)
        fn = None if axis_elem is None else _function_of(axis_elem)
        if fn is None:
            continue
        value = _at_zero(fn, where, f"joint {name!r}'s {kind}")
        axis = _vector(axis_elem.findtext("axis"), where, f"joint {name!r}'s {kind} axis", "--model")
        if value == 0.0:
            continue
        if not np.linalg.norm(axis) > 0:
            raise TrajectoryFileError(f"{where}: joint {name!r}'s {kind} axis is zero", option="--model", file=where)
        axis = axis / np.linalg.norm(axis)
        if kind.startswith("rotation"):
            turn = turn @ _turn(axis, value)
        else:
            shift = shift + value * axis
    return turn, shift


@dataclass(frozen=True)
class _Joint:
    elem: ET.Element
    parent: str  # the parent body's name, or _GROUND
    in_parent: _Transform  # the joint's parent frame in the parent body
    in_child: _Transform  # the joint's child frame in the child body


class _Model:
    """An ``.osim``'s component tree: owners, named children, and the paths of OpenSim 4's sockets."""

    def __init__(self, root: ET.Element, where: str) -> None:
        self.where = where
        self.model = root.find("Model") if root.tag != "Model" else root
        if self.model is None:
            raise TrajectoryFileError(f"{where}: no <Model>: not an OpenSim model", option="--model", file=where)
        self.owner = {c: p for p in self.model.iter() for c in p}

    def component_owner(self, elem: ET.Element) -> ET.Element | None:
        up = self.owner.get(elem)
        return self.owner.get(up) if up is not None and up.tag in _LISTS else up

    def child(self, elem: ET.Element, name: str) -> ET.Element | None:
        for c in elem:
            if c.get("name") == name:
                return c
        return next((cc for c in elem if c.tag in _LISTS for cc in c if cc.get("name") == name), None)

    def resolve(self, owner: ET.Element, path: str, what: str) -> ET.Element:
        """The component at socket ``path`` (absolute from the model, else relative to ``owner``)."""
        here: ET.Element | None = self.model if path.startswith("/") else owner
        for part in path.strip().strip("/").split("/"):
            if here is None or part in ("", "."):
                continue
            here = self.component_owner(here) if part == ".." else self.child(here, part)
        if here is None or not path.strip():
            raise TrajectoryFileError(f"{self.where}: {what} {path.strip()[:60]!r} is not a component of the "
                                      f"model", option="--model", file=self.where)
        return here

    def frame(self, owner: ET.Element, path: str, what: str, depth: int = 0) -> tuple[str, _Transform]:
        """The body a frame socket's path leads to (or ``_GROUND``) and the frame in that body."""
        if path.strip() == _GROUND:  # a model may leave its ground out
            return _GROUND, _ONE
        elem = self.resolve(owner, path, what)
        if elem.tag == "Ground":
            return _GROUND, _ONE
        if elem.tag == "Body":
            return str(elem.get("name")), _ONE
        if elem.tag != "PhysicalOffsetFrame" or depth > 16:
            raise TrajectoryFileError(f"{self.where}: {what} {path.strip()[:60]!r} is a {elem.tag}, not a body "
                                      f"or a PhysicalOffsetFrame on one", option="--model", file=self.where)
        name = f"frame {elem.get('name')!r}"
        body, on = self.frame(elem, elem.findtext("socket_parent") or "", f"{name}'s parent", depth + 1)
        here = (_body_fixed_xyz(_vector(elem.findtext("orientation", "0 0 0"), self.where, f"{name}'s orientation",
                                        "--model")),
                _vector(elem.findtext("translation", "0 0 0"), self.where, f"{name}'s translation", "--model"))
        return body, _then(on, here)

    def joints(self) -> dict[str, _Joint]:
        """Every joint by its child body's name, from OpenSim 4's ``JointSet`` or OpenSim 3's bodies."""
        found: dict[str, _Joint] = {}
        for body in self.model.iter("Body"):  # OpenSim 3: the joint inside its child body
            holder = body.find("Joint")
            joint = None if holder is None else next(iter(holder), None)
            if joint is not None:
                found[str(body.get("name"))] = self._legacy(joint, str(body.get("name")))
        for joint in self.model.findall("JointSet/objects/*"):
            name = f"joint {joint.get('name')!r}"
            parent, in_parent = self.frame(joint, joint.findtext("socket_parent_frame") or "", f"{name}'s parent frame")
            child, in_child = self.frame(joint, joint.findtext("socket_child_frame") or "", f"{name}'s child frame")
            found[child] = _Joint(joint, parent, in_parent, in_child)
        return found

    def _legacy(self, joint: ET.Element, child: str) -> _Joint:
        name, where = f"joint {joint.get('name')!r}", self.where

        def placed(location: str, orientation: str) -> _Transform:
            return (_body_fixed_xyz(_vector(joint.findtext(orientation, "0 0 0"), where, f"{name}'s {orientation}",
                                            "--model")),
                    _vector(joint.findtext(location, "0 0 0"), where, f"{name}'s {location}", "--model"))

        parent = (joint.findtext("parent_body") or "").strip()
        return _Joint(joint, _GROUND if parent == "ground" else parent,
                      placed("location_in_parent", "orientation_in_parent"), placed("location", "orientation"))


def _in_ground(joints: dict[str, _Joint], body: str, where: str) -> _Transform:
    """The body's frame in the ground in the default pose, through the joints down from the ground."""
    chain: list[_Joint] = []
    while body != _GROUND:
        joint = joints.get(body)
        if joint is None or len(chain) > len(joints):
            raise TrajectoryFileError(f"{where}: body {body!r} hangs from no joint down from the ground",
                                      option="--model", file=where)
        chain.append(joint)
        body = joint.parent
    placed = _ONE
    for joint in reversed(chain):
        placed = _then(_then(_then(placed, joint.in_parent), _motion_at_zero(joint.elem, where)),
                       _inverse(joint.in_child))
    return placed


def segment_lengths(path: str | Path, side: str = "right") -> SegmentLengths:
    """The thigh, the shank and the ankle's height of an OpenSim model's leg, in its default pose.

    Every coordinate at 0 (module docstring). The leg's joints are found by their child bodies, ``femur_r``
    (the hip), ``tibia_r`` (the knee), ``talus_r`` (the ankle) and ``calcn_r`` (the subtalar joint) for the
    right side, ``femur_l`` ... for the left, whatever the joints are named; the knee must hang from the femur,
    the ankle from the tibia, the subtalar joint from the talus. A joint's centre is its child frame's origin
    in the default pose: the hip's is the femur's origin in OpenSim's gait models, the knee's is the joint's
    location in the femur plus its translation at 0 (the ``SimmSpline`` of ``knee_angle_r`` scaled by its
    ``MultiplierFunction`` in gait2392 and its descendants), the ankle's its location in the tibia.

    Parameters
    ----------
    path : str or Path
        The ``.osim`` file, OpenSim 4 (``JointSet``, frames) or OpenSim 3 (joints inside their bodies).
    side : {"right", "left"}, optional
        The leg.

    Returns
    -------
    SegmentLengths
        ``thigh_m``: the hip's centre to the knee's, ``shank_m``: the knee's centre to the ankle's,
        ``ankle_height_m``: the ankle's centre above the calcaneus's origin along the ground's Y (at the
        heel's underside in OpenSim's gait models); m.

    Raises
    ------
    TrajectoryFileError
        Not XML or no model, a leg body without a joint (named), a leg joint on another parent, a frame
        path that leads nowhere, a number that is not one, a joint type or function whose value at 0 is
        not read.
    """
    where = str(path)
    check_side(side, "--side")
    model = _Model(_parse(path, "--model"), where)
    joints = model.joints()
    femur, tibia, talus, calcn = (f"{b}_{side[0]}" for b in LEG_BODIES)
    for body, parent in ((femur, None), (tibia, femur), (talus, tibia), (calcn, talus)):
        if body not in joints:
            raise TrajectoryFileError(f"{where}: no joint has the body {body!r} as its child: not an OpenSim "
                                      f"model with a {side} leg ({', '.join((femur, tibia, talus, calcn))})",
                                      option="--model", file=where)
        if parent is not None and joints[body].parent != parent:
            raise TrajectoryFileError(f"{where}: the joint {joints[body].elem.get('name')!r} of {body!r} hangs "
                                      f"from {joints[body].parent!r}, not {parent!r}", option="--model", file=where)
    hip, knee, ankle = (_then(_in_ground(joints, b, where), joints[b].in_child)[1] for b in (femur, tibia, talus))
    heel = _in_ground(joints, calcn, where)[1]
    names = {b: joints[b].elem.get("name") for b in (femur, tibia, talus, calcn)}
    return SegmentLengths(
        thigh_m=float(np.linalg.norm(knee - hip)), shank_m=float(np.linalg.norm(ankle - knee)),
        ankle_height_m=float(ankle[1] - heel[1]),
        thigh_from=f"{where}: joint {names[femur]!r} ({femur}) to joint {names[tibia]!r} ({tibia}), centres",
        shank_from=f"{where}: joint {names[tibia]!r} ({tibia}) to joint {names[talus]!r} ({talus}), centres",
        ankle_height_from=f"{where}: joint {names[talus]!r} ({talus}) centre above the origin of {calcn} "
                          f"(through joint {names[calcn]!r}), ground Y")

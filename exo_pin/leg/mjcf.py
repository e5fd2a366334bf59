"""The leg for MuJoCo (MJCF), through MuJoCo's own URDF compiler: ``exo-pin urdf --format mjcf``.

:func:`urdf_to_mjcf` hands the URDF to MuJoCo (``MjModel.from_xml_string``: MuJoCo's URDF parser
and compiler, with the ``<mujoco><compiler .../></mujoco>`` extension element), saves the compiled
model as MJCF (``mj_saveLastXML``) and edits that MJCF in four ways, none of which changes the
rigid-body dynamics (``tests/test_mjcf.py``: ``mj_inverse`` against Pinocchio's RNEA to 1e-6 N m,
``mj_fullM`` against CRBA, the foot's pose against Pinocchio's forward kinematics):

1. **The massless links between coincident joints** (``hip_adduction_link``, ``hip_flexion_link``,
   ``knee_flexion_link``, ``ankle_dorsiflexion_link``). MuJoCo refuses a moving body without mass
   and inertia. Each such link, one moving joint above it and one below, is removed and its joint
   moves into the body below, ahead of that body's own joint, its anchor and axis expressed in that
   body's frame. MuJoCo allows several joints in one body and applies them in order, each about an
   axis that the joints before it have turned: the same chain of joint transforms, so the same
   forward kinematics and Jacobians; the link carried no mass and no inertia, so M, the bias
   forces and every inverse-dynamics torque are the same too. The identity is exact, not an
   approximation: no mass is invented. (So that MuJoCo compiles the URDF at all, those links carry
   a placeholder inertial during the compile; it leaves with the link.)
2. **Full precision.** MuJoCo's XML writer keeps six significant digits; every number that enters
   the dynamics (body poses, inertials, joint anchors, axes and ranges) is rewritten from the
   compiled ``MjModel`` (float64, shortest round-trip form).
3. **Armature.** MuJoCo's URDF importer ignores transmissions; ``armature`` (``dof_armature``) is
   the reflected rotor inertia that Pinocchio's ``model.armature`` holds
   (:func:`exo_pin.leg.model.read_armature`: ``drake:rotor_inertia`` times ``drake:gear_ratio`` squared).
4. **Frames.** A massless link on a fixed joint with nothing below it (``toe``, ``heel``) becomes a
   site of its parent, at the same pose (``fusestatic`` would drop it).

What the MJCF holds besides: the joints' ``actuatorfrcrange`` (the URDF's effort limit, +-), one
``motor`` per joint (gear 1, control in N m, ``ctrlrange`` the same +-effort), gravity
(0, 0, -9.81), visual geoms only (``contype`` and ``conaffinity`` 0, group 1: no contact, so
nothing changes ``mj_inverse``), ``inertiafromgeom="false"`` (inertia comes from the URDF's
inertials, as in Pinocchio). What it does not hold: **friction** (``damping`` and ``frictionloss``
are 0, the URDF's ``<dynamics>`` included): eqs 41-43 (Stribeck hump plus a tanh Coulomb term plus
viscous friction, with an actuator set's reducer friction) have no MuJoCo form. A joint's
``frictionloss`` is a soft dry-friction constraint whose torque, in ``mj_inverse`` as in a step,
follows the constraint's acceleration and ``solref``/``solimp`` rather than the tanh of the speed,
and has no hump; ``damping`` alone would be only the viscous part (at walking speeds less than
half of the friction torque). Apply :class:`exo_pin.leg.friction.StribeckFriction`'s torque through
``qfrc_applied`` to simulate it. Velocity limits and an actuator set's torque-speed envelope are
not in it either (MuJoCo has no joint velocity limit). The XML comment at the top of the file says
the same.
"""

from __future__ import annotations

import tempfile
import threading
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .._version import __version__
from ..errors import ExoPinError
from ..util.report import exact_number, exact_numbers
from .subject import DEFAULT_SUBJECT, Subject
from .template import render_urdf

__all__ = ["render_mjcf", "urdf_to_mjcf"]

_LOCK = threading.Lock()  # mj_saveLastXML writes MuJoCo's last model loaded from XML, a global
_MOVING = ("revolute", "continuous", "prismatic")
_PLACEHOLDER = {"mass": "1", "inertia": {"ixx": "1", "iyy": "1", "izz": "1", "ixy": "0", "ixz": "0", "iyz": "0"}}
_IDENTITY = (1.0, 0.0, 0.0, 0.0)


def render_mjcf(
    subject: Subject = DEFAULT_SUBJECT,
    coefficients: str | Path = "paper",
    armature: float | Sequence[float] | None = None,
    actuators=None,
) -> str:
    """The MJCF text of one subject's leg: :func:`~exo_pin.leg.template.render_urdf`, then :func:`urdf_to_mjcf`.

    Parameters
    ----------
    subject : Subject, optional
        Height and mass (SI).
    coefficients : str or Path, optional
        ``"paper"`` (default), ``"winter"``, ``"de_leva"`` or a YAML path.
    armature : float, sequence of float or None, optional
        Reflected rotor inertia override, kg m^2 (:func:`~exo_pin.leg.template.armature_argument`).
    actuators : ActuatorSet, optional
        The joints' drive trains (:mod:`exo_pin.leg.actuators`); None for the paper's leg. Their
        reflected inertia is written as armature; their reducer friction is not (see the module).

    Returns
    -------
    str
        MJCF that ``mujoco.MjModel.from_xml_string`` loads.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) What :func:`~exo_pin.leg.template.render_urdf` refuses.
    """
    urdf = render_urdf(subject, coefficients, armature, actuators)
    drives = "none (the paper's leg)" if actuators is None else actuators.name
    note = f"subject {subject}, coefficients {Path(str(coefficients)).stem}, actuators {drives}"
    return urdf_to_mjcf(urdf, note=note)


def urdf_to_mjcf(urdf: str, armature: float | ArrayLike | None = None, *, note: str = "") -> str:
    """Convert a URDF to MJCF with MuJoCo's URDF compiler and the exact edits of this module.

    Parameters
    ----------
    urdf : str
        The URDF text (one fixed root link, the robot's base).
    armature : float or array_like, optional
        Armature per joint in Pinocchio's joint order, kg m^2 (one value for all); default: the
        URDF's transmissions, as :func:`exo_pin.leg.model.load_urdf` reads them.
    note : str, optional
        A line for the file's header comment (what the model is).

    Returns
    -------
    str
        The MJCF text.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) A URDF that Pinocchio or MuJoCo cannot read, a massless link on a moving
        joint that is not between two moving joints, or a malformed armature.
    """
    import pinocchio as pin

    from .model import read_armature

    try:
        root = ET.fromstring(urdf)
        pmodel = pin.buildModelFromXML(urdf)
    except (ET.ParseError, RuntimeError, ValueError) as exc:
        raise ExoPinError(f"urdf: could not parse it: {' '.join(str(exc).split())}") from None
    names = [pmodel.names[i] for i in range(1, pmodel.njoints)]
    arm = read_armature(urdf, pmodel) if armature is None else np.broadcast_to(
        np.asarray(armature, dtype=float), (pmodel.nv,)).copy()
    if not np.all(np.isfinite(arm)) or np.any(arm < 0):
        raise ExoPinError(f"armature: must be finite and >= 0, got {arm!r}")
    joint_armature = {n: float(arm[pmodel.joints[pmodel.getJointId(n)].idx_v]) for n in names}

    merged, sites = _classify(root)
    effort = {j.get("name"): float(j.find("limit").get("effort", 0.0))
              for j in root.findall("joint") if j.find("limit") is not None}
    motors = {}
    for tr in root.iter("transmission"):
        joint, act = tr.find("joint"), tr.find("actuator")
        if joint is not None and act is not None and act.get("name"):
            motors[joint.get("name")] = act.get("name")

    with _LOCK:
        model, saved = _compile_urdf(_for_mujoco(root, merged))
        mjcf = ET.fromstring(saved)
        _full_precision(mjcf, model)
        _joint_attributes(mjcf, joint_armature, effort)
        for name in merged:  # top-down, the URDF's order: a merged body's joints move on with it
            _merge_into_child(mjcf, name)
        for name in sites:
            _site_for_body(mjcf, name)
        for joint in mjcf.iter("joint"):
            _tidy(joint)
        _finish(mjcf, names, effort, motors, merged, sites, note)
        ET.indent(mjcf, space="  ")
        text = ET.tostring(mjcf, encoding="unicode") + "\n"
        _check(text, names, merged)
    return text


# ---------------------------------------------------------------- the URDF side
def _massless(link: ET.Element) -> bool:
    inertial = link.find("inertial")
    if inertial is None:
        return True
    mass = inertial.find("mass")
    inertia = inertial.find("inertia")
    m = float(mass.get("value", 0.0)) if mass is not None else 0.0
    i = [float(inertia.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")] if inertia is not None else []
    return m == 0.0 and not any(i)


def _classify(root: ET.Element) -> tuple[list[str], list[str]]:
    """The massless links to merge into their child body, and those to write as sites (URDF order)."""
    joints = root.findall("joint")
    above = {j.find("child").get("link"): j for j in joints}
    below: dict[str, list[ET.Element]] = {}
    for j in joints:
        below.setdefault(j.find("parent").get("link"), []).append(j)
    merged, sites = [], []
    for link in root.findall("link"):
        name = link.get("name")
        parent_joint = above.get(name)
        if parent_joint is None or not _massless(link):
            continue
        kids = below.get(name, [])
        drawn = link.find("visual") is not None or link.find("collision") is not None
        if parent_joint.get("type") in _MOVING:
            if len(kids) != 1 or kids[0].get("type") not in _MOVING or drawn:
                raise ExoPinError(f"urdf: link {name!r} moves but has no mass; MuJoCo needs mass on a moving body and "
                                  "exo_pin only folds a massless link, without geometry, between two moving joints")
            merged.append(name)
        elif parent_joint.get("type") == "fixed" and not kids and not drawn:
            sites.append(name)
    return merged, sites


def _for_mujoco(root: ET.Element, merged: list[str]) -> str:
    """The URDF as MuJoCo's compiler gets it: the extension element, named geometry, no friction,
    a placeholder inertial on the links to merge."""
    import copy

    root = copy.deepcopy(root)
    for old in root.findall("mujoco"):
        root.remove(old)
    ext = ET.Element("mujoco")
    ET.SubElement(ext, "compiler", discardvisual="false", fusestatic="false", balanceinertia="false",
                  strippath="true", inertiafromgeom="false")
    root.insert(0, ext)
    for tr in root.findall("transmission"):  # MuJoCo ignores them; armature is written afterwards
        root.remove(tr)
    for joint in root.findall("joint"):
        for dyn in joint.findall("dynamics"):  # friction is not written (see the module)
            joint.remove(dyn)
    for link in root.findall("link"):
        name = link.get("name")
        for kind in ("visual", "collision"):
            for k, el in enumerate(link.findall(kind)):
                el.set("name", f"{name}_{kind}{k}")  # unique names: MuJoCo 3.2 warns on duplicates
        if name in merged:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "mass", value=_PLACEHOLDER["mass"])
            ET.SubElement(inertial, "inertia", **_PLACEHOLDER["inertia"])
    return ET.tostring(root, encoding="unicode")


def _compile_urdf(text: str) -> tuple[mujoco.MjModel, str]:
    """MuJoCo's compile of the URDF, and the MJCF that ``mj_saveLastXML`` writes of it."""
    try:
        model = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise ExoPinError(f"urdf: MuJoCo could not compile it: {' '.join(str(exc).split())}") from None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.xml"
        mujoco.mj_saveLastXML(str(path), model)
        return model, path.read_text(encoding="utf-8")


# ---------------------------------------------------------------- the MJCF side


def _floats(el: ET.Element, key: str, default: Sequence[float]) -> np.ndarray:
    text = el.get(key)
    return np.array(default if text is None else [float(x) for x in text.split()], dtype=float)


def _set(el: ET.Element, key: str, values, default: Sequence[float]) -> None:
    values = np.asarray(values, dtype=float)
    if np.array_equal(values, np.asarray(default, dtype=float)):
        el.attrib.pop(key, None)
    else:
        el.set(key, exact_numbers(values))


def _full_precision(mjcf: ET.Element, model: mujoco.MjModel) -> None:
    """Every body pose, inertial and joint anchor, axis and range from the compiled model (float64)."""
    for body in mjcf.find("worldbody").iter("body"):
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body.get("name"))
        _set(body, "pos", model.body_pos[i], (0, 0, 0))
        _set(body, "quat", model.body_quat[i], _IDENTITY)
        inertial = body.find("inertial")
        if inertial is not None:
            inertial.attrib.pop("fullinertia", None)
            inertial.set("pos", exact_numbers(model.body_ipos[i]))
            _set(inertial, "quat", model.body_iquat[i], _IDENTITY)
            inertial.set("mass", exact_number(model.body_mass[i]))
            inertial.set("diaginertia", exact_numbers(model.body_inertia[i]))
    for joint in mjcf.find("worldbody").iter("joint"):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint.get("name"))
        _set(joint, "pos", model.jnt_pos[j], (0, 0, 0))
        _set(joint, "axis", model.jnt_axis[j], (0, 0, 1))
        if model.jnt_limited[j]:
            joint.set("range", exact_numbers(model.jnt_range[j]))


def _joint_attributes(mjcf: ET.Element, armature: dict[str, float], effort: dict[str, float]) -> None:
    for joint in mjcf.find("worldbody").iter("joint"):
        name = joint.get("name")
        for key in ("damping", "frictionloss", "armature", "actuatorfrcrange", "actuatorfrclimited"):
            joint.attrib.pop(key, None)
        if armature.get(name, 0.0) > 0.0:
            joint.set("armature", exact_number(armature[name]))
        if effort.get(name, 0.0) > 0.0:
            joint.set("actuatorfrcrange", exact_numbers((-effort[name], effort[name])))


def _tidy(joint: ET.Element) -> None:
    """A joint's attributes in a readable order: name, pos, axis, range, then the rest."""
    first = ("name", "type", "pos", "axis", "range", "armature", "actuatorfrcrange")
    items = sorted(joint.attrib.items(), key=lambda kv: first.index(kv[0]) if kv[0] in first else len(first))
    joint.attrib.clear()
    joint.attrib.update(items)


def _find_body(mjcf: ET.Element, name: str) -> tuple[ET.Element, ET.Element]:
    """The body called ``name`` and its parent element."""
    for parent in mjcf.find("worldbody").iter():
        for child in parent:
            if child.tag == "body" and child.get("name") == name:
                return child, parent
    raise RuntimeError(f"mjcf: MuJoCo's compile lost the body {name!r}")


def _rotate(quat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=float), np.asarray(quat, dtype=float))
    return out


def _merge_into_child(mjcf: ET.Element, name: str) -> None:
    """Remove the massless body ``name``; its joints go, in order, ahead of its one child's."""
    body, parent = _find_body(mjcf, name)
    kids = body.findall("body")
    joints = body.findall("joint")
    if len(kids) != 1 or any(el.tag not in ("inertial", "joint", "body") for el in body):
        raise RuntimeError(f"mjcf: body {name!r} is not a massless link between two joints")
    child = kids[0]
    p_l, q_l = _floats(body, "pos", (0, 0, 0)), _floats(body, "quat", _IDENTITY)
    p_c, q_c = _floats(child, "pos", (0, 0, 0)), _floats(child, "quat", _IDENTITY)
    q_c_inv = np.zeros(4)
    mujoco.mju_negQuat(q_c_inv, q_c)
    # The child's frame at q = 0 is the link's frame times (p_c, q_c): a joint's anchor and axis,
    # fixed in the link's frame, are in the child's frame q_c^-1 (x - p_c) and q_c^-1 axis.
    for joint in joints:
        _set(joint, "pos", _rotate(q_c_inv, _floats(joint, "pos", (0, 0, 0)) - p_c), (0, 0, 0))
        _set(joint, "axis", _rotate(q_c_inv, _floats(joint, "axis", (0, 0, 1))), (0, 0, 1))
    first = next((k for k, el in enumerate(child) if el.tag == "joint"),
                 next((k + 1 for k, el in enumerate(child) if el.tag == "inertial"), 0))
    for k, joint in enumerate(joints):
        child.insert(first + k, joint)
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, q_l, q_c)
    _set(child, "pos", p_l + _rotate(q_l, p_c), (0, 0, 0))
    _set(child, "quat", q, _IDENTITY)
    index = list(parent).index(body)
    parent.remove(body)
    parent.insert(index, child)


def _site_for_body(mjcf: ET.Element, name: str) -> None:
    body, parent = _find_body(mjcf, name)
    if len(body):
        raise RuntimeError(f"mjcf: body {name!r} is not an empty frame")
    site = ET.Element("site", name=name)
    for key in ("pos", "quat"):
        if body.get(key) is not None:
            site.set(key, body.get(key))
    index = list(parent).index(body)
    parent.remove(body)
    parent.insert(index, site)


def _finish(mjcf: ET.Element, names: list[str], effort: dict[str, float], motors: dict[str, str],
            merged: list[str], sites: list[str], note: str) -> None:
    """Compiler and option, visual-only geoms, the motors and the header comment."""
    compiler = mjcf.find("compiler")
    if compiler is None:
        compiler = ET.Element("compiler")
        mjcf.insert(0, compiler)
    compiler.set("angle", "radian")
    compiler.set("inertiafromgeom", "false")
    for old in mjcf.findall("option"):
        mjcf.remove(old)
    option = ET.Element("option", gravity="0 0 -9.81")
    mjcf.insert(list(mjcf).index(compiler) + 1, option)
    for geom in mjcf.iter("geom"):
        geom.set("contype", "0")
        geom.set("conaffinity", "0")
    for old in mjcf.findall("actuator"):
        mjcf.remove(old)
    actuator = ET.SubElement(mjcf, "actuator")
    for name in names:
        if effort.get(name, 0.0) > 0.0:
            ET.SubElement(actuator, "motor", name=motors.get(name, f"{name}_motor"), joint=name,
                          ctrlrange=exact_numbers((-effort[name], effort[name])))
    mjcf.insert(0, ET.Comment(_header(note, merged, sites)))


def _header(note: str, merged: list[str], sites: list[str]) -> str:
    lines = [
        f"exo_pin {__version__}: {note}" if note else f"exo_pin {__version__}",
        f"Written by exo_pin.leg.mjcf from the URDF through MuJoCo {mujoco.__version__}'s URDF compiler: the URDF's",
        "kinematics, inertias, joint names, ranges and effort limits; the base fixed; gravity 0 0 -9.81.",
        "Edits after MuJoCo's compile, none of which changes the rigid-body dynamics:",
    ]
    if merged:
        lines.append(f"  the massless links {', '.join(merged[:2])},")
        lines.append(f"  {', '.join(merged[2:])} are gone: each one's joint sits in the body below," if merged[2:]
                     else "  are gone: each one's joint sits in the body below,")
        lines.append("  ahead of that body's joint (MuJoCo applies a body's joints in order);")
    lines.append("  every number of the bodies, inertials and joints at full double precision;")
    lines.append("  armature = the transmissions' reflected rotor inertia (rotor_inertia gear_ratio^2),")
    lines.append("  which MuJoCo's URDF importer ignores;")
    if sites:
        lines.append(f"  the fixed massless frames {', '.join(sites)} are sites.")
    lines += [
        "Written: armature; actuatorfrcrange = +-effort; one motor per joint (gear 1, ctrl in N m, ctrlrange",
        "+-effort); visual geoms only (contype 0, conaffinity 0: no contact).",
        "Not written: friction (damping 0, frictionloss 0, the URDF's <dynamics> included): exo_pin's joint",
        "friction (eqs 41-43: Stribeck, tanh Coulomb and viscous terms, plus an actuator set's reducer",
        "friction) has no MuJoCo form: frictionloss is a soft dry-friction constraint whose torque follows",
        "the constraint's acceleration and solref/solimp, not the tanh of the speed, and damping alone would",
        "be only the viscous part. Apply exo_pin.leg.friction's torque through qfrc_applied to simulate it.",
        "Not written either: velocity limits (MuJoCo has none), an actuator set's torque-speed envelope.",
    ]
    return "\n  " + "\n  ".join(lines) + "\n"


def _check(text: str, names: list[str], merged: list[str]) -> None:
    """The written MJCF compiles, with Pinocchio's joints and none of the merged links."""
    model = mujoco.MjModel.from_xml_string(text)
    got = [model.joint(j).name for j in range(model.njnt)]
    if sorted(got) != sorted(names) or model.nv != len(names):
        raise RuntimeError(f"mjcf: the MJCF's joints {got} are not the URDF's {names}")
    left = [n for n in merged if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) >= 0]
    if left:
        raise RuntimeError(f"mjcf: the massless bodies {left} are still in the MJCF")

"""Loading URDFs into Pinocchio: the subject's leg, or any other robot, by one path.

A :class:`Robot` bundles the constant parts (``pin.Model``, visual and collision
``pin.GeometryModel`` for meshcat, the URDF text, joint friction and, for the leg, the subject
and its anthropometry). Algorithms run on a ``pin.Data`` that each caller owns
(:meth:`Robot.create_data`), as in Pinocchio.

Armature (reflected rotor inertia) has no URDF element; the template writes it as
ros_control transmissions carrying Drake's ``drake:rotor_inertia`` and ``drake:gear_ratio``
tags, and :func:`load_urdf` reads it back into ``model.armature`` (armature =
rotor_inertia * gear_ratio^2). Pinocchio's CRBA, RNEA and ABA then include it.

Table 1's hip (adduction, then flexion, then rotation about the thigh) is a gimbal: at
+-90 deg of hip flexion the axes of joints 1 and 3 coincide and, without armature, M is
singular. :func:`hip_singularity_margin` measures the distance and
:func:`warn_near_singularity` warns when a motion passes close.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, SingularityWarning
from ..util.arguments import of_type
from ..util.resources import JOINT_NAMES
from .actuators import ActuatorSet, load_actuators
from .anthropometry import Anthropometry, compute_anthropometry, resolve_coefficients
from .friction import StribeckFriction, leg_friction
from .subject import DEFAULT_SUBJECT, Subject
from .template import render_urdf

__all__ = [
    "Robot",
    "load_urdf",
    "load_subject",
    "load_example_robot",
    "example_robot_urdf",
    "read_armature",
    "hip_singularity_margin",
    "warn_near_singularity",
    "HIP_FLEXION_INDEX",
]

HIP_FLEXION_INDEX = JOINT_NAMES.index("hip_flexion")
DRAKE_NS = "http://drake.mit.edu"


@dataclass(frozen=True, eq=False)
class Robot:
    """A robot loaded from URDF.

    Parameters
    ----------
    model : pin.Model
        Pinocchio model (fixed base), armature set from the URDF's transmissions.
    visual_model : pin.GeometryModel or None
        Visual geometry for meshcat (``None`` if loaded without geometry).
    collision_model : pin.GeometryModel or None
        Collision geometry (``None`` if loaded without geometry).
    urdf : str
        The URDF text.
    friction : StribeckFriction, optional
        Joint friction (eqs 41-43), or ``None`` for a frictionless robot.
    subject : Subject, optional
        The subject of a leg model, else ``None``.
    anthropometry : Anthropometry, optional
        The leg's segment parameters, else ``None``.
    actuators : ActuatorSet, optional
        The joints' drive trains (:mod:`exo_pin.leg.actuators`; their reflected inertia is in the
        model's armature, their reducer friction in ``friction``); ``None`` for the paper's leg.
    """

    model: pin.Model
    visual_model: pin.GeometryModel | None
    collision_model: pin.GeometryModel | None
    urdf: str
    friction: StribeckFriction | None = None
    subject: Subject | None = None
    anthropometry: Anthropometry | None = None
    actuators: ActuatorSet | None = None

    def create_data(self) -> pin.Data:
        """A fresh ``pin.Data``: one per controller, simulator or thread."""
        return self.model.createData()

    @property
    def nq(self) -> int:
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        return int(self.model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints, in configuration order."""
        return tuple(self.model.names[i] for i in range(1, self.model.njoints))

    @property
    def is_exo_leg(self) -> bool:
        """Whether this is the exo_pin leg (its seven joints, in Table 1's order)."""
        return self.joint_names == JOINT_NAMES

    @property
    def armature(self) -> NDArray[np.float64]:
        """Reflected rotor inertia per velocity coordinate, kg m^2 (a copy)."""
        return np.array(self.model.armature, dtype=float)

    @property
    def position_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper joint limits, rad."""
        return np.array(self.model.lowerPositionLimit), np.array(self.model.upperPositionLimit)

    def neutral(self) -> NDArray[np.float64]:
        """The zero pose (upright standing for the leg)."""
        return np.array(pin.neutral(self.model))

    def random_configuration(self, rng: np.random.Generator) -> NDArray[np.float64]:
        """A configuration drawn uniformly within the joint limits."""
        lo, hi = self.position_limits
        return rng.uniform(lo, hi)


def _read_text(source: str | Path) -> str:
    text = str(source)
    if text.lstrip().startswith("<"):
        return text
    path = Path(text)
    if not path.is_file():
        raise ExoPinError(f"urdf: no such file {text!r}")
    return path.read_text(encoding="utf-8")


def read_armature(urdf: str, model: pin.Model) -> NDArray[np.float64]:
    """Armature per velocity coordinate from a URDF's transmissions (zero where none).

    Reads ``<transmission>`` elements whose ``<actuator>`` carries ``drake:rotor_inertia``
    (and optionally ``drake:gear_ratio``, default 1): armature = rotor_inertia * ratio^2.

    Parameters
    ----------
    urdf : str
        The URDF text.
    model : pin.Model
        The model built from it (joint names and velocity indices).

    Returns
    -------
    ndarray, shape (nv,)
        kg m^2.
    """
    armature = np.zeros(model.nv)
    root = ET.fromstring(urdf)
    for tr in root.iter("transmission"):
        joint = tr.find("joint")
        actuator = tr.find("actuator")
        if joint is None or actuator is None or not model.existJointName(joint.get("name", "")):
            continue
        rotor = actuator.find(f"{{{DRAKE_NS}}}rotor_inertia")
        if rotor is None:
            continue
        ratio = actuator.find(f"{{{DRAKE_NS}}}gear_ratio")
        n = float(ratio.get("value")) if ratio is not None else 1.0
        jid = model.getJointId(joint.get("name"))
        idx, nv = model.joints[jid].idx_v, model.joints[jid].nv
        armature[idx:idx + nv] = float(rotor.get("value")) * n * n
    return armature


def load_urdf(
    source: str | Path,
    *,
    package_dirs: Sequence[str | Path] = (),
    armature: float | ArrayLike | None = None,
    friction: StribeckFriction | None = None,
    geometry: bool = True,
) -> Robot:
    """Load any URDF (text or path) into Pinocchio with a fixed base.

    Parameters
    ----------
    source : str or Path
        URDF text, or the path of a URDF file.
    package_dirs : sequence of str or Path, optional
        Where ``package://`` mesh URIs resolve.
    armature : float or array_like, optional
        Override of the armature read from the transmissions: one value for every joint or
        one per velocity coordinate, kg m^2.
    friction : StribeckFriction, optional
        Joint friction to attach, one entry per velocity coordinate.
    geometry : bool, optional
        Also build the visual and collision models (meshes are loaded).

    Returns
    -------
    Robot
        Without subject or anthropometry.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) Missing file, malformed URDF, or parameters of the wrong size or sign.

    Examples
    --------
    Any URDF, from its text or its file; here the leg's, written to a temporary directory:

    >>> import pathlib, tempfile
    >>> from exo_pin.leg.model import load_urdf
    >>> from exo_pin.leg.template import render_urdf
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp) / "leg.urdf"
    ...     _ = path.write_text(render_urdf())
    ...     robot = load_urdf(path, geometry=False)
    >>> robot.nq, robot.nv, robot.subject is None
    (7, 7, True)
    >>> robot.armature.round(4).tolist()  # read back from the URDF's transmissions
    [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
    >>> load_urdf(robot.urdf, armature=0.0, geometry=False).armature.tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    urdf = _read_text(source)
    try:
        model = pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as exc:
        raise ExoPinError(f"urdf: Pinocchio could not parse it: {exc}") from None
    model.armature = read_armature(urdf, model)
    if armature is not None:
        arm = np.broadcast_to(np.asarray(armature, dtype=float), (model.nv,)).copy()
        if not np.all(np.isfinite(arm)) or np.any(arm < 0):
            raise ExoPinError(f"armature: must be finite and >= 0, got {arm!r}")
        model.armature = arm
    if friction is not None and friction.n != model.nv:
        raise ExoPinError(f"friction: has {friction.n} joints, the model has {model.nv}")
    visual = collision = None
    if geometry:
        dirs = [str(p) for p in package_dirs]
        visual = pin.buildGeomFromUrdfString(model, urdf, pin.GeometryType.VISUAL, package_dirs=dirs)
        collision = pin.buildGeomFromUrdfString(model, urdf, pin.GeometryType.COLLISION, package_dirs=dirs)
    return Robot(model, visual, collision, urdf, friction)


def load_subject(
    subject: Subject = DEFAULT_SUBJECT,
    coefficients: str | Path = "paper",
    *,
    armature: float | Sequence[float] | None = None,
    friction: StribeckFriction | None | str = "leg",
    geometry: bool = True,
    actuators: str | Path | ActuatorSet | None = None,
) -> Robot:
    """The subject's leg: render the xacro template, load it, attach friction.

    Parameters
    ----------
    subject : Subject, optional
        Height and mass (SI); the default is 70 in / 170 lb.
    coefficients : str or Path, optional
        Anthropometric coefficient set (``paper``, ``winter``, ``de_leva`` or a path).
    armature : float or sequence of float, optional
        Reflected rotor inertia, kg m^2: ``None`` for ``leg.yaml``'s defaults (0.01 on every
        joint), one value, or seven. It is written into the URDF.
    friction : {"leg"}, StribeckFriction or None, optional
        ``"leg"`` for the documented per-joint friction (:func:`~exo_pin.leg.friction.leg_friction`),
        ``None`` for none, or a :class:`~exo_pin.leg.friction.StribeckFriction`.
    geometry : bool, optional
        Also build visual and collision geometry.
    actuators : {"none", "default"}, path, ActuatorSet or None, optional
        The joints' drive trains (:func:`~exo_pin.leg.actuators.load_actuators`): their reflected
        inertia replaces ``leg.yaml``'s armature and their reducer friction adds to ``friction``
        (default None, the paper's leg). Not with ``armature``.

    Returns
    -------
    Robot
        With its subject and anthropometry.

    Raises
    ------
    ExoPinError
        (a ``ValueError``) ``subject`` not a :class:`~exo_pin.leg.subject.Subject`; a malformed
        coefficient set, armature, friction or actuator set; both ``armature`` and ``actuators``.

    Examples
    --------
    A subject's leg from height and weight (``geometry=False``: no meshes, for computing only):

    >>> from exo_pin.leg.model import load_subject
    >>> from exo_pin.leg.subject import Subject
    >>> robot = load_subject(Subject(height_m=1.78, mass_kg=77.0), geometry=False)
    >>> robot.nq, robot.nv
    (7, 7)
    >>> robot.joint_names
    ('hip_adduction', 'hip_flexion', 'hip_rotation', 'knee_flexion', 'knee_rotation', 'ankle_dorsiflexion',
     'ankle_inversion')
    >>> round(robot.anthropometry.thigh.mass, 2), robot.friction is not None
    (7.25, True)
    """
    of_type("subject", subject, Subject, "a Subject (exo_pin.Subject(height_m=..., mass_kg=...))")
    drives = load_actuators(actuators)
    if drives is not None and armature is not None:
        raise ExoPinError("armature: give armature or actuators, not both (an actuator set carries its reflected inertia)")
    coefficients = resolve_coefficients(coefficients)  # validated; numbers where YAML had strings
    anthropometry = compute_anthropometry(subject, coefficients)  # segments checked before the URDF
    urdf = render_urdf(subject, coefficients, armature, drives)
    fr = leg_friction() if isinstance(friction, str) and friction == "leg" else friction
    if isinstance(fr, str):
        raise ExoPinError(f"friction: expected 'leg', None or StribeckFriction, got {friction!r}")
    if drives is not None:
        fr = drives.with_joint_friction(fr)
    robot = load_urdf(urdf, friction=fr, geometry=geometry)
    return Robot(
        robot.model, robot.visual_model, robot.collision_model, urdf, fr,
        subject=subject, anthropometry=anthropometry, actuators=drives,
    )


def example_robot_urdf(name: str) -> tuple[Path, list[Path]]:
    """The URDF file and package directories of a robot from example-robot-data.

    Parameters
    ----------
    name : str
        The robot's name in example-robot-data (``panda``, ``ur5``, ...).

    Returns
    -------
    urdf : Path
        The URDF file.
    package_dirs : list of Path
        Where its ``package://`` URIs resolve.

    Raises
    ------
    ExoPinError
        An unknown robot, or one without a URDF.
    """
    from example_robot_data import getModelPath
    from example_robot_data.robots_loader import ROBOTS

    if name not in ROBOTS:
        raise ExoPinError(f"name: unknown example robot {name!r}; known: {', '.join(sorted(ROBOTS))}")
    loader = ROBOTS[name]
    if not loader.urdf_filename:
        raise ExoPinError(f"name: example robot {name!r} has no URDF")
    rel = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
    model_path = Path(loader.model_path or getModelPath(str(rel)))
    return (model_path / rel).resolve(), [(model_path / "../..").resolve(), model_path.resolve()]


def load_example_robot(name: str = "panda", *, geometry: bool = True, **kwargs) -> Robot:
    """Load a robot of example-robot-data (e.g. the Panda) through :func:`load_urdf`.

    Parameters
    ----------
    name : str, optional
        The robot's name in example-robot-data.
    geometry : bool, optional
        Also build visual and collision geometry.
    **kwargs
        Passed to :func:`load_urdf` (``armature``, ``friction``).

    Returns
    -------
    Robot

    Raises
    ------
    ExoPinError
        An unknown robot, or one without a URDF.
    """
    path, package_dirs = example_robot_urdf(name)
    return load_urdf(path, package_dirs=package_dirs, geometry=geometry, **kwargs)


def hip_singularity_margin(q: ArrayLike) -> NDArray[np.float64]:
    """Angular distance (rad) of hip flexion from the gimbal singularity at +-90 deg.

    Parameters
    ----------
    q : array_like, shape (7,) or (..., 7)
        One configuration or a trajectory of the leg, rad.

    Returns
    -------
    ndarray, shape q.shape[:-1]
        rad, in [0, pi/2].
    """
    q2 = np.asarray(q, dtype=float)[..., HIP_FLEXION_INDEX]
    return np.abs(np.abs(np.remainder(q2 + math.pi, 2 * math.pi) - math.pi) - math.pi / 2)


def warn_near_singularity(q: ArrayLike, threshold_deg: float = 5.0, what: str = "motion") -> bool:
    """Warn (:class:`SingularityWarning`) if any configuration is within ``threshold_deg`` of it.

    Near the singularity joints 1 and 3 nearly share an axis: their torques are large and
    ill-conditioned and only the armature keeps M invertible.

    Parameters
    ----------
    q : array_like, shape (7,) or (n, 7)
        One configuration or a trajectory of the leg, rad.
    threshold_deg : float, optional
        How close counts as near, deg.
    what : str, optional
        What the warning calls the configurations.

    Returns
    -------
    bool
        Whether it warned.

    Warns
    -----
    SingularityWarning
        When any configuration is within ``threshold_deg`` of the singularity.
    """
    margin = hip_singularity_margin(np.atleast_2d(q))
    closest = float(np.degrees(margin.min()))
    if closest < threshold_deg:
        n = int(np.count_nonzero(np.degrees(margin) < threshold_deg))
        warnings.warn(
            f"{what} comes within {closest:.2f} deg of the hip gimbal singularity (hip flexion +-90 deg, "
            f"joints 1 and 3 aligned) at {n} of {margin.size} samples",
            SingularityWarning,
            stacklevel=2,
        )
        return True
    return False

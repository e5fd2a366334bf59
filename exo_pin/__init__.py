"""exo_pin: subject-parametric lower-limb exoskeleton models on URDF and Pinocchio.

The pipeline, one module per stage: subject (:mod:`exo_pin.subject`) -> anthropometry
(:mod:`exo_pin.anthropometry`, paper eqs 15-35) -> URDF (:mod:`exo_pin.template`, the xacro
template in ``urdf/``) -> Pinocchio model (:mod:`exo_pin.model`) -> dynamics
(:mod:`exo_pin.dynamics`, eqs 36-40) with joint friction (:mod:`exo_pin.friction`, eqs 41-43).

Glossary (Pinocchio's names, the paper's symbols):
    q, v, a   joint positions (rad), velocities (rad/s), accelerations (rad/s^2): theta, theta-dot, theta-ddot
    tau       joint torques, N m
    M         joint-space inertia matrix M(theta), including actuator armature
    nle       V(theta, theta-dot) + G(theta): Coriolis/centrifugal plus gravity torques
    g, G      generalised gravity torques G(theta)
    armature  reflected rotor inertia added to M's diagonal, kg m^2

Example:
    >>> import numpy as np, exo_pin
    >>> robot = exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170))
    >>> data = robot.create_data()
    >>> M = exo_pin.dynamics.mass_matrix(robot.model, data, robot.neutral())
    >>> bool(np.all(np.linalg.eigvalsh(M) > 0))
    True
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("exo_pin")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from . import dynamics  # noqa: E402
from .anthropometry import Anthropometry, CoefficientSet, Segment, compute_anthropometry  # noqa: E402
from .friction import StribeckFriction, leg_friction, paper_demo_friction  # noqa: E402
from .model import Robot, SingularityWarning, load_example_robot, load_subject, load_urdf  # noqa: E402
from .resources import COEFFICIENT_SETS, JOINT_NAMES  # noqa: E402
from .subject import DEFAULT_SUBJECT, Subject  # noqa: E402
from .template import render_urdf  # noqa: E402

__all__ = [
    "__version__",
    "dynamics",
    "Anthropometry",
    "CoefficientSet",
    "Segment",
    "compute_anthropometry",
    "StribeckFriction",
    "leg_friction",
    "paper_demo_friction",
    "Robot",
    "SingularityWarning",
    "load_example_robot",
    "load_subject",
    "load_urdf",
    "COEFFICIENT_SETS",
    "JOINT_NAMES",
    "DEFAULT_SUBJECT",
    "Subject",
    "render_urdf",
]

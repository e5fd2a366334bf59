"""exo_pin: subject-parametric lower-limb exoskeleton models on URDF and Pinocchio.

The package face loads nothing until a name is used (module ``__getattr__``): ``import
exo_pin.features`` or ``exo_pin.errors`` does not import Pinocchio, xacro or torch.

The pipeline is the tree: the leg (:mod:`exo_pin.leg`: subject, anthropometry eqs 15-35, the URDF
template, the Pinocchio model, dynamics eqs 36-40, friction eqs 41-43) -> motions (:mod:`exo_pin.motion`) ->
networks (:mod:`exo_pin.networks`) and stability (:mod:`exo_pin.stability`) -> controllers
(:mod:`exo_pin.controllers`) -> the closed loop (:mod:`exo_pin.sim`) -> data sets (:mod:`exo_pin.dataset`)
-> training (:mod:`exo_pin.training`) -> studies (:mod:`exo_pin.studies`) -> the command line
(:mod:`exo_pin.cli`); the plumbing is :mod:`exo_pin.util`. Beside them sit the vocabulary every stage
shares: :mod:`exo_pin.errors`, :mod:`exo_pin.features` (the network's input layout),
:mod:`exo_pin.paper` (the paper's constants) and :mod:`exo_pin.sampling` (the control loop's setting).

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
    >>> M = exo_pin.leg.dynamics.mass_matrix(robot.model, data, robot.neutral())
    >>> bool(np.all(np.linalg.eigvalsh(M) > 0))
    True
"""

from __future__ import annotations

from ._version import __version__
from .util.faces import lazy_face

_NAMES = {
    "Anthropometry": "leg.anthropometry", "CoefficientSet": "leg.anthropometry", "Segment": "leg.anthropometry",
    "compute_anthropometry": "leg.anthropometry",
    "StribeckFriction": "leg.friction", "leg_friction": "leg.friction", "paper_demo_friction": "leg.friction",
    "Robot": "leg.model", "load_example_robot": "leg.model", "load_subject": "leg.model", "load_urdf": "leg.model",
    "SingularityWarning": "errors", "ExoPinError": "errors", "ExoPinWarning": "errors",
    "COEFFICIENT_SETS": "util.resources", "JOINT_NAMES": "util.resources",
    "DEFAULT_SUBJECT": "leg.subject", "Subject": "leg.subject",
    "render_urdf": "leg.template", "render_mjcf": "leg.mjcf",
}
"""The names the package face offers, by the module that defines them."""
_SUBPACKAGES = ("cli", "controllers", "dataset", "errors", "features", "leg", "motion", "networks", "paper", "sampling",
                "sim", "stability", "stance", "studies", "training", "util")

__all__ = ["__version__", *_NAMES, *_SUBPACKAGES]
__getattr__, __dir__ = lazy_face(__name__, _NAMES, _SUBPACKAGES, globals())

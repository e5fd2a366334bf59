"""The leg: a subject's height and weight to a Pinocchio model and its dynamics.

subject (:mod:`~exo_pin.leg.subject`) -> anthropometry (:mod:`~exo_pin.leg.anthropometry`, paper eqs 15-35)
-> URDF (:mod:`~exo_pin.leg.template`, the xacro template in ``urdf/``; MJCF for MuJoCo,
:mod:`~exo_pin.leg.mjcf`; an OpenSim model, :mod:`~exo_pin.leg.opensim_model`)
-> the robot (:mod:`~exo_pin.leg.model`) with its drive trains
(:mod:`~exo_pin.leg.actuators`) -> M, V, G (:mod:`~exo_pin.leg.dynamics`, eqs 36-40) and joint friction
(:mod:`~exo_pin.leg.friction`, eqs 41-43; compiled once for every loop in :mod:`~exo_pin.leg.friction_kernels`);
the leg under external loads and on a moving pelvis (:mod:`~exo_pin.leg.loads`, beyond the paper: the stance leg).
"""

from __future__ import annotations

from ..util.faces import lazy_face

_NAMES = {
    "Wrench": "loads", "BaseMotion": "loads", "MovingBase": "loads", "joint_forces": "loads",
    "loaded_inverse_dynamics": "loads", "loaded_forward_dynamics": "loads",
    "Subject": "subject", "DEFAULT_SUBJECT": "subject", "DEFAULT_HEIGHT_IN": "subject",
    "DEFAULT_WEIGHT_LB": "subject", "HELD_OUT_SUBJECTS": "subject", "INCH": "subject", "POUND": "subject",
    "validity_range": "subject", "Coefficient": "anthropometry", "SegmentCoefficients": "anthropometry",
    "CoefficientSet": "anthropometry", "Segment": "anthropometry", "Anthropometry": "anthropometry",
    "compute_anthropometry": "anthropometry",
    "with_lengths": "anthropometry", "SEGMENT_NAMES": "anthropometry", "render_urdf": "template",
    "run_xacro": "template", "subject_mappings": "template", "armature_argument": "template", "render_mjcf": "mjcf",
    "urdf_to_mjcf": "mjcf",
    "render_osim": "opensim_model", "model_to_osim": "opensim_model",
    "Robot": "model", "load_urdf": "model", "load_subject": "model",
    "load_example_robot": "model", "example_robot_urdf": "model", "read_armature": "model",
    "hip_singularity_margin": "model", "warn_near_singularity": "model", "HIP_FLEXION_INDEX": "model",
    "StribeckFriction": "friction", "leg_friction": "friction", "paper_demo_friction": "friction",
    "plot_figure4": "friction", "Drive": "actuators", "ActuatorSet": "actuators", "load_actuators": "actuators",
    "ACTUATOR_SETS": "actuators", "paper_armature": "actuators", "DRIVE_FIELDS": "actuators",
    "FIELD_LIMITS": "actuators", "MAX_REFLECTED_INERTIA": "actuators", "ACTUATOR_MAX_BYTES": "actuators",
    "mass_matrix": "dynamics", "nonlinear_effects": "dynamics", "coriolis_centrifugal": "dynamics",
    "gravity": "dynamics", "inverse_dynamics": "dynamics", "forward_dynamics": "dynamics",
    "kinetic_energy": "dynamics", "potential_energy": "dynamics", "min_mass_eigenvalue": "dynamics",
}
"""The public names, by the module that defines them."""
_MODULES = ('actuators', 'anthropometry', 'dynamics', 'friction', 'friction_kernels', 'loads', 'mjcf', 'model',
            'opensim_model', 'subject', 'template')

__all__ = [*_NAMES, *_MODULES]
__getattr__, __dir__ = lazy_face(__name__, _NAMES, _MODULES, globals())

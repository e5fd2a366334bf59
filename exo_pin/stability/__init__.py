"""Stability of the joint loops: continuous and sampled PD (:mod:`~exo_pin.stability.continuous`, the
paper's section 5 and its report) and the digital loop with delay and an estimated velocity
(:mod:`~exo_pin.stability.digital`, python-control).
"""

from __future__ import annotations

from ..util.faces import lazy_face

_NAMES = {
    "routh_table": "continuous", "continuous_loop": "continuous", "continuous_poles": "continuous",
    "sampled_loop": "continuous", "sampled_spectral_radius": "continuous", "min_stable_rate": "continuous",
    "UNLIMITED_SPAN_RAD": "continuous", "sampling_box": "continuous", "inertia_range": "continuous",
    "stability_report": "continuous", "check_control_rate": "continuous", "digital_joint_loop": "digital",
    "digital_poles": "digital", "digital_margins": "digital", "digital_min_stable_rate": "digital",
}
"""The public names, by the module that defines them."""
_MODULES = ('continuous', 'digital')

__all__ = [*_NAMES, *_MODULES]
__getattr__, __dir__ = lazy_face(__name__, _NAMES, _MODULES, globals())

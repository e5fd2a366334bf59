"""The stance leg (beyond the paper): a gait trial's joint moments from its motion, its ground reaction and its
pelvis's motion (:mod:`~exo_pin.stance.moments`), on disk (:mod:`~exo_pin.stance.outputs`), against normative
bands (:mod:`~exo_pin.stance.normative`) and against the drives (:mod:`~exo_pin.stance.envelope`); the trial's load on
a simulated plant (:mod:`~exo_pin.stance.load`).

>>> from exo_pin.stance import trial_moments, write_moments
"""

from __future__ import annotations

from ..util.faces import lazy_face

_NAMES = {
    "TrialMoments": "moments", "trial_moments": "moments", "STANCE_THRESHOLD_N": "moments",
    "GENERIC_HIP_OFFSET_M": "moments", "generic_hip_offset": "moments", "write_moments": "outputs",
    "moments_csv": "outputs", "NormativeBand": "normative", "normative_bands": "normative", "gait_cycles": "normative",
    "band_share": "normative", "DriveDemand": "envelope", "drive_demand": "envelope", "reference_demand": "envelope",
    "plot_drive_demand": "envelope", "trial_load": "moments", "StanceLoad": "load", "SampledLoad": "load",
}
"""The public names, by the module that defines them."""
_MODULES = ("envelope", "load", "moments", "normative", "outputs")

__all__ = [*_NAMES, *_MODULES]
__getattr__, __dir__ = lazy_face(__name__, _NAMES, _MODULES, globals())

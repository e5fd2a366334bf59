"""The closed loop: a controller and a plant stepped in time, and what a run leaves.

The plant (:mod:`~exo_pin.sim.plant`, its compiled steps in :mod:`~exo_pin.sim.plant_kernels`), the
simulator (:func:`~exo_pin.sim.simulator.simulate`) with the digital loop's firmware
(:mod:`~exo_pin.sim.firmware`), a run's record (:class:`~exo_pin.sim.results.SimResult`), and many robots
at once: one Pinocchio model of K robots (:mod:`~exo_pin.sim.stack`) stepped in lockstep
(:mod:`~exo_pin.sim.lockstep`), the data set's label generator.
"""

from __future__ import annotations

from ..util.faces import lazy_face

_NAMES = {
    "Plant": "plant", "mismatched_model": "plant", "simulate": "simulator", "SCHEMES": "simulator",
    "PROGRESS_TICKS": "simulator", "MAX_SUBSTEPS": "simulator", "MAX_PLANT_STEPS": "simulator", "SimResult": "results",
    "bytes_per_tick": "results", "check_run": "results", "RUN_FILES": "results", "TIME_FORMAT": "results",
    "VALUE_FORMAT": "results", "RobotStack": "stack", "StackPart": "stack", "PART_ROBOTS": "stack",
    "ideal_torques_batch": "stack", "IDEAL_BLOCK": "stack", "LockstepRun": "lockstep", "ctc_lockstep": "lockstep",
    "control_step": "lockstep", "CHECK_EVERY": "lockstep", "ctc_batch": "lockstep", "BatchRun": "lockstep",
    "Firmware": "firmware",
}
"""The public names, by the module that defines them."""
_MODULES = ('firmware', 'lockstep', 'plant', 'plant_kernels', 'results', 'simulator', 'stack', 'stack_kernels')

__all__ = [*_NAMES, *_MODULES]
__getattr__, __dir__ = lazy_face(__name__, _NAMES, _MODULES, globals())

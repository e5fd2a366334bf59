"""Controllers behind one interface (:class:`Controller`), and a registry by name.

:func:`make_controller` builds any of them with the gains of the comparison's common tuning
procedure (:mod:`exo_pin.controllers.tuning`) unless options override them.
"""

from __future__ import annotations

from ..errors import ExoPinError
from ..leg.model import Robot
from ..sampling import DigitalLoop
from ..util.arguments import of_type, real
from .adaptive import Adaptive
from .base import Controller, Reference
from .ctc import ComputedTorque, ModelReferenceCTC
from .lqr import LQR
from .pd import PD, Hybrid, PDGravity
from .smc import SlidingMode
from .tuning import digital_setting, paper_setting

__all__ = ["Controller", "Reference", "ComputedTorque", "ModelReferenceCTC", "SlidingMode", "Adaptive", "LQR",
           "PD", "PDGravity", "Hybrid", "CONTROLLERS", "make_controller", "paper_setting", "digital_setting",
           "takes_network"]

CONTROLLERS: dict[str, type[Controller]] = {
    "hybrid": Hybrid,
    "ctc": ComputedTorque,
    "mrctc": ModelReferenceCTC,
    "smc": SlidingMode,
    "adaptive": Adaptive,
    "lqr": LQR,
    "pd": PD,
    "pd_gravity": PDGravity,
}
"""Controller classes by their command-line name, in the order of the comparison's tables."""


def takes_network(name: str) -> bool:
    """Whether the controller called ``name`` (a key of :data:`CONTROLLERS`) is built with a network.

    Examples
    --------
    >>> from exo_pin.controllers import takes_network
    >>> takes_network("hybrid"), takes_network("ctc")
    (True, False)
    """
    return CONTROLLERS[name].takes_network


def make_controller(name: str, robot: Robot, tuned: bool = True, control_rate_hz: float = 1000.0,
                    digital: DigitalLoop | None = None, **options) -> Controller:
    """A controller by name on the controller's model ``robot``.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS` (``hybrid``, ``ctc``, ``mrctc``, ``smc``, ``adaptive``, ``lqr``,
        ``pd``, ``pd_gravity``).
    robot : Robot
        The controller's model (for the hybrid, with its subject).
    tuned : bool, optional
        Take the gains from :func:`~exo_pin.controllers.tuning.paper_setting` for ``robot`` at
        ``control_rate_hz`` (default); else the class's own defaults.
    control_rate_hz : float, optional
        The rate the controller runs at, Hz (it bounds ``smc``'s boundary layer).
    digital : DigitalLoop, optional
        Design the gains for this digital loop at ``control_rate_hz``
        (:func:`~exo_pin.controllers.tuning.digital_setting`) instead of the paper's continuous setting.
    **options
        Override the gains and pass the rest to the class (e.g. ``net=`` for the hybrid).

    Returns
    -------
    Controller

    Raises
    ------
    ExoPinError
        An unknown name, ``robot`` not a :class:`~exo_pin.leg.model.Robot`, a control rate that is not
        a positive finite number, or options the controller refuses (e.g. the hybrid without a network).
    """
    try:
        cls = CONTROLLERS[name]
    except (KeyError, TypeError):
        raise ExoPinError(f"controller: unknown controller {name!r}; available: {', '.join(CONTROLLERS)}") from None
    of_type("robot", robot, Robot, "a Robot (exo_pin.load_subject, exo_pin.load_urdf)")
    real("control_rate_hz", control_rate_hz, 0.0, lo_open=True)
    if digital is not None:
        of_type("digital", digital, DigitalLoop, "a DigitalLoop (exo_pin.sampling)")
    setting = (digital_setting(robot, control_rate_hz, digital) if digital is not None
               else paper_setting(robot, control_rate_hz=control_rate_hz))
    kwargs = dict(setting[name]) if tuned else {}
    kwargs.update(options)
    return cls(robot, **kwargs)

"""Controllers behind one interface (:class:`Controller`), and a registry by name.

:func:`make_controller` builds any of them with the gains of the comparison's common tuning
procedure (:mod:`exo_pin.controllers.tuning`) unless options override them.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import ExoPinError
from ..leg.model import Robot
from ..sampling import Sampling
from ..util.arguments import of_type
from .adaptive import Adaptive
from .base import Controller, Reference
from .ctc import ComputedTorque, ModelReferenceCTC
from .lqr import LQR
from .pd import PD, Hybrid, PDGravity
from .smc import SlidingMode
from .tuning import digital_setting, paper_setting, setting

__all__ = ["Controller", "Reference", "ComputedTorque", "ModelReferenceCTC", "SlidingMode", "Adaptive", "LQR",
           "PD", "PDGravity", "Hybrid", "CONTROLLERS", "make_controller", "paper_setting", "digital_setting",
           "takes_network", "network_for", "setting"]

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

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS`.

    Returns
    -------
    bool
        :attr:`Controller.takes_network` of its class.

    Examples
    --------
    >>> from exo_pin.controllers import takes_network
    >>> takes_network("hybrid"), takes_network("ctc")
    (True, False)
    """
    return CONTROLLERS[name].takes_network


def network_for(names: Sequence[str], net=None):
    """The network the controllers ``names`` need, resolved once (:func:`exo_pin.networks.resolve`: a shipped name,
    a checkpoint folder, a model, or None for the default shipped one), or None when none of them takes one.

    Parameters
    ----------
    names : sequence of str
        Keys of :data:`CONTROLLERS`.
    net : InverseDynamicsModel, str or Path, optional
        The network or its name.

    Returns
    -------
    InverseDynamicsModel or None
        Knowing its name (``network_name``) when it was loaded from one.

    Raises
    ------
    ExoPinError
        An unknown controller name.
    CheckpointError
        A network that cannot be loaded.
    """
    unknown = [n for n in names if n not in CONTROLLERS]
    if unknown:
        raise ExoPinError(f"controllers: unknown {', '.join(map(repr, unknown))}; available: {', '.join(CONTROLLERS)}")
    if not any(CONTROLLERS[n].takes_network for n in names):
        return None
    from ..networks import resolve

    return resolve(net)


def make_controller(name: str, robot: Robot, tuned: bool = True, sampling: Sampling | None = None, net=None,
                    **options) -> Controller:
    """A controller by name on the controller's model ``robot``.

    Parameters
    ----------
    name : str
        A key of :data:`CONTROLLERS` (``hybrid``, ``ctc``, ``mrctc``, ``smc``, ``adaptive``, ``lqr``,
        ``pd``, ``pd_gravity``).
    robot : Robot
        The controller's model (for the hybrid, with its subject).
    tuned : bool, optional
        Take the gains from the common tuning procedure for ``robot`` in ``sampling``
        (:func:`~exo_pin.controllers.tuning.setting`, default); else the class's own defaults.
    sampling : Sampling, optional
        The loop the controller runs in (:class:`~exo_pin.sampling.Sampling`, default 1 kHz continuous): its rate
        bounds ``smc``'s boundary layer, and a digital loop gets gains designed for it
        (:func:`~exo_pin.controllers.tuning.digital_setting`) instead of the paper's continuous setting.
    net : InverseDynamicsModel, optional
        The network, for a controller that takes one (:attr:`Controller.takes_network`: the hybrid; resolved,
        :func:`network_for`); the others are built without it.
    **options
        Override the gains and pass the rest to the class.

    Returns
    -------
    Controller

    Raises
    ------
    ExoPinError
        An unknown name, ``robot`` not a :class:`~exo_pin.leg.model.Robot`, ``sampling`` not a
        :class:`~exo_pin.sampling.Sampling`, or options the controller refuses (e.g. the hybrid without a network).

    Examples
    --------
    >>> import exo_pin
    >>> from exo_pin.controllers import make_controller, network_for
    >>> from exo_pin.sampling import DigitalLoop, Sampling
    >>> leg = exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170), geometry=False)
    >>> ctc = make_controller("ctc", leg)                      # the paper's continuous setting at 1 kHz
    >>> ctc.name, ctc.kp.shape
    ('ctc', (7,))
    >>> hybrid = make_controller("hybrid", leg, net=network_for(["hybrid"]))   # the shipped network
    >>> hybrid.takes_network
    True
    >>> digital = make_controller("pd", leg, sampling=Sampling(1000.0, DigitalLoop()))  # gains designed for it
    >>> bool((digital.kp != 3000.0).all())                    # per joint, not the paper's Kp = 3000
    True
    """
    try:
        cls = CONTROLLERS[name]
    except (KeyError, TypeError):
        raise ExoPinError(f"controller: unknown controller {name!r}; available: {', '.join(CONTROLLERS)}") from None
    of_type("robot", robot, Robot, "a Robot (exo_pin.load_subject, exo_pin.load_urdf)")
    sampling = Sampling.of(sampling)
    kwargs = dict(setting(robot, sampling)[name]) if tuned else {}
    kwargs.update(options)
    if cls.takes_network:
        kwargs["net"] = net
    return cls(robot, **kwargs)

"""How the control loop is sampled: its rate, the digital loop and the plant's integration scheme.

:class:`Sampling` is the one setting a controller's design and a simulation share: the control rate,
the digital loop (:class:`DigitalLoop`, or None: the paper's continuous setting) and the integration
scheme (:data:`SCHEMES`; the digital loop is sampled, so it implies ``zoh``), checked together once.

The digital loop (beyond the paper) is what an exoskeleton's controller firmware sees and does at each tick.
At each tick k of period T = 1 / control rate the firmware

1. **measures**: the joint encoder's count, q_m = Delta round(q / Delta) with
   Delta = 2 pi / 2^bits (``encoder_bits`` per joint revolution; None: exact);
2. **estimates the velocity** from the counts: the backward difference (q_m[k] - q_m[k-1]) / T through
   a first-order low-pass of corner f_c (``velocity_filter_hz``), discretised exactly for a sampled
   input, v_m[k] = a v_m[k-1] + (1 - a) (q_m[k] - q_m[k-1]) / T with a = exp(-2 pi f_c T)
   (``math.inf``: the raw difference; None: the true velocity, an ideal sensor);
3. **computes** the controller's torque from (q_m, v_m);
4. **holds** it with a zero-order hold, ``delay_ticks`` ticks late (computation and bus time): the
   torque applied over [t_k, t_k+1) is the one computed at tick k - d.

The plant between ticks is the ``zoh`` scheme of :mod:`exo_pin.sim.simulator`. A run starts as if the
loop had been running on the reference: the filter holds the initial velocity and the hold the
first tick's torque. Sensor noise of the plant is added to the position before the encoder counts
it (and to the velocity only where the velocity is the true one).

Its run-time state is :class:`exo_pin.sim.firmware.Firmware`; its linear analysis per joint (python-control) is
:mod:`exo_pin.stability.digital`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .errors import ExoPinError
from .util.arguments import is_whole, of_type, real
from .util.reading import shown

__all__ = ["Sampling", "SCHEMES", "DEFAULT_RATE_HZ", "DigitalLoop", "DEFAULT_DELAY_TICKS", "DEFAULT_ENCODER_BITS",
           "DEFAULT_VELOCITY_FILTER_HZ", "MIN_ENCODER_BITS", "MAX_DELAY_TICKS", "MAX_DELAY_S", "quantise",
           "velocity_filter_coefficient"]

Vector = NDArray[np.float64]

DEFAULT_DELAY_TICKS = 1
"""One tick of computation and communication: the torque computed at a sample acts from the next."""
DEFAULT_ENCODER_BITS = 17
"""An absolute joint encoder of 2^17 counts per revolution (48 microradians), common on exoskeleton joints."""
DEFAULT_VELOCITY_FILTER_HZ = 200.0
"""Corner of the velocity estimate's low-pass, Hz. At 1 kHz and 17 bits the raw difference of counts
steps by 0.048 rad/s; a 200 Hz corner cuts that noise by a quarter for 0.8 ms of lag, about the
computation's own tick. Measured on fast walking with the default actuators (docs/guide.md): 100 Hz
doubled CTC's error (its lag, 1.6 ms, feeds V(q, v) and the friction compensation), 300 Hz and above
gained a fifth more and raised the peak torque over the motion's own by another fifth (the noise)."""


MIN_ENCODER_BITS = 10
"""The coarsest encoder the loop takes, bits per revolution (6.1 mrad). Measured with every controller's digital
design and the default actuators: at 8 bits ``smc`` diverges on slow walking, at 9 on the simultaneous movement
(100 deg/s); at 10 every controller holds (smc at 35-43 deg of error); from 12 every one tracks within 2 deg."""
MAX_DELAY_S = 0.01
"""The longest delay the loop takes, s (ten ticks at 1 kHz). The digital design's bandwidth falls as 1 / delay:
with the default actuators at 1 kHz, 5 ticks leave the hip 6 rad/s, 20 ticks 1.8 rad/s, under a stride's own
frequency; exoskeleton firmware has 1-3 ticks."""
MAX_DELAY_TICKS = 64
"""The most ticks of delay at any rate: the design finds the roots of a polynomial of degree d + 4 for every
margin it checks (64 ticks: seconds at 20 kHz; 200 ticks took three minutes)."""


def quantise(q: Vector, bits: int | None) -> Vector:
    """The encoder's reading of ``q``: the nearest multiple of 2 pi / 2^bits (``bits`` None: ``q`` itself).

    Parameters
    ----------
    q : ndarray
        Joint angles, rad.
    bits : int or None
        Counts per revolution, as a power of two.

    Returns
    -------
    ndarray
        rad.
    """
    if bits is None:
        return q
    delta = 2.0 * math.pi / 2.0 ** bits
    return delta * np.round(q / delta)


def velocity_filter_coefficient(filter_hz: float, rate_hz: float) -> float:
    """a = exp(-2 pi f_c T) of the discretised first-order low-pass (0 for an infinite corner).

    Parameters
    ----------
    filter_hz : float
        Corner, Hz (``math.inf``: no filter).
    rate_hz : float
        Sampling rate, Hz.

    Returns
    -------
    float
    """
    return 0.0 if math.isinf(filter_hz) else math.exp(-2.0 * math.pi * filter_hz / rate_hz)


@dataclass(frozen=True)
class DigitalLoop:
    """The firmware's setting (see the module docstring).

    Parameters
    ----------
    delay_ticks : int, optional
        Ticks between computing a torque and applying it (0-:data:`MAX_DELAY_TICKS`, and at most
        :data:`MAX_DELAY_S` at the control rate, :meth:`check_rate`; default 1).
    encoder_bits : int or None, optional
        Encoder resolution, counts per joint revolution as a power of two (:data:`MIN_ENCODER_BITS`-32; None: exact).
    velocity_filter_hz : float or None, optional
        The velocity estimate's low-pass corner, Hz (``math.inf``: the raw difference; None: the
        true velocity).

    Raises
    ------
    ExoPinError
        A delay that is not a whole number 0-:data:`MAX_DELAY_TICKS`, encoder bits outside
        :data:`MIN_ENCODER_BITS`-32, or a corner that is not positive.
    """

    delay_ticks: int = DEFAULT_DELAY_TICKS
    encoder_bits: int | None = DEFAULT_ENCODER_BITS
    velocity_filter_hz: float | None = DEFAULT_VELOCITY_FILTER_HZ

    def __post_init__(self) -> None:
        d = self.delay_ticks
        if not is_whole(d) or not 0 <= d <= MAX_DELAY_TICKS:
            raise ExoPinError(f"--delay-ticks: expected a whole number 0-{MAX_DELAY_TICKS} (at most "
                              f"{MAX_DELAY_S * 1e3:g} ms at the control rate), got {shown(d)}", option="--delay-ticks")
        b = self.encoder_bits
        if b is not None and (not is_whole(b) or not MIN_ENCODER_BITS <= b <= 32):
            raise ExoPinError(f"--encoder-bits: expected a whole number {MIN_ENCODER_BITS}-32 (or none; below "
                              f"{MIN_ENCODER_BITS} bits the loop diverges), got {shown(b)}", option="--encoder-bits")
        f = self.velocity_filter_hz
        if f is not None and (isinstance(f, bool) or not isinstance(f, numbers.Real) or not f > 0 or math.isnan(f)):
            raise ExoPinError(f"--velocity-filter-hz: expected a corner > 0 Hz, inf or none, got {shown(f)}",
                              option="--velocity-filter-hz")
        object.__setattr__(self, "delay_ticks", int(d))  # numpy numbers as Python's: one cache key, one summary
        object.__setattr__(self, "encoder_bits", None if b is None else int(b))
        object.__setattr__(self, "velocity_filter_hz", None if f is None else float(f))

    def check_rate(self, rate_hz: float, option: str = "--delay-ticks") -> None:
        """Refuse a delay longer than :data:`MAX_DELAY_S` at ``rate_hz`` (one tick is always allowed).

        Parameters
        ----------
        rate_hz : float
            The control rate, Hz.
        option : str, optional
            The name the message gives the delay.

        Raises
        ------
        ExoPinError
            More ticks than :data:`MAX_DELAY_S` or :data:`MAX_DELAY_TICKS`.
        """
        top = int(max(1, min(MAX_DELAY_TICKS, math.floor(MAX_DELAY_S * rate_hz + 1e-9))))
        if self.delay_ticks > top:
            raise ExoPinError(f"{option}: {self.delay_ticks} ticks are {1e3 * self.delay_ticks / rate_hz:.3g} ms at "
                              f"{rate_hz:g} Hz; give 0-{top} (at most {MAX_DELAY_S * 1e3:g} ms, beyond which no PD "
                              "tracks a gait)", option=option)

    def summary(self, rate_hz: float) -> dict:
        """The setting as ``metrics.json`` records it.

        Parameters
        ----------
        rate_hz : float
            The control rate, Hz.

        Returns
        -------
        dict
        """
        f = self.velocity_filter_hz
        return {"control_rate_hz": float(rate_hz), "delay_ticks": int(self.delay_ticks),
                "delay_s": self.delay_ticks / rate_hz,
                "encoder_bits": self.encoder_bits,
                "encoder_resolution_rad": None if self.encoder_bits is None else 2 * math.pi / 2.0 ** self.encoder_bits,
                "velocity": ("true" if f is None else "backward difference" if math.isinf(f)
                             else "backward difference, first-order low-pass"),
                "velocity_filter_hz": None if f is None or math.isinf(f) else float(f)}


SCHEMES = ("implicit", "explicit", "zoh", "radau")
"""The plant's integration schemes (:mod:`exo_pin.sim.simulator`): the paper's continuous loop is ``implicit``."""
DEFAULT_RATE_HZ = 1000.0
"""The control rate when none is given, Hz (the paper's 1 kHz loop)."""


@dataclass(frozen=True)
class Sampling:
    """How the loop is sampled: the control rate, the digital loop and the integration scheme, checked once.

    Parameters
    ----------
    rate_hz : float, optional
        The control (and sampling) rate, Hz (default 1000).
    digital : DigitalLoop or None, optional
        The firmware between plant and controller, every controller's gains designed for it
        (:func:`exo_pin.controllers.tuning.digital_setting`); None (default): the paper's continuous setting.
    scheme : str or None, optional
        The plant's integrator, one of :data:`SCHEMES`; None (default): ``zoh`` for a digital loop (the only one
        it takes), else ``implicit``.

    Raises
    ------
    ExoPinError
        A rate that is not a positive finite number, ``digital`` not a :class:`DigitalLoop` or delayed more than it
        may be at this rate (:meth:`DigitalLoop.check_rate`), an unknown scheme, or a digital loop with another
        scheme than ``zoh``. The messages name the command line's options.

    Examples
    --------
    >>> from exo_pin.sampling import DigitalLoop, Sampling
    >>> Sampling().scheme, Sampling(digital=DigitalLoop()).scheme
    ('implicit', 'zoh')
    >>> Sampling(2000).period_s, Sampling(digital=DigitalLoop()).label, Sampling(scheme="radau").label
    (0.0005, 'digital', 'radau')
    """

    rate_hz: float = DEFAULT_RATE_HZ
    digital: DigitalLoop | None = None
    scheme: str | None = None

    def __post_init__(self) -> None:
        rate = real("--control-rate", self.rate_hz, 0.0, lo_open=True)
        if self.digital is not None:
            of_type("digital", self.digital, DigitalLoop, "a DigitalLoop (exo_pin.sampling)")
            self.digital.check_rate(rate)
        scheme = self.scheme
        if scheme is None:
            scheme = "implicit" if self.digital is None else "zoh"
        elif scheme not in SCHEMES:
            raise ExoPinError(f"--scheme: expected one of {', '.join(SCHEMES)}, got {shown(scheme)}", option="--scheme")
        elif self.digital is not None and scheme != "zoh":
            raise ExoPinError(f"--scheme: the digital loop is sampled (zoh); got --scheme {scheme}", option="--scheme")
        object.__setattr__(self, "rate_hz", rate)
        object.__setattr__(self, "scheme", scheme)

    @classmethod
    def of(cls, sampling: Sampling | None) -> Sampling:
        """``sampling`` as given, or the default ``Sampling()`` for None: what every function taking one starts with.

        Parameters
        ----------
        sampling : Sampling or None
            The loop's setting.

        Returns
        -------
        Sampling

        Raises
        ------
        ExoPinError
            ``sampling`` neither None nor a :class:`Sampling`.
        """
        return cls() if sampling is None else of_type("sampling", sampling, cls, "a Sampling (exo_pin.sampling)")

    @property
    def label(self) -> str:
        """The loop in a word, as the command line announces it: ``digital``, or the continuous loop's scheme."""
        return "digital" if self.digital is not None else self.scheme

    @property
    def delay_ticks(self) -> int:
        """Ticks from a torque's computation to its application: the digital loop's, 0 for the continuous loop."""
        return 0 if self.digital is None else self.digital.delay_ticks

    @property
    def period_s(self) -> float:
        """The control period 1 / rate, s."""
        return 1.0 / self.rate_hz

    def digital_summary(self) -> dict | None:
        """The digital loop's setting as ``metrics.json`` records it (:meth:`DigitalLoop.summary`), None if continuous.

        Returns
        -------
        dict or None
        """
        return None if self.digital is None else self.digital.summary(self.rate_hz)

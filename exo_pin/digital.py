"""The digital loop: what an exoskeleton's controller firmware sees and does at each tick (beyond the paper).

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

The plant between ticks is the ``zoh`` scheme of :mod:`exo_pin.simulate`. A run starts as if the
loop had been running on the reference: the filter holds the initial velocity and the hold the
first tick's torque. Sensor noise of the plant is added to the position before the encoder counts
it (and to the velocity only where the velocity is the true one).

Its linear analysis per joint (python-control): :func:`digital_joint_loop` (``c2d`` of the joint, the
delay as z^-d, the velocity estimate's filter), :func:`digital_margins` and :func:`digital_min_stable_rate`.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .arguments import is_whole
from .errors import ExoPinError
from .reading import shown

__all__ = ["DigitalLoop", "Firmware", "DEFAULT_DELAY_TICKS", "DEFAULT_ENCODER_BITS", "DEFAULT_VELOCITY_FILTER_HZ",
           "MIN_ENCODER_BITS", "MAX_DELAY_TICKS", "MAX_DELAY_S", "quantise",
           "velocity_filter_coefficient", "digital_joint_loop", "digital_poles", "digital_margins", "digital_min_stable_rate"]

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


class Firmware:
    """One run's firmware state: the last count, the velocity filter and the torques in flight.

    Parameters
    ----------
    loop : DigitalLoop
        The setting.
    rate_hz : float
        The control rate, Hz.
    """

    def __init__(self, loop: DigitalLoop, rate_hz: float) -> None:
        self.loop, self.h = loop, 1.0 / rate_hz
        f = loop.velocity_filter_hz
        self.a = None if f is None else velocity_filter_coefficient(f, rate_hz)
        self._last: Vector | None = None
        self._v: Vector | None = None
        self._queue: deque = deque()

    def measure(self, q: Vector, v: Vector) -> tuple[Vector, Vector]:
        """(q_m, v_m) at this tick from the true (or noisy) position and velocity.

        Parameters
        ----------
        q : ndarray, shape (nv,)
            The position the encoder reads, rad (noise already added).
        v : ndarray, shape (nv,)
            The velocity: used at the first tick (the filter's state) and where the setting takes the true one.

        Returns
        -------
        q_m, v_m : ndarray, shape (nv,)
        """
        qm = quantise(q, self.loop.encoder_bits)
        if self.a is None:
            vm = v
        elif self._last is None:
            vm = v.copy()
        else:
            vm = self.a * self._v + (1.0 - self.a) * (qm - self._last) / self.h
        self._last, self._v = qm, vm
        return qm, vm

    def hold(self, tau: Vector) -> Vector:
        """The torque applied over this tick's period: the one computed ``delay_ticks`` ticks ago.

        Parameters
        ----------
        tau : ndarray, shape (nv,)
            The torque computed at this tick, N m.

        Returns
        -------
        ndarray, shape (nv,)
            N m.
        """
        d = self.loop.delay_ticks
        if d == 0:
            return tau
        if not self._queue:  # a loop already running: the first torque has been held for d ticks
            self._queue.extend(tau.copy() for _ in range(d))
        self._queue.append(tau.copy())
        return self._queue.popleft()


# ---- The digital loop (beyond the paper): a joint under sampled PD with delay and an estimated velocity ----

@functools.lru_cache(maxsize=512)
def _zoh_maps(inertia: float, damping: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numerators of the ZOH-sampled 1 / (m s^2 + b s), torque to position and to velocity, over their
    common denominator (python-control ``c2d``): (num_q, num_v, den) in descending powers of z."""
    import control as ct

    sampled = ct.c2d(ct.ss([[0.0, 1.0], [0.0, -damping / inertia]], [[0.0], [1.0 / inertia]], np.eye(2),
                           np.zeros((2, 1))), T, method="zoh")
    (num_q, den), (num_v, _) = (ct.tfdata(ct.ss2tf(sampled[i, 0])) for i in range(2))  # one A: one denominator

    def poly(x):
        return np.atleast_1d(np.squeeze(x)).astype(float)

    return np.trim_zeros(poly(num_q), "f"), np.trim_zeros(poly(num_v), "f"), poly(den)


def _loop_polynomials(kp: float, kv: float, inertia: float, rate_hz: float, loop: DigitalLoop,
                      damping: float) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of the open loop L(z) in descending powers of z (see :func:`digital_joint_loop`)."""
    T = 1.0 / rate_hz
    pq_num, pv_num, den = _zoh_maps(float(inertia), float(damping), T)
    f = loop.velocity_filter_hz
    if f is None:  # the true velocity: kp P_q + kv P_v over the plant's own poles
        num = np.polyadd(kp * pq_num, kv * pv_num)
    else:  # (kp + kv (1 - a)(z - 1) / (T (z - a))) P_q
        a = velocity_filter_coefficient(f, rate_hz)
        c = (1.0 - a) / T
        num = np.polymul(np.polyadd(kp * np.array([1.0, -a]), kv * c * np.array([1.0, -1.0])), pq_num)
        den = np.polymul(den, [1.0, -a])
    den = np.polymul(den, np.r_[1.0, np.zeros(loop.delay_ticks)])  # z^-d
    return num, den


def digital_joint_loop(kp: float, kv: float, inertia: float, rate_hz: float, loop: DigitalLoop | None = None,
                       damping: float = 0.0):
    """The open loop L(z) of one joint under the firmware's PD, broken at the torque (python-control).

    Plant 1 / (m s^2 + b s) discretised with a zero-order hold (``c2d``); the torque computed at a tick
    acts ``delay_ticks`` later (z^-d); the velocity the PD uses is the encoder's backward difference
    through the first-order low-pass (:mod:`exo_pin.digital`), or the true one. Quantisation is left
    out (it is noise, not dynamics). The closed loop is ``feedback(L, 1)``.

    Parameters
    ----------
    kp, kv : float
        The PD's gains, N m/rad and N m s/rad (or acceleration units with ``inertia`` 1).
    inertia : float
        The joint's inertia m, kg m^2 (armature included).
    rate_hz : float
        The control rate, Hz.
    loop : DigitalLoop, optional
        The firmware's setting (default: :class:`~exo_pin.digital.DigitalLoop`'s defaults).
    damping : float, optional
        Viscous friction b of the joint, N m s/rad.

    Returns
    -------
    control.TransferFunction
        Discrete, period ``1 / rate_hz``.
    """
    import control as ct

    num, den = _loop_polynomials(kp, kv, inertia, rate_hz, DigitalLoop() if loop is None else loop, damping)
    return ct.tf(num, den, 1.0 / rate_hz)


def digital_poles(kp: float, kv: float, inertia: float, rate_hz: float, loop: DigitalLoop | None = None,
                  damping: float = 0.0) -> np.ndarray:
    """Closed-loop poles (z-plane) of :func:`digital_joint_loop`: the roots of den(z) + num(z).

    Parameters
    ----------
    kp, kv, inertia, rate_hz, loop, damping
        As for :func:`digital_joint_loop`.

    Returns
    -------
    ndarray of complex
    """
    num, den = _loop_polynomials(kp, kv, inertia, rate_hz, DigitalLoop() if loop is None else loop, damping)
    return np.roots(np.polyadd(den, num))


@functools.lru_cache(maxsize=512)
def _zoh_state(inertia: float, damping: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """(I - Ad, Bd) of the ZOH-sampled joint 1 / (m s^2 + b s), state (q, qd) (python-control ``c2d``),
    with 1 - Ad[1, 1] = 1 - exp(-b T / m) taken by ``expm1`` (it is of order b T / m, near 0 at high rates)."""
    import control as ct

    sampled = ct.c2d(ct.ss([[0.0, 1.0], [0.0, -damping / inertia]], [[0.0], [1.0 / inertia]], np.eye(2),
                           np.zeros((2, 1))), T, method="zoh")
    i_a = np.eye(2) - np.asarray(sampled.A, dtype=float)
    i_a[1, 1] = -math.expm1(-damping * T / inertia)
    return i_a, np.asarray(sampled.B, dtype=float)[:, 0]


def _response(kp: float, kv: float, inertia: float, rate_hz: float, loop: DigitalLoop, damping: float,
              w: np.ndarray) -> np.ndarray:
    """L(e^{jwT}) z^d (the open loop without its delay) at the frequencies ``w``, rad/s, without cancellation.

    The plant is C (zI - Ad)^-1 Bd with zI - Ad = (z - 1) I + (I - Ad) and z - 1 = expm1(jwT): near z = 1
    (low frequencies, high rates) the expanded polynomials' values are differences of terms of order 1 whose
    result is of order (wT)^2, and lose every digit (a 20 kHz loop's margins read 1e-16 so).
    """
    T = 1.0 / rate_hz
    ((d11, d12), (d21, d22)), b = _zoh_state(float(inertia), float(damping), T)
    dz = np.expm1(1j * np.asarray(w) * T)
    d11, d22 = dz + d11, dz + d22
    det = d11 * d22 - d12 * d21
    pq = (d22 * b[0] - d12 * b[1]) / det
    f = loop.velocity_filter_hz
    if f is None:
        return kp * pq + kv * (d11 * b[1] - d21 * b[0]) / det
    c = 1.0 if math.isinf(f) else -math.expm1(-2.0 * math.pi * f * T)  # 1 - a
    return (kp + kv * c * dz / (T * (dz + c))) * pq


def _refine(g, lo: np.ndarray, hi: np.ndarray, steps: int = 12) -> np.ndarray:
    """Roots of ``g`` (vectorised, sign change across [lo, hi]) by bisection in log w, then one secant."""
    lo, hi = np.log(lo), np.log(hi)
    g_lo = g(np.exp(lo))
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        g_mid = g(np.exp(mid))
        left = np.sign(g_mid) == np.sign(g_lo)
        lo, g_lo, hi = np.where(left, mid, lo), np.where(left, g_mid, g_lo), np.where(left, hi, mid)
    g_hi = g(np.exp(hi))
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.where(g_hi != g_lo, lo - g_lo * (hi - lo) / (g_hi - g_lo), lo)
    return np.exp(np.clip(x, lo, hi))


def digital_margins(kp: float, kv: float, inertia: float, rate_hz: float, loop: DigitalLoop | None = None,
                    damping: float = 0.0, points: int = 4096) -> dict:
    """Stability of one joint in the digital loop: spectral radius, gain margin and phase margin.

    L(e^{jwT}) is evaluated in factored form (:func:`_response`; accurate at any rate) on a log grid from
    1e-3 rad/s to the Nyquist frequency, refined near it to follow the delay's phase, -d w T; each crossing
    of the phase through -180 deg (mod 360) and of |L| through 1 is then located to machine precision
    (bisection). python-control's ``stability_margins`` gives the same, some twenty times slower, and at
    high rates only through its frequency-response fallback.

    Parameters
    ----------
    kp, kv, inertia, rate_hz, loop, damping
        As for :func:`digital_joint_loop`.
    points : int, optional
        Frequencies of the log grid that brackets the crossings.

    Returns
    -------
    dict
        ``spectral_radius`` (stable below 1); ``gain_margin``, 1 / |L| at the phase crossing where |L| is
        largest (the smallest factor that destabilises; inf where the phase never crosses -180 deg);
        ``phase_margin_deg``, 180 deg plus the continuous phase at the gain crossing where it is least (inf
        where |L| never crosses 1).
    """
    loop = DigitalLoop() if loop is None else loop
    num, den = _loop_polynomials(kp, kv, inertia, rate_hz, loop, damping)
    rho = float(np.abs(np.roots(np.polyadd(den, num))).max())
    nyquist, d, T = math.pi * rate_hz * (1 - 1e-9), int(loop.delay_ticks), 1.0 / rate_hz
    w = np.geomspace(1e-3, nyquist, points)
    if d:  # the delay turns the phase by d pi up to Nyquist: a linear grid keeps each step under pi / 4
        w = np.union1d(w, np.linspace(0.0, nyquist, 4 * d + 2)[1:])

    def response(x):
        return _response(kp, kv, inertia, rate_hz, loop, damping, x)

    L = response(w)
    phase0 = np.unwrap(np.angle(L))
    phase0 -= 2 * math.pi * np.round((phase0[0] + math.pi / 2) / (2 * math.pi))  # a double integrator starts near -180
    level = np.floor((phase0 - d * w * T + math.pi) / (2 * math.pi))
    i = np.flatnonzero(np.diff(level) != 0)  # phase crossings of -180 deg (mod 360)
    j = np.flatnonzero(np.diff(np.sign(np.abs(L) - 1.0)) != 0)  # gain crossings
    k = np.concatenate([i, j])
    line = 2 * math.pi * np.maximum(level[i], level[i + 1]) - math.pi
    ref_l, ref_p = L[k], phase0[k]

    def crossing(x):  # per bracket: the continuous phase above its line, then log |L|; and |L|, the phase
        r = response(x)
        ph = ref_p + np.angle(r / ref_l) - d * x * T
        return np.concatenate([ph[: i.size] - line, np.log(np.abs(r[i.size:]))]), np.abs(r), ph

    _, mag, ph = crossing(_refine(lambda x: crossing(x)[0], w[k], w[k + 1]))
    gm = float(1.0 / mag[: i.size].max()) if i.size else math.inf
    pm = float(np.degrees(ph[i.size:].min() + math.pi)) if j.size else math.inf
    return {"spectral_radius": rho, "gain_margin": gm, "phase_margin_deg": pm}


def digital_min_stable_rate(kp: float, kv: float, inertia: float, loop: DigitalLoop | None = None,
                            damping: float = 0.0, lo_hz: float = 1.0, hi_hz: float = 1e7, rtol: float = 1e-3) -> float:
    """The lowest control rate at which one joint is stable in the digital loop (bisection in log rate).

    The delay is ``delay_ticks`` ticks at every rate tried (a firmware's computation takes a tick),
    the filter's corner stays in Hz.

    Parameters
    ----------
    kp, kv, inertia, loop, damping
        As for :func:`digital_joint_loop`.
    lo_hz, hi_hz : float, optional
        The bracket, Hz.
    rtol : float, optional
        Relative tolerance.

    Returns
    -------
    float
        Hz (``lo_hz`` if already stable there).

    Raises
    ------
    ExoPinError
        Unstable even at ``hi_hz``.
    """
    def stable(rate):
        return float(np.abs(digital_poles(kp, kv, inertia, rate, loop, damping)).max()) < 1.0

    if not stable(hi_hz):
        raise ExoPinError(f"digital_min_stable_rate: unstable even at {hi_hz:g} Hz")
    if stable(lo_hz):
        return lo_hz
    lo, hi = math.log(lo_hz), math.log(hi_hz)
    while hi - lo > rtol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if stable(math.exp(mid)) else (mid, hi)
    return math.exp(hi)

"""The digital loop's linear analysis per joint (beyond the paper; python-control): a joint under the
firmware's sampled PD with delay and an estimated velocity (:class:`exo_pin.sampling.DigitalLoop`).

:func:`digital_joint_loop` (``c2d`` of the joint, the delay as z^-d, the velocity estimate's filter),
:func:`digital_poles`, :func:`digital_margins` and :func:`digital_min_stable_rate`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import ExoPinError
from ..sampling import DigitalLoop, velocity_filter_coefficient

__all__ = ["digital_joint_loop", "digital_poles", "digital_margins", "digital_min_stable_rate"]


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
    through the first-order low-pass (:mod:`exo_pin.sampling`), or the true one. Quantisation is left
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
        The firmware's setting (default: :class:`~exo_pin.sampling.DigitalLoop`'s defaults).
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

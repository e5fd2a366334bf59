"""The firmware of the digital loop at run time (beyond the paper): encoder counts, the velocity
estimate, the torques in flight (:class:`exo_pin.sampling.DigitalLoop` says what each tick does)."""

from __future__ import annotations

from collections import deque

from ..sampling import DigitalLoop, Vector, quantise, velocity_filter_coefficient

__all__ = ["Firmware"]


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

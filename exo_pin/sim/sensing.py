"""What the controllers know of the stance load (beyond the paper; issue 36, part 2): ``--grf-sensing``.

* ``exact``: the true load (the trial's pelvis motion and ground reaction) at the sample, for reference.
* ``insole``: what an exoskeleton carries. An instrumented **insole** measures the force normal to the sole and its
  centre of pressure on the sole, nothing of the shear or the free moment (a pressure insole's cells are normal
  force sensors), at :attr:`Insole.rate_hz` (100 Hz: Moticon OpenGo's top rate), :attr:`Insole.delay_s` late
  (20 ms: its wireless link; Moticon's manual says the delay exists and does not bound it), with Gaussian noise on
  the force and the centre of pressure (exo_pin's choices, stated in :class:`Insole`). A **pelvis IMU** at the hip
  centre measures the pelvis's angular velocity and its specific force (acceleration less gravity) in its own axes
  at every control sample, with white noise of a MEMS unit's density over a 500 Hz band (Bosch BMI088:
  0.014 deg/s/sqrt(Hz) and 175 ug/sqrt(Hz), about 0.005 rad/s and 0.04 m/s^2); the angular acceleration is the
  gyro's rate, differentiated and low-passed at :attr:`PelvisImu.alpha_cutoff_hz`.
* ``none``: the load is a disturbance for the feedback.

Beside the sensed terms, a **residual observer** (:class:`ResidualObserver`, ``--observer-hz``; on by default with
``insole``) estimates from the joint encoders and the torque the controller issued what the leg's model and the
sensed terms leave unexplained: the shear and free moment an insole does not measure, its delay, the wearer's
muscles. It is the first-order disturbance observer of robot manipulators (Ohnishi et al. 1996, IEEE/ASME Trans
Mechatronics 1(1):56-67; the momentum form in Haddadin et al. 2017, IEEE Trans Robotics 33(6):1292-1312).

A controller that :attr:`~exo_pin.controllers.base.Controller.adds_load` (the model-based ones and the hybrid) gets
the sensed load's known terms in closed form (:class:`LoadAware`): the bias the load adds to the fixed-base leg's
dynamics (:mod:`exo_pin.stance.load`) at the measured state, with the sensed wrench on the sole (``heel`` frame, its
own axes) and the sensed pelvis (the IMU's readings, which are all the joint torques depend on: the equivalence
principle puts gravity and the linear acceleration together). The learned models keep predicting the leg they were
trained on; the known terms are added beside them.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..controllers.base import Controller, Reference
from ..errors import ExoPinError
from ..leg import stance_kernels as kernels
from ..util.numba_cache import entry_point

__all__ = ["SENSING", "TERMS", "OBSERVER_HZ", "Insole", "PelvisImu", "LoadSensor", "ResidualObserver", "LoadAware", "load_aware"]

SENSING = ("none", "insole", "exact")
"""``--grf-sensing``'s choices."""
OBSERVER_HZ = 50.0
"""The residual observer's default bandwidth with ``insole``, Hz (a 3 ms time constant: a tenth of the 30 ms over
which the ground reaction rises at heel strike; 20 Hz left 0.23 deg, 50 Hz 0.14 deg on OpenSim's walking trial)."""

Vector = NDArray[np.float64]
_UPRIGHT = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # the IMU's pelvis at its own origin and axes
_STILL = np.zeros(6)
_ZERO3 = np.zeros(3)  # read only: no force, no free moment
TERMS = ("wrench", "pelvis")
"""The insole setting's known terms: the sensed wrench on the sole, the sensed pelvis motion."""


@dataclass(frozen=True)
class Insole:
    """An instrumented insole (module docstring).

    Parameters
    ----------
    rate_hz : float, optional
        Its sampling rate (100 Hz).
    delay_s : float, optional
        From the sample to the controller (20 ms).
    force_noise_n : float, optional
        Standard deviation of the normal force's noise, N (15 N, about 2 % of body weight).
    cop_noise_m : float, optional
        Standard deviation of each centre-of-pressure coordinate's noise, m (10 mm).
    """

    rate_hz: float = 100.0
    delay_s: float = 0.020
    force_noise_n: float = 15.0
    cop_noise_m: float = 0.010


@dataclass(frozen=True)
class PelvisImu:
    """A pelvis IMU at the hip centre (module docstring).

    Parameters
    ----------
    gyro_noise_rad_s : float, optional
        Standard deviation of each angular-velocity reading (0.005 rad/s).
    accel_noise_m_s2 : float, optional
        Standard deviation of each specific-force reading (0.04 m/s^2).
    alpha_cutoff_hz : float, optional
        The low-pass on the differentiated gyro (30 Hz).
    """

    gyro_noise_rad_s: float = 0.005
    accel_noise_m_s2: float = 0.04
    alpha_cutoff_hz: float = 30.0


class LoadSensor:
    """The load a controller knows at each sample: exact, or through the insole and the IMU (module docstring).

    Parameters
    ----------
    load : SampledLoad
        The true load at the run's samples (:meth:`exo_pin.stance.load.StanceLoad.sampled`).
    mode : {"exact", "insole"}
        What is sensed.
    insole : Insole, optional
    imu : PelvisImu, optional
    seed : int, optional
        The sensors' noise.
    terms : collection of {"wrench", "pelvis"}, optional
        With ``insole``, which known terms are added: the insole's wrench on the sole (J^T F), the IMU's pelvis
        motion, or both (the default); what each buys is measured in docs/results.md.

    Raises
    ------
    ExoPinError
        Another mode or term.
    """

    def __init__(self, load, mode: str, insole: Insole | None = None, imu: PelvisImu | None = None,
                 seed: int = 0, terms=TERMS) -> None:
        if mode not in ("exact", "insole"):
            raise ExoPinError(f"--grf-sensing: a sensor is exact or insole, got {mode!r}", option="--grf-sensing")
        if not set(terms) <= set(TERMS):
            raise ExoPinError(f"terms: expected some of {', '.join(TERMS)}, got {sorted(terms)}")
        self.terms = frozenset(terms)
        step = np.diff(load.t)
        uniform = step.size > 0 and np.ptp(step) <= 1e-9 * max(1.0, abs(float(load.t[-1])))
        self._rate = 1.0 / float(step.mean()) if uniform else None
        self.load, self.mode = load, mode
        self.insole, self.imu = insole or Insole(), imu or PelvisImu()
        self.seed = seed
        self.reset()

    def reset(self) -> None:
        """Forget the readings (a new run)."""
        self.readings: list[tuple[float, Vector, Vector]] = []  # (time, normal force, centre of pressure)
        self.next_reading = float(self.load.t[0])
        self.rng = np.random.default_rng(self.seed)
        if self.mode == "insole":
            self._imu_readings()

    def index(self, t: float) -> int:
        """The run's sample at time ``t``.

        Parameters
        ----------
        t : float

        Returns
        -------
        int
        """
        ts = self.load.t
        if self._rate is not None:  # uniform samples (a run's): arithmetic, not a search
            k = int(math.floor((t - ts[0]) * self._rate + 1e-6))
        else:
            k = int(np.searchsorted(ts, t + 1e-9, side="right")) - 1
        return min(max(k, 0), ts.size - 1)

    def _sole(self, k: int, q: Vector) -> tuple[Vector, Vector]:
        """The true ground reaction's normal force and centre of pressure in the sole (``heel``) frame at the
        measured joint angles and the true pelvis pose."""
        base = self.load.base
        pin.framesForwardKinematics(base.model, base.data, np.concatenate([self.load.qb[k], q]))
        sole = base.data.oMf[base.model.getFrameId("heel")]
        f, p, _ = (x[k] for x in self.load.wrench)
        if not self.load.world:
            return np.array([0.0, 0.0, f[2]]), np.array([p[0], p[1], 0.0])
        f_local = sole.rotation.T @ f
        p_local = sole.rotation.T @ (p - sole.translation)
        return np.array([0.0, 0.0, f_local[2]]), np.array([p_local[0], p_local[1], 0.0])

    def _insole(self, t: float, k: int, q: Vector) -> tuple[Vector, Vector]:
        """The latest insole reading older than the delay, as a wrench on the sole."""
        ins = self.insole
        while t + 1e-12 >= self.next_reading:
            force, cop = self._sole(k, q)
            if force[2] > 0.0:
                force = force + np.array([0.0, 0.0, ins.force_noise_n * self.rng.standard_normal()])
                cop = cop + np.array([*(ins.cop_noise_m * self.rng.standard_normal(2)), 0.0])
            self.readings.append((self.next_reading, np.maximum(force, 0.0), cop))
            self.next_reading += 1.0 / ins.rate_hz
        usable = [r for r in self.readings if r[0] <= t - ins.delay_s + 1e-12]
        self.readings = self.readings[max(0, len(usable) - 1):]  # keep the one in use and the ones to come
        # Before the first reading has come through, the one taken at the run's start: the insole ran before the
        # controller's first tick (a recording starts mid-stride, the plant on its state, issue 36 part 4).
        _, force, cop = usable[-1] if usable else self.readings[0]
        return force, cop

    def _imu_readings(self) -> None:
        """The IMU's readings at every sample of the run, once (they depend on the pelvis alone): the pelvis as a
        free flyer (v, a) in its own axes, the specific force as the acceleration against gravity, the pelvis at the
        origin (the joint torques do not depend on where it is); the angular acceleration the gyro's differences
        low-passed. ``compute`` then reads them: the same tick gives the same reading however often it is asked."""
        load, imu = self.load, self.imu
        n, g = load.t.size, np.array(load.model.gravity.linear)
        self.imu_v, self.imu_a = np.zeros((n, 6)), np.zeros((n, 6))
        alpha, omega0 = np.zeros(3), None
        for k in range(n):
            true = load.base_motion(k)
            R = true.rotation
            omega = R.T @ true.angular_velocity + imu.gyro_noise_rad_s * self.rng.standard_normal(3)
            specific = R.T @ (true.acceleration - g) + imu.accel_noise_m_s2 * self.rng.standard_normal(3)
            if omega0 is not None and load.t[k] > load.t[k - 1]:
                dt = load.t[k] - load.t[k - 1]
                blend = 1.0 - math.exp(-2.0 * math.pi * imu.alpha_cutoff_hz * dt)
                alpha = alpha + blend * ((omega - omega0) / dt - alpha)
            omega0 = omega
            self.imu_v[k, 3:], self.imu_a[k] = omega, np.concatenate([specific + g, alpha])

    def bias(self, t: float, q: Vector, v: Vector) -> Vector:
        """The sensed load's known terms at time ``t`` and the measured state, N m (added to a controller's torque).

        Parameters
        ----------
        t : float
            Time, s.
        q, v : ndarray, shape (nv,)
            The measured state.

        Returns
        -------
        ndarray, shape (nv,)
        """
        k = self.index(t)
        if self.mode == "exact":
            return self.load.bias(k, q, v)
        force, cop = self._insole(t, k, q)
        if "wrench" not in self.terms:
            force = _ZERO3
        # without the pelvis term, the pelvis upright and still: the fixed base's own gravity
        vb, ab = (self.imu_v[k], self.imu_a[k]) if "pelvis" in self.terms else (_STILL, _STILL)
        return self.load.free_bias(_UPRIGHT, vb, ab, q, v, force, cop, _ZERO3, False, "heel")


class ResidualObserver:
    """What the model and the sensed terms leave unexplained, from the encoders and the issued torque (module
    docstring): at each tick, ``u = tau_issued - RNEA(q, v, (v - v_prev) / dt) - friction(v) - known`` over the
    previous period, low-passed at :attr:`cutoff_hz` (first order). The command adds the estimate.

    Per joint the low-pass's gain is capped at ``M_jj / (2 |df/dv| dt)`` (``M_jj`` the joint's inertia at the neutral
    posture, ``df/dv`` the friction model's slope at the measured speed): an estimate that follows the residual
    faster than that closes a loop through the steep Stribeck curve near rest with a gain above 1/2 a tick (a 50 Hz
    observer diverged on the ankle's inversion, 0.011 kg m^2 under a 217 N m s/rad slope, in the ``zoh`` scheme).

    The issued torque is the controller's command clipped to its drives' envelope (:meth:`exo_pin.leg.actuators.
    Actuators.saturate`, where the robot has drives): what the drives deliver, as a drive's current reports it.
    With the digital loop's delay (:class:`exo_pin.sampling.DigitalLoop`: a torque is applied ``delay_ticks`` ticks
    after it is computed) the residual pairs each period with the torque applied over it, as the firmware knows its
    own latency: paired with the one just issued instead, the residual held the torque's change of a tick, and the
    estimate fed it back (a 100 Hz limit cycle of +-110 N m on the hip, measured).

    Parameters
    ----------
    robot : Robot
        The controller's model of the leg (its inertias and friction).
    cutoff_hz : float
        The low-pass's bandwidth, Hz (> 0).
    delay_ticks : int, optional
        Ticks from a torque's computation to its application (0: the continuous setting).

    Raises
    ------
    ExoPinError
        A bandwidth that is not positive and finite.
    """

    def __init__(self, robot, cutoff_hz: float = OBSERVER_HZ, delay_ticks: int = 0) -> None:
        if not (math.isfinite(cutoff_hz) and cutoff_hz > 0.0):
            raise ExoPinError(f"--observer-hz: expected a bandwidth > 0, got {cutoff_hz!r}", option="--observer-hz")
        self.robot, self.cutoff_hz, self.delay_ticks = robot, float(cutoff_hz), int(delay_ticks)
        self.data = robot.model.createData()
        self._inertia = np.diag(pin.crba(robot.model, self.data, pin.neutral(robot.model))).copy()
        n = robot.nv
        self._fric = robot.friction.packed if robot.friction is not None else np.zeros((4, 0))
        self._v0, self._tau0, self._a = np.zeros(n), np.zeros(n), np.zeros(n)
        z = np.zeros(n)
        self._step = entry_point(kernels.observer_step, z, z, z, self._fric, z, 0.5, 1e-3, z)
        self._quotient = entry_point(kernels.difference_quotient, z, z, 1e-3, z)
        self.reset()

    def reset(self) -> None:
        """Forget the estimate (a new run)."""
        self.estimate = np.zeros(self.robot.nv)
        self._held = False  # whether _v0, _tau0 hold the last tick's measurement and the torque applied since
        self._queue: deque = deque()  # the torques issued and not yet applied (the digital loop's delay)

    def update(self, dt: float, q: Vector, v: Vector, issued: Vector | None) -> None:
        """One tick: the residual over the period that ends at the measurement (q, v), then ``issued`` (the torque
        issued at this measurement less the sensed terms in it) kept for the next.

        Parameters
        ----------
        dt : float
            The control period, s.
        q, v : ndarray, shape (nv,)
            The measured state.
        issued : ndarray or None
            The torque issued at (q, v) less the sensed known terms, N m; None when none was issued (the estimate
            is then held).
        """
        v = np.ascontiguousarray(v, dtype=float)
        if self._held and dt > 0.0:
            self._quotient(v, self._v0, dt, self._a)
            rnea = pin.rnea(self.robot.model, self.data, q, v, self._a)
            gain = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
            self._step(self._tau0, rnea, v, self._fric, self._inertia, gain, dt, self.estimate)
        self._held = issued is not None
        if self._held:
            if self.delay_ticks:  # the firmware's hold: the first torque was held for the delay before the run
                if not self._queue:
                    self._queue.extend(np.array(issued) for _ in range(self.delay_ticks))
                self._queue.append(np.array(issued))
                issued = self._queue.popleft()
            self._v0[:], self._tau0[:] = v, issued


class LoadAware(Controller):
    """A controller with the sensed load's known terms and the residual observer's estimate added to its torque
    (module docstring).

    Parameters
    ----------
    inner : Controller
        The controller (one that :attr:`~exo_pin.controllers.base.Controller.adds_load`).
    sensor : LoadSensor or None
        What it senses of the load (None: nothing, the observer alone).
    observer : ResidualObserver or None
        The residual observer, or None.
    """

    def __init__(self, inner: Controller, sensor: LoadSensor | None, observer: ResidualObserver | None = None) -> None:
        super().__init__()
        self.inner, self.sensor, self.observer = inner, sensor, observer
        self.name, self.torque_pd, self.adds_load = inner.name, inner.torque_pd, True
        drives = observer.robot.actuators if observer is not None else None
        self._deliver = (lambda tau, v: tau) if drives is None else drives.saturate
        self._issued: dict[float, Vector] = {}  # the last ticks' commands less the sensed terms: compute stays pure

    def reset(self) -> None:  # noqa: D102 (Controller's)
        super().reset()
        self.inner.reset()
        for part in (self.sensor, self.observer):
            if part is not None:
                part.reset()
        self._issued.clear()

    def record(self):  # noqa: D102
        return self.inner.record()

    def run_record(self, values, plant_model):  # noqa: D102
        return self.inner.run_record(values, plant_model)

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:  # noqa: D102
        self.inner.advance(dt, t, q, v, ref)
        if self.observer is not None:
            self.observer.update(dt, q, v, self._issued.get(t))
            self._issued.clear()

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:  # noqa: D102
        sensed = self.sensor.bias(t, q, v) if self.sensor is not None else np.zeros(q.size)
        known = sensed if self.observer is None else sensed + self.observer.estimate
        self.inner.carry_load(known)
        tau = self.inner.compute(t, q, v, ref)
        split = self.inner.last_split
        self.last_split = None if split is None else (split[0] + known, split[1])
        out = tau + known
        if self.observer is not None:  # what the drives deliver less the sensed terms, for the observer's residual
            self._issued[t] = self._deliver(out, v) - sensed
        return out

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference):  # noqa: D102
        return self.inner.feedback_jacobian(t, q, v, ref)


def load_aware(controller: Controller, plant, trajectory, rate_hz: float, mode: str, seed: int = 0,
               insole: Insole | None = None, imu: PelvisImu | None = None,
               observer_hz: float | None = None, terms=TERMS, delay_ticks: int = 0,
               scheme: str | None = None) -> Controller:
    """``controller`` with the sensed load's known terms and the residual observer, where the plant carries a load
    and the controller :attr:`~exo_pin.controllers.base.Controller.adds_load`; else ``controller`` itself.

    Parameters
    ----------
    controller : Controller
    plant : Plant
        Its :attr:`~exo_pin.sim.plant.Plant.load` is what is sensed.
    trajectory : Trajectory
        The run's reference (its samples at ``rate_hz`` are the sensor's).
    rate_hz : float
        The control rate.
    mode : {"none", "insole", "exact"}
    seed : int, optional
    insole, imu : optional
        The sensors (default :class:`Insole`, :class:`PelvisImu`).
    observer_hz : float or None, optional
        The residual observer's bandwidth, Hz; 0 for none; default :data:`OBSERVER_HZ` with ``insole``, none with
        ``exact`` (the true load leaves nothing to observe) and ``none`` (the load a disturbance for the feedback).
    terms : collection of str, optional
        With ``insole``, the known terms added (:class:`LoadSensor`).
    delay_ticks : int, optional
        The digital loop's delay (:attr:`exo_pin.sampling.DigitalLoop.delay_ticks`; 0 without it), for the observer.
    scheme : str, optional
        The run's integration scheme: ``radau`` integrates without ticks, where the insole's readings and the
        observer's updates have no meaning, and is refused with them.

    Returns
    -------
    Controller

    Raises
    ------
    ExoPinError
        Another mode, a negative bandwidth, the insole or the observer under ``radau``.
    """
    if mode not in SENSING:
        raise ExoPinError(f"--grf-sensing: expected one of {', '.join(SENSING)}, got {mode!r}", option="--grf-sensing")
    hz = (OBSERVER_HZ if mode == "insole" else 0.0) if observer_hz is None else observer_hz
    if not (math.isfinite(hz) and hz >= 0.0):
        raise ExoPinError(f"--observer-hz: expected a bandwidth >= 0 (0: none), got {hz!r}", option="--observer-hz")
    if plant.load is None or not controller.adds_load or (mode == "none" and hz == 0.0):
        return controller
    if scheme == "radau" and (mode == "insole" or hz > 0.0):
        raise ExoPinError("--scheme radau: integrates without control ticks, where the insole's readings and the "
                          "residual observer's updates have no meaning; use a fixed-step scheme, or --grf-sensing exact "
                          "or none without --observer-hz", option="--scheme")
    sensor = None
    if mode != "none":
        times = trajectory.resample(rate_hz).t
        load = plant.load.sampled(plant.robot, times, None if plant.model is plant.robot.model else plant.model)
        sensor = LoadSensor(load, mode, insole, imu, seed, terms)
    observer = ResidualObserver(plant.robot, hz, delay_ticks) if hz > 0.0 else None  # the nominal leg (the plant's may differ)
    return LoadAware(controller, sensor, observer)

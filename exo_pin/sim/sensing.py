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

A controller that :attr:`~exo_pin.controllers.base.Controller.adds_load` (the model-based ones and the hybrid) gets
the sensed load's known terms in closed form (:class:`LoadAware`): the bias the load adds to the fixed-base leg's
dynamics (:mod:`exo_pin.stance.load`) at the measured state, with the sensed wrench on the sole (``heel`` frame, its
own axes) and the sensed pelvis (the IMU's readings, which are all the joint torques depend on: the equivalence
principle puts gravity and the linear acceleration together). The learned models keep predicting the leg they were
trained on; the known terms are added beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..controllers.base import Controller, Reference
from ..errors import ExoPinError

__all__ = ["SENSING", "Insole", "PelvisImu", "LoadSensor", "LoadAware", "load_aware"]

SENSING = ("none", "insole", "exact")
"""``--grf-sensing``'s choices."""

Vector = NDArray[np.float64]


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

    Raises
    ------
    ExoPinError
        Another mode.
    """

    def __init__(self, load, mode: str, insole: Insole | None = None, imu: PelvisImu | None = None,
                 seed: int = 0) -> None:
        if mode not in ("exact", "insole"):
            raise ExoPinError(f"--grf-sensing: a sensor is exact or insole, got {mode!r}", option="--grf-sensing")
        self.load, self.mode = load, mode
        self.insole, self.imu = insole or Insole(), imu or PelvisImu()
        self.rng = np.random.default_rng(seed)
        self.reset()

    def reset(self) -> None:
        """Forget the readings (a new run)."""
        self.readings: list[tuple[float, Vector, Vector]] = []  # (time, normal force, centre of pressure)
        self.next_reading = float(self.load.t[0])
        self.omega: Vector | None = None
        self.alpha = np.zeros(3)
        self.last_t: float | None = None

    def index(self, t: float) -> int:
        """The run's sample at time ``t``.

        Parameters
        ----------
        t : float

        Returns
        -------
        int
        """
        k = int(np.searchsorted(self.load.t, t + 1e-9, side="right")) - 1
        return min(max(k, 0), self.load.t.size - 1)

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

    def _insole(self, t: float, k: int, q: Vector) -> tuple[Vector, Vector] | None:
        """The latest insole reading older than the delay, as a wrench on the sole; None before the first."""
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
        if not usable:
            return None
        _, force, cop = usable[-1]
        return force, cop

    def _pelvis(self, t: float, k: int) -> tuple[Vector, Vector, Vector]:
        """The IMU's pelvis as a free flyer (q, v, a) in its own axes: the specific force as the acceleration
        against gravity, the pelvis at the origin (the joint torques do not depend on where it is)."""
        true = self.load.base_motion(k)
        R, imu = true.rotation, self.imu
        g = np.array(self.load.model.gravity.linear)
        omega = R.T @ true.angular_velocity + imu.gyro_noise_rad_s * self.rng.standard_normal(3)
        specific = R.T @ (true.acceleration - g) + imu.accel_noise_m_s2 * self.rng.standard_normal(3)
        if self.omega is not None and t > self.last_t:
            dt = t - self.last_t
            blend = 1.0 - math.exp(-2.0 * math.pi * imu.alpha_cutoff_hz * dt)
            self.alpha = self.alpha + blend * ((omega - self.omega) / dt - self.alpha)
        self.omega, self.last_t = omega, t
        return (np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), np.concatenate([np.zeros(3), omega]),
                np.concatenate([specific + g, self.alpha]))  # the body twist's derivative, at zero linear velocity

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
        reading = self._insole(t, k, q)
        force, cop = reading if reading is not None else (np.zeros(3), np.zeros(3))
        qb, vb, ab = self._pelvis(t, k)
        return self.load.free_bias(qb, vb, ab, q, v, force, cop, np.zeros(3), False, "heel")


class LoadAware(Controller):
    """A controller with the sensed load's known terms added to its torque (module docstring).

    Parameters
    ----------
    inner : Controller
        The controller (one that :attr:`~exo_pin.controllers.base.Controller.adds_load`).
    sensor : LoadSensor
        What it knows of the load.
    """

    def __init__(self, inner: Controller, sensor: LoadSensor) -> None:
        super().__init__()
        self.inner, self.sensor = inner, sensor
        self.name, self.torque_pd, self.adds_load = inner.name, inner.torque_pd, True

    def reset(self) -> None:  # noqa: D102 (Controller's)
        super().reset()
        self.inner.reset()
        self.sensor.reset()

    def record(self):  # noqa: D102
        return self.inner.record()

    def run_record(self, values, plant_model):  # noqa: D102
        return self.inner.run_record(values, plant_model)

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:  # noqa: D102
        self.inner.advance(dt, t, q, v, ref)

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:  # noqa: D102
        tau = self.inner.compute(t, q, v, ref)
        known = self.sensor.bias(t, q, v)
        split = self.inner.last_split
        self.last_split = None if split is None else (split[0] + known, split[1])
        return tau + known

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference):  # noqa: D102
        return self.inner.feedback_jacobian(t, q, v, ref)


def load_aware(controller: Controller, plant, trajectory, rate_hz: float, mode: str, seed: int = 0,
               insole: Insole | None = None, imu: PelvisImu | None = None) -> Controller:
    """``controller`` with the sensed load's known terms, where the plant carries a load, the controller
    :attr:`~exo_pin.controllers.base.Controller.adds_load` and ``mode`` senses one; else ``controller`` itself.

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

    Returns
    -------
    Controller

    Raises
    ------
    ExoPinError
        Another mode.
    """
    if mode not in SENSING:
        raise ExoPinError(f"--grf-sensing: expected one of {', '.join(SENSING)}, got {mode!r}", option="--grf-sensing")
    if mode == "none" or plant.load is None or not controller.adds_load:
        return controller
    times = trajectory.resample(rate_hz).t
    load = plant.load.sampled(plant.robot, times, None if plant.model is plant.robot.model else plant.model)
    return LoadAware(controller, LoadSensor(load, mode, insole, imu, seed))

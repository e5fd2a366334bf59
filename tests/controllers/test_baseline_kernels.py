"""The compiled ticks of ``smc``, ``adaptive`` and ``lqr`` against the numpy implementations they
replaced: the same torques, splits, Jacobians and controller states to rounding (1e-12 of the
torque's scale), on random states, and over whole closed-loop runs (implicit; and zoh with the
digital loop and the digital designs) to RUN_TOL, which is measured from the loop's growth of rounding.

The ``Reference*`` classes below are the numpy implementations as they were before the compiled
ticks (exo_pin/controllers/smc.py, adaptive.py, lqr.py at commit 6d5aef3), kept here verbatim but
for their docstrings, so the comparison does not depend on the repository's history.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.controllers import Reference, make_controller
from exo_pin.controllers.adaptive import Adaptive, InertialCoordinates, link_parameters
from exo_pin.controllers.base import Controller
from exo_pin.controllers.lqr import _delayed_dlqr, linearization
from exo_pin.controllers.tuning import digital_setting, paper_setting
from exo_pin.errors import ExoPinError
from exo_pin.leg.dynamics import mass_matrix
from exo_pin.leg.subject import Subject
from exo_pin.paper import HYBRID_KP, HYBRID_KV
from exo_pin.sampling import DigitalLoop, Sampling
from exo_pin.sim.simulator import Plant, simulate
from exo_pin.studies.robustness import movement_trajectories

TOL = 1e-12
"""Largest difference of one tick, relative to the compared quantity's scale max(1, max |x|) (a torque's
split: the torque's). Measured worst, 2-core Xeon, numba for the host and for ``generic``: 7.9e-15."""
RUN_TOL = 1e-11
"""Largest difference over a closed-loop run, on the same scales. The compiled and the numpy ticks are not
the same operations (their last bits differ), and a loop carries a last-bit difference forward and grows
it. Measured (issue 33, benchmarks/ulp_growth.py: the numpy run against itself with q and v perturbed by one
ulp, +-2^-52 at random, at every tick, three seeds) the loop turns such rounding into at most 1.6e-13
(lqr_digital v; adaptive tau_fb 4.0e-14); the compiled runs differ from the numpy ones by at most 2.3e-14
(adaptive tau_fb; the split measured on its own scale, 1, it was 1.03e-12 and failed the old 1e-12).
RUN_TOL is 60 times the growth, for CPUs whose libm and BLAS round otherwise."""


# --- The numpy implementations before the compiled ticks ---------------------------------------

class ReferenceSlidingMode(Controller):
    name = "smc"

    def __init__(self, robot, lam=20.0, bandwidth=200.0, model_error=0.5, eta0=1.0, control_rate_hz=1000.0,
                 compensate_friction=True):
        super().__init__()
        n = robot.nv
        self.model, self.data = robot.model, robot.model.createData()
        if not (np.isfinite(control_rate_hz) and control_rate_hz > 0):
            raise ExoPinError(f"control_rate_hz: must be positive, got {control_rate_hz!r}")
        if not (np.isfinite(model_error) and model_error >= 0):
            raise ExoPinError(f"model_error: must be >= 0 and finite, got {model_error!r}")
        self.lam, omega, self.eta0 = (np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()
                                      for x in (lam, bandwidth, eta0))
        for name, x in (("lam", self.lam), ("bandwidth", omega), ("eta0", self.eta0)):
            if not np.all(np.isfinite(x)) or np.any(x <= 0):
                raise ExoPinError(f"{name}: must be positive and finite")
        self.omega = np.minimum(omega, control_rate_hz / 5.0)
        self.model_error = float(model_error)
        self.friction = robot.friction if compensate_friction else None
        self._zero = np.zeros(n)
        self.reset()

    def reset(self):
        super().reset()
        self.peak = np.zeros_like(self.lam)

    def demand(self, ref):
        return np.abs(ref.qdd - pin.aba(self.model, self.data, ref.q, ref.qd, self._zero))

    def switching_gain(self, ref):
        return self.eta0 + self.model_error * np.maximum(self.peak, self.demand(ref))

    def advance(self, dt, t, q, v, ref):
        self.peak = np.maximum(self.peak, self.demand(ref))

    def _terms(self, q, v, ref):
        e, de = ref.q - q, ref.qd - v
        s = de + self.lam * e
        eta = self.switching_gain(ref)
        phi = eta / self.omega
        return ref.qdd + self.lam * de + eta * np.clip(s / phi, -1.0, 1.0), s, phi

    def compute(self, t, q, v, ref):
        a, _, _ = self._terms(q, v, ref)
        tau = pin.rnea(self.model, self.data, q, v, a).copy()
        if self.friction is not None:
            tau += self.friction.torque(v)
        return tau

    def feedback_jacobian(self, t, q, v, ref):
        _, s, phi = self._terms(q, v, ref)
        g = np.where(np.abs(s) < phi, self.omega, 0.0)
        M = mass_matrix(self.model, self.data, q)
        kq = -M * (g * self.lam)
        kv = -M * (self.lam + g)
        if self.friction is not None:
            kv += np.diag(self.friction.dtorque_dv(v))
        return kq, kv


class ReferenceAdaptive(Controller):
    name = "adaptive"
    record = Adaptive.record  # the run keeps the estimate as the compiled controller's run does
    run_record = Adaptive.run_record

    def __init__(self, robot, lam=HYBRID_KP / HYBRID_KV, kd=HYBRID_KV, gamma=200.0, adapt_bandwidth=20.0,
                 dead_zone=5e-3, sigma=0.0, bound=3.0, compensate_friction=True):
        super().__init__()
        n = robot.nv
        self.model, self.data = robot.model, robot.model.createData()
        self.lam = np.broadcast_to(np.asarray(lam, dtype=float), (n,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (n,)).copy()
        self.dead_zone = np.broadcast_to(np.asarray(dead_zone, dtype=float), (n,)).copy()
        if np.any(self.lam <= 0) or np.any(self.kd <= 0):
            raise ExoPinError("lam, kd: must be positive")
        for key, x in (("gamma", gamma), ("sigma", sigma)):
            if not (np.isfinite(x) and x >= 0):
                raise ExoPinError(f"{key}: must be >= 0 and finite, got {x!r}")
        if not (np.isfinite(adapt_bandwidth) and adapt_bandwidth > 0):
            raise ExoPinError(f"adapt_bandwidth: must be positive, got {adapt_bandwidth!r}")
        if not np.all(np.isfinite(self.dead_zone)) or np.any(self.dead_zone < 0):
            raise ExoPinError("dead_zone: must be >= 0 and finite")
        self.coords = InertialCoordinates(link_parameters(self.model), bound)
        masses = np.repeat([self.model.inertias[i + 1].mass for i in self.coords.links], 10)
        self.gain = float(gamma) * masses
        self.adapt_bandwidth, self.sigma = float(adapt_bandwidth), float(sigma)
        self.armature = np.array(self.model.armature, dtype=float)
        self.friction = robot.friction if compensate_friction else None
        self.reset()

    def reset(self):
        super().reset()
        self.phi = self.coords.phi0.copy()
        self.estimate = self.coords.to_theta(self.phi)

    def _regressor(self, q, v, w, a):
        m, d = self.model, self.data
        Y = pin.computeJointTorqueRegressor(m, d, q, np.zeros_like(v), a).copy()
        Yp = pin.computeJointTorqueRegressor(m, d, q, v + w, np.zeros_like(a)).copy()
        Ym = pin.computeJointTorqueRegressor(m, d, q, v - w, np.zeros_like(a))
        Y += 0.25 * (Yp - Ym)
        return Y

    def _terms(self, q, v, ref):
        e, de = ref.q - q, ref.qd - v
        a_r = ref.qdd + self.lam * de
        s = de + self.lam * e
        return self._regressor(q, v, ref.qd + self.lam * e, a_r), a_r, s

    def compute(self, t, q, v, ref):
        Y, a_r, s = self._terms(q, v, ref)
        ff = Y @ self.estimate + self.armature * a_r
        if self.friction is not None:
            ff += self.friction.torque(v)
        fb = self.kd * s
        self.last_split = (ff, fb)
        return ff + fb

    def phi_rate(self, Y, s):
        Yp = self.coords.regressor(Y)
        s_dz = s - np.clip(s, -self.dead_zone, self.dead_zone)
        norm = 1.0 + float(np.sum(Yp * Yp * self.gain)) / (float(self.kd.min()) * self.adapt_bandwidth)
        rate = self.gain * (Yp.T @ s_dz) / norm
        if self.sigma:
            rate -= self.sigma * (self.phi - self.coords.phi0)
        return rate

    def advance(self, dt, t, q, v, ref):
        Y, _, s = self._terms(q, v, ref)
        self.phi = self.coords.project(self.phi + dt * self.phi_rate(Y, s))
        self.estimate = self.coords.to_theta(self.phi)

    def feedback_jacobian(self, t, q, v, ref):
        M = mass_matrix(self.model, self.data, q)
        kq = -np.diag(self.kd * self.lam)
        kv = -np.diag(self.kd) - M * self.lam
        if self.friction is not None:
            kv += np.diag(self.friction.dtorque_dv(v))
        return kq, kv


class ReferenceLQR(Controller):
    name = "lqr"

    def __init__(self, robot, Q=None, R=None, q0=None, compensate_friction=True, feedforward="inertial",
                 rate_hz=None, delay_ticks=0):
        import control

        super().__init__()
        n = robot.nv
        if feedforward not in ("inertial", "gravity"):
            raise ExoPinError(f"feedforward: expected inertial or gravity, got {feedforward!r}")
        Q = np.concatenate([np.full(n, 1e6), np.full(n, 1e2)]) if Q is None else np.asarray(Q, dtype=float)
        R = np.ones(n) if R is None else np.asarray(R, dtype=float)
        Q = np.diag(Q) if Q.ndim == 1 else Q
        R = np.diag(R) if R.ndim == 1 else R
        if Q.shape != (2 * n, 2 * n) or R.shape != (n, n):
            raise ExoPinError(f"Q, R: expected {2 * n}x{2 * n} and {n}x{n}, got {Q.shape} and {R.shape}")
        self.A, self.B = linearization(robot, q0)
        self.delay_ticks = int(delay_ticks) if rate_hz is not None else 0
        if rate_hz is None:
            K, _, _ = control.lqr(self.A, self.B, Q, R)
        else:
            K = _delayed_dlqr(self.A, self.B, Q, R, 1.0 / float(rate_hz), self.delay_ticks)
        self.K = np.asarray(K)
        self.Kq, self.Kv = self.K[:, :n].copy(), self.K[:, n:2 * n].copy()
        self.Ku = [self.K[:, 2 * n + i * n:2 * n + (i + 1) * n].copy() for i in range(self.delay_ticks)]
        self.model, self.data = robot.model, robot.model.createData()
        self.friction = robot.friction if compensate_friction else None
        self.reset()
        q_lin = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
        self.M0 = mass_matrix(self.model, self.data, q_lin) if feedforward == "inertial" else None

    def compute(self, t, q, v, ref):
        ff = pin.computeGeneralizedGravity(self.model, self.data, ref.q).copy()
        if self.M0 is not None:
            ff += self.M0 @ ref.qdd
        if self.friction is not None:
            ff += self.friction.torque(ref.qd)
        fb = self._feedback(q, v, ref)
        self.last_split = (ff, fb)
        return ff + fb

    def _feedback(self, q, v, ref):
        fb = self.Kq @ (ref.q - q) + self.Kv @ (ref.qd - v)
        for Ku, u in zip(self.Ku, self._in_flight):
            fb = fb - Ku @ u
        return fb

    def reset(self):
        super().reset()
        self._in_flight = deque(np.zeros(self.Kq.shape[0]) for _ in range(self.delay_ticks))

    def advance(self, dt, t, q, v, ref):
        if self.delay_ticks:
            self._in_flight.append(self._feedback(q, v, ref))
            self._in_flight.popleft()

    def feedback_jacobian(self, t, q, v, ref):
        return -self.Kq, -self.Kv


REFERENCE = {"smc": ReferenceSlidingMode, "adaptive": ReferenceAdaptive, "lqr": ReferenceLQR}


# --- Fixtures and helpers ---------------------------------------------------------------------

SUBJECT = Subject.from_imperial(70, 170)


@pytest.fixture(scope="module")
def leg():
    """The bench's leg (exo_pin.studies.bench), and the same leg with the default actuators."""
    return exo_pin.load_subject(SUBJECT), exo_pin.load_subject(SUBJECT, actuators="default")


CASES = ["smc", "adaptive", "lqr", "lqr_digital", "smc_digital", "adaptive_digital",
         "smc_bare", "adaptive_bare", "lqr_gravity"]
"""A controller by name, ``_digital`` for its digital design on the leg with actuators, ``_bare``
without friction compensation, ``lqr_gravity`` with the quasi-static feedforward."""


def pair(case: str, leg):
    """(new, reference) controllers of ``case`` with the same gains."""
    robot, robot_act = leg
    name, _, variant = case.partition("_")
    if variant == "digital":
        robot, loop = robot_act, DigitalLoop()
        options = dict(digital_setting(robot, 1000.0, loop)[name])
        new = make_controller(name, robot, sampling=Sampling(digital=loop))
    else:
        options = dict(paper_setting(robot, control_rate_hz=1000.0)[name])
        extra = ({"compensate_friction": False} if variant == "bare" else
                 {"feedforward": "gravity"} if variant == "gravity" else {})
        options.update(extra)
        new = make_controller(name, robot, **extra)
    return new, REFERENCE[name](robot, **options)


def assert_close(new, old, what: str, tol: float = TOL, scale_of=None) -> float:
    """|new - old| <= tol max(1, max |scale_of|) (default: ``old``'s own scale); returns the largest
    difference over that scale. A torque's split is compared on the torque's scale: its parts can be
    small differences of large terms."""
    new, old = np.asarray(new), np.asarray(old)
    assert new.shape == old.shape, (what, new.shape, old.shape)
    scale = max(1.0, float(np.abs(old if scale_of is None else scale_of).max()))
    err = float(np.abs(new - old).max()) / scale
    assert err <= tol, f"{what}: difference {err:.3g} of the scale {scale:.3g}"
    return err


def random_tick(rng, robot):
    q = robot.random_configuration(rng)
    return q, rng.normal(size=robot.nv), Reference(q + rng.normal(scale=0.05, size=robot.nv),
                                                    rng.normal(size=robot.nv), rng.normal(scale=20.0, size=robot.nv))


def compare_tick(new, old, q, v, ref, where: str) -> None:
    tau = old.compute(0.0, q, v, ref)
    assert_close(new.compute(0.0, q, v, ref), tau, f"{where} tau")
    if old.last_split is not None:
        for k, (a, b) in enumerate(zip(new.last_split, old.last_split)):
            assert_close(a, b, f"{where} split[{k}]", scale_of=tau)
    else:
        assert new.last_split is None
    for k, (a, b) in enumerate(zip(new.feedback_jacobian(0.0, q, v, ref), old.feedback_jacobian(0.0, q, v, ref))):
        assert_close(a, b, f"{where} jacobian[{k}]")


# --- Parity ------------------------------------------------------------------------------------

@pytest.mark.parametrize("case", CASES)
def test_the_compiled_tick_is_the_numpy_tick_on_random_states(case, leg):
    """compute, last_split and feedback_jacobian agree on random states, and keep agreeing while
    ``advance`` moves the controllers' own states (peak demand, estimate, torques in flight);
    ``reset`` returns both to the start."""
    new, old = pair(case, leg)
    rng = np.random.default_rng(7)
    robot = leg[1] if case.endswith("digital") else leg[0]
    for k in range(30):
        q, v, ref = random_tick(rng, robot)
        compare_tick(new, old, q, v, ref, f"{case} #{k}")
        new.advance(1e-3, 0.0, q, v, ref)
        old.advance(1e-3, 0.0, q, v, ref)
        if old.estimate is not None:
            assert_close(new.estimate, old.estimate, f"{case} #{k} estimate")
    if hasattr(old, "peak"):
        np.testing.assert_array_equal(new.peak, old.peak)
    new.reset()
    old.reset()
    q, v, ref = random_tick(rng, robot)
    compare_tick(new, old, q, v, ref, f"{case} after reset")


@pytest.fixture(scope="module")
def walking():
    return movement_trajectories("walking_slow", SUBJECT, walking_seconds=1.0)["walking_slow"]


@pytest.mark.parametrize("name", ["smc", "adaptive", "lqr"])
@pytest.mark.parametrize("setting", ["implicit", "digital"])
def test_the_compiled_tick_is_the_numpy_tick_over_a_closed_loop_run(name, setting, leg, walking):
    """1 s of slow walking, implicit (the paper's setting) and zoh with the digital loop and the
    digital designs on the leg with actuators: the recorded run is the same to rounding (RUN_TOL)."""
    case = name if setting == "implicit" else f"{name}_digital"
    new, old = pair(case, leg)
    robot = leg[1] if setting == "digital" else leg[0]
    sampling = Sampling() if setting == "implicit" else Sampling(digital=DigitalLoop())
    a, b = simulate(new, Plant(robot), walking, sampling), simulate(old, Plant(robot), walking, sampling)
    assert not a.diverged and not b.diverged, (a.message, b.message)
    for key in ("q", "v", "tau", "tau_ff", "tau_fb", "estimate", "v_est"):
        x, y = getattr(a, key, None), getattr(b, key, None)
        if y is None:
            assert x is None, key
            continue
        assert_close(x, y, f"{case} run {key}", RUN_TOL, b.tau if key.startswith("tau") else None)


# --- The fast paths' guards --------------------------------------------------------------------

@pytest.mark.parametrize("case", ["smc", "adaptive", "lqr_digital"])
def test_other_arrays_take_the_converting_path_and_wrong_shapes_are_refused(case, leg):
    """Lists, float32 and strided views give the same torques as contiguous float64 vectors (the
    kernels refuse them and the controller converts); vectors of another length are refused."""
    new, _ = pair(case, leg)
    robot = leg[1] if case.endswith("digital") else leg[0]
    rng = np.random.default_rng(3)
    q, v, ref = random_tick(rng, robot)
    want = new.compute(0.0, q, v, ref)
    kq, kv = new.feedback_jacobian(0.0, q, v, ref)
    wide = np.zeros((5, 2 * robot.nv))
    for k, x in enumerate((q, v, *ref)):
        wide[k, ::2] = x
    strided = wide[:, ::2]
    variants = {
        "lists": (list(q), list(v), Reference(*map(list, ref))),
        "strided": (strided[0], strided[1], Reference(strided[2], strided[3], strided[4])),
    }
    for label, (qq, vv, rr) in variants.items():
        np.testing.assert_array_equal(new.compute(0.0, qq, vv, rr), want, err_msg=label)
        jq, jv = new.feedback_jacobian(0.0, qq, vv, rr)
        np.testing.assert_array_equal(jq, kq, err_msg=label)
        np.testing.assert_array_equal(jv, kv, err_msg=label)
    f32 = new.compute(0.0, q.astype(np.float32), v, ref)
    np.testing.assert_allclose(f32, new.compute(0.0, q.astype(np.float32).astype(float), v, ref), rtol=0, atol=0)
    short = Reference(ref.q, ref.qd, ref.qdd[:-1])
    for bad in ((q[:-1], v, ref), (q, v, short), (np.zeros((2, robot.nv)), v, ref)):
        with pytest.raises(ValueError):
            new.compute(0.0, *bad)
        if bad[0] is not q and case != "lqr_digital":  # LQR's Jacobian is its constant gains
            with pytest.raises(ValueError):
                new.feedback_jacobian(0.0, *bad)
    with pytest.raises(ValueError):  # what each advance reads: smc the reference, the others the state too
        new.advance(1e-3, 0.0, q, v, short) if case == "smc" else new.advance(1e-3, 0.0, q[:-1], v, ref)


def test_the_torque_is_a_new_array_and_the_split_adds_up(leg):
    """Each call returns a new array (the simulator keeps it); last_split is (ff, fb) with ff + fb = tau."""
    rng = np.random.default_rng(5)
    q, v, ref = random_tick(rng, leg[0])
    for name in ("smc", "adaptive", "lqr"):
        c = make_controller(name, leg[0])
        a = c.compute(0.0, q, v, ref)
        keep = a.copy()
        b = c.compute(0.0, q + 0.1, v, ref)
        assert not np.shares_memory(a, b)
        np.testing.assert_array_equal(a, keep)
        if c.last_split is not None:
            ff, fb = c.last_split
            np.testing.assert_array_equal(ff + fb, b)


def test_adaptive_compute_follows_an_estimate_set_by_hand(leg):
    """The estimate's models follow ``estimate`` when it is replaced (not only through advance)."""
    robot = leg[0]
    new, old = pair("adaptive", leg)
    rng = np.random.default_rng(11)
    theta = link_parameters(robot.model) * 1.1
    new.estimate, old.estimate = theta.copy(), theta.copy()
    q, v, ref = random_tick(rng, robot)
    assert_close(new.compute(0.0, q, v, ref), old.compute(0.0, q, v, ref), "estimate by hand")

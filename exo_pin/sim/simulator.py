"""Closed-loop simulation of any controller against a plant.

The plant is Pinocchio forward dynamics with joint friction (eq 40), the model's armature,
optionally with mismatched mass properties, sensor noise and torque limits. Four schemes, each
documented by what it integrates; the controller is never modified:

``implicit`` (default: the paper's continuous-time loop, as a variable-step Simulink run
    approximates it). Fixed step h = 1 / control rate; Newmark's scheme with gamma = 1,
    beta = 1/2 (unconditionally stable, damping the stiff modes), linearised in the stiff
    terms: the controller's feedback Jacobian K_q = d tau/dq, K_v = d tau/dv
    (:meth:`~exo_pin.controllers.base.Controller.feedback_jacobian`) and the friction slope F':
    ``(M - h (K_v - F') - h^2/2 K_q) dv = h (tau_1 - f(v) - nle + h K_q v)``, then
    q += h v + h dv / 2, v += dv, where tau_1 is the controller's output with the next
    sample's reference at the current state (so the feedback does not lag the reference).
    Stable for any stiffness (the hybrid's Kp = 3000,
    Kv = 250 N m/rad on a foot of 1e-3 kg m^2; the Coulomb tanh at omega_brk/10); the
    feedback is evaluated at the end of the step, as in "stable PD" (Tan, Liu & Turk 2011).
``explicit``: ABA at the sample, then q += h v + h^2 a / 2, v += h a (exact for a constant
    acceleration over the step), for loops that are not stiff (CTC, whose error poles sit at
    -20 rad/s). Refused, not silently replaced, when the linearised loop's step matrix has a
    spectral radius above 1 at this rate.
``zoh``: a digital controller at the control rate, its torque held between samples, the plant
    integrated with ``substeps`` implicit-in-friction steps per sample. Unstable gains for the
    rate diverge, as they would on hardware.
``radau``: scipy's stiff variable-step Radau IIA of the continuous loop (slow; the reference).

The rate, the scheme and the digital loop come as one :class:`~exo_pin.sampling.Sampling`. Its digital
loop (:class:`~exo_pin.sampling.DigitalLoop`, with ``zoh``) puts the firmware between the plant
and the controller: encoder counts, a velocity estimated from them, the torque held one or more
ticks late (:mod:`exo_pin.sampling`). A robot with an actuator set (:mod:`exo_pin.leg.actuators`)
saturates the torque the drives deliver at the sample's speed, in every scheme.

The three fixed-step schemes share one loop over the samples: record the state, check it for
divergence, measure it (with the plant's sensor noise), call the controller at the sample
(timed, then clipped to the torque limits), record the torque, advance the plant to the next
sample with the scheme's step function (``_STEPS[scheme]``; the implicit step also clips its
end-of-step torque and zeroes the Jacobian rows of saturated joints, the explicit one checks
its stability at the first sample), then let the controller advance its own state.
A non-finite state or a tracking error above ``runaway_error_rad`` stops a fixed-step run: the
result says ``diverged`` with a message, and holds the samples up to that point (the
non-finite sample is dropped, the runaway one kept). ``radau`` runs to the end and says
``diverged`` if the solver failed or the error exceeded ``runaway_error_rad``. Every scheme
builds its :class:`SimResult` with the same assembler.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..controllers.base import Controller, Reference
from ..errors import ExoPinError
from ..leg import dynamics as dyn
from ..leg.friction import StribeckFriction
from ..motion.trajectory import Trajectory
from ..sampling import SCHEMES, Sampling
from ..util.arguments import is_whole, of_type
from ..util.reading import shown
from . import plant_kernels as pk
from .carried import human_torques, ideal_torques, sampled_load
from .firmware import Firmware
from .plant import Plant, mismatched_model
from .results import SimResult, check_run

__all__ = ["Plant", "simulate", "SCHEMES", "mismatched_model", "PROGRESS_TICKS",  # Plant: from exo_pin.sim.plant
           "MAX_SUBSTEPS", "MAX_PLANT_STEPS"]

Vector = NDArray[np.float64]


def _explicit_stable(plant: Plant, data: pin.Data, kq: Vector, kv: Vector, q: Vector, h: float) -> tuple[bool, float]:
    """Whether the explicit step is stable for the loop linearised at q: (ok, spectral radius)."""
    Minv = np.linalg.inv(dyn.mass_matrix(plant.model, data, q))
    n = q.size
    Bq, Bv = Minv @ kq, Minv @ kv  # the linearised loop a = Bq q + Bv v
    # One explicit step (q += h v + h^2 a / 2, v += h a) as a matrix on (q, v).
    S = np.block([[np.eye(n) + 0.5 * h * h * Bq, h * np.eye(n) + 0.5 * h * h * Bv], [h * Bq, np.eye(n) + h * Bv]])
    rho = float(np.abs(np.linalg.eigvals(S)).max())
    return rho <= 1.0 + 1e-9, rho


def _saturate(tau: Vector, limit: Vector | None) -> Vector:
    """``tau`` clipped to +-``limit`` (no limit: ``tau`` itself)."""
    return tau if limit is None else np.clip(tau, -limit, limit)


@dataclass(eq=False)
class _Loop:
    """What a fixed-step scheme's step reads: the run's constants, the plant's model and workspace."""

    controller: Controller
    plant: Plant
    traj: Trajectory
    h: float
    substeps: int
    control_rate_hz: float
    model: pin.Model = field(init=False)
    data: pin.Data = field(init=False)
    friction: StribeckFriction | None = field(init=False)
    limit: Vector | None = field(init=False)
    load: object = field(init=False)  # the stance load at the run's samples (exo_pin.stance.load.SampledLoad), or None
    human: Vector | None = field(init=False)  # the wearer's torque at each sample (Plant.human_share), or None

    def __post_init__(self) -> None:
        self.model, self.data = self.plant.model, self.plant.model.createData()
        self.load = sampled_load(self.plant, self.traj)
        self.human = human_torques(self.plant, self.traj, self.load)
        self.friction, self.limit = self.plant.friction, self.plant.torque_limit
        n = self.model.nv
        self.fric = self.friction.packed if self.friction is not None else np.zeros((4, 0))
        self.work = np.zeros((n + 2, n))  # the compiled steps' scratch
        self.drive = np.zeros(n)


# A step advances the plant from sample k to sample k + 1:
#     step(loop, k, q, v, qm, vm, ref, tau, q_out, v_out)
# from the true state (q, v) at sample k, its measurement (qm, vm), the sample's reference and
# the controller's torque at the sample (already limited), writing the state at k + 1 into
# q_out, v_out (the record's next row). Measuring, limiting, recording, the divergence check and
# the controller's own update belong to the shared loop in simulate(); the arithmetic of a step
# is compiled (exo_pin.sim.plant_kernels), between Pinocchio's calls.


def _explicit_step(s: _Loop, k: int, q: Vector, v: Vector, qm: Vector, vm: Vector, ref: Reference,
                   tau: Vector, q_out: Vector, v_out: Vector) -> None:
    """ABA at the sample, then q += h v + h^2 a / 2, v += h a; refused at the first sample if unstable."""
    model, data, fr, h = s.model, s.data, s.friction, s.h
    if k == 0:
        kq, kv = s.controller.feedback_jacobian(s.traj.t[k], qm, vm, ref)
        ok, rho = _explicit_stable(s.plant, data, kq, kv - (np.diag(fr.dtorque_dv(v)) if fr else 0.0), q, h)
        if not ok:
            raise ExoPinError(f"scheme: 'explicit' is unstable for this loop at {s.control_rate_hz:g} Hz "
                             f"(step spectral radius {rho:.3g} > 1); use scheme='implicit'")
    pk.friction_drive(tau, v, s.fric, s.drive)
    drive = s.drive if s.load is None else s.drive - s.load.bias(k, q, v)
    pk.explicit_step(pin.aba(model, data, q, v, drive), q, v, h, q_out, v_out)


def _implicit_step(s: _Loop, k: int, q: Vector, v: Vector, qm: Vector, vm: Vector, ref: Reference,
                   tau: Vector, q_out: Vector, v_out: Vector) -> None:
    """Newmark (gamma = 1, beta = 1/2), linearised in the feedback and the friction slope."""
    model, data, limit, traj = s.model, s.data, s.limit, s.traj
    # Linearise the loop about the end of the step: the controller's output with the next
    # reference at the current measurement, corrected by its Jacobian.
    ref1 = Reference(traj.q[k + 1], traj.qd[k + 1], traj.qdd[k + 1])
    t1 = traj.t[k + 1]
    tau1 = s.controller.compute(t1, qm, vm, ref1)
    kq, kv = s.controller.feedback_jacobian(t1, qm, vm, ref1)
    if s.plant.actuators is not None:  # the drives' envelope at this speed, within any torque limit
        drive = s.plant.actuators.torque_limits(tau1, v)
        limit = drive if limit is None else np.minimum(limit, drive)
    if limit is not None:  # a saturated joint's torque does not respond to its state
        sat = np.abs(tau1) >= limit
        tau1 = _saturate(tau1, limit)
        kq, kv = kq.copy(), kv.copy()
        kq[sat], kv[sat] = 0.0, 0.0
    if s.human is not None:  # the wearer's share, beside the drives
        tau1 = tau1 + s.human[k + 1]
    # The friction's slope is taken at the measured velocity, where the controllers linearise
    # their friction compensation: the two steep slopes (Coulomb tanh, up to 2,000 N m s/rad)
    # cancel as the torques do. At the true velocity, sensor noise of the tanh's width left them
    # apart by up to h * 2,000 on joints of 0.02 kg m^2 and threw the velocity at reversals.
    b = pin.nonLinearEffects(model, data, q, v)
    if s.load is not None:
        b = b + s.load.bias(k, q, v)
    pk.implicit_step(pin.crba(model, data, q), b, tau1, kq, kv, q, v, vm, s.h, s.fric, s.work, q_out, v_out)


def _zoh_step(s: _Loop, k: int, q: Vector, v: Vector, qm: Vector, vm: Vector, ref: Reference,
              tau: Vector, q_out: Vector, v_out: Vector) -> None:
    """``tau`` held over the sample; ``substeps`` semi-implicit Euler steps, implicit in friction."""
    model, data, fric, work = s.model, s.data, s.fric, s.work
    hs = s.h / s.substeps
    q_out[:] = q
    v_out[:] = v
    for _ in range(s.substeps):
        b = pin.nonLinearEffects(model, data, q_out, v_out)
        if s.load is not None:  # the sample's load, at the substep's state
            b = b + s.load.bias(k, q_out, v_out)
        pk.zoh_substep(pin.crba(model, data, q_out), b, tau, q_out, v_out, hs, fric, work)


class _Log:
    """A run's recorded samples, preallocated for the whole trajectory."""

    def __init__(self, n: int, nv: int) -> None:
        self.q, self.v, self.tau, self.ticks = np.zeros((n, nv)), np.zeros((n, nv)), np.zeros((n, nv)), np.zeros(n)
        self.v_est: Vector | None = None
        self.ff: Vector | None = None
        self.fb: Vector | None = None
        self.est: Vector | None = None
        self.cmd = np.zeros((n, nv))  # the commands, before the torque limits and the drives

    def record(self, k: int, tau: Vector, split: tuple[Vector, Vector] | None, own: Vector | None = None) -> None:
        """The torque at sample k and, for controllers that have them, its (feedforward, feedback)
        split and what the controller records of itself (:meth:`Controller.record`)."""
        self.tau[k] = tau
        if own is not None:
            if self.est is None:
                self.est = np.zeros((self.tau.shape[0], own.size))
            self.est[k] = own
        if split is not None:
            if self.ff is None:
                self.ff, self.fb = np.zeros_like(self.tau), np.zeros_like(self.tau)
            self.ff[k], self.fb[k] = split

    def result(self, controller: Controller, plant: Plant, sampling: Sampling, traj: Trajectory, m: int, diverged: bool,
               message: str, load=None) -> SimResult:
        """The :class:`SimResult` of the first ``m`` samples, with their ideal torques (and the
        whole reference's ideal peak, which a run that stopped early did not reach)."""
        sl = slice(0, m)
        ideal = ideal_torques(plant, traj.q, traj.qd, traj.qdd, load)  # load: the run's own sampled_load
        return SimResult(
            controller=getattr(controller, "name", type(controller).__name__), scheme=sampling.scheme,
            control_rate_hz=sampling.rate_hz, t=traj.t[sl], q_ref=traj.q[sl], qd_ref=traj.qd[sl], qdd_ref=traj.qdd[sl],
            q=self.q[sl], v=self.v[sl], tau=self.tau[sl],
            tau_ff=None if self.ff is None else self.ff[sl], tau_fb=None if self.fb is None else self.fb[sl],
            tau_ideal=ideal[sl], tick_us=self.ticks[sl], reference_ideal_peak=np.abs(ideal).max(axis=0),
            diverged=bool(diverged), message=message, subject=_subject(plant),
            record=None if self.est is None else controller.run_record(self.est[sl], plant.model),
            v_est=None if self.v_est is None else self.v_est[sl],
            digital=sampling.digital_summary(),
            actuators=None if plant.actuators is None else plant.actuators.summary(),
            tau_command=self.cmd[sl],
        )


_STEPS = {"implicit": _implicit_step, "explicit": _explicit_step, "zoh": _zoh_step}
assert SCHEMES == (*_STEPS, "radau")  # the setting's schemes (exo_pin.sampling) are the steps here


def simulate(
    controller: Controller,
    plant: Plant,
    trajectory: Trajectory,
    sampling: Sampling | None = None,
    *,
    substeps: int = 10,
    runaway_error_rad: float = 1.0,
    q0: Vector | None = None,
    v0: Vector | None = None,
    progress: bool = False,
) -> SimResult:
    """Run ``controller`` on ``plant`` along ``trajectory`` (resampled to the control rate).

    The plant starts at ``q0``, ``v0``, by default on the reference (q_d(0), qd_d(0)). See the
    module docstring for the schemes.

    Parameters
    ----------
    controller : Controller
        The controller (reset first, never modified otherwise).
    plant : Plant
        The simulated system.
    trajectory : Trajectory
        The reference, with as many joints as the plant.
    sampling : Sampling, optional
        The control rate (the fixed step is its inverse), the digital loop (the firmware between plant and
        controller, :mod:`exo_pin.sampling`) and the integration scheme (:data:`SCHEMES`); default
        ``Sampling()``: 1 kHz, the continuous loop, ``implicit``.
    substeps : int, optional
        Plant steps per sample of ``zoh``: 1-:data:`MAX_SUBSTEPS`, and at most :data:`MAX_PLANT_STEPS` in the run.
    runaway_error_rad : float, optional
        A tracking error above this on any joint, rad, ends the run as diverged.
    q0, v0 : array_like, shape (nv,), optional
        Initial positions and velocities, rad and rad/s (default the reference's).
    progress : bool, optional
        A progress bar on stderr for a run of more than :data:`PROGRESS_TICKS` ticks.

    Returns
    -------
    SimResult
        The samples up to the end (or the divergence), torques, ideal torques and metrics.

    Raises
    ------
    ExoPinError
        ``sampling`` not a :class:`~exo_pin.sampling.Sampling` (which checks the rate, the scheme and the
        digital loop together), a trajectory of another number of joints or too short to be a movement,
        ``substeps`` not a whole number in range, ``q0`` or ``v0`` not ``nv`` numbers, ``radau`` with sensor
        noise, or ``explicit`` on a loop it cannot integrate stably at this rate.
    ResourceError
        A run whose record would not fit the machine's memory (:func:`exo_pin.sim.results.check_run`).

    Examples
    --------
    >>> import exo_pin
    >>> from exo_pin.controllers import make_controller
    >>> from exo_pin.motion.movements import paper_motion
    >>> from exo_pin.sampling import DigitalLoop, Sampling
    >>> from exo_pin.sim import Plant, simulate
    >>> leg = exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170), geometry=False)
    >>> motion = paper_motion("simultaneous", 100.0).resample(500.0)
    >>> run = simulate(make_controller("ctc", leg, sampling=Sampling(500.0)), Plant(leg), motion, Sampling(500.0))
    >>> run.diverged, run.scheme, run.tau.shape == run.q.shape
    (False, 'implicit', True)
    >>> bool(run.metrics()["max_abs_error_deg"][0] < 0.1)     # eq (44) on its own model tracks closely
    True
    >>> digital = Sampling(1000.0, DigitalLoop())                # encoder counts, a filtered velocity, one tick late
    >>> run = simulate(make_controller("pd_gravity", leg, sampling=digital), Plant(leg), motion, digital)
    >>> run.scheme, run.digital["delay_ticks"]
    ('zoh', 1)
    """
    sampling, q0, v0 = _check_arguments(plant, trajectory, sampling, substeps, q0, v0)
    control_rate_hz, scheme = sampling.rate_hz, sampling.scheme
    traj = trajectory.resample(control_rate_hz)
    n, nv = traj.n, plant.model.nv
    controller.reset()
    q = traj.q[0].copy() if q0 is None else q0
    v = traj.qd[0].copy() if v0 is None else v0
    if scheme == "radau":
        return _simulate_radau(controller, plant, traj, sampling, runaway_error_rad, q, v)

    step = _STEPS[scheme]
    s = _Loop(controller, plant, traj, 1.0 / control_rate_hz, int(substeps), control_rate_hz)
    h, limit = s.h, s.limit
    noise_q, noise_v, rng = plant.noise_q, plant.noise_v, np.random.default_rng(plant.seed)
    log = _Log(n, nv)
    firmware = None if sampling.digital is None else Firmware(sampling.digital, control_rate_hz)
    if firmware is not None:
        log.v_est = np.zeros((n, nv))
    diverged, message, last = False, "completed", n
    bar = _progress_bar(n, controller) if progress else None
    tq, tqd, tqdd, tt = traj.q, traj.qd, traj.qdd, traj.t.tolist()
    log.q[0], log.v[0] = q, v
    q, v = log.q[0], log.v[0]  # the state is the record's row: each step writes the next one
    compute, advance, record, perf = controller.compute, controller.advance, controller.record, time.perf_counter
    noisy = bool(noise_q or noise_v)
    for k in range(n):
        t = tt[k]
        if bar is not None and not k % 4096:
            bar.update(min(4096, n - k))
        err = pk.state_error(q, v, tq[k])
        if err < 0.0:
            diverged, message, last = True, f"diverged at t = {t:.4f} s: non-finite state", k
            break
        if err > runaway_error_rad:
            diverged, last = True, k + 1
            message = (f"diverged at t = {t:.4f} s: tracking error {math.degrees(err):.1f} deg exceeds "
                       f"{math.degrees(runaway_error_rad):.1f} deg")
            break
        if noisy:
            qm, vm = q + noise_q * rng.standard_normal(nv), v + noise_v * rng.standard_normal(nv)
        else:
            qm, vm = q, v
        if firmware is not None:
            qm, vm = firmware.measure(qm, vm)
            log.v_est[k] = vm
        ref = Reference(tq[k], tqd[k], tqdd[k])
        t0 = perf()
        tau = compute(t, qm, vm, ref)
        log.ticks[k] = (perf() - t0) * 1e6
        if firmware is not None:  # a delay: it commutes with the limits' clip
            tau = firmware.hold(tau)
        log.cmd[k] = tau
        if limit is not None:
            tau = _saturate(tau, limit)
        tau = plant.deliver(tau, v)
        log.record(k, tau, controller.last_split, record())
        if k == n - 1:
            break
        q1, v1 = log.q[k + 1], log.v[k + 1]
        step(s, k, q, v, qm, vm, ref, tau if s.human is None else tau + s.human[k], q1, v1)
        advance(h, t, qm, vm, ref)
        q, v = q1, v1
    if bar is not None:
        bar.close()
    return log.result(controller, plant, sampling, traj, last, diverged, message, s.load)


MAX_SUBSTEPS = 10_000
"""The most plant steps per sample of ``zoh`` (a 0.1 us step at 1 kHz; the default 10 is within 1e-4 of 400 on the
digital loop's runs)."""
MAX_PLANT_STEPS = 200_000_000
"""The most plant steps of one ``zoh`` run, samples times ``substeps``: about ten minutes at the 2.6 us a
substep takes on the leg (measured); the default 10 substeps at 1 kHz reach it after 5.5 hours of motion."""


def _check_arguments(plant: Plant, trajectory: Trajectory, sampling: Sampling | None, substeps: int,
                     q0, v0) -> tuple[Sampling, Vector | None, Vector | None]:
    """:func:`simulate`'s refusals (its Raises section); the sampling (default ``Sampling()``) and ``q0``, ``v0`` as
    arrays."""
    sampling = Sampling.of(sampling)
    of_type("plant", plant, Plant, "a Plant (exo_pin.sim.simulator.Plant)")
    rate, scheme = sampling.rate_hz, sampling.scheme
    if not isinstance(trajectory, Trajectory):
        raise ExoPinError(f"trajectory: expected a Trajectory, got {type(trajectory).__name__}", option="trajectory")
    check_run(trajectory.duration, rate, plant.model.nv)
    nv = plant.model.nv
    if trajectory.q.shape[1] != nv:
        raise ExoPinError(f"trajectory: has {trajectory.q.shape[1]} joints, the plant has {nv}", option="trajectory")
    if not is_whole(substeps) or not 1 <= substeps <= MAX_SUBSTEPS:
        raise ExoPinError(f"substeps: expected a whole number 1-{MAX_SUBSTEPS:,}, got {shown(substeps)}",
                          option="substeps")
    ticks = math.floor(trajectory.duration * rate + 1e-9) + 1
    if scheme == "zoh" and ticks * substeps > MAX_PLANT_STEPS:
        raise ExoPinError(f"substeps: {int(substeps):,} per sample over {ticks:,} samples are {ticks * substeps:.3g} plant "
                          f"steps, more than the {MAX_PLANT_STEPS:.0e} (about ten minutes) a run may take; give "
                          f"{max(1, MAX_PLANT_STEPS // ticks):,} or fewer", option="substeps")
    if scheme == "radau" and (plant.noise_q or plant.noise_v):
        raise ExoPinError("scheme: 'radau' integrates the continuous loop and takes no sensor noise", option="scheme")
    return sampling, _state("q0", q0, nv), _state("v0", v0, nv)


def _state(name: str, x, nv: int) -> Vector | None:
    """An initial state vector of ``nv`` numbers (None: the reference's)."""
    if x is None:
        return None
    try:
        arr = np.array(x, dtype=float)
    except (TypeError, ValueError):
        raise ExoPinError(f"{name}: expected {nv} numbers, got {type(x).__name__} {shown(x)}", option=name) from None
    if arr.size != nv:  # a non-finite one is the run's first sample, reported as a divergence
        raise ExoPinError(f"{name}: expected {nv} numbers, got shape {arr.shape}", option=name)
    return arr.reshape(nv)


PROGRESS_TICKS = 200_000
"""Runs longer than this (a few seconds of ticks) show a progress bar when asked to."""


def _progress_bar(n: int, controller: Controller):
    if n < PROGRESS_TICKS:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc=type(controller).__name__, unit="tick", unit_scale=True, file=sys.stderr,
                mininterval=1.0, leave=False)


def _subject(plant: Plant) -> dict | None:
    s = plant.robot.subject
    return None if s is None else {"height_m": s.height_m, "mass_kg": s.mass_kg}


def _simulate_radau(controller: Controller, plant: Plant, traj: Trajectory, sampling: Sampling, runaway: float,
                    q0: Vector, v0: Vector) -> SimResult:
    from scipy.integrate import solve_ivp

    model, data = plant.model, plant.model.createData()
    fr, limit, nv = plant.friction, plant.torque_limit, plant.model.nv

    def command(t, q, v):
        qd, vd, ad = (x[0] for x in traj.evaluate([t]))
        return controller.compute(t, q, v, Reference(qd, vd, ad))

    def torque(t, q, v, cmd=None):
        return plant.deliver(_saturate(command(t, q, v) if cmd is None else cmd, limit), v)

    load = sampled_load(plant, traj)
    human = human_torques(plant, traj, load)

    def rhs(t, x):
        q, v = x[:nv], x[nv:]
        tau = torque(t, q, v)
        drive = tau - fr.torque(v) if fr is not None else tau
        k = max(min(int(np.searchsorted(traj.t, t, side="right")) - 1, traj.n - 1), 0)
        if load is not None:  # the sample's load (held over the sample, as in the fixed-step schemes)
            drive = drive - load.bias(k, q, v)
        if human is not None:
            drive = drive + human[k]
        return np.concatenate([v, pin.aba(model, data, q, v, drive)])

    controller.reset()
    sol = solve_ivp(rhs, (traj.t[0], traj.t[-1]), np.concatenate([q0, v0]), method="Radau",
                    t_eval=traj.t, rtol=1e-8, atol=1e-10)
    m = sol.y.shape[1]
    log = _Log(m, nv)
    log.q[:], log.v[:] = sol.y[:nv].T, sol.y[nv:].T
    for k in range(m):
        t0 = time.perf_counter()
        log.cmd[k] = command(traj.t[k], log.q[k], log.v[k])
        log.tau[k] = torque(traj.t[k], log.q[k], log.v[k], log.cmd[k])
        log.ticks[k] = (time.perf_counter() - t0) * 1e6
    diverged = not sol.success or (m and np.abs(traj.q[:m] - log.q).max() > runaway)
    return log.result(controller, plant, sampling, traj, m, diverged, sol.message if not sol.success else "completed",
                      load)

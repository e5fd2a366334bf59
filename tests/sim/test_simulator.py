"""The simulator (exo_pin.sim.simulator): each scheme against a stiff reference solver, stiffness, divergence, the
plant's options (limits, noise, mismatch) and what a run records."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.controllers import ComputedTorque, Controller, Reference
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sampling import Sampling
from exo_pin.sim.simulator import Plant, simulate


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(geometry=False)


@pytest.fixture(scope="module")
def frictionless_leg():
    return exo_pin.load_subject(friction=None, geometry=False)


def short(tr: Trajectory, seconds: float) -> Trajectory:
    n = int(seconds * 1000) + 1
    return Trajectory(tr.t[:n], tr.q[:n], tr.qd[:n], tr.qdd[:n], tr.name)


@pytest.fixture(scope="module")
def motion():
    return short(paper_motion("simultaneous", 100.0), 2.0)


class JointPD(Controller):
    """The hybrid's feedback alone: joint-space PD, Kp = 3000 N m/rad, Kv = 250 N m s/rad, plus G."""

    name = "pd_test"

    def __init__(self, robot, kp=3000.0, kv=250.0):
        super().__init__()
        self.model, self.data, self.kp, self.kv = robot.model, robot.model.createData(), kp, kv

    def compute(self, t, q, v, ref):
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        return g + self.kp * (ref.q - q) + self.kv * (ref.qd - v)

    def feedback_jacobian(self, t, q, v, ref):
        n = q.size
        return -self.kp * np.eye(n), -self.kv * np.eye(n)


def test_ctc_on_a_perfect_model_tracks_to_the_integrators_accuracy(frictionless_leg, motion):
    """Stated accuracy: at 1 kHz the fixed-step schemes stay within 0.005 deg of the exact
    (zero-error) continuous loop on a 100 deg/s motion; Radau within 1e-5 deg."""
    plant = Plant(frictionless_leg)
    ref = simulate(ComputedTorque(frictionless_leg), plant, motion, sampling=Sampling(scheme="radau"))
    assert np.degrees(np.abs(ref.error).max()) < 1e-5
    for scheme in ("explicit", "implicit"):
        res = simulate(ComputedTorque(frictionless_leg), plant, motion, sampling=Sampling(scheme=scheme))
        assert not res.diverged
        assert np.degrees(np.abs(res.error).max()) < 5e-3, scheme
        assert np.degrees(np.abs(res.q - ref.q).max()) < 5e-3, scheme


def test_recorded_torque_is_rnea_of_the_command_at_the_recorded_state(leg, motion):
    res = simulate(ComputedTorque(leg), Plant(leg), motion, sampling=Sampling(scheme="explicit"))
    ctc = ComputedTorque(leg)
    data = leg.create_data()
    for k in range(0, res.t.size, 97):
        ref = Reference(res.q_ref[k], res.qd_ref[k], res.qdd_ref[k])
        a_cmd = ctc.command(res.q[k], res.v[k], ref)
        expected = pin.rnea(leg.model, data, res.q[k], res.v[k], a_cmd) + leg.friction.torque(res.v[k])
        np.testing.assert_allclose(res.tau[k], expected, rtol=1e-12, atol=1e-12)


def test_ctc_error_decays_as_its_gains_predict(frictionless_leg):
    """Start 1 deg below a fixed reference: e(t) = e0 (1 + w t) exp(-w t), w = sqrt(kp) = 20 rad/s."""
    t = np.arange(0, 0.6001, 0.001)
    q = np.zeros((t.size, 7)) + np.radians(10.0)
    hold = Trajectory(t, q, np.zeros_like(q), np.zeros_like(q))
    e0 = np.radians(1.0)
    predicted = e0 * (1 + 20.0 * t) * np.exp(-20.0 * t)
    for scheme, tol in (("radau", 1e-4), ("implicit", 2e-2), ("explicit", 2e-2)):
        res = simulate(ComputedTorque(frictionless_leg), Plant(frictionless_leg), hold, sampling=Sampling(scheme=scheme),
                       q0=q[0] - e0)
        for j in range(7):
            np.testing.assert_allclose(res.error[:, j], predicted, atol=tol * e0, err_msg=scheme)


def test_stiff_pd_on_the_foot(leg):
    """The hybrid's gains on the foot: implicit at 1 kHz is stable and matches Radau; the explicit
    scheme is refused; a 1 kHz sampled (ZOH) loop diverges, as docs/paper-notes.md predicts."""
    motion = short(paper_motion("simultaneous", 100.0), 0.5)
    plant = Plant(leg)
    ref = simulate(JointPD(leg), plant, motion, sampling=Sampling(scheme="radau"))
    imp = simulate(JointPD(leg), plant, motion, sampling=Sampling(scheme="implicit"))
    assert not imp.diverged and not ref.diverged
    assert np.degrees(np.abs(imp.q - ref.q).max()) < 0.01
    with pytest.raises(ValueError, match="'explicit' is unstable for this loop at 1000 Hz"):
        simulate(JointPD(leg), plant, motion, sampling=Sampling(scheme="explicit"))
    zoh = simulate(JointPD(leg), plant, motion, sampling=Sampling(scheme="zoh"))
    assert zoh.diverged and "diverged at t =" in zoh.message
    assert np.all(np.isfinite(zoh.q)) and np.all(np.isfinite(zoh.tau))
    m = zoh.metrics()
    assert m["diverged"] is True and all(np.isfinite(m["max_abs_error_deg"]))
    # At 20 kHz the same sampled loop is stable.
    fast = simulate(JointPD(leg), plant, motion, sampling=Sampling(20000.0, scheme="zoh"), substeps=2)
    assert not fast.diverged


def test_torque_limits_noise_and_mismatch(leg, motion):
    base = simulate(ComputedTorque(leg), Plant(leg), motion)
    limited = simulate(ComputedTorque(leg), Plant(leg, torque_limit=5.0), motion)
    assert np.abs(limited.tau).max() <= 5.0 + 1e-12 < np.abs(base.tau).max()
    noisy1 = simulate(ComputedTorque(leg), Plant(leg, noise_q=1e-4, seed=3), motion)
    noisy2 = simulate(ComputedTorque(leg), Plant(leg, noise_q=1e-4, seed=3), motion)
    np.testing.assert_array_equal(noisy1.q, noisy2.q)
    assert not np.array_equal(noisy1.q, base.q)
    heavy = simulate(ComputedTorque(leg), Plant(leg, mass_scale=1.2), motion)
    assert np.abs(heavy.error).max() > 5 * np.abs(base.error).max()
    with pytest.raises(ValueError, match="noise"):
        Plant(leg, noise_q=-1.0)


def test_metrics_and_files(leg, motion, tmp_path):
    res = simulate(ComputedTorque(leg), Plant(leg), motion)
    out = res.write(tmp_path / "run")
    import json

    m = json.loads((out / "metrics.json").read_text())
    for key in ("controller", "subject", "duration_s", "control_rate_hz", "max_abs_error_deg", "rms_error_deg",
                "peak_abs_torque_nm", "mean_tick_us", "diverged"):
        assert key in m
    assert m["controller"] == "ctc" and len(m["max_abs_error_deg"]) == 7 and m["mean_tick_us"] > 0
    assert m["subject"] == pytest.approx({"height_m": 1.778, "mass_kg": 170 * 0.45359237})
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "q_ref1"] and "q7" in header and header[-1] == "tau7"


def test_every_scheme_assembles_the_same_result(leg, motion, tmp_path):
    """One assembler: every scheme reports the requested rate, the controller's name, the subject
    and arrays of one length; the fixed-step schemes share one divergence check."""
    from exo_pin.sim.simulator import SCHEMES

    assert SCHEMES == ("implicit", "explicit", "zoh", "radau")
    brief = short(motion, 0.02)
    for scheme in SCHEMES:
        res = simulate(ComputedTorque(leg), Plant(leg), brief, sampling=Sampling(scheme=scheme))
        assert (res.scheme, res.controller, res.diverged, res.message) == (scheme, "ctc", False, "completed")
        assert type(res.control_rate_hz) is float and res.control_rate_hz == 1000.0
        assert res.subject == pytest.approx({"height_m": 1.778, "mass_kg": 170 * 0.45359237})
        for a in (res.q_ref, res.q, res.v, res.tau, res.tau_ideal):
            assert a.shape == (21, 7), scheme
        assert res.t.shape == res.tick_us.shape == (21,) and np.all(res.tick_us > 0)
    for scheme in ("implicit", "explicit", "zoh"):
        far = simulate(ComputedTorque(leg), Plant(leg), brief, Sampling(scheme=scheme), q0=brief.q[0] - 0.1,
                       runaway_error_rad=0.05)
        assert far.diverged and far.t.size == 1, scheme  # the runaway sample is kept
        assert far.message == "diverged at t = 0.0000 s: tracking error 5.7 deg exceeds 2.9 deg"
        bad = simulate(ComputedTorque(leg), Plant(leg), brief, sampling=Sampling(scheme=scheme), v0=np.full(7, np.nan))
        assert bad.diverged and bad.t.size == 0 and "non-finite state" in bad.message, scheme  # dropped
        m = bad.metrics()  # a run of no samples still has its metrics and files (it raised on max of nothing)
        assert m["n_samples"] == 0 and m["max_abs_error_deg"] == [None] * 7 and m["diverged"], scheme
    bad.write(tmp_path / "bad")
    assert json.loads((tmp_path / "bad" / "metrics.json").read_text())["peak_abs_torque_nm"] == [None] * 7


def test_a_long_run_shows_its_progress_and_a_short_one_does_not(leg, motion, monkeypatch, capsys):
    import exo_pin.sim.simulator as sim

    brief = Trajectory(motion.t[:400], motion.q[:400], motion.qd[:400], motion.qdd[:400])
    quiet = simulate(ComputedTorque(leg), Plant(leg), brief, progress=True)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(sim, "PROGRESS_TICKS", 100)
    shown = simulate(ComputedTorque(leg), Plant(leg), brief, progress=True)
    assert "ComputedTorque" in capsys.readouterr().err  # the bar, on stderr
    assert np.array_equal(shown.q, quiet.q)  # and it changes nothing


@pytest.mark.parametrize("rate, needle", [(1e12, "needs about"), (5.0, "gives trajectory")])
def test_a_run_that_cannot_fit_or_has_too_few_ticks_is_refused_before_it_starts(leg, motion, rate, needle):
    with pytest.raises(exo_pin.ExoPinError, match=needle):
        simulate(ComputedTorque(leg), Plant(leg), Trajectory(motion.t[:1000], motion.q[:1000], motion.qd[:1000],
                                                             motion.qdd[:1000]), sampling=Sampling(rate))


# ---- Issue 33: substeps, numpy rates and initial states are checked before the run ----

@pytest.mark.parametrize("substeps", [-3, 0, 1.5, True, "3", None, 10 ** 9, 10_001])
def test_bad_substeps_are_refused_at_once(leg, motion, substeps):
    """-3 ran to a 0.83 rad error unflagged, 0 divided by zero, 10**9 hung: each is one ExoPinError, at once."""
    import time

    from exo_pin.errors import ExoPinError

    t0 = time.perf_counter()
    with pytest.raises(ExoPinError, match="substeps: expected a whole number 1-10,000") as err:
        simulate(ComputedTorque(leg), Plant(leg), short(motion, 0.05), sampling=Sampling(scheme="zoh"), substeps=substeps)
    assert err.value.option == "substeps" and time.perf_counter() - t0 < 1.0


def test_substeps_within_range_but_over_the_runs_budget_are_refused(leg, motion):
    import time

    from exo_pin.errors import ExoPinError
    from exo_pin.sim.simulator import MAX_PLANT_STEPS

    t0 = time.perf_counter()
    with pytest.raises(ExoPinError, match=r"substeps: 10,000 per sample over 40,001 samples .* give 4,999 or fewer"):
        simulate(ComputedTorque(leg), Plant(leg), motion, sampling=Sampling(20_000, scheme="zoh"), substeps=10_000)
    assert time.perf_counter() - t0 < 1.0 and MAX_PLANT_STEPS // 40_001 == 4_999
    # the other schemes take no substeps: a valid count is accepted and ignored
    assert not simulate(ComputedTorque(leg), Plant(leg), short(motion, 0.02), substeps=10_000).diverged


def test_numpy_numbers_are_numbers(leg, motion):
    """np.int64(1000) was refused as "must be positive"; np.int64 substeps run as ints."""
    brief = short(motion, 0.02)
    a = simulate(ComputedTorque(leg), Plant(leg), brief, sampling=Sampling(np.int64(1000), scheme="zoh"),
                 substeps=np.int64(4))
    b = simulate(ComputedTorque(leg), Plant(leg), brief, sampling=Sampling(1000.0, scheme="zoh"), substeps=4)
    assert type(a.control_rate_hz) is float and np.array_equal(a.q, b.q)


@pytest.mark.parametrize("name, value, message", [
    ("q0", [0.0] * 3, "q0: expected 7 numbers, got shape (3,)"),
    ("v0", "fast", "v0: expected 7 numbers, got str 'fast'"),
    ("q0", np.zeros((7, 7)), "q0: expected 7 numbers, got shape (7, 7)"),
])
def test_initial_states_of_the_wrong_size_name_the_parameter(leg, motion, name, value, message):
    from exo_pin.errors import ExoPinError

    with pytest.raises(ExoPinError, match=message.replace("(", r"\(").replace(")", r"\)")) as err:
        simulate(ComputedTorque(leg), Plant(leg), short(motion, 0.02), **{name: value})
    assert err.value.option == name


@pytest.mark.parametrize("name", ["ctc", "lqr", "pd_gravity", "hybrid"])
def test_a_recording_that_starts_mid_stride_has_no_start_up_transient(name):
    """Issue 36, part 4: a 30 Hz walking clip cut mid-stride, in the digital setting with the default drives: the
    plant starts on the reference's state (its position and velocity), so the first 50 ms ask no more than the
    motion's own inverse dynamics does over the run. Planted: started at rest instead, CTC asks 110 N m of hip flexion
    in the first 50 ms where the motion's peak is 49."""
    from exo_pin.controllers import make_controller
    from exo_pin.motion.files import derive
    from exo_pin.motion.walking import leg_length_m, walking_motion
    from exo_pin.sampling import DigitalLoop

    robot = exo_pin.load_subject(geometry=False, actuators="default")
    walk = walking_motion("slow", 2.0, leg_m=leg_length_m(robot.subject.height_m))
    t = np.arange(0.37, 1.4, 1 / 30.0)  # mid-stride, at a motion-capture rate
    q, qd, qdd, _ = derive(t - t[0], walk.evaluate(t)[0])  # as a recording is read: positions only
    clip = Trajectory(t - t[0], q, qd, qdd)
    s = Sampling(1000.0, DigitalLoop())
    net = exo_pin.networks.resolve("paper") if name == "hybrid" else None
    run = simulate(make_controller(name, robot, sampling=s, net=net), Plant(robot), clip, s)
    assert not run.diverged
    first = np.abs(run.tau[run.t < 0.05]).max(axis=0)
    assert np.all(first <= np.abs(run.tau_ideal).max(axis=0) + 1.0)

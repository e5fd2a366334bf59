"""Position-only recordings read right (issue 20): derivatives of one consistent curve.

Files are written from analytic motions (sums of sines at gait frequencies, a minimum-jerk
movement, a 60 s recording) at 30, 100, 200 and 1000 Hz, with and without 0.1 deg of white
measurement noise, and read back positions only. Errors are RMS over the record, relative to
the analytic signal's RMS, worst joint.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import exo_pin
from exo_pin.controllers import make_controller
from exo_pin.errors import DerivativeCheckError
from exo_pin.motion.files import check_derivatives, derive, read_csv, write_csv
from exo_pin.motion.trajectory import Trajectory
from exo_pin.sim.simulator import Plant, simulate

FREQS_HZ = np.array([0.9, 1.8, 2.7])  # a stride at 0.9 Hz and its first harmonics
AMP = np.radians([[6, 2, 1], [25, 8, 3], [5, 2, 1], [30, 12, 5], [4, 2, 1], [10, 5, 2], [4, 2, 1]])
OFFSET = np.radians([0, 15, 0, 50, 0, -5, 0])  # the knee stays flexed (8-112 deg)
PHASE = np.random.default_rng(7).uniform(0, 2 * np.pi, AMP.shape)
Q_START = np.radians([-5, -10, -10, 5, -10, -20, -5])
Q_END = np.radians([10, 60, 20, 80, 10, 10, 15])


def sines(t):
    w = 2 * np.pi * FREQS_HZ
    arg = t[:, None, None] * w + PHASE
    return (OFFSET + (AMP * np.sin(arg)).sum(-1), (AMP * w * np.cos(arg)).sum(-1), -(AMP * w * w * np.sin(arg)).sum(-1))


def minimum_jerk(t, start=0.5, duration=1.0):
    """Rest, a 1 s minimum-jerk movement of every joint (Flash and Hogan 1985), rest."""
    s = np.clip((t - start) / duration, 0.0, 1.0)[:, None]
    d = Q_END - Q_START
    return (Q_START + d * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5), d * (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / duration,
            d * (60 * s - 180 * s ** 2 + 120 * s ** 3) / duration ** 2)


MOTIONS = {"sines": (sines, 4.0), "minimum_jerk": (minimum_jerk, 2.0), "recording_60s": (sines, 60.0)}
RATES = (30, 100, 200, 1000)
NOISE_DEG = 0.1
# Tolerances on the relative RMS error of qd and qdd, by (noise, rate): measured worst case of the
# three motions times about 1.5-2 (the measurements are in docs/results.md, "Recordings").
TOL = {
    (False, 30): (0.003, 0.03), (False, 100): (1e-3, 0.01), (False, 200): (1e-3, 0.005), (False, 1000): (1e-3, 0.002),
    (True, 30): (0.10, 0.30), (True, 100): (0.08, 0.25), (True, 200): (0.06, 0.20), (True, 1000): (0.04, 0.15),
}


def recording(tmp_path, motion, rate, noisy, seed=0):
    """(analytic trajectory at the file's samples, the file read back positions only)."""
    fn, duration = MOTIONS[motion]
    t = np.arange(int(round(duration * rate)) + 1) / rate
    q, qd, qdd = fn(t)
    measured = q + (math.radians(NOISE_DEG) * np.random.default_rng(seed).standard_normal(q.shape) if noisy else 0.0)
    path = write_csv(Trajectory(t, measured, qd, qdd), tmp_path / f"{motion}_{rate}.csv", derivatives=False)
    return Trajectory(t, q, qd, qdd), read_csv(path, progress=False)


def relative_rms(estimate, truth):
    return float((np.sqrt(np.mean((estimate - truth) ** 2, axis=0)) / np.sqrt(np.mean(truth ** 2, axis=0))).max())


@pytest.mark.parametrize("noisy", [False, True], ids=["exact", "noise"])
@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("motion", list(MOTIONS))
def test_derivatives_match_the_analytic_motion(tmp_path, motion, rate, noisy):
    truth, read = recording(tmp_path, motion, rate, noisy)
    tol_qd, tol_qdd = TOL[(noisy, rate)]
    assert relative_rms(read.qd, truth.qd) < tol_qd
    assert relative_rms(read.qdd, truth.qdd) < tol_qdd
    # positions come from the same curve: exact files keep their samples, noisy ones lose noise
    if noisy:
        assert np.degrees(np.sqrt(np.mean((read.q - truth.q) ** 2, axis=0))).max() < NOISE_DEG
    else:
        assert np.degrees(np.abs(read.q - truth.q)).max() < 1e-6


@pytest.mark.parametrize("noisy", [False, True], ids=["exact", "noise"])
@pytest.mark.parametrize("rate", (30, 200))
def test_control_rate_reference_is_the_curve_not_a_staircase(tmp_path, rate, noisy):
    """The 1 kHz reference is the fitted curve itself between the file's samples (its derivatives
    too), and its velocity changes from tick to tick no faster than the motion's acceleration."""
    truth, read = recording(tmp_path, "sines", rate, noisy)
    fine = read.resample(1000.0)
    _, _, _, fits = derive(read.t, np.loadtxt(tmp_path / f"sines_{rate}.csv", delimiter=",", skiprows=1)[:, 1:8])
    for j, fit in enumerate(fits):
        np.testing.assert_allclose(fine.q[:, j], fit.spline(fine.t), atol=1e-9)
        np.testing.assert_allclose(fine.qd[:, j], fit.spline(fine.t, 1), atol=1e-7)
        np.testing.assert_allclose(fine.qdd[:, j], fit.spline(fine.t, 2), atol=1e-5)
    _, qd_true, qdd_true = sines(fine.t)
    jump = np.abs(np.diff(fine.qd, axis=0)).max(axis=0) * 1000.0  # the velocity's change per tick, rad/s^2
    assert np.all(jump < (1.05 if not noisy else 1.5) * np.abs(qdd_true).max(axis=0)), jump
    assert relative_rms(fine.qd, qd_true) < TOL[(noisy, rate)][0]


@pytest.fixture(scope="module")
def leg():
    return exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170))


def analytic_ideal_peak(robot, motion):
    """Peak |rnea + friction| of the analytic motion at 1 kHz, per joint (Pinocchio directly)."""
    import pinocchio as pin

    fn, duration = MOTIONS[motion]
    t = np.arange(int(duration * 1000) + 1) / 1000.0
    data = robot.model.createData()
    return np.abs([pin.rnea(robot.model, data, a, b, c) + robot.friction.torque(b) for a, b, c in zip(*fn(t))]).max(axis=0)


@pytest.mark.parametrize("noisy", [False, True], ids=["exact", "noise"])
@pytest.mark.parametrize(("motion", "rate"), [(m, r) for m in ("sines", "minimum_jerk") for r in RATES])
def test_ctc_torque_is_in_proportion_to_the_motion(tmp_path, leg, motion, rate, noisy):
    """CTC on the file commands the motion's own inverse-dynamics torque: each joint's peak within
    10 % of the analytic motion's. Under 0.1 deg of noise the accelerations carry an absolute noise
    floor (about 1 N m here), so there the 10 % holds on the joints that carry the motion (peak at
    least a fifth of the largest) and every joint's excess stays under 10 % of the largest peak.
    (The 60 s recording is simulated in docs/results.md, not here: 60,000 ticks.)"""
    ideal = analytic_ideal_peak(leg, motion)
    _, read = recording(tmp_path, motion, rate, noisy)
    metrics = simulate(make_controller("ctc", leg), Plant(leg), read).metrics()
    peak = np.array(metrics["peak_abs_torque_nm"])
    ref_peak = np.array(metrics["reference_ideal_peak_nm"])
    assert np.all(np.abs(ref_peak - peak) <= 0.02 * ideal.max()), (ref_peak, peak)  # CTC tracks its reference's ID
    excess = np.abs(peak - ideal)
    if not noisy:
        assert np.all(excess <= 0.10 * ideal), peak / ideal
    else:
        carrying = ideal >= 0.2 * ideal.max()
        assert np.all(excess[carrying] <= 0.10 * ideal[carrying]), peak / ideal
        assert np.all(excess <= 0.10 * ideal.max()), excess


def test_walking_files_keep_their_speed(tmp_path):
    """Issue 20's case: periodic walking written positions only at 200 and 30 Hz. The derived
    velocity peaks match the motion's on every moving joint (scipy's own GCV gave 0.0-1.5 deg/s
    against 54-340)."""
    from exo_pin.motion.walking import leg_length_m, walking_motion

    walk = walking_motion("fast", 4.0, leg_m=leg_length_m(1.778))
    for rate, tol in ((200, 0.01), (30, 0.05)):
        tr = walk.resample(rate)
        read = read_csv(write_csv(tr, tmp_path / f"walk{rate}.csv", derivatives=False), progress=False)
        moving = tr.peak_speed() > 0.1
        np.testing.assert_allclose(read.peak_speed()[moving], tr.peak_speed()[moving], rtol=tol)


WALKING_NOISE_DEG = 0.5


def test_walking_recordings_pass_the_departure_check_with_its_margin(tmp_path, monkeypatch):
    """Issue 33: the curve read from a file may not pass more than MAX_DEPARTURE_DEG from its samples. The
    walking classes at 30 Hz and 1 kHz, exact and with 0.5 deg of Gaussian noise, are read, and the largest
    departure of the curve from their samples (2.4 deg measured, OpenSim's running trial 2.6 deg and 3.1 deg
    with that noise: files.MAX_DEPARTURE_DEG) stays a quarter of the bound or less."""
    import exo_pin.motion.files as files
    from exo_pin.motion.files import MAX_DEPARTURE_DEG
    from exo_pin.motion.walking import EVALUATION_CLASSES, SPEED_CLASSES, walking_motion

    departures = []
    real = files.derive

    def spy(t, y, **kwargs):
        out = real(t, y, **kwargs)
        departures.append(float(np.degrees(np.abs(out[0] - y)).max()))
        return out

    monkeypatch.setattr(files, "derive", spy)
    for name in [*SPEED_CLASSES, *EVALUATION_CLASSES]:
        for rate in (30, 1000):
            walk = walking_motion(name, 4.0 if rate == 30 else 2.0, rate)
            for seed, noise in enumerate((0.0, WALKING_NOISE_DEG)):
                q = walk.q + math.radians(noise) * np.random.default_rng(seed).standard_normal(walk.q.shape)
                path = write_csv(Trajectory(walk.t, q, walk.qd, walk.qdd), tmp_path / f"{name}_{rate}_{seed}.csv",
                                 derivatives=False)
                read = read_csv(path, progress=False)  # accepted, within the limits too
                assert read.q.shape == q.shape
                if noise:  # the noise is smoothed out, not kept
                    assert np.degrees(np.sqrt(np.mean((read.q - walk.q) ** 2))) < WALKING_NOISE_DEG
    assert len(departures) == 12
    assert max(departures) > 1.0  # the noisy files were smoothed: the departures measured are the noise's
    assert MAX_DEPARTURE_DEG >= 4.0 * max(departures), departures


def test_the_derivative_check_names_a_collapsed_or_inflated_joint():
    t = np.arange(0, 4.0, 0.005)
    q, qd, _ = sines(t)
    check_derivatives(t, q, qd)  # the right velocities pass
    flat = qd.copy()
    flat[:, 3] *= 0.01  # the knee's velocity collapsed to a near-constant
    with pytest.raises(DerivativeCheckError, match=r"f\.csv: column q4: the derived velocity's RMS"):
        check_derivatives(t, q, flat, where="f.csv")
    fast = qd.copy()
    fast[:, 1] *= 3.0
    with pytest.raises(DerivativeCheckError, match="column q2"):
        check_derivatives(t, q, fast, where="f.csv")
    # a joint that only carries noise is not "moving": a near-zero derived velocity is right for it
    still = q.copy()
    still[:, 6] = np.random.default_rng(0).normal(0.0, math.radians(0.1), t.size)
    report = check_derivatives(t, still, np.where(np.arange(7) == 6, 0.0, qd))
    assert not report["q7"]["moving"] and report["q4"]["moving"]


def test_the_derivative_check_runs_on_every_file(tmp_path, monkeypatch):
    """read_csv refuses a file whose derived velocity disagrees with its samples (a reader bug),
    as one line naming the joint through the command line."""
    import exo_pin.motion.files as trajectory
    from exo_pin.cli import main

    truth, _ = recording(tmp_path, "sines", 100, False)
    real = trajectory.derive

    def broken(t, y, **kwargs):
        fit, d1, d2, fits = real(t, y, **kwargs)
        d1[:, 2] = 0.0
        return fit, d1, d2, fits

    monkeypatch.setattr(trajectory, "derive", broken)
    with pytest.raises(DerivativeCheckError, match="column q3"):
        read_csv(tmp_path / "sines_100.csv")
    assert main(["track", "--controller", "pd", "--trajectory", str(tmp_path / "sines_100.csv"),
                 "--output", str(tmp_path / "run")]) == 2


def test_metrics_report_the_references_ideal_torque(tmp_path):
    """track's metrics.json carries reference_ideal_peak_nm beside peak_abs_torque_nm, equal to an
    independent Pinocchio RNEA + friction of the run's reference."""
    import pinocchio as pin

    from exo_pin.cli import main

    _, read = recording(tmp_path, "sines", 100, False)
    assert main(["track", "--controller", "ctc", "--trajectory", str(tmp_path / "sines_100.csv"),
                 "--output", str(tmp_path / "run")]) == 0
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    robot = exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170))
    fine = read.resample(1000.0)
    data = robot.model.createData()
    tau = np.array([pin.rnea(robot.model, data, a, b, c) + robot.friction.torque(b)
                    for a, b, c in zip(fine.q, fine.qd, fine.qdd)])
    np.testing.assert_allclose(metrics["reference_ideal_peak_nm"], np.abs(tau).max(axis=0), rtol=1e-9)
    assert len(metrics["peak_abs_torque_nm"]) == 7


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rate=st.sampled_from([20, 30, 60, 100, 200, 500, 1000]), duration=st.floats(2.0, 8.0),
       freqs=st.lists(st.floats(0.2, 3.0), min_size=1, max_size=4), seed=st.integers(0, 2 ** 16),
       noise_deg=st.sampled_from([0.0, 0.05, 0.2]))
def test_no_moving_joint_collapses(rate, duration, freqs, seed, noise_deg):
    """Random smooth signals and sample rates: a joint that moves keeps its speed (derived velocity
    RMS within 25 % of the analytic one, away from the ends), and the reader's own check passes."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * rate) + 1) / rate
    f = np.array(freqs)
    amp = np.radians(rng.uniform(1.0, 30.0, (3, f.size)))
    phase = rng.uniform(0, 2 * np.pi, (3, f.size))
    w = 2 * np.pi * f
    arg = t[:, None, None] * w + phase
    q, qd = (amp * np.sin(arg)).sum(-1), (amp * w * np.cos(arg)).sum(-1)
    measured = q + math.radians(noise_deg) * rng.standard_normal(q.shape)
    fit, d1, _, _ = derive(t, measured)
    check_derivatives(t, measured, d1)
    inner = slice(max(1, rate // 10), -max(1, rate // 10))
    true_rms = np.sqrt(np.mean(qd[inner] ** 2, axis=0))
    got_rms = np.sqrt(np.mean(d1[inner] ** 2, axis=0))
    noise_floor = math.radians(noise_deg) * math.sqrt(2.0) * min(rate, 100)  # noise through a 10 ms difference
    moving = true_rms > 3 * noise_floor
    assert np.all(np.abs(got_rms[moving] / true_rms[moving] - 1.0) < 0.25), (got_rms / true_rms)

"""exo_pin.studies.stance_bench: the stance tick timed is the controller's torque plus the insole's known terms and
the observer's estimate, at a sample where both are engaged."""

from __future__ import annotations

import numpy as np

import exo_pin
from exo_pin.controllers import make_controller
from exo_pin.controllers.base import Reference
from exo_pin.sim.sensing import load_aware
from exo_pin.studies.stance_bench import bench_load, stance_tick_cases


def test_the_stance_tick_is_the_controller_plus_the_known_terms_and_the_estimate():
    leg = exo_pin.load_subject(geometry=False)
    plant, ref = bench_load(leg)
    assert np.abs(plant.load.force[:, 2]).min() > 300.0  # half the body's weight on the sole throughout
    cases = stance_tick_cases(leg, {"ctc": make_controller("ctc", leg)})
    assert set(cases) == {"ctc_stance_tick"}
    cases["ctc_stance_tick"]()  # runs
    ctc = make_controller("ctc", leg)
    aware = load_aware(ctc, plant, ref, 1000.0, "insole")
    aware.reset()
    q, v = ref.q[0] + 0.01, np.full(7, 0.05)
    r = Reference(ref.q[0], ref.qd[0], ref.qdd[0])
    for k in range(60):  # past the insole's first reading and the observer's first periods
        t = float(ref.t[k])
        tau = aware.compute(t, q, v, r)
        want = ctc.compute(t, q, v, r) + aware.sensor.bias(t, q, v) + aware.observer.estimate
        np.testing.assert_allclose(tau, want, rtol=1e-12, atol=1e-9)
        aware.advance(1e-3, t, q, v, r)
    assert np.abs(aware.sensor.bias(float(ref.t[59]), q, v)).max() > 5.0  # the load engaged
    assert np.abs(aware.observer.estimate).max() > 0.0

"""Data-generation throughput: the batched closed loop against a per-sample Python loop.

    python -m pytest benchmarks/test_bench_generate.py --benchmark-only -s

Both run the same CTC closed loop (eq 44 with friction compensation, explicit scheme at
1 kHz) on the same subjects and motion, in one process; the ratio is printed and stored in
the benchmark's ``extra_info``. The full grid's time is what ``exo-pin generate --grid paper``
reports at its end (``seconds``, ``samples_per_s``).
"""

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.controllers.ctc import DEFAULT_KP, DEFAULT_KV
from exo_pin.motion.movements import paper_motion
from exo_pin.paper import TABLE2_HEIGHTS_IN, TABLE2_WEIGHTS_LB
from exo_pin.sim.lockstep import ctc_batch
from exo_pin.sim.stack import RobotStack

RESULTS = {}


@pytest.fixture(scope="module")
def setup():
    legs = [exo_pin.load_subject(exo_pin.Subject.from_imperial(h, w), geometry=False)
            for h in TABLE2_HEIGHTS_IN for w in TABLE2_WEIGHTS_LB]
    return legs, RobotStack(legs), paper_motion("simultaneous", 100.0)


def per_sample_loop(leg, tr):
    """The same closed loop, one sample at a time through pin.rnea and pin.aba."""
    model, data, fr = leg.model, leg.create_data(), leg.friction
    h = tr.t[1] - tr.t[0]
    q, v = tr.q[0].copy(), tr.qd[0].copy()
    tau_log = np.empty_like(tr.q)
    for k in range(tr.n):
        a_cmd = tr.qdd[k] + DEFAULT_KV * (tr.qd[k] - v) + DEFAULT_KP * (tr.q[k] - q)
        f = fr.torque(v)
        tau = pin.rnea(model, data, q, v, a_cmd) + f
        tau_log[k] = tau
        a = pin.aba(model, data, q, v, tau - f)
        q = q + h * v + 0.5 * h * h * a
        v = v + h * a
    return tau_log


def test_per_sample_loop(benchmark, setup):
    legs, _, tr = setup
    benchmark.pedantic(per_sample_loop, args=(legs[0], tr), rounds=3, iterations=1)
    RESULTS["loop"] = tr.n / benchmark.stats.stats.min
    benchmark.extra_info["samples_per_s"] = RESULTS["loop"]


def test_batched_stack(benchmark, setup):
    legs, stack, tr = setup
    out = benchmark.pedantic(ctc_batch, args=(stack, tr), rounds=3, iterations=1)
    RESULTS["batched"] = tr.n * stack.k / benchmark.stats.stats.min
    benchmark.extra_info["samples_per_s"] = RESULTS["batched"]
    np.testing.assert_allclose(out.tau[:, 0], per_sample_loop(legs[0], tr), rtol=1e-9, atol=1e-9)
    if "loop" in RESULTS:
        ratio = RESULTS["batched"] / RESULTS["loop"]
        benchmark.extra_info["ratio_vs_loop"] = ratio
        print(f"\nbatched {RESULTS['batched']:,.0f} samples/s vs per-sample loop {RESULTS['loop']:,.0f} "
              f"samples/s on one core: {ratio:.1f}x")

"""`exo-pin bench`: every case runs and agrees with the others; the JSON has the conventions' keys."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from exo_pin.studies.bench import tick_cases, time_us


def test_inference_paths_agree_and_time(robot, tmp_path):
    cases = tick_cases(robot, tmpdir=tmp_path)
    eager = cases["torch_eager"]().numpy()[0]
    for name in ("torchscript", "onnxruntime", "fast_numpy", "fast_numba"):
        out = cases[name]()
        out = out[0] if isinstance(out, list) else out
        out = out.numpy() if hasattr(out, "numpy") else np.asarray(out)
        np.testing.assert_allclose(np.ravel(out), eager, rtol=1e-4, atol=1e-4 * np.abs(eager).max(), err_msg=name)
    t = time_us(cases["rnea"], repeat=2, min_s=0.01)
    assert 0.01 < t < 1000.0


def test_every_controller_tick_is_timed_on_the_leg_and_the_panda(robot, panda):
    from exo_pin.controllers import CONTROLLERS

    for r in (robot, panda):
        cases = tick_cases(r)
        for name in CONTROLLERS:
            if name != "hybrid":
                tau = cases[f"{name}_tick"]()
                assert tau.shape == (r.nv,) and np.all(np.isfinite(tau)), name


def test_bench_command_writes_the_conventions_keys(tmp_path):
    res = subprocess.run([sys.executable, "-m", "exo_pin.cli", "bench", "--quick", "--no-progress", "--output",
                          str(tmp_path / "b")], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    b = json.loads((tmp_path / "b" / "bench.json").read_text())
    ticks = [f"{c}_tick" for c in ("ctc", "mrctc", "smc", "adaptive", "lqr", "pd", "pd_gravity", "hybrid", "hybrid_wide",
                                   "hybrid_lagrangian")]
    for key in ("rnea", "crba_nle", *ticks, "torch_eager", "torchscript", "onnxruntime", "fast_numba"):
        assert b["per_tick_us"][key] > 0
    for key in ticks:  # every controller's tick against the RNEA of the same run
        assert b["ratios"][f"{key}_over_rnea"] == b["per_tick_us"][key] / b["per_tick_us"]["rnea"]
    assert "each controller's tick / pin.rnea" in res.stdout
    assert set(b["batched_us_per_sample"]) >= {"rnea_in_parallel", "torch_cpu"}
    assert b["machine"]["cores"] >= 1 and "pinocchio" in b["machine"]
    assert "panda" in b["robots"] and "Per control tick" in res.stdout

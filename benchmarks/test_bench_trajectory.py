"""Reading a long position-only recording: smoothing in time linear in the rows.

    python -m pytest benchmarks/test_bench_trajectory.py --benchmark-only -s

200,000 rows of seven joints at 200 Hz with 1 mrad noise, derivatives from the smoothing spline
(:func:`exo_pin.motion.files.read_csv`: the quintic smoothing spline cross-validated over each
joint's whole record); the target is at most 60 s on 2 cores (33 s measured at issue 20).
"""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.motion.files import read_csv
from exo_pin.motion.movements import random_motion


@pytest.fixture(scope="module")
def long_csv(tmp_path_factory):
    n, rate = 200_000, 200.0
    g = random_motion(3, duration_s=n / rate, rate_hz=rate)
    q = g.q[:n] + np.random.default_rng(0).normal(0, 1e-3, (n, 7))
    path = tmp_path_factory.mktemp("long") / "long.csv"
    with open(path, "w") as f:
        f.write("t," + ",".join(f"q{j}" for j in range(1, 8)) + "\n")
        np.savetxt(f, np.column_stack([np.arange(n) / rate, q]), delimiter=",", fmt="%.9g")
    return path


def test_read_200k_position_only_rows(benchmark, long_csv):
    tr = benchmark.pedantic(read_csv, args=(long_csv,), kwargs={"progress": False}, rounds=1, iterations=1)
    assert tr.n == 200_000 and np.isfinite(tr.qdd).all()
    print(f"\nread_csv, 200,000 position-only rows: {benchmark.stats['mean']:.1f} s (target: 60 s)")

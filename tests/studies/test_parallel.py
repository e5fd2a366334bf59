"""The studies' runs over worker processes give the same numbers as in one process, in order."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from exo_pin.studies.parallel import run_jobs, study_workers


def test_worker_count():
    assert study_workers(1, 10) == 1
    assert study_workers(8, 3) == 3
    assert study_workers(None, 100) >= 1


def test_sequential_path_keeps_order_and_reports_each_result():
    seen = []
    assert run_jobs([lambda i=i: i * i for i in range(5)], workers=1, on_result=seen.append) == [0, 1, 4, 9, 16]
    assert seen == [0, 1, 2, 3, 4]


def test_forked_runs_equal_the_sequential_ones():
    """A comparison of every controller on a short walking run, in two forked workers and in this
    process: the same bytes (each run owns its controller, plant and noise seed). In a fresh
    interpreter: the pytest worker has threads, and a study forks from a single-threaded parent."""
    script = textwrap.dedent("""
        import numpy as np
        import exo_pin
        from exo_pin.studies.compare import run_comparison
        from exo_pin.studies.robustness import ROBUSTNESS_SCENARIOS, run_robustness
        robot = exo_pin.load_subject(geometry=False)
        kw = dict(modes=("walking",), walking_seconds=0.3, progress=False)
        a = run_comparison(robot, workers=2, **kw)
        b = run_comparison(robot, workers=1, **kw)
        assert list(a) == list(b) and all(list(a[m]) == list(b[m]) for m in a)
        for m in a:
            for c in a[m]:
                assert np.array_equal(a[m][c].q, b[m][c].q) and np.array_equal(a[m][c].tau, b[m][c].tau), (m, c)
        sc = ROBUSTNESS_SCENARIOS[:4]  # nominal, masses, sensor noise
        ra = run_robustness(robot, sc, ("pd_gravity", "ctc"), "walking_slow", walking_seconds=0.3, progress=False,
                            workers=2)
        rb = run_robustness(robot, sc, ("pd_gravity", "ctc"), "walking_slow", walking_seconds=0.3, progress=False,
                            workers=1)
        untimed = lambda r: {s: {c: {k: v for k, v in m.items() if "tick" not in k} for c, m in by.items()}
                             for s, by in r.items()}
        assert untimed(ra) == untimed(rb) and list(ra) == [s.name for s in sc]
        print("ok", len(a), sum(len(x) for x in a.values()))
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert res.stdout.split()[:2] == ["ok", "3"]

"""How far a closed-loop run moves when every tick's torque is perturbed by about one ulp (issue 33, part 1).

For each controller and setting of tests/controllers/test_baseline_kernels.py's closed-loop parity test:
the numpy reference run, the same run with q and v seen by the controller *= (1 + u 2^-52), u = +-1 at random per element and tick
(several seeds), and the compiled run; differences relative to max(1, max |x|) per recorded array (a
torque's split: the torque's).

Run from the repository root: ``python benchmarks/ulp_growth.py [smc adaptive lqr]`` (a few seconds).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "controllers"))
import test_baseline_kernels as T  # noqa: E402

import exo_pin  # noqa: E402
from exo_pin.sampling import DigitalLoop  # noqa: E402
from exo_pin.sim.simulator import Plant, simulate  # noqa: E402

KEYS = ("q", "v", "tau", "tau_ff", "tau_fb", "estimate", "v_est")


class Jitter:
    """A controller that sees q and v perturbed by one ulp (at random, +-) at every tick."""

    def __init__(self, inner, seed):
        self.inner, self.rng = inner, np.random.default_rng(seed)

    def __getattr__(self, k):
        return getattr(self.inner, k)

    def _j(self, x):
        return x * (1.0 + self.rng.choice([-1.0, 1.0], size=x.shape) * 2.0 ** -52)

    def compute(self, t, q, v, ref):
        self._q, self._v = self._j(q), self._j(v)
        return self.inner.compute(t, self._q, self._v, ref)

    def advance(self, dt, t, q, v, ref):
        return self.inner.advance(dt, t, self._q, self._v, ref)


def rel(run, base, key):
    """The largest difference of ``key`` over max(1, max |base|), a torque's split over the torque's."""
    x, y = getattr(run, key), getattr(base, key)
    scale = base.tau if key.startswith("tau") else y
    return float(np.abs(x - y).max()) / max(1.0, float(np.abs(scale).max()))


def main(names):
    leg = exo_pin.load_subject(T.SUBJECT), exo_pin.load_subject(T.SUBJECT, actuators="default")
    walking = T.movement_trajectories("walking_slow", T.SUBJECT, walking_seconds=1.0)["walking_slow"]
    for name in names:
        for setting in ("implicit", "digital"):
            case = name if setting == "implicit" else f"{name}_digital"
            robot = leg[1] if setting == "digital" else leg[0]
            kw = {"scheme": "implicit"} if setting == "implicit" else {"scheme": "zoh", "digital": DigitalLoop()}
            new, old = T.pair(case, leg)
            a, b = simulate(new, Plant(robot), walking, **kw), simulate(old, Plant(robot), walking, **kw)
            keys = [k for k in KEYS if getattr(b, k, None) is not None]
            jitter = [simulate(Jitter(T.pair(case, leg)[1], seed), Plant(robot), walking, **kw) for seed in range(3)]
            row = {k: {"compiled": rel(a, b, k), "ulp_jitter_max": max(rel(c, b, k) for c in jitter)} for k in keys}
            print(case, json.dumps(row), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["smc", "adaptive", "lqr"])

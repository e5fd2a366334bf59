"""exo_pin.training.metrics: per-joint RMSE and NMSE, and the curves of Fig 11."""

from __future__ import annotations

import numpy as np

from exo_pin.training.history import History
from exo_pin.training.metrics import evaluate, plot_curves


def test_evaluate_and_curves(net, tmp_path):
    x = np.random.default_rng(8).normal(size=(200, 23))
    y = net.predict(x) + 0.01
    m = evaluate(net, x, y)
    assert m["n"] == 200 and all(abs(v - 0.01) < 1e-6 for v in m["rmse_nm"].values())
    plot_curves(History(train=[1.0, 0.1, 0.01], val=[1.0, 0.2, 0.03], test=[1.0, 0.2, 0.03]), tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 10_000


def test_nmse_divides_each_joints_squared_error_by_the_normaliser(net):
    """Hand-computed: an error of 0.1 j on joint j over a normaliser variance of j^2 is an NMSE of 0.01."""
    x = np.random.default_rng(9).normal(size=(50, 23))
    j = np.arange(1, 8, dtype=float)
    y = net.predict(x) + 0.1 * j
    m = evaluate(net, x, y, normaliser=j ** 2)
    np.testing.assert_allclose(list(m["rmse_nm"].values()), 0.1 * j, rtol=1e-6)
    np.testing.assert_allclose(list(m["nmse"].values()), 0.01, rtol=1e-5)

"""The O(n) cross-validated quintic smoothing spline against dense, independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from exo_pin.motion.smoothing import SmoothingProblem, fit_joint


@pytest.fixture(scope="module")
def problem():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0.0, 2.0, 70))  # non-uniform samples
    y = np.sin(4 * t) + 0.3 * t ** 2 + 0.01 * rng.standard_normal(t.size)
    return t, y, SmoothingProblem(t)


def dense(p):
    """B and a square root of the penalty's Gram matrix, built independently: B from
    BSpline.design_matrix, the root from six-point Gauss-Legendre quadrature of BSpline's own third
    derivatives (a dense least squares on it is as well conditioned as the banded QR)."""
    nb = p.knots.size - 6
    s = p.knots[5:-5]
    g, w = np.polynomial.legendre.leggauss(6)
    pts = (s[:-1, None] + np.diff(s)[:, None] * (g + 1) / 2).ravel()
    wts = (np.diff(s)[:, None] * w / 2).ravel()
    d3 = np.column_stack([BSpline(p.knots, np.eye(nb)[i], 5)(pts, 3) for i in range(nb)])
    return p.basis.toarray(), np.sqrt(wts)[:, None] * d3  # Omega = root^T root


@pytest.mark.parametrize("bandwidth", [0.5, 3.0, 30.0, 200.0])
def test_fit_and_gcv_match_a_dense_penalised_least_squares(problem, bandwidth):
    t, y, p = problem
    b, root = dense(p)
    lam = bandwidth ** 6
    stacked = np.vstack([b, np.sqrt(lam) * root])
    c = np.linalg.lstsq(stacked, np.r_[y, np.zeros(root.shape[0])], rcond=None)[0]
    q, _ = np.linalg.qr(stacked)
    trace = float((q[:t.size] ** 2).sum())  # tr of the hat matrix: the data rows' leverages
    fit = p.spline(y, bandwidth)(t)
    scale = np.abs(y).max()
    np.testing.assert_allclose(fit, b @ c, atol=1e-7 * scale)
    r = y - b @ c
    plain = t.size * (r @ r) / (t.size - trace) ** 2
    np.testing.assert_allclose(p.gcv(y, np.log10(bandwidth))[0], plain, rtol=1e-5)


def test_quadratics_pass_through_and_exact_data_are_interpolated():
    t = np.linspace(0.0, 1.0, 50)
    quad = 0.2 - 0.5 * t + 1.5 * t ** 2
    p = SmoothingProblem(t)
    np.testing.assert_allclose(p.spline(quad, 100.0)(t), quad, atol=1e-9)  # the penalty's null space
    smooth = np.sin(2 * np.pi * t)
    fit = fit_joint(t, smooth, p)
    assert fit.method == "interpolation"
    np.testing.assert_allclose(fit.spline(t), smooth, atol=1e-12)
    np.testing.assert_allclose(fit.spline(t, 2), -(2 * np.pi) ** 2 * smooth, atol=0.02 * (2 * np.pi) ** 2)


def test_noise_is_smoothed_near_its_level():
    rng = np.random.default_rng(0)
    t = np.arange(2000) / 500.0
    truth = np.sin(2 * np.pi * 1.1 * t)
    fit = fit_joint(t, truth + 0.01 * rng.standard_normal(t.size))
    assert fit.method == "smoothing" and fit.bandwidth_samples > 1
    assert 0.008 < fit.residual_rms < 0.011  # it takes out the noise, not the motion
    assert np.sqrt(np.mean((fit.spline(t) - truth) ** 2)) < 0.004

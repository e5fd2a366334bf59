"""Quintic smoothing splines with the smoothing chosen by generalised cross-validation, in O(n).

How a position-only recording is differentiated (``docs/conventions.md``). Each joint's samples
``y_i`` at times ``t_i`` get the quintic spline ``g`` minimising

.. math:: \\sum_i (y_i - g(t_i))^2 + \\lambda \\int g'''(t)^2 dt,

the natural quintic spline with knots at the samples, and positions, velocities and
accelerations are all read from that one C4 curve, so they agree with each other. This is
Woltring's GCVSPL (Woltring 1986, *Adv. Eng. Software* 8: 104-113), the biomechanics standard for
accelerations from motion capture: penalising the third derivative leaves the acceleration
free of the cubic spline's bias (a cubic smoothing spline has zero acceleration at both ends and
shrinks its peaks). Measured on 0.1 deg noise at 30-200 Hz, its accelerations are 2-3 times
closer to the truth than the cubic's at the same cross-validation.

``lambda`` is chosen per joint by generalised cross-validation (Craven and Wahba 1979), which needs
no noise model: it goes to interpolation on exact data and smooths white measurement noise near
the mean-squared-error optimum. The whole record is cross-validated, each evaluation in O(n): in
the B-spline basis the penalised least squares is banded (six entries a row), solved by a banded
Givens QR (FITPACK's scheme; the normal equations' Cholesky loses the fit at wide smoothing), and
the hat matrix's trace comes from the eleven central bands of the inverse of R^T R (the recurrence
of Hutchinson and de Hoog 1985), compiled with numba. The search runs over the smoothing bandwidth
in samples (``lambda = b**6`` in time scaled by the median step), on a logarithmic grid refined
by Brent's method around its minimum.

Why not :func:`scipy.interpolate.make_smoothing_spline`: it is cubic, and its GCV searches
``lambda`` on the linear interval ``(0, n)`` with an absolute tolerance of 1e-5 whatever the time
units, while a recording's ``lambda`` is about ``b**4 / h``, 1e-11 for a few samples at 200 Hz.
It returned 1e-5 and more and flattened moving joints to near-constants (issue 20).

Where cross-validation finds no noise to remove (its bandwidth at the bottom of the grid), the
samples are taken as exact and interpolated by the not-a-knot quintic spline (exact at the
samples; at 60 Hz and up its accelerations are within 1 % of a walking motion's inside the record
and 15 % at its ends, against the cubic spline's 4 % and 30 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..util.numba_cache import numba_cache_dir

numba_cache_dir()  # before numba compiles anything
from numba import njit  # noqa: E402

__all__ = ["SplineFit", "SmoothingProblem", "fit_joint", "DEGREE", "MIN_BANDWIDTH_SAMPLES", "MAX_BANDWIDTH_SAMPLES"]

DEGREE = 5
"""The splines' degree (penalty on the third derivative: m = 3 in Wahba's notation)."""
MIN_BANDWIDTH_SAMPLES = 0.1
"""The narrowest smoothing searched, in samples; cross-validation's choice here means the samples
are exact, and they are interpolated."""
MAX_BANDWIDTH_SAMPLES = 300.0
"""The widest smoothing searched, in samples: beyond any recording's noise (0.3 s at 1 kHz); the QR
fit stays within 1e-8 of a dense least squares there."""
GCV_GAMMA = 1.4
"""The weight of the fit's degrees of freedom in the GCV score: Gu's default (R package gss; Kim and
Gu 2004), against plain GCV's known tendency to undersmooth now and then (seen here: one joint in
about twenty with twice the acceleration error of its neighbours)."""
_GRID_STEP = 0.25
"""log10 step of the bandwidth grid (a factor of 1.78), refined by Brent's method between neighbours."""
_BAND = DEGREE
"""Bandwidth of the normal equations: B-splines of degree 5 overlap their five neighbours."""
_WIDTH = DEGREE + 1
"""Nonzeros in a row of the least squares (B-splines active on one interval)."""
_BAND_ORDER = 3
"""m: the penalised derivative; lambda = bandwidth**(2 m) in scaled time."""


@dataclass(frozen=True)
class SplineFit:
    """One joint's curve and how it was chosen.

    Parameters
    ----------
    spline : scipy.interpolate.BSpline
        Degree 5: ``spline(t, k)`` is the k-th derivative.
    method : {"interpolation", "smoothing"}
        ``"interpolation"`` (the samples are taken as exact) or ``"smoothing"``.
    bandwidth_samples : float
        The cross-validated smoothing bandwidth in samples, ``(lambda / h**5)**(1/6)`` for the
        median step ``h``; 0 for interpolation.
    lam : float
        The smoothing parameter in the data's own time unit (s^5), 0 for interpolation.
    residual_rms : float
        RMS of the samples minus the curve (what it took as noise), in the data's units.
    """

    spline: object
    method: str
    bandwidth_samples: float
    lam: float
    residual_rms: float


@njit(cache=True, nogil=True)
def _banded_qr(starts, values, penalty, rhs, nb, root_lam):  # pragma: no cover - compiled
    """Givens QR of the stacked least squares [B; sqrt(lam) P] c = [y; 0], rows of ``p + 1``
    consecutive entries from column ``starts[r]``, taken in order of ``starts`` (FITPACK's fpcurf
    scheme: no fill beyond the band). Returns the band of R (``R[i, e] = R[i, i + e]``) and Q^T rhs.
    Backward stable: the normal equations' condition is squared, and at wide smoothing (lam ~ 1e12
    in scaled time) a Cholesky of B^T B + lam Omega loses the fit's slow components."""
    width = _WIDTH  # a compile-time constant: numba unrolls the rotations
    r_band = np.zeros((nb, width))
    z = np.zeros(nb)
    h = np.zeros(width)
    for r in range(starts.size):
        scale = root_lam if penalty[r] else 1.0
        for e in range(width):
            h[e] = values[r, e] * scale
        yi = 0.0 if penalty[r] else rhs[r]
        j = starts[r]
        for i in range(width):
            piv = h[i]
            if piv != 0.0:
                a = r_band[j, 0]
                w = math.sqrt(a * a + piv * piv)
                c, sn = a / w, piv / w
                r_band[j, 0] = w
                zj = z[j]
                z[j] = c * zj + sn * yi
                yi = c * yi - sn * zj
                for i1 in range(i + 1, width):
                    a2 = r_band[j, i1 - i]
                    h1 = h[i1]
                    r_band[j, i1 - i] = c * a2 + sn * h1
                    h[i1] = c * h1 - sn * a2
            j += 1
    return r_band, z


@njit(cache=True, nogil=True)
def _back_substitute(r_band, z):  # pragma: no cover - compiled
    n, width = r_band.shape
    c = np.zeros(n)
    for i in range(n - 1, -1, -1):
        s = z[i]
        for e in range(1, min(width, n - i)):
            s -= r_band[i, e] * c[i + e]
        c[i] = s / r_band[i, 0]
    return c


@njit(cache=True, nogil=True)
def _banded_inverse_trace(l, d, c):  # pragma: no cover - compiled
    """tr(A^-1 C) for A = L D L^T and a symmetric C of the same bandwidth (lower bands ``c``),
    from the central bands of A^-1 alone (Hutchinson and de Hoog 1985); O(n p^2). With A = R^T R,
    ``l[i, e] = R[i, i + e] / R[i, i]`` and ``d[i] = R[i, i]**2``."""
    n, p = l.shape[0], l.shape[1] - 1
    z = np.zeros((n, p + 1))  # z[i, e] = A^-1[i, i + e]
    tr = 0.0
    for i in range(n - 1, -1, -1):
        m = min(p, n - 1 - i)
        for e in range(m, -1, -1):
            j = i + e
            s = 1.0 / d[i] if e == 0 else 0.0
            for k in range(1, m + 1):
                r = i + k  # A^-1[r, j], by symmetry from the stored upper bands
                s -= l[i, k] * (z[r, j - r] if r <= j else z[j, r - j])
            z[i, e] = s
        tr += z[i, 0] * c[i, 0]
        for e in range(1, m + 1):
            tr += 2.0 * z[i, e] * c[i, e]
    return tr


def _lower_bands(m, p: int) -> NDArray:
    """Lower bands ``out[i, e] = M[i + e, i]`` of a sparse symmetric matrix."""
    n = m.shape[0]
    out = np.zeros((n, p + 1))
    for k in range(p + 1):
        out[:n - k, k] = m.diagonal(-k)
    return out


def _derivative_map(knots: NDArray, k: int):
    """The sparse map from a degree-k spline's B-spline coefficients to its derivative's (degree
    k - 1 on ``knots[1:-1]``): d_i = k (c_{i+1} - c_i) / (t_{i+k+1} - t_{i+1})."""
    from scipy import sparse

    nb = knots.size - k - 1
    w = k / (knots[k + 1:k + nb] - knots[1:nb])
    return sparse.diags_array([-w, w], offsets=[0, 1], shape=(nb - 1, nb), format="csr")


class SmoothingProblem:
    """The penalised least squares of one sample grid, in time scaled by the median step.

    The stacked least squares ``[B; sqrt(lam) P] c = [y; 0]`` in the degree-5 B-spline basis with
    knots at the samples (its minimiser is the natural quintic smoothing spline): ``B`` the basis at
    the samples, ``P`` its third derivatives at three Gauss-Legendre points per interval times the
    square roots of their weights, so ``P^T P`` is the penalty's exact Gram matrix.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s, strictly increasing, at least 6.
    """

    def __init__(self, t: NDArray) -> None:
        from scipy.interpolate import BSpline

        t = np.asarray(t, dtype=float)
        self.t0, self.step = float(t[0]), float(np.median(np.diff(t)))
        s = (t - self.t0) / self.step
        k = DEGREE
        self.n = s.size
        self.knots = np.r_[[s[0]] * (k + 1), s[1:-1], [s[-1]] * (k + 1)]
        self.basis = BSpline.design_matrix(s, self.knots, k)
        d3 = _derivative_map(self.knots, k)  # third derivative: three maps, to degree 2 on knots[3:-3]
        d3 = _derivative_map(self.knots[1:-1], k - 1) @ d3
        d3 = _derivative_map(self.knots[2:-2], k - 2) @ d3
        gauss, weights = np.polynomial.legendre.leggauss(3)  # exact: the third derivative is quadratic
        a, h = s[:-1], np.diff(s)
        points = (a[:, None] + h[:, None] * (gauss + 1.0) / 2.0).ravel()
        wq = (h[:, None] * weights / 2.0).ravel()
        e = BSpline.design_matrix(points, self.knots[3:-3], k - 3)
        third = (e @ d3).tocsr()  # the basis' third derivatives at the Gauss points
        self.btb = _lower_bands((self.basis.T @ self.basis).tocsr(), _BAND)
        # The stacked rows: each sample's B row, then sqrt(w) times each Gauss point's third
        # derivatives; both have p + 1 consecutive columns from the interval's first B-spline.
        starts_data = self.basis.indices.reshape(self.n, k + 1)[:, 0]
        starts_pen = starts_data[np.repeat(np.arange(self.n - 1), gauss.size)]  # a Gauss point's interval = its sample's
        pen = np.zeros((points.size, k + 1))
        rows = np.repeat(np.arange(points.size), np.diff(third.indptr))
        cols = third.indices - starts_pen[rows]
        if cols.size and (cols.min() < 0 or cols.max() > k):
            raise RuntimeError("smoothing: a penalty row leaves its band (internal error)")
        pen[rows, cols] = third.data * np.sqrt(wq)[rows]
        data_vals = self.basis.data.reshape(self.n, k + 1)
        starts = np.concatenate([starts_data, starts_pen])
        order = np.argsort(starts, kind="stable")
        self._starts = np.ascontiguousarray(starts[order], dtype=np.int64)
        self._values = np.ascontiguousarray(np.vstack([data_vals, pen])[order])
        self._penalty = np.ascontiguousarray(order >= self.n)
        self._data_row = np.where(order < self.n, order, 0)
        self.nb = self.knots.size - k - 1

    def _solve(self, y: NDArray, lam: float, trace: bool) -> tuple[NDArray, float]:
        r_band, z = _banded_qr(self._starts, self._values, self._penalty, y[self._data_row], self.nb, math.sqrt(lam))
        c = _back_substitute(r_band, z)
        if not trace:
            return c, 0.0
        diag = r_band[:, 0]
        return c, _banded_inverse_trace(r_band / diag[:, None], diag * diag, self.btb)

    def gcv(self, y: NDArray, log10_bandwidth: float) -> tuple[float, float]:
        """Craven and Wahba's V(lambda) = n |y - g|^2 / (n - gamma tr A)^2 at lambda = bandwidth**6,
        for gamma = 1 (plain) and :data:`GCV_GAMMA`.

        Parameters
        ----------
        y : ndarray, shape (n,)
            The samples.
        log10_bandwidth : float
            log10 of the smoothing bandwidth, samples.

        Returns
        -------
        plain, weighted : float
            The scores; ``inf`` where the fit has no degrees of freedom left.
        """
        c, tr = self._solve(y, 10.0 ** (2 * _BAND_ORDER * log10_bandwidth), trace=True)
        r = y - self.basis @ c
        rss = self.n * float(r @ r)
        return tuple(rss / (self.n - g * tr) ** 2 if self.n > g * tr else math.inf for g in (1.0, GCV_GAMMA))

    def spline(self, y: NDArray, bandwidth: float):
        """The smoothing spline at ``bandwidth`` samples, as a BSpline in the data's own time.

        Parameters
        ----------
        y : ndarray, shape (n,)
            The samples.
        bandwidth : float
            The smoothing bandwidth, samples.

        Returns
        -------
        scipy.interpolate.BSpline
            Degree 5.
        """
        from scipy.interpolate import BSpline

        c, _ = self._solve(y, bandwidth ** (2 * _BAND_ORDER), trace=False)
        return BSpline(self.t0 + self.step * self.knots, c, DEGREE)  # extrapolates only the rounding of the ends



def _choose_bandwidth(problem: SmoothingProblem, y: NDArray) -> float | None:
    """log10 of the cross-validated bandwidth (samples), or None where the samples are exact.

    Plain GCV over a log grid decides whether there is noise at all: its minimum at the grid's
    bottom means none, and the samples are interpolated. Otherwise the bandwidth minimises the
    GCV score with :data:`GCV_GAMMA` (the grid's minimum, refined by Brent's method): weighted GCV
    does not reach interpolation on exact data, which is why it does not make that decision.
    """
    from scipy.optimize import minimize_scalar

    lo = math.log10(MIN_BANDWIDTH_SAMPLES)
    top = math.log10(min(MAX_BANDWIDTH_SAMPLES, max(problem.n / 4.0, 2 * MIN_BANDWIDTH_SAMPLES)))
    grid = np.arange(lo, top + 1e-9, _GRID_STEP)
    plain, weighted = (np.array(v) for v in zip(*(problem.gcv(y, u) for u in grid)))
    if not np.isfinite(plain).any() or int(np.argmin(plain)) == 0 or not np.isfinite(weighted).any():
        return None
    k = int(np.argmin(weighted))  # scores are finite or +inf (no degrees of freedom left)
    if k == 0 or k == grid.size - 1:
        return float(grid[k])
    best = minimize_scalar(lambda u: problem.gcv(y, u)[1], bounds=(grid[k - 1], grid[k + 1]), method="bounded",
                           options={"xatol": 1e-3})
    return float(best.x) if best.fun <= weighted[k] else float(grid[k])


def fit_joint(t: NDArray, y: NDArray, problem: SmoothingProblem | None = None) -> SplineFit:
    """The curve of one joint's samples: the cross-validated quintic smoothing spline, or the
    not-a-knot quintic interpolant where cross-validation finds nothing to smooth.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s, strictly increasing (uniform or not), at least 6.
    y : ndarray, shape (n,)
        The samples.
    problem : SmoothingProblem, optional
        The grid's :class:`SmoothingProblem`, to share between the joints of one file.

    Returns
    -------
    SplineFit
    """
    from scipy.interpolate import make_interp_spline

    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if np.ptp(y) == 0.0:  # a joint held still: nothing to cross-validate
        return SplineFit(make_interp_spline(t, y, k=DEGREE), "interpolation", 0.0, 0.0, 0.0)
    problem = problem or SmoothingProblem(t)
    u = _choose_bandwidth(problem, y)
    if u is None:
        return SplineFit(make_interp_spline(t, y, k=DEGREE), "interpolation", 0.0, 0.0, 0.0)
    bandwidth = 10.0 ** u
    spline = problem.spline(y, bandwidth)
    residual = y - spline(t)
    return SplineFit(spline, "smoothing", bandwidth, bandwidth ** (2 * _BAND_ORDER) * problem.step ** (2 * _BAND_ORDER - 1),
                     float(np.sqrt(np.mean(residual ** 2))))

"""Regressor-based adaptive control (``adaptive``; Slotine & Li 1987, the paper's ref [12]),
made robust: the estimate is kept physically consistent and bounded, the adaptation gain is
normalised, and a dead zone stops noise from driving it.

The rigid-body dynamics are linear in the links' inertial parameters. With e = q_d - q, the
reference velocity qd_r = qd_d + Lambda e and acceleration qdd_r = qdd_d + Lambda de, and
s = de + Lambda e,

.. math::

    \\tau = Y(q, \\dot q, \\dot q_r, \\ddot q_r)\\,\\hat\\theta + J_m \\ddot q_r + \\hat\\tau_f(\\dot q) + K_D s,
    \\qquad \\dot{\\hat\\phi} = \\mathrm{Proj}\\Big(\\frac{\\Gamma\\, Y_\\phi^T s_\\Delta}{n(Y)}\\Big)

* **Regressor.** Y theta = M(q) qdd_r + C(q, qd) qd_r + g(q), C from the Christoffel symbols (the
  form Slotine-Li's proof needs). Pinocchio's ``computeJointTorqueRegressor(q, v, a)`` gives
  M a + C(q, v) v + g; C(q, v) w is the symmetric bilinear form of c(v) = C(q, v) v, so
  C(q, v) w = [c(v + w) - c(v - w)] / 4 (polarisation), three regressor calls per tick.
* **Parameters.** Each massive link's 10 parameters (mass, first and second moments) are adapted
  through its pseudo-inertia J = [[Sigma, m c], [m c^T, m]] (Wensing, Kim, Slotine 2017):
  theta is physically consistent exactly when J is positive definite. The coordinates phi are
  J's entries after scaling lengths by the link's radius of gyration, in an orthonormal basis of
  symmetric matrices, so a scalar gain per link moves mass and moments alike and the
  projection below is the Euclidean one of the adaptation metric (which keeps the
  Lyapunov argument). Links without mass (the modified-DH intermediate frames) stay at zero.
* **Projection.** Onto {J : lo I <= J <= hi I} (eigenvalues of the scaled J clipped): positive
  definite (consistent) and bounded; lo and hi are the nominal link's extreme eigenvalues
  divided and multiplied by ``bound`` (default 3, so a link may weigh a third to three times its
  nominal mass).
* **Normalised gain.** Adaptation acts as an integral action on s of gain Y Gamma Y^T; dividing by
  n(Y) = 1 + ||Y Gamma^(1/2)||_F^2 / (K_D,min omega_a) keeps its corner frequency below omega_a
  (``adapt_bandwidth``) whatever the speed. Without it the gain grows with the square of the
  motion's accelerations and the law ran away within 0.05 s on fast gait (gait:4, 800 deg/s).
* **Dead zone and leakage.** s_Delta = s minus its clip to +-``dead_zone`` per joint: sensor noise
  (1e-3 rad/s on qd, 1e-4 rad on q give s noise of 1.6e-3 rad/s) does not adapt; an optional
  sigma-modification (``sigma``) leaks the estimate toward the model's.

The motors' armature J_m and the friction model are taken as known. The estimate starts at the
model's parameters; :attr:`Adaptive.estimate` is recorded by the simulator every tick (:meth:`Adaptive.record`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ExoPinError
from ..leg.friction import StribeckFriction
from ..leg.model import Robot
from ..paper import HYBRID_KP, HYBRID_KV
from ..util.numba_cache import entry_point
from . import baseline_kernels as kernels
from .base import Controller, Reference, RunRecord, Vector

__all__ = ["Adaptive", "link_parameters", "pseudo_inertias", "physically_consistent", "parameter_distance",
           "InertialCoordinates"]


def link_parameters(model: pin.Model) -> Vector:
    """The stacked dynamic parameters (10 per link) of ``model``, in the regressor's order.

    Parameters
    ----------
    model : pin.Model
        The robot's model.

    Returns
    -------
    ndarray, shape (10 (njoints - 1),)
        Per link: mass (kg), first moments (kg m), second moments (kg m^2), Pinocchio's order.
    """
    return np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])


def pseudo_inertias(theta: Vector) -> np.ndarray:
    """The 4 x 4 pseudo-inertia of each link of the stacked parameters ``theta``: (links, 4, 4).

    Parameters
    ----------
    theta : ndarray, shape (10 links,)
        Stacked dynamic parameters (:func:`link_parameters`).

    Returns
    -------
    ndarray, shape (links, 4, 4)
    """
    return np.array([pin.PseudoInertia.FromDynamicParameters(p).toMatrix() for p in np.reshape(theta, (-1, 10))])


def physically_consistent(theta: Vector, tol: float = 0.0) -> bool:
    """Whether every link of ``theta`` with mass has a positive-definite pseudo-inertia (a real
    body: positive mass, inertia satisfying the triangle inequalities), smallest eigenvalue > ``tol``.
    Links with every parameter zero (massless frames) are allowed.

    Parameters
    ----------
    theta : ndarray, shape (10 links,)
        Stacked dynamic parameters (:func:`link_parameters`).
    tol : float, optional
        The smallest eigenvalue a pseudo-inertia must exceed.

    Returns
    -------
    bool
    """
    for J in pseudo_inertias(theta):
        if np.any(J != 0.0) and np.linalg.eigvalsh(J)[0] <= tol:
            return False
    return True


def _sym_basis() -> np.ndarray:
    """An orthonormal basis (Frobenius) of symmetric 4 x 4 matrices: (10, 4, 4)."""
    out = []
    for i in range(4):
        for j in range(i, 4):
            E = np.zeros((4, 4))
            E[i, j] = E[j, i] = 1.0 if i == j else np.sqrt(0.5)
            out.append(E)
    return np.array(out)


_BASIS = _sym_basis()


def _gyration_scale(J: np.ndarray) -> np.ndarray:
    """S = diag(1/L, 1/L, 1/L, 1), L the radius of gyration sqrt(tr Sigma / m) of the body J."""
    L = np.sqrt(np.trace(J[:3, :3]) / J[3, 3])
    return np.diag([1 / L, 1 / L, 1 / L, 1.0])


class InertialCoordinates:
    """The adapted coordinates phi of the massive links of a model, and their projection.

    For link i with scale S_i (from the nominal body), phi_i are the coordinates of S_i J_i S_i in
    :data:`_BASIS`; theta_i = P_i phi_i with P_i a constant 10 x 10 matrix (J is linear in theta).

    Parameters
    ----------
    theta0 : ndarray, shape (10 links,)
        The nominal stacked parameters (:func:`link_parameters`): the scales and bounds.
    bound : float, optional
        Each link's scaled pseudo-inertia stays within [1/bound, bound] times its nominal
        extreme eigenvalues; above 1.

    Raises
    ------
    ExoPinError
        ``bound`` not above 1, or nominal parameters that are not physically consistent.
    """

    def __init__(self, theta0: Vector, bound: float = 3.0) -> None:
        if not bound > 1.0:
            raise ExoPinError(f"bound: must be > 1, got {bound!r}")
        self.theta0 = np.asarray(theta0, dtype=float).copy()
        J0 = pseudo_inertias(self.theta0)
        self.links = [i for i, J in enumerate(J0) if J[3, 3] > 0]
        if not physically_consistent(self.theta0):
            raise ExoPinError("adaptive: the model's own inertial parameters are not physically consistent")
        self.scale, self.P, self.lo, self.hi = [], [], [], []
        for i in self.links:
            S = _gyration_scale(J0[i])
            Sinv = np.linalg.inv(S)
            # theta of the body whose scaled pseudo-inertia is basis element k
            P = np.column_stack([pin.PseudoInertia.FromMatrix(Sinv @ E @ Sinv).toDynamicParameters() for E in _BASIS])
            lam = np.linalg.eigvalsh(S @ J0[i] @ S)
            self.scale.append(S)
            self.P.append(P)
            self.lo.append(lam[0] / bound)
            self.hi.append(lam[-1] * bound)
        self.phi0 = self.to_phi(self.theta0)

    @property
    def size(self) -> int:
        """Number of adapted coordinates (10 per massive link)."""
        return 10 * len(self.links)

    def to_phi(self, theta: Vector) -> Vector:
        """The coordinates of ``theta``'s massive links."""
        J = pseudo_inertias(theta)
        return np.concatenate([np.einsum("kab,ab->k", _BASIS, S @ J[i] @ S) for i, S in zip(self.links, self.scale)])

    def to_theta(self, phi: Vector) -> Vector:
        """The full stacked parameters (massless links zero, as in the model) of ``phi``."""
        theta = self.theta0.copy()
        for n, (i, P) in enumerate(zip(self.links, self.P)):
            theta[10 * i:10 * i + 10] = P @ phi[10 * n:10 * n + 10]
        return theta

    def regressor(self, Y: np.ndarray) -> np.ndarray:
        """Y_phi = Y P: the regressor in the adapted coordinates (n x size)."""
        return np.hstack([Y[:, 10 * i:10 * i + 10] @ P for i, P in zip(self.links, self.P)])

    def project(self, phi: Vector) -> Vector:
        """Euclidean projection of ``phi`` onto the consistent, bounded set: each link's scaled
        pseudo-inertia with its eigenvalues clipped to [lo, hi]."""
        out = np.empty_like(phi)
        for n in range(len(self.links)):
            Jt = np.einsum("k,kab->ab", phi[10 * n:10 * n + 10], _BASIS)
            w, V = np.linalg.eigh(Jt)
            Jt = (V * np.clip(w, self.lo[n], self.hi[n])) @ V.T
            out[10 * n:10 * n + 10] = np.einsum("kab,ab->k", _BASIS, Jt)
        return out


def parameter_distance(theta_hat: Vector, theta_true: Vector) -> float:
    """Relative distance of an estimate from the true parameters: the Frobenius norm of the
    pseudo-inertias' difference over the true ones', lengths scaled by each true link's radius of
    gyration (mass, first and second moments weigh alike). 0: exact.

    Parameters
    ----------
    theta_hat : ndarray, shape (10 links,)
        The estimate (e.g. :attr:`Adaptive.estimate`).
    theta_true : ndarray, shape (10 links,)
        The true parameters (the plant's :func:`link_parameters`).

    Returns
    -------
    float
    """
    Jh, Jt = pseudo_inertias(theta_hat), pseudo_inertias(theta_true)
    num = den = 0.0
    for a, b in zip(Jh, Jt):
        if b[3, 3] <= 0:
            continue
        S = _gyration_scale(b)
        num += float(np.sum((S @ (a - b) @ S) ** 2))
        den += float(np.sum((S @ b @ S) ** 2))
    return float(np.sqrt(num / den))


class Adaptive(Controller):
    """Robust Slotine-Li adaptive control on the model ``robot`` (its parameters: the initial estimate).

    Parameters
    ----------
    robot : Robot
        The controller's model of the plant; its inertial parameters are the initial estimate.
    lam : float or array_like, shape (nv,), optional
        Lambda, 1/s, the sliding surface's pole (default the hybrid's Kp/Kv).
    kd : float or array_like, shape (nv,), optional
        K_D, N m s/rad, the feedback on s (default the hybrid's Kv).
    gamma : float, optional
        Adaptation gain, 1/(N m s) per unit of the scaled coordinates, scaled by each link's
        nominal mass (Gamma_i = gamma m_i). Default 200.
    adapt_bandwidth : float, optional
        omega_a, 1/s: the normalisation keeps the adaptation's integral corner below it
        (default 20, under the loop's slow pole Kp/Kv = 12 1/s times 2).
    dead_zone : float or array_like, shape (nv,), optional
        Per-joint dead zone on s, rad/s (default 5e-3: three times the s noise of 1e-3 rad/s
        velocity and 1e-4 rad position noise; the tracking error it admits, dead_zone / Lambda,
        is 0.024 deg).
    sigma : float, optional
        Sigma-modification (leakage toward the model's parameters), 1/s; default 0 (the
        projection already bounds the estimate).
    bound : float, optional
        Each link's scaled pseudo-inertia stays within [1/bound, bound] times its nominal
        extreme eigenvalues (default 3).
    compensate_friction : bool, optional
        Add the model's friction at the measured velocity.

    Raises
    ------
    ExoPinError
        A gain, bandwidth, dead zone or bound out of range, or a model whose parameters are not
        physically consistent.
    """

    name = "adaptive"
    adds_load = True

    def __init__(self, robot: Robot, lam: float | Vector = HYBRID_KP / HYBRID_KV, kd: float | Vector = HYBRID_KV,
                 gamma: float = 200.0, adapt_bandwidth: float = 20.0, dead_zone: float | Vector = 5e-3,
                 sigma: float = 0.0, bound: float = 3.0, compensate_friction: bool = True) -> None:
        super().__init__()
        n = robot.nv
        self.model, self.data = robot.model, robot.model.createData()
        self.lam = np.broadcast_to(np.asarray(lam, dtype=float), (n,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (n,)).copy()
        self.dead_zone = np.broadcast_to(np.asarray(dead_zone, dtype=float), (n,)).copy()
        if np.any(self.lam <= 0) or np.any(self.kd <= 0):
            raise ExoPinError("lam, kd: must be positive")
        for key, x in (("gamma", gamma), ("sigma", sigma)):
            if not (np.isfinite(x) and x >= 0):
                raise ExoPinError(f"{key}: must be >= 0 and finite, got {x!r}")
        if not (np.isfinite(adapt_bandwidth) and adapt_bandwidth > 0):
            raise ExoPinError(f"adapt_bandwidth: must be positive, got {adapt_bandwidth!r}")
        if not np.all(np.isfinite(self.dead_zone)) or np.any(self.dead_zone < 0):
            raise ExoPinError("dead_zone: must be >= 0 and finite")
        self.coords = InertialCoordinates(link_parameters(self.model), bound)
        masses = np.repeat([self.model.inertias[i + 1].mass for i in self.coords.links], 10)
        self.gain = float(gamma) * masses  # diagonal of Gamma in phi
        self.adapt_bandwidth, self.sigma = float(adapt_bandwidth), float(sigma)
        self.armature = np.array(self.model.armature, dtype=float)
        self.friction: StribeckFriction | None = robot.friction if compensate_friction else None
        self._setup_ticks(n)
        self.reset()

    def _setup_ticks(self, n: int) -> None:
        """The compiled ticks' models, constants and buffers (the gains are read here, once).

        Y theta + J_m a_r is RNEA on a model whose inertias are the estimate: with p = (v + w) / 2,
        m = (v - w) / 2, M a_r + C(q, v) w + g + J_m a_r = rnea_hat(q, p, a_r) - rnea_hat,0(q, m, 0)
        (c(p) - c(m) is the symmetric bilinear form c(v, w); the second model has no gravity).
        """
        self._shape = (n,)
        self._zero = np.zeros(n)
        self._hat, self._hat0 = pin.Model(self.model), pin.Model(self.model)
        self._hat0.gravity = pin.Motion.Zero()
        self._hat_data, self._hat0_data = self._hat.createData(), self._hat0.createData()
        self._synced: Vector | None = None  # the estimate the two models carry
        # The kernels' one array: rows Lambda, K_D, a_r, p, m, s, the friction at v, ff, fb, the
        # friction's parameters (kernels.adaptive_reference).
        rows = [self.lam, self.kd, np.zeros((7, n))] + ([self.friction.packed] if self.friction is not None else [])
        self._K = K = np.vstack(rows)
        self.lam, self.kd = K[0], K[1]
        for x in (self.lam, self.kd):
            x.flags.writeable = False  # views of the kernels' constants
        self._a_r, self._p, self._m, self._ff, self._fb = K[2], K[3], K[4], K[7], K[8]
        c = self.coords
        self._links = np.array(c.links, dtype=np.int64)
        self._Pm = np.array(c.P).reshape(len(c.links), 10, 10)
        self._bounds = np.array([c.lo, c.hi], dtype=float).reshape(2, len(c.links))
        self._G = np.vstack([self.gain, c.phi0])
        self._normc = float(self.kd.min()) * self.adapt_bandwidth
        z = self._zero
        Y = np.zeros((n, 10 * (self.model.njoints - 1)))
        self._ref = entry_point(kernels.adaptive_reference, z, z, z, z, z, K)
        self._torque = entry_point(kernels.adaptive_torque, z, z, K)
        self._jac = entry_point(kernels.adaptive_jacobian, np.zeros((n, n)), z, K, np.zeros((2, n, n)))
        self._update = entry_point(kernels.adaptive_update, Y, Y, K, self.dead_zone, self._links, self._Pm, _BASIS,
                                   self._bounds, self._G, c.theta0, 1e-3, self.sigma, self._normc, c.phi0,
                                   c.phi0.copy(), c.theta0.copy())

    def _sync(self) -> None:
        """The estimate's models carry :attr:`estimate` (its massive links; the others stay the model's)."""
        theta = self.estimate
        for i in self.coords.links:
            inertia = pin.Inertia.FromDynamicParameters(theta[10 * i:10 * i + 10])
            self._hat.inertias[i + 1] = inertia
            self._hat0.inertias[i + 1] = inertia
        self._synced = theta

    def reset(self) -> None:
        super().reset()
        self.phi = self.coords.phi0.copy()
        self.estimate = self.coords.to_theta(self.phi)
        self._sync()

    @property
    def theta0(self) -> Vector:
        """The model's parameters (the initial estimate)."""
        return self.coords.theta0

    def record(self) -> Vector:
        """The estimate at this tick (:attr:`estimate`): the simulator records it every sample.

        Returns
        -------
        ndarray, shape (10 links,)
        """
        return self.estimate

    def run_record(self, values: Vector, plant_model) -> RunRecord:
        """A run's estimates against the plant's own parameters: the distance at each sample
        (:func:`parameter_distance`), the metrics ``parameter_error`` (initial, final, largest),
        ``estimate_physically_consistent`` (every tenth sample) and ``estimate_final``, and the columns
        ``param_error`` and ``mass_hat<link>`` (each link with a mass).

        Parameters
        ----------
        values : ndarray, shape (n, 10 links)
            The estimates, one row a sample.
        plant_model : pinocchio.Model
            The plant's model.

        Returns
        -------
        RunRecord
        """
        truth = link_parameters(plant_model)
        d = np.array([parameter_distance(e, truth) for e in values])
        if not d.size:  # no samples: diverged at the first
            metrics = {"parameter_error": None, "estimate_physically_consistent": None, "estimate_final": None}
        else:
            metrics = {"parameter_error": {"initial": float(d[0]), "final": float(d[-1]), "max": float(d.max())},
                       "estimate_physically_consistent": bool(all(physically_consistent(e) for e in values[::10])),
                       "estimate_final": values[-1].tolist()}
        links = [i for i in range(values.shape[1] // 10) if truth[10 * i] > 0]
        return RunRecord(values, truth, d, metrics, ("param_error", *(f"mass_hat{i + 1}" for i in links)),
                         np.hstack([d[:, None], values[:, [10 * i for i in links]]]))

    def _regressor(self, q: Vector, v: Vector, w: Vector, a: Vector) -> np.ndarray:
        """Y with Y theta = M(q) a + C(q, v) w + g(q) (Christoffel C; module docstring)."""
        m, d = self.model, self.data
        Y = pin.computeJointTorqueRegressor(m, d, q, np.zeros_like(v), a).copy()
        Yp = pin.computeJointTorqueRegressor(m, d, q, v + w, np.zeros_like(a)).copy()
        Ym = pin.computeJointTorqueRegressor(m, d, q, v - w, np.zeros_like(a))
        Y += 0.25 * (Yp - Ym)
        return Y

    def compute(self, t: float, q: Vector, v: Vector, ref: Reference) -> Vector:
        """Y theta + J_m a_r + friction + K_D s as two RNEAs on the estimate's models around two
        compiled calls (:func:`~exo_pin.controllers.baseline_kernels.adaptive_reference`, ``adaptive_torque``).

        Parameters
        ----------
        t : float
            Time, s (unused).
        q : ndarray, shape (nv,)
            Measured positions, rad.
        v : ndarray, shape (nv,)
            Measured velocities, rad/s.
        ref : Reference
            The desired motion.

        Returns
        -------
        ndarray, shape (nv,)
            The torques, N m (a new array). :attr:`last_split` holds its feedforward and feedback
            in the controller's own buffers, which the next call overwrites (copy them to keep them).
        """
        q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
        if not self._ref(q, v, ref[0], ref[1], ref[2], self._K):
            raise ExoPinError("adaptive: the compiled tick refused its vectors")  # tick_arrays checked them
        if self.estimate is not self._synced:  # replaced since the last advance or reset
            self._sync()
        tau = pin.rnea(self._hat, self._hat_data, q, self._p, self._a_r)  # a new array: tau is written into it
        self._torque(tau, pin.rnea(self._hat0, self._hat0_data, q, self._m, self._zero), self._K)
        self.last_split = (self._ff, self._fb)
        return tau

    def phi_rate(self, Y: np.ndarray, s: Vector) -> Vector:
        """d phi/dt before projection: normalised gradient on the dead-zoned s, with leakage.

        Parameters
        ----------
        Y : ndarray, shape (nv, 10 links)
            The regressor at the sample (Y theta = M qdd_r + C qd_r + g).
        s : ndarray, shape (nv,)
            The sliding variable, rad/s.

        Returns
        -------
        ndarray, shape (size,)
            In the adapted coordinates phi, per second.
        """
        Yp = self.coords.regressor(Y)
        s_dz = s - np.clip(s, -self.dead_zone, self.dead_zone)
        norm = 1.0 + float(np.sum(Yp * Yp * self.gain)) / (float(self.kd.min()) * self.adapt_bandwidth)
        rate = self.gain * (Yp.T @ s_dz) / norm
        if self.sigma:
            rate -= self.sigma * (self.phi - self.coords.phi0)
        return rate

    def advance(self, dt: float, t: float, q: Vector, v: Vector, ref: Reference) -> None:
        # The regressor as two calls, Y(q, p, a_r) - Y_0(q, m, 0) (the second without gravity), then
        # phi_rate, the projection and the parameters in one compiled call.
        q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
        if not self._ref(q, v, ref[0], ref[1], ref[2], self._K):
            raise ExoPinError("adaptive: the compiled tick refused its vectors")
        Y1 = pin.computeJointTorqueRegressor(self.model, self.data, q, self._p, self._a_r)
        Y2 = pin.computeJointTorqueRegressor(self._hat0, self._hat0_data, q, self._m, self._zero)
        phi, theta = np.empty_like(self.phi), np.empty_like(self.estimate)
        c = self.coords
        self._update(Y1, Y2, self._K, self.dead_zone, self._links, self._Pm, _BASIS, self._bounds, self._G, c.theta0,
                     float(dt), self.sigma, self._normc, self.phi, phi, theta)
        self.phi, self.estimate = phi, theta
        self._sync()

    def feedback_jacobian(self, t: float, q: Vector, v: Vector, ref: Reference) -> tuple[Vector, Vector]:
        # The stiff part: K_D s and the model's M(q) Lambda on de (through qdd_r).
        q, v, ref = kernels.tick_arrays(self._shape, q, v, ref)
        out = np.empty((2, *self._shape, *self._shape))
        self._jac(pin.crba(self.model, self.data, q), v, self._K, out)  # CRBA: the upper triangle
        return out[0], out[1]

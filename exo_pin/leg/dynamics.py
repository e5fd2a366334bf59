"""Rigid-body dynamics of any loaded robot: thin, typed wrappers over Pinocchio.

The equation of motion, eq (36) with friction, eq (38):

.. math::  \\tau = M(q)\\,\\ddot q + V(q, \\dot q) + G(q) + \\tau_f(\\dot q)

``M`` comes from CRBA, ``V + G`` (``nle``) from ``nonLinearEffects``, ``G`` from
``computeGeneralizedGravity``, inverse dynamics from RNEA and forward dynamics (eq 40) from
ABA; armature (``model.armature``) is part of ``M`` in all of them. Every function takes the
model and a ``pin.Data`` that the caller owns, as Pinocchio does, and returns a fresh array.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import ExoPinError, SingularConfigurationError
from ..util.reading import shown
from .friction import StribeckFriction

__all__ = [
    "mass_matrix",
    "nonlinear_effects",
    "coriolis_centrifugal",
    "gravity",
    "inverse_dynamics",
    "forward_dynamics",
    "kinetic_energy",
    "potential_energy",
    "min_mass_eigenvalue",
]

Vector = NDArray[np.float64]


def _vec(x: ArrayLike, n: int, name: str) -> Vector:
    if x is None:
        raise ExoPinError(f"{name}: expected an array of shape ({n},), got None", option=name)
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ExoPinError(f"{name}: expected an array of {n} numbers, got {type(x).__name__} {shown(x)}",
                          option=name) from None
    if arr.shape != (n,):
        raise ExoPinError(f"{name}: expected shape ({n},), got {arr.shape}", option=name)
    return arr


_OWNER = "_exo_pin_model"
"""The attribute a checked ``pin.Data`` keeps its model under (:func:`_check_pair`)."""


def _check_pair(model: pin.Model, data: pin.Data) -> None:
    """Refuse a ``data`` not made for ``model`` before Pinocchio sees it: Pinocchio reads a foreign
    workspace's joints as its own (``boost::bad_get``, then memory corruption and a segmentation fault).

    The full check (``model.check(data)``: every size, joints, frames; and each joint's type) runs once
    per pair; the data then keeps a reference to its model, so a later call costs one attribute read
    (0.1 us, against 2 us for ``nonlinear_effects`` and 12 us for ``mass_matrix`` on the leg).
    """
    if getattr(data, _OWNER, _OWNER) is model:  # _OWNER: no model can be it
        return
    try:
        ok = model.check(data) and all(data.joints[i].shortname()[9:] == model.joints[i].shortname()[10:]
                                       for i in range(1, model.njoints))
    except (AttributeError, TypeError):  # TypeError: Boost.Python's ArgumentError (not a Model, not a Data)
        if not isinstance(model, pin.Model):
            raise ExoPinError(f"model: expected a pin.Model, got {type(model).__name__}", option="model") from None
        ok = False
    if not ok:
        if not isinstance(data, pin.Data):
            raise ExoPinError(f"data: expected a pin.Data of this model (model.createData()), got "
                              f"{type(data).__name__}", option="data")
        raise ExoPinError(f"data: a pin.Data made for another model ({len(data.joints)} joints, M "
                          f"{data.M.shape[0]}x{data.M.shape[1]}; this model has {model.njoints} joints, nv = "
                          f"{model.nv}); create it with model.createData()", option="data")
    setattr(data, _OWNER, model)


def mass_matrix(model: pin.Model, data: pin.Data, q: ArrayLike) -> Vector:
    """M(q), eq (36): the joint-space inertia matrix including armature (CRBA), symmetric.

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.

    Returns
    -------
    ndarray, shape (nv, nv)
        kg m^2 (rad-based joints).

    Raises
    ------
    ExoPinError
        ``q`` of the wrong shape (every function here checks its arrays' shapes so).

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> M = dynamics.mass_matrix(model, data, robot.neutral())
    >>> M.shape
    (7, 7)
    >>> bool(np.allclose(M, M.T)), bool(np.all(np.linalg.eigvalsh(M) > 0))  # symmetric positive definite
    (True, True)
    """
    _check_pair(model, data)
    M = pin.crba(model, data, _vec(q, model.nq, "q"))
    return np.triu(M) + np.triu(M, 1).T  # CRBA's contract is the upper triangle


def nonlinear_effects(model: pin.Model, data: pin.Data, q: ArrayLike, v: ArrayLike) -> Vector:
    """V(q, v) + G(q): Coriolis, centrifugal and gravity torques together (``nle``).

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.
    v : array_like, shape (nv,)
        Joint velocities, rad/s.

    Returns
    -------
    ndarray, shape (nv,)
        N m.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> q, v = np.radians([5, 30, 0, -45, 0, 10, 0]), np.full(7, 0.5)
    >>> nle = dynamics.nonlinear_effects(model, data, q, v)
    >>> V, G = dynamics.coriolis_centrifugal(model, data, q, v), dynamics.gravity(model, data, q)
    >>> bool(np.allclose(nle, V + G))
    True
    """
    _check_pair(model, data)
    return np.array(pin.nonLinearEffects(model, data, _vec(q, model.nq, "q"), _vec(v, model.nv, "v")))


def gravity(model: pin.Model, data: pin.Data, q: ArrayLike) -> Vector:
    """G(q), eq (36): generalised gravity torques.

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.

    Returns
    -------
    ndarray, shape (nv,)
        N m.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> q = np.radians([0, 30, 0, 0, 0, 0, 0])  # the hip flexed 30 deg
    >>> G = dynamics.gravity(model, data, q)
    >>> bool(np.allclose(G, dynamics.inverse_dynamics(model, data, q, np.zeros(7), np.zeros(7))))  # the torque to hold q
    True
    >>> bool(G[1] > 0)  # gravity pulls the flexed thigh back down: holding it takes flexion torque
    True
    """
    _check_pair(model, data)
    return np.array(pin.computeGeneralizedGravity(model, data, _vec(q, model.nq, "q")))


def coriolis_centrifugal(model: pin.Model, data: pin.Data, q: ArrayLike, v: ArrayLike) -> Vector:
    """V(q, v), eq (36): the Coriolis and centrifugal vector, ``nle - G``.

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.
    v : array_like, shape (nv,)
        Joint velocities, rad/s.

    Returns
    -------
    ndarray, shape (nv,)
        N m.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> q, v = np.radians([5, 30, 0, -45, 0, 10, 0]), np.full(7, 0.5)
    >>> V = dynamics.coriolis_centrifugal(model, data, q, v)
    >>> bool(np.allclose(dynamics.coriolis_centrifugal(model, data, q, 2 * v), 4 * V))  # quadratic in v
    True
    >>> bool(np.allclose(dynamics.coriolis_centrifugal(model, data, q, np.zeros(7)), 0.0))
    True
    """
    return nonlinear_effects(model, data, q, v) - gravity(model, data, q)


def inverse_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    friction: StribeckFriction | None = None,
) -> Vector:
    """Joint torques for a motion, eq (36) by RNEA, plus friction torques as eq (38).

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.
    v : array_like, shape (nv,)
        Joint velocities, rad/s.
    a : array_like, shape (nv,)
        Joint accelerations, rad/s^2.
    friction : StribeckFriction, optional
        Joint friction, eq (41), added at ``v``; default none.

    Returns
    -------
    ndarray, shape (nv,)
        The torques, N m.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> q, v = np.radians([5, 30, 0, -45, 0, 10, 0]), np.full(7, 0.5)
    >>> a = np.linspace(-2.0, 2.0, 7)
    >>> tau = dynamics.inverse_dynamics(model, data, q, v, a)  # RNEA
    >>> M, nle = dynamics.mass_matrix(model, data, q), dynamics.nonlinear_effects(model, data, q, v)
    >>> bool(np.allclose(tau, M @ a + nle))  # eq (36)
    True
    >>> tau_f = dynamics.inverse_dynamics(model, data, q, v, a, friction=robot.friction)
    >>> bool(np.allclose(tau_f - tau, robot.friction.torque(v)))  # eq (38)
    True
    """
    _check_pair(model, data)
    tau = np.array(pin.rnea(model, data, _vec(q, model.nq, "q"), _vec(v, model.nv, "v"), _vec(a, model.nv, "a")))
    if friction is not None:
        tau += friction.torque(v)
    return tau


def forward_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: ArrayLike,
    v: ArrayLike,
    tau: ArrayLike,
    friction: StribeckFriction | None = None,
    check_singular: bool = True,
) -> Vector:
    """Joint accelerations, eq (37) by ABA, or eq (40) when friction is given.

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.
    v : array_like, shape (nv,)
        Joint velocities, rad/s.
    tau : array_like, shape (nv,)
        The drive torques, N m.
    friction : StribeckFriction, optional
        Joint friction, eq (41): subtracted from ``tau`` at ``v``; default none.
    check_singular : bool, optional
        Inspect ABA's pivots (about 10 us on the leg, several times ABA itself); a loop that
        has already checked its configurations can turn it off.

    Returns
    -------
    ndarray, shape (nv,)
        The accelerations, rad/s^2.

    Raises
    ------
    SingularConfigurationError
        M(q) is singular: ABA returned a non-finite result or divided by an articulated
        inertia below 1e-12 kg m^2 (the bare hip gimbal).

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> q, v = np.radians([5, 30, 0, -45, 0, 10, 0]), np.full(7, 0.5)
    >>> a = np.linspace(-2.0, 2.0, 7)
    >>> tau = dynamics.inverse_dynamics(model, data, q, v, a, friction=robot.friction)
    >>> bool(np.allclose(dynamics.forward_dynamics(model, data, q, v, tau, friction=robot.friction), a))  # ABA inverts RNEA
    True
    """
    _check_pair(model, data)
    v = _vec(v, model.nv, "v")
    drive = _vec(tau, model.nv, "tau")
    if friction is not None:
        drive = drive - friction.torque(v)
    a = np.array(pin.aba(model, data, _vec(q, model.nq, "q"), v, drive))
    if not np.all(np.isfinite(a)) or (check_singular and _max_aba_pivot_inverse(model, data) > _PIVOT_INVERSE_LIMIT):
        raise SingularConfigurationError(
            f"forward dynamics is undefined at q = {np.round(np.asarray(q), 4).tolist()}: M(q) is singular "
            f"(smallest eigenvalue {min_mass_eigenvalue(model, data, q):.3g}); give the joints armature"
        )
    return a


_PIVOT_INVERSE_LIMIT = 1e12
"""ABA factorises M through each joint's articulated inertia D_i = S_i^T I_i^A S_i (plus
armature). A pivot below 1e-12 kg m^2 is rounding noise: M is singular to working precision
and the accelerations ABA returns (of order 1e15 rad/s^2 at the bare hip gimbal) are meaningless."""


def _max_aba_pivot_inverse(model: pin.Model, data: pin.Data) -> float:
    joints = data.joints
    return float(max(joints[i].Dinv.max() for i in range(1, model.njoints)))


def min_mass_eigenvalue(model: pin.Model, data: pin.Data, q: ArrayLike) -> float:
    """The smallest eigenvalue of M(q), kg m^2: how far M is from singular.

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.

    Returns
    -------
    float
        kg m^2.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> bool(dynamics.min_mass_eigenvalue(model, data, robot.neutral()) > 0.01)
    True
    >>> gimbal = np.radians([0, 90, 0, 0, 0, 0, 0])  # hip flexion at 90 deg: joints 1 and 3 aligned
    >>> round(dynamics.min_mass_eigenvalue(model, data, gimbal), 4)  # only the armature, 0.01 kg m^2, is left
    0.01
    """
    _check_pair(model, data)
    return float(np.linalg.eigvalsh(mass_matrix(model, data, q))[0])


def kinetic_energy(model: pin.Model, data: pin.Data, q: ArrayLike, v: ArrayLike) -> float:
    """Kinetic energy, eqs (12)-(13), from the bodies' spatial velocities, plus the rotors'.

    Computed link by link (sum of v_i^T I_i v_i / 2 after forward kinematics) and adds
    armature * v^2 / 2, so it is an independent check of v^T M v / 2. (Pinocchio 4.1's
    ``computeKineticEnergy`` accounts armature differently, so it is not used here.)

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller (forward kinematics is left in it).
    q : array_like, shape (nq,)
        Joint positions, rad.
    v : array_like, shape (nv,)
        Joint velocities, rad/s.

    Returns
    -------
    float
        J.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> q, v = np.radians([5, 30, 0, -45, 0, 10, 0]), np.full(7, 0.5)
    >>> T = dynamics.kinetic_energy(model, data, q, v)
    >>> bool(np.isclose(T, 0.5 * v @ dynamics.mass_matrix(model, data, q) @ v))  # v^T M v / 2
    True
    """
    _check_pair(model, data)
    q = _vec(q, model.nq, "q")
    v = _vec(v, model.nv, "v")
    pin.forwardKinematics(model, data, q, v)
    rigid = sum(model.inertias[i].vtiv(data.v[i]) for i in range(1, model.njoints))
    return 0.5 * float(rigid) + 0.5 * float(np.dot(np.asarray(model.armature), v * v))


def potential_energy(model: pin.Model, data: pin.Data, q: ArrayLike) -> float:
    """Gravitational potential energy, eqs (10)-(11), with u_ref = 0 at the pelvis origin.

    Parameters
    ----------
    model : pin.Model
        The robot's model.
    data : pin.Data
        Its workspace, owned by the caller.
    q : array_like, shape (nq,)
        Joint positions, rad.

    Returns
    -------
    float
        J.

    Examples
    --------
    >>> import numpy as np
    >>> from exo_pin.leg import dynamics, load_subject
    >>> robot = load_subject(geometry=False)
    >>> model, data = robot.model, robot.create_data()
    >>> hanging = dynamics.potential_energy(model, data, robot.neutral())
    >>> hanging < 0  # the leg hangs below the pelvis origin
    True
    >>> bool(dynamics.potential_energy(model, data, np.radians([0, 60, 0, 0, 0, 0, 0])) > hanging)  # a flexed hip lifts it
    True
    """
    _check_pair(model, data)
    return float(pin.computePotentialEnergy(model, data, _vec(q, model.nq, "q")))

"""`exo-pin urdf --format osim`: OpenSim's inverse dynamics on the exported model is exo_pin's RNEA, joint by joint.

At random states inside the joint limits: ``InverseDynamicsSolver.solve`` on the welded model against
``pinocchio.rnea``; with a ground reaction (force at a point, free moment) on the foot, as OpenSim body
forces and as an ``ExternalForce`` read from a Storage, against ``loaded_inverse_dynamics``; on the free
pelvis against ``MovingBase.inverse_dynamics`` (the seven joint rows). OpenSim's coordinates carry no
armature, so ``armature * udot`` is added to OpenSim's torques; the leg has no friction on either side.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import exo_pin
from exo_pin.cli import main
from exo_pin.leg.loads import BaseMotion, MovingBase, Wrench, loaded_inverse_dynamics
from exo_pin.leg.opensim_model import FREE_COORDINATES, OPENSIM_TO_LEG, model_to_osim, render_osim

opensim = pytest.importorskip("opensim", reason="the OpenSim parity tests need OpenSim's Python package "
                                                "(opensim 4.5+, in the test extra: pip install -e '.[test]')")
opensim.Logger.removeFileSink()  # no opensim.log in the working folder
opensim.Logger.setLevelString("warn")

TORQUE_TOL = 1e-6  # N m
L = OPENSIM_TO_LEG  # OpenSim ground axes -> the leg's; ground = L.T @ leg
N_STATES = 25


@pytest.fixture(scope="module")
def robot():
    return exo_pin.load_subject(geometry=False, friction=None)


class OsimLeg:
    """An exported model loaded back into OpenSim, its state, and its inverse dynamics by coordinate name."""

    def __init__(self, path, add_force=None):
        self.model = opensim.Model(str(path))
        self.keep = add_force(self.model) if add_force else None  # the Storage an ExternalForce reads stays alive
        self.state = self.model.initSystem()
        self.solver = opensim.InverseDynamicsSolver(self.model)
        names = self.model.getCoordinateNamesInMultibodyTreeOrder()
        self.order = [names.getElt(i) for i in range(names.size())]  # the mobility (u, udot, result) order
        self.coords = self.model.getCoordinateSet()
        bodies = self.model.getBodySet()
        self.n_mobods = 1 + max(bodies.get(i).getMobilizedBodyIndex() for i in range(bodies.getSize()))

    def set(self, q: dict, u: dict) -> None:
        for name in self.order:
            self.coords.get(name).setValue(self.state, float(q[name]), False)
            self.coords.get(name).setSpeedValue(self.state, float(u[name]))
        self.model.realizeVelocity(self.state)

    def solve(self, q: dict, u: dict, udot: dict, foot=None) -> dict:
        """Generalized forces by name; ``foot`` = (force, point, moment) in ground axes on the foot body."""
        self.set(q, u)
        acc = opensim.Vector([float(udot[n]) for n in self.order])
        tau = np.array(self.solver.solve(self.state, acc).to_numpy())  # the model's forces: gravity, any ExternalForce
        if foot is not None:  # solve(s, udot, Q, F) takes F per mobilized body, at its origin, in ground; no gravity
            F, P, M = (np.asarray(x, dtype=float) for x in foot)
            body = self.model.getBodySet().get("foot")
            origin = body.getPositionInGround(self.state).to_numpy()
            zero = opensim.SpatialVec(opensim.Vec3(0.0), opensim.Vec3(0.0))
            forces = opensim.VectorOfSpatialVec(self.n_mobods, zero)
            none = opensim.Vector(len(self.order), 0.0)
            bare = np.array(self.solver.solve(self.state, acc, none, forces).to_numpy())
            forces.set(body.getMobilizedBodyIndex(), opensim.SpatialVec(opensim.Vec3(*(M + np.cross(P - origin, F))),
                                                                        opensim.Vec3(*F)))
            tau = tau + np.array(self.solver.solve(self.state, acc, none, forces).to_numpy()) - bare
        return dict(zip(self.order, tau))


def _write(tmp_path_factory, pelvis: str):
    path = tmp_path_factory.mktemp(f"osim_{pelvis}") / f"leg_{pelvis}.osim"
    path.write_text(render_osim(pelvis=pelvis), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def welded(tmp_path_factory):
    return OsimLeg(_write(tmp_path_factory, "welded"))


@pytest.fixture(scope="module")
def free(tmp_path_factory):
    return OsimLeg(_write(tmp_path_factory, "free"))


def states(robot, seed: int, n: int = N_STATES):
    rng = np.random.default_rng(seed)
    lo, hi = robot.position_limits
    for _ in range(n):
        yield rng.uniform(lo + 1e-3, hi - 1e-3), rng.normal(0.0, 2.0, 7), rng.normal(0.0, 20.0, 7)


def by_name(values) -> dict:
    return dict(zip(exo_pin.JOINT_NAMES, np.asarray(values, dtype=float)))


def joint_rows(result: dict) -> np.ndarray:
    return np.array([result[n] for n in exo_pin.JOINT_NAMES])


def ground_reaction(rng, foot_origin):
    """A force (up, mostly), a point near the foot and a free moment, in the leg's axes."""
    F = np.array([60.0, -30.0, 700.0]) + rng.normal(0.0, 20.0, 3)
    P = foot_origin + np.array([0.08, 0.01, -0.04]) + rng.normal(0.0, 0.02, 3)
    return F, P, np.array([0.0, 0.0, 6.0]) + rng.normal(0.0, 1.0, 3)


def to_ground(*vectors):
    return tuple(L.T @ np.asarray(v, dtype=float) for v in vectors)


# ---------------------------------------------------------------- a. welded, no load
def test_welded_inverse_dynamics_is_pinocchios_rnea(welded, robot):
    model, data, arm = robot.model, robot.create_data(), robot.armature
    err = np.zeros(7)
    for q, v, a in states(robot, 1):
        tau = joint_rows(welded.solve(by_name(q), by_name(v), by_name(a))) + arm * a
        err = np.maximum(err, np.abs(tau - pin.rnea(model, data, q, v, a)))
    assert np.all(err < TORQUE_TOL), f"max |OpenSim + armature udot - rnea| per joint, N m: {err}"


def test_the_check_is_not_blind_without_the_armature(welded, robot):
    q, v, a = next(states(robot, 2, 1))
    tau = joint_rows(welded.solve(by_name(q), by_name(v), by_name(a)))
    assert np.abs(tau - pin.rnea(robot.model, robot.create_data(), q, v, a)).max() > 1e3 * TORQUE_TOL


# ---------------------------------------------------------------- b. welded, a ground reaction on the foot
def test_welded_with_a_ground_reaction_is_loaded_inverse_dynamics(welded, robot):
    model, data, arm = robot.model, robot.create_data(), robot.armature
    rng, foot = np.random.default_rng(3), model.getFrameId("foot")
    err = np.zeros(7)
    for q, v, a in states(robot, 4):
        pin.framesForwardKinematics(model, data, q)
        F, P, M = ground_reaction(rng, data.oMf[foot].translation)
        want = loaded_inverse_dynamics(model, data, q, v, a, [Wrench("foot", F, P, M)])
        got = joint_rows(welded.solve(by_name(q), by_name(v), by_name(a), foot=to_ground(F, P, M))) + arm * a
        err = np.maximum(err, np.abs(got - want))
    assert np.all(err < TORQUE_TOL), f"max |OpenSim - loaded_inverse_dynamics| per joint, N m: {err}"


def test_an_external_force_from_a_storage_on_the_foot(tmp_path_factory, robot):
    """The way OpenSim's ID tool loads a ground reaction: an ExternalForce on ``foot``, its force, point and torque
    columns in ground (OpenSim's axes) from a Storage."""
    model, data, arm = robot.model, robot.create_data(), robot.armature
    q, v, a = next(states(robot, 5, 1))
    pin.framesForwardKinematics(model, data, q)
    F, P, M = ground_reaction(np.random.default_rng(6), data.oMf[model.getFrameId("foot")].translation)

    def add_force(osim_model):
        labels = ["time", "grf_vx", "grf_vy", "grf_vz", "grf_px", "grf_py", "grf_pz", "grf_tx", "grf_ty", "grf_tz"]
        storage = opensim.Storage()
        names = opensim.ArrayStr()
        for label in labels:
            names.append(label)
        storage.setColumnLabels(names)
        row = np.concatenate(to_ground(F, P, M))
        for t in np.linspace(0.0, 1.0, 11):
            storage.append(float(t), opensim.Vector(row.tolist()))
        force = opensim.ExternalForce(storage, "grf_v", "grf_p", "grf_t", "foot", "ground", "ground")
        force.setName("ground_reaction")
        osim_model.addForce(force)
        return storage

    leg = OsimLeg(_write(tmp_path_factory, "welded"), add_force)
    leg.state.setTime(0.5)
    got = joint_rows(leg.solve(by_name(q), by_name(v), by_name(a))) + arm * a
    want = loaded_inverse_dynamics(model, data, q, v, a, [Wrench("foot", F, P, M)])
    err = np.abs(got - want)
    assert np.all(err < TORQUE_TOL), f"max |OpenSim ExternalForce - loaded_inverse_dynamics| per joint, N m: {err}"


# ---------------------------------------------------------------- c. free pelvis
def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(b):
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(c_):
    c, s = np.cos(c_), np.sin(c_)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pelvis_coordinates(base: BaseMotion) -> tuple[dict, dict, dict]:
    """The free pelvis's (q, u, udot) for a BaseMotion: body-fixed X-Y-Z angles and their first two rates,
    and the hip centre's position, velocity and acceleration, all in the leg's world axes.

    w = E(a, b) r with E's columns x, Rx(a) y, Rx(a) Ry(b) z (r the angles' rates); dw/dt = E r' + E' r.
    """
    R = base.rotation
    b = np.arcsin(R[0, 2])
    a, c = np.arctan2(-R[1, 2], R[2, 2]), np.arctan2(-R[0, 1], R[0, 0])
    e1, e2, e3 = np.eye(3)[0], _rx(a) @ np.eye(3)[1], _rx(a) @ _ry(b) @ np.eye(3)[2]
    E = np.column_stack([e1, e2, e3])
    rate = np.linalg.solve(E, base.angular_velocity)
    spin = rate[0] * e1 + rate[1] * e2  # the angular velocity of the frame Rx(a) Ry(b)
    bias = rate[0] * rate[1] * np.cross(e1, e2) + rate[2] * np.cross(spin, e3)
    accel = np.linalg.solve(E, base.angular_acceleration - bias)
    names = FREE_COORDINATES
    return (dict(zip(names, [a, b, c, *base.position])), dict(zip(names, [*rate, *base.velocity])),
            dict(zip(names, [*accel, *base.acceleration])))


def random_base(rng) -> BaseMotion:
    R = _rx(rng.normal(0.0, 0.2)) @ _ry(rng.normal(0.0, 0.2)) @ _rz(rng.uniform(-np.pi, np.pi))
    return BaseMotion(R, rng.normal(0.0, 0.5, 3) + [0.0, 0.0, 0.9], rng.normal(0.0, 1.0, 3), rng.normal(0.0, 2.0, 3),
                      rng.normal(0.0, 5.0, 3), rng.normal(0.0, 20.0, 3))


def test_the_free_pelvis_coordinates_are_the_base_motion(free):
    """Pose and angular velocity of OpenSim's pelvis, in ground, from :func:`pelvis_coordinates` (the mapping the
    parity below relies on)."""
    rng = np.random.default_rng(8)
    for _ in range(5):
        base = random_base(rng)
        qb, ub, _ = pelvis_coordinates(base)
        free.set({**qb, **by_name(np.zeros(7))}, {**ub, **by_name(np.zeros(7))})
        pelvis = free.model.getBodySet().get("pelvis")
        X = pelvis.getTransformInGround(free.state)
        R = np.array([[X.R().get(i, j) for j in range(3)] for i in range(3)])
        np.testing.assert_allclose(L @ R, base.rotation, atol=1e-14)
        np.testing.assert_allclose(L @ X.p().to_numpy(), base.position, atol=1e-14)
        w = pelvis.getAngularVelocityInGround(free.state).to_numpy()
        np.testing.assert_allclose(L @ w, base.angular_velocity, atol=1e-12)


@pytest.mark.parametrize("loaded", [False, True], ids=["no_load", "ground_reaction"])
def test_free_pelvis_joint_rows_are_moving_base_inverse_dynamics(free, robot, loaded):
    moving, arm = MovingBase(robot), robot.armature
    rng = np.random.default_rng(9 + loaded)
    foot = moving.model.getFrameId("foot")
    err = np.zeros(7)
    for q, v, a in states(robot, 10 + loaded):
        base = random_base(rng)
        qb, ub, ab = pelvis_coordinates(base)
        wrenches, load = [], None
        if loaded:
            qf, _, _ = base.free_flyer()
            pin.framesForwardKinematics(moving.model, moving.data, np.concatenate([qf, q]))
            F, P, M = ground_reaction(rng, moving.data.oMf[foot].translation)
            wrenches, load = [Wrench("foot", F, P, M)], to_ground(F, P, M)
        want = moving.inverse_dynamics(base, q, v, a, wrenches)
        result = free.solve({**qb, **by_name(q)}, {**ub, **by_name(v)}, {**ab, **by_name(a)}, foot=load)
        err = np.maximum(err, np.abs(joint_rows(result) + arm * a - want))
    assert np.all(err < TORQUE_TOL), f"max |OpenSim - MovingBase.inverse_dynamics| per joint, N m: {err}"


# ---------------------------------------------------------------- d. the file
def test_the_file_is_the_subjects_leg(welded, free, robot):
    for leg, first in ((welded, ()), (free, FREE_COORDINATES)):
        coords = leg.model.getCoordinateSet()
        assert [coords.get(i).getName() for i in range(coords.getSize())] == [*first, *exo_pin.JOINT_NAMES]
        assert leg.order == [*first, *exo_pin.JOINT_NAMES]
        bodies = leg.model.getBodySet()
        total = sum(bodies.get(i).getMass() for i in range(bodies.getSize()))
        segments = robot.anthropometry.segments
        assert total == pytest.approx(sum(s.mass for s in segments), rel=1e-12)
        assert leg.model.getGravity().to_numpy().tolist() == [0.0, -9.81, 0.0]
    lo, hi = robot.position_limits
    for k, name in enumerate(exo_pin.JOINT_NAMES):
        c = welded.coords.get(name)
        assert (c.getRangeMin(), c.getRangeMax()) == (lo[k], hi[k]) and c.getMotionType() == 1  # Rotational
    for name, link in (("thigh", "hip_rotation"), ("shank", "knee_rotation"), ("foot", "ankle_inversion")):
        body, inertia = welded.model.getBodySet().get(name), robot.model.inertias[robot.model.getJointId(link)]
        assert body.getMass() == inertia.mass
        np.testing.assert_array_equal(body.getMassCenter().to_numpy(), inertia.lever)


def test_foot_toe_and_heel_are_where_pinocchio_has_them(welded, robot):
    model, data = robot.model, robot.create_data()
    for q, v, _ in states(robot, 12, 5):
        welded.set(by_name(q), by_name(v))
        pin.framesForwardKinematics(model, data, q)
        for name, path in (("foot", "/bodyset/foot"), ("toe", "/bodyset/foot/toe"), ("heel", "/bodyset/foot/heel")):
            frame = welded.model.getComponent(path)
            X = opensim.PhysicalFrame.safeDownCast(frame).getTransformInGround(welded.state)
            R = np.array([[X.R().get(i, j) for j in range(3)] for i in range(3)])
            pose = data.oMf[model.getFrameId(name)]
            np.testing.assert_allclose(L @ X.p().to_numpy(), pose.translation, atol=1e-14)
            np.testing.assert_allclose(L @ R, pose.rotation, atol=1e-14)


def test_a_model_osim_cannot_write_is_refused(robot):
    with pytest.raises(exo_pin.ExoPinError, match="pelvis: expected welded or free"):
        render_osim(pelvis="floating")
    flyer = MovingBase(robot).model
    with pytest.raises(exo_pin.ExoPinError, match="is not a revolute joint"):
        model_to_osim(flyer)


# ---------------------------------------------------------------- e. the command line
def test_cli_writes_an_osim_file_opensim_loads(tmp_path, capsys):
    out = tmp_path / "deep" / "leg.osim"
    assert main(["urdf", "--format", "osim", "--height-in", "64", "--weight-lb", "140", "--output", str(out)]) == 0
    assert "wrote" in capsys.readouterr().err
    leg = OsimLeg(out)
    assert leg.order == list(exo_pin.JOINT_NAMES)
    free = tmp_path / "free.osim"
    assert main(["urdf", "--format", "osim", "--pelvis", "free", "--output", str(free)]) == 0
    assert OsimLeg(free).order == [*FREE_COORDINATES, *exo_pin.JOINT_NAMES]


@pytest.mark.parametrize("args, needle", [
    (["--format", "osim", "--output", "x.urdf"], "--output: x.urdf is a URDF file name, but --format is osim"),
    (["--format", "urdf", "--output", "x.osim"], "--output: x.osim is an OpenSim file name, but --format is urdf"),
    (["--format", "mjcf", "--pelvis", "free"], "--pelvis: only with --format osim"),
    (["--format", "osim", "--armature", "0.1"], "--armature: not with --format osim"),
    (["--format", "osim", "--actuators", "default"], "--actuators: not with --format osim"),
])
def test_cli_refuses_in_one_line(tmp_path, capsys, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    assert main(["urdf", *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert not list(tmp_path.iterdir())

"""The Lagrangian-structured model: physical structure by construction, checked against
independent computations (finite-difference Christoffel symbols, energy balance, a known arm),
and parity of its inference paths."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import torch

from exo_pin.networks.lagrangian import LagrangianNet

SUBJECT = torch.tensor([[1.78, 77.0]], dtype=torch.float64)


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(3)
    m = LagrangianNet(hidden=(24, 24), armature=0.01).double()
    with torch.no_grad():  # a non-trivial potential, coupling and friction
        m.head_v.weight.mul_(20.0)
        m.head_low.weight.mul_(10.0)
        for p in (m.fr_coulomb, m.fr_stribeck, m.fr_viscous):
            p.add_(torch.randn(7))
    return m.eval()


@torch.no_grad()
def _terms(net, q, qd, qdd):
    return net.terms(*(torch.as_tensor(np.atleast_2d(a)) for a in (q, qd, qdd)), SUBJECT.expand(np.atleast_2d(q).shape[0], 2))


def test_mass_matrix_is_symmetric_positive_definite(net, rng):
    q = torch.as_tensor(rng.uniform(-3, 3, (200, 7)))
    sub = torch.as_tensor(np.column_stack([rng.uniform(1.5, 2.0, 200), rng.uniform(50, 120, 200)]))
    with torch.no_grad():
        M = net.terms(q, torch.zeros_like(q), torch.zeros_like(q), sub)["M"]
    assert torch.allclose(M, M.transpose(1, 2), atol=1e-14)
    assert float(torch.linalg.eigvalsh(M).min()) >= 0.01 - 1e-12  # at least the armature


def test_torque_is_M_qdd_plus_christoffel_coriolis_plus_gravity(net, rng):
    """tau - friction = M qdd + C qd + g with C from the Christoffel symbols of the model's own M
    and g = dV/dq, both by central finite differences (independent of the closed-form Jacobian)."""
    q, qd, qdd = rng.uniform(-1.5, 1.5, (3, 7))
    t = _terms(net, q, qd, qdd)
    h = 1e-6

    def M_at(x):
        return _terms(net, x, np.zeros(7), np.zeros(7))["M"][0].numpy()

    def V_at(x):
        return float(_terms(net, x, np.zeros(7), np.zeros(7))["V"][0])

    dM = np.stack([(M_at(q + h * e) - M_at(q - h * e)) / (2 * h) for e in np.eye(7)], axis=-1)  # [i, j, k]
    c = 0.5 * (dM + dM.transpose(0, 2, 1) - dM.transpose(2, 1, 0))  # c_ijk = (M_ij,k + M_ik,j - M_jk,i) / 2
    C = np.einsum("ijk,k->ij", c, qd)
    g = np.array([(V_at(q + h * e) - V_at(q - h * e)) / (2 * h) for e in np.eye(7)])
    expect = M_at(q) @ qdd + C @ qd + g
    got = (t["tau"] - t["friction"])[0].numpy()
    np.testing.assert_allclose(got, expect, rtol=1e-6, atol=1e-6 * np.abs(expect).max())


def _terms_from_the_full_jacobian(net, q, qd, qdd, sub):
    """The terms as the model computed them before one derivative along qd and one reverse pass per
    gradient replaced the n-direction Jacobian: from :meth:`LagrangianNet.cholesky`'s dL/dq (B, n, n, n)."""
    L, dL, V, dV = net.cholesky(q, sub)
    M = L @ L.transpose(1, 2) + net.armature * net.eye
    Ld = torch.einsum("bijk,bk->bij", dL, qd)
    y = torch.einsum("bji,bj->bi", L, qd)
    Mdot_qd = torch.einsum("bij,bj->bi", Ld, y) + torch.einsum("bij,bj->bi", L, torch.einsum("bji,bj->bi", Ld, qd))
    dT = torch.einsum("bi,bijk,bj->bk", qd, dL, y)
    fr = net.friction(qd)
    tau = torch.einsum("bij,bj->bi", M, qdd) + Mdot_qd - dT + dV + fr
    return {"tau": tau, "M": M, "Mdot_qd": Mdot_qd, "dT_dq": dT, "dV_dq": dV, "friction": fr, "V": V}


@pytest.mark.parametrize("which", ["test", "shipped"])
def test_the_terms_and_their_parameter_gradients_match_the_full_jacobian(net, which, rng):
    """terms and forward (one derivative along qd, one reverse pass) against the full dL/dq, to 1e-9 in
    float64; and so do the gradients of a training loss w.r.t. every parameter."""
    if which == "shipped":
        from exo_pin.networks.checkpoint import resolve

        net = resolve("lagrangian", copy=True).double().requires_grad_(True)
    B = 256
    x = torch.as_tensor(np.column_stack([rng.uniform(-3, 3, (B, 7)), rng.normal(0, 3, (B, 7)), rng.normal(0, 30, (B, 7)),
                                         rng.uniform(1.5, 2.0, B), rng.uniform(45, 120, B)]))
    cols = net.layout.slices()
    args = [x[:, cols[k]] for k in ("q", "qd", "qdd", "subject")]
    got, want = net.terms(*args), _terms_from_the_full_jacobian(net, *args)
    assert set(got) == set(want)
    for k in want:
        np.testing.assert_allclose(got[k].detach().numpy(), want[k].detach().numpy(), rtol=0, atol=1e-9, err_msg=k)
    assert float(want["dT_dq"].abs().max()) > 0.1 and float(want["dV_dq"].abs().max()) > 0.1  # not vacuous
    y = want["tau"].detach() * (1.0 + 0.1 * torch.as_tensor(rng.normal(size=(B, 7))))
    params = [p for p in net.parameters()]
    grads = []
    for tau in (net(x), _terms_from_the_full_jacobian(net, *args)["tau"]):
        loss = ((tau - y) ** 2).mean()
        grads.append(torch.autograd.grad(loss, params, allow_unused=True))
        np.testing.assert_allclose(tau.detach().numpy(), want["tau"].detach().numpy(), rtol=0, atol=1e-9)
    for p, a, b in zip(params, *grads):
        a = torch.zeros_like(p) if a is None else a  # V's bias: no gradient (only dV/dq enters the torque)
        b = torch.zeros_like(p) if b is None else b
        np.testing.assert_allclose(a.numpy(), b.numpy(), rtol=0, atol=1e-9 * max(1.0, float(b.abs().max())))


def test_energy_balance_along_a_simulated_motion_of_the_learned_model(net):
    """Forward dynamics of the learned model under an applied torque (RK4, 0.2 ms): the energy
    E = qd^T M qd / 2 + V changes by the work of (tau - friction): dE/dt = qd^T (tau - friction)."""
    def accel(q, qd, tau):
        t = _terms(net, q, qd, np.zeros(7))  # tau(qdd = 0) = C qd + g + friction
        return np.linalg.solve(t["M"][0].numpy(), tau - t["tau"][0].numpy())

    def energy(q, qd):
        t = _terms(net, q, qd, np.zeros(7))
        return 0.5 * qd @ t["M"][0].numpy() @ qd + float(t["V"][0])

    def power(q, qd, tau):
        return qd @ (tau - _terms(net, q, qd, np.zeros(7))["friction"][0].numpy())

    dt, steps = 2e-4, 1500
    q, qd = np.full(7, 0.2), np.linspace(-1, 1, 7)
    e0, work = energy(q, qd), 0.0
    for k in range(steps):
        t = k * dt

        def tau_at(s):
            return 2.0 * np.sin(7.0 * s + np.arange(7))

        def f(x, s):
            return np.concatenate([x[7:], accel(x[:7], x[7:], tau_at(s))])

        x = np.concatenate([q, qd])
        k1 = f(x, t)
        k2 = f(x + dt / 2 * k1, t + dt / 2)
        k3 = f(x + dt / 2 * k2, t + dt / 2)
        k4 = f(x + dt * k3, t + dt)
        # the work over the step by Simpson's rule on the same stages
        w1 = power(x[:7], x[7:], tau_at(t))
        xm = x + dt / 2 * k2
        wm = power(xm[:7], xm[7:], tau_at(t + dt / 2))
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        w2 = power(x[:7], x[7:], tau_at(t + dt))
        work += dt / 6 * (w1 + 4 * wm + w2)
        q, qd = x[:7], x[7:]
    change = energy(q, qd) - e0
    assert abs(change) > 1e-2  # the test is not vacuous: energy moved
    assert change == pytest.approx(work, rel=2e-3, abs=1e-6)


def _two_link():
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j1, pin.Inertia(2.0, np.array([0.0, 0.0, -0.2]), np.diag([0.02, 0.018, 0.006])),
                            pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRX(), pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.4])), "j2")
    model.appendBodyToJoint(j2, pin.Inertia(1.0, np.array([0.0, 0.0, -0.2]), np.diag([0.01, 0.009, 0.003])),
                            pin.SE3.Identity())
    return model


def test_fitting_a_known_two_link_arm_recovers_its_mass_matrix():
    """Trained on the torques of a 2-link arm at random states (no mass-matrix labels), the
    model's M matches Pinocchio's to 10 % (relative Frobenius) at held-out postures."""
    model = _two_link()
    data = model.createData()
    rng = np.random.default_rng(0)
    N = 6000
    q, qd, qdd = rng.uniform(-np.pi, np.pi, (N, 2)), rng.normal(0, 2, (N, 2)), rng.normal(0, 10, (N, 2))
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    x = torch.as_tensor(np.column_stack([q, qd, qdd, np.full((N, 1), 1.78), np.full((N, 1), 77.0)]))
    torch.manual_seed(0)
    net = LagrangianNet(n=2, hidden=(32, 32), m_scale=0.1, v_scale=5.0, subject_sd=(1.0, 1.0)).double()
    with torch.no_grad():  # the arm has no friction: start the learned curve near zero
        for p in (net.fr_coulomb, net.fr_stribeck, net.fr_viscous):
            p.fill_(-8.0)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    y = torch.as_tensor(tau)
    sd = y.std(0)
    for _ in range(1500):
        idx = torch.randint(0, N, (256,))
        opt.zero_grad()
        loss = (((net(x[idx]) - y[idx]) / sd) ** 2).mean()
        loss.backward()
        opt.step()
    errs = []
    for qq in rng.uniform(-np.pi, np.pi, (20, 2)):
        M_true = pin.crba(model, data, qq)
        M_true = np.triu(M_true) + np.triu(M_true, 1).T
        M_hat = net.terms(torch.as_tensor(qq[None]), torch.zeros(1, 2, dtype=torch.float64),
                          torch.zeros(1, 2, dtype=torch.float64), x[:1, 6:8])["M"][0].detach().numpy()
        errs.append(np.linalg.norm(M_hat - M_true) / np.linalg.norm(M_true))
    assert max(errs) < 0.10, max(errs)


def test_exports_and_the_hybrid_match_the_module(net, robot, tmp_path, rng):
    import onnxruntime

    from exo_pin.controllers import Hybrid, Reference
    from exo_pin.networks.checkpoint import export_onnx, export_torchscript

    x = np.concatenate([rng.uniform(-1, 1, (4, 21)), np.tile([1.78, 77.0], (4, 1))], axis=1)
    ref = net.predict(x)
    ts = torch.jit.load(str(export_torchscript(net, tmp_path / "m.pt")))
    np.testing.assert_allclose(ts(torch.as_tensor(x)).detach().numpy(), ref, atol=1e-9)
    sess = onnxruntime.InferenceSession(str(export_onnx(net, tmp_path / "m.onnx")))
    np.testing.assert_allclose(sess.run(None, {"inputs": x})[0], ref, atol=1e-6)
    h = Hybrid(robot, net=net)
    r = Reference(x[0, :7], x[0, 7:14], x[0, 14:21])
    q, v = r.q + 0.01, r.qd - 0.02
    tau = h.compute(0.0, q, v, r)
    xs = np.concatenate([r.q, r.qd, r.qdd, [robot.subject.height_m, robot.subject.mass_kg]])
    np.testing.assert_allclose(h.last_split[0], net.predict(xs), atol=1e-9)
    np.testing.assert_allclose(tau, h.last_split[0] + 3000.0 * (r.q - q) + 250.0 * (r.qd - v), rtol=1e-12)


def test_train_the_lagrangian_model_from_the_command_line(tmp_path):
    import json
    import subprocess
    import sys

    def run(*args):
        return subprocess.run([sys.executable, "-m", "exo_pin.cli", *args], capture_output=True, text=True, timeout=600)

    data = tmp_path / "d.zarr"
    assert run("generate", "--speeds-deg-s", "100", "--heights-in", "60,70", "--weights-lb", "150",
               "--modes", "simultaneous", "--output", str(data), "--no-progress").returncode == 0
    res = run("train", "--data", str(data), "--model", "lagrangian", "--hidden", "16,16", "--epochs", "2",
              "--batch-size", "512", "--output", str(tmp_path / "lag"), "--no-progress")
    assert res.returncode == 0, res.stderr
    from exo_pin.networks.checkpoint import resolve
    from exo_pin.networks.lagrangian import LagrangianNet

    m = resolve(tmp_path / "lag")
    meta = m.metadata
    assert isinstance(m, LagrangianNet) and meta["options"]["optimizer"] == "adam"
    assert meta["history"]["train"][-1] < meta["history"]["train"][0]
    assert set(json.loads((tmp_path / "lag" / "metrics.json").read_text())["test"]["nmse"]) == {f"tau{j}" for j in
                                                                                               range(1, 8)}
    timed = run("train", "--data", str(data), "--model", "lagrangian", "--hidden", "8", "--epochs", "100000",
                "--time-limit", "2", "--output", str(tmp_path / "lag_t"), "--no-progress")
    assert timed.returncode == 0, timed.stderr
    assert resolve(tmp_path / "lag_t").metadata["history"]["stop_reason"] == "time limit 2 s"
    bad = run("train", "--data", str(data), "--model", "lagrangian", "--optimizer", "lm", "--output", str(tmp_path / "x"))
    assert bad.returncode == 2 and "LM fits the MLPs" in bad.stderr
    res = run("inspect", "--network", str(tmp_path / "lag"), "--trajectory", "walking:slow:1", "--output",
              str(tmp_path / "insp"))
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "insp" / "inspect.json").read_text())
    assert len(summary["gravity_rms_error_nm"]) == 7 and summary["mass_matrix_relative_error"]["max"] >= 0
    assert {"mass_matrix_eigenvalues.png", "gravity_torques.png", "friction_curves.png"} <= set(summary["figures"])
    refused = run("inspect", "--network", "paper", "--output", str(tmp_path / "i2"))
    assert refused.returncode == 2 and "not a Lagrangian model" in refused.stderr


# The shipped model as made (docs/results.md): M within 2.4 % (median) of Pinocchio's along walking:slow,
# gravity within 9 % and 19 % RMS on hip and knee flexion; the bounds leave room for a retrained model.
MASS_TOL, GRAVITY_TOL = 0.06, 0.35


def test_the_shipped_lagrangian_model_is_physical_and_close_to_the_leg(robot):
    """The shipped model: M symmetric positive definite over the envelope, and its M, gravity and friction
    near the subject's Pinocchio model along walking (what `exo-pin inspect` prints)."""
    from exo_pin.motion.spec import reference_from_spec
    from exo_pin.networks.checkpoint import resolve
    from exo_pin.networks.inspection import compare_with_model

    net = resolve("lagrangian", copy=True)  # converted to float64 below: our own copy
    meta = net.metadata
    assert isinstance(net, LagrangianNet) and meta["architecture"]["kind"] == "lagrangian"
    rng = np.random.default_rng(5)
    q = torch.as_tensor(rng.uniform(-2, 2, (500, 7)))
    sub = torch.as_tensor(np.column_stack([rng.uniform(1.5, 1.95, 500), rng.uniform(50, 115, 500)]))
    with torch.no_grad():
        M = net.double().terms(q, torch.zeros_like(q), torch.zeros_like(q), sub)["M"]
    assert torch.linalg.eigvalsh(M).min() > 0
    s = compare_with_model(net, robot, reference_from_spec("walking:slow", 1000.0, subject=robot.subject))["summary"]
    assert s["mass_matrix_relative_error"]["median"] < MASS_TOL
    g_err, g_rms = np.array(s["gravity_rms_error_nm"]), np.array(s["gravity_rms_nm"])
    assert np.all(g_err[[1, 3]] < GRAVITY_TOL * g_rms[[1, 3]])  # hip and knee flexion carry the weight

"""A structured model's terms beside Pinocchio's (exo_pin.networks.inspection, `exo-pin inspect`): the
comparison's arrays and summary, the figures (plot_comparison) and inspect.json, and what it refuses."""

from __future__ import annotations

import copy
import dataclasses
import json

import numpy as np
import pytest
import torch

from exo_pin.errors import ExoPinError
from exo_pin.features import subject_row
from exo_pin.leg.dynamics import gravity, mass_matrix
from exo_pin.motion.trajectory import Trajectory
from exo_pin.networks.inspection import compare_with_model, inspect_network
from exo_pin.networks.lagrangian import LagrangianNet
from exo_pin.networks.mlp import InverseDynamicsNet


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(4)
    return LagrangianNet(hidden=(8,), armature=0.01).eval()  # float32, as trained


@pytest.fixture(scope="module")
def motion():
    t = np.arange(31) / 100.0
    q = 0.3 * np.sin(np.outer(t, np.arange(1, 8)))
    return Trajectory(t, q, np.zeros_like(q), np.zeros_like(q), name="wiggle")


def test_the_comparison_is_the_model_and_pinocchio_at_the_same_postures(net, robot, motion):
    res = compare_with_model(net, robot, motion, stride=10)
    assert net.weights_dtype == torch.float32  # the caller's network is not converted
    q = motion.q[::10]
    np.testing.assert_array_equal(res["t"], motion.t[::10])
    data = robot.create_data()
    M = np.array([mass_matrix(robot.model, data, x) for x in q])
    np.testing.assert_allclose(res["eig_model"], np.linalg.eigvalsh(M), rtol=1e-12)
    np.testing.assert_allclose(res["gravity_model"], [gravity(robot.model, data, x) for x in q], rtol=1e-12, atol=1e-12)
    sub = torch.as_tensor(np.tile(subject_row(robot.subject), (q.shape[0], 1)))
    z = torch.zeros(q.shape[0], 7, dtype=torch.float64)
    with torch.no_grad():
        terms = copy.deepcopy(net).double().terms(torch.as_tensor(q), z, z, sub)
    np.testing.assert_allclose(res["eig_learned"], np.linalg.eigvalsh(terms["M"].numpy()), rtol=1e-5)
    np.testing.assert_allclose(res["gravity_learned"], terms["dV_dq"].numpy(), rtol=1e-5, atol=1e-6)
    assert res["v"][0] == -2.0 and res["v"][-1] == 2.0 and res["friction_model"].shape == (801, 7)
    np.testing.assert_allclose(res["friction_model"], robot.friction.torque(np.repeat(res["v"][:, None], 7, axis=1)))
    rel = np.linalg.norm(terms["M"].numpy() - M, axis=(1, 2)) / np.linalg.norm(M, axis=(1, 2))
    s = res["summary"]
    assert s["mass_matrix_relative_error"]["max"] == pytest.approx(rel.max(), rel=1e-5)
    assert s["mass_matrix_relative_error"]["median"] == pytest.approx(np.median(rel), rel=1e-5)
    g = res["gravity_model"]
    np.testing.assert_allclose(s["gravity_rms_nm"], np.sqrt((g ** 2).mean(axis=0)))
    assert s["friction_model"]["coulomb_torque"] == robot.friction.coulomb_torque.tolist()
    assert set(s["friction_learned"]) == {"breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity"}
    frictionless = compare_with_model(net, dataclasses.replace(robot, friction=None), motion, stride=10)
    assert not frictionless["friction_model"].any() and frictionless["summary"]["friction_model"] is None


def test_inspect_writes_the_figures_and_its_summary(net, robot, motion, tmp_path):
    summary = inspect_network(net, robot, motion, tmp_path / "out", labels={"network": "test"})
    assert list(summary)[0] == "network"
    assert summary["figures"] == ["mass_matrix_eigenvalues.png", "gravity_torques.png", "friction_curves.png"]
    for name in summary["figures"]:
        assert (tmp_path / "out" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "out" / "inspect.json").read_text()) == json.loads(json.dumps(summary))


def test_models_without_terms_and_robots_without_subjects_are_refused(net, robot, motion):
    with pytest.raises(ExoPinError, match="this mlp network is not a Lagrangian model"):
        compare_with_model(InverseDynamicsNet(), robot, motion)
    with pytest.raises(ExoPinError, match="inspect: the robot has no subject"):
        compare_with_model(net, dataclasses.replace(robot, subject=None), motion)

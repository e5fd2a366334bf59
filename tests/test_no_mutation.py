"""No function changes the caller's network or robot: dtype, device, mode and values stay as given.

Each case is a path that used to: ``predict`` moved the network to the device, the exports
called ``net.cpu().eval()``, ``train_lm`` ``net.double()``, ``train_adam`` ``net.float()``,
and ``bench`` deep-copied to work around them.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from exo_pin.features import LEG
from exo_pin.networks.checkpoint import export_onnx, export_torchscript
from exo_pin.networks.mlp import InverseDynamicsNet


def _net(dtype=torch.float32, training=True) -> InverseDynamicsNet:
    torch.manual_seed(3)
    net = InverseDynamicsNet()
    net.set_scalers(np.full(LEG.n_inputs, -2.0), np.full(LEG.n_inputs, 2.0),
                    np.full(LEG.n_outputs, -10.0), np.full(LEG.n_outputs, 10.0))
    return net.to(dtype).train(training)


def _snapshot(net):
    return ({k: v.detach().clone() for k, v in net.state_dict().items()}, net.training,
            {p.dtype for p in net.parameters()}, {p.device for p in net.parameters()})


def _assert_same(net, snap, values=True):
    state, training, dtypes, devices = snap
    assert net.training == training
    assert {p.dtype for p in net.parameters()} == dtypes
    assert {p.device for p in net.parameters()} == devices
    if values:
        for k, v in net.state_dict().items():
            assert torch.equal(v, state[k]), k


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_predict_leaves_the_network_alone(dtype):
    net = _net(dtype)
    snap = _snapshot(net)
    net.predict(np.zeros((4, LEG.n_inputs)), device="cpu")
    _assert_same(net, snap)


def test_predict_refuses_the_wrong_width():
    with pytest.raises(ValueError, match=r"x: expected shape \(n, 23\)"):
        _net().predict(np.zeros((4, 22)))


@pytest.mark.parametrize("export", [export_onnx, export_torchscript])
def test_exports_leave_the_network_alone(export, tmp_path):
    net = _net(torch.float64, training=True)
    snap = _snapshot(net)
    export(net, tmp_path / "net.out")
    _assert_same(net, snap)


def _data(n=400, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=(n, LEG.n_inputs))
    return x, np.tanh(x[:, :LEG.n_outputs]) * 5


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_train_lm_keeps_the_networks_dtype(dtype):
    from exo_pin.training.optimizers import train_lm

    net = _net(dtype)
    snap = _snapshot(net)
    hist = train_lm(net, _data(), _data(100, 1), epochs=2, progress=False)
    _assert_same(net, snap, values=False)
    assert hist.val[-1] <= hist.val[0]


def test_train_adam_keeps_the_networks_dtype(tmp_path):
    from exo_pin.dataset import GenerationConfig, generate, open_dataset
    from exo_pin.training.optimizers import train_adam

    store = tmp_path / "s.zarr"
    cfg = GenerationConfig(modes=(), gait_motions=1, gait_duration_s=0.5, heights_in=(70.0,), weights_lb=(170.0,),
                           labels="ideal")
    generate(cfg, store, workers=1, progress=False)
    net = _net(torch.float64)
    snap = _snapshot(net)
    train_adam(net, open_dataset(store), epochs=1, batch_size=64, progress=False)
    _assert_same(net, snap, values=False)


def test_the_hybrid_and_bench_leave_the_network_alone(robot):
    from exo_pin.controllers import Hybrid
    from exo_pin.studies.bench import tick_cases

    net = _net(torch.float64, training=True)
    snap = _snapshot(net)
    Hybrid(robot, net=net)
    _assert_same(net, snap)
    cases = tick_cases(robot, net)
    for name in ("hybrid_tick", "torch_eager", "fast_numba"):
        cases[name]()
    _assert_same(net, snap)


def test_simulate_and_stability_leave_the_robot_alone(robot):
    from exo_pin.controllers import make_controller
    from exo_pin.motion.movements import paper_motion
    from exo_pin.sim.simulator import Plant, simulate
    from exo_pin.stability.continuous import stability_report

    masses = [robot.model.inertias[i].mass for i in range(robot.model.njoints)]
    armature = robot.model.armature.copy()
    motion = paper_motion("simultaneous", 100.0)
    short = type(motion)(motion.t[:50], motion.q[:50], motion.qd[:50], motion.qdd[:50])
    simulate(make_controller("pd_gravity", robot), Plant(robot, mass_scale=1.2, noise_v=1e-3), short)
    stability_report(robot, samples=8)
    assert [robot.model.inertias[i].mass for i in range(robot.model.njoints)] == masses
    np.testing.assert_array_equal(robot.model.armature, armature)

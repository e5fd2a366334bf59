"""The optimisers and metrics (exo_pin.training.optimizers): Levenberg-Marquardt on a realizable target,
plain MSEs on large sets, the cosine schedule under a time limit, per-joint loss weights, evaluate and
the Fig 11 curves."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from exo_pin.dataset import split_of
from exo_pin.errors import ExoPinError
from exo_pin.networks.lagrangian import LagrangianNet
from exo_pin.networks.mlp import InverseDynamicsNet
from exo_pin.training.optimizers import joint_loss_weights, train_lm


def test_levenberg_marquardt_fits_a_realizable_target():
    """A small network learns a teacher of its own architecture: MSE (scaled) below 1e-5."""
    torch.manual_seed(3)
    teacher, student = InverseDynamicsNet((5, 4)), InverseDynamicsNet((5, 4))
    rng = np.random.default_rng(4)
    x = rng.uniform(-1, 1, size=(1500, 23))
    with torch.no_grad():
        y = teacher(torch.as_tensor(x)).numpy()
    student.set_scalers(x.min(0), x.max(0), y.min(0), y.max(0))
    s = split_of(np.arange(1500), seed=0)
    tr, va, te = ((x[s == k], y[s == k]) for k in (0, 1, 2))
    hist = train_lm(student, tr, va, te, epochs=200, progress=False)
    assert hist.train[0] > 1e-2
    assert min(hist.val) < 1e-5, (hist.stop_reason, hist.val[-3:])
    assert all(b <= a * (1 + 1e-12) for a, b in zip(hist.train, hist.train[1:]))  # LM never accepts a worse step




def test_lm_scores_every_row_once_on_large_sets():
    """The recorded losses are plain MSEs even past two 65,536-row evaluation chunks."""
    torch.manual_seed(5)
    net = InverseDynamicsNet((5, 4))
    rng = np.random.default_rng(6)
    x_big, y_big = rng.uniform(-1, 1, size=(140_000, 23)), rng.uniform(-1, 1, size=(140_000, 7))
    net.set_scalers(x_big.min(0), x_big.max(0), y_big.min(0), y_big.max(0))
    with torch.no_grad():
        pred = net.forward_normalized(net.normalize_inputs(torch.as_tensor(x_big)).double().float()).double()
        expected = float(((pred - net.normalize_outputs(torch.as_tensor(y_big)).double()) ** 2).mean())
    hist = train_lm(net, (x_big[:200], y_big[:200]), (x_big, y_big), epochs=1, progress=False)
    assert hist.val[0] == pytest.approx(expected, rel=1e-5)


def test_a_time_limit_anneals_the_schedule_within_it():
    """With a time budget the cosine reaches its floor when the budget is spent, whatever the epochs say."""
    from exo_pin.training.optimizers import _cosine_lr

    total, lr = 10_000, 1e-2
    assert _cosine_lr(10, total, lr) == _cosine_lr(10, total, lr, elapsed=0.0)  # no budget: by steps, unchanged
    assert _cosine_lr(10, total, lr, elapsed=1.0) == pytest.approx(lr * 1e-4)
    assert _cosine_lr(10, total, lr, elapsed=0.5) == pytest.approx(_cosine_lr(total // 2, total, lr))
    assert _cosine_lr(total // 2, total, lr, elapsed=0.1) == _cosine_lr(total // 2, total, lr)  # steps ahead: steps
    seq = [_cosine_lr(0, total, lr, elapsed=e) for e in np.linspace(0.06, 1, 50)]
    assert all(a >= b for a, b in zip(seq, seq[1:]))


def test_joint_loss_weights_divide_by_the_scaled_variance(net):
    """The fixture's min-max scaling maps joint j's range [-j, 2j] to [-1, 1]: y_scale = 2 / (3 j)."""
    np.testing.assert_array_equal(joint_loss_weights(net, np.ones(7), "mse"), np.ones(7))
    j = np.arange(1, 8)
    np.testing.assert_allclose(joint_loss_weights(net, j.astype(float)), np.ones(7), rtol=1e-12)  # SD j: all equal
    np.testing.assert_allclose(joint_loss_weights(net, np.ones(7)), j ** 2 / 20.0, rtol=1e-12)  # mean of j^2 is 20
    w = joint_loss_weights(net, np.r_[0.0, np.ones(6)])  # a joint that does not vary: no weight
    assert w[0] == 0.0
    np.testing.assert_allclose(w[1:], j[1:] ** 2 / np.mean(j[1:] ** 2), rtol=1e-12)
    lag = LagrangianNet(hidden=(4,))  # standardised outputs (y_scale 1 until fitted)
    np.testing.assert_allclose(joint_loss_weights(lag, np.arange(1.0, 8.0)), 1.0 / j ** 2 / np.mean(1.0 / j ** 2), rtol=1e-12)
    with pytest.raises(ExoPinError, match="^loss: expected mse or nmse, got 'mae'$"):
        joint_loss_weights(net, np.ones(7), "mae")



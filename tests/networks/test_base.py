"""The one interface of the learned models (exo_pin.networks.base): abstract, implemented by both kinds,
its shared properties, and the tick kernel every kind hands the hybrid."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from exo_pin.features import Layout
from exo_pin.networks.base import InverseDynamicsModel, TickKernel
from exo_pin.networks.lagrangian import LagrangianNet
from exo_pin.networks.mlp import InverseDynamicsNet


def test_the_interface_is_abstract():
    with pytest.raises(TypeError, match="abstract"):
        InverseDynamicsModel()

    class Partial(InverseDynamicsModel):  # a kind that forgot most of the interface
        kind = "partial"

        def fused(self):
            return None

    with pytest.raises(TypeError, match="abstract"):
        Partial()
    assert {"create", "from_architecture", "architecture", "fit_scalers", "fused", "forward_normalized"} <= \
        InverseDynamicsModel.__abstractmethods__
    assert "predict" not in InverseDynamicsModel.__abstractmethods__  # one predict, the base's, for every kind


@pytest.mark.parametrize(("cls", "kind", "lm", "terms"), [(InverseDynamicsNet, "mlp", True, False),
                                                          (LagrangianNet, "lagrangian", False, True)])
def test_each_kind_declares_what_it_is(cls, kind, lm, terms):
    assert issubclass(cls, InverseDynamicsModel) and issubclass(cls, torch.nn.Module)
    assert (cls.kind, cls.lm_applies, cls.separates_terms) == (kind, lm, terms)


@pytest.mark.parametrize("cls", [InverseDynamicsNet, LagrangianNet])
def test_sizes_and_parameters_come_from_the_layout_and_the_weights(cls):
    torch.manual_seed(0)
    net = cls.create(3, (5, 4))
    assert net.layout == Layout(3) and (net.n_inputs, net.n_outputs) == (11, 3) and net.hidden == (5, 4)
    assert net.n_parameters() == sum(p.numel() for p in net.parameters()) > 0
    assert net.weights_dtype == next(net.parameters()).dtype
    assert net.double().weights_dtype == torch.float64
    x = np.random.default_rng(0).normal(size=(4, 11))
    y = net.predict(x)
    assert y.shape == (4, 3) and y.dtype == np.float64
    assert net.predict(x[0]).shape == (3,)


def test_the_mlp_parameter_count_is_its_layers():
    net = InverseDynamicsNet.create(3, (5, 4))
    assert net.n_parameters() == (11 * 5 + 5) + (5 * 4 + 4) + (4 * 3 + 3)


@pytest.mark.parametrize("cls", [InverseDynamicsNet, LagrangianNet])
def test_fused_is_a_tick_kernel_with_the_models_numbers(cls):
    torch.manual_seed(1)
    net = cls.create(7, (6,)).double()
    kernel: TickKernel = net.fused()
    assert callable(kernel) and callable(kernel.bind)
    x = np.random.default_rng(2).normal(size=23) * 0.5
    out = np.empty(7)
    assert kernel(x, out) is out
    np.testing.assert_allclose(out, net.predict(x), rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(("cls", "batch"), [(InverseDynamicsNet, 1 << 16), (LagrangianNet, 1 << 14)])
def test_predict_is_the_base_s_one_method_and_the_forward_pass_in_batches(cls, batch):
    from exo_pin.errors import ExoPinError

    assert cls.predict is InverseDynamicsModel.predict and cls.predict_batch == batch
    torch.manual_seed(0)
    net = cls.create(3, (5,)).eval()  # float32 weights: predict hands forward float64 rows, as forward takes them
    x = np.random.default_rng(1).normal(size=(10, 11))
    with torch.no_grad():
        whole = net(torch.as_tensor(x)).double().numpy()
    np.testing.assert_array_equal(net.predict(x), whole)
    assert np.array_equal(net.predict(x, batch_size=10), whole) and net.predict(x, batch_size=3).shape == (10, 3)
    assert (net.network_name, net.metadata) == (None, None)  # built in code
    with pytest.raises(ExoPinError, match=r"x: expected shape \(n, 11\) or \(11,\), got \(10, 4\)"):
        net.predict(x[:, :4])

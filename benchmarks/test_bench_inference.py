"""Per-tick costs of the control loop and batched inference, with pytest-benchmark.

    python -m pytest benchmarks/test_bench_inference.py --benchmark-only

The cases are exo_pin.studies.bench's (the same callables `exo-pin bench` times); compare ratios within one
run. Batched cases time rneaInParallel and torch at one batch size per parameter.
"""

import os

import numpy as np
import pinocchio as pin
import pytest
import torch

import exo_pin
from exo_pin.features import LEG
from exo_pin.studies.bench import tick_cases

ROBOTS = {"leg": lambda: exo_pin.load_subject(geometry=False),
          "panda": lambda: exo_pin.load_example_robot("panda", geometry=False)}
CASES = ("rnea", "crba_nle", "ctc_tick", "mrctc_tick", "smc_tick", "adaptive_tick", "lqr_tick", "pd_tick",
         "pd_gravity_tick", "hybrid_tick", "hybrid_wide_tick", "hybrid_lagrangian_tick", "torch_eager", "torchscript",
         "onnxruntime", "fast_numpy", "fast_numba", "ctc_stance_tick", "hybrid_stance_tick")


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def cases(request, tmp_path_factory):
    return tick_cases(ROBOTS[request.param](), tmpdir=tmp_path_factory.mktemp("nets"))


@pytest.mark.parametrize("case", CASES)
def test_tick(benchmark, cases, case):
    if case not in cases:
        pytest.skip("no subject: the hybrid needs one (Panda)")
    benchmark(cases[case])


@pytest.mark.parametrize("batch", [1, 256, 4096, 65536])
def test_batched_rnea_in_parallel(benchmark, batch):
    robot = exo_pin.load_subject(geometry=False)
    threads = os.cpu_count() or 1
    pool = pin.ModelPool(robot.model, threads)
    rng = np.random.default_rng(0)
    Q, V, A = (np.asfortranarray(rng.normal(size=(7, batch)) * 0.3) for _ in range(3))
    tau = np.asfortranarray(np.empty((7, batch)))
    benchmark(pin.rneaInParallel, threads, pool, Q, V, A, tau)


@pytest.mark.parametrize("batch", [1, 256, 4096, 65536])
def test_batched_network_cpu(benchmark, batch):
    from exo_pin.networks.checkpoint import resolve

    net = resolve(copy=True).float().eval()
    x = torch.randn(batch, LEG.n_inputs)

    def run():
        with torch.inference_mode():
            return net(x)

    benchmark(run)

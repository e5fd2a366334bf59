"""``exo-pin bench``: per-tick and batched costs of the dynamics and of the network, side by side.

Everything is timed in one process, one case after another, as the best of several repeats of
an auto-ranged loop (``timeit``'s method); compare the ratios, not the absolute times, across
machines. The same callables back the pytest-benchmark suite in ``benchmarks/``.

Per control tick (one sample): ``pin.rnea``, ``crba + nonLinearEffects``, a full CTC tick
(eq 44 with friction), a full hybrid tick (network + PD, the fused compiled path) and the
network alone through each inference path (torch eager, TorchScript, ONNX Runtime, the numpy
and the fused numba single-sample paths). Batched, per sample: ``pin.rneaInParallel`` on all
cores against the network (torch on CPU, on CUDA when present, ONNX Runtime) at batch sizes
1 to 65,536. Also data-generation and training throughput, and the same tables for the Panda
of example-robot-data (a network of the same hidden sizes, untrained: only its cost matters).
"""

from __future__ import annotations

import os
import time
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..util.provenance import machine_info

__all__ = ["time_us", "tick_cases", "per_tick", "batched", "throughput", "run_bench", "format_bench"]

BATCH_SIZES = (1, 16, 256, 1024, 4096, 16384, 65536)


def time_us(fn: Callable[[], object], repeat: int = 5, min_s: float = 0.05) -> float:
    """Best-of-``repeat`` microseconds per call of ``fn`` (loop length auto-ranged to ``min_s``).

    Parameters
    ----------
    fn : callable
        Called with no arguments (once untimed first, to warm up).
    repeat : int, optional
        Timed loops; the best counts.
    min_s : float, optional
        The shortest loop, s: the number of calls doubles until one loop takes this long.

    Returns
    -------
    float
        us per call.
    """
    fn()
    timer = timeit.Timer(fn)
    number = 1
    while True:
        if timer.timeit(number) >= min_s:
            break
        number *= 2
    return min(timer.repeat(repeat=repeat, number=number)) / number * 1e6


def _state(robot, seed: int = 0):
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng) if hasattr(robot, "random_configuration") else rng.uniform(-1, 1, robot.nv)
    return q, rng.normal(size=robot.nv), rng.normal(size=robot.nv)


def _network_for(robot, net=None, name: str = "paper"):
    """A float32 evaluation copy of ``net`` (the caller's network is never converted or moved).

    Default: the shipped network ``name`` for the leg; a same-sized untrained one (scalers set)
    for another robot, or where this installation does not ship it (the cost of a tick depends
    on the architecture only).
    """
    import copy

    import torch

    from ..errors import CheckpointError
    from ..networks.checkpoint import resolve
    from ..networks.registry import build

    if net is None and robot.is_exo_leg:
        try:
            net = resolve(name)  # shared: the copy below is what is converted
        except CheckpointError:
            net = None
    if net is None:
        torch.manual_seed(0)
        net = build(name, robot.nv, scaler="minmax", armature=robot.armature)
        ni, no = net.n_inputs, net.n_outputs
        net.fit_scalers({"x_min": np.full(ni, -5.0), "x_max": np.full(ni, 5.0), "y_min": np.full(no, -50.0),
                         "y_max": np.full(no, 50.0), "x_mean": np.zeros(ni), "x_sd": np.full(ni, 5.0),
                         "y_mean": np.zeros(no), "y_sd": np.full(no, 50.0)})
    return copy.deepcopy(net).float().eval()


def tick_cases(robot, net=None, tmpdir: str | Path | None = None) -> dict[str, Callable[[], object]]:
    """Zero-argument callables, one per per-tick case, on a fixed random state of ``robot``.

    Parameters
    ----------
    robot : Robot
        The leg or another robot (the hybrid cases need a subject).
    net : InverseDynamicsModel, optional
        The network timed (a float32 copy); default the shipped ``paper`` network for the leg,
        an untrained one of its size for another robot.
    tmpdir : str or Path, optional
        Where the exports are written (and removed) on the way.

    Returns
    -------
    dict of str to callable
        By case name: ``rnea``, ``crba_nle``, every controller's tick (``ctc_tick``, ``mrctc_tick``,
        ``smc_tick``, ``adaptive_tick``, ``lqr_tick``, ``pd_tick``, ``pd_gravity_tick``), the three
        hybrids' (``hybrid_tick`` with the paper network, ``hybrid_wide_tick``,
        ``hybrid_lagrangian_tick``), the leg on the ground's (``ctc_stance_tick``, ``hybrid_stance_tick``:
        :mod:`exo_pin.studies.stance_bench`), ``torch_eager``,
        ``torchscript``, ``onnxruntime``, ``fast_numpy``, ``fast_numba``.
    """
    import tempfile

    import onnxruntime
    import torch

    from ..controllers import Reference
    from ..controllers.pd import Hybrid
    from ..features import Layout
    from ..networks.checkpoint import export_onnx, export_torchscript
    from ..networks.mlp import FastMLP

    model, data = robot.model, robot.model.createData()
    q, v, a = _state(robot)
    net = _network_for(robot, net)
    x = Layout(robot.nv).pack(q, v, a, 1.75, 77.0)
    ref = Reference(q + 0.01, v + 0.01, a)
    cases: dict[str, Callable[[], object]] = {
        "rnea": lambda: pin.rnea(model, data, q, v, a),
        "crba_nle": lambda: (pin.crba(model, data, q), pin.nonLinearEffects(model, data, q, v)),
    }
    for name, ctl in _tick_controllers(robot).items():
        cases[f"{name}_tick"] = (lambda c: lambda: c.compute(0.0, q, v, ref))(ctl)
    if robot.subject is not None:
        hybrid = Hybrid(robot, net=net)
        cases["hybrid_tick"] = lambda: hybrid.compute(0.0, q, v, ref)
        hybrid_wide = Hybrid(robot, net=_network_for(robot, None, "wide"))
        cases["hybrid_wide_tick"] = lambda: hybrid_wide.compute(0.0, q, v, ref)
        hybrid_lagrangian = Hybrid(robot, net=_network_for(robot, None, "lagrangian"))
        cases["hybrid_lagrangian_tick"] = lambda: hybrid_lagrangian.compute(0.0, q, v, ref)
        from .stance_bench import stance_tick_cases  # the leg on the ground: the insole's terms and the observer

        cases.update(stance_tick_cases(robot, {"ctc": _tick_controllers(robot)["ctc"], "hybrid": Hybrid(robot, net=net)}))
    xt = torch.from_numpy(x.astype(np.float32))[None]

    def eager():
        with torch.inference_mode():
            return net(xt)

    with tempfile.TemporaryDirectory(prefix="exo_pin_bench_", dir=tmpdir) as tmp:  # loaded into memory, then removed
        ts = torch.jit.load(str(export_torchscript(net, Path(tmp) / "net.pt")))
        # The ONNX graph is exported in float64 (exo_pin.networks.checkpoint.export_onnx): fed float64.
        sess = onnxruntime.InferenceSession(str(export_onnx(net.double(), Path(tmp) / "net.onnx")),
                                            providers=["CPUExecutionProvider"])
    net.float()  # our own copy: the float64 graph is exported, torch times float32
    x64 = x[None].copy()
    fast_np, fast_nb = FastMLP(net, backend="numpy"), FastMLP(net, backend="numba")
    out = np.empty(net.n_outputs)

    def script():
        with torch.inference_mode():
            return ts(xt)

    cases.update({
        "torch_eager": eager,
        "torchscript": script,
        "onnxruntime": lambda: sess.run(None, {"inputs": x64}),
        "fast_numpy": lambda: fast_np(x, out),
        "fast_numba": lambda: fast_nb(x, out),
    })
    return cases


def _tick_controllers(robot) -> dict:
    """Every model-based controller of the comparison on ``robot``, as the comparison builds them
    (:func:`exo_pin.controllers.make_controller`; the leg's tuned gains, another robot's class
    defaults), each ticked once so that a controller with state has some. The hybrids are timed
    separately, one per network."""
    from ..controllers import CONTROLLERS, Reference, make_controller, takes_network

    out = {}
    z = np.zeros(robot.nv)
    for name in CONTROLLERS:
        if takes_network(name):
            continue
        ctl = make_controller(name, robot, tuned=robot.subject is not None)
        ctl.advance(1e-3, 0.0, z, z, Reference(z, z, z))
        out[name] = ctl
    return out


def per_tick(robot, net=None) -> dict[str, float]:
    """Microseconds per call of every :func:`tick_cases` case.

    Parameters
    ----------
    robot : Robot
        The robot.
    net : InverseDynamicsModel, optional
        As for :func:`tick_cases`.

    Returns
    -------
    dict of str to float
        us per call, by case.
    """
    return {name: time_us(fn) for name, fn in tick_cases(robot, net).items()}


def batched(robot, net=None, sizes=BATCH_SIZES, threads: int | None = None) -> dict[str, dict[int, float]]:
    """Microseconds per sample: rneaInParallel on ``threads`` cores against batched network inference.

    Parameters
    ----------
    robot : Robot
        The robot.
    net : InverseDynamicsModel, optional
        As for :func:`tick_cases`.
    sizes : sequence of int, optional
        Batch sizes.
    threads : int, optional
        Threads of every method (default: all cores).

    Returns
    -------
    dict of str to dict of int to float
        us per sample, by method (``rnea_in_parallel``, ``torch_cpu``, ``onnxruntime`` and, with
        CUDA, ``torch_cuda``) and batch size.
    """
    import copy
    import tempfile

    import onnxruntime
    import torch

    from ..networks.checkpoint import export_onnx

    threads = threads or os.cpu_count() or 1
    net = _network_for(robot, net)
    pool = pin.ModelPool(robot.model, threads)
    rng = np.random.default_rng(1)
    out: dict[str, dict[int, float]] = {"rnea_in_parallel": {}, "torch_cpu": {}, "onnxruntime": {}}
    cuda = torch.cuda.is_available()
    if cuda:
        out["torch_cuda"] = {}
        net_cuda = copy.deepcopy(net).to("cuda")  # a copy: the CPU cases keep using `net`
    opts = onnxruntime.SessionOptions()
    opts.intra_op_num_threads = threads
    with tempfile.TemporaryDirectory(prefix="exo_pin_bench_") as tmp:  # a float64 copy of our copy, loaded, removed
        sess = onnxruntime.InferenceSession(str(export_onnx(copy.deepcopy(net).double(), Path(tmp) / "net.onnx")), opts,
                                            providers=["CPUExecutionProvider"])
    torch.set_num_threads(threads)
    for B in sizes:
        Q = np.asfortranarray(np.tile(_state(robot)[0][:, None], (1, B)))
        V = np.asfortranarray(rng.normal(size=(robot.nv, B)))
        A = np.asfortranarray(rng.normal(size=(robot.nv, B)))
        tau = np.asfortranarray(np.empty((robot.nv, B)))
        out["rnea_in_parallel"][B] = time_us(lambda: pin.rneaInParallel(threads, pool, Q, V, A, tau)) / B
        X = torch.from_numpy(rng.normal(size=(B, net.n_inputs)).astype(np.float32))

        def cpu():
            with torch.inference_mode():
                return net(X)

        out["torch_cpu"][B] = time_us(cpu) / B
        Xn = X.double().numpy()
        out["onnxruntime"][B] = time_us(lambda: sess.run(None, {"inputs": Xn})) / B
        if cuda:
            Xc = X.to("cuda")

            def gpu():
                with torch.inference_mode():
                    y = net_cuda(Xc)
                torch.cuda.synchronize()
                return y

            out["torch_cuda"][B] = time_us(gpu) / B
    return out


def throughput(seconds: float = 2.0) -> dict[str, float]:
    """Samples per second of data generation, of its floor, and of training steps.

    Data generation is measured twice. ``generate_samples_per_s``: the batched closed loop
    (:func:`~exo_pin.sim.lockstep.ctc_batch`, 4 legs along ``seconds`` of a paper motion) in
    this process alone. ``datagen_samples_per_s``: :func:`~exo_pin.dataset.run.generate` itself,
    on all cores (one worker process each), writing a store in a temporary folder: Table 2's 55
    subjects along the fastest simultaneous-mode motions of the paper's grid, as many as make
    ``20 * seconds`` s of motion per core; rows written per second of ``generate``, the legs'
    stacks built beforehand (forked workers inherit them: building 55 legs' takes seconds, once
    per data set). Its floor, ``floor_samples_per_s``: what Pinocchio's parallel APIs do for
    the same work per sample, one RNEA and one ABA of a leg (``pin.rneaInParallel`` then
    ``pin.abaInParallel`` on all cores, 16,384 states); ``datagen_over_floor`` is their ratio.

    Parameters
    ----------
    seconds : float, optional
        The simulated time of the one-process generation run, s (and the size of the ``generate`` run).

    Returns
    -------
    dict of str to float
        ``generate_samples_per_s``, ``datagen_samples_per_s``, ``floor_samples_per_s``,
        ``datagen_over_floor``, ``datagen_workers``, ``datagen_rows``, ``adam_samples_per_s``,
        ``lm_rows_per_s_per_epoch``.
    """
    import tempfile

    import torch

    from ..dataset import GenerationConfig, generate, make_plan
    from ..dataset.run import cores
    from ..dataset.worker import _stack as stack_of  # the workers' cache of stacks
    from ..features import LEG
    from ..leg.model import load_subject
    from ..leg.subject import Subject
    from ..motion.movements import paper_motion
    from ..motion.trajectory import Trajectory
    from ..networks.mlp import InverseDynamicsNet
    from ..paper import TABLE2_SPEEDS_DEG_S
    from ..sim.lockstep import ctc_batch
    from ..sim.stack import RobotStack
    from ..training.optimizers import train_lm

    robots = [load_subject(Subject.from_imperial(h, w), geometry=False) for h in (60, 70) for w in (150, 200)]
    stack = RobotStack(robots)
    full = paper_motion("simultaneous", 100.0)
    n = int(seconds * 1000)
    traj = Trajectory(full.t[:n], full.q[:n], full.qd[:n], full.qdd[:n])
    t0 = time.perf_counter()
    ctc_batch(stack, traj, dtype=np.float32)
    gen = len(robots) * n / (time.perf_counter() - t0)
    # The generation on every core against its floor, one after the other in this process.
    workers, speeds = cores(), []
    for speed in sorted(TABLE2_SPEEDS_DEG_S, reverse=True):  # the shortest motions first
        if sum(paper_motion("simultaneous", s).t[-1] for s in speeds) < 20.0 * seconds * workers:
            speeds.append(float(speed))
    config = GenerationConfig(modes=("simultaneous",), speeds_deg_s=tuple(speeds))
    for task in make_plan(config).pieces():  # built once here, inherited by the forked workers
        stack_of(task.subjects, config.coefficients, config.actuators).parts()
    with tempfile.TemporaryDirectory(prefix="exo_pin_bench_") as tmp:
        summary = generate(config, Path(tmp) / "bench.zarr", workers=workers, progress=False)
    datagen = summary["rows_computed"] / summary["seconds"]
    leg, rng, B = load_subject(geometry=False), np.random.default_rng(2), 16384
    pool = pin.ModelPool(leg.model, workers)
    Q = np.asfortranarray(np.stack([leg.random_configuration(rng) for _ in range(B)], axis=1))
    V, A, tau, acc = (np.asfortranarray(rng.normal(size=(leg.nv, B))) for _ in range(4))
    floor = B / time_us(lambda: (pin.rneaInParallel(workers, pool, Q, V, A, tau),
                                 pin.abaInParallel(workers, pool, Q, V, tau, acc))) * 1e6
    torch.manual_seed(0)
    net = InverseDynamicsNet()
    ni, no = LEG.n_inputs, LEG.n_outputs
    net.set_scalers(np.full(ni, -3.0), np.full(ni, 3.0), np.full(no, -50.0), np.full(no, 50.0))
    x = torch.randn(65536, ni)
    y = torch.randn(65536, no)
    optim = torch.optim.Adam(net.parameters(), lr=1e-3)

    def step(i):
        xb, yb = x[i * 4096:(i + 1) * 4096], y[i * 4096:(i + 1) * 4096]
        optim.zero_grad()
        loss = torch.mean((net.forward_normalized(net.normalize_inputs(xb)) - net.normalize_outputs(yb)) ** 2)
        loss.backward()
        optim.step()

    step(0)
    t0 = time.perf_counter()
    for i in range(16):
        step(i)
    adam = 16 * 4096 / (time.perf_counter() - t0)
    rows = 8192
    xn, yn = x[:rows].double().numpy(), y[:rows].double().numpy()
    t0 = time.perf_counter()
    train_lm(net, (xn, yn), (xn[:512], yn[:512]), epochs=1, progress=False)
    lm = rows / (time.perf_counter() - t0)
    return {"generate_samples_per_s": gen, "datagen_samples_per_s": datagen, "floor_samples_per_s": floor,
            "datagen_over_floor": datagen / floor, "datagen_workers": workers, "datagen_rows": summary["rows_computed"],
            "adam_samples_per_s": adam, "lm_rows_per_s_per_epoch": lm}


def run_bench(quick: bool = False, progress: bool = True) -> dict:
    """The whole benchmark: leg and Panda, per tick and batched, and throughput.

    Parameters
    ----------
    quick : bool, optional
        Three batch sizes and a shorter throughput run.
    progress : bool, optional
        Show a progress bar on stderr.

    Returns
    -------
    dict
        ``machine``, ``robots`` (per robot: ``nv``, ``per_tick_us``, ``batched_us_per_sample``),
        ``throughput``, the leg's ``per_tick_us`` and ``batched_us_per_sample`` again, and ``ratios``.
    """
    from tqdm import tqdm

    from ..leg.model import load_example_robot, load_subject

    sizes = (1, 256, 4096) if quick else BATCH_SIZES
    robots = {"leg": lambda: load_subject(geometry=False), "panda": lambda: load_example_robot("panda", geometry=False)}
    result: dict = {"machine": machine_info(), "robots": {}}
    steps = tqdm(total=2 * len(robots) + 1, desc="bench", disable=not progress, leave=False)
    for name, make in robots.items():
        robot = make()
        steps.set_postfix_str(f"{name} per tick")
        ticks = per_tick(robot)
        steps.update()
        steps.set_postfix_str(f"{name} batched")
        bat = batched(robot, sizes=sizes)
        steps.update()
        result["robots"][name] = {"nv": robot.nv, "per_tick_us": ticks, "batched_us_per_sample": bat}
    steps.set_postfix_str("throughput")
    result["throughput"] = throughput(1.0 if quick else 2.0)
    steps.update()
    steps.close()
    leg = result["robots"]["leg"]
    result["per_tick_us"] = leg["per_tick_us"]  # the conventions' top-level keys: the leg
    result["batched_us_per_sample"] = leg["batched_us_per_sample"]
    t = leg["per_tick_us"]
    b = leg["batched_us_per_sample"]
    best_net = {B: min(b[k][B] for k in b if k != "rnea_in_parallel") for B in b["rnea_in_parallel"]}
    result["ratios"] = {
        "hybrid_tick_over_ctc_tick": t["hybrid_tick"] / t["ctc_tick"],
        "hybrid_wide_tick_over_ctc_tick": t["hybrid_wide_tick"] / t["ctc_tick"],
        "hybrid_lagrangian_tick_over_ctc_tick": t["hybrid_lagrangian_tick"] / t["ctc_tick"],
        **{f"{k}_over_rnea": t[k] / t["rnea"] for k in t if k.endswith("_tick")},
        **{f"{k}_extra_over_rnea": (t[k] - t[k.replace("_stance", "")]) / t["rnea"] for k in t if "_stance_tick" in k},
        "fast_numba_over_rnea": t["fast_numba"] / t["rnea"],
        "torch_eager_over_rnea": t["torch_eager"] / t["rnea"],
        "rnea_in_parallel_over_best_network": {B: b["rnea_in_parallel"][B] / best_net[B] for B in best_net},
    }
    return result


def format_bench(res: dict) -> str:
    """Markdown tables of a :func:`run_bench` result (:func:`exo_pin.util.report.markdown_table`: times at
    four significant digits, a missing case as ``n/a``).

    Parameters
    ----------
    res : dict
        :func:`run_bench`'s result.

    Returns
    -------
    str
    """
    from ..util.report import markdown_table  # the ground-floor table builder (no package imports)

    m = res["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, torch {m['torch']} ({m['torch_threads']} threads), "
             f"pinocchio {m['pinocchio']}, numba {m['numba']}, onnxruntime {m['onnxruntime']}, CUDA: {m['cuda'] or 'none'}.", ""]
    names = list(res["robots"])
    cases = list(res["robots"][names[0]]["per_tick_us"])
    rows = [[c] + [res["robots"][r]["per_tick_us"].get(c, "n/a") for r in names] for c in cases]
    lines += ["Per control tick, microseconds (one sample):", "",
              markdown_table(["case"] + [f"{r} (nv = {res['robots'][r]['nv']})" for r in names], rows), ""]
    for r in names:
        b = res["robots"][r]["batched_us_per_sample"]
        sizes = list(next(iter(b.values())))
        rows = [[k] + [b[k][B] for B in sizes] for k in b]
        table = markdown_table(["method"] + [f"B = {B}" for B in sizes], rows)
        lines += [f"Batched, microseconds per sample, {r}:", "", table, ""]
    ra = res["ratios"]
    ticks = [k.removesuffix("_over_rnea") for k in ra if k.endswith("_tick_over_rnea")]
    lines += ["Ratios (leg, same process):", "",
              "- each controller's tick / pin.rnea: " + ", ".join(f"{k} {ra[k + '_over_rnea']:.2f}" for k in ticks),
              f"- hybrid tick / CTC tick: {ra['hybrid_tick_over_ctc_tick']:.3f} (paper network), "
              f"{ra['hybrid_wide_tick_over_ctc_tick']:.3f} (wide network), "
              f"{ra['hybrid_lagrangian_tick_over_ctc_tick']:.3f} (Lagrangian model)",
              f"- fused network / pin.rnea: {ra['fast_numba_over_rnea']:.2f}; "
              f"torch eager / pin.rnea: {ra['torch_eager_over_rnea']:.1f}",
              "- rneaInParallel / best batched network, per sample: "
              + ", ".join(f"B = {B}: {x:.2f}" for B, x in ra["rnea_in_parallel_over_best_network"].items()), ""]
    th = res["throughput"]
    lines += [f"Throughput: data generation {th['generate_samples_per_s']:,.0f} samples/s (batched CTC, one process); "
              f"Adam {th['adam_samples_per_s']:,.0f} samples/s; LM {th['lm_rows_per_s_per_epoch']:,.0f} rows/s per epoch.", ""]
    if "datagen_over_floor" in th:
        lines += [f"Data generation (`generate`, {th['datagen_workers']} workers, {th['datagen_rows']:,} rows): "
                  f"{th['datagen_samples_per_s']:,.0f} samples/s, {th['datagen_over_floor']:.2f} of its floor "
                  f"({th['floor_samples_per_s']:,.0f} samples/s: one rneaInParallel and one abaInParallel a sample, "
                  "the same cores).", ""]
    return "\n".join(lines)

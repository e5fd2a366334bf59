"""Training the inverse-dynamics network: Levenberg-Marquardt as the paper, Adam at scale.

* :func:`train_lm` — MATLAB ``trainlm`` as the paper used it (docs/paper-notes.md): mean squared error
  on the [-1, 1]-scaled outputs, mu = 1e-3 multiplied by 10 on a failed step and by 0.1 on a
  successful one, early stopping after 6 validation failures, best-validation weights kept.
  J'J (973 x 973) and J'e are accumulated over chunks of samples, so memory stays bounded
  whatever the sample count; the cost is a 973^2 product per sample and output per epoch.
* :func:`train_adam` — Adam with a cosine learning-rate schedule, streaming shuffled
  minibatches from the Zarr store chunk by chunk, so the full set (tens of millions of rows)
  is used, not only the paper's tenfold downsample.

Data come through one reader, :class:`~exo_pin.dataset.store.Dataset` (rows, the 70/15/15 split,
shuffled blocks, column ranges). Both optimisers train the caller's network in place (that is
their purpose) but never change its dtype or device.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from numpy.typing import NDArray

from .dataset.store import Dataset
from .network import InverseDynamicsNet
from .paper import PAPER_SPLIT

__all__ = ["fit_scalers", "train_lm", "train_adam", "evaluate", "plot_curves", "History"]


def fit_scalers(net: InverseDynamicsNet, ds: Dataset) -> None:
    """Set the network's mapminmax scalers from the ranges of the whole data set."""
    net.set_scalers(*ds.ranges())


@dataclass
class History:
    """MSE (on scaled outputs) per epoch, as Fig 11 plots it."""

    train: list[float] = field(default_factory=list)
    val: list[float] = field(default_factory=list)
    test: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    stop_reason: str = ""


def _mse(net: InverseDynamicsNet, xn: torch.Tensor, yn: torch.Tensor, chunk: int = 1 << 16) -> float:
    with torch.no_grad():
        total = 0.0
        for s in range(0, xn.shape[0], chunk):
            total += float(((net.forward_normalized(xn[s:s + chunk]) - yn[s:s + chunk]) ** 2).sum())
    return total / (xn.shape[0] * yn.shape[1])


def train_lm(net: InverseDynamicsNet, train: tuple, val: tuple, test: tuple | None = None, *, epochs: int = 1000,
             mu: float = 1e-3, mu_dec: float = 0.1, mu_inc: float = 10.0, mu_max: float = 1e10,
             max_fail: int = 6, min_grad: float = 1e-7, chunk: int = 2048, progress: bool = True,
             time_limit_s: float | None = None) -> History:
    """Levenberg-Marquardt (MATLAB trainlm's defaults) on in-memory (x, y) arrays, physical units.

    The network must have its scalers set. The iteration runs on a float64 copy of its weights;
    the best-validation weights are copied back in the network's own dtype.
    """
    f64 = torch.float64
    to = lambda a: torch.as_tensor(np.asarray(a), dtype=f64, device=net.x_scale.device)  # noqa: E731
    sets = [(k, v) for k, v in (("train", train), ("val", val), ("test", test)) if v is not None]
    xs = {k: net.normalize_inputs(to(v[0]), f64) for k, v in sets}
    ys = {k: net.normalize_outputs(to(v[1]), f64) for k, v in sets}
    names = [n for n, _ in net.named_parameters()]
    shapes = [p.shape for p in net.parameters()]
    sizes = [p.numel() for p in net.parameters()]

    def unflat(theta):
        return {n: t.view(s) for n, t, s in zip(names, torch.split(theta, sizes), shapes)}

    def _forward(theta, x):
        params = unflat(theta)
        h = x
        n_layers = len(net.layers)
        for i in range(n_layers):
            h = h @ params[f"layers.{i}.weight"].T + params[f"layers.{i}.bias"]
            if i < n_layers - 1:
                h = torch.tanh(h)
        return h

    jac = torch.func.jacfwd(_forward)  # forward mode: fewer parameters (973) than outputs per chunk
    theta = torch.cat([p.detach().reshape(-1).to(f64) for p in net.parameters()])
    P = theta.numel()
    hist = History()

    def loss(th, split):
        x, y = xs[split], ys[split]
        total = 0.0
        for s in range(0, x.shape[0], 1 << 16):
            total += float(((_forward(th, x[s:s + (1 << 16)]) - y[s:s + (1 << 16)]) ** 2).sum())
        return total / (x.shape[0] * y.shape[1])

    def record(th, t0):
        hist.train.append(loss(th, "train"))
        hist.val.append(loss(th, "val"))
        hist.test.append(loss(th, "test") if "test" in xs else float("nan"))
        hist.seconds.append(time.perf_counter() - t0)

    t0 = time.perf_counter()
    record(theta, t0)
    best = (hist.val[-1], theta.clone())
    fails = 0
    eye = torch.eye(P, dtype=f64, device=theta.device)
    for epoch in range(1, epochs + 1):
        JtJ = torch.zeros(P, P, dtype=f64, device=theta.device)
        Jte = torch.zeros(P, dtype=f64, device=theta.device)
        x, y = xs["train"], ys["train"]
        for s in range(0, x.shape[0], chunk):
            xb, yb = x[s:s + chunk], y[s:s + chunk]
            J = jac(theta, xb).reshape(-1, P)           # d prediction / d theta, (B*7, P)
            e = (yb - _forward(theta, xb)).reshape(-1)  # residuals
            JtJ.addmm_(J.T, J)
            Jte.addmv_(J.T, e)
        grad = float(Jte.norm()) / x.shape[0]
        if grad < min_grad:
            hist.stop_reason = f"gradient {grad:.2e} below {min_grad:g}"
            break
        current = hist.train[-1]
        while True:
            step = torch.linalg.solve(JtJ + mu * eye, Jte)
            trial = theta + step
            if loss(trial, "train") < current:
                theta, mu = trial, max(mu * mu_dec, 1e-20)
                break
            mu *= mu_inc
            if mu > mu_max:
                break
        if mu > mu_max:
            hist.stop_reason = f"mu reached {mu_max:g}"
            break
        record(theta, t0)
        if progress:
            print(f"  LM epoch {epoch}: train {hist.train[-1]:.3e} val {hist.val[-1]:.3e} mu {mu:.1e} "
                  f"({hist.seconds[-1]:.0f} s)", file=sys.stderr, flush=True)
        if hist.val[-1] < best[0]:
            best, fails = (hist.val[-1], theta.clone()), 0
        else:
            fails += 1
            if fails >= max_fail:
                hist.stop_reason = f"validation failed to improve {max_fail} times"
                break
        if time_limit_s is not None and hist.seconds[-1] > time_limit_s:
            hist.stop_reason = f"time limit {time_limit_s:g} s"
            break
    else:
        hist.stop_reason = f"reached {epochs} epochs"
    with torch.no_grad():
        for p, v in zip(net.parameters(), torch.split(best[1], sizes)):
            p.copy_(v.view(p.shape))  # copy_ casts to the parameter's own dtype
    return hist


def train_adam(net: InverseDynamicsNet, ds: Dataset, *, epochs: int = 4, batch_size: int = 2048, lr: float = 3e-3,
               seed: int = 0, val: tuple | None = None, test: tuple | None = None, stride: int = 1,
               rows_per_read: int = 1 << 18, progress: bool = True, time_limit_s: float | None = None) -> History:
    """Adam with a cosine schedule over the training split of ``ds``, streamed from the store.

    Each epoch reads the store in blocks of ``rows_per_read`` rows in a random order, shuffled
    within each block (:meth:`~exo_pin.dataset.store.Dataset.blocks`); ``stride`` keeps every n-th
    row. ``val``/``test`` (in-memory arrays) are scored after each epoch; the best-validation
    weights are kept. Trains in the network's own dtype (float32 is about twice as fast).
    """
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    n_blocks = ds.n_blocks(rows_per_read)
    est_steps = max(1, epochs * int(len(ds) * PAPER_SPLIT[0] / stride) // batch_size)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=est_steps + n_blocks * epochs + 10,
                                                pct_start=0.05, anneal_strategy="cos")
    to = lambda a: torch.as_tensor(np.asarray(a))  # noqa: E731
    evals = {k: (net.normalize_inputs(to(v[0])), net.normalize_outputs(to(v[1])))
             for k, v in (("val", val), ("test", test)) if v is not None}
    hist = History()
    best = (math.inf, None)
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=epochs * n_blocks, desc="adam", unit="block", file=sys.stderr)
    for _ in range(epochs):
        total, count = 0.0, 0
        for x, y in ds.blocks("train", seed=seed, stride=stride, rows_per_read=rows_per_read, rng=rng):
            xn, yn = net.normalize_inputs(to(x)), net.normalize_outputs(to(y))
            for i in range(0, xn.shape[0], batch_size):
                xb, yb = xn[i:i + batch_size], yn[i:i + batch_size]
                opt.zero_grad(set_to_none=True)
                err = net.forward_normalized(xb) - yb
                loss = (err * err).mean()
                loss.backward()
                opt.step()
                if sched.last_epoch < sched.total_steps - 1:
                    sched.step()
                total += float(loss.detach()) * xb.shape[0]
                count += xb.shape[0]
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{total / max(count, 1):.2e}")
            if time_limit_s is not None and time.perf_counter() - t0 > time_limit_s:
                break
        hist.train.append(total / max(count, 1))
        hist.val.append(_mse(net, *evals["val"]) if "val" in evals else float("nan"))
        hist.test.append(_mse(net, *evals["test"]) if "test" in evals else float("nan"))
        hist.seconds.append(time.perf_counter() - t0)
        if hist.val[-1] < best[0]:
            best = (hist.val[-1], {k: v.clone() for k, v in net.state_dict().items()})
        if time_limit_s is not None and time.perf_counter() - t0 > time_limit_s:
            hist.stop_reason = f"time limit {time_limit_s:g} s"
            break
    else:
        hist.stop_reason = f"{epochs} epochs"
    if bar is not None:
        bar.close()
    if best[1] is not None:
        net.load_state_dict(best[1])
    return hist


def evaluate(net: InverseDynamicsNet, x: NDArray, y: NDArray) -> dict:
    """Per-joint RMSE (N m) and normalised MSE (MSE over the target's variance) on (x, y)."""
    names = net.layout.output_names
    pred = net.predict(x)
    err = pred - np.asarray(y, dtype=np.float64)
    mse = (err ** 2).mean(axis=0)
    var = np.asarray(y, dtype=np.float64).var(axis=0)
    return {
        "n": int(x.shape[0]),
        "rmse_nm": dict(zip(names, np.sqrt(mse).round(6).tolist())),
        "nmse": dict(zip(names, np.where(var > 0, mse / np.where(var > 0, var, 1), np.nan).round(6).tolist())),
    }


def plot_curves(hist: History, path, title: str = "Training (Fig 11)") -> None:
    """Train/validation/test MSE per epoch, log scale, as the paper's Figure 11."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for series, label in ((hist.train, "train"), (hist.val, "validation"), (hist.test, "test")):
        if series and not all(math.isnan(v) for v in series):
            ax.semilogy(range(len(series)), series, marker="o", ms=3, label=label)
    if hist.val:
        best = int(np.nanargmin(hist.val))
        ax.axvline(best, color="0.5", ls=":", label=f"best validation (epoch {best})")
    ax.set_xlabel("epoch")
    ax.set_ylabel("mean squared error (scaled outputs)")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)

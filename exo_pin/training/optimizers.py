"""Training the inverse-dynamics network: Levenberg-Marquardt as the paper, Adam at scale.

* :func:`train_lm` — MATLAB ``trainlm`` as the paper used it (docs/paper-notes.md): mean squared error
  on the [-1, 1]-scaled outputs, mu = 1e-3 multiplied by 10 on a failed step and by 0.1 on a
  successful one, early stopping after 6 validation failures, best-validation weights kept.
  J'J (973 x 973) and J'e are accumulated over chunks of samples, so memory stays bounded
  whatever the sample count; the cost is a 973^2 product per sample and output per epoch.
* :func:`train_adam` — Adam with a cosine learning-rate schedule, streaming shuffled
  minibatches from the Zarr store chunk by chunk, so the full set (tens of millions of rows)
  is used, not only the paper's tenfold downsample.

Data come through one reader, :class:`~exo_pin.dataset.reader.Dataset` (rows, the 70/15/15 split,
shuffled blocks, column ranges). Both optimisers train the caller's network in place (that is
their purpose) but never change its dtype or device.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from ..dataset.reader import Dataset
from ..errors import ExoPinError
from ..networks.base import InverseDynamicsModel
from ..paper import PAPER_SPLIT
from .history import History, _adam_resume, _check_finite, _history_state, _load_state, _restore_history, _save_state

__all__ = ["fit_scalers", "joint_loss_weights", "train_lm", "train_adam"]


def fit_scalers(net: InverseDynamicsModel, ds: Dataset) -> None:
    """Set the network's scalers from the whole data set: its ranges or its moments, as the network asks.

    Parameters
    ----------
    net : InverseDynamicsModel
        Its ``scaler_statistics`` says which (:class:`~exo_pin.networks.base.InverseDynamicsModel`).
    ds : Dataset
        The training store.
    """
    if net.scaler_statistics == "ranges":
        net.fit_scalers(dict(zip(("x_min", "x_max", "y_min", "y_max"), ds.ranges())))
    else:
        net.fit_scalers(dict(zip(("x_mean", "x_sd", "y_mean", "y_sd"), ds.moments())))


def joint_loss_weights(net: InverseDynamicsModel, y_sd: NDArray, loss: str = "nmse") -> NDArray[np.float64]:
    """Per-joint weights of the squared error on scaled outputs.

    ``mse``: 1 (the paper's: MSE of the scaled outputs, so min-max scaling weights joints by
    their ranges); ``nmse``: each joint's error divided by a torque variance, ``y_sd`` squared
    (N m; training passes the paper grid's, :func:`~exo_pin.training.run.nmse_normaliser`, so
    the loss is the reported NMSE), whatever the scaler. Normalised to mean 1.

    Parameters
    ----------
    net : InverseDynamicsModel
        The network (its output scaling).
    y_sd : ndarray, shape (n_outputs,)
        Per joint, the torque SD, N m.
    loss : {"nmse", "mse"}, optional
        The loss.

    Returns
    -------
    ndarray of float64, shape (n_outputs,)
        Mean 1 over the joints with a weight (a joint of zero variance gets 0).

    Raises
    ------
    ExoPinError
        An unknown loss.
    """
    if loss == "mse":
        return np.ones(net.n_outputs)
    if loss != "nmse":
        raise ExoPinError(f"loss: expected mse or nmse, got {loss!r}")
    var = (np.asarray(y_sd, dtype=np.float64) * net.y_scale.cpu().double().numpy()) ** 2
    w = np.where(var > 0, 1.0 / np.where(var > 0, var, 1.0), 0.0)
    return w / w[w > 0].mean()


def _mse(net: InverseDynamicsModel, xn: torch.Tensor, yn: torch.Tensor, weights: torch.Tensor | None = None,
         chunk: int = 1 << 16) -> float:
    with torch.no_grad():
        total = 0.0
        for s in range(0, xn.shape[0], chunk):
            e2 = (net.forward_normalized(xn[s:s + chunk]) - yn[s:s + chunk]) ** 2
            total += float((e2 if weights is None else e2 * weights).sum())
    return total / (xn.shape[0] * yn.shape[1])


def train_lm(net: InverseDynamicsModel, train: tuple, val: tuple, test: tuple | None = None, *, epochs: int = 1000,
             mu: float = 1e-3, mu_dec: float = 0.1, mu_inc: float = 10.0, mu_max: float = 1e10,
             max_fail: int = 6, min_grad: float = 1e-7, chunk: int = 2048, progress: bool = True,
             time_limit_s: float | None = None, joint_weights: NDArray | None = None,
             sample_weights: NDArray | None = None, checkpoint: str | Path | None = None,
             identity: dict | None = None) -> History:
    """Levenberg-Marquardt (MATLAB trainlm's defaults) on in-memory (x, y) arrays, physical units.

    The network must have its scalers set. The iteration runs on a float64 copy of its weights;
    the best-validation weights are copied back in the network's own dtype.

    Parameters
    ----------
    net : InverseDynamicsModel
        A network LM applies to (``lm_applies``: a tanh layer stack), trained in place.
    train, val : tuple of 2 ndarrays
        (x, y) in physical units: the training rows and the validation rows (early stopping).
    test : tuple of 2 ndarrays, optional
        (x, y) scored every epoch (Fig 11's third curve).
    epochs : int, optional
        At most this many epochs.
    mu : float, optional
        The initial damping.
    mu_dec, mu_inc : float, optional
        The damping's factors after a successful and a failed step.
    mu_max : float, optional
        Stop when the damping passes it.
    max_fail : int, optional
        Stop after this many epochs without a better validation loss.
    min_grad : float, optional
        Stop when the gradient's norm per row falls below it.
    chunk : int, optional
        Training rows per Jacobian block (memory bound).
    progress : bool, optional
        Print each epoch's losses on stderr.
    time_limit_s : float, optional
        Stop after this many seconds (resumed runs' time included).
    joint_weights : ndarray, shape (n_outputs,), optional
        Per output, the weight of its squared error (:func:`joint_loss_weights`).
    sample_weights : ndarray, shape (n_train,), optional
        Per training row, the weight of its squared errors (per-family weights).
    checkpoint : str or Path, optional
        A file where the state is saved after every epoch and from which a rerun with the same
        data resumes (a run that had ended is not continued: it ends as it did).
    identity : dict, optional
        What names the run (:func:`~exo_pin.training.checks.run_identity`), saved in the state; a
        state of another run is refused.

    Returns
    -------
    History
        With its ``stop_reason``.

    Raises
    ------
    TrainingDiverged
        A loss that is not finite; the last finite epoch's state is kept in ``checkpoint``.
    ExoPinError
        ``checkpoint`` holds the state of another run.
    """
    lm = _LeastSquares(net, train, val, test, joint_weights, sample_weights)
    theta = torch.cat([p.detach().reshape(-1).to(torch.float64) for p in net.parameters()])
    P = theta.numel()
    hist = History()
    t0 = time.perf_counter()
    expect = {"kind": "lm", "rows": int(lm.xs["train"].shape[0]), "P": P, **({} if identity is None else {"identity": identity})}
    state = _load_state(checkpoint, expect)
    stopped = None
    if state is not None:
        theta, mu, fails, start = state["theta"], float(state["mu"]), int(state["fails"]), int(state["epoch"]) + 1
        best, stopped = (float(state["best_val"]), state["best"]), state.get("stop_reason")
        _restore_history(hist, state)
        t0 -= hist.seconds[-1]
        # always said, progress or not: the user should know that a run continues rather than starts
        print(f"  LM: resumed from {checkpoint} after epoch {start - 1}", file=sys.stderr, flush=True)
    else:
        lm.record(hist, theta, t0)
        _check_finite({"training": hist.train[-1], "validation": hist.val[-1]}, 0, None,
                      "the data or the starting network give a non-finite loss before LM's first step")
        best, fails, start = (hist.val[-1], theta.clone()), 0, 1
    eye = torch.eye(P, dtype=torch.float64, device=theta.device)
    for epoch in range(epochs + 1 if stopped else start, epochs + 1):  # a run that had ended: as it ended
        JtJ, Jte = lm.normal_equations(theta, chunk)
        grad = float(Jte.norm()) / lm.xs["train"].shape[0]
        if grad < min_grad:
            hist.stop_reason = f"gradient {grad:.2e} below {min_grad:g}"
            break
        theta, mu = lm.damped_step(theta, JtJ, Jte, eye, hist.train[-1], mu, mu_dec, mu_inc, mu_max)
        if mu > mu_max:
            hist.stop_reason = f"mu reached {mu_max:g}"
            break
        lm.record(hist, theta, t0)
        _check_finite({"training": hist.train[-1], "validation": hist.val[-1]}, epoch, checkpoint if epoch > 1 else None,
                      "LM's rows overflow the network")
        if progress:
            print(f"  LM epoch {epoch}: train {hist.train[-1]:.3e} val {hist.val[-1]:.3e} mu {mu:.1e} "
                  f"({hist.seconds[-1]:.0f} s)", file=sys.stderr, flush=True)
        if hist.val[-1] < best[0]:
            best, fails = (hist.val[-1], theta.clone()), 0
        else:
            fails += 1
        reason = (f"validation failed to improve {max_fail} times" if fails >= max_fail else
                  f"time limit {time_limit_s:g} s" if time_limit_s is not None and hist.seconds[-1] > time_limit_s else None)
        _save_state(checkpoint, {**expect, "theta": theta, "mu": mu, "fails": fails, "epoch": epoch, "stop_reason": reason,
                                 "best_val": best[0], "best": best[1], **_history_state(hist)})
        if reason:
            hist.stop_reason = reason
            break
    else:
        hist.stop_reason = stopped or f"reached {epochs} epochs"
    with torch.no_grad():
        for p, v in zip(net.parameters(), torch.split(best[1], lm.sizes)):
            p.copy_(v.view(p.shape))  # copy_ casts to the parameter's own dtype
    return hist


class _LeastSquares:
    """LM's weighted least-squares problem on the network's flattened float64 weights ``theta``:
    the scaled, weighted sets, the functional forward pass, its Jacobian and the losses."""

    def __init__(self, net: InverseDynamicsModel, train: tuple, val: tuple, test: tuple | None,
                 joint_weights: NDArray | None, sample_weights: NDArray | None) -> None:
        f64 = torch.float64
        to = lambda a: torch.as_tensor(np.asarray(a), dtype=f64, device=net.x_scale.device)  # noqa: E731
        sets = [(k, v) for k, v in (("train", train), ("val", val), ("test", test)) if v is not None]
        self.root_w = to(np.sqrt(np.ones(net.n_outputs) if joint_weights is None else joint_weights))
        self.xs = {k: net.normalize_inputs(to(v[0]), f64) for k, v in sets}
        self.ys = {k: net.normalize_outputs(to(v[1]), f64) * self.root_w for k, v in sets}  # weighted residuals
        self.row_w = None if sample_weights is None else to(np.sqrt(np.asarray(sample_weights, dtype=np.float64)))[:, None]
        self.names = [n for n, _ in net.named_parameters()]
        self.shapes = [p.shape for p in net.parameters()]
        self.sizes = [p.numel() for p in net.parameters()]
        self.n_layers = len(net.layers)
        self.jac = torch.func.jacfwd(self.forward)  # forward mode: fewer parameters (973) than outputs per chunk

    def forward(self, theta: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """The tanh layer stack at weights ``theta`` on scaled inputs, times the joints' root weights."""
        params = {n: t.view(s) for n, t, s in zip(self.names, torch.split(theta, self.sizes), self.shapes)}
        h = x
        for i in range(self.n_layers):
            h = h @ params[f"layers.{i}.weight"].T + params[f"layers.{i}.bias"]
            if i < self.n_layers - 1:
                h = torch.tanh(h)
        return h * self.root_w

    def loss(self, theta: torch.Tensor, split: str) -> float:
        """The weighted mean squared error of ``split``."""
        x, y = self.xs[split], self.ys[split]
        total = 0.0
        for s in range(0, x.shape[0], 1 << 16):
            e2 = (self.forward(theta, x[s:s + (1 << 16)]) - y[s:s + (1 << 16)]) ** 2
            if split == "train" and self.row_w is not None:
                e2 = e2 * self.row_w[s:s + (1 << 16)] ** 2
            total += float(e2.sum())
        return total / (x.shape[0] * y.shape[1])

    def record(self, hist: History, theta: torch.Tensor, t0: float) -> None:
        """Append the three losses and the elapsed time to ``hist``."""
        hist.train.append(self.loss(theta, "train"))
        hist.val.append(self.loss(theta, "val"))
        hist.test.append(self.loss(theta, "test") if "test" in self.xs else float("nan"))
        hist.seconds.append(time.perf_counter() - t0)

    def normal_equations(self, theta: torch.Tensor, chunk: int) -> tuple[torch.Tensor, torch.Tensor]:
        """J^T J and J^T e over the training rows, ``chunk`` rows of Jacobian at a time."""
        P = theta.numel()
        JtJ = torch.zeros(P, P, dtype=torch.float64, device=theta.device)
        Jte = torch.zeros(P, dtype=torch.float64, device=theta.device)
        x, y = self.xs["train"], self.ys["train"]
        for s in range(0, x.shape[0], chunk):
            xb, yb = x[s:s + chunk], y[s:s + chunk]
            J = self.jac(theta, xb)                     # d prediction / d theta, (B, 7, P)
            e = yb - self.forward(theta, xb)            # residuals
            if self.row_w is not None:
                J, e = J * self.row_w[s:s + chunk, :, None], e * self.row_w[s:s + chunk]
            J, e = J.reshape(-1, P), e.reshape(-1)
            JtJ.addmm_(J.T, J)
            Jte.addmv_(J.T, e)
        return JtJ, Jte

    def damped_step(self, theta: torch.Tensor, JtJ: torch.Tensor, Jte: torch.Tensor, eye: torch.Tensor, current: float,
                    mu: float, mu_dec: float, mu_inc: float, mu_max: float) -> tuple[torch.Tensor, float]:
        """Raise the damping ``mu`` until a step lowers the training loss below ``current`` (then
        lower it), or until it passes ``mu_max``; the new weights and damping."""
        while True:
            step = torch.linalg.solve(JtJ + mu * eye, Jte)
            trial = theta + step
            if self.loss(trial, "train") < current:
                return trial, max(mu * mu_dec, 1e-20)
            mu *= mu_inc
            if mu > mu_max:
                return theta, mu


def _cosine_lr(step: int, total: int, lr: float, warmup: float = 0.05, elapsed: float = 0.0) -> float:
    """One-cycle schedule: linear warm-up over ``warmup`` of the steps, then cosine down to lr / 1e4.

    ``elapsed``, the fraction of a time budget spent, advances the schedule when it is ahead of
    ``step / total``, so a run with a time limit anneals fully within it.
    """
    step = max(step, min(1.0, elapsed) * total)
    w = max(1, int(total * warmup))
    if step < w:
        return lr * (0.04 + 0.96 * step / w)
    frac = min(1.0, (step - w) / max(1, total - w))
    return lr * (1e-4 + (1 - 1e-4) * 0.5 * (1 + math.cos(math.pi * frac)))


def train_adam(net: InverseDynamicsModel, ds: Dataset, *, epochs: int = 4, batch_size: int = 2048, lr: float = 3e-3,
               seed: int = 0, val: tuple | None = None, test: tuple | None = None, stride: int = 1,
               rows_per_read: int = 1 << 18, progress: bool = True, time_limit_s: float | None = None,
               joint_weights: NDArray | None = None, family_weights: NDArray | None = None,
               family_stride: NDArray | None = None, checkpoint: str | Path | None = None,
               identity: dict | None = None) -> History:
    """Adam with a one-cycle cosine schedule over the training split of ``ds``, streamed from the store.

    Each epoch reads the store in blocks of ``rows_per_read`` rows in a random order, shuffled
    within each block (:meth:`~exo_pin.dataset.reader.Dataset.blocks`); ``stride`` keeps every n-th
    row. ``val``/``test`` (in-memory arrays) are scored after each epoch; the best-validation
    weights are kept. Trains in the network's own dtype (float32 is about twice as fast).
    ``joint_weights`` weight each output's squared error (:func:`joint_loss_weights`);
    ``family_weights`` (one per :data:`~exo_pin.dataset.plan.FAMILIES` entry) each row's by its
    family, and ``family_stride`` keeps every n-th row of each family (per-family sampling).
    ``checkpoint``: a file where the whole state (weights, optimiser, schedule step,
    random generator, history) is saved after every epoch; a rerun resumes from it.
    ``time_limit_s`` counts the time of resumed runs too, and the schedule anneals over it (or over
    the epochs, whichever ends first): two models given the same limit get the same wall time.

    Parameters
    ----------
    net : InverseDynamicsModel
        The network, trained in place (its scalers set).
    ds : Dataset
        The training store.
    epochs : int, optional
        Passes over the training split.
    batch_size : int, optional
        Rows per step.
    lr : float, optional
        The schedule's peak learning rate.
    seed : int, optional
        Of the split, the shuffling and torch.
    val, test : tuple of 2 ndarrays, optional
        (x, y) in physical units, scored after each epoch.
    stride : int, optional
        Keep every n-th store row.
    rows_per_read : int, optional
        Store rows per block.
    progress : bool, optional
        A progress bar on stderr.
    time_limit_s : float, optional
        Stop after this many seconds.
    joint_weights : ndarray, shape (n_outputs,), optional
        Per output, the weight of its squared error.
    family_weights : ndarray, optional
        Per family, the weight of its rows' squared errors.
    family_stride : ndarray of int, optional
        Per family, keep every n-th store row.
    checkpoint : str or Path, optional
        The state file (a run that had ended is not continued: it ends as it did).
    identity : dict, optional
        What names the run (:func:`~exo_pin.training.checks.run_identity`), saved in the state.

    Returns
    -------
    History
        With its ``stop_reason``.

    Raises
    ------
    TrainingDiverged
        A loss that is not finite; the last finite epoch's state is kept in ``checkpoint``.
    ExoPinError
        A time limit that passes before the first epoch ends (the schedule would have annealed
        within it; nothing is saved), or a ``checkpoint`` holding the state of another run.
    """
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    dtype = net.weights_dtype
    n_blocks = ds.n_blocks(rows_per_read)
    total_steps = _adam_steps(ds, epochs, batch_size, stride, family_stride, n_blocks)
    to = lambda a: torch.as_tensor(np.asarray(a))  # noqa: E731
    evals = {k: (net.normalize_inputs(to(v[0])), net.normalize_outputs(to(v[1])))
             for k, v in (("val", val), ("test", test)) if v is not None}
    jw = torch.as_tensor(np.ones(net.n_outputs) if joint_weights is None else joint_weights, dtype=dtype)
    fw = None if family_weights is None else torch.as_tensor(np.asarray(family_weights), dtype=dtype)
    hist = History()
    best = (math.inf, None)
    step, start, stopped = 0, 0, None
    expect = {"kind": "adam", "rows": len(ds), "epochs": epochs, "batch_size": batch_size, "lr": lr, "seed": seed,
              "stride": stride, "family_stride": None if family_stride is None else [int(v) for v in family_stride],
              **({} if identity is None else {"identity": identity})}
    state = _load_state(checkpoint, expect)
    if state is not None:
        step, start, best = _adam_resume(state, net, opt, rng, hist)
        stopped = state.get("stop_reason")
        # always said, progress or not: the user should know that a run continues rather than starts
        print(f"adam: resumed from {checkpoint} after epoch {start}", file=sys.stderr, flush=True)
    t0 = time.perf_counter() - (hist.seconds[-1] if hist.seconds else 0.0)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=epochs * n_blocks, initial=start * n_blocks, desc="adam", unit="block", file=sys.stderr)
    reading = {"seed": seed, "stride": stride, "rows_per_read": rows_per_read, "rng": rng, "family_stride": family_stride}
    try:
        for epoch in range(epochs if stopped else start, epochs):  # a run that had ended: as it ended
            step, total, count, blocks, timed_out = _adam_epoch(net, opt, ds, reading, (jw, fw), batch_size,
                                                                (step, total_steps, lr, t0, time_limit_s), bar)
            hist.train.append(total / max(count, 1))
            hist.val.append(_mse(net, *evals["val"], jw) if "val" in evals else float("nan"))
            hist.test.append(_mse(net, *evals["test"], jw) if "test" in evals else float("nan"))
            hist.seconds.append(time.perf_counter() - t0)
            _check_finite({"training": hist.train[-1], **({"validation": hist.val[-1]} if "val" in evals else {})},
                          epoch + 1, checkpoint if epoch > 0 else None, f"a lower --lr than {lr:g} may help")
            if timed_out and epoch == 0:  # the schedule, annealed over the limit, would have ended in the first epoch
                raise ExoPinError(f"--time-limit: {time_limit_s:g} s passed before Adam's first epoch ended ({blocks} of "
                                  f"{n_blocks} blocks, {count} rows); nothing was saved; give a longer --time-limit, or "
                                  "fewer rows (--stride)", option="--time-limit")
            if hist.val[-1] < best[0]:
                best = (hist.val[-1], {k: v.clone() for k, v in net.state_dict().items()})
            reason = f"time limit {time_limit_s:g} s" if timed_out else None
            _save_state(checkpoint, {**expect, "net": net.state_dict(), "opt": opt.state_dict(), "rng": rng.bit_generator.state,
                                     "torch_rng": torch.get_rng_state(), "step": step, "epoch": epoch + 1, "stop_reason": reason,
                                     "best_val": best[0], "best": best[1], **_history_state(hist)})
            if reason:
                hist.stop_reason = reason
                break
        else:
            hist.stop_reason = stopped or f"{epochs} epochs"
    finally:
        if bar is not None:
            bar.close()
    if best[1] is not None:
        net.load_state_dict(best[1])
    return hist


def _adam_epoch(net: InverseDynamicsModel, opt: torch.optim.Optimizer, ds: Dataset, reading: dict, weights: tuple,
                batch_size: int, schedule: tuple, bar) -> tuple[int, float, int, int, bool]:
    """One pass of Adam over the training split's blocks (``reading``: :meth:`Dataset.blocks`'s options; ``weights``:
    the joints' and the families'; ``schedule``: steps so far, their total, the peak rate, the start time and the
    time limit). Returns (steps, summed loss times rows, rows, blocks done, timed out); it stops at the time limit,
    or as soon as the loss is not finite (the caller reports it)."""
    jw, fw = weights
    step, total_steps, lr, t0, time_limit_s = schedule
    to = lambda a: torch.as_tensor(np.asarray(a))  # noqa: E731
    total, count, blocks = 0.0, 0, 0
    for x, y, fam in ds.blocks("train", with_family=True, **reading):
        rw = None if fw is None else fw[torch.as_tensor(fam.astype(np.int64))]
        step, total, count = _adam_block(net, opt, net.normalize_inputs(to(x)), net.normalize_outputs(to(y)), jw, rw,
                                         batch_size, (step, total, count), total_steps, lr, t0, time_limit_s)
        blocks += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{total / max(count, 1):.2e}")
        if not math.isfinite(total):
            break
        if time_limit_s is not None and time.perf_counter() - t0 > time_limit_s:
            return step, total, count, blocks, True
    return step, total, count, blocks, False


def _adam_steps(ds: Dataset, epochs: int, batch_size: int, stride: int, family_stride: NDArray | None,
                n_blocks: int) -> int:
    """Optimiser steps over ``epochs`` (the cosine schedule's length): the training rows an epoch keeps
    (after ``stride`` and each family's stride) in batches, plus one partial batch per block."""
    share = 1.0
    if family_stride is not None:
        from ..dataset.plan import FAMILIES

        counts = ds.families()
        share = sum(n / family_stride[FAMILIES.index(f)] for f, n in counts.items()) / max(1, len(ds))
    return max(1, epochs * (int(len(ds) * share * PAPER_SPLIT[0] / stride) // batch_size + n_blocks))


def _adam_block(net: InverseDynamicsModel, opt: torch.optim.Optimizer, xn: torch.Tensor, yn: torch.Tensor,
                jw: torch.Tensor, rw: torch.Tensor | None, batch_size: int, counters: tuple[int, float, int],
                total_steps: int, lr: float, t0: float, time_limit_s: float | None) -> tuple[int, float, int]:
    """Adam steps over one block's scaled rows, in batches, at the schedule's learning rate.

    ``counters`` (steps so far, the epoch's summed loss times rows, its rows) come back advanced."""
    step, total, count = counters
    for i in range(0, xn.shape[0], batch_size):
        xb, yb = xn[i:i + batch_size], yn[i:i + batch_size]
        spent = 0.0 if time_limit_s is None else (time.perf_counter() - t0) / time_limit_s
        for group in opt.param_groups:
            group["lr"] = _cosine_lr(step, total_steps, lr, elapsed=spent)
        opt.zero_grad(set_to_none=True)
        err = net.forward_normalized(xb) - yb
        e2 = err * err * jw
        if rw is not None:
            e2 = e2 * rw[i:i + batch_size, None]
        loss = e2.mean()
        loss.backward()
        opt.step()
        step += 1
        total += float(loss.detach()) * xb.shape[0]
        count += xb.shape[0]
    return step, total, count

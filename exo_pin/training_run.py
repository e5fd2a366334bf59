"""``exo-pin train``: one training run from a data set to a checkpoint with its report.

Writes ``model.safetensors`` + ``model.json`` (architecture, data set, options, history,
metrics), ``curves.png`` (Fig 11) and ``metrics.json``. Metrics (per-joint RMSE and NMSE) are
computed on the test split and on every extra data set given (held-out subjects, speeds,
gait motions).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import torch

from .dataset import open_dataset
from .network import InverseDynamicsNet, load, save
from .train import evaluate, fit_scalers, load_rows, plot_curves, train_adam, train_lm

__all__ = ["TrainOptions", "run_training"]

EVAL_ROWS = 200_000


@dataclass(frozen=True)
class TrainOptions:
    """Options of :func:`run_training` (see ``exo-pin train --help``)."""

    optimizer: str = "lm"
    epochs: int | None = None
    lr: float = 1e-2
    batch_size: int = 4096
    stride: int = 1
    lm_samples: int = 20_000
    seed: int = 0
    time_limit_s: float | None = None
    progress: bool = True
    init: str | None = None

    def __post_init__(self) -> None:
        if self.optimizer not in ("lm", "adam"):
            raise ValueError(f"optimizer: expected lm or adam, got {self.optimizer!r}")
        if (self.epochs is not None and self.epochs < 1) or self.stride < 1 or self.lm_samples < 10 or self.batch_size < 1:
            raise ValueError("epochs, stride, lm_samples, batch_size: out of range")


def _eval_rows(ds, split=None, seed=0):
    return load_rows(ds, split, seed=seed, max_rows=EVAL_ROWS)


def run_training(data: str | Path, output: str | Path, opts: TrainOptions = TrainOptions(),
                 evals: dict[str, str | Path] | None = None) -> dict:
    """Train on ``data`` and write the checkpoint and report into ``output``."""
    ds = open_dataset(data)
    if len(ds) == 0:
        raise ValueError(f"data: {data} holds no finished runs")
    extra = {name: open_dataset(path) for name, path in (evals or {}).items()}
    torch.manual_seed(opts.seed)
    if opts.init:  # continue from a checkpoint (e.g. LM fine-tuning after Adam): its scalers too
        net, _ = load(opts.init)
    else:
        net = InverseDynamicsNet()
        fit_scalers(net, ds)
    val, test = _eval_rows(ds, "val", opts.seed), _eval_rows(ds, "test", opts.seed)
    t0 = time.perf_counter()
    if opts.optimizer == "lm":
        train = load_rows(ds, "train", seed=opts.seed, stride=opts.stride, max_rows=opts.lm_samples)
        hist = train_lm(net, train, val, test, epochs=opts.epochs or 1000, progress=opts.progress,
                        time_limit_s=opts.time_limit_s)
        net.float()
    else:
        hist = train_adam(net, ds, epochs=opts.epochs or 20, batch_size=opts.batch_size, lr=opts.lr, seed=opts.seed,
                          val=val, test=test, stride=opts.stride, progress=opts.progress,
                          time_limit_s=opts.time_limit_s)
    seconds = time.perf_counter() - t0
    metrics = {"test": evaluate(net, *test)}
    for name, eds in extra.items():
        metrics[name] = evaluate(net, *_eval_rows(eds))
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    plot_curves(hist, out / "curves.png", title=f"Training ({opts.optimizer}), Fig 11")
    report = {
        "trained_on": {"data": str(Path(data).resolve()), "rows": len(ds), "config": ds.attrs.get("config"),
                       "coefficients": (ds.attrs.get("config") or {}).get("coefficients")},
        "options": asdict(opts),
        "history": asdict(hist),
        "train_seconds": seconds,
        "metrics": metrics,
    }
    save(net, out, report)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2), encoding="utf-8")
    return report



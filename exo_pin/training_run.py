"""``exo-pin train``: one training run from a data set to a checkpoint with its report.

Writes ``model.safetensors`` + ``model.json`` (architecture, provenance, options, history,
metrics), ``curves.png`` (Fig 11) and ``metrics.json``. Metrics (per-joint RMSE and NMSE) are
computed on the test split and on every extra data set given (held-out subjects, speeds,
gait motions).

Provenance, so that a model can be traced without the machine it was trained on: the data
set's configuration and its SHA-256 (:meth:`~exo_pin.dataset.plan.GenerationConfig.hash`), the
parent checkpoint's tensor SHA-256 when training continues from one, and the package version
and git commit.
"""

from __future__ import annotations

import json
import subprocess
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import torch

from . import __version__
from .dataset.store import open_dataset
from .errors import ExoPinError
from .network import InverseDynamicsNet, load, save
from .train import evaluate, fit_scalers, plot_curves, train_adam, train_lm

__all__ = ["TrainOptions", "run_training", "package_provenance", "evaluate_checkpoint", "metrics_table"]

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
            raise ExoPinError(f"optimizer: expected lm or adam, got {self.optimizer!r}")
        if (self.epochs is not None and self.epochs < 1) or self.stride < 1 or self.lm_samples < 10 or self.batch_size < 1:
            raise ExoPinError("epochs, stride, lm_samples, batch_size: out of range")


def package_provenance() -> dict:
    """The package version and, when it runs from its own git checkout, the commit (``+dirty``
    with uncommitted changes). An installed copy (site-packages) records no commit, even inside
    somebody else's repository."""
    root = Path(__file__).resolve().parent.parent
    commit = None
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"], capture_output=True, text=True,
                             timeout=10)
        ours = top.returncode == 0 and Path(top.stdout.strip()).resolve() == root and (root / "pyproject.toml").is_file()
        out = ours and subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                      timeout=10)
        if out and out.returncode == 0:
            commit = out.stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=10)
            if dirty.returncode == 0 and dirty.stdout.strip():
                commit += "+dirty"
    except (OSError, subprocess.SubprocessError):
        pass
    return {"version": __version__, "commit": commit}


def run_training(data: str | Path, output: str | Path, opts: TrainOptions = TrainOptions(),
                 evals: dict[str, str | Path] | None = None) -> dict:
    """Train on ``data`` and write the checkpoint and report into ``output``."""
    ds = open_dataset(data)
    if len(ds) == 0:
        raise ExoPinError(f"data: {data} holds no finished runs")
    extra = {name: open_dataset(path) for name, path in (evals or {}).items()}
    torch.manual_seed(opts.seed)
    parent = None
    if opts.init:  # continue from a checkpoint (e.g. LM fine-tuning after Adam): its scalers too
        net, parent_meta = load(opts.init)
        parent = {"sha256": parent_meta.get("sha256"), "trained_on": (parent_meta.get("trained_on") or {}).get("config_sha256"),
                  "options": parent_meta.get("options")}
    else:
        net = InverseDynamicsNet()
        fit_scalers(net, ds)
    val = ds.load("val", seed=opts.seed, max_rows=EVAL_ROWS)
    test = ds.load("test", seed=opts.seed, max_rows=EVAL_ROWS)
    t0 = time.perf_counter()
    if opts.optimizer == "lm":
        train = ds.load("train", seed=opts.seed, stride=opts.stride, max_rows=opts.lm_samples)
        hist = train_lm(net, train, val, test, epochs=opts.epochs or 1000, progress=opts.progress,
                        time_limit_s=opts.time_limit_s)
    else:
        hist = train_adam(net, ds, epochs=opts.epochs or 20, batch_size=opts.batch_size, lr=opts.lr, seed=opts.seed,
                          val=val, test=test, stride=opts.stride, progress=opts.progress,
                          time_limit_s=opts.time_limit_s)
    seconds = time.perf_counter() - t0
    metrics = {"test": evaluate(net, *test)}
    for name, eds in extra.items():
        metrics[name] = evaluate(net, *eds.load(max_rows=EVAL_ROWS))
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    plot_curves(hist, out / "curves.png", title=f"Training ({opts.optimizer}), Fig 11")
    report = {
        "trained_on": ds.provenance() | {"coefficients": (ds.config or {}).get("coefficients")},
        "evaluated_on": {name: eds.config_sha256 for name, eds in extra.items()},
        "parent": parent,
        "package": package_provenance(),
        "options": asdict(opts),
        "history": asdict(hist),
        "train_seconds": seconds,
        "metrics": metrics,
    }
    save(net, out, report)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2), encoding="utf-8")
    return report


def evaluate_checkpoint(model: str | Path | None, stores: dict[str, str | Path], test: str | Path | None = None,
                        seed: int = 0, max_rows: int = EVAL_ROWS) -> dict:
    """Per-joint RMSE and NMSE of a checkpoint (``None``: the shipped one) on data sets.

    ``test``: a training store, scored on its test split (the split :func:`run_training` held
    out with the same ``seed``); ``stores``: whole data sets by name (held-out subjects, speeds,
    gait). At most ``max_rows`` rows of each, drawn at random (seeded).
    """
    from .network import load_pretrained

    net, meta = load_pretrained() if model is None else load(model)
    metrics: dict = {}
    if test is not None:
        metrics["test"] = evaluate(net, *open_dataset(test).load("test", seed=seed, max_rows=max_rows))
    for name, path in stores.items():
        metrics[name] = evaluate(net, *open_dataset(path).load(seed=seed, max_rows=max_rows))
    return {"model": str(model) if model is not None else "shipped", "sha256": meta.get("sha256"), "metrics": metrics}


def metrics_table(metrics: dict, key: str = "nmse") -> str:
    """A Markdown table of one metric (``nmse`` or ``rmse_nm``) per set and joint."""
    from .report import markdown_table

    names = list(next(iter(metrics.values()))[key]) if metrics else []
    rows = [[name, m["n"], *(m[key][j] for j in names)] for name, m in metrics.items()]
    return markdown_table(["set", "rows", *names], rows)

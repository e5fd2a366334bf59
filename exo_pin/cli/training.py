"""``exo-pin train``, ``exo-pin evaluate`` and ``exo-pin reproduce``: networks from stores, and their scores."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import ExoPinError
from .footprints import FILE, FOLDER, declare_outputs
from .options import add_network_option
from .types import count, count0, count1, family_stride, family_weight, layer_sizes, positive


def lm_samples(text: str) -> int:
    """``--lm-samples``: a whole number >= 10 (LM's fewest rows), refused by argparse naming the option."""
    return count(text, 10)


def train_options(args: argparse.Namespace):
    """``train``'s options as :class:`~exo_pin.training.run.TrainOptions`."""
    from ..training.run import TrainOptions

    return TrainOptions(optimizer=args.optimizer, epochs=args.epochs, lr=args.lr, batch_size=args.batch_size,
                        stride=args.stride, lm_samples=args.lm_samples, seed=args.seed, time_limit_s=args.time_limit,
                        progress=not args.no_progress, init=args.init, model=args.model, hidden=args.hidden,
                        scaler=args.scaler, loss=args.loss, family_weights=tuple(args.family_weight or ()),
                        family_strides=tuple(args.family_stride or ()),
                        lm_epochs=args.lm_epochs, lm_time_limit_s=args.lm_time_limit)


def named_stores(items: list[str] | None, option: str) -> dict[str, str]:
    """``NAME=STORE.zarr`` items, or a folder written by ``exo-pin evalsets`` (all its sets)."""
    from ..dataset.evalsets import read_index

    out = {}
    for item in items or []:
        name, sep, path = item.partition("=")
        if not sep and Path(item).is_dir() and (Path(item) / "sets.json").is_file():
            out.update(read_index(item))
            continue
        if not sep or not name or not path:
            raise ExoPinError(f"{option}: expected NAME=STORE.zarr or an `exo-pin evalsets` folder, got {item!r}")
        out[name] = path
    return out


def cmd_train(args: argparse.Namespace) -> int:
    """A checkpoint in ``--output``, resumed if interrupted; its metrics on stdout."""
    from ..training.run import run_training

    evals = named_stores(args.eval, "--eval")
    report = run_training(args.data, args.output, train_options(args), evals)
    print(json.dumps(report["metrics"], indent=1))
    print(f"wrote {args.output}/model.safetensors, model.json, curves.png", file=sys.stderr)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Per-joint NMSE and RMSE of a checkpoint, as Markdown tables (and ``--output`` JSON)."""
    from ..training.run import evaluate_checkpoint, metrics_table

    model = "paper" if args.network == "shipped" else args.network  # "shipped": the name before there were two
    result = evaluate_checkpoint(model, named_stores(args.eval, "--eval"), test=args.test, seed=args.seed,
                                 max_rows=args.max_rows, normaliser=args.normaliser)
    if not result["metrics"]:
        raise ExoPinError("evaluate: give --test STORE.zarr and/or --eval NAME=STORE.zarr")
    print(f"model {result['model']} (sha256 {result['sha256'][:12]}): normalised MSE per joint\n")
    print(metrics_table(result["metrics"], "nmse"))
    print("\nRMSE per joint, N m\n")
    print(metrics_table(result["metrics"], "rmse_nm"))
    if args.output:
        from ..util.writing import write_json

        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_json(out, result)  # to a temporary name, renamed into place
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """A shipped network's recipe end to end (:mod:`exo_pin.training.recipes`)."""
    from ..training.recipes import reproduce

    report = reproduce(args.name, args.work, args.output, workers=args.workers, progress=not args.no_progress)
    times = report["reproduce_seconds"]
    print(json.dumps(report["metrics"], indent=1))
    print(f"reproduce {args.name}: {times['total_s'] / 60:.1f} min (generate {times['generate_s'] / 60:.1f}, evalsets "
          f"{times['evalsets_s'] / 60:.1f}, train {times['train_s'] / 60:.1f})", file=sys.stderr)
    return 0


def register_train(sub) -> None:
    p = sub.add_parser("train", help="train the inverse-dynamics network on a data set",
                       description="Train the paper's 23-21-14-7-7 network, a wider MLP (Levenberg-Marquardt or Adam) "
                                   "or the Lagrangian-structured model (Adam) on a Zarr data set; resumes an interrupted "
                                   "run from its state in --output.")
    p.add_argument("--data", required=True, metavar="STORE.zarr")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--model", default="paper", choices=("paper", "wide", "lagrangian"),
                   help="paper: 23-21-14-7-7 (default); wide: a wider MLP (--hidden, default 128,128); lagrangian: "
                        "M = L L^T + armature and a potential from a softplus trunk over (sin q, cos q, subject), "
                        "torque by the Euler-Lagrange equation, learned eqs 41-43 friction (--hidden: its trunk, "
                        "default 64,64; Adam)")
    p.add_argument("--hidden", type=layer_sizes, metavar="N,N,...", help="hidden layer sizes (overrides --model's)")
    p.add_argument("--scaler", default="standard", choices=("standard", "minmax"),
                   help="input/output scaling inside the model: standard (per column mean/SD, default) or minmax "
                        "(MATLAB mapminmax, the paper's)")
    p.add_argument("--loss", default="nmse", choices=("nmse", "mse"),
                   help="nmse: each joint's squared error over its torque variance (default); mse: on scaled outputs "
                        "(the paper's)")
    p.add_argument("--family-weight", action="append", type=family_weight, metavar="FAMILY=W",
                   help="loss weight of a data family (paper, random, normative, walking, states); repeatable")
    p.add_argument("--family-stride", action="append", type=family_stride, metavar="FAMILY=N",
                   help="use every N-th row of a data family (per-family sampling); repeatable")
    p.add_argument("--optimizer", choices=("lm", "adam", "adam+lm"),
                   help="lm: the paper's (default for --model paper); adam: at scale (default for wide); "
                        "adam+lm: Adam, then LM fine-tuning")
    p.add_argument("--epochs", type=count1, help="epochs (default: lm 1000 with early stopping, adam 20)")
    p.add_argument("--lm-epochs", type=count1, help="LM epochs after Adam (adam+lm; default 1000, early stopping)")
    p.add_argument("--lm-time-limit", type=positive, metavar="S", help="stop LM after S seconds (adam+lm)")
    p.add_argument("--lr", type=positive, default=1e-2, help="Adam's peak learning rate")
    p.add_argument("--batch-size", type=count1, metavar="N",
                   help="Adam's minibatch rows (default 4096, or every training row where there are fewer)")
    p.add_argument("--stride", type=count1, default=1, metavar="N", help="use every N-th row (10: the paper's downsample)")
    p.add_argument("--lm-samples", type=lm_samples, default=20000, metavar="N",
                   help="training rows for LM, drawn from the training split (its J'J costs 973^2 per row)")
    p.add_argument("--seed", type=count0, default=0, help="seed of the 70/15/15 split and the initialisation")
    p.add_argument("--time-limit", type=positive, metavar="S", help="stop training (adam+lm: Adam) after S seconds")
    p.add_argument("--eval", action="append", metavar="NAME=STORE.zarr|DIR",
                   help="also evaluate on another data set, or on every set of an `exo-pin evalsets` folder; repeatable")
    p.add_argument("--init", metavar="MODEL_DIR", help="start from a checkpoint (e.g. LM fine-tuning after Adam)")
    p.add_argument("--no-progress", action="store_true")
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_train)


def register_evaluate(sub) -> None:
    p = sub.add_parser("evaluate", help="per-joint RMSE and NMSE of a trained network on data sets",
                       description="Score a checkpoint (default: the shipped network) on a training store's test "
                                   "split and on whole held-out stores; prints Markdown tables.")
    add_network_option(p, help="a shipped network ({shipped}; default {default}) or a checkpoint folder")
    p.add_argument("--test", metavar="STORE.zarr", help="a training store: score its test split (the one training held out)")
    p.add_argument("--eval", action="append", metavar="NAME=STORE.zarr|DIR",
                   help="a held-out store, scored whole, or every set of an `exo-pin evalsets` folder; repeatable")
    p.add_argument("--normaliser", metavar="STORE.zarr",
                   help="NMSE divides by the torque variance of this store's paper-grid test split (default: the one "
                        "recorded in the checkpoint)")
    p.add_argument("--seed", type=count0, default=0, help="seed of the split (as given to train) and of the row sample")
    p.add_argument("--max-rows", type=count1, default=200_000, metavar="N", help="rows scored per set, drawn at random")
    p.add_argument("--output", "-o", metavar="FILE.json", help="also write the metrics as JSON")
    declare_outputs(p, output=FILE)
    p.set_defaults(func=cmd_evaluate)


def register_reproduce(sub) -> None:
    from ..training.recipes import RECIPES

    p = sub.add_parser("reproduce", help="remake a shipped network from scratch: data, evaluation sets, training",
                       description="Run the recipe of a shipped network (exo_pin.training.recipes): generate its training store, "
                                   "the evaluation sets, and train it, in --work; every stage resumes after an interruption.")
    p.add_argument("name", choices=tuple(RECIPES), help="which shipped network")
    p.add_argument("--work", required=True, metavar="DIR", help="folder for the stores and the model (reused by both)")
    p.add_argument("--output", "-o", metavar="DIR", help="the model's folder (default WORK/model-NAME)")
    p.add_argument("--workers", type=count1, metavar="N")
    p.add_argument("--no-progress", action="store_true")
    declare_outputs(p, output=FOLDER, work=FOLDER)
    p.set_defaults(func=cmd_reproduce)


COMMANDS = {"train": register_train, "evaluate": register_evaluate, "reproduce": register_reproduce}
"""The commands of this module, by name, with the function that registers each."""

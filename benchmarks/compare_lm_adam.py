"""LM on the paper's downsampled set against Adam on the full set, in one run.

    python benchmarks/compare_lm_adam.py --data paper.zarr --budget 600

Both start from the same initialisation and scalers and get the same wall-time budget; both are
scored on the same test rows. LM sees a random subset of the tenfold-downsampled training split
(its J'J costs 973^2 per residual, so the whole 3.4 M-row downsample would take hours per epoch
here); Adam streams the full training split. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import copy
import time

import torch

from exo_pin.dataset import SPLITS, open_dataset, split_of
from exo_pin.networks.mlp import InverseDynamicsNet
from exo_pin.training.metrics import evaluate
from exo_pin.training.optimizers import fit_scalers, train_adam, train_lm
from exo_pin.util.report import markdown_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--budget", type=float, default=600.0, help="seconds per optimiser")
    ap.add_argument("--lm-samples", type=int, default=30_000)
    args = ap.parse_args()
    ds = open_dataset(args.data)
    torch.manual_seed(0)
    base = InverseDynamicsNet()
    fit_scalers(base, ds)
    val, test = ds.load("val", max_rows=100_000), ds.load("test", max_rows=100_000)
    rows = {}

    lm = copy.deepcopy(base)
    train = ds.load("train", stride=10, max_rows=args.lm_samples)
    t0 = time.perf_counter()
    train_lm(lm, train, val, test, epochs=100_000, progress=False, time_limit_s=args.budget)
    rows["LM, paper's downsample (subset)"] = (time.perf_counter() - t0, len(train[0]), lm.float())

    adam = copy.deepcopy(base)
    t0 = time.perf_counter()
    train_adam(adam, ds, epochs=1000, val=val, test=test, progress=False, time_limit_s=args.budget)
    rows["Adam, full set (streamed)"] = (time.perf_counter() - t0, int((split_of(ds.rows) == SPLITS["train"]).sum()), adam)

    table = []
    for name, (secs, n, net) in rows.items():
        nmse = evaluate(net, *test)["nmse"]
        table.append([name, f"{n:,}", round(secs), *nmse.values()])
    print(markdown_table(["optimiser", "training rows", "wall s", *(f"NMSE {j}" for j in range(1, 8))], table))

if __name__ == "__main__":
    main()

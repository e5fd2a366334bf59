"""How each shipped network was made: its data set, its evaluation sets and its training options.

``exo-pin reproduce NAME --work DIR`` runs a recipe end to end (on 2 cores, within 30 minutes
each; docs/results.md gives the measured wall times): ``generate`` the training store (resumed if
it is there), ``evalsets`` (the held-out sets), then ``train`` (resumed from its state after an
interruption) into ``DIR/model-NAME``. The shipped sidecars record the same configuration hash
and options (a test holds them equal), so a reproduction is the shipped model up to the
floating-point order of the machine's BLAS.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

from ..dataset.plan import GenerationConfig
from ..provenance import machine_info
from .run import TrainOptions

__all__ = ["Recipe", "RECIPES", "TRAINING_SET", "reproduce"]

TRAINING_SET = GenerationConfig.paper(normative_motions=40, gait_motions=20, states=2_000_000, downsample=10)
"""The three shipped networks' training store: Table 2's grid (1,100 runs), 40 normative and 20 random
gait motions per subject, 2,000,000 random states, at the paper's tenfold downsample:
``exo-pin generate --grid paper --gait normative:40 --gait random:20 --states 2000000 --downsample 10``."""

GENERATE_COMMAND = "exo-pin generate --grid paper --gait normative:40 --gait random:20 --states 2000000 --downsample 10"


@dataclass(frozen=True)
class Recipe:
    """A shipped network's data and training options, and the command line equivalent.

    Parameters
    ----------
    name : str
        The shipped network's name (:data:`~exo_pin.networks.checkpoint.SHIPPED`).
    data : GenerationConfig
        Its training store.
    options : TrainOptions
        Its training options.
    train_args : str
        The same options as ``exo-pin train`` arguments.
    """

    name: str
    data: GenerationConfig
    options: TrainOptions
    train_args: str

    def command(self) -> str:
        return f"exo-pin reproduce {self.name} --work DIR"


# The paper network's 973 weights cannot fit the random family's sprint-like torques (fifteen times the
# grid's) and the grid's small ones at once (measured: docs/results.md); it is trained to serve the
# paper's movements and walking, with the random family and the states sampled and weighted down.
RECIPES = {
    "paper": Recipe("paper", TRAINING_SET,
                    TrainOptions(model="paper", optimizer="adam+lm", epochs=40, lr=1e-2, batch_size=2048,
                                 lm_samples=40_000, lm_time_limit_s=600.0,
                                 family_weights=(("random", 0.02), ("states", 0.1)),
                                 family_strides=(("random", 10), ("states", 4)), progress=True),
                    "--model paper --optimizer adam+lm --epochs 40 --lr 1e-2 --batch-size 2048 --lm-samples 40000 "
                    "--lm-time-limit 600 --family-weight random=0.02 --family-weight states=0.1 "
                    "--family-stride random=10 --family-stride states=4"),
    "wide": Recipe("wide", TRAINING_SET,
                   TrainOptions(model="wide", optimizer="adam", epochs=100, lr=3e-3, batch_size=2048,
                                family_weights=(("random", 0.1), ("states", 0.5)), progress=True),
                   "--model wide --optimizer adam --epochs 100 --lr 3e-3 --batch-size 2048 --family-weight random=0.1 "
                   "--family-weight states=0.5"),
    # The Lagrangian model (beyond the paper): the wide recipe's data weighting with the random family
    # and the states strided as for the paper network. Its epochs cost 95-210 s here (the shared machine's
    # speed varied 2x within one run), so a 20-minute budget, over which the cosine schedule anneals, bounds
    # the training whatever the machine's speed (measured: 23.9 minutes in all); 16 epochs bound it on a fast one.
    "lagrangian": Recipe("lagrangian", TRAINING_SET,
                         TrainOptions(model="lagrangian", optimizer="adam", epochs=16, lr=3e-3, batch_size=2048,
                                      time_limit_s=1200.0, family_weights=(("random", 0.1), ("states", 0.5)),
                                      family_strides=(("random", 10), ("states", 4)), progress=True),
                         "--model lagrangian --optimizer adam --epochs 16 --time-limit 1200 --lr 3e-3 --batch-size 2048 "
                         "--family-weight random=0.1 --family-weight states=0.5 --family-stride random=10 "
                         "--family-stride states=4"),
}


def reproduce(name: str, work: str | Path, output: str | Path | None = None, workers: int | None = None,
              progress: bool = True) -> dict:
    """Run recipe ``name`` in ``work``: the training store, the evaluation sets, the training.

    Every stage resumes: a rerun after an interruption continues where it stopped.

    Parameters
    ----------
    name : str
        A key of :data:`RECIPES` (``paper``, ``wide``, ``lagrangian``).
    work : str or Path
        The working folder: ``train.zarr``, ``evalsets`` and, by default, ``model-NAME``.
    output : str or Path, optional
        The checkpoint folder instead of ``work/model-NAME``.
    workers : int, optional
        Local worker processes of the data stages (default: all cores).
    progress : bool, optional
        Show progress bars on stderr.

    Returns
    -------
    dict
        The training report (:func:`~exo_pin.training.run.run_training`) with the stages' wall
        times added (``reproduce_seconds``).

    Raises
    ------
    ExoPinError
        An unknown recipe, or a stage's bad input (e.g. a store of another configuration in ``work``).
    """
    from ..dataset.evalsets import build_evalsets
    from ..dataset.run import generate
    from ..errors import ExoPinError
    from .run import run_training

    if name not in RECIPES:
        raise ExoPinError(f"reproduce: expected one of {', '.join(RECIPES)}, got {name!r}")
    recipe = RECIPES[name]
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    out = Path(output) if output is not None else work / f"model-{name}"
    times = {}
    t0 = time.perf_counter()
    print(f"reproduce {name} [1/3]: {GENERATE_COMMAND} --output {work / 'train.zarr'}", flush=True)
    generate(recipe.data, work / "train.zarr", workers=workers, progress=progress)
    times["generate_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    print(f"reproduce {name} [2/3]: exo-pin evalsets --output {work / 'evalsets'}", flush=True)
    sets = build_evalsets(work / "evalsets", workers=workers, progress=progress)
    times["evalsets_s"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    print(f"reproduce {name} [3/3]: exo-pin train --data {work / 'train.zarr'} {recipe.train_args} "
          f"--eval {work / 'evalsets'} --output {out}", flush=True)
    report = run_training(work / "train.zarr", out, replace(recipe.options, progress=progress), sets)
    times["train_s"] = time.perf_counter() - t2
    times["total_s"] = time.perf_counter() - t0
    report["reproduce_seconds"] = times
    # The sidecar says how the model was made and how long each stage took (its tensors' hash is unchanged).
    sidecar = out / "model.json"
    meta = json.loads(sidecar.read_text(encoding="utf-8"))
    meta["reproduce"] = {"command": recipe.command(), "stages": [GENERATE_COMMAND, "exo-pin evalsets",
                         f"exo-pin train {recipe.train_args}"], "seconds": times, "machine": machine_info()}
    sidecar.write_text(json.dumps(meta, indent=2), encoding="utf-8")
    return report

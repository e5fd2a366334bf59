"""How each shipped network was made: its data set, its evaluation sets and its training options.

``exo-pin reproduce NAME --work DIR`` runs a recipe end to end (on 2 cores, within 30 minutes
each; docs/results.md gives the measured wall times): ``generate`` the training store (resumed if
it is there), ``evalsets`` (the held-out sets), then ``train`` (resumed from its state after an
interruption) into ``DIR/model-NAME``. The shipped sidecars record the same configuration hash
and options (a test holds them equal), so a reproduction is the shipped model up to the
floating-point order of the machine's BLAS.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

from ..dataset.plan import GenerationConfig
from ..errors import ExoPinError
from ..util.provenance import machine_info
from ..util.reading import read_json
from ..util.writing import write_json
from .checks import STATE_FILES, check_states
from .run import TrainOptions

__all__ = ["Recipe", "RECIPES", "TRAINING_SET", "reproduce", "check_stages"]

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

    Every stage's outputs are checked before the first stage starts (:func:`check_stages`), so a bad
    folder for the training is refused in a second, not after hours of generation. Every stage
    resumes: a rerun after an interruption continues where it stopped, and nothing is ever deleted
    (the stores are made before their stage runs, so an interrupted generation keeps them).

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
    from ..dataset.evalsets import build_evalsets, evalset_configs
    from ..dataset.run import generate
    from .run import run_training

    recipe, work, out = check_stages(name, work, output, workers)
    work.mkdir(parents=True, exist_ok=True)
    times = {}
    t0 = time.perf_counter()
    print(f"reproduce {name} [1/3]: {GENERATE_COMMAND} --output {work / 'train.zarr'}", flush=True)
    _made_before(work / "train.zarr", recipe.data)
    generate(recipe.data, work / "train.zarr", workers=workers, progress=progress)
    times["generate_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    print(f"reproduce {name} [2/3]: exo-pin evalsets --output {work / 'evalsets'}", flush=True)
    for set_name, config in evalset_configs().items():
        _made_before(work / "evalsets" / f"{set_name}.zarr", config)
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
    meta = read_json(sidecar, "--output")
    meta["reproduce"] = {"command": recipe.command(), "stages": [GENERATE_COMMAND, "exo-pin evalsets",
                         f"exo-pin train {recipe.train_args}"], "seconds": times, "machine": machine_info()}
    write_json(sidecar, meta)
    return report


def check_stages(name: str, work: str | Path, output: str | Path | None = None,
                 workers: int | None = None) -> tuple[Recipe, Path, Path]:
    """Check the outputs of every stage of recipe ``name`` before any work, and change nothing.

    The training store and each evaluation set must be a store of the recipe's configuration (it is
    resumed) or a place for a new one, and fit the machine (the data stages' own checks:
    :func:`~exo_pin.dataset.store.check_target`, :func:`~exo_pin.dataset.evalsets.check_evalsets`,
    :func:`~exo_pin.dataset.estimate.check_fits`); the checkpoint folder must be a folder that can be
    written, holding no state of another training run (:func:`~exo_pin.training.checks.check_states`).

    Parameters
    ----------
    name : str
        A key of :data:`RECIPES`.
    work : str or Path
        The working folder.
    output : str or Path, optional
        The checkpoint folder (default ``work/model-NAME``).
    workers : int, optional
        The data stages' worker processes (their memory is part of the check).

    Returns
    -------
    tuple
        (the recipe, ``work`` and the checkpoint folder as paths).

    Raises
    ------
    ExoPinError
        An unknown recipe (``reproduce``), a stage's folder that cannot be used (``--work`` or
        ``--output``), or a data set that cannot fit the machine (:class:`~exo_pin.errors.ResourceError`).
    """
    from ..dataset.estimate import check_fits
    from ..dataset.evalsets import check_evalsets, evalset_configs
    from ..dataset.run import cores
    from ..dataset.store import check_target
    from .checks import data_identity, run_identity

    if name not in RECIPES:
        raise ExoPinError(f"reproduce: expected one of {', '.join(RECIPES)}, got {name!r}")
    recipe, work = RECIPES[name], Path(work)
    out = Path(output) if output is not None else work / f"model-{name}"
    where = "--output" if output is not None else f"--output (default {work}/model-{name})"
    if work.exists() and not work.is_dir():
        raise ExoPinError(f"--work: {work} exists and is not a folder", option="--work")
    check_fits(recipe.data, workers or cores(), work / "train.zarr")  # each stage's own checks, all before any work
    check_target(work / "train.zarr", recipe.data, "--work")
    check_evalsets(work / "evalsets", evalset_configs(), workers)
    _check_writable(out, where)
    if any((out / f).is_file() for f in STATE_FILES.values()):  # a training that resumes: of this recipe?
        from ..dataset.plan import make_plan

        data = data_identity(recipe.data.hash(), make_plan(recipe.data).n_rows)
        check_states(out, run_identity(recipe.options, recipe.options.resolved_optimizer, data, None), work / "train.zarr")
    return recipe, work, out


def _check_writable(folder: Path, option: str) -> None:
    """``folder`` is one, or can become one: its nearest existing ancestor is a folder we may write in."""
    if folder.exists() and not folder.is_dir():
        raise ExoPinError(f"{option}: {folder} exists and is not a folder", option="--output")
    here = folder
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir() or not os.access(here, os.W_OK | os.X_OK):
        raise ExoPinError(f"{option}: cannot write into {folder} ({here} is not a folder this user may write in)",
                          option="--output")


def _made_before(path: Path, config: GenerationConfig) -> None:
    """Create a stage's store before its stage runs, so that the stage resumes it: a generation that
    is interrupted before its first task finished then keeps the store (reproduce never deletes work)."""
    from ..dataset.plan import make_plan
    from ..dataset.store import create_store, is_store

    if not is_store(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        create_store(path, config, make_plan(config))

"""The shipped networks' recipes: the README's commands are the recipe, and the shipped sidecars came from it."""

from __future__ import annotations

import json
import shlex
from dataclasses import replace

import pytest

from exo_pin.cli import build_parser, generation_config, train_options
from exo_pin.networks.checkpoint import PRETRAINED_DIR
from exo_pin.training.recipes import GENERATE_COMMAND, RECIPES, TRAINING_SET
from exo_pin.training.run import TrainOptions


def test_generate_command_is_the_training_set():
    args = build_parser().parse_args(shlex.split(GENERATE_COMMAND)[1:] + ["--output", "x.zarr"])
    assert generation_config(args) == TRAINING_SET
    assert generation_config(args).hash() == TRAINING_SET.hash()


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_train_arguments_are_the_recipe(name):
    recipe = RECIPES[name]
    args = build_parser().parse_args(["train", "--data", "x.zarr", "--output", "m", *shlex.split(recipe.train_args)])
    assert replace(train_options(args), progress=True) == recipe.options


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_shipped_network_came_from_its_recipe(name):
    """Its sidecar names the recipe's data set (configuration hash) and options, and the reproduce command."""
    path = PRETRAINED_DIR / name / "model.json"
    meta = json.loads(path.read_text())
    recipe = RECIPES[name]
    assert meta["trained_on"]["config_sha256"] == recipe.data.hash()
    opts = {k: v for k, v in meta["options"].items() if k != "progress"}
    want = json.loads(json.dumps({k: v for k, v in vars(recipe.options).items() if k != "progress"}))
    want["optimizer"] = recipe.options.resolved_optimizer
    default = json.loads(json.dumps(vars(TrainOptions())))
    for key in set(want) - set(opts):  # options added after the model was trained: at their defaults in the recipe
        assert want.pop(key) == default[key], key
    assert opts == want
    assert meta["reproduce"]["command"] == recipe.command()
    assert meta["reproduce"]["seconds"]["train_s"] < 30 * 60


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_reproduce_offers_every_recipe(name):
    assert build_parser().parse_args(["reproduce", name, "--work", "w"]).name == name


# --- reproduce never deletes work, and checks every stage before the first ---------------------------------

def _tiny_recipe(monkeypatch):
    """The paper recipe on a tiny store, with one tiny evaluation set."""
    from exo_pin.dataset import GenerationConfig, evalsets
    from exo_pin.training import recipes

    data = GenerationConfig(modes=(), gait_motions=1, gait_duration_s=0.5, heights_in=(70.0,), weights_lb=(170.0,),
                            labels="ideal", downsample=2)
    opts = TrainOptions(model="paper", optimizer="adam", epochs=2, batch_size=32, hidden=(6,), progress=False)
    monkeypatch.setitem(recipes.RECIPES, "paper", recipes.Recipe("paper", data, opts, "--optimizer adam"))
    walk = GenerationConfig(modes=(), walking=("fast",), walking_duration_s=0.3, subject_pairs=((65.0, 195.0),),
                            labels="ideal", downsample=5)
    monkeypatch.setattr(evalsets, "evalset_configs", lambda *a, **k: {"walking_fast": walk})


def test_an_interrupted_reproduce_keeps_its_store_and_the_same_command_finishes(tmp_path, monkeypatch):
    """Stopped before its first task is written, the store stays (made before the stage ran); the rerun resumes
    every stage and writes the model with its record."""
    from exo_pin.dataset import is_store, open_dataset
    from exo_pin.dataset import run as dataset_run
    from exo_pin.networks.checkpoint import resolve
    from exo_pin.training.recipes import reproduce

    _tiny_recipe(monkeypatch)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(dataset_run, "write_task", interrupted)
        with pytest.raises(KeyboardInterrupt):
            reproduce("paper", tmp_path / "w", workers=1, progress=False)
    assert is_store(tmp_path / "w" / "train.zarr") and len(open_dataset(tmp_path / "w" / "train.zarr")) == 0
    report = reproduce("paper", tmp_path / "w", workers=1, progress=False)
    meta = resolve(tmp_path / "w" / "model-paper").metadata
    assert meta["reproduce"]["command"] == "exo-pin reproduce paper --work DIR" and set(report["metrics"]) == {"test",
                                                                                                             "walking_fast"}
    assert [p.name for p in (tmp_path / "w" / "model-paper").glob(".*")] == []


def _tree(root):
    import hashlib

    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for p in sorted(root.rglob("*"))}


@pytest.mark.parametrize(("plant", "needle"), [
    ("evalsets/walking_fast.zarr/notes.txt", "walking_fast.zarr is a folder with files in it"),
    ("model-paper", "--output (default {w}/model-paper): {w}/model-paper exists and is not a folder"),
    ("train.zarr/notes.txt", "--work: {w}/train.zarr is a folder with files in it"),
])
def test_reproduce_refuses_a_bad_folder_for_any_stage_before_the_first(tmp_path, monkeypatch, plant, needle):
    from exo_pin.errors import ExoPinError
    from exo_pin.training.recipes import reproduce

    _tiny_recipe(monkeypatch)
    w = tmp_path / "w"
    (w / plant).parent.mkdir(parents=True, exist_ok=True)
    (w / plant).write_text("someone's file")
    before = _tree(w)
    with pytest.raises(ExoPinError) as info:
        reproduce("paper", w, workers=1, progress=False)
    assert needle.format(w=w) in str(info.value), str(info.value)
    assert _tree(w) == before  # nothing made, nothing removed


def test_reproduce_refuses_a_training_state_of_other_options_before_generating(tmp_path, monkeypatch):
    from exo_pin.dataset.plan import make_plan
    from exo_pin.errors import ExoPinError
    from exo_pin.training import recipes
    from exo_pin.training.checks import data_identity, run_identity
    from exo_pin.training.history import _save_state

    _tiny_recipe(monkeypatch)
    recipe = recipes.RECIPES["paper"]
    w = tmp_path / "w"
    other = replace(recipe.options, lr=0.5)
    ident = run_identity(other, "adam", data_identity(recipe.data.hash(), make_plan(recipe.data).n_rows), None)
    _save_state(w / "model-paper" / "train_state_adam.pt", {"kind": "adam", "identity": ident})
    before = _tree(w)
    with pytest.raises(ExoPinError, match=r"^--lr: the checkpoint in .*model-paper was trained with --lr 0.5; this run "
                                          r"asks for --lr 0.01"):
        recipes.reproduce("paper", w, workers=1, progress=False)
    assert _tree(w) == before and not (w / "train.zarr").exists()

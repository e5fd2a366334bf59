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

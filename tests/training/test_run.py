"""A training run (exo_pin.training.run): its options, the provenance a checkpoint records (data set,
parent, package), and the metrics table."""

from __future__ import annotations

import json

import pytest

from exo_pin.errors import ExoPinError
from exo_pin.training.run import TrainOptions, metrics_table


def test_the_shipped_model_says_what_it_was_trained_from():
    """Reproducible provenance: the data set's configuration hash, the parent's hash (the paper-grid network's
    lineage; the shipped paper and wide networks: tests/training/test_recipes.py)."""
    from exo_pin.dataset import GenerationConfig
    from exo_pin.networks.checkpoint import PRETRAINED_DIR, load

    _, meta = load(PRETRAINED_DIR / "paper-grid")
    assert meta["trained_on"]["config_sha256"] == GenerationConfig.paper().hash()
    assert "/tmp" not in json.dumps(meta["trained_on"])
    assert len(meta["parent"]["sha256"]) == 64 and meta["parent"]["lineage"][-1]["sha256"] == meta["sha256"]


def test_a_trained_model_records_its_data_parent_and_package(tmp_path):
    from exo_pin.dataset import GenerationConfig, generate, open_dataset
    from exo_pin.training.run import TrainOptions, run_training

    cfg = GenerationConfig(modes=(), gait_motions=1, gait_duration_s=0.5, heights_in=(70.0,), weights_lb=(170.0,),
                           labels="ideal")
    generate(cfg, tmp_path / "d.zarr", workers=1, progress=False)
    first = run_training(tmp_path / "d.zarr", tmp_path / "a", TrainOptions(optimizer="adam", epochs=1, progress=False))
    assert first["trained_on"]["config_sha256"] == cfg.hash() == open_dataset(tmp_path / "d.zarr").config_sha256
    assert first["parent"] is None and first["package"]["version"]
    second = run_training(tmp_path / "d.zarr", tmp_path / "b",
                          TrainOptions(optimizer="lm", epochs=1, lm_samples=200, init=str(tmp_path / "a"), progress=False))
    parent = json.loads((tmp_path / "a" / "model.json").read_text())
    assert second["parent"]["sha256"] == parent["sha256"]


@pytest.mark.parametrize(("options", "pattern", "option"), [
    ({"optimizer": "sgd"}, r"^optimizer: expected one of lm, adam, adam\+lm, got 'sgd'$", "optimizer"),
    ({"model": "huge"}, r"^model: expected one of paper, wide, lagrangian, got 'huge'$", "model"),
    ({"hidden": ()}, r"^hidden: expected positive whole layer sizes, got \(\)$", "hidden"),
    ({"hidden": (3, 0)}, r"^hidden: expected positive whole layer sizes, got \(3, 0\)$", "hidden"),
    ({"scaler": "robust"}, r"^scaler: expected one of standard, minmax, got 'robust'$", "scaler"),
    ({"loss": "mae"}, r"^loss: expected nmse or mse, got 'mae'$", "loss"),
    ({"family_weights": (("paper", -1.0),)}, r"family weight: .* and W >= 0, got paper=-1.0$", None),
    ({"family_weights": (("zoo", 1.0),)}, r"family weight: expected FAMILY=W with FAMILY one of paper, random", None),
    ({"family_strides": (("random", 0),)}, r"family stride: .* N a whole number >= 1, got random=0$", None),
    ({"epochs": 0}, "epochs, stride, lm_samples, batch_size: out of range", None),
    ({"stride": 0}, "out of range", None),
    ({"lm_samples": 9}, "out of range", None),
    ({"batch_size": 0}, "out of range", None),
])
def test_bad_options_are_refused_naming_the_option(options, pattern, option):
    with pytest.raises(ExoPinError, match=pattern) as info:
        TrainOptions(**options)
    assert info.value.option == option


def test_the_architecture_and_the_default_optimizer():
    """LM by default only for the paper's architecture (as the paper); Adam for wider MLPs and the Lagrangian model."""
    assert TrainOptions().architecture == (21, 14, 7) and TrainOptions().resolved_optimizer == "lm"
    assert TrainOptions(model="wide").architecture == (128, 128) and TrainOptions(model="wide").resolved_optimizer == "adam"
    assert TrainOptions(model="lagrangian").resolved_optimizer == "adam"
    assert TrainOptions(hidden=(10,)).architecture == (10,) and TrainOptions(hidden=(10,)).resolved_optimizer == "adam"
    assert TrainOptions(hidden=(21, 14, 7)).resolved_optimizer == "lm"
    assert TrainOptions(model="wide", optimizer="adam+lm").resolved_optimizer == "adam+lm"  # given: kept
    TrainOptions(family_weights=(("walking", 0.0),), family_strides=(("states", 3),))  # valid: accepted


def test_metrics_table_has_a_row_per_set_and_a_column_per_joint():
    metrics = {"test": {"n": 10, "nmse": {"tau1": 0.5, "tau2": 0.25}, "rmse_nm": {"tau1": 1.0, "tau2": 2.0}},
               "walk": {"n": 3, "nmse": {"tau1": 0.125, "tau2": 1e-5}, "rmse_nm": {"tau1": 3.0, "tau2": 4.0}}}
    assert metrics_table(metrics).splitlines() == ["| set | rows | tau1 | tau2 |", "|---|---|---|---|",
                                                   "| test | 10 | 0.5 | 0.25 |", "| walk | 3 | 0.125 | 1e-05 |"]
    assert metrics_table(metrics, "rmse_nm").splitlines()[3] == "| walk | 3 | 3 | 4 |"
    assert metrics_table({}) == "| set | rows |\n|---|---|"

"""A training run (exo_pin.training.run): its options, the provenance a checkpoint records (data set,
parent, package), and the metrics table."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from exo_pin.errors import ExoPinError
from exo_pin.training.run import TrainOptions, metrics_table


def test_the_shipped_model_says_what_it_was_trained_from():
    """Reproducible provenance: the data set's configuration hash, the parent's hash (the paper-grid network's
    lineage; the shipped paper and wide networks: tests/training/test_recipes.py)."""
    from exo_pin.dataset import GenerationConfig
    from exo_pin.networks.checkpoint import PRETRAINED_DIR, resolve

    meta = resolve(PRETRAINED_DIR / "paper-grid").metadata
    assert meta["trained_on"]["config_sha256"] == GenerationConfig.paper().hash()
    assert "/tmp" not in json.dumps(meta["trained_on"])
    assert len(meta["parent"]["sha256"]) == 64 and meta["parent"]["lineage"][-1]["sha256"] == meta["sha256"]


def test_a_trained_model_records_its_data_parent_and_package(tmp_path):
    from exo_pin.dataset import GenerationConfig, generate, open_dataset
    from exo_pin.training.run import TrainOptions, run_training

    cfg = GenerationConfig(modes=(), gait_motions=1, gait_duration_s=0.5, heights_in=(70.0,), weights_lb=(170.0,),
                           labels="ideal")
    generate(cfg, tmp_path / "d.zarr", workers=1, progress=False)
    first = run_training(tmp_path / "d.zarr", tmp_path / "a", TrainOptions(optimizer="adam", epochs=1, batch_size=64,
                                                                   progress=False))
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
    ({"epochs": 0}, r"^epochs: expected a whole number >= 1, got 0$", "epochs"),
    ({"lm_epochs": 0}, r"^lm_epochs: expected a whole number >= 1, got 0$", "lm_epochs"),
    ({"stride": 0}, r"^stride: expected a whole number >= 1, got 0$", "stride"),
    ({"lm_samples": 9}, r"^lm_samples: expected a whole number >= 10, got 9$", "lm_samples"),
    ({"batch_size": 0}, r"^batch_size: expected a whole number >= 1, got 0$", "batch_size"),
    ({"lr": float("inf")}, r"^lr: expected a positive finite number, got inf$", "lr"),
    ({"time_limit_s": 0.0}, r"^time_limit_s: expected a positive finite number, got 0.0$", "time_limit_s"),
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


# --- what cannot train: refused before any work, or stopped with its last finite state ---------------------

ADAM = TrainOptions(optimizer="adam", epochs=3, batch_size=64, hidden=(6,), progress=False)


def _files(folder):
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


def test_a_loss_that_turns_non_finite_stops_and_keeps_the_last_finite_state(tiny_store, tmp_path, monkeypatch):
    """Epoch 2 diverges (its weights poisoned after epoch 1's state is saved): TrainingDiverged, epoch 1's
    finite state kept, no network written."""
    from exo_pin.errors import TrainingDiverged
    from exo_pin.training import optimizers
    from exo_pin.training.history import read_state
    from exo_pin.training.run import run_training

    real = optimizers._save_state

    def poisoned(path, state):
        real(path, state)
        if state["epoch"] == 1:
            state["net"]["layers.0.weight"].fill_(float("inf"))  # the live network's tensor

    monkeypatch.setattr(optimizers, "_save_state", poisoned)
    out = tmp_path / "m"
    with pytest.raises(TrainingDiverged, match=r"^training diverged: the training loss is nan after epoch 2; the state of "
                                               r"epoch 1, the last finite one, is kept in .*train_state_adam.pt; a lower "
                                               r"--lr than 0.01 may help$"):
        run_training(tiny_store, out, ADAM)
    assert _files(out) == ["train_state_adam.pt"]
    state = read_state(out / "train_state_adam.pt")
    assert state["epoch"] == 1 and all(bool(t.isfinite().all()) for t in state["net"].values() if t.is_floating_point())


def test_a_learning_rate_that_diverges_at_once_saves_nothing(tiny_store, tmp_path):
    from exo_pin.errors import TrainingDiverged
    from exo_pin.training.run import run_training

    with pytest.raises(TrainingDiverged, match=r"after epoch 1; nothing was saved; a lower --lr than 1e\+30 may help$"):
        run_training(tiny_store, tmp_path / "m", replace(ADAM, lr=1e30))
    assert _files(tmp_path / "m") == []


def test_a_time_limit_that_allows_no_epoch_is_refused_and_saves_nothing(tiny_store, tmp_path):
    from exo_pin.training.run import run_training

    with pytest.raises(ExoPinError, match=r"^--time-limit: 1e-06 s passed before Adam's first epoch ended \(1 of 1 blocks, "
                                          r"511 rows\); nothing was saved") as info:
        run_training(tiny_store, tmp_path / "m", replace(ADAM, time_limit_s=1e-6))
    assert info.value.option == "--time-limit" and _files(tmp_path / "m") == []


def test_an_init_with_another_architecture_is_refused_before_any_work(tiny_store, tmp_path):
    from exo_pin.training.run import run_training

    run_training(tiny_store, tmp_path / "a", replace(ADAM, epochs=1))
    with pytest.raises(ExoPinError, match=r"^--hidden: --init .* is a mlp network with hidden layers 6; --hidden 5 cannot "
                                          "reshape it") as info:
        run_training(tiny_store, tmp_path / "b", replace(ADAM, init=str(tmp_path / "a"), hidden=(5,)))
    assert info.value.option == "--hidden" and _files(tmp_path / "b") == []
    done = run_training(tiny_store, tmp_path / "c", replace(ADAM, epochs=1, init=str(tmp_path / "a")))  # --hidden 6: honoured
    parent = json.loads((tmp_path / "a" / "model.json").read_text())
    assert tuple(done["options"]["hidden"]) == (6,) and done["parent"]["sha256"] == parent["sha256"]


# --- resume: any interruption, then the same command, gives the uninterrupted run's bytes ------------------

class _Stop(BaseException):
    """An injected kill (not an Exception: nothing may catch it and go on)."""


RESUMED = {
    "adam": replace(ADAM, family_weights=(("random", 0.5),)),
    "lm": TrainOptions(optimizer="lm", epochs=3, lm_samples=150, hidden=(6,), progress=False),
    "adam+lm": TrainOptions(optimizer="adam+lm", epochs=2, lm_epochs=2, batch_size=64, lm_samples=150, hidden=(6,),
                            progress=False),
}


def _fingerprint(out):
    """The weights' bytes (their sha256, and the sidecar's record of it) and the loss history."""
    import hashlib

    meta = json.loads((out / "model.json").read_text())
    hist = meta["history"]
    return (hashlib.sha256((out / "model.safetensors").read_bytes()).hexdigest(), meta["sha256"],
            hist["train"], hist["val"], hist["test"], hist["stop_reason"])


@pytest.fixture(scope="module")
def uninterrupted(tiny_store, tmp_path_factory):
    from exo_pin.training.run import run_training

    done = {}

    def get(optimizer):
        if optimizer not in done:
            out = tmp_path_factory.mktemp("whole") / optimizer
            run_training(tiny_store, out, RESUMED[optimizer])
            done[optimizer] = _fingerprint(out)
        return done[optimizer]

    return get


def _interruption(kind: str, n: int):
    """A context in which the n-th call of a kind of moment raises :class:`_Stop`: ``save`` (after a state is
    written), ``step`` (as an Adam block or an LM step starts) or ``rename`` (a file written, not yet in place)."""
    import contextlib
    from unittest import mock

    from exo_pin.training import optimizers
    from exo_pin.util import writing

    calls = {"n": 0}

    def hit():
        calls["n"] += 1
        if calls["n"] == n:
            raise _Stop

    def after(real):
        return lambda *a, **k: (real(*a, **k), hit())[0]

    def before(real):
        return lambda *a, **k: (hit(), real(*a, **k))[1]

    stack = contextlib.ExitStack()
    if kind == "save":
        stack.enter_context(mock.patch.object(optimizers, "_save_state", after(optimizers._save_state)))
    elif kind == "step":
        stack.enter_context(mock.patch.object(optimizers, "_adam_block", before(optimizers._adam_block)))
        real_step = optimizers._LeastSquares.damped_step
        stack.enter_context(mock.patch.object(optimizers._LeastSquares, "damped_step",
                                              lambda self, *a: (hit(), real_step(self, *a))[1]))
    else:
        stack.enter_context(mock.patch.object(writing.os, "replace", before(writing.os.replace)))
    return stack


@settings(max_examples=5, deadline=None)
@example(point=("save", 1))  # always: after the first epoch's state, and inside the second epoch
@example(point=("step", 2))
@given(point=st.tuples(st.sampled_from(["save", "step", "rename"]), st.integers(1, 8)))
@pytest.mark.parametrize("optimizer", sorted(RESUMED))
def test_any_interruption_then_the_same_command_gives_the_same_bytes(tiny_store, uninterrupted, optimizer, point):
    """Killed at any point (after epoch k's state, inside an epoch, between a file's write and its rename; or
    not at all: a finished run rerun), the same call resumes and ends with the uninterrupted run's weights
    and loss history, to the bit; an interruption leaves no temporary file."""
    import tempfile
    from pathlib import Path

    from exo_pin.training.run import run_training

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "m"
        with _interruption(*point):
            try:
                run_training(tiny_store, out, RESUMED[optimizer])
            except _Stop:
                pass
        assert [p.name for p in out.glob(".*")] == []  # nothing half-written
        run_training(tiny_store, out, RESUMED[optimizer])
        assert _fingerprint(out) == uninterrupted(optimizer)


def test_a_store_with_no_finished_run_is_refused_for_training_and_scoring(tiny_store, tmp_path):
    """A store whose generation never finished a run: nothing to train on or score (one line each, no NaN table)."""
    from exo_pin.dataset import GenerationConfig, make_plan
    from exo_pin.dataset.store import create_store
    from exo_pin.training.run import evaluate_checkpoint, run_training

    cfg = GenerationConfig(modes=(), gait_motions=1, gait_duration_s=0.5, heights_in=(70.0,), weights_lb=(170.0,))
    empty = tmp_path / "empty.zarr"
    create_store(empty, cfg, make_plan(cfg))
    with pytest.raises(ExoPinError, match=r"^--data: .*empty.zarr holds no finished runs$"):
        run_training(empty, tmp_path / "m", ADAM)
    with pytest.raises(ExoPinError, match=r"^--eval: walk=.*empty.zarr holds no finished runs to evaluate on$"):
        run_training(tiny_store, tmp_path / "m", ADAM, evals={"walk": empty})
    assert _files(tmp_path / "m") == []
    with pytest.raises(ExoPinError, match=r"^--eval: walk=.*empty.zarr holds no finished runs to evaluate on$"):
        evaluate_checkpoint("paper", {"walk": empty})
    with pytest.raises(ExoPinError, match=r"^--test: .*empty.zarr has no rows in its test split$"):
        evaluate_checkpoint("paper", {}, test=empty)
    assert evaluate_checkpoint("paper", {"tiny": tiny_store})["metrics"]["tiny"]["n"] == 730

"""What training checks before any work (exo_pin.training.checks): a run's identity and a state of
another run refused naming the option, an --init network held to the architecture options, and the
training rows the options leave."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from exo_pin.dataset import open_dataset
from exo_pin.errors import ExoPinError
from exo_pin.training.checks import (
    ADAM_BATCH,
    STATE_FILES,
    adam_batch,
    check_init,
    check_rows,
    check_states,
    data_identity,
    run_identity,
    split_notes,
    training_rows,
)
from exo_pin.training.history import _save_state
from exo_pin.training.run import TrainOptions

DATA = data_identity("ab" * 32, 730)
BASE = TrainOptions(optimizer="adam", epochs=3, batch_size=64, hidden=(6,), loss="mse", progress=False)


def test_the_identity_holds_the_options_that_shape_the_weights_and_only_those():
    adam, lm = run_identity(BASE, "adam", DATA, None), run_identity(BASE, "lm", DATA, None)
    both = run_identity(BASE, "adam+lm", DATA, "cd" * 32)
    assert {"--lr", "--batch-size", "--epochs", "--time-limit"} <= set(adam) and "--lm-samples" not in adam
    assert "--lr" not in lm and "--batch-size" not in lm and lm["--lm-samples"] == 20_000 and lm["--epochs"] == 3
    assert both["--lm-epochs"] == 1000 and both["--init"] == "cd" * 32 and both["--data"] == DATA
    assert run_identity(replace(BASE, progress=True), "adam", DATA, None) == adam  # shapes no weight
    for change in ({"lr": 1.0}, {"seed": 1}, {"stride": 2}, {"scaler": "minmax"}, {"loss": "nmse"}, {"hidden": (5,)},
                   {"family_weights": (("paper", 0.5),)}, {"family_strides": (("random", 2),)}, {"epochs": 4}):
        assert run_identity(replace(BASE, **change), "adam", DATA, None) != adam, change
    assert run_identity(BASE, "adam", data_identity("ab" * 32, 731), None) != adam  # the store grew


def _state(folder, opts, optimizer="adam", data=DATA, kind="adam"):
    folder.mkdir(exist_ok=True)
    path = folder / STATE_FILES[kind]
    _save_state(path, {"kind": kind, "epoch": 1, "identity": run_identity(opts, optimizer, data, None)})
    return path


@pytest.mark.parametrize(("change", "message"), [
    ({"loss": "nmse"}, "--loss: the checkpoint in {out} was trained with --loss mse; this run asks for --loss nmse "
                       "(remove {state} to start again, or choose another --output)"),
    ({"hidden": (8, 8)}, "--hidden: the checkpoint in {out} was trained with --hidden 6; this run asks for --hidden 8,8"),
    ({"family_weights": (("random", 0.0),)}, "--family-weight: the checkpoint in {out} was trained with no --family-weight; "
                                             "this run asks for --family-weight random=0"),
    ({"scaler": "minmax"}, "--scaler: the checkpoint in {out} was trained with --scaler standard"),
    ({"lr": 0.5}, "--lr: the checkpoint in {out} was trained with --lr 0.01; this run asks for --lr 0.5"),
    ({"time_limit_s": 60.0}, "--time-limit: the checkpoint in {out} was trained with no --time-limit; this run asks for "
                             "--time-limit 60"),
])
def test_a_state_of_other_options_is_refused_naming_the_option(tmp_path, change, message):
    out = tmp_path / "m"
    state = _state(out, BASE)
    before = state.read_bytes()
    opts = replace(BASE, **change)
    with pytest.raises(ExoPinError) as info:
        check_states(out, run_identity(opts, "adam", DATA, None), "d.zarr")
    assert str(info.value).startswith(message.format(out=out, state=state)), str(info.value)
    assert info.value.option == message.split(":")[0]
    assert state.read_bytes() == before  # refused, never overwritten
    assert check_states(out, run_identity(BASE, "adam", DATA, None)) == [state]  # the same run: resumed


def test_another_store_or_optimizer_is_refused_too(tmp_path):
    out = tmp_path / "m"
    _state(out, BASE)
    with pytest.raises(ExoPinError, match=r"^--data: the checkpoint in .* was trained on another data set \(configuration "
                                          r"abababababab, 730 rows\); d.zarr is configuration abababababab with 731 rows"):
        check_states(out, run_identity(BASE, "adam", data_identity("ab" * 32, 731), None), "d.zarr")
    with pytest.raises(ExoPinError, match="^--optimizer: .* trained with --optimizer adam; this run asks for --optimizer lm"):
        check_states(out, run_identity(BASE, "lm", DATA, None))
    with pytest.raises(ExoPinError, match="^--init: .* trained with no --init; this run asks for --init of the network "
                                          "with tensors sha256 cdcdcdcdcdcd"):
        check_states(out, run_identity(BASE, "adam", DATA, "cd" * 32))
    _state(out, BASE, "lm", kind="lm")  # a state of each optimiser: both must be of this run
    with pytest.raises(ExoPinError, match="remove .*train_state_adam.pt and .*train_state_lm.pt to start again"):
        check_states(out, run_identity(BASE, "adam", DATA, None))


def test_a_state_that_records_no_identity_or_is_no_state_is_refused(tmp_path):
    out = tmp_path / "m"
    out.mkdir()
    _save_state(out / STATE_FILES["lm"], {"kind": "lm", "epoch": 3})  # an exo_pin before identities
    with pytest.raises(ExoPinError, match=r"^--output: .*train_state_lm.pt was written by an exo_pin that did not record "
                                          "the options of its run") as info:
        check_states(out, run_identity(BASE, "lm", DATA, None))
    assert info.value.option == "--output" and info.value.file == str(out / STATE_FILES["lm"])
    (out / STATE_FILES["lm"]).write_bytes(b"\x00" * 64)
    with pytest.raises(ExoPinError, match="is not a training state exo_pin can read"):
        check_states(out, run_identity(BASE, "lm", DATA, None))
    assert check_states(tmp_path / "none", run_identity(BASE, "lm", DATA, None)) == []


@pytest.fixture(scope="module")
def nets():
    from exo_pin.networks.registry import build

    return {"paper": build("paper", 7, None), "minmax": build("paper", 7, None, scaler="minmax"),
            "wide": build("wide", 7, (16, 16)), "lagrangian": build("lagrangian", 7, (8,))}


@pytest.mark.parametrize(("net", "opts", "option", "needle"), [
    ("paper", {"hidden": (10,)}, "--hidden", "is a mlp network with hidden layers 21,14,7; --hidden 10 cannot reshape it"),
    ("paper", {"model": "wide"}, "--model", "not a --model wide network; give --model paper, or leave out --init"),
    ("wide", {}, "--model", "is a mlp network with hidden layers 16,16, not a --model paper network; give the --model of "
                            "its kind with --hidden 16,16"),
    ("lagrangian", {"model": "paper"}, "--model", "is a lagrangian network with hidden layers 8"),
    ("minmax", {}, "--scaler", "scales its inputs with minmax, which it keeps; this run asks for --scaler standard"),
])
def test_an_init_network_the_options_do_not_describe_is_refused(nets, net, opts, option, needle):
    with pytest.raises(ExoPinError, match=f"^{option}: --init DIR ") as info:
        check_init(nets[net], TrainOptions(**opts), "DIR")
    assert needle in str(info.value) and info.value.option == option


@pytest.mark.parametrize(("net", "opts"), [
    ("paper", {}), ("paper", {"hidden": (21, 14, 7)}), ("minmax", {"scaler": "minmax"}),
    ("wide", {"model": "wide", "hidden": (16, 16)}), ("lagrangian", {"model": "lagrangian", "hidden": (8,)}),
    ("lagrangian", {"model": "lagrangian", "hidden": (8,), "scaler": "minmax"}),  # a Lagrangian model has no scaler
])
def test_an_init_network_the_options_describe_is_honoured(nets, net, opts):
    check_init(nets[net], TrainOptions(**opts), "DIR")


@pytest.mark.parametrize(("stride", "strides"), [(1, {}), (3, {}), (2, {"random": 3}), (1, {"paper": 7, "random": 2})])
def test_the_rows_counted_are_the_rows_training_reads(tiny_store, stride, strides):
    """training_rows counts what Dataset.blocks serves Adam (the split, the stride, each family's stride)."""
    from exo_pin.dataset.plan import FAMILIES

    ds = open_dataset(tiny_store)
    fs = np.ones(len(FAMILIES), np.int64)
    for fam, n in strides.items():
        fs[FAMILIES.index(fam)] = n
    served = np.zeros(len(FAMILIES), np.int64)
    for _, _, fam in ds.blocks("train", seed=4, stride=stride, with_family=True, family_stride=fs):
        np.add.at(served, fam.astype(np.int64), 1)
    counts = training_rows(ds, 4, stride, strides)
    assert {f: c["kept"] for f, c in counts.items()} == {f: int(served[FAMILIES.index(f)]) for f in counts}
    assert sum(c["train"] + c["val"] + c["test"] for c in counts.values()) == len(ds)


@pytest.mark.parametrize(("change", "option", "needle"), [
    ({"stride": 100_000}, "--stride", "100000 keeps 0 of the 511 training rows of d.zarr (it has 730 rows)"),
    ({"stride": 731, "seed": 1}, "--stride", "731 keeps 1 of the"),  # row 0 trains: larger than the data, refused all the same
    ({"family_strides": (("paper", 1000), ("random", 1000))}, "--family-stride", "paper=1000 random=1000 keeps none"),
    ({"family_weights": (("paper", 0.0), ("random", 0.0))}, "--family-weight",
     "every training row of d.zarr has weight 0 (its families: paper (437 rows), random (74 rows))"),
    ({"batch_size": 512}, "--batch-size", "512 is more than the 511 training rows of d.zarr, so Adam would take no full "
                                          "step; give --batch-size 511 or less (or leave it out"),
    ({"batch_size": 300, "stride": 2}, "--batch-size", "300 is more than the 257 training rows of d.zarr after --stride 2"),
])
def test_options_that_leave_nothing_to_train_on_are_refused(tiny_store, change, option, needle):
    ds = open_dataset(tiny_store)
    with pytest.raises(ExoPinError) as info:
        check_rows(ds, replace(BASE, **change), "adam", "d.zarr")
    assert str(info.value).startswith(f"{option}: ") and needle in str(info.value), str(info.value)
    assert info.value.option == option


def test_options_that_leave_rows_pass_and_lm_takes_no_batch(tiny_store):
    ds = open_dataset(tiny_store)
    counts = check_rows(ds, replace(BASE, family_weights=(("paper", 0.0),)), "adam", "d.zarr")  # random rows still count
    assert counts["random"]["kept"] == 74
    check_rows(ds, replace(BASE, batch_size=4096), "lm", "d.zarr")  # LM has no batch
    with pytest.raises(ExoPinError, match="^--batch-size: 4096"):
        check_rows(ds, replace(BASE, batch_size=4096), "adam+lm", "d.zarr")


def test_the_default_batch_is_lowered_to_the_rows_and_says_so_where_a_given_one_is_refused(tiny_store):
    """Issue 33: the default --batch-size (4096) on a store of 511 training rows refused the data it was given."""
    ds = open_dataset(tiny_store)
    counts = check_rows(ds, replace(BASE, batch_size=None), "adam", "d.zarr")  # the default: no refusal
    assert adam_batch(replace(BASE, batch_size=None), counts, "d.zarr") == (
        511, "exo-pin: note: --batch-size: the default 4096 is more than the 511 training rows of d.zarr; Adam takes "
             "batches of all 511 rows")
    assert adam_batch(replace(BASE, batch_size=64), counts, "d.zarr") == (64, None)  # given: as given
    big = {"random": {"kept": ADAM_BATCH + 1}}
    assert adam_batch(replace(BASE, batch_size=None), big, "d.zarr") == (ADAM_BATCH, None)
    ident = run_identity(replace(BASE, batch_size=None), "adam", {}, None)
    assert ident["--batch-size"] == ADAM_BATCH


def test_split_notes_say_how_a_store_without_validation_or_test_rows_trains():
    both = {"states": {"train": 3, "val": 0, "test": 0, "strided": 3, "kept": 3}}
    assert split_notes(both, "d.zarr", 3) == [
        "exo-pin: note: --data: d.zarr has no rows in its validation split (3 rows in all); the best epoch and early "
        "stopping go by the training rows",
        "exo-pin: note: --data: d.zarr has no rows in its test split (3 rows in all); NMSE divides by the training "
        "split's torque variance and no test metrics are reported"]
    assert split_notes({"paper": {"train": 5, "val": 1, "test": 1, "strided": 5, "kept": 5}}, "d.zarr", 7) == []

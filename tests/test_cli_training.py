"""Issue 22's kinds, training side, from the command line: ``train`` resumes only the same run, refuses
what cannot learn, stops a diverging run with its last finite state, survives a full disk; ``reproduce``
checks every stage first. Each refusal: exit 2 (a diverged run: 1), one stderr line, the inputs (the
store, the --init checkpoint, a state to resume) byte-identical afterwards."""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from exo_pin.cli import main
from exo_pin.dataset import GenerationConfig, generate
from tests.test_cli_reliability import refused, snapshot

TRAIN = ["--optimizer", "adam", "--epochs", "2", "--batch-size", "64", "--hidden", "6", "--loss", "mse", "--no-progress"]


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    """Two small stores (the paper's movement and a random gait motion; another subject)."""
    root = tmp_path_factory.mktemp("stores")
    base = dict(speeds_deg_s=(100.0,), modes=("simultaneous",), gait_motions=1, gait_duration_s=1.0, labels="ideal",
                downsample=10)
    generate(GenerationConfig(heights_in=(70.0,), weights_lb=(170.0,), **base), root / "a.zarr", workers=1, progress=False)
    generate(GenerationConfig(heights_in=(64.0,), weights_lb=(150.0,), **base), root / "b.zarr", workers=1, progress=False)
    return root / "a.zarr", root / "b.zarr"


@pytest.fixture(scope="module")
def trained(stores, tmp_path_factory):
    """A checkpoint folder of TRAIN on store a, its resume state kept."""
    out = tmp_path_factory.mktemp("ckpt") / "m"
    assert main(["train", "--data", str(stores[0]), "--output", str(out), *TRAIN]) == 0
    return out


def _train(data, out, *extra):
    return [str(a) for a in ("train", "--data", data, "--output", out, *TRAIN, *extra)]


@pytest.mark.parametrize(("extra", "needle"), [
    (["--loss", "nmse"], "--loss: the checkpoint in {out} was trained with --loss mse; this run asks for --loss nmse "
                         "(remove {out}/train_state_adam.pt to start again, or choose another --output)"),
    (["--hidden", "5"], "--hidden: the checkpoint in {out} was trained with --hidden 6; this run asks for --hidden 5"),
    (["--family-weight", "random=0.5"], "--family-weight: the checkpoint in {out} was trained with no --family-weight"),
    (["--scaler", "minmax"], "--scaler: the checkpoint in {out} was trained with --scaler standard"),
    (["--epochs", "3"], "--epochs: the checkpoint in {out} was trained with --epochs 2; this run asks for --epochs 3"),
    (["--init", "{init}"], "--init: the checkpoint in {out} was trained with no --init; this run asks for --init of the "
                           "network with tensors sha256"),
])
def test_a_resume_with_an_option_that_shapes_the_weights_changed_is_refused(capsys, stores, trained, tmp_path, extra,
                                                                            needle):
    out = tmp_path / "m"
    shutil.copytree(trained, out)
    extra = [e.format(init=trained) for e in extra]
    line = refused(capsys, _train(stores[0], out, *extra), needle.format(out=out), stores[0], out, trained)
    assert line.startswith("exo-pin: error: " + needle.split(":")[0] + ":")


def test_a_resume_on_another_store_is_refused_and_the_same_command_resumes(capsys, stores, trained, tmp_path):
    out = tmp_path / "m"
    shutil.copytree(trained, out)
    refused(capsys, _train(stores[1], out), f"--data: the checkpoint in {out} was trained on another data set", *stores, out)
    weights = (out / "model.safetensors").read_bytes()
    assert main(_train(stores[0], out)) == 0  # the same command: resumed (a finished run, so the same weights)
    assert "adam: resumed from" in capsys.readouterr().err and (out / "model.safetensors").read_bytes() == weights


@pytest.mark.parametrize(("extra", "needle"), [
    (["--hidden", "5"], "--hidden: --init {init} is a mlp network with hidden layers 6; --hidden 5 cannot reshape it"),
    (["--hidden", "6", "--scaler", "minmax"], "--scaler: --init {init} scales its inputs with standard"),
    (["--hidden", "6", "--model", "lagrangian"], "--model: --init {init} is a mlp network with hidden layers 6, not a "
                                                 "--model lagrangian network"),
])
def test_an_init_the_architecture_options_contradict_is_refused(capsys, stores, trained, tmp_path, extra, needle):
    out = tmp_path / "new"
    args = ["train", "--data", stores[0], "--output", out, "--init", trained, "--optimizer", "adam", "--epochs", "1",
            "--batch-size", "64", "--no-progress", *extra]
    refused(capsys, args, needle.format(init=trained), stores[0], trained)
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(("extra", "needle"), [
    (["--family-weight", "paper=0", "--family-weight", "random=0"], "--family-weight: every training row of {data} has "
                                                                    "weight 0"),
    (["--stride", "100000"], "--stride: 100000 keeps 0 of the 511 training rows"),
    (["--batch-size", "100000"], "--batch-size: 100000 is more than the 511 training rows"),
    (["--family-stride", "paper=100000", "--family-stride", "random=100000"], "--family-stride: paper=100000 "
                                                                              "random=100000 keeps none"),
    (["--time-limit", "1e-6"], "--time-limit: 1e-06 s passed before Adam's first epoch ended"),
    (["--lm-samples", "5"], "argument --lm-samples: expected a whole number >= 10, got '5'"),
])
def test_options_that_cannot_train_are_refused_and_write_nothing(capsys, stores, tmp_path, extra, needle):
    out = tmp_path / "m"
    refused(capsys, _train(stores[0], out, *extra), needle.format(data=stores[0]), stores[0])
    assert not out.exists() or not any(out.iterdir())


def test_a_diverging_training_stops_with_one_line_and_exit_1(stores, tmp_path):
    """In a process of its own, so that a warning of numpy or torch would show on stderr (pytest records them)."""
    before = snapshot(stores[0])
    res = _limited(_train(stores[0], tmp_path / "m", "--lr", "1e30"), 2**40)
    err = res.stderr.strip().splitlines()
    assert res.returncode == 1 and len(err) == 1, res.stderr
    assert err[0] == ("exo-pin: training diverged: the training loss is nan after epoch 1; nothing was saved; a lower --lr "
                      "than 1e+30 may help")
    assert snapshot(stores[0]) == before and not any((tmp_path / "m").iterdir())


def test_reproduce_refuses_a_bad_folder_of_a_later_stage_before_any_work(capsys, tmp_path):
    """The evaluation sets' folder is checked before the training store is generated (hours, for a recipe)."""
    work = tmp_path / "w"
    (work / "evalsets" / "paper.zarr").mkdir(parents=True)
    (work / "evalsets" / "paper.zarr" / "notes.txt").write_text("someone's notes")
    refused(capsys, ["reproduce", "paper", "--work", work, "--no-progress"], "paper.zarr is a folder with files in it", work)
    assert not (work / "train.zarr").exists()


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _limited(args, limit):
    """``exo-pin ARGS`` in a process that may write no file larger than ``limit`` bytes (``ulimit -f``)."""
    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    exe = [sys.executable, "-c", "import sys; from exo_pin.cli import main; sys.exit(main())"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(exe + [str(a) for a in args], capture_output=True, text=True, preexec_fn=cap, env=env,
                          timeout=300)


@pytest.mark.parametrize(("extra", "limit", "blocked", "kept"), [
    # Adam's two states (18 kB) fit; the figure (44 kB) does not: the rerun resumes from the finished state.
    ([], 30_000, "curves.png", ["train_state_adam.pt"]),
    # LM's first state (6 kB) does not fit: nothing is left, the rerun starts afresh.
    (["--optimizer", "lm", "--lm-samples", "100"], 4_000, "train_state_lm.pt", []),
])
def test_a_file_size_limit_is_one_line_leaves_no_partial_file_and_the_rerun_resumes(stores, tmp_path, extra, limit,
                                                                                  blocked, kept):
    out, whole = tmp_path / "m", tmp_path / "whole"
    args = _train(stores[0], out, *extra)
    before = snapshot(stores[0])
    res = _limited(args, limit)
    err = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(err) == 1, res.stderr
    assert err[0].startswith(f"exo-pin: error: cannot write {out / blocked}: File too large"), err[0]
    assert sorted(p.name for p in out.iterdir()) == kept  # no temporary file, nothing half-written
    assert snapshot(stores[0]) == before
    res = _limited(args, 2**40)  # the same command, the disk freed
    assert res.returncode == 0, res.stderr
    assert ("resumed from" in res.stderr) == bool(kept)
    assert _limited(_train(stores[0], whole, *extra), 2**40).returncode == 0  # uninterrupted, in the same environment
    assert _sha(out / "model.safetensors") == _sha(whole / "model.safetensors")
    hist = [json.loads((d / "model.json").read_text())["history"] for d in (out, whole)]
    assert [(h["train"], h["val"], h["test"]) for h in hist][0] == [(h["train"], h["val"], h["test"]) for h in hist][1]

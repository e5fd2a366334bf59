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
    assert snapshot(stores[0]) == before and not ((tmp_path / "m").exists() and any((tmp_path / "m").iterdir()))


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
    assert (sorted(p.name for p in out.iterdir()) if out.exists() else []) == kept  # no temporary file, nothing half-written
    assert snapshot(stores[0]) == before
    res = _limited(args, 2**40)  # the same command, the disk freed
    assert res.returncode == 0, res.stderr
    assert ("resumed from" in res.stderr) == bool(kept)
    assert _limited(_train(stores[0], whole, *extra), 2**40).returncode == 0  # uninterrupted, in the same environment
    assert _sha(out / "model.safetensors") == _sha(whole / "model.safetensors")
    hist = [json.loads((d / "model.json").read_text())["history"] for d in (out, whole)]
    assert [(h["train"], h["val"], h["test"]) for h in hist][0] == [(h["train"], h["val"], h["test"]) for h in hist][1]


# ---------------------------------------------------------------- issue 33: defaults on small data, one writer, checkpoints
@pytest.mark.parametrize("model", ["paper", "wide", "lagrangian"])
def test_train_with_default_options_trains_on_a_small_store(capsys, stores, tmp_path, model):
    """The default --batch-size (4096) refused a store of 2,098 training rows: a default never refuses the data it
    is given. Here every option is its default (paper: LM, 1000 epochs with early stopping, 20,000 --lm-samples;
    wide and lagrangian: Adam, 20 epochs) on 511 training rows; Adam's batch becomes the rows, said in one line."""
    out = tmp_path / "m"
    args = ["train", "--data", stores[0], "--output", out, "--no-progress"] + ([] if model == "paper" else ["--model", model])
    assert main([str(a) for a in args]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith(("exo-pin", "wrote"))]  # ours
    note = (f"exo-pin: note: --batch-size: the default 4096 is more than the 511 training rows of {stores[0]}; Adam takes "
            "batches of all 511 rows")
    assert err == [note] * (model != "paper") + [f"wrote {out}/model.safetensors, model.json, curves.png"], err
    options = json.loads((out / "model.json").read_text())["options"]
    assert options["batch_size"] == 511 and options["lm_samples"] == 20_000 and options["stride"] == 1
    assert main([str(a) for a in args]) == 0  # the same command again: resumed (the same run), not refused
    assert "resumed from" in capsys.readouterr().err


@pytest.fixture(scope="module")
def smallest(tmp_path_factory):
    """The smallest store `generate` makes: one block of one random state for four subjects, 4 rows, whose split
    (a hash of the row) leaves 3 training rows, no validation row and 1 test row."""
    store = tmp_path_factory.mktemp("smallest") / "s.zarr"
    assert main(["generate", "--grid", "none", "--states", "1", "--no-progress", "--output", str(store)]) == 0
    return store


@pytest.mark.parametrize("model", ["paper", "wide"])
def test_train_with_default_options_trains_on_the_smallest_store_generate_makes(capsys, smallest, tmp_path, model):
    """Every default works on 4 rows: the batch becomes the 3 training rows, the best epoch goes by the training
    rows (no validation row), NMSE divides by the training rows' variance (one test row does not vary); one line
    each says so, and the command writes its model."""
    out = tmp_path / "m"
    capsys.readouterr()
    before = snapshot(smallest)
    assert main(["train", "--data", str(smallest), "--output", str(out), "--no-progress", "--model", model]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith(("exo-pin", "wrote"))]
    assert err == [f"exo-pin: note: --batch-size: the default 4096 is more than the 3 training rows of {smallest}; Adam "
                   "takes batches of all 3 rows"] * (model == "wide") + [
        f"exo-pin: note: --data: {smallest} has no rows in its validation split (4 rows in all); the best epoch and "
        "early stopping go by the training rows",
        f"exo-pin: note: --loss: the test rows of {smallest} do not vary (a store of 4 rows); NMSE divides by the "
        "training split's torque variance",
        f"wrote {out}/model.safetensors, model.json, curves.png"], err
    meta = json.loads((out / "model.json").read_text())
    assert meta["nmse_normaliser"]["what"].startswith("whole store, training split") and meta["metrics"]["test"]["n"] == 1
    assert snapshot(smallest) == before


def test_a_batch_size_given_above_the_rows_is_refused_in_words(capsys, stores, tmp_path):
    line = refused(capsys, _train(stores[0], tmp_path / "m", "--batch-size", "2099"), "--batch-size: 2099", stores[0])
    assert line.endswith(f"2099 is more than the 511 training rows of {stores[0]}, so Adam would take no full step; give "
                         "--batch-size 511 or less (or leave it out: the default takes every row when there are fewer "
                         "than it)")
    assert " an the " not in line


def _exo_pin(*args) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "exo_pin.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def test_two_trainings_into_one_folder_the_second_is_refused_and_the_first_writes_its_model(stores, tmp_path):
    """Both used to print "wrote" and only one model existed."""
    import signal
    import time

    from exo_pin.dataset.lock import lock_owner, lock_path

    out = tmp_path / "m"
    first = _exo_pin(*_train(stores[0], out, "--epochs", "3"))
    deadline = time.monotonic() + 120
    while lock_owner(out) != first.pid:  # it holds the folder: stop it there, so the second surely meets it
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.005)
    first.send_signal(signal.SIGSTOP)
    try:
        before = snapshot(tmp_path)
        second = _exo_pin(*_train(stores[0], out, "--epochs", "3"))
        _, err = second.communicate(timeout=120)
        assert second.returncode == 2 and err.splitlines() == [
            f"exo-pin: error: --output: {out} is in use by process {first.pid} (its lock {lock_path(out)}); wait for it "
            "to finish, or give another --output"], err
        assert snapshot(tmp_path) == before
    finally:
        first.send_signal(signal.SIGCONT)
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0 and err.strip().splitlines()[-1].startswith("wrote "), err
    assert (out / "model.safetensors").is_file() and not lock_path(out).exists()
    assert json.loads((out / "model.json").read_text())["options"]["epochs"] == 3


def _hostile(checkpoint: Path, case: str) -> str:
    """Make ``checkpoint`` (a copy of the shipped paper network) hostile; the field its refusal names."""
    from tests.networks.test_checkpoint import rewrite

    def arch(key, value):
        return lambda m: m["architecture"].__setitem__(key, value)

    edits = {
        "list": (dict(meta=lambda m: json.dumps([m])), "expected an object at the top level of the JSON, got a list"),
        "nested": (dict(meta=lambda m: "[" * 100_000 + "]" * 100_000), "JSON nested"),
        "activation": (dict(meta=arch("activation", "relu")), "architecture.activation is 'relu'"),
        "zero scale": (dict(tensors=lambda s: s["y_scale"].zero_()), "y_scale[0] is 0"),
        "integer weights": (dict(tensors=lambda s: s.update({"layers.0.weight": s["layers.0.weight"].to(__import__(
            "torch").int64)})), "layers.0.weight holds 'I64' values"),
        "60000 wide": (dict(meta=arch("hidden", [60000, 60000])), "layers.0.bias is [21] in model.safetensors, [60000] "
                                                                  "by model.json"),
    }
    kwargs, needle = edits[case]
    rewrite(checkpoint, **kwargs)
    return needle


@pytest.mark.parametrize("case", ["list", "nested", "activation", "zero scale", "integer weights"])
def test_a_hostile_checkpoint_is_refused_at_load_in_one_line_naming_the_field(capsys, stores, tmp_path, case):
    from exo_pin.networks.checkpoint import PRETRAINED_DIR

    ckpt = tmp_path / "ckpt"
    shutil.copytree(PRETRAINED_DIR / "paper", ckpt)
    needle = _hostile(ckpt, case)
    refused(capsys, ["evaluate", "--network", ckpt, "--test", stores[0]], needle, ckpt, stores[0])
    refused(capsys, _train(stores[0], tmp_path / "m", "--init", ckpt), needle, ckpt, stores[0])
    assert not (tmp_path / "m").exists() or not any((tmp_path / "m").iterdir())


def test_a_model_json_claiming_60000_wide_layers_is_refused_before_allocating_them(stores, tmp_path):
    """It allocated 14 GB (60000 x 60000 float32) before comparing with the file's 21-wide tensors: now the shapes are
    compared first. In a process of its own, its peak memory measured by a parent of its own."""
    from exo_pin.networks.checkpoint import PRETRAINED_DIR

    ckpt = tmp_path / "ckpt"
    shutil.copytree(PRETRAINED_DIR / "paper", ckpt)
    needle = _hostile(ckpt, "60000 wide")
    before = snapshot(ckpt)
    measure = ("import resource, subprocess, sys; r = subprocess.run([sys.executable, '-m', 'exo_pin.cli', *sys.argv[1:]], "
               "capture_output=True, text=True); print(r.returncode); print(resource.getrusage(resource.RUSAGE_CHILDREN)"
               ".ru_maxrss); sys.stdout.write(r.stderr)")
    res = subprocess.run([sys.executable, "-c", measure, "evaluate", "--network", str(ckpt), "--test", str(stores[0])],
                         capture_output=True, text=True, timeout=120, env={**os.environ, "OMP_NUM_THREADS": "1"})
    code, peak_kib, *err = res.stdout.splitlines()
    assert code == "2" and len(err) == 1 and needle in err[0], res.stdout + res.stderr
    assert int(peak_kib) < 1_500_000, f"peak RSS {int(peak_kib) / 1024:.0f} MiB"  # 14 GB before; torch itself ~0.4 GB
    assert snapshot(ckpt) == before


@pytest.mark.parametrize("seed", ["4", "5"])  # the split of seed 4 puts all 4 rows in training, of seed 5 one in validation
def test_a_store_without_test_rows_trains_and_reports_no_test_metrics(capsys, smallest, tmp_path, seed):
    out = tmp_path / "m"
    args = ["train", "--data", str(smallest), "--output", str(out), "--no-progress", "--model", "wide", "--seed", seed,
            "--epochs", "2"]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert f"{smallest} has no rows in its test split (4 rows in all); NMSE divides by the training split's" in err
    assert ("no rows in its validation split" in err) == (seed == "4")
    assert json.loads((out / "metrics.json").read_text()) == {}

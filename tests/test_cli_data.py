"""`exo-pin generate` and `exo-pin evalsets` refuse what cannot work before any work (issue 22, the data side): each
refusal is exit status 2, exactly one line on stderr, and the inputs (stores, folders) byte-identical afterwards."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings

import pytest

from exo_pin.cli import main
from exo_pin.dataset import GenerationConfig, generate, open_dataset

STORE_ARGS = ["--speeds-deg-s", "100", "--modes", "simultaneous", "--heights-in", "70", "--weights-lb", "170,180",
              "--labels", "ideal", "--no-progress"]
STORE_CONFIG = GenerationConfig(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,),
                                weights_lb=(170.0, 180.0), labels="ideal")


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli_data") / "s.zarr"
    generate(STORE_CONFIG, path, workers=1, progress=False)
    return path


def refused(capsys, *args) -> str:
    """Run the command; it must exit 2 with exactly one line on stderr, which is returned."""
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith("exo-pin: error: "), err
    return err.strip()


@pytest.mark.parametrize(("extra", "start"), [
    (["--states", "1000000000000"], "--states 1000000000000 ("),
    (["--gait", "random:1", "--gait-duration", "1e9"], "--gait-duration 1e+09 ("),
    (["--speeds-deg-s", "1e-9"], "--speeds-deg-s 1e-09 ("),
    (["--control-rate", "1e9"], "--control-rate 1e+09 ("),
], ids=["states", "gait-duration", "speed", "rate"])
def test_a_data_set_that_cannot_fit_is_refused_before_any_work(tmp_path, capsys, snapshot, made, extra, start):
    """Estimated from the options (never planned: --states 1e12 used to hang), with the estimate; an existing store
    given as --output is not touched, and a new one is not made."""
    base = ["--modes", "simultaneous", "--heights-in", "70", "--weights-lb", "170", "--labels", "ideal", "--no-progress"]
    t0 = time.perf_counter()
    err = refused(capsys, "generate", *base, *extra, "--output", tmp_path / "new.zarr")
    assert time.perf_counter() - t0 < 10 and err.startswith(f"exo-pin: error: {start}") and "of memory" in err
    assert not (tmp_path / "new.zarr").exists()
    store = tmp_path / "old.zarr"
    shutil.copytree(made, store)
    before = snapshot(store)
    refused(capsys, "generate", *STORE_ARGS, *extra, "--output", store)
    assert snapshot(store) == before


DAMAGE = {
    "root metadata": (lambda s: (s / "zarr.json").write_bytes((s / "zarr.json").read_bytes()[:200]),
                      "is damaged (zarr.json: not JSON"),
    "array metadata": (lambda s: (s / "torques" / "zarr.json").write_text("{", encoding="utf-8"),
                       "is damaged (torques/zarr.json: not JSON"),
    "done flags": (lambda s: (s / "run_done" / "c" / "0").write_bytes(b"\x00" * 3), "is damaged (run_done: "),
}


@pytest.mark.parametrize("what", list(DAMAGE))
def test_a_store_damaged_beyond_repair_is_refused_as_it_is(tmp_path, capsys, snapshot, made, what):
    damage, message = DAMAGE[what]
    store = tmp_path / "s.zarr"
    shutil.copytree(made, store)
    damage(store)
    before = snapshot(store)
    err = refused(capsys, "generate", *STORE_ARGS, "--output", store)
    assert message in err and "another kind" not in err and "delete it" in err
    err = refused(capsys, "evaluate", "--network", "paper", "--test", store)
    assert message in err
    assert snapshot(store) == before


def test_evaluate_refuses_a_store_with_a_missing_chunk_and_generate_repairs_it(tmp_path, capsys, snapshot, made):
    """It used to score 65,536 NaN rows as n/a, exit 0. Now: refused naming the chunk; generate computes its runs
    again and the store is whole, the same as before the damage."""
    store = tmp_path / "s.zarr"
    shutil.copytree(made, store)
    (store / "inputs" / "c" / "0" / "0").unlink()
    before = snapshot(store)
    err = refused(capsys, "evaluate", "--network", "paper", "--test", store)
    assert f"--test: {store} is damaged (inputs chunk 0 (rows 0-12565): missing)" in err
    assert snapshot(store) == before
    assert main([*["generate"], *STORE_ARGS, "--output", str(store)]) == 0
    err = capsys.readouterr().err
    assert "is damaged (inputs chunk 0 (rows 0-12565): missing); computing its 2 run(s) again" in err
    assert snapshot(store) == snapshot(made)


def test_evalsets_checks_every_set_before_the_first_runs(tmp_path, capsys, snapshot):
    """A folder that cannot hold the last set (walking_fast.zarr holding someone's files) is refused at once, not
    after the other sets ran (36 s); nothing is generated."""
    out = tmp_path / "sets"
    (out / "walking_fast.zarr").mkdir(parents=True)
    (out / "walking_fast.zarr" / "notes.txt").write_text("mine", encoding="utf-8")
    before = snapshot(out)
    t0 = time.perf_counter()
    err = refused(capsys, "evalsets", "--output", out, "--no-progress")
    assert time.perf_counter() - t0 < 20
    assert f"{out / 'walking_fast.zarr'} is a folder with files in it" in err
    assert snapshot(out) == before and sorted(p.name for p in out.iterdir()) == ["walking_fast.zarr"]
    shutil.rmtree(out / "walking_fast.zarr")
    (out / "sets.json").mkdir()
    err = refused(capsys, "evalsets", "--output", out, "--no-progress")
    assert f"{out / 'sets.json'} exists and is not a file" in err


def test_a_store_of_another_set_is_refused_before_the_first_runs(tmp_path, capsys, snapshot, made):
    out = tmp_path / "sets"
    out.mkdir()
    shutil.copytree(made, out / "random.zarr")
    before = snapshot(out)
    err = refused(capsys, "evalsets", "--output", out, "--no-progress")
    assert f"{out / 'random.zarr'} holds a data set with another configuration" in err
    assert snapshot(out) == before


def test_library_warnings_never_precede_our_one_line(tmp_path, capsys, monkeypatch):
    """A warning a library raises while a set is generated (scipy's, zarr's) is held (exo_pin.cli.main): dropped
    when the command then fails, shown after its output when it succeeds."""
    from exo_pin.errors import ExoPinError

    def warn_then(fail):
        def fake(config, path, workers=None, progress=True):
            warnings.warn(f"a library's remark ({'failing' if fail else 'fine'})", RuntimeWarning, stacklevel=1)
            if fail:
                raise ExoPinError("output: planted")
            path.mkdir()
        return fake

    monkeypatch.setattr("exo_pin.dataset.run.generate", warn_then(True))
    assert refused(capsys, "evalsets", "--output", tmp_path / "a", "--no-progress") == "exo-pin: error: output: planted"
    monkeypatch.setattr("exo_pin.dataset.run.generate", warn_then(False))
    assert main(["evalsets", "--output", str(tmp_path / "b"), "--no-progress"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("wrote ") and "RuntimeWarning: a library's remark (fine)" in "\n".join(err[1:])


def test_one_state_is_generated(tmp_path, capsys):
    """--states 1: a block of one state (a trajectory needs two samples: it was a traceback)."""
    out = tmp_path / "one.zarr"
    assert main(["generate", "--grid", "none", "--states", "1", "--heights-in", "70", "--weights-lb", "170",
                 "--workers", "1", "--no-progress", "--output", str(out)]) == 0
    ds = open_dataset(out)
    assert ds.complete and len(ds) == 4 and ds.families() == {"states": 4}


# ---------------------------------------------------------------- issue 33: one writer per store, its format checked
def exo_pin(*args, **popen) -> subprocess.Popen:
    """``exo-pin ARGS`` as a real process of its own."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "exo_pin.cli", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **popen)


def once_locked(proc: subprocess.Popen, folder, timeout: float = 60.0) -> None:
    """Wait until ``proc`` holds ``folder``'s lock, then stop it there (SIGSTOP), so the test decides what runs when."""
    from exo_pin.dataset.lock import lock_owner

    deadline = time.monotonic() + timeout
    while lock_owner(folder) != proc.pid:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.005)
    proc.send_signal(signal.SIGSTOP)


SLOW = ["--grid", "none", "--gait", "random:1", "--gait-duration", "3", "--heights-in", "70", "--weights-lb", "170",
        "--labels", "ideal", "--workers", "1", "--no-progress"]


def test_two_generates_into_one_store_the_second_is_refused_in_one_line_and_the_first_finishes(tmp_path, snapshot):
    """Seeds 1 and 2 started apart used to mix their runs (the attributes saying seed 1), lose one, or both die of
    KeyError: the second is refused at once naming the first; the first's store is whole and of seed 1."""
    from exo_pin.dataset.lock import lock_path

    store = tmp_path / "s.zarr"
    first = exo_pin("generate", *SLOW, "--seed", "1", "--output", store)
    once_locked(first, store)
    try:
        before = snapshot(tmp_path)
        second = exo_pin("generate", *SLOW, "--seed", "2", "--output", store)
        out, err = second.communicate(timeout=120)
        assert second.returncode == 2 and err.splitlines() == [
            f"exo-pin: error: --output: {store} is in use by process {first.pid} (its lock {lock_path(store)}); wait for "
            "it to finish, or give another store"], err
        assert snapshot(tmp_path) == before  # the refusal touched nothing
    finally:
        first.send_signal(signal.SIGCONT)
    out, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    ds = open_dataset(store)
    assert ds.complete and ds.config["seed"] == 1 and not lock_path(store).exists()
    again = exo_pin("generate", *SLOW, "--seed", "1", "--output", store)
    assert again.wait(timeout=120) == 0 and json.loads(again.stdout.read().split("\n\nInput")[0])["rows_computed"] == 0


def test_a_generate_killed_leaves_a_stale_lock_that_the_next_takes_over_and_sigterm_leaves_none(tmp_path):
    from exo_pin.dataset.lock import lock_path

    store = tmp_path / "s.zarr"
    killed = exo_pin("generate", *SLOW, "--output", store)
    once_locked(killed, store)
    killed.kill()  # SIGKILL: no clean-up runs; the kernel lets the flock go
    killed.wait()
    assert lock_path(store).is_file()
    termed = exo_pin("generate", *SLOW, "--output", store)
    once_locked(termed, store)
    termed.send_signal(signal.SIGCONT)
    termed.send_signal(signal.SIGTERM)
    out, err = termed.communicate(timeout=120)
    lines = err.strip().splitlines()
    assert lines[0] == (f"exo-pin: warning: --output: {store} had a stale lock of process {killed.pid}, which is no "
                        "longer running; taking it over"), err
    assert termed.returncode in (130, 143) and "Traceback" not in err and not lock_path(store).exists()
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name or p.name.endswith(".lock")]
    done = exo_pin("generate", *SLOW, "--output", store)
    out, err = done.communicate(timeout=300)
    assert done.returncode == 0 and "stale" not in err and open_dataset(store).complete, err


@pytest.mark.parametrize("case", ["torques int32", "root nested"])
def test_a_store_whose_metadata_is_not_the_format_is_refused_by_generate_and_train(tmp_path, capsys, snapshot, made, case):
    """A torques/zarr.json saying int32 trained to an RMSE of 1e9 N m and passed generate's resume check; a root
    zarr.json nested 100,000 deep was a RecursionError in train."""
    store = tmp_path / "s.zarr"
    shutil.copytree(made, store)
    if case == "torques int32":
        meta = store / "torques" / "zarr.json"
        meta.write_text(meta.read_text().replace('"float32"', '"int32"'))
        needle = "is damaged (torques/zarr.json: data_type is 'int32', the format's is 'float32')"
    else:
        (store / "zarr.json").write_text("[" * 100_000 + "]" * 100_000)
        needle = "is damaged (zarr.json: JSON nested"
    before = snapshot(tmp_path)
    assert needle in refused(capsys, "generate", *STORE_ARGS, "--output", store)
    assert needle in refused(capsys, "train", "--data", store, "--output", tmp_path / "m", "--no-progress")
    assert needle in refused(capsys, "evaluate", "--network", "paper", "--test", store)
    assert snapshot(tmp_path) == before and not (tmp_path / "m").exists()

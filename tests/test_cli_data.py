"""`exo-pin generate` and `exo-pin evalsets` refuse what cannot work before any work (issue 22, the data side): each
refusal is exit status 2, exactly one line on stderr, and the inputs (stores, folders) byte-identical afterwards."""

from __future__ import annotations

import shutil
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
                      "is damaged (zarr.json: JSONDecodeError"),
    "array metadata": (lambda s: (s / "torques" / "zarr.json").write_text("{", encoding="utf-8"),
                       "is damaged (torques: torques/zarr.json JSONDecodeError"),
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

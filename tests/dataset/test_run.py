"""Data generation (exo_pin.dataset.run): determinism, downsampling, labels, resume after a kill or Ctrl-C,
what it refuses to overwrite, and a Dask cluster."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import exo_pin
from exo_pin.dataset import GenerationConfig, generate, is_store, open_dataset
from exo_pin.motion.movements import paper_motion
from exo_pin.sim.stack import RobotStack, ideal_torques_batch

from .conftest import SMALL


def test_same_seed_same_dataset(tmp_path):
    cfg = GenerationConfig(modes=(), gait_motions=2, gait_duration_s=1.0, seed=5, heights_in=(70.0,), weights_lb=(170.0, 190.0))
    a, b = tmp_path / "a.zarr", tmp_path / "b.zarr"
    generate(cfg, a, workers=1, progress=False)
    generate(cfg, b, workers=2, progress=False)
    xa, ya, _ = open_dataset(a).arrays()
    xb, yb, _ = open_dataset(b).arrays()
    np.testing.assert_array_equal(xa, xb)
    np.testing.assert_array_equal(ya, yb)
    other = GenerationConfig(**{**cfg.to_dict(), "seed": 6})
    generate(other, tmp_path / "c.zarr", workers=1, progress=False)
    assert not np.array_equal(open_dataset(tmp_path / "c.zarr").arrays()[0], xa)


def test_downsample_and_ideal_labels(tmp_path):
    base = dict(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,), weights_lb=(170.0,))
    generate(GenerationConfig(**base), tmp_path / "full.zarr", workers=1, progress=False)
    generate(GenerationConfig(**base, downsample=10), tmp_path / "ds.zarr", workers=1, progress=False)
    generate(GenerationConfig(**base, labels="ideal"), tmp_path / "ideal.zarr", workers=1, progress=False)
    full_x, full_y, _ = open_dataset(tmp_path / "full.zarr").arrays()
    ds_x, ds_y, _ = open_dataset(tmp_path / "ds.zarr").arrays()
    assert ds_x.shape[0] == -(-full_x.shape[0] // 10)
    np.testing.assert_array_equal(ds_x, full_x[::10])
    np.testing.assert_array_equal(ds_y, full_y[::10])
    ideal_x, ideal_y, _ = open_dataset(tmp_path / "ideal.zarr").arrays()
    leg = exo_pin.load_subject(exo_pin.Subject.from_imperial(70, 170), geometry=False)
    expected = ideal_torques_batch(RobotStack([leg]), paper_motion("simultaneous", 100.0))[:, 0]
    np.testing.assert_allclose(ideal_y, expected, rtol=1e-6, atol=1e-5)
    # CTC labels stay close to the ideal ones (the controller tracks): report the distance.
    assert np.sqrt(np.mean((full_y - ideal_y) ** 2)) < 0.05


def test_resume_refuses_another_configuration(small_store):
    path, _ = small_store
    with pytest.raises(ValueError, match="another configuration"):
        generate(GenerationConfig(**{**SMALL, "downsample": 2}), path, progress=False)


GEN_ARGS = ["--speeds-deg-s", "70,80,90,100", "--heights-in", "60,70", "--weights-lb", "150,200", "--no-progress"]


def run_generate(out: Path, *extra: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "exo_pin.cli", "generate", *GEN_ARGS, *extra, "--output", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def runs_done(path: Path) -> int:
    try:
        return int(open_dataset(path).root["run_done"][:].sum())
    except Exception:
        return 0


def test_a_killed_generate_resumes_and_loses_nothing(tmp_path):
    clean = tmp_path / "clean.zarr"
    assert run_generate(clean, "--workers", "1").wait(timeout=600) == 0
    killed = tmp_path / "killed.zarr"
    proc = run_generate(killed, "--workers", "1")
    deadline = time.time() + 300
    while runs_done(killed) == 0 and time.time() < deadline:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)  # no chance to clean up
    proc.wait()
    # Its workers go with it: no process with the killed run's command line is left.
    deadline = time.time() + 10
    while (left := processes_mentioning(str(killed))) and time.time() < deadline:
        time.sleep(0.2)
    assert not left, f"processes left behind by the killed generate: {left}"
    partial = open_dataset(killed)
    total = open_dataset(clean)
    assert 0 < partial.root["run_done"][:].sum() < total.root["run_done"][:].size
    # Only finished runs are served, and they are already exact.
    x, y, run = partial.arrays()
    cx, cy, crun = total.arrays()
    assert not np.isnan(x).any() and len(partial) < len(total)
    keep = np.isin(crun, np.unique(run))
    np.testing.assert_array_equal(cx[keep], x)
    np.testing.assert_array_equal(cy[keep], y)
    # Resume: same command, completes, and equals the uninterrupted store bit for bit.
    res = run_generate(killed, "--workers", "1")
    out, err = res.communicate(timeout=600)
    assert res.returncode == 0, err
    done = open_dataset(killed)
    assert done.complete
    for a, b in zip(done.arrays(), total.arrays()):
        np.testing.assert_array_equal(a, b)
    assert np.all(np.bincount(done.arrays()[2]) == np.bincount(crun))


def processes_mentioning(text: str) -> list[int]:
    """Live processes whose command line contains ``text`` (Linux /proc; empty elsewhere)."""
    out = []
    for d in Path("/proc").glob("[0-9]*"):
        try:
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = next((ln for ln in (d / "status").read_text().splitlines() if ln.startswith("State:")), "")
        except OSError:
            continue
        if text in cmd and "zombie" not in state:
            out.append(int(d.name))
    return out


def test_generate_never_deletes_what_it_did_not_create(tmp_path):
    """A folder with files, a file, or another Zarr group given as --output is refused, untouched."""
    import zarr

    keep = tmp_path / "d"
    keep.mkdir()
    (keep / "important.txt").write_text("keep")
    other = tmp_path / "other.zarr"
    zarr.open_group(str(other), mode="w").attrs["mine"] = True
    a_file = tmp_path / "f.zarr"
    a_file.write_text("not a folder")
    args = ["--speeds-deg-s", "50", "--heights-in", "70", "--weights-lb", "170", "--modes", "sequential"]
    for target, needle in ((keep, "a folder with files in it"), (other, "a Zarr group of another kind"),
                           (a_file, "exists and is not a folder")):
        before = sorted(p.name for p in target.parent.rglob("*"))
        res = subprocess.run([sys.executable, "-m", "exo_pin.cli", "generate", *args, "--output", str(target)],
                             capture_output=True, text=True, cwd=tmp_path)
        assert res.returncode == 2 and needle in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
        assert sorted(p.name for p in target.parent.rglob("*")) == before
    assert (keep / "important.txt").read_text() == "keep"
    empty = tmp_path / "empty"
    empty.mkdir()
    generate(GenerationConfig(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,), weights_lb=(170.0,),
                              labels="ideal"), empty, workers=1, progress=False)
    assert open_dataset(empty).complete  # an empty folder is fine


def test_a_failed_generate_removes_the_store_it_made(tmp_path):
    out = tmp_path / "s.zarr"
    port = free_port()  # nothing listens there
    cfg = GenerationConfig(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,), weights_lb=(170.0,))
    with pytest.raises(ValueError, match="scheduler: cannot reach"):
        generate(cfg, out, scheduler=f"tcp://127.0.0.1:{port}", progress=False)
    assert not out.exists()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_generate_on_a_dask_cluster(tmp_path, small_store):
    """A real `dask scheduler` and `dask worker` on loopback; the result equals the local one."""
    port = free_port()
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    sched = subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    worker = None
    try:
        address = f"tcp://127.0.0.1:{port}"
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                                   "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, env=env)
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "dask.zarr"
        summary = generate(GenerationConfig(**SMALL), out, scheduler=address, progress=False)
        assert summary["complete"]
        for a, b in zip(open_dataset(out).arrays(), open_dataset(small_store[0]).arrays()):
            np.testing.assert_array_equal(a, b)
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()


def test_ctrl_c_stops_promptly_and_says_how_to_resume(tmp_path):
    out = tmp_path / "int.zarr"
    # 10 deg/s: about 12 s of work, so the interrupt lands mid-run whatever the machine's load.
    # SIGINT as a terminal delivers it: a suite started in the background (`pytest &`) inherits
    # SIGINT ignored, and Python then never raises KeyboardInterrupt in the child.
    proc = run_generate(out, "--workers", "1", "--speeds-deg-s", "10",
                        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while not (out / "zarr.json").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    t0 = time.time()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert time.time() - t0 < 15
    assert "Traceback" not in err
    # The message tells the truth about what is left: finished runs, a store with none yet, or nothing.
    if is_store(out) and runs_done(out):
        assert f"runs are stored in {out}: run the same command to resume" in err
    elif is_store(out):
        assert f"interrupted before any run finished; {out} holds none yet" in err
    else:
        assert f"interrupted before any run finished; nothing was kept in {out}" in err and not out.exists()


# ---------------------------------------------------------------- reliability (issue 22)
class Planted(Exception):
    """An interruption planted at a chosen point of generate."""


def planted_at(monkeypatch, stage: str, k: int) -> dict:
    """Make generate fail at its ``k``-th piece (0-based): before writing it, after its rows, after its summaries
    (not yet marked done), or just after it is marked done."""
    import exo_pin.dataset.chunks as chunks
    import exo_pin.dataset.run as run
    import exo_pin.dataset.store as store

    calls = {"n": 0}
    targets = {"before": (run, "write_task"), "rows": (chunks, "record_checksums"), "summaries": (store, "_mark_done")}
    if stage in targets:
        module, name = targets[stage]
        real = getattr(module, name)

        def wrapped(*args, **kwargs):
            calls["n"] += 1
            if calls["n"] == k + 1:
                raise Planted(f"{stage} {k}")
            return real(*args, **kwargs)

        monkeypatch.setattr(module, name, wrapped)
        return {}

    def after(done, total):
        if done == k + 1:
            raise Planted(f"after {k}")

    return {"on_task": after}


def test_generate_into_an_empty_folder_never_removes_it(tmp_path, monkeypatch, capsys):
    """Interrupted before its first piece: what generate made goes, the folder the user made stays, with what the
    user put into it meanwhile; and the message says that nothing was kept."""
    import exo_pin.dataset.run as run
    from exo_pin.cli import main

    folder = tmp_path / "mine"
    folder.mkdir()

    def interrupt(*args, **kwargs):
        (folder / "notes.txt").write_text("the user's", encoding="utf-8")
        raise KeyboardInterrupt

    monkeypatch.setattr(run, "write_task", interrupt)
    code = main(["generate", "--speeds-deg-s", "100", "--modes", "simultaneous", "--heights-in", "70", "--weights-lb",
                 "170", "--labels", "ideal", "--no-progress", "--output", str(folder)])
    err = capsys.readouterr().err
    assert code == 130 and err.strip().splitlines()[-1] == (
        f"exo-pin: interrupted before any run finished; nothing was kept in {folder}: run the same command to start again")
    assert folder.is_dir() and sorted(p.name for p in folder.iterdir()) == ["notes.txt"]
    assert (folder / "notes.txt").read_text(encoding="utf-8") == "the user's"
    # A folder generate made itself goes when it is left empty, and stays when someone put a file there.
    for name, stays in (("new.zarr", False), ("shared.zarr", True)):
        new = tmp_path / name
        monkeypatch.setattr(run, "write_task", interrupt if stays else _raise_interrupt)
        folder = new
        with pytest.raises(KeyboardInterrupt):
            generate(GenerationConfig(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,),
                                      weights_lb=(170.0,), labels="ideal"), new, workers=1, progress=False)
        assert new.exists() == stays and (not stays or sorted(p.name for p in new.iterdir()) == ["notes.txt"])


def _raise_interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_workers_are_capped_at_the_cores_and_the_pieces_said_once(tmp_path, capsys, monkeypatch):
    import exo_pin.dataset.run as run

    monkeypatch.setattr(run, "cores", lambda: 2)
    assert run.worker_count(None, 5) == 2 and run.worker_count(None, 1) == 1 and run.worker_count(1, 5) == 1
    assert capsys.readouterr().err == ""
    assert run.worker_count(1000, 5) == 2
    assert capsys.readouterr().err == ("exo-pin: warning: --workers 1000: using 2 worker processes (one per core at most, "
                                       "2 here, and per piece of work left, 5)\n")
    started = []
    real = run._executor
    monkeypatch.setattr(run, "_executor", lambda scheduler, workers: started.append(workers) or real(scheduler, workers))
    generate(GenerationConfig(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,), weights_lb=(170.0,),
                              labels="ideal"), tmp_path / "s.zarr", workers=1000, progress=False)
    err = capsys.readouterr().err.strip().splitlines()
    assert started == [1] and err == ["exo-pin: warning: --workers 1000: using 1 worker process (one per core at most, "
                                      "2 here, and per piece of work left, 1)"]


def test_a_worker_that_dies_is_one_line_and_the_finished_runs_are_kept(tmp_path, monkeypatch, capsys):
    import exo_pin.dataset.run as run
    from exo_pin.cli import main

    monkeypatch.setattr(run, "compute_tasks", _die_on_the_second_subject)
    out = tmp_path / "s.zarr"
    args = ["generate", "--speeds-deg-s", "100", "--modes", "simultaneous", "--heights-in", "60,70", "--weights-lb", "170",
            "--labels", "ideal", "--workers", "1", "--no-progress", "--output", str(out)]
    monkeypatch.setattr("exo_pin.dataset.plan.PIECE_SAMPLES", 1)  # one piece per subject
    code = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and "Traceback" not in "\n".join(err) and len([ln for ln in err if "exo-pin:" in ln]) == 1
    assert err[-1] == (f"exo-pin: generate: a worker process died computing simultaneous 100 deg/s (killed, or out of "
                       f"memory); 1 of 2 runs are kept in {out}: run the same command to resume")
    assert open_dataset(out).root["run_done"][:].tolist() == [True, False]
    monkeypatch.setattr(run, "compute_tasks", _efbig_in_the_worker)
    code = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("exo-pin: error: generate: a worker could not write /tmp/numba-cache/x "
                                            "(File too large) computing simultaneous 100 deg/s; 1 of 2 runs are kept")


def _die_on_the_second_subject(batch):
    from exo_pin.dataset.worker import compute_tasks

    if any(task.first_run == 1 for task in batch):  # the two pieces are two batches: guided, for one worker
        os._exit(9)  # as the out-of-memory killer would
    return compute_tasks(batch)


def _efbig_in_the_worker(batch):
    import errno

    raise OSError(errno.EFBIG, "File too large", "/tmp/numba-cache/x")


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(stage=st.sampled_from(["before", "rows", "summaries", "after"]), k=st.integers(0, 7),
       damage=st.sampled_from([None, ("inputs", "delete"), ("torques", "truncate"), ("run", "truncate")]),
       at=st.integers(0, 5))
def test_any_interruption_then_resume_gives_the_bytes_of_an_uninterrupted_run(tiny_store, tmp_path_factory, stage, k,
                                                                             damage, at):
    """Stop the tiny store's generate at any of its 8 pieces and any point of writing one (and maybe damage a chunk
    while it is stopped): the same call then ends with exactly the arrays and attributes of a run never stopped."""
    from .conftest import assert_same_store, tiny_generate

    store = tmp_path_factory.mktemp("resume") / "s.zarr"
    with pytest.MonkeyPatch.context() as mp:
        extra = planted_at(mp, stage, k)
        with pytest.raises(Planted):
            tiny_generate(store, **extra)
    if damage is not None and store.exists():
        name, how = damage
        file = store / name / "c" / str(at) if name == "run" else store / name / "c" / str(at) / "0"
        if file.exists():
            file.unlink() if how == "delete" else file.write_bytes(file.read_bytes()[:40])
    assert not list(store.rglob("*.partial"))
    summary = tiny_generate(store)
    assert summary["complete"]
    assert_same_store(store, tiny_store)


FULL_DISK = ["--grid", "none", "--gait", "random:4", "--gait-duration", "2", "--heights-in", "60,70", "--weights-lb", "150",
             "--labels", "ideal", "--workers", "1", "--no-progress"]


def test_a_file_size_limit_ends_in_one_line_leaves_nothing_half_written_and_the_rerun_resumes(tmp_path):
    """A real limit (``ulimit -f``): the store's one chunk outgrows it after some pieces. Exit 2 and one line naming
    the store; no temporary file left; every finished run whole; the same command without the limit completes the
    store, equal to one never stopped."""
    import resource

    from .conftest import assert_same_store

    out = tmp_path / "s.zarr"
    limit = 400_000  # bytes per file: the inputs chunk passes it at the third of four pieces

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    cmd = [sys.executable, "-m", "exo_pin.cli", "generate", *FULL_DISK, "--output", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=limited, timeout=300)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert [ln for ln in lines if ln.startswith("exo-pin:")] == [lines[-1]]
    done = open_dataset(out).root["run_done"][:]
    assert 0 < done.sum() < done.size
    assert lines[-1] == (f"exo-pin: error: output: cannot write {out}: File too large; {done.sum()} of {done.size} runs "
                         f"are kept in {out}: run the same command to resume once it can be written")
    assert not [p for p in out.rglob("*") if p.name.endswith(".partial") or ".tmp" in p.name]
    assert max(p.stat().st_size for p in out.rglob("*") if p.is_file()) <= limit
    ds = open_dataset(out)  # what is kept is whole: checked, and read back
    assert len(ds) == done.sum() * 2001 and np.isfinite(ds.load()[0]).all()
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    clean = tmp_path / "clean.zarr"
    generate(GenerationConfig(modes=(), gait_motions=4, gait_duration_s=2.0, heights_in=(60.0, 70.0), weights_lb=(150.0,),
                              labels="ideal"), clean, workers=1, progress=False)
    assert_same_store(out, clean)


def test_a_limit_hit_while_the_store_is_made_removes_only_what_generate_made(tmp_path, snapshot):
    """The limit refuses the store's own metadata: exit 2 and one line; the user's empty folder stays, empty."""
    import resource

    out = tmp_path / "mine"
    out.mkdir()

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))  # the root zarr.json needs more

    res = subprocess.run([sys.executable, "-m", "exo_pin.cli", "generate", *FULL_DISK, "--output", str(out)],
                         capture_output=True, text=True, preexec_fn=limited, timeout=300)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert [ln for ln in lines if ln.startswith("exo-pin:")] == [lines[-1]]
    assert lines[-1] == f"exo-pin: error: output: cannot write {out}: File too large; nothing was kept"
    assert out.is_dir() and snapshot(out) == {} and list(out.iterdir()) == []

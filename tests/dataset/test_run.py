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

import exo_pin
from exo_pin.dataset import GenerationConfig, generate, open_dataset
from exo_pin.motion.movements import paper_motion
from exo_pin.stack import RobotStack, ideal_torques_batch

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
    assert "run the same command to resume" in err and "Traceback" not in err

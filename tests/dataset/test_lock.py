"""One writer per store or run folder (exo_pin.dataset.lock), with real second processes: refused in one line naming
the owner, a dead owner's lock taken over and said, the lock file gone after a normal exit, an error, Ctrl-C and
SIGTERM, and nothing made for the lock left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from exo_pin.dataset.lock import folder_lock, lock_owner, lock_path
from exo_pin.errors import ExoPinError

HOLD = """
import sys, time
from exo_pin.dataset.lock import folder_lock
try:
    with folder_lock(sys.argv[1], "--output"):
        print("held", flush=True)
        time.sleep(float(sys.argv[2]))
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
"""


def holder(folder: Path, seconds: float = 60.0) -> subprocess.Popen:
    """A process holding ``folder``'s lock for ``seconds`` (returned once it holds it). It gets SIGINT's default
    disposition, as a terminal gives it: a suite started in the background inherits SIGINT ignored, and Python
    then never raises KeyboardInterrupt in the child (the Ctrl-C case timed out in a fresh clone's background run)."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder), str(seconds)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert proc.stdout.readline().strip() == "held", proc.stderr.read()
    return proc


def test_a_folder_held_by_another_process_is_refused_naming_it_and_nothing_is_made(tmp_path):
    folder = tmp_path / "a" / "b" / "s.zarr"
    proc = holder(folder)
    try:
        assert lock_owner(folder) == proc.pid and lock_path(folder) == tmp_path / "a" / "b" / ".s.zarr.lock"
        before = sorted(tmp_path.rglob("*"))
        t0 = time.perf_counter()
        with pytest.raises(ExoPinError) as info:
            with folder_lock(folder, "--output"):
                pytest.fail("a second holder")
        assert time.perf_counter() - t0 < 1  # at once: never waits for the owner
        assert str(info.value) == (f"--output: {folder} is in use by process {proc.pid} (its lock {lock_path(folder)}); "
                                   "wait for it to finish, or give another store")
        assert sorted(tmp_path.rglob("*")) == before  # the owner's lock untouched
        with pytest.raises(ExoPinError, match="is in use by process"):  # another spelling of the same folder
            with folder_lock(tmp_path / "a" / "b" / ".." / "b" / "s.zarr", "--output"):
                pass
    finally:
        proc.kill()
        proc.wait()


def test_a_dead_owners_lock_is_taken_over_and_said(tmp_path, capfd):
    folder = tmp_path / "s.zarr"
    proc = holder(folder)
    proc.kill()  # SIGKILL: no cleanup, the file stays, the kernel let the flock go
    proc.wait()
    assert lock_path(folder).is_file() and lock_owner(folder) == proc.pid
    capfd.readouterr()
    with folder_lock(folder, "--output"):
        assert lock_owner(folder) == os.getpid()
    err = capfd.readouterr().err.strip().splitlines()
    assert err == [f"exo-pin: warning: --output: {folder} had a stale lock of process {proc.pid}, which is no longer "
                   "running; taking it over"]
    assert not lock_path(folder).exists() and sorted(tmp_path.iterdir()) == []


@pytest.mark.parametrize("how", ["exit", "error", "sigint", "sigterm"])
def test_the_lock_is_gone_after_a_normal_exit_an_error_ctrl_c_and_sigterm(tmp_path, how):
    folder = tmp_path / "new" / "s.zarr"
    if how in ("exit", "error"):
        with pytest.raises(ExoPinError, match="planted") if how == "error" else _nothing():
            with folder_lock(folder, "--output"):
                assert lock_path(folder).is_file()
                if how == "error":
                    raise ExoPinError("planted")
    else:
        proc = holder(folder)
        proc.send_signal(signal.SIGINT if how == "sigint" else signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 130 and out.strip() == "interrupted", err
    assert not lock_path(folder).exists()
    assert sorted(tmp_path.iterdir()) == []  # the folders made for the lock file are gone too


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


FORK = """
import os, signal, sys, time
from exo_pin.dataset.lock import folder_lock, lock_owner, lock_path
with folder_lock(sys.argv[1], "--output"):
    with folder_lock(sys.argv[1], "output"):  # the command, then its library call: one lock
        assert lock_owner(sys.argv[1]) == os.getpid()
    assert lock_path(sys.argv[1]).is_file()
    pid = os.fork()
    if pid == 0:  # a worker forked while the lock is held keeps SIGTERM's meaning
        time.sleep(30)
        os._exit(0)
    time.sleep(0.2)
    os.kill(pid, signal.SIGTERM)
    _, status = os.waitpid(pid, 0)
    print(os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGTERM)
print(lock_path(sys.argv[1]).exists())
"""


def test_a_lock_nests_within_one_process_and_a_forked_child_dies_of_sigterm(tmp_path):
    out = subprocess.run([sys.executable, "-c", FORK, str(tmp_path / "s.zarr")], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and out.stdout.split() == ["True", "False"], out.stderr


def test_a_lock_file_that_is_a_link_is_refused(tmp_path):
    target = tmp_path / "elsewhere"
    target.write_text("someone's file")
    lock_path(tmp_path / "s.zarr").symlink_to(target)
    with pytest.raises(ExoPinError, match="is a link or not a regular file"):
        with folder_lock(tmp_path / "s.zarr", "--output"):
            pass
    assert target.read_text() == "someone's file"

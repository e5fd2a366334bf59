"""Issue 33, part 4, the command line's outputs: what is not a regular file, the package's own files, two outputs at
one path, SIGTERM, and the folders a refused command made. Each refusal: exit 2, one stderr line, inputs (and the
node refused) unchanged, nothing left behind. (Writing's units: tests/test_writing.py; compare: tests/studies.)
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from exo_pin.cli import TERMINATED, main
from exo_pin.leg.actuators import ACTUATOR_DIR
from exo_pin.networks.checkpoint import PRETRAINED_DIR
from exo_pin.util.resources import URDF_DIR
from tests.test_cli_reliability import refused, snapshot

FAST = ["--controller", "pd", "--trajectory", "paper:sequential:300"]  # 0.3 s of Fig 10's first movement


def nodes(tmp_path: Path) -> dict[str, Path]:
    """A FIFO, a symbolic link to a file, a dangling link and, where allowed, a character device like /dev/null."""
    out = {"fifo": tmp_path / "fifo", "link": tmp_path / "link", "dangling": tmp_path / "dangling"}
    os.mkfifo(out["fifo"])
    (tmp_path / "target.urdf").write_text("the link's target\n")
    out["link"].symlink_to(tmp_path / "target.urdf")
    out["dangling"].symlink_to(tmp_path / "nowhere.urdf")
    try:
        os.mknod(tmp_path / "null", stat.S_IFCHR | 0o666, os.makedev(1, 3))
        out["device"] = tmp_path / "null"
    except OSError:
        pass
    return out


def kinds(folder: Path) -> dict:
    """Each entry's type and link target (lstat: a node replaced by a file shows)."""
    return {p.name: (stat.S_IFMT(os.lstat(p).st_mode), os.readlink(p) if p.is_symlink() else None)
            for p in sorted(folder.iterdir())}


# ---------------------------------------------------------------- an output that is not a regular file
@pytest.mark.parametrize("kind, needle", [("fifo", "is a FIFO (named pipe), not a regular file"),
                                          ("link", "is a symbolic link (to "), ("dangling", "is a symbolic link"),
                                          ("device", "is a device, not a regular file")])
def test_urdf_never_replaces_a_node_that_is_not_a_regular_file(capsys, tmp_path, kind, needle):
    made = nodes(tmp_path)
    if kind not in made:
        pytest.skip("no permission to make a device node")
    before = kinds(tmp_path)
    refused(capsys, ["urdf", "--output", made[kind]], f"--output: {made[kind]} {needle}", tmp_path / "target.urdf")
    assert kinds(tmp_path) == before  # the node as it was, no temporary beside it


def test_a_fifo_output_is_refused_at_once_not_waited_on(tmp_path):
    fifo = nodes(tmp_path)["fifo"]
    start = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "exo_pin.cli", "urdf", "--output", str(fifo)], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [
        f"exo-pin: error: --output: {fifo} is a FIFO (named pipe), not a regular file; exo_pin replaces only regular "
        "files"], res.stderr
    assert time.monotonic() - start < 120 and stat.S_ISFIFO(os.lstat(fifo).st_mode)


@pytest.mark.parametrize("args, name", [
    (["track", *FAST, "--output", "RUN"], "timeseries.csv"),
    (["track", *FAST, "--output", "RUN"], "metrics.json"),
    (["compare", "--modes", "sequential", "--no-robustness", "--no-plots", "--output", "RUN"], "report.md"),
    (["train", "--data", "RUN/../S.zarr", "--output", "RUN"], "model.json"),
])
def test_a_node_among_the_files_an_output_folder_writes_is_refused_before_any_work(capsys, tmp_path, args, name):
    run = tmp_path / "RUN"
    run.mkdir()
    os.mkfifo(run / name)
    before = kinds(run)
    refused(capsys, [a.replace("RUN", str(run)) for a in args], f"--output: {run / name} is a FIFO")
    assert kinds(run) == before


def test_a_link_to_an_output_folder_still_writes_into_it(capsys, tmp_path):
    """A folder named through a link is where the user asked to write; only a file's link is refused."""
    (tmp_path / "real").mkdir()
    (tmp_path / "via").symlink_to(tmp_path / "real", target_is_directory=True)
    assert main(["track", *FAST, "--output", str(tmp_path / "via")]) == 0
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == ["metrics.json", "timeseries.csv"]
    assert (tmp_path / "via").is_symlink()


# ---------------------------------------------------------------- the package's own files
@pytest.fixture()
def shipped():
    """The package files these tests aim at, restored if a test wrote over them (it must not)."""
    files = [URDF_DIR / "coefficients" / "paper.yaml", ACTUATOR_DIR / "default.yaml",
             *sorted((PRETRAINED_DIR / "lagrangian").iterdir())]
    saved = {p: p.read_bytes() for p in files}
    yield files
    for p, data in saved.items():
        if not p.is_file() or p.read_bytes() != data:
            p.unlink(missing_ok=True)
            p.write_bytes(data)
            pytest.fail(f"{p} was written")


@pytest.mark.parametrize("args, needle", [
    (["urdf", "--output", URDF_DIR / "coefficients" / "paper.yaml"],  # the default --coefficients paper
     f"--output: {URDF_DIR / 'coefficients' / 'paper.yaml'} is the input --coefficients paper"),
    (["urdf", "--actuators", "default", "--output", ACTUATOR_DIR / "default.yaml"],
     f"--output: {ACTUATOR_DIR / 'default.yaml'} is the input --actuators default"),
    (["track", *FAST, "--digital", "--output", ACTUATOR_DIR], "holds the input --actuators default"),  # --digital's
    (["inspect", "--output", PRETRAINED_DIR / "lagrangian"], "is the input --network lagrangian"),
    (["urdf", "--coefficients", "winter", "--output", URDF_DIR / "coefficients" / "paper.yaml"],
     "lies inside exo_pin's installed package"),
    (["train", "--data", "STORE", "--output", PRETRAINED_DIR / "lagrangian"], "lies inside exo_pin's installed package"),
    (["track", *FAST, "--output", PRETRAINED_DIR.parent / "new_run"], "lies inside exo_pin's installed package"),
])
def test_nothing_writes_inside_the_installed_package(capsys, tmp_path, shipped, args, needle):
    args = [tmp_path / "S.zarr" if a == "STORE" else a for a in args]
    before = snapshot(URDF_DIR, PRETRAINED_DIR)
    refused(capsys, args, needle)
    assert snapshot(URDF_DIR, PRETRAINED_DIR) == before and not (PRETRAINED_DIR.parent / "new_run").exists()


# ---------------------------------------------------------------- two outputs at one path
@pytest.mark.parametrize("args, needle", [
    (["track", *FAST, "--output", "D/RUN", "--mot", "D/RUN/timeseries.csv"],
     "--mot: D/RUN/timeseries.csv is the timeseries.csv that --output D/RUN writes"),
    (["track", *FAST, "--output", "D/RUN", "--mot", "D/RUN/metrics.json"], "is the metrics.json that --output"),
    (["track", *FAST, "--output", "D/RUN", "--mot", "D/RUN"], "--mot: D/RUN is --output's folder"),
    (["view", "x.csv", "--mot", "D/X", "--html", "D/X"], "--mot: D/X is also --html's output"),
    (["reproduce", "paper", "--output", "D/W", "--work", "D/W"], "--work: D/W is also --output's folder"),
])
def test_two_outputs_at_one_path_are_refused_before_any_work(capsys, tmp_path, args, needle):
    args = [a.replace("D/", f"{tmp_path}/") for a in args]
    refused(capsys, args, needle.replace("D/", f"{tmp_path}/"))
    assert list(tmp_path.iterdir()) == []


def test_view_never_writes_its_motion_over_its_default_page(capsys, tmp_path):
    run = tmp_path / "RUN"
    assert main(["track", *FAST, "--output", str(run)]) == 0
    capsys.readouterr()
    refused(capsys, ["view", run, "--open", "--html", "", "--mot", run / "replay.html"],
            f"--mot: {run / 'replay.html'} is also --html's output", run)
    assert sorted(p.name for p in run.iterdir()) == ["metrics.json", "timeseries.csv"]


# ---------------------------------------------------------------- a refusal leaves no folder it made
def test_a_refused_command_removes_the_folders_its_output_check_made(capsys, tmp_path):
    out = tmp_path / "a" / "b" / "run"
    refused(capsys, ["track", "--controller", "pd", "--trajectory", "paper:sequential:1e9", "--output", out],
            "a movement takes at least 0.1 s")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "mine").mkdir()  # a folder the user made is the user's: kept, empty
    refused(capsys, ["track", "--controller", "pd", "--trajectory", "paper:sequential:1e9", "--output",
                     tmp_path / "mine"], "a movement takes at least 0.1 s")
    assert [p.name for p in tmp_path.iterdir()] == ["mine"]


def test_a_refusal_after_the_first_output_was_checked_removes_its_folder(capsys, tmp_path):
    os.mkfifo(tmp_path / "fifo.mot")
    refused(capsys, ["track", *FAST, "--output", tmp_path / "new", "--mot", tmp_path / "fifo.mot"], "is a FIFO")
    assert [p.name for p in tmp_path.iterdir()] == ["fifo.mot"]


# ---------------------------------------------------------------- SIGTERM
def test_sigterm_stops_a_run_as_ctrl_c_does(tmp_path):
    """``kill PID`` during a simulation: exit 143, one line, no temporary, and the empty run folder not left."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "exo_pin.cli", "track", "--controller", "ctc", "--trajectory",
                             "walking:slow:600", "--output", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()  # "track: ..." comes just before the simulation
        assert first.startswith("track: "), first
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == TERMINATED == 143, err
    lines = err.strip().splitlines()
    assert lines[-1] == "exo-pin: terminated" and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- `ulimit -f 0`
def test_ulimit_f_0_with_stderr_a_file_still_exits_2_and_leaves_no_folder(tmp_path):
    """Under ``ulimit -f 0`` a stderr that is a file cannot take the line; the status says it (2, not 1)."""
    import resource

    err = tmp_path / "err.txt"
    with open(err, "w") as f:
        res = subprocess.run([sys.executable, "-m", "exo_pin.cli", "track", *FAST, "--output", str(tmp_path / "run")],
                             stdout=subprocess.DEVNULL, stderr=f, timeout=300, cwd=tmp_path,
                             preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0)))
    assert res.returncode == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["err.txt"]


def test_a_write_the_os_names_no_file_for_is_named_by_where_numba_caches(monkeypatch):
    """numba's cache save raises EFBIG without a file name: the line names the cache folder, not ``None``."""
    import errno

    from exo_pin.cli import _unnamed_file

    scope: dict = {}
    exec(compile("def save():\n    raise OSError(errno.EFBIG, 'File too large')\n",
                 "/x/site-packages/numba/core/caching.py", "exec"), {"errno": errno}, scope)
    monkeypatch.setenv("NUMBA_CACHE_DIR", "/the/cache")
    try:
        scope["save"]()
    except OSError as exc:
        assert _unnamed_file(exc) == "/the/cache"
    assert _unnamed_file(OSError(errno.EFBIG, "File too large")) is None
    from exo_pin.util.writing import write_error

    assert str(write_error(OSError(errno.EFBIG, "File too large"))) == "cannot write a file: File too large"

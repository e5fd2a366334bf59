"""exo_pin.util.writing: every write lands whole or not at all, and the file system's refusals are one error naming the path."""

from __future__ import annotations

import errno
import json
import os
import resource
import subprocess
import sys

import pytest

from exo_pin.errors import ExoPinError, WriteError
from exo_pin.util import writing


def test_a_write_replaces_the_file_whole_and_leaves_no_temporary(tmp_path):
    p = tmp_path / "a.json"
    p.write_text("old", encoding="utf-8")
    writing.write_json(p, {"x": 1})
    assert json.loads(p.read_text()) == {"x": 1}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.json"]


def test_an_exception_inside_the_block_keeps_the_old_file(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old", encoding="utf-8")
    with pytest.raises(RuntimeError), writing.replacing(p) as tmp:
        tmp.write_text("half", encoding="utf-8")
        assert tmp.suffix == ".txt" and tmp.name.startswith(".")
        raise RuntimeError("killed")
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["a.txt"]


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EFBIG, errno.EACCES, errno.EROFS])
def test_the_file_systems_refusals_become_a_write_error_naming_the_path(tmp_path, code):
    p = tmp_path / "a.csv"
    with pytest.raises(WriteError) as info, writing.replacing(p) as tmp:
        tmp.write_text("x", encoding="utf-8")
        raise OSError(code, os.strerror(code))
    assert info.value.file == str(p) and str(p) in str(info.value) and os.strerror(code) in str(info.value)
    assert isinstance(info.value, ExoPinError) and list(tmp_path.iterdir()) == []


def test_other_os_errors_are_not_disguised(tmp_path):
    with pytest.raises(OSError) as info, writing.replacing(tmp_path / "a"):
        raise OSError(errno.EIO, "io")
    assert not isinstance(info.value, WriteError)
    assert writing.write_error(OSError(errno.EIO, "io")) is None


def test_a_real_file_size_limit_leaves_nothing_half_written(tmp_path):
    """``ulimit -f`` in a child: the write fails with EFBIG (Python ignores SIGXFSZ) and the old file stays."""
    p = tmp_path / "big.txt"
    p.write_text("old", encoding="utf-8")
    code = (f"import resource; resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
            f"from exo_pin.util import writing\n"
            f"from exo_pin.errors import WriteError\n"
            f"try:\n    writing.write_text({str(p)!r}, 'x' * 100_000)\n"
            f"except WriteError as e:\n    print('refused', e.file)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (1 << 20, 1 << 20)))
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == f"refused {p}"
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["big.txt"]


def test_figures_are_saved_in_their_suffixs_format(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1])
    writing.save_figure(fig, tmp_path / "f.png", dpi=50)
    plt.close(fig)
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["f.png"]


# ---------------------------------------------------------------- issue 33: what is not a regular file, stale temporaries
def _dead_pid() -> int:
    """The pid of a process that has ended (a child, waited for)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait(timeout=60)
    return child.pid


def _nodes(tmp_path):
    """A FIFO, a symbolic link to a file, a folder and (where allowed) a character device like /dev/null."""
    import stat

    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "target.txt").write_text("target", encoding="utf-8")
    (tmp_path / "link").symlink_to(tmp_path / "target.txt")
    (tmp_path / "folder").mkdir()
    nodes = ["fifo", "link", "folder"]
    try:
        os.mknod(tmp_path / "null", stat.S_IFCHR | 0o666, os.makedev(1, 3))
        nodes.append("null")
    except (PermissionError, OSError):
        pass
    return nodes


def _kinds(tmp_path) -> dict:
    return {p.name: (os.lstat(p).st_mode, os.readlink(p) if p.is_symlink() else None) for p in tmp_path.iterdir()}


def test_a_write_never_replaces_what_is_not_a_regular_file(tmp_path):
    nodes = _nodes(tmp_path)
    before = _kinds(tmp_path)
    for name in nodes:
        with pytest.raises(WriteError, match="only a regular file is ever replaced") as info:
            writing.write_text(tmp_path / name, "x")
        assert info.value.file == str(tmp_path / name)
        assert writing.not_regular(tmp_path / name) is not None
    assert _kinds(tmp_path) == before  # every node as it was, no temporary beside it
    assert (tmp_path / "target.txt").read_text() == "target"
    assert writing.not_regular(tmp_path / "target.txt") is None and writing.not_regular(tmp_path / "absent") is None


def test_a_node_made_while_the_file_is_written_is_not_replaced(tmp_path):
    p = tmp_path / "a.csv"
    with pytest.raises(WriteError, match="FIFO"), writing.replacing(p) as tmp:
        tmp.write_text("x", encoding="utf-8")
        os.mkfifo(p)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.csv"] and writing.not_regular(p) == "a FIFO (named pipe)"


def test_stale_temporaries_of_dead_processes_are_swept_and_nothing_else(tmp_path):
    dead, alive = _dead_pid(), os.getppid()
    names = {f".timeseries.{dead}.tmp.csv": False,       # this file's, its process gone: swept
             f".timeseries.{alive}.tmp.csv": True,       # a live process's: kept
             f".metrics.{dead}.tmp.json": True,          # another file's: kept (swept when that file is written)
             f"timeseries.{dead}.tmp.csv": True,         # not hidden: not our pattern
             f".timeseries.{dead}.tmp.csv.bak": True,    # not exactly the pattern
             f".timeseries.x{dead}.tmp.csv": True,
             "notes.txt": True}
    for name in names:
        (tmp_path / name).write_text("old", encoding="utf-8")
    (tmp_path / f".timeseries.{dead + 1}.tmp.csv").symlink_to(tmp_path / "notes.txt")  # a link: never removed
    writing.write_text(tmp_path / "timeseries.csv", "t\n")
    kept = {p.name for p in tmp_path.iterdir()}
    assert kept == {n for n, keep in names.items() if keep} | {"timeseries.csv", f".timeseries.{dead + 1}.tmp.csv"}
    writing.write_json(tmp_path / "metrics.json", {})
    assert f".metrics.{dead}.tmp.json" not in {p.name for p in tmp_path.iterdir()}


def test_a_sigkill_mid_write_leaves_a_temporary_that_the_next_write_removes(tmp_path):
    p = tmp_path / "timeseries.csv"
    p.write_text("old", encoding="utf-8")
    code = (f"import os, signal\nfrom exo_pin.util import writing\n"
            f"with writing.replacing({str(p)!r}) as tmp:\n"
            f"    tmp.write_text('half', encoding='utf-8')\n    os.kill(os.getpid(), signal.SIGKILL)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == -9
    left = [x.name for x in tmp_path.iterdir() if x.name != "timeseries.csv"]
    assert len(left) == 1 and left[0].startswith(".timeseries.") and left[0].endswith(".tmp.csv")
    assert p.read_text() == "old"
    writing.write_text(p, "new")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["timeseries.csv"] and p.read_text() == "new"


def test_sigterm_inside_a_write_removes_its_temporary(tmp_path):
    """The command line handles SIGTERM as SIGINT: the write's clean-up runs, exit status 143."""
    p = tmp_path / "timeseries.csv"
    code = (f"import os, signal, sys, time\nfrom exo_pin.util import writing\nfrom exo_pin.cli import Terminated, _signals\n"
            f"with _signals():\n    try:\n        with writing.replacing({str(p)!r}) as tmp:\n"
            f"            tmp.write_text('half', encoding='utf-8')\n            os.kill(os.getpid(), signal.SIGTERM)\n"
            f"            time.sleep(30)\n    except Terminated:\n        sys.exit(143)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 143, res.stderr
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- issue 33: a set of files replaced whole
def _old_set(folder):
    (folder / "runs" / "a").mkdir(parents=True)
    (folder / "runs" / "a" / "timeseries.csv").write_text("old run", encoding="utf-8")
    (folder / "report.md").write_text("old report", encoding="utf-8")
    (folder / "old_figure.png").write_text("old figure", encoding="utf-8")
    (folder / "mine.txt").write_text("the user's", encoding="utf-8")


def _tree(folder) -> dict:
    return {str(p.relative_to(folder)): p.read_text() if p.is_file() else "dir" for p in sorted(folder.rglob("*"))}


def test_an_interrupted_staged_write_leaves_the_folder_as_it_was(tmp_path):
    _old_set(tmp_path)
    before = _tree(tmp_path)
    with pytest.raises(KeyboardInterrupt), writing.staged(tmp_path, "comparison", replaces=["old_figure.png"]) as stage:
        assert stage.parent == tmp_path and stage.name == f".comparison.{os.getpid()}.tmp"
        (stage / "runs" / "b").mkdir(parents=True)
        writing.write_text(stage / "runs" / "b" / "timeseries.csv", "new run")
        raise KeyboardInterrupt
    assert _tree(tmp_path) == before


def test_a_staged_write_replaces_the_old_set_and_keeps_the_rest(tmp_path):
    _old_set(tmp_path)
    with writing.staged(tmp_path, "comparison", replaces=["old_figure.png"]) as stage:
        (stage / "runs" / "b").mkdir(parents=True)
        writing.write_text(stage / "runs" / "b" / "timeseries.csv", "new run")
        writing.write_text(stage / "report.md", "new report")
        assert writing.incomplete(stage) is None
    assert _tree(tmp_path) == {"mine.txt": "the user's", "report.md": "new report", "runs": "dir", "runs/b": "dir",
                               "runs/b/timeseries.csv": "new run"}


def test_a_failure_among_the_renames_is_undone(tmp_path, monkeypatch):
    _old_set(tmp_path)
    before = _tree(tmp_path)
    real, calls = os.replace, []

    def flaky(a, b):
        calls.append((a, b))
        if str(a).endswith(".tmp/runs"):  # the new runs/ going into place: the old ones are aside by now
            assert writing.incomplete(tmp_path / "runs") == tmp_path / writing.INCOMPLETE
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(a, b)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(WriteError, match="No space left"), writing.staged(tmp_path, "comparison") as stage:
        (stage / "runs").mkdir()
        (stage / "report.md").write_text("new report", encoding="utf-8")
    assert _tree(tmp_path) == before and calls


def test_a_staged_entry_never_replaces_a_node_of_another_kind(tmp_path):
    os.mkfifo(tmp_path / "report.md")
    with pytest.raises(WriteError, match="FIFO"), writing.staged(tmp_path, "comparison") as stage:
        (stage / "report.md").write_text("new", encoding="utf-8")
    assert writing.not_regular(tmp_path / "report.md") == "a FIFO (named pipe)"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md"]


def test_a_dead_processs_stage_is_swept(tmp_path):
    dead = _dead_pid()
    for kind in ("tmp", "old"):
        (tmp_path / f".comparison.{dead}.{kind}" / "runs").mkdir(parents=True)
    (tmp_path / f".comparison.{os.getppid()}.tmp").mkdir()  # a live one's: kept
    with writing.staged(tmp_path, "comparison") as stage:
        (stage / "report.md").write_text("new", encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == [f".comparison.{os.getppid()}.tmp", "report.md"]

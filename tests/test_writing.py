"""exo_pin.writing: every write lands whole or not at all, and the file system's refusals are one error naming the path."""

from __future__ import annotations

import errno
import json
import os
import resource
import subprocess
import sys

import pytest

from exo_pin import writing
from exo_pin.errors import ExoPinError, WriteError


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
            f"from exo_pin import writing\n"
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

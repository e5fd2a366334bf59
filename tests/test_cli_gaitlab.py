"""Gait-lab files on the command line: `track`, `view` and `compare` take .mot/.sto/.c3d with --side, --mapping,
--gaps, say the file's reading once, and write the motion back as an OpenSim .mot (--mot)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from exo_pin.cli import main
from exo_pin.motion.files import write_csv
from exo_pin.motion.gaitlab import read_c3d, read_storage
from exo_pin.util.resources import JOINT_NAMES

from .motion.test_gaitlab import PELVIS, T, angles_deg, expected, opensim_columns, write_c3d, write_storage

T_RUN = T[:61]  # 0.6 s at 100 Hz


def one_line_refusal(capsys, args, needle) -> str:
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def walk_mot(tmp_path_factory):
    cols = {**PELVIS, **opensim_columns("gait2392")}
    cols = {k: v[:T_RUN.size] for k, v in cols.items()}
    return write_storage(tmp_path_factory.mktemp("lab") / "walk.mot", cols, t=T_RUN)


@pytest.fixture(scope="module")
def tracked(walk_mot, tmp_path_factory):
    """`track --controller pd` on the gait2392 .mot with --mot: (exit status, stderr, run folder, the .mot written)."""
    import contextlib
    import io

    root = tmp_path_factory.mktemp("track")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["track", "--controller", "pd", "--trajectory", str(walk_mot), "--output", str(root / "run"),
                     "--mot", str(root / "actual.mot")])
    return code, err.getvalue(), root / "run", root / "actual.mot"


def test_track_a_mot_says_its_mapping_once_and_writes_the_run(tracked):
    code, err, run, _ = tracked
    assert code == 0, err
    lines = [x for x in err.splitlines() if x.startswith("trajectory walk.mot: ")]
    assert len(lines) == 1, err
    assert "OpenSim gait2392/gait2354 (right leg, inDegrees=yes)" in lines[0]
    assert "knee_angle_r -> knee_flexion (x -1)" in lines[0] and "held at 0: knee_rotation" in lines[0]
    assert "ignored: pelvis_tilt" in lines[0]
    m = json.loads((run / "metrics.json").read_text())
    assert m["controller"] == "pd" and not m["diverged"] and m["duration_s"] == pytest.approx(0.6)
    assert max(m["max_abs_error_deg"]) < 2.0
    data = np.loadtxt(run / "timeseries.csv", delimiter=",", skiprows=1)
    # the reference (q_ref1..7) is the file's closed-form angles at the control rate, knee flexion positive
    ref = data[:, 1:8]
    want = expected(angles_deg(data[:, 0]), t=data[:, 0])
    np.testing.assert_allclose(ref, want, atol=math.radians(0.05))
    assert ref[:, JOINT_NAMES.index("knee_flexion")].min() > math.radians(9)


def test_track_mot_is_the_runs_actual_motion_with_the_exos_names(tracked):
    code, _, run, mot = tracked
    assert code == 0
    head = mot.read_text().splitlines()[6]
    assert head.split("\t") == ["time", *JOINT_NAMES]
    data = np.loadtxt(run / "timeseries.csv", delimiter=",", skiprows=1)
    back = read_storage(mot)
    np.testing.assert_allclose(back.t, data[:, 0], atol=1e-9)
    np.testing.assert_allclose(back.q, data[:, 8:15], atol=1e-8)  # q1..q7 (timeseries.csv keeps 10 digits)


def test_view_with_only_mot_writes_the_motion_and_builds_no_page(tracked, tmp_path, capsys):
    _, _, run, _ = tracked
    out = tmp_path / "view.mot"
    assert main(["view", str(run), "--mot", str(out)]) == 0
    assert "wrote " in capsys.readouterr().err
    assert not (run / "replay.html").exists()
    data = np.loadtxt(run / "timeseries.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(read_storage(out).q, data[:, 8:15], atol=1e-8)


def test_view_converts_a_c3d_to_the_exos_mot(tmp_path, capsys):
    path, _, q = write_c3d(tmp_path / "lab.c3d", side="L", gaps=[("LKneeAngles", 30, 3)])
    out = tmp_path / "lab_exo.mot"
    assert main(["view", str(path), "--side", "left", "--gaps", "fill", "--mot", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("trajectory lab.c3d: C3D Plug-in Gait angles (left leg") == 1
    assert "gaps filled: 2 gaps, 6 samples" in err
    np.testing.assert_allclose(read_storage(out).q, read_c3d(path, side="left", gaps="fill").q, atol=1e-9)
    np.testing.assert_allclose(read_storage(out).q, q, atol=math.radians(0.1))


def test_bad_gaitlab_input_is_one_line_and_status_2(walk_mot, tmp_path, capsys):
    csv = write_csv(read_storage(walk_mot), tmp_path / "walk.csv", derivatives=False)
    out = tmp_path / "r"
    one_line_refusal(capsys, ["track", "--controller", "pd", "--trajectory", csv, "--side", "left", "--output", out],
                     "exo-pin: error: --side: --side left applies only to gait-lab files (.mot, .sto, .c3d)")
    bad = tmp_path / "bad.yaml"
    bad.write_text("knee_angle_r: {joint: knee_flexion, sign: 3}\n")
    one_line_refusal(capsys, ["track", "--controller", "pd", "--trajectory", walk_mot, "--mapping", bad, "--output", out],
                     f"--mapping: {bad}: column knee_angle_r, field sign: expected 1 or -1, got 3")
    one_line_refusal(capsys, ["compare", "--controllers", "pd", "--trajectory", walk_mot, "--mapping", bad,
                              "--output", out], "field sign: expected 1 or -1")
    one_line_refusal(capsys, ["compare", "--controllers", "pd", "--side", "left", "--output", out],
                     "--side: applies to the gait-lab files of --trajectory, and none is given")
    one_line_refusal(capsys, ["track", "--controller", "pd", "--trajectory", walk_mot, "--output", out,
                              "--mot", walk_mot], f"--mot: {walk_mot} is the input --trajectory {walk_mot}")
    one_line_refusal(capsys, ["view", out.parent, "--side", "left", "--mot", tmp_path / "x.mot"],
                     "--side: applies to a gait-lab trajectory file, not to the run folder")


# ---------------------------------------------------------------- hostile input (issue 33)
@pytest.mark.parametrize("kind", ["csv", "mot"])
def test_a_zigzag_file_is_refused_in_one_line_naming_its_column(tmp_path, capsys, kind):
    """A joint at +-143 deg every sample was smoothed to about 0 and tracked (issue 33): with the limits off
    (``--limits warn``), ``track`` refuses it, naming the file's column, the rows and the departure."""
    flip = 143.0 * (-1.0) ** np.arange(T.size)
    if kind == "csv":
        q = np.zeros((T.size, 7))
        q[:, 1] = np.radians(flip)
        path = tmp_path / "zigzag.csv"
        np.savetxt(path, np.column_stack([T, q]), delimiter=",", comments="",
                   header="t," + ",".join(f"q{j}" for j in range(1, 8)))
        column = "column q2"
    else:
        cols = {**PELVIS, **opensim_columns("gait2392"), "hip_flexion_r": flip}
        path = write_storage(tmp_path / "zigzag.mot", cols)
        column = "column hip_flexion_r (hip_flexion)"
    line = one_line_refusal(capsys, ["track", "--controller", "pd", "--trajectory", path, "--limits", "warn",
                                     "--output", tmp_path / "run"],
                            f"exo-pin: error: {path}: {column}: no smooth curve follows the samples")
    assert " deg at row " in line and "the samples alternate faster than a joint moves" in line, line
    assert not (tmp_path / "run").exists()


_MEASURE = (
    "import os, resource, subprocess, sys\n"
    "cap = 6 * 2 ** 30\n"
    "r = subprocess.run([sys.executable, '-m', 'exo_pin.cli', *sys.argv[1:]], stdout=subprocess.DEVNULL,\n"
    "                   preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_AS, (cap, cap)))\n"
    "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024, file=sys.stdout)\n"
)
"""A small parent of the command's own: a child's peak RSS (``ru_maxrss``) counts its parent's resident memory at
the fork (Linux keeps it across ``execve``), so measured from the test process it reads the test worker's
gigabytes; from this interpreter without exo_pin, about 10 MB."""


def bounded_cli(args, cwd, timeout_s=60.0):
    """``exo-pin ARGS`` in a child process, killed past ``timeout_s`` and held to 6 GiB of address space (a regression
    fails the test, not the machine): (exit status, stderr, peak RSS bytes, seconds). The peak is the command's own,
    measured by a small parent of its own (:data:`_MEASURE`)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    start = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-c", _MEASURE, *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        return -signal.SIGKILL, err, 0, time.monotonic() - start
    code, peak = (int(x) for x in out.split())
    return code, err, peak, time.monotonic() - start


def tree(root) -> dict:
    """Every entry under ``root``: its kind and, for a file, its bytes."""
    import stat

    out = {}
    for p in sorted(root.rglob("*")):
        mode = p.lstat().st_mode
        out[str(p)] = p.read_bytes() if stat.S_ISREG(mode) else stat.S_IFMT(mode)
    return out


@pytest.mark.parametrize("case", ["fifo.mot", "fifo.csv", "fifo.c3d", "zero.mot", "bomb"])
def test_hostile_trajectory_files_are_refused_at_once_in_one_line(walk_mot, tmp_path, case):
    import os

    from .motion.test_mappings import BOMB

    if case.startswith("fifo"):
        os.mkfifo(tmp_path / case)  # opened, it would wait for a writer for ever
        args = ["view", tmp_path / case, "--mot", tmp_path / "out.mot"]
        needle = f"--trajectory: {tmp_path / case} is a FIFO (named pipe); give a regular file"
    elif case == "zero.mot":
        (tmp_path / case).symlink_to("/dev/zero")  # read, it never ends and fills the memory
        args = ["track", "--controller", "pd", "--trajectory", tmp_path / case, "--output", tmp_path / "run"]
        needle = f"--trajectory: {tmp_path / case} is a device; give a regular file"
    else:
        (tmp_path / "bomb.yaml").write_text(BOMB)  # walked or shown, 43 million items: 3 GB and a minute
        (tmp_path / "walk.mot").write_bytes(walk_mot.read_bytes())
        args = ["track", "--controller", "pd", "--trajectory", tmp_path / "walk.mot", "--mapping", tmp_path / "bomb.yaml",
                "--output", tmp_path / "run"]
        needle = "bomb.yaml, line "  # and column: not valid YAML, an alias that expands
    before = tree(tmp_path)
    code, err, peak, seconds = bounded_cli(args, tmp_path)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("exo-pin: error: "), err
    assert needle in lines[0] and (case != "bomb" or "not valid YAML: " in lines[0] and "alias" in lines[0]), lines[0]
    assert tree(tmp_path) == before  # the input as it was, nothing left behind (no run folder, no .mot)
    assert seconds < 45 and peak < 1.5 * 2 ** 30, (seconds, peak)  # an interpreter with exo_pin loaded: ~0.4 GB, 3 s


def test_parsing_a_large_file_takes_about_twice_its_size_in_memory(tmp_path):
    """A 20 MB .mot and CSV parsed in a child process: the peak RSS rises by under 3 times the file (a list of
    Python cells took 14 times: 580 MiB for a 42 MiB .mot)."""
    import subprocess
    import sys

    cols = {**PELVIS, **opensim_columns("gait2392"), **opensim_columns("gait2392", "l")}
    row = "\t".join(["0.01"] + [f"{v[7]:.8f}" for v in cols.values()]) + "\n"
    n = 20 * 2 ** 20 // len(row)
    head = "\n".join(["Coordinates", "version=1", f"nRows={n}", f"nColumns={len(cols) + 1}", "inDegrees=yes",
                      "endheader", "\t".join(["time", *cols])]) + "\n"
    (tmp_path / "big.mot").write_bytes((head + row * n).encode())
    line = ",".join(["0.01"] + ["0.123456789012345"] * 21) + "\n"
    header = ",".join(["t", *(f"{p}{j}" for p in ("q", "qd", "qdd") for j in range(1, 8))]) + "\n"
    (tmp_path / "big.csv").write_bytes((header + line * (20 * 2 ** 20 // len(line))).encode())
    driver = (
        "import resource, sys\n"
        "from exo_pin.motion.labfiles import storage_table\n"
        "from exo_pin.motion.files import _read_table\n"
        "from pathlib import Path\n"
        "peak = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
        "base = peak(); table = storage_table(sys.argv[1]); x = table.read('knee_angle_r')\n"
        "mot = peak() - base; del table, x\n"
        "base = peak(); data = _read_table(Path(sys.argv[2]), 7, 'path')[0]\n"
        "print(mot, peak() - base, data.shape[0])\n")
    out = subprocess.run([sys.executable, "-c", driver, tmp_path / "big.mot", tmp_path / "big.csv"], capture_output=True,
                         text=True, timeout=120, check=True).stdout.split()
    mot, csv, rows = (int(x) for x in out)
    assert rows == 20 * 2 ** 20 // len(line)
    assert mot < 3 * (tmp_path / "big.mot").stat().st_size, mot
    assert csv < 3 * (tmp_path / "big.csv").stat().st_size, csv


def test_the_gait_lab_fixes_on_the_command_line(tmp_path, capsys):
    from .motion.test_c3dfiles import patch_c3d

    # a Nexus C3D whose angles carry a suffix and start late: read, trimmed, and both said in the one line
    path, _, q = write_c3d(tmp_path / "nexus.c3d", suffix="V", gaps=[("RHipAnglesV", 0, 10)])
    out = tmp_path / "nexus_exo.mot"
    assert main(["view", str(path), "--gaps", "trim", "--mot", str(out)]) == 0
    err = capsys.readouterr().err
    line = next(x for x in err.splitlines() if x.startswith("trajectory nexus.c3d: "))
    assert "RKneeAnglesV.X -> knee_flexion" in line and "gaps trimmed: cut frames 1-10 (0.1 s) at the start" in line
    np.testing.assert_allclose(read_storage(out).q, q[10:], atol=1e-6)
    # POINT:FRAMES past the data: one line naming both counts, nothing written
    bad = patch_c3d(path, tmp_path / "frames.c3d", point_frames=150)
    one_line_refusal(capsys, ["view", bad, "--gaps", "trim", "--mot", tmp_path / "f.mot"],
                     "POINT:FRAMES says 150 frames, its header 101 (frames 1-101)")
    assert not (tmp_path / "f.mot").exists()
    # an offset YAML 1.1 reads as text, as the number it is
    mapping = tmp_path / "m.yaml"
    mapping.write_text("RKneeAnglesV.X: {joint: knee_flexion, offset_deg: 1e300}\n")
    one_line_refusal(capsys, ["view", path, "--gaps", "trim", "--mapping", mapping, "--mot", tmp_path / "f.mot"],
                     "field offset_deg: 1e+300 deg is more than half a turn")

"""Issue 22's kinds, command-line side: an output that is an input, motions too short or too large,
files that are not what they claim, and a full disk. Each refusal: exit 2, one stderr line, inputs
byte-identical afterwards. (The stores' and the trainings' kinds: tests/dataset, tests/training.)
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exo_pin.cli import main
from exo_pin.motion.files import write_csv
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.networks.checkpoint import PRETRAINED_DIR


def snapshot(*roots: Path) -> dict[str, str]:
    """Every file under ``roots``: path -> sha256 (links followed), and the folders' listings."""
    out = {}
    for root in roots:
        root = Path(root)
        files = [root] if root.is_file() else sorted(p for p in root.rglob("*"))
        for p in files:
            out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


def refused(capsys, args, needle, *inputs) -> str:
    """Run ``args`` in process; assert exit 2, one stderr line holding ``needle``, ``inputs`` unchanged."""
    before = snapshot(*inputs)
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert needle in lines[0], lines[0]
    assert snapshot(*inputs) == before
    return lines[0]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A `track` run folder (0.3 s of Fig 10's simultaneous movement at 100 deg/s)."""
    root = tmp_path_factory.mktemp("run")
    full = paper_motion("simultaneous", 100.0, 1000.0)
    motion = write_csv(Trajectory(full.t[:300], full.q[:300], full.qd[:300], full.qdd[:300]), root / "m.csv")
    assert main(["track", "--controller", "pd", "--trajectory", str(motion), "--output", str(root / "RUN")]) == 0
    return root / "RUN"


@pytest.fixture()
def checkpoint(tmp_path) -> Path:
    dst = tmp_path / "ckpt"
    shutil.copytree(PRETRAINED_DIR / "paper", dst)
    return dst


# ---------------------------------------------------------------- 1. an output that is also an input
def test_a_run_folder_is_not_overwritten_by_a_track_of_its_own_timeseries(capsys, run_dir):
    refused(capsys, ["track", "--controller", "pd", "--trajectory", run_dir / "timeseries.csv", "--output", run_dir],
            f"--output: {run_dir} holds the input --trajectory {run_dir}/timeseries.csv", run_dir)


def test_a_link_to_the_input_is_the_input(capsys, run_dir, tmp_path):
    link = tmp_path / "link"
    link.symlink_to(run_dir, target_is_directory=True)
    refused(capsys, ["track", "--controller", "pd", "--trajectory", link / "timeseries.csv", "--output", run_dir],
            "holds the input --trajectory", run_dir)
    hard = tmp_path / "hard.csv"
    os.link(run_dir / "timeseries.csv", hard)
    refused(capsys, ["view", run_dir / "timeseries.csv", "--html", hard], "is the input", run_dir)


@pytest.mark.parametrize("name", ["timeseries.csv", "metrics.json"])
def test_view_never_writes_its_page_over_what_it_reads(capsys, run_dir, name):
    refused(capsys, ["view", run_dir, "--html", run_dir / name], f"--html: {run_dir / name} is the input {run_dir}",
            run_dir)
    refused(capsys, ["view", run_dir / "timeseries.csv", "--html", run_dir / "timeseries.csv"], "is the input", run_dir)


def test_urdf_never_writes_over_its_coefficient_file(capsys, tmp_path):
    from exo_pin.util.resources import URDF_DIR

    mine = tmp_path / "A.yaml"
    shutil.copy(URDF_DIR / "coefficients" / "paper.yaml", mine)
    refused(capsys, ["urdf", "--coefficients", mine, "--output", mine], f"--output: {mine} is the input --coefficients",
            mine)


def test_evaluate_never_writes_over_the_checkpoint_it_scores(capsys, checkpoint, tmp_path):
    refused(capsys, ["evaluate", "--network", checkpoint, "--output", checkpoint / "model.json", "--test", tmp_path / "s"],
            f"--output: {checkpoint / 'model.json'} is the input --network {checkpoint}", checkpoint)


@pytest.mark.parametrize("out", ["S.zarr", "S.zarr/model"])
def test_train_never_writes_into_its_store(capsys, tmp_path, out):
    store = tmp_path / "S.zarr"
    store.mkdir()
    (store / "zarr.json").write_text("{}")
    refused(capsys, ["train", "--data", store, "--output", tmp_path / out], "the input --data", store)


def test_a_compare_into_the_folder_of_its_network_is_refused(capsys, checkpoint):
    refused(capsys, ["compare", "--network", checkpoint, "--output", checkpoint, "--modes", "sequential"],
            f"--output: {checkpoint} holds the input --network {checkpoint}", checkpoint)


def test_a_page_beside_its_inputs_is_fine(capsys, run_dir):
    assert main(["view", str(run_dir), "--html", str(run_dir / "page.html")]) == 0
    assert (run_dir / "page.html").stat().st_size > 100_000
    (run_dir / "page.html").unlink()


def test_every_option_that_reads_a_path_is_known_to_the_check():
    """A new option that reads a file must join options.INPUTS, or its outputs could overwrite it."""
    import argparse

    from exo_pin.cli import build_parser
    from exo_pin.cli.footprints import INPUTS

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    missing = []
    for name, p in sub.choices.items():
        outputs = {dest for dest, _ in p.get_default("outputs") or ()}
        for a in p._actions:
            meta = " ".join(a.metavar) if isinstance(a.metavar, tuple) else (a.metavar or "")
            reads = any(k in meta for k in ("FILE", "DIR", "STORE", ".csv", ".yaml")) or a.dest in ("coefficients", "network")
            if reads and a.dest not in outputs and a.dest not in INPUTS:
                missing.append(f"{name} {a.option_strings or a.dest}")
    assert missing == []


# ---------------------------------------------------------------- 7, 9. motions too short or too large
@pytest.mark.parametrize("args, needle", [
    (["--trajectory", "paper:sequential:1e9"],
     "--trajectory paper:sequential:1e9: lasts 2.36e-06 s; a movement takes at least 0.1 s"),
    (["--trajectory", "random:1:0.05"], "a movement takes at least 0.1 s"),
    (["--trajectory", "paper:sequential:1e-9"], "needs about"),
    (["--trajectory", "walking:fast:1e9"], "--trajectory walking:fast:1e9 at --control-rate 1000 Hz"),
    (["--trajectory", "gait:1:1e9"], "of memory; this machine has"),
    (["--trajectory", "paper:sequential:100", "--control-rate", "1e9"], "lower --control-rate or shorten the motion"),
    (["--trajectory", "paper:simultaneous:100", "--control-rate", "1"], "--control-rate: 1 Hz gives --trajectory"),
])
def test_track_refuses_motions_too_short_or_too_large_before_any_work(capsys, tmp_path, args, needle):
    out = tmp_path / "out" / "run"
    refused(capsys, ["track", "--controller", "pd", *args, "--output", out], needle)
    assert list(tmp_path.iterdir()) == []  # nothing written, and the folders the output check made are gone


def test_a_recording_spanning_a_million_seconds_is_refused_with_its_estimate(capsys, tmp_path):
    t = np.array([0.0, 5e5, 1e6])
    z = np.zeros((3, 7))
    f = write_csv(Trajectory(t, z + 0.1, z, z), tmp_path / "long.csv")
    msg = refused(capsys, ["track", "--controller", "pd", "--trajectory", f, "--output", tmp_path / "o"], "needs about", f)
    assert "1e+06 s" in msg and "--control-rate" in msg


@pytest.mark.parametrize("args, needle", [
    (["--walking-seconds", "1e9"], "--walking-seconds 1e+09 at --control-rate 1000 Hz"),
    (["--walking-seconds", "0.01"], "--walking-seconds 0.01: lasts 0.01 s"),
    (["--speed", "1e9", "--modes", "sequential"], "the sequential movement at --speed 1e+09: lasts"),
    (["--control-rate", "1e8", "--modes", "simultaneous"], "lower --control-rate"),
])
def test_compare_refuses_runs_that_cannot_fit_before_any_work(capsys, tmp_path, args, needle):
    refused(capsys, ["compare", *args, "--output", tmp_path / "c", "--no-robustness", "--no-plots", "--no-progress"], needle)


def test_view_lowers_a_frame_rate_above_the_runs_sampling(capsys, run_dir, tmp_path):
    page = tmp_path / "p.html"
    assert main(["view", str(run_dir), "--fps", "1e9", "--html", str(page)]) == 0
    err = capsys.readouterr().err
    assert "--fps 1e+09 is above the run's sampling rate: 1000 frames/s" in err
    assert 100_000 < page.stat().st_size < 50_000_000


def test_view_refuses_a_timeseries_with_values_that_are_not_finite(capsys, run_dir, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(run_dir, bad)
    lines = (bad / "timeseries.csv").read_text().splitlines()
    cells = lines[10].split(",")
    cells[8] = "nan"
    lines[10] = ",".join(cells)
    (bad / "timeseries.csv").write_text("\n".join(lines) + "\n")
    refused(capsys, ["view", bad, "--html", tmp_path / "p.html"], "timeseries.csv: line 11 holds values that are not finite",
            bad)
    assert not (tmp_path / "p.html").exists()


# ---------------------------------------------------------------- 10. files that are not what they claim
@pytest.mark.parametrize("text, needle", [
    ("a: [1, 2\nb: 3\n", "line 2, column 2: not valid YAML"),
    ("a: !!python/object/apply:os.system ['touch HACKED']\n",
     "line 1, column 4: not valid YAML: could not determine a constructor"),
    ("\xff\xfe", "not UTF-8 text"),
])
def test_a_coefficient_file_that_is_not_yaml_is_one_line(capsys, tmp_path, monkeypatch, text, needle):
    monkeypatch.chdir(tmp_path)
    f = tmp_path / "c.yaml"
    f.write_bytes(text.encode("latin-1"))
    refused(capsys, ["urdf", "--coefficients", f], needle, f)
    assert not (tmp_path / "HACKED").exists()


@pytest.mark.parametrize("metrics, needle", [
    ("{bad", "metrics.json: not JSON: Expecting property name enclosed in double quotes at line 1, column 2"),
    ("[" * 100_000 + "]" * 100_000, "metrics.json: JSON nested deeper"),
    ('{"subject": ' * 70 + "1" + "}" * 70, "metrics.json: JSON nested more than 64 levels deep"),
    ("[1, 2]", "metrics.json: expected an object at the top level of the JSON, got a list"),
    ('{"subject": {"height_m": "tall"}}', "'subject' must hold positive numbers"),
    ('{"subject": {"height_m": 9.0, "mass_kg": 70}}', "height_m: 9 m is outside the validity"),
])
def test_a_malformed_metrics_file_is_one_line(capsys, run_dir, tmp_path, metrics, needle):
    bad = tmp_path / "bad"
    shutil.copytree(run_dir, bad)
    (bad / "metrics.json").write_text(metrics)
    refused(capsys, ["view", bad, "--html", tmp_path / "p.html"], needle, bad)


# ---------------------------------------------------------------- 8. a full disk (a real file-size limit)
def limited(args, limit_bytes: int, cwd) -> subprocess.CompletedProcess:
    """``exo-pin ARGS`` in a child process under ``ulimit -f`` (RLIMIT_FSIZE)."""
    return subprocess.run([sys.executable, "-m", "exo_pin.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300,
                          preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes)))


def no_temporaries(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if ".tmp" in p.name)


@pytest.mark.parametrize("command, limit", [
    (["urdf", "--output", "u.urdf"], 4096),  # the URDF is about 14 kB
    (["track", "--controller", "pd", "--trajectory", "MOTION", "--output", "run"], 20_000),  # its table: about 150 kB
    (["track", "--controller", "pd", "--trajectory", "MOTION", "--output", "run"], 0),  # `ulimit -f 0`
])
def test_a_file_size_limit_is_one_line_and_leaves_nothing_half_written(tmp_path, run_dir, command, limit):
    shutil.copy(run_dir.parent / "m.csv", tmp_path / "m.csv")
    args = [str(tmp_path / "m.csv") if a == "MOTION" else a for a in command]
    res = limited(args, limit, tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr
    assert lines[-1].startswith("exo-pin: error: cannot write ") and lines[-1].endswith("File too large"), res.stderr
    assert sum("error" in ln for ln in lines) == 1 and "Traceback" not in res.stderr
    assert no_temporaries(tmp_path) == []
    written = tmp_path / args[-1]
    assert not written.is_file()
    assert not (written / "timeseries.csv").exists() and not (written / "metrics.json").exists()
    assert args[0] == "urdf" or not written.exists()  # the run folder the check made, left empty: removed
    if args[0] == "urdf":  # the same command with room to write completes (track's runs are tested elsewhere)
        assert limited(args, 1 << 30, tmp_path).returncode == 0 and written.is_file()


# ---------------------------------------------------------------- 12. library warnings wait for the run
def test_a_refusal_is_not_preceded_by_a_librarys_warning(capsys, monkeypatch, tmp_path):
    import warnings

    import exo_pin.cli.track as track

    real, calls = track.load_reference, []

    def noisy(*a, **k):
        calls.append(1)
        warnings.warn(f"scipy says something ({len(calls)})", RuntimeWarning, stacklevel=2)
        return real(*a, **k)

    monkeypatch.setattr(track, "load_reference", noisy)
    refused(capsys, ["track", "--controller", "pd", "--trajectory", "paper:sequential:1e9", "--output", tmp_path / "o"],
            "a movement takes at least")
    assert main(["track", "--controller", "pd", "--trajectory", "random:1:0.2", "--output", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert "RuntimeWarning: scipy says something (2)" in err  # shown after a run that went ahead


def test_metrics_json_of_a_run_is_valid_json(run_dir):
    assert json.loads((run_dir / "metrics.json").read_text())["subject"]["height_m"] > 1

"""Users' mistakes: exit 2 with one line naming what is wrong; nothing deleted; tracebacks only for bugs.

Every command runs in process through :func:`exo_pin.cli.main` (the console script's entry
point), so a case costs milliseconds; ``run`` returns the status and stderr.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import exo_pin
from exo_pin.cli import main
from exo_pin.motion.files import write_csv
from exo_pin.motion.movements import paper_motion
from exo_pin.motion.trajectory import Trajectory
from exo_pin.util.resources import URDF_DIR

PAPER_YAML = yaml.safe_load((URDF_DIR / "coefficients" / "paper.yaml").read_text())


def run(capsys, *args: str) -> tuple[int, str]:
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    return code, err


def one_line(err: str) -> bool:
    """One error line (status lines such as ``generate: 1 runs ...`` may come before it), no traceback."""
    lines = [ln for ln in err.strip().splitlines() if "error:" in ln]
    return len(lines) == 1 and "Traceback" not in err and err.strip().splitlines()[-1] == lines[0]


def short_motion(tmp_path, name="m.csv", rate=100.0, seconds=0.3):
    full = paper_motion("simultaneous", 100.0, rate)
    n = int(seconds * rate)
    return write_csv(Trajectory(full.t[:n], full.q[:n], full.qd[:n], full.qdd[:n]), tmp_path / name, derivatives=False)


def coefficients_file(tmp_path, mutate) -> str:
    data = json.loads(json.dumps(PAPER_YAML))
    data = mutate(data)
    path = tmp_path / "c.yaml"
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data), encoding="utf-8")
    return str(path)


def set_value(key_path, value):
    def mutate(d):
        node = d
        for k in key_path[:-1]:
            node = node[k]
        node[key_path[-1]]["value"] = value
        return d
    return mutate


THIGH = ("segments", "thigh")


@pytest.mark.parametrize(("mutate", "needle"), [
    (set_value(THIGH + ("volume_fraction",), 0.0), "segments.thigh.volume_fraction.value must lie in (0, 1]"),
    (set_value(THIGH + ("volume_fraction",), -0.5), "segments.thigh.volume_fraction.value must lie in (0, 1]"),
    (set_value(THIGH + ("density_base",), -1.0), "segments.thigh.density_base.value must lie in (0, inf)"),
    (set_value(THIGH + ("density_base",), float("nan")), "segments.thigh.density_base.value must be a finite number"),
    (set_value(THIGH + ("density_base",), float("inf")), "segments.thigh.density_base.value must be a finite number"),
    (set_value(THIGH + ("com_fraction",), 5.0), "segments.thigh.com_fraction.value must lie in (0, 1)"),
    (set_value(THIGH + ("length_fraction",), "abc"), "segments.thigh.length_fraction.value must be a finite number"),
    (set_value(THIGH + ("length_fraction",), [1, 2]), "segments.thigh.length_fraction.value must be a finite number"),
    (set_value(THIGH + ("gyration_x",), 0.01), "segment thigh: principal inertias"),
    (lambda d: "", "does not hold a mapping"),
    (lambda d: "- 1\n- 2\n", "does not hold a mapping"),
])
def test_bad_coefficients_are_one_line_naming_the_key(capsys, tmp_path, mutate, needle):
    code, err = run(capsys, "urdf", "--coefficients", coefficients_file(tmp_path, mutate), "--output", tmp_path / "x.urdf")
    assert code == 2 and one_line(err) and needle in err, err
    assert not (tmp_path / "x.urdf").exists()


def test_yaml_floats_pyyaml_reads_as_strings_are_numbers(capsys, tmp_path):
    """``1.0e-1`` without a sign is a string to PyYAML (YAML 1.1); the value is still a number."""
    path = coefficients_file(tmp_path, lambda d: yaml.safe_dump(d).replace("value: 0.41", "value: 4.1e-1"))
    assert "4.1e-1" in open(path).read()
    code, err = run(capsys, "urdf", "--coefficients", path, "--output", tmp_path / "x.urdf")
    assert code == 0, err
    robot = exo_pin.load_urdf(tmp_path / "x.urdf", geometry=False)
    paper = exo_pin.load_subject(geometry=False)
    np.testing.assert_allclose([i.mass for i in robot.model.inertias], [i.mass for i in paper.model.inertias])


def test_outputs_are_checked_before_any_work(capsys, tmp_path):
    a_file = tmp_path / "f"
    a_file.write_text("x")
    motion = short_motion(tmp_path)
    cases = [
        (["track", "--controller", "pd", "--trajectory", motion, "--output", a_file], "exists and is not a folder"),
        (["track", "--controller", "pd", "--trajectory", motion, "--output", a_file / "run"], "cannot write into"),
        (["urdf", "--output", tmp_path], "is a folder; give a file name"),
        (["urdf", "--output", a_file / "x.urdf"], f"{a_file} exists and is not a folder"),
        (["generate", "--speeds-deg-s", "50", "--heights-in", "70", "--weights-lb", "170", "--output", a_file / "s.zarr"],
         f"{a_file} exists and is not a folder"),
        (["view", motion, "--html", tmp_path], "--html"),
    ]
    for args, needle in cases:
        code, err = run(capsys, *args)
        assert code == 2 and one_line(err) and needle in err, (args, err)


@pytest.mark.parametrize(("args", "needle"), [
    (["track", "--controller", "pd", "--trajectory", "gait:1:0.2", "--control-rate", "inf"], "--control-rate"),
    (["track", "--controller", "pd", "--trajectory", "gait:1:0.2", "--mass-scale", "nan"], "--mass-scale"),
    (["track", "--controller", "pd", "--trajectory", "gait:1:0.2", "--noise-v", "nan"], "--noise-v"),
    (["track", "--controller", "pd", "--trajectory", "gait:1:0.2", "--seed", "-1"], "--seed"),
    (["generate", "--workers", "0"], "--workers"),
    (["generate", "--workers", "-1"], "--workers"),
    (["generate", "--speeds-deg-s", "50,50"], "50 given more than once"),
    (["generate", "--gait-motions", "-2"], "--gait-motions"),
    (["view", "x.csv", "--fps", "0"], "--fps"),
    (["view", "x.csv", "--fps", "-5"], "--fps"),
])
def test_numeric_options_are_checked_at_the_edge(capsys, tmp_path, args, needle):
    code, err = run(capsys, *args, "--output", tmp_path / "o") if args[0] != "view" else run(capsys, *args)
    assert code == 2 and one_line(err) and needle in err, err


def test_view_of_a_header_only_run(capsys, tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "timeseries.csv").write_text("t,q_ref1,q1\n")
    code, err = run(capsys, "view", tmp_path / "run", "--html", tmp_path / "v.html")
    assert code == 2 and one_line(err) and "holds no samples" in err


def test_a_damaged_store_is_named(capsys, tmp_path):
    from exo_pin.dataset import GenerationConfig, generate

    store = tmp_path / "s.zarr"
    args = dict(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,), weights_lb=(170.0,), labels="ideal")
    generate(GenerationConfig(**args), store, workers=1, progress=False)
    for chunk in (store / "run_done").rglob("c/*"):
        chunk.write_bytes(b"garbage")
    code, err = run(capsys, "generate", "--speeds-deg-s", "100", "--modes", "simultaneous", "--heights-in", "70",
                    "--weights-lb", "170", "--labels", "ideal", "--output", store)
    assert code == 2 and one_line(err) and "is damaged (run_done" in err, err


def test_a_bug_shows_its_traceback_and_says_so(capsys, monkeypatch):
    import exo_pin.cli.model as model_commands

    def boom(args):
        raise ZeroDivisionError("planted")

    monkeypatch.setattr(model_commands, "cmd_urdf", boom)  # register_urdf binds the module's function when it runs
    code, err = run(capsys, "urdf")
    assert code == 1 and "Traceback" in err and "ZeroDivisionError: planted" in err and "this is a bug" in err


# ---------------------------------------------------------------- property-based
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10), st.sampled_from(["1.0e300", "abc", "", "1e-1"]),
    st.lists(st.floats(0, 1), max_size=2), st.none(), st.booleans(),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
KEYS = [("body_density", "a"), ("body_density", "b")] + [
    ("segments", seg, key) for seg in ("thigh", "shank", "foot")
    for key in ("density_base", "density_slope", "volume_fraction", "length_fraction", "com_fraction",
                "gyration_long", "gyration_x", "gyration_y")
] + [("ankle_height_fraction",), ("subtalar_fraction",), ("foot_breadth_fraction",)]


def _check_physical(urdf_path):
    robot = exo_pin.load_urdf(urdf_path, geometry=False)
    for inertia in list(robot.model.inertias)[1:]:
        if inertia.mass == 0:
            continue  # massless intermediate links between coincident joints
        assert inertia.mass > 0 and math.isfinite(inertia.mass)
        eig = np.linalg.eigvalsh(inertia.inertia)
        assert np.all(eig > 0) and eig[0] + eig[1] >= eig[2] * (1 - 1e-9)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(KEYS), value=VALUES)
def test_random_coefficients_never_give_a_traceback(capsys, tmp_path, key, value):
    path = coefficients_file(tmp_path, set_value(key, value))
    out = tmp_path / "x.urdf"
    out.unlink(missing_ok=True)
    code, err = run(capsys, "urdf", "--coefficients", path, "--output", out)
    assert code in (0, 2), err
    if code == 2:
        assert one_line(err), err
    else:
        _check_physical(out)


MUTATIONS = st.sampled_from(["cell", "drop_row", "dup_row", "rename", "bom", "latin1", "truncate", "blank", "dup_col",
                             "time_back", "tiny_step"])


# No shrinking: every example is a closed-loop run, and a failure's example is printed as drawn.
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
          phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(kind=MUTATIONS, row=st.integers(0, 29), col=st.integers(0, 7),
       cell=st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(["", "x", "1e999", "--"])))
def test_random_trajectory_files_never_give_a_traceback(capsys, tmp_path, kind, row, col, cell):
    src = short_motion(tmp_path, "base.csv")
    lines = src.read_text().splitlines()
    head, body = lines[0].split(","), [ln.split(",") for ln in lines[1:]]
    row = row % len(body)
    if kind == "cell":
        body[row][col] = cell
    elif kind == "drop_row":
        del body[row]
    elif kind == "dup_row":
        body.insert(row, list(body[row]))
    elif kind == "rename":
        head[col] = cell or "zz"
    elif kind == "dup_col":
        head[col] = head[(col + 1) % 8]
    elif kind == "truncate":
        body = body[: row % 6]
    elif kind == "blank":
        body.insert(row, [])
    elif kind == "time_back":
        body[row][0] = "-1"
    elif kind == "tiny_step" and row > 0:
        body[row][0] = repr(float(body[row - 1][0]) + 1e-12)
    text = "\n".join([",".join(head)] + [",".join(r) for r in body]) + "\n"
    path = tmp_path / "mutated.csv"
    if kind == "bom":
        path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    elif kind == "latin1":
        path.write_bytes(text.replace("t,", "t\xe9,", 1).encode("latin-1"))
    else:
        path.write_text(text)
    out = tmp_path / "run"
    shutil.rmtree(out, ignore_errors=True)
    code, err = run(capsys, "track", "--controller", "pd", "--trajectory", path, "--output", out)
    assert code in (0, 1, 2), err
    if code == 2:
        assert one_line(err), err
    elif code == 1:
        assert "Traceback" not in err and json.loads((out / "metrics.json").read_text())["diverged"] is True
    if kind == "bom":
        assert code == 0, err  # a byte-order mark is not a mistake


def test_csv_encodings_duplicates_rows_and_time_steps(capsys, tmp_path):
    from exo_pin.motion.files import read_csv

    src = short_motion(tmp_path, "base.csv")
    text = src.read_text()
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + text.encode())
    np.testing.assert_array_equal(read_csv(tmp_path / "bom.csv").q, read_csv(src).q)  # BOM: accepted
    (tmp_path / "latin1.csv").write_bytes(text.replace("\n", ",note\n", 1).replace(",note", ",r\xe9sum\xe9", 1)
                                          .encode("latin-1"))
    np.testing.assert_array_equal(read_csv(tmp_path / "latin1.csv").q, read_csv(src).q)  # an 8-bit header: read
    lines = text.splitlines()
    t2 = repr(float(lines[2].split(",")[0]) + 1e-9)
    tiny = lines[:3] + [t2 + lines[3][len(lines[3].split(",")[0]):]] + lines[4:]
    cases = {
        "dup.csv": ("\n".join([lines[0] + ",q1"] + [ln + ",0" for ln in lines[1:]]), "column(s) q1 appear more than once"),
        "five.csv": ("\n".join(lines[:6]), "needs at least 6 samples (velocities or accelerations are derived"),
        "tiny.csv": ("\n".join(tiny), "row 4, column t: a time step of 1e-09 s"),
    }
    for name, (body, needle) in cases.items():
        (tmp_path / name).write_text(body + "\n")
        code, err = run(capsys, "track", "--controller", "pd", "--trajectory", tmp_path / name, "--output", tmp_path / "o")
        assert code == 2 and one_line(err) and needle in err and name in err, (name, err)


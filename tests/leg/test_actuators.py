"""Actuator sets: the shipped default, YAML refusals, the URDF's tags, friction and the known terms."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml

from exo_pin.errors import ExoPinError
from exo_pin.leg.actuators import ACTUATOR_DIR, load_actuators, paper_armature, read_actuator_file
from exo_pin.leg.friction import leg_friction
from exo_pin.leg.model import load_subject
from exo_pin.util.resources import JOINT_NAMES


@pytest.fixture(scope="module")
def drives():
    return load_actuators("default")


@pytest.fixture(scope="module")
def leg(drives):
    return load_subject(geometry=False, actuators=drives)


def test_none_is_the_paper_leg_and_default_is_cited():
    assert load_actuators("none") is None and load_actuators(None) is None
    text = (ACTUATOR_DIR / "default.yaml").read_text()
    assert "Griffin" in text and "110-Nm peak torque" in text  # the source, quoted


def test_reflected_inertia_reaches_the_model_through_the_urdf(drives, leg):
    expected = np.array([d.rotor_inertia * d.gear_ratio ** 2 for d in drives.drives])
    assert np.allclose(leg.armature, expected, rtol=1e-12)
    root = ET.fromstring(leg.urdf)
    for joint in root.findall("joint"):
        name = joint.get("name")
        if name not in JOINT_NAMES:
            continue
        d = drives.drives[JOINT_NAMES.index(name)]
        dyn = joint.find("dynamics")
        assert float(dyn.get("friction")) == d.coulomb and float(dyn.get("damping")) == d.viscous
        lim = joint.find("limit")
        assert float(lim.get("effort")) == d.peak_torque and float(lim.get("velocity")) == d.max_speed
    paper = load_subject(geometry=False)
    assert np.allclose(paper.armature, paper_armature()) and paper.actuators is None


def test_joint_and_reducer_friction_add_exactly(drives, leg):
    v = np.linspace(-3, 3, 7) * np.array([1, -1, 1, -1, 1, -1, 1])
    joint = leg_friction()
    c, b = np.array([d.coulomb for d in drives.drives]), np.array([d.viscous for d in drives.drives])
    reducer = c * np.tanh(v / (joint.breakaway_velocity / 10)) + b * v
    assert np.allclose(leg.friction.torque(v), joint.torque(v) + reducer, rtol=0, atol=1e-12)


def test_network_plus_known_terms_is_the_leg_with_its_drives(drives, leg):
    """A network that had learned the paper's leg exactly, plus the closed-form drive terms, is
    Pinocchio's inverse dynamics of the leg with the drives' armature plus all the friction."""
    paper = load_subject(geometry=False)
    rng = np.random.default_rng(3)
    dp, da = paper.model.createData(), leg.model.createData()
    for _ in range(20):
        q, qd, qdd = rng.uniform(-1, 1, 7), rng.uniform(-4, 4, 7), rng.uniform(-80, 80, 7)
        learned = pin.rnea(paper.model, dp, q, qd, qdd) + paper.friction.torque(qd)  # what a perfect network predicts
        truth = pin.rnea(leg.model, da, q, qd, qdd) + leg.friction.torque(qd)
        assert np.allclose(learned + drives.known_terms(qd, qdd), truth, rtol=0, atol=1e-9)


def test_envelope(drives):
    peak, w0 = drives.peak_torque, drives.max_speed
    stall = np.array([d.stall_torque for d in drives.drives])
    zero = np.zeros(7)
    assert np.array_equal(drives.torque_limits(np.ones(7), zero), peak)  # at rest: the current limit
    assert np.array_equal(drives.torque_limits(np.ones(7), w0), zero)  # motoring at the no-load speed: nothing
    assert np.array_equal(drives.torque_limits(-np.ones(7), w0), peak)  # braking: the current limit
    half = drives.torque_limits(np.ones(7), 0.75 * w0)
    assert np.allclose(half, np.minimum(peak, 0.25 * stall))
    tau = drives.saturate(np.full(7, 1e4), 0.75 * w0)
    assert np.allclose(tau, half)


def write(tmp_path, doc):
    p = tmp_path / "set.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def base_doc():
    return yaml.safe_load((ACTUATOR_DIR / "default.yaml").read_text())


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["joints"].pop("knee_flexion"), "no drive for knee_flexion"),
    (lambda d: d["joints"].update(elbow=dict(d["joints"]["knee_flexion"])), "unknown joint 'elbow'"),  # a copy: no alias
    (lambda d: d["joints"]["hip_flexion"].update(gear_ratio=-3), "hip_flexion: gear_ratio: must be > 0"),
    (lambda d: d["joints"]["hip_flexion"].update(torque=3), "unknown field 'torque'"),
    (lambda d: d["joints"]["hip_flexion"].pop("max_speed"), "missing max_speed"),
    (lambda d: d["joints"]["hip_flexion"].update(continuous_torque=500), "continuous_torque 500 exceeds peak_torque"),
    (lambda d: d["joints"]["ankle_inversion"].update(efficiency=1.5), "efficiency: must be > 0 and <= 1"),
    (lambda d: d["joints"]["ankle_inversion"].update(viscous="a lot"), "viscous: expected a finite number"),
])
def test_bad_sets_are_refused_naming_joint_and_field(tmp_path, edit, message):
    doc = base_doc()
    edit(doc)
    with pytest.raises(ExoPinError, match=message):
        read_actuator_file(write(tmp_path, doc))


def test_files_that_are_not_sets(tmp_path):
    with pytest.raises(ExoPinError, match="no such file"):
        load_actuators(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("joints: [1, 2\n")
    with pytest.raises(ExoPinError, match="not valid YAML"):
        load_actuators(bad)


def test_a_users_set_round_trips(tmp_path):
    doc = base_doc()
    doc["joints"]["knee_flexion"]["rotor_inertia"] = 5e-5
    robot = load_subject(geometry=False, actuators=write(tmp_path, doc))
    assert robot.armature[JOINT_NAMES.index("knee_flexion")] == pytest.approx(5e-5 * 100 ** 2)


def test_armature_and_actuators_together_are_refused():
    with pytest.raises(ExoPinError, match="not both"):
        load_subject(geometry=False, armature=0.1, actuators="default")


# ---- Issue 33: hostile sets: derived quantities, size, aliases, non-regular files ----

@pytest.mark.parametrize("field, value, message", [
    ("rotor_inertia", 1e300, r"knee_flexion: rotor_inertia: must be > 0 and <= 1, got 1e\+300"),
    ("gear_ratio", 1e10, r"knee_flexion: gear_ratio: must be > 0 and <= 10000, got 10000000000.0"),
    ("gear_ratio", 1e200, r"knee_flexion: gear_ratio: must be > 0 and <= 10000, got 1e\+200"),  # was errno 34
    ("max_speed", 1e-300, r"knee_flexion: max_speed: must be > 0.001"),
    ("viscous", 1e300, r"knee_flexion: viscous: must be >= 0 and <= 10000"),
])
def test_out_of_range_fields_are_one_error_naming_the_field(tmp_path, field, value, message):
    doc = base_doc()
    doc["joints"]["knee_flexion"][field] = value
    with pytest.raises(ExoPinError, match=message) as err:
        read_actuator_file(write(tmp_path, doc))
    assert err.value.option == "--actuators"


def test_the_reflected_inertia_is_checked_not_only_the_fields(tmp_path):
    """Each field within its bounds, the product J N^2 = 1e8 kg m^2 is not (M(q) singular to working precision:
    the digital design's LinAlgError)."""
    from exo_pin.leg.actuators import MAX_REFLECTED_INERTIA

    doc = base_doc()
    doc["joints"]["hip_flexion"].update(rotor_inertia=1.0, gear_ratio=1e4)
    with pytest.raises(ExoPinError, match=r"hip_flexion: rotor_inertia x gear_ratio\^2 = 1e\+08 kg m\^2 .* \(0, 100\]"):
        read_actuator_file(write(tmp_path, doc))
    doc["joints"]["hip_flexion"].update(rotor_inertia=MAX_REFLECTED_INERTIA / 1e4, gear_ratio=100)  # at the bound
    assert read_actuator_file(write(tmp_path, doc)).reflected_inertia[1] == pytest.approx(MAX_REFLECTED_INERTIA)


def test_yaml_1_1_strings_of_numbers_are_numbers(tmp_path):
    p = tmp_path / "set.yaml"
    text = yaml.safe_dump(base_doc())
    assert "rotor_inertia: 1.35e-05" in text
    p.write_text(text.replace("rotor_inertia: 1.35e-05", "rotor_inertia: 1e-5"))
    assert all(d.rotor_inertia == 1e-5 for d in read_actuator_file(p).drives)  # YAML 1.1 reads 1e-5 as a string


def test_an_anchor_bomb_a_huge_file_and_a_fifo_are_refused_at_once(tmp_path):
    """A 339-byte anchor bomb took 50-60 s and 3 GB; a 100 MB set ran past 90 s; a FIFO would block."""
    import os
    import time

    laughs = ["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    laughs += [f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]" for p, c in zip("abcdefgh", "bcdefghi")]
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(laughs) + "\njoints: *i\n")
    huge = tmp_path / "huge.yaml"
    with open(huge, "wb") as f:
        f.write(b"joints:\n")
        f.truncate(100 * 2 ** 20)  # sparse: 100 MB on paper, nothing on disk
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    for path, message in ((bomb, "aliases .* expand to more than 10,000 values"), (huge, "is 100.0 MiB, larger than the 1 MiB"),
                          (fifo, "is a FIFO")):
        t0 = time.perf_counter()
        with pytest.raises(ExoPinError, match=message) as err:
            load_actuators(path)
        assert time.perf_counter() - t0 < 1.0 and len(str(err.value)) < 400

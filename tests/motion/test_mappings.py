"""Which column is which joint (exo_pin.motion.mappings): the model rule, the tables, and user mappings checked
field by field."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.errors import ExoPinError, TrajectoryFileError
from exo_pin.motion.gaitlab import read_storage
from exo_pin.motion.mappings import MODELS, PLUG_IN_GAIT, Channel, detect_model, load_mapping, model_channels
from exo_pin.util.resources import JOINT_NAMES

from .test_gaitlab import ARMS, PELVIS, T, angles_deg, opensim_columns, rad, write_storage


@pytest.mark.parametrize(("columns", "model"), [
    ([*PELVIS, *opensim_columns("gait2392"), "lumbar_extension"], "gait2392"),
    ([*PELVIS, *opensim_columns("gait2392"), *ARMS], "gait2392"),               # Hamner 2010: arms, Delp's knee
    ([*PELVIS, *opensim_columns("rajagopal"), *ARMS], "rajagopal2015"),
    ([*opensim_columns("gait2392", "l")], "gait2392"),
    (["pelvis_tilt", *opensim_columns("planar")], "gait10dof18musc"),
    (["hip_flexion", "knee_flexion", "pelvis_tilt"], "exo_pin"),
    (["HipFlex", "KneeExt"], None),
])
def test_the_model_rule(columns, model):
    assert detect_model(columns) == model


def test_the_tables_feed_each_joint_once_with_the_researched_signs():
    for title, spec in MODELS.values():
        joints = [j for _, j, _, _ in spec]
        assert len(set(joints)) == len(joints) and set(joints) <= set(JOINT_NAMES), title
    signs = {key: {j: s for _, j, s, _ in spec} for key, (_, spec) in MODELS.items()}
    assert signs["gait2392"]["knee_flexion"] == -1 and signs["gait10dof18musc"]["knee_flexion"] == -1
    assert signs["rajagopal2015"]["knee_flexion"] == 1
    assert all(s == 1 for key in ("gait2392", "rajagopal2015") for j, s in signs[key].items() if j != "knee_flexion")
    pig = model_channels(PLUG_IN_GAIT, S="L")
    assert Channel("LHipAngles.Y", "hip_adduction", 1) in pig and Channel("LKneeAngles.X", "knee_flexion", 1) in pig
    assert "ankle_inversion" not in {c.joint for c in pig} and "knee_rotation" not in {j for _, j, _, _ in MODELS["gait2392"][1]}


def test_a_user_mapping_names_the_columns_and_is_checked_field_by_field(tmp_path):
    a = angles_deg(T)
    cols = {"HipFlex": a["hip_flexion"], "KneeExt": -a["knee_flexion"] + 5.0, "Ankle": a["ankle_dorsiflexion"]}
    data = write_storage(tmp_path / "lab.mot", cols)
    mapping = tmp_path / "lab.yaml"
    mapping.write_text("HipFlex: {joint: hip_flexion}\nKneeExt: {joint: knee_flexion, sign: -1, offset_deg: 5}\n"
                       "Ankle: {joint: ankle_dorsiflexion, sign: 1, offset_deg: 0}\n")
    tr = read_storage(data, mapping=mapping)
    q = np.zeros((T.size, 7))
    for name in ("hip_flexion", "knee_flexion", "ankle_dorsiflexion"):
        q[:, JOINT_NAMES.index(name)] = rad(a[name])
    np.testing.assert_allclose(tr.q, q, atol=1e-7)
    line = tr.source.describe()
    assert "OpenSim Storage, mapping lab.yaml (inDegrees=yes): " in line and "KneeExt -> knee_flexion (x -1) (+5 deg)" in line
    assert "held at 0: hip_adduction, hip_rotation, knee_rotation, ankle_inversion" in line

    bad = tmp_path / "bad.yaml"
    for text, message in [
        ("HipFlex: {joint: hip_flex}\n", r"column HipFlex, field joint: 'hip_flex'; expected one of hip_adduction"),
        ("HipFlex: {joint: hip_flexion, sign: 2}\n", r"column HipFlex, field sign: expected 1 or -1, got 2"),
        ("HipFlex: {joint: hip_flexion, sign: true}\n", r"field sign: expected 1 or -1, got True"),
        ("HipFlex: {joint: hip_flexion, offset_deg: .nan}\n", r"column HipFlex, field offset_deg: expected a finite"),
        ("HipFlex: {joint: hip_flexion, scale: 2}\n", r"column HipFlex: unknown field 'scale'"),
        ("HipFlex: {sign: 1}\n", r"column HipFlex, field joint: missing"),
        ("HipFlex: {joint: hip_flexion}\nAnkle: {joint: hip_flexion}\n", r"column Ankle, field joint: hip_flexion is "
                                                                          r"already fed by column HipFlex"),
        ("HipFlex: hip_flexion\n", r"column HipFlex: expected \{joint: NAME"),
        ("- HipFlex\n", r"expected a mapping of file columns"),
        ("HipFlex: {joint: hip_flexion\n", r"line 2, column 1: not valid YAML"),
    ]:
        bad.write_text(text)
        with pytest.raises(ExoPinError, match=message) as err:
            read_storage(data, mapping=bad, what="--mapping")
        assert str(err.value).startswith(f"--mapping: {bad}") and err.value.file == str(bad)
    bad.write_text("Knee: {joint: knee_flexion}\n")
    with pytest.raises(TrajectoryFileError, match=r"column Knee \(in the mapping bad.yaml\) is not in the file; its "
                                                  r"columns: HipFlex, KneeExt, Ankle"):
        read_storage(data, mapping=bad)
    with pytest.raises(ExoPinError, match="no such file"):
        load_mapping(tmp_path / "none.yaml")
    with pytest.raises(ExoPinError, match=r"^--side: left with a mapping, which names the file's columns itself"):
        read_storage(data, mapping=mapping, side="left", what="--mapping")


def test_columns_of_no_known_model_are_refused_pointing_at_mapping(tmp_path):
    path = write_storage(tmp_path / "x.mot", {"HipFlex": T, "KneeExt": T})
    with pytest.raises(TrajectoryFileError, match=r"columns of no known model .*: HipFlex, KneeExt; give --mapping"):
        read_storage(path)


BOMB = ('a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n'
        'c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n'
        'e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]\n'
        'g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]\nh: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]\n'
        'HipFlex: {joint: *h}\n')  # 356 bytes; walked or shown, 9**8 = 43 million items


def test_a_yaml_bomb_mapping_is_refused_at_once_and_offsets_are_read_as_numbers(tmp_path):
    import time

    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(BOMB)
    start = time.perf_counter()
    with pytest.raises(ExoPinError, match=r"^--mapping: .*bomb.yaml, line \d+, column \d+: not valid YAML: .*alias") as err:
        load_mapping(bomb, what="--mapping")
    assert time.perf_counter() - start < 1.0 and len(str(err.value)) < 300
    # YAML 1.1 reads 1e300 as a string; read as the number it is, it is refused as an offset past half a turn
    for text, needle in [("HipFlex: {joint: hip_flexion, offset_deg: 1e300}\n", r"field offset_deg: 1e\+300 deg is more "
                                                                              r"than half a turn; an offset lies within "
                                                                              r"\+-180 deg"),
                         ("HipFlex: {joint: hip_flexion, offset_deg: -2E5}\n", r"field offset_deg: -2e\+05 deg is more"),
                         ("HipFlex: {joint: hip_flexion, offset_deg: one}\n", r"expected a finite number of degrees, got "
                                                                            r"'one'"),
                         ("HipFlex: " + "{joint: " * 5 + "x" + "}" * 5 + "\n", r"column HipFlex, field joint: \{'joint'")]:
        bad = tmp_path / "m.yaml"
        bad.write_text(text)
        with pytest.raises(ExoPinError, match=needle) as err:
            load_mapping(bad, what="--mapping")
        assert len(str(err.value)) < 300
    ok = tmp_path / "ok.yaml"
    ok.write_text("HipFlex: {joint: hip_flexion, offset_deg: 1.5e1}\n")
    assert load_mapping(ok)[0].offset_deg == 15.0

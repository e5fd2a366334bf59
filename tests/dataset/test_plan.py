"""What to generate and where every run's rows go (exo_pin.dataset.plan): the configuration, its hash,
the motions of each family, random states, and the plan fixed before any work."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest

from exo_pin.dataset import GenerationConfig, config_hash, make_plan
from exo_pin.dataset.plan import FAMILIES, LABEL_KP, LABEL_KV, STATE_QD_SD, Motion, random_states
from exo_pin.errors import ExoPinError
from exo_pin.motion.movements import random_motion
from exo_pin.util.resources import rom_limits


def test_bad_configurations():
    with pytest.raises(ValueError, match="modes: unknown mode"):
        GenerationConfig(modes=("zigzag",))
    with pytest.raises(ValueError, match="height_in"):
        GenerationConfig(heights_in=(10.0,))
    with pytest.raises(ValueError, match="labels"):
        GenerationConfig(labels="best")


@pytest.mark.parametrize(("options", "pattern"), [
    ({"speeds_deg_s": (0.0,)}, "^speeds_deg_s: speeds must be positive$"),
    ({"downsample": 1.5}, r"^downsample: must be a whole number >= 1, got 1.5$"),
    ({"states_max_speed_deg_s": -1.0}, r"^states_max_speed_deg_s: must be >= 0 \(0: no cap\), got -1.0$"),
    ({"gait_duration_s": 0.0}, "must be positive$"),
    ({"modes": (), "gait_motions": 0}, "^the grid is empty"),
    ({"weights_lb": (600.0,)}, "^weight_lb: 600 lb is outside"),
    ({"subject_pairs": ((70.0, 20.0),)}, "^weight_lb: 20 lb is outside"),
])
def test_more_bad_configurations(options, pattern):
    with pytest.raises(ExoPinError, match=pattern):
        GenerationConfig(**options)


def test_the_default_is_the_papers_grid():
    cfg = GenerationConfig.paper()
    assert cfg == GenerationConfig() and len(cfg.motions()) == 20 and len(cfg.subjects()) == 55
    assert (cfg.kp, cfg.kv, cfg.labels, cfg.rate_hz, cfg.downsample) == (LABEL_KP, LABEL_KV, "ctc", 1000.0, 1)
    assert {m.family for m in cfg.motions()} == {"paper"} and cfg.subjects()[:2] == [(50.0, 150.0), (50.0, 160.0)]
    assert FAMILIES == ("paper", "random", "normative", "walking", "states")


def test_config_hash_is_the_sha256_of_canonical_json():
    assert config_hash({"b": [1, 2], "a": 1}) == hashlib.sha256(b'{"a":1,"b":[1,2]}').hexdigest()
    assert config_hash({"a": 1, "b": [1, 2]}) == config_hash({"b": [1, 2], "a": 1})  # key order does not matter
    cfg = GenerationConfig(speeds_deg_s=(50.0,))
    assert cfg.hash() == config_hash(cfg.to_dict()) and len(cfg.hash()) == 64
    assert GenerationConfig(speeds_deg_s=[50.0]).hash() == cfg.hash()  # lists are tuples
    assert GenerationConfig(speeds_deg_s=(60.0,)).hash() != cfg.hash()


def test_fields_added_later_stay_out_of_the_hash_at_their_defaults():
    d = GenerationConfig().to_dict()
    for key in ("normative_motions", "walking", "states", "states_block", "subject_pairs", "states_max_speed_deg_s"):
        assert key not in d
    assert json.loads(json.dumps(d)) == d and d["modes"] == ["sequential", "simultaneous"]
    with_states = GenerationConfig(states=10).to_dict()
    assert with_states["states"] == 10 and "states_block" not in with_states


def test_the_plan_fixes_every_runs_rows_motion_major():
    cfg = GenerationConfig(modes=(), gait_motions=2, gait_duration_s=0.5, heights_in=(60.0, 70.0), weights_lb=(150.0,),
                           subjects_per_task=1, downsample=3, states=7, states_block=3, states_subjects=2)
    assert [m.family for m in cfg.motions()] == ["random", "random", "states", "states"]
    assert [m.label for m in cfg.motions()] == ["gait seed 0", "gait seed 1", "states block 0", "states block 1"]
    plan = make_plan(cfg)
    n = -(-random_motion(0, 0.5).n // 3)  # 501 samples, every third kept
    assert n == 167
    assert plan.runs_motion == [0, 0, 1, 1, 2, 2, 3, 3]
    assert plan.runs_subject == [0, 1, 0, 1, 2, 3, 4, 5]  # a states block's own subjects follow the grid's
    # states: ceil(7 / 2) = 4 > block of 3, so 3 rows each, then the last state (1 row each); not downsampled
    np.testing.assert_array_equal(plan.lengths, [n, n, n, n, 3, 3, 1, 1])
    np.testing.assert_array_equal(plan.offsets, np.r_[0, np.cumsum(plan.lengths)[:-1]])
    assert plan.n_rows == 4 * n + 8 and len(cfg.all_subjects()) == 6
    assert [(t.index, t.first_run, len(t.subjects)) for t in plan.tasks] == [(0, 0, 1), (1, 1, 1), (2, 2, 1), (3, 3, 1),
                                                                           (4, 4, 2), (5, 6, 2)]
    assert [plan.task_rows(t) for t in plan.tasks] == [n, n, n, n, 6, 2]
    assert all(t.config is cfg for t in plan.tasks)
    two = make_plan(GenerationConfig(**{**cfg.to_dict(), "subjects_per_task": 2}))
    assert [len(t.subjects) for t in two.tasks] == [2, 2, 2, 2] and two.runs_subject == plan.runs_subject


def test_motions_name_their_family_and_build_their_trajectory():
    assert [Motion(m).family for m in ("sequential", "simultaneous", "gait", "normative", "walking", "states")] == \
        ["paper", "paper", "random", "normative", "walking", "states"]
    assert Motion("sequential", 50.0).label == "sequential 50 deg/s" and Motion("walking", walking="slow").label == \
        "walking slow"
    np.testing.assert_array_equal(Motion("gait", seed=3, duration_s=0.2).build(500.0).q, random_motion(3, 0.2, 500.0).q)
    assert Motion("states", seed=2, rows=5).build(1000.0).n == 5


def test_random_states_are_seeded_inside_the_range_of_motion():
    a = random_states(4, 3000, rate_hz=500.0)
    lo, hi = rom_limits()
    assert a.n == 3000 and a.t[1] == pytest.approx(1 / 500.0) and a.name == "states_seed4"
    assert np.all(a.q >= lo) and np.all(a.q <= hi)
    assert np.std(a.qd) == pytest.approx(STATE_QD_SD, rel=0.03) and np.std(a.qdd) == pytest.approx(30.0, rel=0.03)
    np.testing.assert_array_equal(random_states(4, 3000).q, a.q)
    assert not np.array_equal(random_states(5, 3000).q, a.q)
    capped = random_states(4, 3000, max_speed_deg_s=90.0)
    assert np.abs(capped.qd).max() <= math.radians(90.0)


def test_pieces_cut_every_task_to_at_most_a_minute_of_work():
    """Reproduce's longest task (sequential at 10 deg/s for 55 subjects, 13 million control steps) is one of many
    pieces of at most PIECE_SAMPLES steps; every run is in exactly one piece; the split ignores what is done."""
    from exo_pin.dataset.plan import PIECE_SAMPLES
    from exo_pin.training.recipes import TRAINING_SET

    plan = make_plan(TRAINING_SET)
    pieces = plan.pieces()
    runs = np.concatenate([np.arange(p.first_run, p.first_run + len(p.subjects)) for p in pieces])
    np.testing.assert_array_equal(runs, np.arange(len(plan.lengths)))
    longest = max(plan.tasks, key=plan.task_samples)
    assert plan.task_samples(longest) > 12_900_000 and longest.motion.label == "sequential 10 deg/s"
    own = [p for p in pieces if p.index == longest.index]
    assert len(own) == 4 and max(plan.task_samples(p) for p in pieces) <= PIECE_SAMPLES
    assert sum(len(p.subjects) for p in own) == 55 and {len(p.subjects) for p in own} == {13, 14}
    assert all(p.motion == longest.motion and p.config is TRAINING_SET for p in own)
    # A piece keeps at least one run, however long; a limit above the task keeps it whole.
    assert [len(p.subjects) for p in plan.pieces(max_samples=1) if p.index == longest.index] == [1] * 55
    assert len(plan.pieces(max_samples=10**9)) == len(plan.tasks)


def test_one_state_is_a_store_row():
    a = random_states(2, 1)
    assert a.n == 2 and np.array_equal(a.q[0], a.q[1])  # a trajectory has two samples at least
    np.testing.assert_array_equal(a.q[:1], random_states(2, 1).q[:1])
    assert GenerationConfig(modes=(), states=1).motions()[0].rows == 1


def test_actuators_join_the_configuration_only_when_used():
    from exo_pin.dataset.plan import GenerationConfig

    paper, drives = GenerationConfig(), GenerationConfig(actuators="default")
    assert "actuators" not in paper.to_dict()  # the paper's stores keep their hash
    assert drives.to_dict()["actuators"] == "default" and drives.hash() != paper.hash()


def test_the_normative_family_can_be_held_to_one_speed_class():
    """normative_speed_range (the leave-one-class-out check): the default keeps the hash; a range holds every
    motion's speed fraction inside it, so a slow-only family never walks at the fast class's stride."""
    base = GenerationConfig(modes=(), normative_motions=6, subject_pairs=((70.0, 170.0),))
    assert "normative_speed_range" not in base.to_dict()
    assert GenerationConfig(modes=(), normative_motions=6, subject_pairs=((70.0, 170.0),),
                            normative_speed_range=(-0.25, 1.25)).hash() == base.hash()
    slow = GenerationConfig(modes=(), normative_motions=6, subject_pairs=((70.0, 170.0),), normative_speed_range=(-0.25, 0.25))
    assert slow.hash() != base.hash() and slow.to_dict()["normative_speed_range"] == [-0.25, 0.25]

    from exo_pin.motion.walking import normative_motion

    for m, d in zip(slow.motions(), base.motions()):  # the range reaches the motions; the default's are the family's
        np.testing.assert_array_equal(m.build(100.0).q, normative_motion(m.seed, 4.0, 100.0, speed_range=(-0.25, 0.25)).q)
        np.testing.assert_array_equal(d.build(100.0).q, normative_motion(d.seed, 4.0, 100.0).q)
        assert not np.array_equal(m.build(100.0).q, d.build(100.0).q)
    with pytest.raises(ExoPinError, match="normative_speed_range"):
        GenerationConfig(modes=(), normative_motions=1, normative_speed_range=(0.5, 0.2))

"""A data set's size counted before anything is planned (exo_pin.dataset.estimate): the counts agree with the plan,
and what cannot fit the machine is refused at once, naming the option that makes it big."""

from __future__ import annotations

import time

import pytest

from exo_pin.dataset import GenerationConfig, make_plan
from exo_pin.dataset.estimate import CLI_NAMES, check_fits, estimate
from exo_pin.errors import ResourceError


@pytest.mark.parametrize("config", [
    GenerationConfig(speeds_deg_s=(50.0, 100.0), heights_in=(60.0, 70.0), weights_lb=(150.0,), downsample=3),
    GenerationConfig(modes=(), gait_motions=2, gait_duration_s=0.5, normative_motions=1, walking=("slow",),
                     heights_in=(60.0,), weights_lb=(150.0, 200.0), states=7, states_block=3, states_subjects=2),
], ids=["paper", "families"])
def test_the_counts_are_the_plans(config):
    size, plan = estimate(config), make_plan(config)
    assert size.runs == len(plan.lengths) and size.motions == len(config.motions())
    assert abs(size.rows - plan.n_rows) <= size.motions * 2  # a motion's length from its duration: +-1 step
    assert abs(size.longest_steps - max(m.build(config.rate_hz).n for m in config.motions())) <= 1


@pytest.mark.parametrize(("options", "names", "start"), [
    ({"states": 10**12}, CLI_NAMES, "--states 1000000000000 (1e+12 rows in 2e+08 runs"),
    ({"gait_motions": 10**9}, CLI_NAMES, "--gait random:1000000000 ("),
    ({"modes": (), "normative_motions": 10**8}, CLI_NAMES, "--gait normative:100000000 ("),
    ({"gait_motions": 1, "gait_duration_s": 1e9}, CLI_NAMES, "--gait-duration 1e+09 ("),
    ({"speeds_deg_s": (1e-9, 100.0)}, CLI_NAMES, "--speeds-deg-s 1e-09 ("),
    ({"rate_hz": 1e9}, CLI_NAMES, "--control-rate 1e+09 ("),
    ({"states": 10**12}, None, "states=1000000000000 ("),
])
def test_what_cannot_fit_is_refused_at_once_naming_its_option(options, names, start):
    t0 = time.perf_counter()
    config = GenerationConfig(**options)  # counted, never listed: no 5e7 states blocks
    with pytest.raises(ResourceError) as info:
        check_fits(config, workers=2, names=names)
    assert time.perf_counter() - t0 < 5
    assert str(info.value).startswith(start) and "of memory; this machine has" in str(info.value)


def test_the_papers_grid_and_the_recipes_store_fit():
    from exo_pin.training.recipes import TRAINING_SET

    for config in (GenerationConfig(), TRAINING_SET):
        size = check_fits(config, workers=2)
        assert size.runs == len(make_plan(config).lengths) if config is not TRAINING_SET else size.runs == 4800


def test_a_store_larger_than_its_file_system_is_refused(tmp_path, monkeypatch):
    import shutil

    monkeypatch.setattr(shutil, "disk_usage", lambda p: shutil._ntuple_diskusage(10**6, 0, 10**6))
    with pytest.raises(ResourceError, match=r"needs about .* of disk; the file system holding .* has 977 KiB in all"):
        check_fits(GenerationConfig(speeds_deg_s=(100.0,), heights_in=(70.0,), weights_lb=(170.0,)),
                   path=tmp_path / "new" / "s.zarr")

"""The data set tests' shared store: a small grid generated once for the whole folder (store, stats, run)."""

from __future__ import annotations

import pytest

from exo_pin.dataset import GenerationConfig, generate

SMALL = dict(speeds_deg_s=(90.0, 100.0), heights_in=(60.0, 70.0), weights_lb=(150.0, 200.0, 250.0), subjects_per_task=2)


@pytest.fixture(scope="package")
def small_store(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "small.zarr"
    summary = generate(GenerationConfig(**SMALL), path, workers=2, progress=False)
    return path, summary

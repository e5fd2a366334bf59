"""The training tests' shared store: two families (the paper's movement and a random gait motion) for
one subject, ideal labels, a few hundred rows, generated once for the folder."""

from __future__ import annotations

import pytest

from exo_pin.dataset import GenerationConfig, generate

TINY = dict(speeds_deg_s=(100.0,), modes=("simultaneous",), heights_in=(70.0,), weights_lb=(170.0,), gait_motions=1,
            gait_duration_s=1.0, labels="ideal", downsample=10)


@pytest.fixture(scope="package")
def tiny_store(tmp_path_factory):
    """The store's path (families ``paper`` and ``random``)."""
    path = tmp_path_factory.mktemp("train") / "tiny.zarr"
    generate(GenerationConfig(**TINY), path, workers=1, progress=False)
    return path

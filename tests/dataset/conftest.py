"""The data set tests' shared stores: a small grid generated once for the whole folder (store, stats, run), and a
tiny one of many chunks and pieces (integrity, resume)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from exo_pin.dataset import GenerationConfig, generate

SMALL = dict(speeds_deg_s=(90.0, 100.0), heights_in=(60.0, 70.0), weights_lb=(150.0, 200.0, 250.0), subjects_per_task=2)

TINY = GenerationConfig(modes=(), gait_motions=3, gait_duration_s=0.5, heights_in=(60.0, 70.0), weights_lb=(150.0,),
                        labels="ideal", states=40, states_block=10, states_subjects=2)
"""3 random motions x 2 subjects (501 rows each) and 2 states blocks of 2 x 10 rows: 3,046 rows in 10 runs."""
TINY_CHUNK_ROWS = 512
"""Rows per chunk of the tiny store: 6 chunks, most shared by two runs."""
TINY_PIECE_SAMPLES = 600
"""Control steps per piece for the tiny store: each motion's task in two pieces of one subject (8 pieces)."""


@pytest.fixture(scope="package")
def small_store(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "small.zarr"
    summary = generate(GenerationConfig(**SMALL), path, workers=2, progress=False)
    return path, summary


def tiny_generate(path, **kwargs) -> dict:
    """``generate(TINY, path)`` with the tiny store's chunks and pieces."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("exo_pin.dataset.store.CHUNK_ROWS", TINY_CHUNK_ROWS)
        mp.setattr("exo_pin.dataset.plan.PIECE_SAMPLES", TINY_PIECE_SAMPLES)
        return generate(TINY, path, workers=kwargs.pop("workers", 1), progress=False, **kwargs)


@pytest.fixture(scope="package")
def tiny_store(tmp_path_factory):
    """The tiny store, complete, generated once; copy it (:func:`copy_of`) before damaging it."""
    path = tmp_path_factory.mktemp("tiny") / "tiny.zarr"
    tiny_generate(path)
    return path


def copy_of(store, tmp_path, name: str = "copy.zarr"):
    target = tmp_path / name
    shutil.copytree(store, target)
    return target


def store_arrays(path) -> dict:
    """Every array of a store, read whole with zarr (no checks), and its attributes: what "the same bytes" compares."""
    import zarr

    root = zarr.open_group(str(path), mode="r")
    out = {name: root[name][:] for name in sorted(root.array_keys())}
    out["attrs"] = dict(root.attrs)
    return out


def assert_same_store(a, b) -> None:
    x, y = store_arrays(a), store_arrays(b)
    assert sorted(x) == sorted(y)
    for name in x:
        if name == "attrs":
            assert x[name] == y[name]
        else:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)

"""The data set package's face (exo_pin/dataset/__init__.py): its names, and generate and compute_task
loaded on first use so that reading a store imports no controller."""

from __future__ import annotations

import subprocess
import sys

import pytest

import exo_pin.dataset as dataset


def test_every_name_is_its_modules_object():
    from exo_pin.dataset import plan, reader, run, stats, store, worker

    assert dataset.generate is run.generate and dataset.compute_task is worker.compute_task
    for name in ("GenerationConfig", "Motion", "Plan", "Task", "make_plan", "config_hash"):
        assert getattr(dataset, name) is getattr(plan, name)
    for name in ("Dataset", "open_dataset"):
        assert getattr(dataset, name) is getattr(reader, name)
    for name in ("is_store", "split_of", "SPLITS"):
        assert getattr(dataset, name) is getattr(store, name)
    assert dataset.correlation_table is stats.correlation_table
    assert set(dataset.__all__) <= set(dir(dataset))


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'exo_pin.dataset' has no attribute 'train'"):
        dataset.train  # noqa: B018


def test_reading_a_store_imports_no_controller():
    code = ("import sys, exo_pin.dataset; assert not [m for m in sys.modules if m.startswith('exo_pin.controllers')]; "
            "exo_pin.dataset.compute_task; assert 'exo_pin.controllers.ctc' in sys.modules")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr

"""The Zarr store and its one reader (exo_pin.dataset.store): contents, the 70/15/15 split, shuffled blocks,
bounded samples, ranges, and groups that are not ours."""

from __future__ import annotations

import numpy as np

import exo_pin
from exo_pin.dataset import GenerationConfig, make_plan, open_dataset, split_of
from exo_pin.motion.movements import paper_motion
from exo_pin.sim.lockstep import ctc_batch
from exo_pin.sim.stack import RobotStack

from .conftest import SMALL


def test_store_contents(small_store):
    path, summary = small_store
    ds = open_dataset(path)
    cfg = GenerationConfig(**SMALL)
    assert ds.complete and summary["complete"] and summary["runs"] == 2 * 2 * 6 == summary["runs_done"]
    x, y, run = ds.arrays()
    assert x.dtype == np.float32 and x.shape == (len(ds), 23) and y.shape == (len(ds), 7)
    assert not np.isnan(x).any() and not np.isnan(y).any()
    # Every run appears once, in one contiguous block, of its motion's length.
    counts = np.bincount(run)
    assert counts.size == summary["runs"] and np.all(np.diff(run) >= 0)
    plan = make_plan(cfg)
    np.testing.assert_array_equal(counts, plan.lengths)
    # Run 0 is the first motion (sequential 90 deg/s) for the first subject (60 in, 150 lb).
    tr = paper_motion("sequential", 90.0)
    rows = run == 0
    np.testing.assert_allclose(x[rows, :7], tr.q, atol=1e-6)
    np.testing.assert_allclose(x[rows, 14:21], tr.qdd, rtol=1e-6, atol=1e-6)
    subject = exo_pin.Subject.from_imperial(60, 150)
    np.testing.assert_allclose(x[rows, 21:], np.broadcast_to([subject.height_m, subject.mass_kg], (rows.sum(), 2)), rtol=1e-6)
    # ... and its torques are the CTC closed loop of that subject.
    leg = exo_pin.load_subject(subject, geometry=False)
    ref = ctc_batch(RobotStack([leg]), tr).tau[:, 0]
    np.testing.assert_allclose(y[rows], ref, rtol=1e-5, atol=1e-4)
    attrs = ds.attrs
    assert attrs["config"]["labels"] == "ctc" and attrs["package_version"] == exo_pin._version.__version__
    assert attrs["input_names"][21:] == ["height_m", "mass_kg"] and attrs["paper_samples"] == 43_560_880
    assert max(summary["max_tracking_error_deg"]) < 0.05 and summary["diverged_runs"] == 0






def test_split_is_seventy_fifteen_fifteen_and_reproducible():
    s = split_of(np.arange(200_000), seed=7)
    frac = np.bincount(s) / s.size
    np.testing.assert_allclose(frac, [0.70, 0.15, 0.15], atol=0.005)
    np.testing.assert_array_equal(s, split_of(np.arange(200_000), seed=7))
    assert not np.array_equal(s, split_of(np.arange(200_000), seed=8))

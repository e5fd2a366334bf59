"""exo_pin.dataset.reader: the one reader of a training set."""

from __future__ import annotations

import numpy as np
import pytest

from exo_pin.dataset import open_dataset, split_of


def test_the_reader_splits_blocks_and_samples_every_row_once(small_store):
    """Dataset: the three splits partition the rows; shuffled blocks serve each kept row once;
    load(max_rows) reads a bounded, strided share and draws from every run."""
    from exo_pin.dataset import SPLITS

    path, _ = small_store
    ds = open_dataset(path)
    x_all, y_all, run = ds.arrays()
    codes = split_of(ds.rows, seed=3)
    assert set(np.unique(codes)) == set(SPLITS.values())
    sizes = {name: ds.load(name, seed=3)[0].shape[0] for name in SPLITS}
    assert sum(sizes.values()) == len(ds)
    assert abs(sizes["train"] / len(ds) - 0.70) < 0.02
    # Shuffled small blocks: the same rows as the training split, each once, not in store order.
    blocks = list(ds.blocks("train", seed=3, rows_per_read=5000, rng=np.random.default_rng(0)))
    got = np.concatenate([b[0] for b in blocks])
    want = x_all[codes == SPLITS["train"]]
    assert got.shape == want.shape and not np.array_equal(got, want)
    key = lambda a: a[np.lexsort(a.T[::-1])]  # noqa: E731
    np.testing.assert_array_equal(key(got), key(want))
    # A bounded sample: max_rows rows, drawn from every run (the stride spreads it over the store).
    x, _ = ds.load("test", seed=3, max_rows=500)
    assert x.shape == (500, 23)
    subjects = {tuple(r) for r in np.round(x[:, 21:], 4)}
    assert len(subjects) == 6
    lo_x, hi_x, lo_y, hi_y = ds.ranges()
    np.testing.assert_array_equal(lo_x, x_all.min(0))
    np.testing.assert_array_equal(hi_y, y_all.max(0))


def test_a_zarr_group_that_is_not_ours_is_refused(tmp_path):
    import zarr

    zarr.open_group(str(tmp_path / "other.zarr"), mode="w").attrs["format"] = "something else"
    with pytest.raises(ValueError, match="not an exo_pin training set"):
        open_dataset(tmp_path / "other.zarr")

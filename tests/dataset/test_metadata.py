"""Every array's zarr.json against the store format (exo_pin.dataset.metadata): a store whose torques say int32
(served as 1e9 N m labels), whose codecs say big-endian, whose shapes or fills were edited, or whose metadata is
nested 100,000 deep or is a FIFO, is refused on open and in generate's resume check, naming the array and the field;
nothing is changed."""

from __future__ import annotations

import json
import os
import shutil
import time

import pytest

from exo_pin.dataset import open_dataset
from exo_pin.dataset.metadata import array_formats, check_metadata
from exo_pin.errors import StoreError
from tests.dataset.conftest import copy_of, tiny_generate


def edit(store, array, change):
    """Apply ``change(doc)`` to ``store/array/zarr.json`` (``array`` None: the root's)."""
    path = store / "zarr.json" if array is None else store / array / "zarr.json"
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))


def _set(key, value):
    def change(doc):
        node = doc
        for k in key[:-1]:
            node = node[k]
        node[key[-1]] = value
    return change


EDITS = {
    "torques int32": ("torques", _set(["data_type"], "int32"), "torques/zarr.json: data_type is 'int32', the format's is "
                                                               "'float32'"),
    "inputs float64": ("inputs", _set(["data_type"], "float64"), "data_type is 'float64'"),
    "run float32": ("run", _set(["data_type"], "float32"), "run/zarr.json: data_type is 'float32'"),
    "done int8": ("run_done", _set(["data_type"], "int8"), "run_done/zarr.json: data_type is 'int8'"),
    "inputs 22 columns": ("inputs", _set(["shape", 1], 22), "inputs/zarr.json: shape [3046, 22]"),
    "torques fewer rows": ("torques", _set(["shape", 0], 3000), "where inputs has 3046 rows in chunks of 512"),
    "run chunk": ("run", _set(["chunk_grid", "configuration", "chunk_shape"], [256]), "where inputs has 3046 rows"),
    "huge chunk": ("inputs", _set(["chunk_grid", "configuration", "chunk_shape", 0], 10**12), "shape [3046, 23]"),
    "torques fill 0": ("torques", _set(["fill_value"], 0.0), "torques/zarr.json: fill_value is 0.0, the format's is 'NaN'"),
    "done fill true": ("run_done", _set(["fill_value"], True), "fill_value is True, the format's is False"),
    "big endian": ("torques", _set(["codecs", 0, "configuration", "endian"], "big"), "(endian 'big')"),
    "a transpose": ("run_moments", lambda d: d["codecs"].insert(0, {"name": "transpose", "configuration": {"order": [0, 2, 1]}}),
                    "run_moments/zarr.json: codecs ['transpose', 'bytes', 'zstd']"),
    "zstd rows": ("inputs", _set(["codecs", 1], {"name": "zstd", "configuration": {"level": 0, "checksum": False}}),
                  "the format's are ['bytes', 'blosc']"),
    "tables split": ("run_moments", _set(["chunk_grid", "configuration", "chunk_shape", 0], 1), "in one chunk"),
    "moments 30": ("run_moments", _set(["shape", 2], 30), "run_moments/zarr.json: shape"),
    "crc rows": ("chunk_crc32", _set(["shape", 0], 2), "chunk_crc32/zarr.json: shape [2, 3]"),
    "a group": ("torques", _set(["node_type"], "group"), "node_type is 'group'"),
    "n_rows": (None, _set(["attributes", "n_rows"], 3000), "its 3046 rows are not the 3000 the store's attributes give"),
    "joints": (None, _set(["attributes", "output_names"], ["a"] * 100), "output_names is"),
}


@pytest.mark.parametrize("case", list(EDITS))
def test_metadata_other_than_the_format_is_refused_on_open_and_on_resume(tiny_store, tmp_path, snapshot, case):
    array, change, needle = EDITS[case]
    store = copy_of(tiny_store, tmp_path)
    edit(store, array, change)
    before = snapshot(store)
    for call in (open_dataset, tiny_generate):
        with pytest.raises(StoreError) as info:
            call(store)
        assert needle in str(info.value) and "delete it to start again" in str(info.value), str(info.value)
        column = array or ("zarr.json" if case == "joints" else "inputs")
        assert info.value.column == column and "\n" not in str(info.value)
    assert snapshot(store) == before


def test_the_format_is_what_generate_writes_and_an_older_store_without_checksums_opens(tiny_store, tmp_path):
    check_metadata(tiny_store, "data")  # what generate wrote is the format
    formats = array_formats(7)
    for name, (dtype, tail, _fill, _axis) in formats.items():
        doc = json.loads((tiny_store / name / "zarr.json").read_text())
        assert doc["data_type"] == dtype and tuple(doc["shape"][1:]) == tail, name
    store = copy_of(tiny_store, tmp_path)
    shutil.rmtree(store / "chunk_crc32")  # stores from before the checksums
    assert len(open_dataset(store)) == 3046


@pytest.mark.parametrize("where", ["root", "torques"])
def test_metadata_nested_100000_deep_is_refused_without_a_recursion_error(tiny_store, tmp_path, snapshot, where):
    store = copy_of(tiny_store, tmp_path)
    path = store / "zarr.json" if where == "root" else store / "torques" / "zarr.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    before = snapshot(store)
    for call in (open_dataset, tiny_generate):
        with pytest.raises(StoreError, match="JSON nested") as info:
            call(store)
        assert "delete it" in str(info.value)
    assert snapshot(store) == before


def test_metadata_that_is_a_fifo_is_refused_at_once(tiny_store, tmp_path):
    store = copy_of(tiny_store, tmp_path)
    (store / "torques" / "zarr.json").unlink()
    os.mkfifo(store / "torques" / "zarr.json")  # zarr would wait on it for ever
    t0 = time.perf_counter()
    with pytest.raises(StoreError, match=r"torques/zarr.json: the file is a FIFO \(named pipe\)"):
        open_dataset(store)
    assert time.perf_counter() - t0 < 10

"""Whether a store is whole (exo_pin.dataset.integrity): every kind of damage is found on open, on read or on
resume and named by array and chunk; generate computes the damaged runs again and ends with the same bytes as a
store never damaged; what cannot be repaired is refused and left as it was."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from exo_pin.dataset import integrity, open_dataset
from exo_pin.dataset.chunks import CRC_ARRAY
from exo_pin.errors import StoreError

from .conftest import TINY_CHUNK_ROWS, assert_same_store, copy_of, tiny_generate


def chunk(store, name: str, i: int):
    """Row chunk ``i``'s file: ``ARRAY/c/I/0`` for the 2-D arrays, ``run/c/I``."""
    return store / name / "c" / str(i) if name == "run" else store / name / "c" / str(i) / "0"


def truncate(file):
    data = file.read_bytes()
    file.write_bytes(data[:len(data) // 2])


def flip(file):
    """Same size, same header: a byte in the middle of the compressed data changed."""
    data = bytearray(file.read_bytes())
    data[len(data) // 2] ^= 0xFF
    file.write_bytes(bytes(data))


def swap_run_chunks(store):
    a, b = chunk(store, "run", 1), chunk(store, "run", 4)
    x, y = a.read_bytes(), b.read_bytes()
    a.write_bytes(y)
    b.write_bytes(x)


# (what, damage, array, chunk, found on open)
CHUNK_DAMAGE = [
    ("a deleted inputs chunk", lambda s: chunk(s, "inputs", 2).unlink(), "inputs", 2, True),
    ("a deleted torques chunk", lambda s: chunk(s, "torques", 0).unlink(), "torques", 0, True),
    ("a truncated inputs chunk", lambda s: truncate(chunk(s, "inputs", 3)), "inputs", 3, True),
    ("an empty run chunk", lambda s: chunk(s, "run", 5).write_bytes(b""), "run", 5, True),
    ("a run chunk padded", lambda s: chunk(s, "run", 1).write_bytes(chunk(s, "run", 1).read_bytes() + b"\0" * 7), "run", 1,
     True),
    ("two run chunks swapped", swap_run_chunks, "run", 1, True),
    ("a torques chunk with a byte changed", lambda s: flip(chunk(s, "torques", 4)), "torques", 4, False),
]


@pytest.mark.parametrize(("what", "damage", "array", "index", "on_open"), CHUNK_DAMAGE, ids=[c[0] for c in CHUNK_DAMAGE])
def test_a_damaged_chunk_is_named_and_generate_computes_its_runs_again(tiny_store, tmp_path, capsys, what, damage, array,
                                                                       index, on_open):
    store = copy_of(tiny_store, tmp_path)
    damage(store)
    expected = re.escape(f"is damaged ({array} chunk {index} (rows {index * TINY_CHUNK_ROWS}-")
    if on_open:
        with pytest.raises(StoreError, match=expected) as info:
            open_dataset(store)
    else:  # open's checks are cheap (headers): the checksum catches it on read
        ds = open_dataset(store)
        with pytest.raises(StoreError, match=expected) as info:
            ds.load()
    assert info.value.column == array and info.value.row == index * TINY_CHUNK_ROWS and info.value.file == str(store)
    assert "regenerates the runs it held" in str(info.value)
    summary = tiny_generate(store)
    err = capsys.readouterr().err
    assert f"output: {store} is damaged ({array} chunk {index}" in err and "computing its" in err
    assert summary["complete"] and 0 < summary["rows_computed"] < summary["rows"]
    assert_same_store(store, tiny_store)
    assert not list(store.rglob("*.partial"))


def test_the_full_check_on_resume_finds_what_open_does_not(tiny_store, tmp_path):
    store = copy_of(tiny_store, tmp_path)
    flip(chunk(store, "inputs", 1))
    root, tables = _open(store)
    assert integrity.scan(root, store, tables, "data") == []  # open: headers only
    damage = integrity.scan(root, store, tables, "data", full=True)
    assert [(d.array, d.chunk) for d in damage] == [("inputs", 1)]
    assert "checksum" in damage[0].reason or "unreadable" in damage[0].reason


def _open(store):
    import zarr

    root = zarr.open_group(str(store), mode="r")
    return root, integrity.read_tables(root, store, "data")


def test_repair_removes_the_chunk_and_marks_the_runs_it_held_not_done(tiny_store, tmp_path):
    import zarr

    store = copy_of(tiny_store, tmp_path)
    truncate(chunk(store, "torques", 1))
    root = zarr.open_group(str(store), mode="r+")
    tables = integrity.read_tables(root, store, "output")
    damage = integrity.scan(root, store, tables, "output", full=True)
    runs = integrity.repair(root, store, tables, damage)
    # Rows 512-1023 belong to runs 1 (501-1001) and 2 (1002-1502): both computed again, nothing else.
    assert runs.tolist() == [1, 2]
    assert not chunk(store, "torques", 1).exists()
    assert root["run_done"][:].tolist() == [True, False, False] + [True] * 7
    assert root.attrs["complete"] is False and (root[CRC_ARRAY][1] == -1).all()
    ds = open_dataset(store)  # the store is now an interrupted one: consistent, its finished runs served
    assert len(ds) == 3046 - 2 * 501 and not ds.complete


def test_an_old_store_without_checksums_still_opens_and_is_checked(tiny_store, tmp_path):
    """Stores written before chunk_crc32 existed: the same checks, less the checksum."""
    import shutil

    store = copy_of(tiny_store, tmp_path)
    shutil.rmtree(store / CRC_ARRAY)
    ds = open_dataset(store)
    assert ds.tables.crc is None and len(ds) == 3046
    x, _ = ds.load()
    assert x.shape == (3046, 23)
    chunk(store, "inputs", 0).unlink()
    with pytest.raises(StoreError, match=r"inputs chunk 0 \(rows 0-511\): missing"):
        open_dataset(store)


def test_tables_and_metadata_that_cannot_be_repaired_are_refused_unchanged(tiny_store, tmp_path, snapshot):
    """Which runs are done, or what an array is, cannot be rebuilt from the chunks: refused, left as it was."""
    cases = {
        "run_done": lambda s: (s / "run_done" / "c" / "0").write_bytes(b"garbage"),
        "inputs": lambda s: (s / "inputs" / "zarr.json").write_text('{"shape": [30', encoding="utf-8"),
        "run_offset": lambda s: (s / "run_offset" / "c" / "0").unlink(),
    }
    for array, damage in cases.items():
        store = copy_of(tiny_store, tmp_path, f"{array}.zarr")
        damage(store)
        before = snapshot(store)
        for call in (open_dataset, tiny_generate):
            with pytest.raises(StoreError, match=rf"is damaged \({array}") as info:
                call(store)
            assert info.value.column == array and "delete it" in str(info.value)
        assert snapshot(store) == before


def test_a_complete_store_whose_done_flags_are_gone_is_damaged(tiny_store, tmp_path):
    store = copy_of(tiny_store, tmp_path)
    (store / "run_done" / "c" / "0").unlink()  # zarr reads the fill value: no run done, silently
    with pytest.raises(StoreError, match=r"run_done: the store is marked complete but runs are not done"):
        open_dataset(store)


def test_a_truncated_root_metadata_is_damaged_not_another_kind_of_group(tiny_store, tmp_path, snapshot):
    store = copy_of(tiny_store, tmp_path)
    meta = store / "zarr.json"
    meta.write_bytes(meta.read_bytes()[:100])
    before = snapshot(store)
    with pytest.raises(StoreError, match=r"is damaged \(zarr.json: not JSON") as info:
        open_dataset(store)
    assert info.value.column == "zarr.json"
    with pytest.raises(StoreError, match="is damaged") as info:
        tiny_generate(store)
    assert "another kind" not in str(info.value)
    assert snapshot(store) == before
    json.loads((tiny_store / "zarr.json").read_text())  # the original is fine


def test_an_interrupted_store_is_not_damaged(tiny_store, tmp_path):
    """Chunks that hold no finished run may be missing: that is an interruption, never damage."""
    import zarr

    store = copy_of(tiny_store, tmp_path)
    root = zarr.open_group(str(store), mode="r+")
    done = root["run_done"][:]
    done[[1, 2]] = False
    root["run_done"][:] = done
    root.update_attributes({"complete": False})
    chunk(store, "inputs", 1).unlink()  # rows 512-1023: runs 1 and 2 only
    ds = open_dataset(store)
    assert len(ds) == 3046 - 2 * 501 and ds.load()[0].shape == (3046 - 2 * 501, 23)
    tables = integrity.read_tables(root, store, "data")
    assert integrity.scan(root, store, tables, "data", full=True) == []
    tiny_generate(store)
    assert_same_store(store, tiny_store)
    # A changed byte in a chunk shared with an unfinished run is damage all the same (its checksum).
    flip(chunk(store, "torques", 2))
    with pytest.raises(StoreError, match="torques chunk 2"):
        open_dataset(store).load()


def test_read_block_names_the_chunk_whose_rows_are_not_its_runs(tiny_store, tmp_path):
    store = copy_of(tiny_store, tmp_path)
    ds = open_dataset(store)
    x, _, run = ds.arrays()
    assert np.isfinite(x).all() and np.all(np.diff(run) >= 0)
    # The inputs of chunk 3 replaced by NaN in place (a valid chunk, other content): refused on read.
    import zarr

    root = zarr.open_group(str(store), mode="r+")
    root["inputs"].with_config({"write_empty_chunks": True})[3 * 512:4 * 512] = np.full((512, 23), np.nan, np.float32)
    ds = open_dataset(store)
    ds.tables.crc = None  # the content check alone
    with pytest.raises(StoreError, match=r"inputs chunk 3 \(rows 1536-2047\): non-finite inputs in finished runs"):
        ds.arrays()

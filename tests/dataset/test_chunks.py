"""A store's files (exo_pin.dataset.chunks): where each row chunk lives, what its Blosc header says, the CRC-32 recorded
as it is written, and a root metadata file that does not parse."""

from __future__ import annotations

import zlib

import numpy as np
import pytest
import zarr

from exo_pin.dataset import chunks


@pytest.fixture()
def arrays(tmp_path):
    from zarr.codecs import BloscCodec

    root = zarr.open_group(str(tmp_path / "s.zarr"), mode="w")
    fast = [BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")]
    two = root.create_array("inputs", shape=(10, 3), chunks=(4, 3), dtype="float32", fill_value=np.nan, compressors=fast)
    one = root.create_array("run", shape=(10,), chunks=(4,), dtype="int32", fill_value=-1, compressors=fast)
    two[:] = np.arange(30, dtype=np.float32).reshape(10, 3)
    one[:] = np.arange(10, dtype=np.int32)
    return tmp_path / "s.zarr", root


def test_each_row_chunk_is_one_file(arrays):
    path, root = arrays
    assert chunks.chunk_file(path, root["inputs"], 2) == path / "inputs" / "c" / "2" / "0"
    assert chunks.chunk_file(path, root["run"], 1) == path / "run" / "c" / "1"
    assert all(chunks.chunk_file(path, root["inputs"], i).is_file() for i in range(3))


def test_the_blosc_header_shows_a_truncated_or_padded_chunk(arrays):
    path, root = arrays
    file = chunks.chunk_file(path, root["inputs"], 2)  # the last chunk: stored whole, 4 rows
    assert chunks.header_reason(file, root["inputs"]) is None
    data = file.read_bytes()
    file.write_bytes(data[:-3])
    assert chunks.header_reason(file, root["inputs"]) == f"truncated ({len(data) - 3} of {len(data)} bytes)"
    file.write_bytes(data + b"xy")
    assert chunks.header_reason(file, root["inputs"]) == "2 bytes too many"
    file.write_bytes(data[:9])
    assert chunks.header_reason(file, root["inputs"]) == "truncated (9 bytes)"
    file.write_bytes(b"")
    assert chunks.header_reason(file, root["inputs"]) == "empty file"
    other = chunks.chunk_file(path, root["run"], 0).read_bytes()  # a valid chunk of another shape
    file.write_bytes(other)
    assert chunks.header_reason(file, root["inputs"]) == "its header holds 16 bytes, not the chunk's 48"


def test_checksums_are_forgotten_before_a_write_and_recorded_after(arrays):
    path, root = arrays
    root.create_array(chunks.CRC_ARRAY, shape=(3, 3), chunks=(3, 3), dtype="int64", fill_value=-1)
    root.create_array("torques", shape=(10, 1), chunks=(4, 1), dtype="float32", fill_value=np.nan)[:] = 1.0
    chunks.record_checksums(root, path, 4, 9)  # rows 4-8: chunks 1 and 2
    crc = root[chunks.CRC_ARRAY][:]
    assert (crc[0] == -1).all()
    for a, name in enumerate(chunks.ROW_ARRAYS):
        for i in (1, 2):
            assert crc[i, a] == zlib.crc32(chunks.chunk_file(path, root[name], i).read_bytes())
    chunks.forget_checksums(root, 0, 5)  # chunks 0 and 1
    crc = root[chunks.CRC_ARRAY][:]
    assert (crc[:2] == -1).all() and (crc[2] >= 0).all()
    np.testing.assert_array_equal(chunks.crc_table(root), crc)


def test_a_store_without_a_checksum_table_records_nothing(arrays):
    path, root = arrays
    chunks.record_checksums(root, path, 0, 10)
    chunks.forget_checksums(root, 0, 10)
    assert chunks.crc_table(root) is None and chunks.CRC_ARRAY not in root.array_keys()


def test_root_metadata_that_does_not_parse_is_named(tmp_path):
    assert chunks.root_metadata_reason(tmp_path) is None  # absent: not ours to judge
    (tmp_path / "zarr.json").write_text('{"attributes": {"format": "exo', encoding="utf-8")
    assert chunks.root_metadata_reason(tmp_path).startswith("zarr.json: not JSON: Unterminated string")
    (tmp_path / "zarr.json").write_bytes(b"\xff\xfe")
    assert chunks.root_metadata_reason(tmp_path).startswith("zarr.json: not UTF-8 text")
    (tmp_path / "zarr.json").write_text("[1, 2]", encoding="utf-8")
    assert chunks.root_metadata_reason(tmp_path) == "zarr.json: not a Zarr group's metadata"
    (tmp_path / "zarr.json").write_text('{"attributes": {}}', encoding="utf-8")
    assert chunks.root_metadata_reason(tmp_path) is None


def test_first_line_keeps_one_line():
    assert chunks.first_line(ValueError("a\nb")) == "ValueError: a" and chunks.first_line(KeyError()) == "KeyError"

"""A training store's files: where each row chunk lives, whether its Blosc header fits it, its CRC-32.

The file-level half of :mod:`.integrity` (which decides what a damaged store is and what to do):
a row chunk of ``inputs``, ``torques`` or ``run`` is one file (``ARRAY/c/I/0`` in zarr's default
key encoding), compressed with Blosc, whose 16-byte header gives the uncompressed size (the
chunk's shape) and the compressed size (the file's): a truncated or padded file shows without
decoding it. Stores from this version on also record each chunk file's CRC-32 as written
(:data:`CRC_ARRAY`, :func:`record_checksums`); older stores open without it.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..util.reading import read_json

__all__ = ["ROW_ARRAYS", "TABLES", "CRC_ARRAY", "chunk_file", "header_reason", "crc_table", "forget_checksums",
           "record_checksums", "root_metadata_reason", "read_reason", "first_line"]

ROW_ARRAYS = ("inputs", "torques", "run")
"""The row-aligned arrays, chunked by rows."""
TABLES = ("run_offset", "run_length", "run_motion", "run_subject", "run_done", "run_diverged", "run_max_error_deg",
          "run_labels_minus_ideal_rms_nm", "run_moments")
"""The per-run tables (one chunk each)."""
CRC_ARRAY = "chunk_crc32"
"""Per row chunk and row array, the CRC-32 of the chunk file as last written (-1: not recorded)."""
_BLOSC_HEADER = 16


def first_line(exc: BaseException) -> str:
    """``Type: first line of the message`` of an exception, for one-line reports.

    Parameters
    ----------
    exc : BaseException
        The exception.

    Returns
    -------
    str
    """
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def chunk_file(path: Path, arr, i: int) -> Path | None:
    """The file of row chunk ``i`` of ``arr``.

    Parameters
    ----------
    path : Path
        The store's folder.
    arr : zarr.Array
        A row array of it.
    i : int
        The chunk's index along the rows.

    Returns
    -------
    Path or None
        None where the array's chunk key encoding is not one we know.
    """
    enc = arr.metadata.chunk_key_encoding
    sep = getattr(enc, "separator", "/")
    name = getattr(enc, "name", "default")
    key = [str(i)] + ["0"] * (len(arr.shape) - 1)
    if name == "default":
        return path / arr.basename / sep.join(["c", *key])
    if name == "v2":
        return path / arr.basename / sep.join(key)
    return None


def header_reason(file: Path, arr) -> str | None:
    """Why a chunk file cannot be a chunk of ``arr`` (None: it can): empty, or a Blosc header whose
    sizes disagree with the chunk's shape or the file's length.

    Parameters
    ----------
    file : Path
        The chunk's file (it exists).
    arr : zarr.Array
        Its array.

    Returns
    -------
    str or None
    """
    size = file.stat().st_size
    if size == 0:
        return "empty file"
    codecs = [c.to_dict()["name"] for c in arr.metadata.codecs]
    if codecs != ["bytes", "blosc"]:
        return None  # not a layout we wrote: the decode check decides
    if size < _BLOSC_HEADER:
        return f"truncated ({size} bytes)"
    with open(file, "rb") as f:
        head = f.read(_BLOSC_HEADER)
    nbytes, cbytes = int.from_bytes(head[4:8], "little"), int.from_bytes(head[12:16], "little")
    want = arr.chunks[0] * int(np.prod(arr.shape[1:], dtype=np.int64)) * arr.dtype.itemsize
    if nbytes != want:
        return f"its header holds {nbytes} bytes, not the chunk's {want}"
    if cbytes != size:
        return f"truncated ({size} of {cbytes} bytes)" if size < cbytes else f"{size - cbytes} bytes too many"
    return None


def crc_table(root) -> NDArray[np.int64] | None:
    """The recorded CRC-32 of every row chunk (:data:`CRC_ARRAY`), or None where the store has none.

    Parameters
    ----------
    root : zarr.Group
        The store.

    Returns
    -------
    ndarray of int64, shape (chunks, 3), or None
    """
    if CRC_ARRAY not in root.array_keys():
        return None
    try:
        return root[CRC_ARRAY][:]
    except Exception:  # an unreadable record checks nothing; the decode checks still run
        return None


def forget_checksums(root, start: int, stop: int) -> None:
    """Mark the checksums of the row chunks that hold rows ``start:stop`` unknown, before they are written.

    Parameters
    ----------
    root : zarr.Group
        The store, open for writing.
    start, stop : int
        The rows about to be written.
    """
    if CRC_ARRAY not in root.array_keys() or stop <= start:
        return
    C = root["inputs"].chunks[0]
    c0, c1 = start // C, (stop - 1) // C + 1
    root[CRC_ARRAY][c0:c1] = np.full((c1 - c0, len(ROW_ARRAYS)), -1, np.int64)


def record_checksums(root, path: str | Path, start: int, stop: int) -> None:
    """Record the CRC-32 of every row chunk file that holds rows ``start:stop`` (stores with :data:`CRC_ARRAY`).

    Parameters
    ----------
    root : zarr.Group
        The store, open for writing, just after rows ``start:stop`` were written.
    path : str or Path
        Its folder.
    start, stop : int
        The rows written.
    """
    if CRC_ARRAY not in root.array_keys() or stop <= start:
        return
    path = Path(path)
    table = root[CRC_ARRAY]
    C = root["inputs"].chunks[0]
    c0, c1 = start // C, (stop - 1) // C + 1
    values = np.full((c1 - c0, len(ROW_ARRAYS)), -1, np.int64)
    for a, name in enumerate(ROW_ARRAYS):
        arr = root[name]
        for i in range(c0, c1):
            file = chunk_file(path, arr, i)
            if file is not None and file.exists():
                values[i - c0, a] = zlib.crc32(file.read_bytes())
    table[c0:c1] = values


def read_reason(exc: ExoPinError, file: Path, option: str) -> str:
    """What :mod:`exo_pin.util.reading` refused in ``file``, without the option and the path (a store's message names them).

    Parameters
    ----------
    exc : ExoPinError
        The refusal.
    file : Path
        The file refused.
    option : str
        The option the refusal was given.

    Returns
    -------
    str
    """
    text = str(exc).removeprefix(f"{option}: ")
    return text.removeprefix(f"{file}: ") if text.startswith(f"{file}: ") else text.replace(str(file), "the file", 1)


def root_metadata_reason(path: str | Path) -> str | None:
    """Why a folder's root ``zarr.json`` cannot be a Zarr group's metadata (None: it parses, or is absent).

    Parameters
    ----------
    path : str or Path
        A folder.

    Returns
    -------
    str or None
    """
    meta = Path(path) / "zarr.json"
    if not meta.exists() and not meta.is_symlink():
        return None
    try:  # a regular file, bounded in size and nesting (a FIFO would hang, 100,000 levels overflow the stack)
        doc = read_json(meta, "zarr.json", expect=(dict, list, str, int, float, bool, type(None)))
    except ExoPinError as exc:
        return f"zarr.json: {read_reason(exc, meta, 'zarr.json')}"
    if not isinstance(doc, dict) or not isinstance(doc.get("attributes", {}), dict):
        return "zarr.json: not a Zarr group's metadata"
    return None

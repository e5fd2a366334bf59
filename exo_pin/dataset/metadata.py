"""A training store's arrays as its format defines them, and every array's ``zarr.json`` checked against it.

zarr decodes a chunk as its metadata says: a ``torques/zarr.json`` edited to say ``int32`` serves the
float32 labels' bits as integers of 1e9 N m, a ``bytes`` codec edited to ``big`` endian serves them
byte-swapped, and a shape or chunk shape edited serves rows that are not where the tables put them.
None of these is damage a chunk's checks can see, so each array's metadata is compared, field by
field, with what :func:`~exo_pin.dataset.store.create_store` writes (:func:`check_metadata`): the data
type, the shape and the chunk shape (the row arrays' rows agree with each other and with the root's
``n_rows``, the per-run tables' runs with each other, one chunk each), the fill value, the chunk
grid and key encoding, and the codecs (``bytes``, little-endian, then a compressor; the row arrays'
Blosc, whose header :mod:`.chunks` reads). Each ``zarr.json`` is read with
:func:`~exo_pin.util.reading.read_json` before zarr sees it, so a FIFO, a huge file or a document nested
100,000 deep is a :class:`~exo_pin.errors.StoreError` rather than a hang or a ``RecursionError``.
It runs on open (train, evaluate) and in ``generate``'s resume check.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import ExoPinError, StoreError
from ..util.reading import read_json, shown
from .chunks import CRC_ARRAY, ROW_ARRAYS, read_reason

__all__ = ["array_formats", "check_metadata", "root_document"]

_COMPRESSORS = ("zstd", "blosc", "gzip")
MAX_JOINTS = 64
"""The most joints (torque columns) a store may declare."""


def array_formats(n_outputs: int) -> dict[str, tuple[str, tuple[int, ...], object, str]]:
    """Each array of a store of ``n_outputs`` joints: (data type, the shape after its first axis, fill
    value as ``zarr.json`` writes it, what its first axis counts: ``rows``, ``runs`` or ``chunks``).

    Parameters
    ----------
    n_outputs : int
        Joints (torque columns).

    Returns
    -------
    dict
        By array name: :data:`~exo_pin.dataset.chunks.ROW_ARRAYS`, then
        :data:`~exo_pin.dataset.chunks.TABLES`, then :data:`~exo_pin.dataset.chunks.CRC_ARRAY`.
    """
    no = n_outputs
    ni = 3 * no + 2
    m = 1 + ni + no
    return {
        "inputs": ("float32", (ni,), "NaN", "rows"), "torques": ("float32", (no,), "NaN", "rows"),
        "run": ("int32", (), -1, "rows"),
        "run_offset": ("int64", (), 0, "runs"), "run_length": ("int64", (), 0, "runs"),
        "run_motion": ("int32", (), 0, "runs"), "run_subject": ("int32", (), 0, "runs"),
        "run_done": ("bool", (), False, "runs"), "run_diverged": ("bool", (), False, "runs"),
        "run_max_error_deg": ("float32", (no,), "NaN", "runs"),
        "run_labels_minus_ideal_rms_nm": ("float32", (no,), "NaN", "runs"),
        "run_moments": ("float64", (m, m), 0.0, "runs"),
        CRC_ARRAY: ("int64", (len(ROW_ARRAYS),), -1, "chunks"),
    }


def root_document(path: str | Path, option: str) -> dict:
    """The store's root ``zarr.json``, read safely (a regular file, bounded, nested at most 64 deep).

    Parameters
    ----------
    path : str or Path
        The store.
    option : str
        The option that named it.

    Returns
    -------
    dict

    Raises
    ------
    StoreError
        Not a regular file, too large, not JSON, not an object, nested too deep.
    """
    return _document(Path(path), "zarr.json", option)


def _document(path: Path, name: str, option: str) -> dict:
    file = path / name if name == "zarr.json" else path / name / "zarr.json"
    try:
        return read_json(file, option)
    except StoreError:
        raise
    except ExoPinError as exc:
        shown_as = "zarr.json" if name == "zarr.json" else f"{name}/zarr.json"
        raise _damaged(path, option, name, f"{shown_as}: {read_reason(exc, file, option)}") from None


def _damaged(path: Path, option: str, array: str, reason: str) -> StoreError:
    return StoreError(f"{option}: {path} is damaged ({reason}); delete it to start again, or give another store",
                      option=option, file=path, column=array)


def check_metadata(path: str | Path, option: str) -> None:
    """Refuse a store whose arrays' metadata is not the format's (:func:`array_formats`), before zarr reads it.

    ``chunk_crc32`` may be absent (stores from before it); every other array must be there.

    Parameters
    ----------
    path : str or Path
        The store.
    option : str
        The option that named it (``--data``, ``output``).

    Raises
    ------
    StoreError
        The first array whose ``zarr.json`` cannot be read or differs from the format (``column``: the
        array), naming the field, what it says and what the format has.
    """
    path = Path(path)
    attrs = root_document(path, option).get("attributes")
    attrs = attrs if isinstance(attrs, dict) else {}
    names = attrs.get("output_names", [None] * 7)
    if not isinstance(names, list) or not 1 <= len(names) <= MAX_JOINTS:
        raise _damaged(path, option, "zarr.json", f"zarr.json: output_names is {shown(names)}, not 1 to {MAX_JOINTS} "
                                                  "joint names")
    formats = array_formats(len(names))
    docs = {}
    for name in formats:
        if name == CRC_ARRAY and not (path / name / "zarr.json").exists() and not (path / name).exists():
            continue
        docs[name] = _document(path, name, option)
    counts = {"rows": None, "runs": None, "chunks": None, "row_chunk": None}
    for name, doc in docs.items():
        reason = _array_reason(doc, formats[name], counts)
        if reason is not None:
            raise _damaged(path, option, name, f"{name}/zarr.json: {reason}")
    n_rows = attrs.get("n_rows")
    if isinstance(n_rows, int) and not isinstance(n_rows, bool) and counts["rows"] != max(n_rows, 1):
        raise _damaged(path, option, "inputs", f"inputs/zarr.json: its {counts['rows']} rows are not the {n_rows} the "
                                               "store's attributes give")
    if counts["runs"] is not None and counts["rows"] is not None and counts["runs"] > counts["rows"]:
        raise _damaged(path, option, "run_offset", f"run_offset/zarr.json: {counts['runs']} runs in "
                                                   f"{counts['rows']} rows")


def _array_reason(doc: dict, spec: tuple, counts: dict) -> str | None:
    """Why an array's metadata ``doc`` is not ``spec`` (:func:`array_formats`); fills ``counts`` (rows,
    runs, chunks, rows per chunk) from the first array of each kind and holds the others to them."""
    dtype, tail, fill, axis = spec
    for field, want in (("zarr_format", 3), ("node_type", "array"), ("data_type", dtype)):
        if doc.get(field) != want:
            return f"{field} is {shown(doc.get(field))}, the format's is {want!r}"
    if doc.get("storage_transformers", []) != []:
        return "storage_transformers are not the format's (none)"
    shape, grid = doc.get("shape"), doc.get("chunk_grid")
    chunk = grid.get("configuration", {}).get("chunk_shape") if isinstance(grid, dict) else None
    if not isinstance(grid, dict) or grid.get("name") != "regular" or not _whole_list(chunk) or not _whole_list(shape):
        return "its shape or chunk grid is not a regular grid of whole numbers"
    if len(shape) != 1 + len(tail) or tuple(shape[1:]) != tail or len(chunk) != len(shape) or tuple(chunk[1:]) != tail:
        return f"shape {shape} and chunks {chunk}; the format's are [N, {', '.join(map(str, tail))}]".replace(", ]", "]")
    if axis == "rows":
        if counts["rows"] is None:
            counts["rows"], counts["row_chunk"] = shape[0], chunk[0]
        if shape[0] != counts["rows"] or chunk[0] != counts["row_chunk"] or not 1 <= chunk[0] <= max(shape[0], 1):
            return f"shape {shape} and chunks {chunk}, where inputs has {counts['rows']} rows in chunks of {counts['row_chunk']}"
    else:
        want = counts["runs"] if axis == "runs" else (None if counts["rows"] is None else
                                                     math.ceil(counts["rows"] / max(counts["row_chunk"], 1)))
        if axis == "runs" and want is None:
            counts["runs"] = want = shape[0]
        if shape[0] != want or chunk != shape or shape[0] < 1:
            return f"shape {shape} and chunks {chunk}; the format's are {[want, *tail]} in one chunk"
    if not _same_fill(doc.get("fill_value"), fill):
        return f"fill_value is {shown(doc.get('fill_value'))}, the format's is {fill!r}"
    key = doc.get("chunk_key_encoding")
    if not isinstance(key, dict) or key.get("name") not in ("default", "v2"):
        return f"chunk_key_encoding is {shown(key)}, not one of zarr's"
    return _codecs_reason(doc.get("codecs"), dtype, axis == "rows")


def _codecs_reason(codecs, dtype: str, blosc: bool) -> str | None:
    """Why ``codecs`` are not the format's: ``bytes`` (little-endian) then a compressor (Blosc for row arrays)."""
    if not isinstance(codecs, list) or not all(isinstance(c, dict) for c in codecs) or not codecs:
        return "its codecs are not a list of zarr codecs"
    names = [c.get("name") for c in codecs]
    endian = (codecs[0].get("configuration") or {}).get("endian")
    if names[0] != "bytes" or endian not in ("little", *((None,) if dtype == "bool" else ())):
        return f"codecs {shown(names)} (endian {shown(endian)}); the format's start with little-endian bytes"
    compressors = names[1:]
    wrong = (compressors != ["blosc"]) if blosc else (len(compressors) > 1 or not set(compressors) <= set(_COMPRESSORS))
    if wrong:
        return f"codecs {shown(names)}; the format's are {['bytes', 'blosc'] if blosc else ['bytes', 'zstd']}"
    return None


def _whole_list(value) -> bool:
    return isinstance(value, list) and all(isinstance(k, int) and not isinstance(k, bool) and k >= 0 for k in value)


def _same_fill(value, want) -> bool:
    if isinstance(want, str):  # NaN, as JSON cannot write it
        return value == want
    if isinstance(want, bool) or isinstance(value, bool):
        return value is want
    return isinstance(value, (int, float)) and value == want

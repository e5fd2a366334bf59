"""Is a training store whole? Its metadata, its per-run tables and every chunk its finished runs need.

A store is damaged when a file it needs is missing, truncated or unreadable, or holds what its
finished runs cannot hold. Three depths of checking, from cheap to thorough:

* on open (:func:`check`, from :func:`~exo_pin.dataset.reader.open_dataset`): the metadata and the
  per-run tables parse; every chunk of ``inputs``, ``torques`` and ``run`` that holds rows of a
  finished run is present, and its Blosc header agrees with the file's size and the chunk's shape
  (16 bytes read per chunk); the ``run`` chunks are decoded and name, row by row, the runs the plan
  put there. Milliseconds, even for the largest stores.
* on read (:func:`read_block`, what the reader serves): a chunk whose file's CRC-32 is not the
  one recorded (where recorded), that does not decode, or whose rows are not what finished runs
  hold (a run index that is not the row's, a non-finite input, a non-finite label of a run that
  did not diverge), is refused.
* on resume (:func:`scan` with ``full=True``, from :func:`~exo_pin.dataset.store.open_for_resume`):
  every chunk is decoded and its content checked, and where the store records it (``chunk_crc32``,
  stores from this version on) every chunk file's CRC-32 is compared with the one recorded when
  it was written. :func:`repair` then removes each damaged chunk and marks the runs it held not
  done, so ``generate`` computes them again.

A recorded CRC-32 always describes its chunk file: a piece clears the records of the chunks it
is about to write (-1: unknown) and records them once written (:func:`~exo_pin.dataset.chunks.record_checksums`),
so an interruption between the two leaves "unknown", never a stale checksum, and a mismatch is
always damage.

A damaged store is a :class:`~exo_pin.errors.StoreError` (exit status 2 from the command line),
``column`` the array and ``row`` the first row of the chunk at fault.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import StoreError
from . import chunks
from .chunks import CRC_ARRAY, ROW_ARRAYS, TABLES, first_line

__all__ = ["ROW_ARRAYS", "TABLES", "CRC_ARRAY", "Damage", "Tables", "open_array", "read_tables", "scan", "check",
           "repair", "read_block", "describe"]


@dataclass(frozen=True)
class Damage:
    """One damaged chunk (or file) of a store.

    Parameters
    ----------
    array : str
        The array (or ``zarr.json`` for the root's metadata).
    chunk : int
        The chunk's index along the rows (-1: the array as a whole).
    first_row, stop_row : int
        Its rows, ``first_row:stop_row`` (0, 0 for a table or metadata).
    reason : str
        What is wrong, in a few words.
    """

    array: str
    chunk: int
    first_row: int
    stop_row: int
    reason: str

    def describe(self) -> str:
        """The damage in words: ``inputs chunk 3 (rows 196608-262143): missing``.

        Returns
        -------
        str
        """
        if self.chunk < 0:
            return f"{self.array}: {self.reason}"
        return f"{self.array} chunk {self.chunk} (rows {self.first_row}-{self.stop_row - 1}): {self.reason}"


@dataclass
class Tables:
    """What the checks need of the per-run tables.

    Parameters
    ----------
    offsets, lengths : ndarray of int64
        Each run's first row and row count.
    done, diverged : ndarray of bool
        Each run's flags.
    crc : ndarray of int64, optional
        The recorded CRC-32 of every row chunk (:data:`CRC_ARRAY`; None: not recorded), checked on read.
    """

    offsets: NDArray[np.int64]
    lengths: NDArray[np.int64]
    done: NDArray[np.bool_]
    diverged: NDArray[np.bool_]
    crc: NDArray[np.int64] | None = None

    def run_of(self, lo: int, hi: int) -> NDArray[np.int64]:
        """The run of each row ``lo:hi``, by the plan.

        Parameters
        ----------
        lo, hi : int
            The rows.

        Returns
        -------
        ndarray of int64
            One run index per row (-1 before the first run).
        """
        return np.searchsorted(self.offsets, np.arange(lo, hi), side="right") - 1


def describe(path: str | Path, option: str, damage: Damage, fix: str | None = None) -> StoreError:
    """The :class:`~exo_pin.errors.StoreError` that names ``damage`` of the store ``path``.

    Parameters
    ----------
    path : str or Path
        The store.
    option : str
        The option or parameter that named it (``data``, ``--output``).
    damage : Damage
        What is damaged.
    fix : str, optional
        What to do, appended (default: regenerate with ``exo-pin generate``, or delete it).

    Returns
    -------
    StoreError
    """
    fix = fix or ("the same `exo-pin generate` command regenerates the runs it held" if damage.chunk >= 0
                  else "delete it to start again, or give another store")
    err = StoreError(f"{option}: {path} is damaged ({damage.describe()}); {fix}", option=option, file=path,
                     row=damage.first_row if damage.chunk >= 0 else None, column=damage.array)
    return err


def open_array(root, path: str | Path, name: str, option: str):
    """``root[name]``, its metadata parsed; damaged metadata is a :class:`~exo_pin.errors.StoreError`.

    Parameters
    ----------
    root : zarr.Group
        The store.
    path : str or Path
        Its folder (for the message).
    name : str
        The array.
    option : str
        The option that named the store.

    Returns
    -------
    zarr.Array

    Raises
    ------
    StoreError
        The array's ``zarr.json`` is missing or does not parse.
    """
    try:
        return root[name]
    except Exception as exc:  # zarr, json and the file system each raise their own
        raise describe(path, option, Damage(name, -1, 0, 0, f"{name}/zarr.json {first_line(exc)}")) from None


def read_tables(root, path: str | Path, option: str) -> Tables:
    """Read every per-run table once and check they agree with each other and the rows.

    Parameters
    ----------
    root : zarr.Group
        The store.
    path : str or Path
        Its folder.
    option : str
        The option that named the store.

    Returns
    -------
    Tables

    Raises
    ------
    StoreError
        A table unreadable, of the wrong length, or runs that do not tile the rows; a store marked
        complete whose runs are not all done.
    """
    values = {}
    for name in TABLES:
        arr = open_array(root, path, name, option)
        try:
            values[name] = arr[:]
        except Exception as exc:
            raise describe(path, option, Damage(name, -1, 0, 0, first_line(exc))) from None
    n_rows = open_array(root, path, "inputs", option).shape[0]
    off, length = values["run_offset"].astype(np.int64), values["run_length"].astype(np.int64)
    R = off.size
    bad = next((name for name in TABLES if values[name].shape[:1] != (R,)), None)
    if bad is None and R and (off[0] != 0 or np.any(off[1:] != off[:-1] + length[:-1]) or off[-1] + length[-1] > n_rows):
        bad = "run_offset"
    if bad is not None:
        raise describe(path, option, Damage(bad, -1, 0, 0, "does not agree with the other tables"))
    tables = Tables(off, length, values["run_done"].astype(bool), values["run_diverged"].astype(bool))
    if root.attrs.get("complete") and not tables.done.all():
        raise describe(path, option, Damage("run_done", -1, 0, 0, "the store is marked complete but runs are not done"))
    return tables


def _content_reason(name: str, values: NDArray, runs: NDArray, tables: Tables) -> str | None:
    """Why decoded rows cannot be what their finished runs hold (None: they can)."""
    if runs.size == 0:
        return None
    ok = runs >= 0
    done = tables.done[np.where(ok, runs, 0)] & ok
    if name == "torques":
        done &= ~tables.diverged[np.where(ok, runs, 0)]
    every = bool(done.all())  # the usual case: whole arrays, no row masks
    if not every and not done.any():
        return None
    if name == "run":
        wrong = (values != runs) if every else (values != runs) & done
        if wrong.any():
            first = int(np.flatnonzero(wrong)[0])
            return f"row {first} of the chunk names run {int(values[first])}, not {int(runs[first])}"
        return None
    finite = np.isfinite(values if every else values[done]).all()
    if not finite:
        return ("non-finite inputs in finished runs" if name == "inputs"
                else "non-finite labels in finished runs that did not diverge")
    return None


def _chunk_runs(tables: Tables, C: int, n_chunks: int, mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """How many runs of ``mask`` hold rows in each chunk."""
    count = np.zeros(n_chunks + 1, np.int64)
    runs = mask & (tables.lengths > 0)
    first = tables.offsets[runs] // C
    last = (tables.offsets[runs] + tables.lengths[runs] - 1) // C
    np.add.at(count, first, 1)
    np.add.at(count, last + 1, -1)
    return np.cumsum(count)[:n_chunks]


def scan(root, path: str | Path, tables: Tables, option: str, full: bool = False) -> list[Damage]:
    """Every damaged row chunk of a store (see the module's docstring for what each depth checks).

    Parameters
    ----------
    root : zarr.Group
        The store.
    path : str or Path
        Its folder.
    tables : Tables
        Its per-run tables (:func:`read_tables`).
    option : str
        The option that named the store.
    full : bool, optional
        Decode and check every chunk, and compare the recorded checksums (resume); default the
        checks of :func:`check` (open).

    Returns
    -------
    list of Damage
        In array, then row order.

    Raises
    ------
    StoreError
        An array's metadata does not parse.
    """
    path = Path(path)
    arrays = {name: open_array(root, path, name, option) for name in ROW_ARRAYS}
    n_rows, C = arrays["inputs"].shape[0], arrays["inputs"].chunks[0]
    n_chunks = -(-n_rows // C)
    any_done = _chunk_runs(tables, C, n_chunks, tables.done) > 0
    live = _chunk_runs(tables, C, n_chunks, tables.done & ~tables.diverged) > 0
    crc = chunks.crc_table(root) if full else None
    out = []
    for a, (name, arr) in enumerate(arrays.items()):
        if arr.shape[0] != n_rows or arr.chunks[0] != C:
            out.append(Damage(name, -1, 0, 0, "its rows or chunks differ from inputs'"))
            continue
        for i in range(n_chunks):
            lo, hi = i * C, min((i + 1) * C, n_rows)
            reason = _chunk_reason(path, arr, i, lo, hi, tables, name, full or name == "run",
                                   need=bool(any_done[i] and (name != "torques" or live[i])))
            if reason is None and crc is not None and crc.shape == (n_chunks, 3) and crc[i, a] >= 0:
                file = chunks.chunk_file(path, arr, i)
                if file is not None and file.exists() and zlib.crc32(file.read_bytes()) != crc[i, a]:
                    reason = "its checksum differs from the one recorded when it was written"
            if reason is not None:
                out.append(Damage(name, i, lo, hi, reason))
    return out


def _chunk_reason(path: Path, arr, i: int, lo: int, hi: int, tables: Tables, name: str, decode: bool,
                  need: bool) -> str | None:
    """Why row chunk ``i`` of ``arr`` is damaged (None: it is not)."""
    file = chunks.chunk_file(path, arr, i)
    if file is not None and not file.exists():
        return "missing" if need else None
    if file is not None:
        reason = chunks.header_reason(file, arr)
        if reason is not None:
            return reason
    if not decode:
        return None
    try:
        values = arr[lo:hi]
    except Exception as exc:
        return f"unreadable ({first_line(exc)})"
    return _content_reason(name, values, tables.run_of(lo, hi), tables)


def check(root, path: str | Path, option: str, full: bool = False) -> Tables:
    """Refuse a damaged store: the checks of :func:`read_tables` and :func:`scan`.

    Parameters
    ----------
    root : zarr.Group
        The store.
    path : str or Path
        Its folder.
    option : str
        The option that named the store.
    full : bool, optional
        As :func:`scan`'s.

    Returns
    -------
    Tables
        The per-run tables, read, with the recorded checksums.

    Raises
    ------
    StoreError
        The first damage found.
    """
    tables = read_tables(root, path, option)
    damage = scan(root, path, tables, option, full)
    if damage:
        raise describe(path, option, damage[0])
    tables.crc = chunks.crc_table(root)
    return tables


def repair(root, path: str | Path, tables: Tables, damage: list[Damage]) -> NDArray[np.int64]:
    """Remove each damaged chunk and mark the runs it held not done (so they are computed again).

    Parameters
    ----------
    root : zarr.Group
        The store, open for writing.
    path : str or Path
        Its folder.
    tables : Tables
        Its per-run tables; ``done`` is updated.
    damage : list of Damage
        Row chunks (:func:`scan`).

    Returns
    -------
    ndarray of int64
        The runs marked not done.
    """
    path = Path(path)
    reset = np.zeros(tables.done.size, bool)
    crc = chunks.crc_table(root)
    for d in damage:
        arr = root[d.array]
        file = chunks.chunk_file(path, arr, d.chunk)
        if file is not None:
            file.unlink(missing_ok=True)
        runs = np.unique(tables.run_of(d.first_row, d.stop_row))
        reset[runs[runs >= 0]] = True
        if crc is not None and 0 <= d.chunk < crc.shape[0]:
            crc[d.chunk, :] = -1
    if reset.any():
        root.update_attributes({"complete": False})  # first: an interruption from here on leaves an incomplete store
        if crc is not None:
            root[CRC_ARRAY][:] = crc
        tables.done[reset] = False
        root["run_done"][:] = tables.done
    return np.flatnonzero(reset)


def read_block(root, path: str | Path, lo: int, hi: int, tables: Tables, option: str = "data") -> tuple[NDArray, ...]:
    """Rows ``lo:hi`` of ``inputs``, ``torques`` and ``run``, each chunk's decoding and content checked.

    Parameters
    ----------
    root : zarr.Group
        The store.
    path : str or Path
        Its folder.
    lo, hi : int
        The rows.
    tables : Tables
        The per-run tables.
    option : str, optional
        The option that named the store.

    Returns
    -------
    tuple of 3 ndarrays
        The rows of each of :data:`ROW_ARRAYS`.

    Raises
    ------
    StoreError
        A chunk that does not decode, or rows that finished runs cannot hold.
    """
    runs = tables.run_of(lo, hi)
    out = []
    for a, name in enumerate(ROW_ARRAYS):
        arr = root[name]
        C, n = arr.chunks[0], arr.shape[0]
        _check_crc(root, Path(path), arr, a, lo, hi, tables, option)
        try:
            values = arr[lo:hi]
        except Exception as exc:
            bad = next((i for i in range(lo // C, -(-hi // C)) if not _decodes(arr, i * C, min((i + 1) * C, n))), lo // C)
            raise describe(path, option, Damage(name, bad, bad * C, min((bad + 1) * C, n),
                                                f"unreadable ({first_line(exc)})")) from None
        if _content_reason(name, values, runs, tables) is not None:
            for i in range(lo // C, -(-hi // C)):  # name the chunk
                a, b = max(lo, i * C), min(hi, (i + 1) * C)
                reason = _content_reason(name, values[a - lo:b - lo], runs[a - lo:b - lo], tables)
                if reason is not None:
                    raise describe(path, option, Damage(name, i, i * C, min((i + 1) * C, n), reason))
        out.append(values)
    return tuple(out)


def _check_crc(root, path: Path, arr, a: int, lo: int, hi: int, tables: Tables, option: str) -> None:
    """Compare the chunk files of rows ``lo:hi`` with their recorded CRC-32 (where recorded)."""
    crc = tables.crc
    C, n = arr.chunks[0], arr.shape[0]
    n_chunks = -(-n // C)
    if crc is None or crc.shape != (n_chunks, len(ROW_ARRAYS)):
        return
    for i in range(lo // C, -(-hi // C)):
        file = chunks.chunk_file(path, arr, i)
        if crc[i, a] >= 0 and file is not None and file.exists():
            if zlib.crc32(file.read_bytes()) != crc[i, a]:
                raise describe(path, option, Damage(arr.basename, i, i * C, min((i + 1) * C, n),
                                                    "its checksum differs from the one recorded when it was written"))


def _decodes(arr, lo: int, hi: int) -> bool:
    try:
        arr[lo:hi]
    except Exception:
        return False
    return True

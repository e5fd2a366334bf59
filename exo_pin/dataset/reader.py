"""The one reader of a training set that training uses: :class:`Dataset`, from :func:`open_dataset`.

Rows of finished runs only (a killed ``generate`` leaves rows of unfinished runs, never served),
their 70/15/15 split (:func:`exo_pin.dataset.store.split_of`), blocks in store order or shuffled,
per-family selection, column ranges and moments. It imports no controller.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import ExoPinError
from ..features import LEG, Layout
from ..paper import PAPER_SPLIT
from . import chunks, integrity, metadata
from .store import FORMAT, ROWS_PER_READ, SPLITS, _open_group, is_store, split_of

__all__ = ["Dataset", "open_dataset"]


@dataclass(eq=False)
class Dataset:
    """A training set opened for reading: only the rows of finished runs.

    Parameters
    ----------
    root : zarr.Group
        The store.
    rows : ndarray of int64
        Store row indices of the finished runs, ascending.
    path : Path, optional
        Where the store is.
    tables : integrity.Tables, optional
        Its per-run tables, read on open: with them every block read is checked
        (:func:`~exo_pin.dataset.integrity.read_block`).
    """

    root: object
    rows: NDArray[np.int64]
    path: Path | None = None
    tables: integrity.Tables | None = None

    @property
    def attrs(self) -> dict:
        return dict(self.root.attrs)

    @property
    def complete(self) -> bool:
        return bool(self.root.attrs.get("complete", False))

    @property
    def config(self) -> dict | None:
        return self.root.attrs.get("config")

    @property
    def config_sha256(self) -> str | None:
        """The hash that names this data set's configuration (older stores: computed from it)."""
        from .plan import config_hash

        stored = self.root.attrs.get("config_sha256")
        return stored or (config_hash(self.config) if self.config is not None else None)

    @property
    def layout(self) -> Layout:
        return Layout(len(self.root.attrs.get("output_names", LEG.output_names)))

    def __len__(self) -> int:
        return int(self.rows.size)

    def run_families(self) -> NDArray[np.int8]:
        """Each run's family, as an index into :data:`~exo_pin.dataset.plan.FAMILIES`."""
        from .plan import FAMILIES, Motion

        fams = [Motion(mode=m["mode"]).family for m in self.root.attrs.get("motions", [])]
        per_motion = np.array([FAMILIES.index(f) for f in fams] or [0], dtype=np.int8)
        return per_motion[self.root["run_motion"][:]]

    def _runs(self) -> NDArray[np.bool_]:
        """Which runs this data set serves (it always serves whole runs: their first rows tell)."""
        off = self.root["run_offset"][:]
        if not self.rows.size:
            return np.zeros(off.size, bool)
        at = np.minimum(np.searchsorted(self.rows, off), self.rows.size - 1)  # rows ascend
        return self.root["run_done"][:] & (self.rows[at] == off)

    def families(self) -> dict[str, int]:
        """Rows per family present."""
        from .plan import FAMILIES

        counts = np.zeros(len(FAMILIES), np.int64)
        runs = self._runs()
        np.add.at(counts, self.run_families()[runs], self.root["run_length"][:][runs])
        return {f: int(c) for f, c in zip(FAMILIES, counts) if c}

    def select(self, families: str | tuple[str, ...] | list[str]) -> Dataset:
        """The same store restricted to the rows of ``families`` (names of :data:`~exo_pin.dataset.plan.FAMILIES`)."""
        from .plan import FAMILIES

        wanted = (families,) if isinstance(families, str) else tuple(families)
        bad = [f for f in wanted if f not in FAMILIES]
        if bad:
            raise ExoPinError(f"families: unknown {', '.join(bad)}; expected some of {', '.join(FAMILIES)}")
        runs = self._runs() & np.isin(self.run_families(), [FAMILIES.index(f) for f in wanted])
        return Dataset(self.root, _run_rows(self.root, runs), self.path, self.tables)

    def arrays(self, start: int = 0, stop: int | None = None) -> tuple[NDArray, NDArray, NDArray]:
        """(inputs, torques, run) of the finished rows ``start:stop`` (positions in :attr:`rows`).

        Parameters
        ----------
        start : int, optional
            First position in :attr:`rows`.
        stop : int, optional
            Past the last; default the end.

        Returns
        -------
        inputs : ndarray of float32, shape (n, n_inputs)
        torques : ndarray of float32, shape (n, n_outputs)
            N m.
        run : ndarray of int32, shape (n,)
            Each row's run.
        """
        sel = self.rows[start:stop]
        if sel.size == 0:
            lay = self.layout
            return (np.empty((0, lay.n_inputs), np.float32), np.empty((0, lay.n_outputs), np.float32),
                    np.empty(0, np.int32))
        lo, hi = int(sel[0]), int(sel[-1]) + 1
        idx = sel - lo
        if self.tables is None:
            return (self.root["inputs"][lo:hi][idx], self.root["torques"][lo:hi][idx], self.root["run"][lo:hi][idx])
        x, y, run = integrity.read_block(self.root, self.path, lo, hi, self.tables)
        return x[idx], y[idx], run[idx]

    def _keep(self, rows: NDArray[np.int64], split: str | None, seed: int, stride: int) -> NDArray[np.bool_]:
        if split is not None and split not in SPLITS:
            raise ExoPinError(f"split: expected one of {', '.join(SPLITS)} or None, got {split!r}")
        keep = np.ones(rows.size, bool) if split is None else split_of(rows, seed) == SPLITS[split]
        if stride > 1:
            keep &= rows % stride == 0
        return keep

    def blocks(self, split: str | None = None, seed: int = 0, stride: int = 1, rows_per_read: int = ROWS_PER_READ,
               rng: np.random.Generator | None = None, with_family: bool = False,
               family_stride: NDArray | None = None) -> Iterator[tuple[NDArray, ...]]:
        """(inputs, torques) of ``split`` in blocks of up to ``rows_per_read`` store rows.

        In store order; with ``rng``, the blocks in a random order and the rows of each block
        shuffled (the shuffled minibatches of first-order training, without loading the store).
        ``with_family``: (inputs, torques, family index) instead. ``family_stride`` (one whole
        number per :data:`~exo_pin.dataset.plan.FAMILIES` entry) keeps every n-th row of each
        family on top of ``stride`` (per-family sampling).

        Parameters
        ----------
        split : {"train", "val", "test"}, optional
            The split; default every row.
        seed : int, optional
            Of the split (:func:`split_of`).
        stride : int, optional
            Keep every n-th store row.
        rows_per_read : int, optional
            Store rows per block.
        rng : numpy.random.Generator, optional
            Shuffle the blocks and the rows within each.
        with_family : bool, optional
            Yield the rows' family indices too.
        family_stride : array_like of int, optional
            Per family, keep every n-th store row.

        Yields
        ------
        inputs : ndarray of float32, shape (n, n_inputs)
        torques : ndarray of float32, shape (n, n_outputs)
        family : ndarray of int8, shape (n,)
            Only with ``with_family``.

        Raises
        ------
        ExoPinError
            An unknown split.
        """
        n_blocks = -(-len(self) // rows_per_read)
        order = range(n_blocks) if rng is None else rng.permutation(n_blocks)
        run_family = self.run_families() if (with_family or family_stride is not None) else None
        for b in order:
            s = int(b) * rows_per_read
            x, y, run = self.arrays(s, s + rows_per_read)
            keep = self._keep(self.rows[s:s + rows_per_read], split, seed, stride)
            if family_stride is not None:
                every = np.asarray(family_stride, dtype=np.int64)[run_family[run]]
                keep &= self.rows[s:s + rows_per_read] % every == 0
            x, y, run = x[keep], y[keep], run[keep]
            if rng is not None:
                perm = rng.permutation(x.shape[0])
                x, y, run = x[perm], y[perm], run[perm]
            yield (x, y, run_family[run]) if with_family else (x, y)

    def n_blocks(self, rows_per_read: int = ROWS_PER_READ) -> int:
        return -(-len(self) // rows_per_read)

    def load(self, split: str | None = None, seed: int = 0, stride: int = 1, max_rows: int | None = None,
             with_family: bool = False, family_stride: NDArray | None = None) -> tuple[NDArray, ...]:
        """Rows of ``split`` (or all rows), every ``stride``-th, at most ``max_rows``, as float64.

        With ``max_rows`` the stride grows so that about twice ``max_rows`` rows are read, spread
        over the whole store (every run contributes, memory stays bounded), then a seeded random
        subset of ``max_rows`` is taken. ``with_family`` and ``family_stride`` as in :meth:`blocks`
        (the families come back as int64).

        Parameters
        ----------
        split : {"train", "val", "test"}, optional
            The split; default every row.
        seed : int, optional
            Of the split and of the ``max_rows`` subset.
        stride : int, optional
            Keep every n-th store row.
        max_rows : int, optional
            At most this many rows.
        with_family : bool, optional
            Return the rows' family indices too.
        family_stride : array_like of int, optional
            Per family, keep every n-th store row.

        Returns
        -------
        inputs : ndarray of float64, shape (n, n_inputs)
        torques : ndarray of float64, shape (n, n_outputs)
            N m.
        family : ndarray of int64, shape (n,)
            Only with ``with_family``.

        Raises
        ------
        ExoPinError
            An unknown split.
        """
        if max_rows is not None:
            share = 1.0 if split is None else PAPER_SPLIT[SPLITS[split]]
            stride = max(stride, int(len(self) * share // (2 * max_rows)))
        parts = list(zip(*self.blocks(split, seed, stride, with_family=True, family_stride=family_stride)))
        lay = self.layout
        x = np.concatenate(parts[0]) if parts else np.empty((0, lay.n_inputs), np.float32)
        y = np.concatenate(parts[1]) if parts else np.empty((0, lay.n_outputs), np.float32)
        fam = np.concatenate(parts[2]) if parts else np.empty(0, np.int8)
        if max_rows is not None and x.shape[0] > max_rows:
            pick = np.sort(np.random.default_rng(seed).choice(x.shape[0], max_rows, replace=False))
            x, y, fam = x[pick], y[pick], fam[pick]
        out = (x.astype(np.float64), y.astype(np.float64))
        return (*out, fam.astype(np.int64)) if with_family else out

    def ranges(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Per-column (input min, input max, torque min, torque max) over every finished row."""
        lay = self.layout
        lo_x, hi_x = np.full(lay.n_inputs, np.inf), np.full(lay.n_inputs, -np.inf)
        lo_y, hi_y = np.full(lay.n_outputs, np.inf), np.full(lay.n_outputs, -np.inf)
        for x, y in self.blocks():
            if x.shape[0]:
                lo_x, hi_x = np.minimum(lo_x, x.min(0)), np.maximum(hi_x, x.max(0))
                lo_y, hi_y = np.minimum(lo_y, y.min(0)), np.maximum(hi_y, y.max(0))
        return lo_x, hi_x, lo_y, hi_y

    def moments(self, split: str | None = None, seed: int = 0) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Per-column (input mean, input SD, torque mean, torque SD) over the rows of ``split``, in float64.

        One streaming pass (shifted sums, so float64 keeps its precision on tens of millions of rows).

        Parameters
        ----------
        split : {"train", "val", "test"}, optional
            The split; default every row.
        seed : int, optional
            Of the split.

        Returns
        -------
        input_mean, input_sd : ndarray, shape (n_inputs,)
        torque_mean, torque_sd : ndarray, shape (n_outputs,)
            N m.

        Raises
        ------
        ExoPinError
            No rows in the split, or an unknown split.
        """
        lay = self.layout
        n, shift = 0, None
        s1 = np.zeros(lay.n_inputs + lay.n_outputs)
        s2 = np.zeros_like(s1)
        for x, y in self.blocks(split, seed):
            if not x.shape[0]:
                continue
            z = np.concatenate([x, y], axis=1).astype(np.float64)
            if shift is None:
                shift = z[0].copy()
            z -= shift
            n, s1, s2 = n + z.shape[0], s1 + z.sum(0), s2 + (z * z).sum(0)
        if n == 0:
            raise ExoPinError(f"data: {self.path} has no rows in split {split!r}")
        mean = s1 / n
        sd = np.sqrt(np.maximum(s2 / n - mean * mean, 0.0))
        mean += shift
        ni = lay.n_inputs
        return mean[:ni], sd[:ni], mean[ni:], sd[ni:]

    def provenance(self) -> dict:
        """What names this data set reproducibly: configuration hash, configuration, rows, version."""
        return {"config_sha256": self.config_sha256, "config": self.config, "rows": len(self),
                "package_version": self.root.attrs.get("package_version")}


def _run_rows(root, runs: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Store row indices, ascending, of the runs selected by ``runs`` (a mask over the runs)."""
    off, length = root["run_offset"][:], root["run_length"][:]
    return np.concatenate([np.arange(o, o + n) for o, n, k in zip(off, length, runs) if k]
                          or [np.empty(0, np.int64)]).astype(np.int64)


def open_dataset(path: str | Path, option: str = "data") -> Dataset:
    """Open a training set; rows of runs that are not done (an interrupted generate) are left out.

    The store is checked first (:func:`~exo_pin.dataset.integrity.check`: metadata, per-run tables,
    every chunk of a finished run present and of its recorded size, the ``run`` chunks decoded), and
    every block read later is checked as it is decoded.

    Parameters
    ----------
    path : str or Path
        The store.
    option : str, optional
        How the messages name it (the command line passes its option: ``--data``, ``--test``, ``--eval``).

    Returns
    -------
    Dataset

    Raises
    ------
    ExoPinError
        Not a path, not a Zarr store, not an exo_pin training set, or damaged
        (:class:`~exo_pin.errors.StoreError`, naming the array and the chunk).
    """
    import os

    if not isinstance(path, (str, os.PathLike)):
        raise ExoPinError(f"{option}: expected the path of a store, got {type(path).__name__}")
    path = Path(path)
    if not (path / "zarr.json").exists():
        raise ExoPinError(f"{option}: {path} is not an exo_pin Zarr store")
    reason = chunks.root_metadata_reason(path)
    if reason is None and not is_store(path):
        raise ExoPinError(f"{option}: {path} is a Zarr group but not an exo_pin training set (its format is not {FORMAT!r})")
    metadata.check_metadata(path, option)  # before zarr reads an array: every array's zarr.json is the format's
    root = _open_group(path, option, "r")
    tables = integrity.check(root, path, option)
    return Dataset(root, _run_rows(root, tables.done), path, tables)

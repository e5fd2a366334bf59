"""The training set on disk (Zarr v3) and the one reader that training uses.

Store (one group): float32 ``inputs`` (N x 23, :mod:`exo_pin.features`) and ``torques`` (N x 7),
int32 ``run`` (N), row-aligned, chunked and compressed; per-run tables (``run_*``: motion,
subject, row offset and length, done flag, tracking error, distance of the labels from the
ideal inverse dynamics, moments for the correlation table); the configuration, its hash and the
provenance in the attributes.

Resumable by construction: every run has a fixed row range (:mod:`.plan`), and a task's rows
are written, then its runs marked done. zarr's local store replaces each chunk file atomically,
so a kill leaves every chunk either as it was or as it became; rows of runs not marked done
are never served by :func:`open_dataset`.

:class:`Dataset` is the reader: rows of finished runs, their 70/15/15 split (MATLAB's
``dividerand``, drawn per row from a counter-based hash of the row index and a seed, so it is
reproducible and independent of how the store is read), blocks in store order or shuffled, and
column ranges. It imports no controller.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .._version import __version__
from ..errors import ExoPinError
from ..features import LEG, Layout
from ..paper import PAPER_SAMPLES, PAPER_SPLIT
from ..resources import JOINT_NAMES
from .plan import GenerationConfig, Plan, Task

__all__ = ["FORMAT", "SPLITS", "split_of", "Dataset", "open_dataset", "create_store", "open_for_resume",
           "write_task", "is_store", "check_new_store"]

FORMAT = "exo_pin training set v1"
SPLITS = {"train": 0, "val": 1, "test": 2}
CHUNK_ROWS = 1 << 16
ROWS_PER_READ = 1 << 18


def split_of(rows: NDArray[np.int64], seed: int = 0,
             fractions: tuple[float, float] = PAPER_SPLIT[:2]) -> NDArray[np.int8]:
    """0 (train), 1 (validation) or 2 (test) for each row index: a splitmix64 hash of (row, seed)."""
    z = (np.asarray(rows, dtype=np.uint64) + np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)) * np.uint64(1)
    with np.errstate(over="ignore"):
        z = z + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    u = (z >> np.uint64(11)).astype(np.float64) / float(1 << 53)
    return np.where(u < fractions[0], 0, np.where(u < fractions[0] + fractions[1], 1, 2)).astype(np.int8)


# ---------------------------------------------------------------- writer
def is_store(path: str | Path) -> bool:
    """Whether ``path`` is a Zarr group written by :func:`create_store` (its format marker)."""
    import json

    meta = Path(path) / "zarr.json"
    if not meta.is_file():
        return False
    try:
        attrs = json.loads(meta.read_text(encoding="utf-8")).get("attributes", {})
    except (OSError, ValueError):
        return False
    return attrs.get("format") == FORMAT


def create_store(path: Path, config: GenerationConfig, plan: Plan, layout: Layout = LEG):
    """A new store with every array allocated (NaN rows) and the configuration in its attributes."""
    import zarr
    from zarr.codecs import BloscCodec

    from ..friction import leg_friction

    root = zarr.open_group(str(path), mode="w")
    n, R = max(plan.n_rows, 1), len(plan.lengths)
    chunk = min(CHUNK_ROWS, n)
    ni, no = layout.n_inputs, layout.n_outputs
    # Blosc-LZ4 with byte shuffle: several GB/s, so the single writer keeps up with the workers.
    fast = [BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")]
    root.create_array("inputs", shape=(n, ni), chunks=(chunk, ni), dtype="float32", fill_value=np.nan, compressors=fast)
    root.create_array("torques", shape=(n, no), chunks=(chunk, no), dtype="float32", fill_value=np.nan, compressors=fast)
    root.create_array("run", shape=(n,), chunks=(chunk,), dtype="int32", fill_value=-1, compressors=fast)
    tables = {
        "run_offset": plan.offsets, "run_length": plan.lengths,
        "run_motion": np.array(plan.runs_motion, dtype=np.int32), "run_subject": np.array(plan.runs_subject, dtype=np.int32),
    }
    for name, values in tables.items():
        root.create_array(name, shape=(R,), chunks=(R,), dtype=values.dtype)[:] = values
    m = 1 + ni + no
    root.create_array("run_done", shape=(R,), chunks=(R,), dtype="bool", fill_value=False)
    root.create_array("run_diverged", shape=(R,), chunks=(R,), dtype="bool", fill_value=False)
    root.create_array("run_max_error_deg", shape=(R, no), chunks=(R, no), dtype="float32", fill_value=np.nan)
    root.create_array("run_labels_minus_ideal_rms_nm", shape=(R, no), chunks=(R, no), dtype="float32", fill_value=np.nan)
    root.create_array("run_moments", shape=(R, m, m), chunks=(R, m, m), dtype="float64", fill_value=0.0)
    fr = leg_friction()
    root.attrs.update({
        "format": FORMAT,
        "config": config.to_dict(),
        "config_sha256": config.hash(),
        "motions": [asdict(mo) | {"label": mo.label} for mo in config.motions()],
        "subjects_in_lb": config.all_subjects(),
        "input_names": list(layout.input_names),
        "output_names": list(layout.output_names),
        "joint_names": list(JOINT_NAMES),
        "units": {"inputs": "rad, rad/s, rad/s^2 (SI), height m, mass kg", "torques": "N m",
                  "input_units": list(layout.input_units)},
        "controller": {"name": "ctc", "equation": "paper eq (44) + friction compensation", "kp": config.kp, "kv": config.kv},
        "friction": {k: getattr(fr, k).tolist() for k in ("breakaway_torque", "coulomb_torque", "viscous", "breakaway_velocity")},
        "n_rows": plan.n_rows,
        "paper_samples": PAPER_SAMPLES,
        "package_version": __version__,
        "complete": False,
    })
    return root


def open_for_resume(path: Path, config: GenerationConfig):
    """An existing store of the same configuration, opened for writing the tasks not yet done."""
    import zarr

    root = zarr.open_group(str(path), mode="r+")
    _readable(root, path, "output")
    if root.attrs.get("config") != config.to_dict():
        raise ExoPinError(f"output: {path} holds a data set with another configuration; "
                         "give the same options to resume it, or another --output")
    for partial in path.rglob("*.partial"):  # temporary files of an interrupted atomic write
        partial.unlink(missing_ok=True)
    return root


def write_task(root, plan: Plan, task: Task, res, layout: Layout = LEG) -> None:
    """Write a task's rows and summaries, then mark its runs done (last, so a kill loses nothing)."""
    K = len(task.subjects)
    r0, r1 = task.first_run, task.first_run + K
    start = int(plan.offsets[r0])
    n = res.reference.shape[0]
    stop = start + n * K
    # Rows are run-major: subject k's run occupies [start + k n, start + (k + 1) n).
    root["inputs"][start:stop] = layout.pack_reference(res.reference, res.subjects).reshape(-1, layout.n_inputs)
    root["torques"][start:stop] = res.torques.transpose(1, 0, 2).reshape(-1, layout.n_outputs)
    root["run"][start:stop] = np.repeat(np.arange(r0, r1, dtype=np.int32), n)
    root["run_max_error_deg"][r0:r1] = res.max_error_deg
    root["run_labels_minus_ideal_rms_nm"][r0:r1] = res.ideal_rms_nm
    root["run_moments"][r0:r1] = res.moments
    root["run_diverged"][r0:r1] = res.diverged
    done = root["run_done"][:]
    done[r0:r1] = True
    root["run_done"][:] = done  # last: the task's rows are in place before they count


def _readable(root, path: Path, option: str) -> None:
    """Read every per-run table once: a damaged store is bad input named by its path, not a codec's traceback."""
    for name in ("run_offset", "run_length", "run_done", "run_motion", "run_subject"):
        try:
            root[name][:]
        except Exception as exc:  # zarr, numcodecs and the file system each raise their own
            raise ExoPinError(f"{option}: {path} is damaged ({name}: {type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'}); delete it to start "
                              "again, or give another store") from None


def check_new_store(path: Path) -> None:
    """Refuse to create a store where something that is not one of ours already is: never delete it."""
    if path.is_file() or (path.exists() and not path.is_dir()):
        raise ExoPinError(f"output: {path} exists and is not a folder; give the path of a new store")
    if path.is_dir() and any(path.iterdir()):
        what = "a Zarr group of another kind" if (path / "zarr.json").exists() else "a folder with files in it"
        raise ExoPinError(f"output: {path} is {what}, not an exo_pin training set; refusing to overwrite it "
                         "(give a new or empty folder)")


# ---------------------------------------------------------------- reader
@dataclass(eq=False)
class Dataset:
    """A training set opened for reading: only the rows of finished runs.

    Attributes:
        root: the Zarr group.
        rows: store row indices of the finished runs, ascending.
        path: where the store is.
    """

    root: object
    rows: NDArray[np.int64]
    path: Path | None = None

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
        return Dataset(self.root, _run_rows(self.root, runs), self.path)

    def arrays(self, start: int = 0, stop: int | None = None) -> tuple[NDArray, NDArray, NDArray]:
        """(inputs, torques, run) of the finished rows ``start:stop`` (positions in :attr:`rows`)."""
        sel = self.rows[start:stop]
        if sel.size == 0:
            lay = self.layout
            return (np.empty((0, lay.n_inputs), np.float32), np.empty((0, lay.n_outputs), np.float32),
                    np.empty(0, np.int32))
        lo, hi = int(sel[0]), int(sel[-1]) + 1
        idx = sel - lo
        return (self.root["inputs"][lo:hi][idx], self.root["torques"][lo:hi][idx], self.root["run"][lo:hi][idx])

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


def open_dataset(path: str | Path) -> Dataset:
    """Open a training set; rows of runs that are not done (an interrupted generate) are left out."""
    import zarr

    path = Path(path)
    if not (path / "zarr.json").exists():
        raise ExoPinError(f"data: {path} is not an exo_pin Zarr store")
    if not is_store(path):
        raise ExoPinError(f"data: {path} is a Zarr group but not an exo_pin training set (its format is not {FORMAT!r})")
    root = zarr.open_group(str(path), mode="r")
    _readable(root, path, "data")
    return Dataset(root, _run_rows(root, root["run_done"][:]), path)

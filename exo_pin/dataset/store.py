"""The training set on disk (Zarr v3): its layout, creating and resuming it, writing a task.

Store (one group): float32 ``inputs`` (N x 23, :mod:`exo_pin.features`) and ``torques`` (N x 7),
int32 ``run`` (N), row-aligned, chunked and compressed; per-run tables (``run_*``: motion,
subject, row offset and length, done flag, tracking error, distance of the labels from the
ideal inverse dynamics, moments for the correlation table); the configuration, its hash and the
provenance in the attributes.

Resumable by construction: every run has a fixed row range (:mod:`.plan`), and a piece's rows
are written, then the CRC-32 of the chunks it touched recorded (``chunk_crc32``), then its runs
marked done. zarr's local store replaces each chunk file atomically, so a kill, a full disk or a
file-size limit leaves every chunk either as it was or as it became; rows of runs not marked done
are never served by :func:`open_dataset`. A store is checked on open and, thoroughly, on resume
(:mod:`.integrity`): a damaged chunk's runs are computed again.

The split of rows (:func:`split_of`, 70/15/15 as MATLAB's ``dividerand``, drawn per row from a
counter-based hash of the row index and a seed, so it is reproducible and independent of how the
store is read) is defined here; the reader, :class:`~exo_pin.dataset.reader.Dataset`, is in
:mod:`.reader`. It imports no controller.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .._version import __version__
from ..errors import ExoPinError, StoreError
from ..features import LEG, Layout
from ..paper import PAPER_SAMPLES, PAPER_SPLIT
from ..util.resources import JOINT_NAMES
from . import chunks, integrity, metadata
from .plan import GenerationConfig, Plan, Task

__all__ = ["FORMAT", "SPLITS", "split_of", "create_store", "open_for_resume", "write_task", "is_store", "check_new_store",
           "check_target", "OWN_ENTRIES"]

FORMAT = "exo_pin training set v1"
SPLITS = {"train": 0, "val": 1, "test": 2}
CHUNK_ROWS = 1 << 16
ROWS_PER_READ = 1 << 18


def split_of(rows: NDArray[np.int64], seed: int = 0,
             fractions: tuple[float, float] = PAPER_SPLIT[:2]) -> NDArray[np.int8]:
    """0 (train), 1 (validation) or 2 (test) for each row index: a splitmix64 hash of (row, seed).

    Parameters
    ----------
    rows : ndarray of int64
        Store row indices.
    seed : int, optional
        Of the split.
    fractions : tuple of 2 floats, optional
        The train and validation shares (default the paper's 70/15; the rest is test).

    Returns
    -------
    ndarray of int8
        Shaped as ``rows``.
    """
    with np.errstate(over="ignore"):  # arithmetic modulo 2**64, as splitmix64 means it
        z = (np.asarray(rows, dtype=np.uint64) + np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)) * np.uint64(1)
        z = z + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    u = (z >> np.uint64(11)).astype(np.float64) / float(1 << 53)
    return np.where(u < fractions[0], 0, np.where(u < fractions[0] + fractions[1], 1, 2)).astype(np.int8)


# ---------------------------------------------------------------- writer
def is_store(path: str | Path) -> bool:
    """Whether ``path`` is a Zarr group written by :func:`create_store` (its format marker).

    Parameters
    ----------
    path : str or Path
        A folder.

    Returns
    -------
    bool
    """
    from ..util.reading import read_json

    meta = Path(path) / "zarr.json"
    if not meta.is_file():
        return False
    try:
        attrs = read_json(meta, "zarr.json").get("attributes", {})
    except ExoPinError:  # not JSON, not an object, nested too deep, too large: not one of ours
        return False
    return isinstance(attrs, dict) and attrs.get("format") == FORMAT


def create_store(path: Path, config: GenerationConfig, plan: Plan, layout: Layout = LEG):
    """A new store with every array allocated (NaN rows) and the configuration in its attributes.

    Parameters
    ----------
    path : Path
        The store's folder (overwritten: :func:`check_new_store` first).
    config : GenerationConfig
        What it will hold.
    plan : Plan
        Its runs' row ranges (:func:`~exo_pin.dataset.plan.make_plan`).
    layout : Layout, optional
        The input and output columns.

    Returns
    -------
    zarr.Group
        The store's root, open for writing.
    """
    import zarr
    from zarr.codecs import BloscCodec

    from ..leg.friction import leg_friction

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
    n_chunks = -(-n // chunk)
    root.create_array(chunks.CRC_ARRAY, shape=(n_chunks, len(chunks.ROW_ARRAYS)),
                      chunks=(n_chunks, len(chunks.ROW_ARRAYS)), dtype="int64", fill_value=-1)
    fr = leg_friction()
    root.update_attributes({  # one write of zarr.json (attrs.update writes it once per key)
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


def _open_group(path: Path, option: str, mode: str):
    """The store's root group; root metadata that does not parse is a :class:`~exo_pin.errors.StoreError`."""
    import zarr

    reason = chunks.root_metadata_reason(path)
    if reason is None:
        try:
            return zarr.open_group(str(path), mode=mode)
        except Exception as exc:  # zarr and json each raise their own
            reason = f"zarr.json: {type(exc).__name__}"
    raise integrity.describe(path, option, integrity.Damage("zarr.json", -1, 0, 0, reason.split(": ", 1)[1]))


def check_target(path: str | Path, config: GenerationConfig, option: str = "output") -> bool:
    """Whether ``generate(config, path)`` can start: a store of ``config`` whose tables are whole (it
    resumes), or a place for a new store. Reads only: nothing is written or removed.

    Parameters
    ----------
    path : str or Path
        The store's folder.
    config : GenerationConfig
        What it must hold.
    option : str, optional
        The option that names it, for the messages.

    Returns
    -------
    bool
        True: an existing store, resumed; False: a new one.

    Raises
    ------
    ExoPinError
        ``path`` holds something else, a store of another configuration, or a damaged store whose
        runs cannot be told apart (its metadata or per-run tables; :class:`~exo_pin.errors.StoreError`).
    """
    path = Path(path)
    if not is_store(path):
        check_new_store(path, option)
        return False
    root = _open_group(path, option, "r")
    if root.attrs.get("config") != config.to_dict():
        raise ExoPinError(f"{option}: {path} holds a data set with another configuration; "
                          "give the same options to resume it, or another store")
    metadata.check_metadata(path, option)  # every array's zarr.json is the format's, before zarr reads one
    integrity.read_tables(root, path, option)
    for name in chunks.ROW_ARRAYS:
        integrity.open_array(root, path, name, option)
    return True


def open_for_resume(path: Path, config: GenerationConfig, plan: Plan | None = None, option: str = "output"):
    """An existing store of the same configuration, checked and repaired, opened for writing the runs not yet done.

    Every chunk is decoded and checked (:func:`~exo_pin.dataset.integrity.scan`, ``full=True``);
    a damaged one is removed and the runs it held are marked not done, said once on stderr.

    Parameters
    ----------
    path : Path
        The store.
    config : GenerationConfig
        The configuration it must hold.
    plan : Plan, optional
        Its plan: the run tables must agree with it.
    option : str, optional
        The option that names the store, for the messages.

    Returns
    -------
    zarr.Group
        The store's root, open for writing.

    Raises
    ------
    ExoPinError
        A store of another configuration, or one whose metadata or per-run tables are damaged
        (:class:`~exo_pin.errors.StoreError`); nothing is changed then.
    """
    import sys

    path = Path(path)
    check_target(path, config, option)
    root = _open_group(path, option, "r+")
    tables = integrity.read_tables(root, path, option)
    if plan is not None and (not np.array_equal(tables.offsets, plan.offsets) or
                             not np.array_equal(tables.lengths, plan.lengths)):
        raise integrity.describe(path, option, integrity.Damage("run_offset", -1, 0, 0, "does not match the plan"))
    for partial in path.rglob("*.partial"):  # temporary files of an interrupted atomic write
        partial.unlink(missing_ok=True)
    damage = integrity.scan(root, path, tables, option, full=True)
    if damage:
        runs = integrity.repair(root, path, tables, damage)
        more = f" and {len(damage) - 1} more" if len(damage) > 1 else ""
        print(f"exo-pin: warning: {option}: {path} is damaged ({damage[0].describe()}{more}); "
              f"computing its {runs.size} run(s) again", file=sys.stderr)
    return root


def write_task(root, plan: Plan, task: Task, res, layout: Layout = LEG) -> None:
    """Write a task's (or a piece's) rows, their chunks' checksums and summaries, then mark its runs done
    (last, so a kill loses nothing finished).

    Parameters
    ----------
    root : zarr.Group
        The store, open for writing.
    plan : Plan
        Its plan.
    task : Task
        The task computed.
    res : TaskResult
        What the task sent back (:func:`~exo_pin.dataset.worker.compute_task`).
    layout : Layout, optional
        The input and output columns.
    """
    K = len(task.subjects)
    r0, r1 = task.first_run, task.first_run + K
    start = int(plan.offsets[r0])
    n = res.reference.shape[0]
    stop = start + n * K
    # Rows are run-major: subject k's run occupies [start + k n, start + (k + 1) n).
    # Every chunk is written, even one that equals the fill value (a diverged run's NaN labels), so
    # that a missing chunk file always means damage.
    full = {"write_empty_chunks": True}
    chunks.forget_checksums(root, start, stop)  # first: a recorded checksum always describes its file
    root["inputs"].with_config(full)[start:stop] = layout.pack_reference(res.reference, res.subjects).reshape(
        -1, layout.n_inputs)
    root["torques"].with_config(full)[start:stop] = res.torques.transpose(1, 0, 2).reshape(-1, layout.n_outputs)
    root["run"].with_config(full)[start:stop] = np.repeat(np.arange(r0, r1, dtype=np.int32), n)
    chunks.record_checksums(root, Path(root.store.root), start, stop)
    root["run_max_error_deg"][r0:r1] = res.max_error_deg
    root["run_labels_minus_ideal_rms_nm"][r0:r1] = res.ideal_rms_nm
    root["run_moments"][r0:r1] = res.moments
    root["run_diverged"][r0:r1] = res.diverged
    _mark_done(root, r0, r1)


def _mark_done(root, r0: int, r1: int) -> None:
    """Mark runs ``r0:r1`` done: the commit, last, once their rows and summaries are in place."""
    done = root["run_done"][:]
    done[r0:r1] = True
    root["run_done"][:] = done


OWN_ENTRIES = ("zarr.json", *chunks.ROW_ARRAYS, *chunks.TABLES, chunks.CRC_ARRAY)
"""What :func:`create_store` puts in a store's folder (and all that a failed ``generate`` may remove)."""


def check_new_store(path: Path, option: str = "output") -> None:
    """Refuse to create a store where something that is not one of ours already is: never delete it.

    Parameters
    ----------
    path : Path
        Where the store would go.
    option : str, optional
        The option that names it, for the messages.

    Raises
    ------
    ExoPinError
        ``path`` is a file, or a folder with files in it; :class:`~exo_pin.errors.StoreError`
        where its ``zarr.json`` does not parse (a damaged store, kept as it is).
    """
    path = Path(path)
    if path.is_file() or (path.exists() and not path.is_dir()):
        raise ExoPinError(f"{option}: {path} exists and is not a folder; give the path of a new store")
    if path.is_dir() and any(path.iterdir()):
        reason = chunks.root_metadata_reason(path)
        if reason is not None:
            raise StoreError(f"{option}: {path} is damaged ({reason}); it is kept as it is: delete it to start "
                             "again, or give another store", option=option, file=path, column="zarr.json")
        what = "a Zarr group of another kind" if (path / "zarr.json").exists() else "a folder with files in it"
        raise ExoPinError(f"{option}: {path} is {what}, not an exo_pin training set; refusing to overwrite it "
                          "(give a new or empty folder)")

"""The held-out evaluation sets: what a trained network is scored on beyond its own test split.

:func:`build_evalsets` writes one store per set into a folder, and ``sets.json`` naming them:

* ``paper`` — Fig 10's two movements at Table 2's ten speeds (CTC labels, as training);
* ``normative`` — the normative walking family, other seeds than training's (CTC labels);
* ``random`` — the random gait family, other seeds (CTC labels);
* ``walking_slow``, ``walking_fast`` — the two real speed classes' mean curves (CTC labels);
* ``cgm23_spont`` — another laboratory's normative walking (CGM 2.3, adults at spontaneous speed), the
  one source no training set or fitted family is built from (``exo-pin train`` refuses a store of it);

all for subjects off Table 2's grid (default :data:`exo_pin.leg.subject.HELD_OUT_SUBJECTS`, 65 in /
195 lb and 72 in / 155 lb) and recorded at the paper's tenfold downsample. Each store is
resumable like any ``generate``; a rerun skips finished sets. Every set's store (and the index)
is checked before the first is generated (:func:`check_evalsets`), so a folder that cannot hold
the last set is refused at once, not after the others ran.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ExoPinError
from ..leg.subject import HELD_OUT_SUBJECTS  # re-exported: the subjects the sets are for
from ..util.writing import write_json
from .plan import GenerationConfig

__all__ = ["HELD_OUT_SUBJECTS", "evalset_configs", "build_evalsets", "check_evalsets", "read_index"]

INDEX = "sets.json"


def evalset_configs(subjects=HELD_OUT_SUBJECTS, seed: int = 1000, motions: int = 3,
                    downsample: int = 10) -> dict[str, GenerationConfig]:
    """The configuration of every set, by name.

    Parameters
    ----------
    subjects : sequence of (float, float), optional
        The subjects, (height in, weight lb); default :data:`~exo_pin.leg.subject.HELD_OUT_SUBJECTS`.
    seed : int, optional
        Seed of the seeded families (``normative``, ``random``), away from training's.
    motions : int, optional
        Motions per subject of the ``normative`` and ``random`` sets.
    downsample : int, optional
        Keep every n-th sample of each run (the paper's tenfold by default).

    Returns
    -------
    dict of str to GenerationConfig
        ``paper``, ``normative``, ``random``, ``walking_slow``, ``walking_fast`` and ``cgm23_spont``.
    """
    base = {"subject_pairs": tuple(subjects), "downsample": downsample, "seed": seed}
    none = {"modes": (), **base}
    return {
        "paper": GenerationConfig(**base),
        "normative": GenerationConfig(normative_motions=motions, **none),
        "random": GenerationConfig(gait_motions=motions, **none),
        "walking_slow": GenerationConfig(walking=("slow",), **none),
        "walking_fast": GenerationConfig(walking=("fast",), **none),
        "cgm23_spont": GenerationConfig(walking=("cgm23_spont",), **none),
    }


def build_evalsets(output: str | Path, subjects=HELD_OUT_SUBJECTS, seed: int = 1000, motions: int = 3,
                   workers: int | None = None, progress: bool = True) -> dict[str, str]:
    """Generate (or resume) every set into ``output`` and write its index.

    Parameters
    ----------
    output : str or Path
        The folder (created): one ``<name>.zarr`` store per set and ``sets.json``.
    subjects : sequence of (float, float), optional
        The subjects, (height in, weight lb); default :data:`~exo_pin.leg.subject.HELD_OUT_SUBJECTS`.
    seed : int, optional
        Seed of the seeded families.
    motions : int, optional
        Motions per subject of the ``normative`` and ``random`` sets.
    workers : int, optional
        Local worker processes (default: all cores).
    progress : bool, optional
        Show a progress bar on stderr.

    Returns
    -------
    dict of str to str
        Set name -> store path.
    """
    from .run import generate

    out = Path(output)
    configs = evalset_configs(subjects, seed, motions)
    check_evalsets(out, configs, workers)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, config in configs.items():
        path = out / f"{name}.zarr"
        generate(config, path, workers=workers, progress=progress)
        paths[name] = path.name
    index = {"format": "exo_pin evaluation sets v1", "subjects_in_lb": [list(s) for s in subjects], "seed": seed,
             "sets": paths}
    write_json(out / INDEX, index)
    return {k: str(out / v) for k, v in paths.items()}


def check_evalsets(output: str | Path, configs: dict[str, GenerationConfig], workers: int | None = None) -> None:
    """Refuse, before any set is generated, a folder where some set's store or the index cannot go.

    Reads only: each ``<name>.zarr`` must be a store of that set's configuration whose tables
    are whole (:func:`~exo_pin.dataset.store.check_target`) or a place for a new one, each set
    must fit the machine (:func:`~exo_pin.dataset.estimate.check_fits`), and ``sets.json`` must
    not be a folder.

    Parameters
    ----------
    output : str or Path
        The folder.
    configs : dict of str to GenerationConfig
        The sets (:func:`evalset_configs`).
    workers : int, optional
        Local worker processes.

    Raises
    ------
    ExoPinError
        The first set (or the index) that cannot be written, naming its path.
    """
    from .estimate import check_fits
    from .run import cores
    from .store import check_target

    out = Path(output)
    if out.exists() and not out.is_dir():
        raise ExoPinError(f"output: {out} exists and is not a folder")
    for name, config in configs.items():
        path = out / f"{name}.zarr"
        check_fits(config, workers or cores(), path)
        check_target(path, config)
    index = out / INDEX
    if index.is_dir() or (index.exists() and not index.is_file()):
        raise ExoPinError(f"output: {index} exists and is not a file; move it away to write the index there")


def read_index(folder: str | Path) -> dict[str, str]:
    """The sets of a folder written by :func:`build_evalsets`.

    Parameters
    ----------
    folder : str or Path
        The folder holding ``sets.json``.

    Returns
    -------
    dict of str to str
        Set name -> store path.

    Raises
    ------
    ExoPinError
        No ``sets.json``, or one that is not an evaluation-set index.
    """
    from ..util.reading import read_json, shown

    folder = Path(folder)
    try:  # a regular file, bounded, an object nested at most 64 deep
        index = read_json(folder / INDEX, "--eval")
    except ExoPinError as exc:
        raise ExoPinError(f"--eval: {folder / INDEX} is not an `exo-pin evalsets` index "
                          f"({str(exc).removeprefix('--eval: ').removeprefix(f'{folder / INDEX}: ')})",
                          option="--eval", file=folder / INDEX) from None
    sets = index.get("sets")
    if not isinstance(sets, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in sets.items()):
        raise ExoPinError(f"--eval: {folder / INDEX} is not an `exo-pin evalsets` index (its sets are {shown(sets)})",
                          option="--eval", file=folder / INDEX)
    return {name: str(folder / rel) for name, rel in sets.items()}

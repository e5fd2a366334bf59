"""``exo-pin generate`` (a training store) and ``exo-pin evalsets`` (the held-out evaluation sets)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import ExoPinError
from ..leg.subject import HELD_OUT_SUBJECTS
from ..paper import TABLE2_MODES
from ..util.budget import Terminated
from .footprints import FOLDER, STORE, declare_outputs
from .options import add_actuator_option, add_coefficients_option
from .types import count0, count1, float_list, gait_family, name_list, non_negative, positive, subject_pairs


def generation_config(args: argparse.Namespace):
    """``generate``'s options as a :class:`~exo_pin.dataset.plan.GenerationConfig`."""
    from ..dataset import GenerationConfig

    grid = {}
    if args.grid not in ("paper", "none"):
        raise ExoPinError(f"--grid: expected paper (Table 2) or none (no range-of-motion movements), got {args.grid!r}")
    for key in ("speeds_deg_s", "heights_in", "weights_lb", "modes"):
        if getattr(args, key) is not None:
            grid[key] = getattr(args, key)
    if args.grid == "none":
        if args.modes:
            raise ExoPinError("--grid none: takes no --modes (it has no range-of-motion movements)")
        grid["modes"] = ()
    families = {"random": args.gait_motions, "normative": 0}
    for family, n in args.gait or []:
        families[family] += n
    return GenerationConfig(**grid, gait_motions=families["random"], gait_duration_s=args.gait_duration,
                            normative_motions=families["normative"], normative_duration_s=args.normative_duration,
                            states=args.states, states_max_speed_deg_s=args.states_max_speed,
                            subject_pairs=tuple(args.subjects or ()),
                            seed=args.seed, rate_hz=args.control_rate, labels=args.labels,
                            downsample=args.downsample, coefficients=args.coefficients,
                            actuators=_actuators_spec(args.actuators))


def _actuators_spec(value: str | None) -> str:
    """``--actuators`` as the store records it: ``none``, ``default`` or the set's absolute path (checked now)."""
    from ..leg.actuators import load_actuators

    drives = load_actuators(value or "none")
    return "none" if drives is None else ("default" if value == "default" else str(drives.path))


def cmd_generate(args: argparse.Namespace) -> int:
    """The store, resumed if interrupted; its summary and, once complete, the correlation table."""
    from ..dataset import correlation_table, generate, open_dataset
    from ..dataset.estimate import CLI_NAMES, check_fits
    from ..dataset.lock import folder_lock
    from ..dataset.run import cores
    from ..dataset.store import check_target

    config = generation_config(args)
    # Everything that refuses comes before the first line and any work: the size, the store's lock
    # (another generate writing it), then the store.
    size = check_fits(config, args.workers or cores(), args.output, CLI_NAMES)
    with folder_lock(Path(args.output), "--output"):
        check_target(Path(args.output), config)
        n_states = -(-config.states // (config.states_block * config.states_subjects))
        n_subjects = len(config.subjects())
        print(f"generate: {size.runs} runs ({size.motions - n_states} motions x {n_subjects} subjects"
              f"{f', {config.states} random states' if config.states else ''}), labels {config.labels}, into "
              f"{args.output}", file=sys.stderr)
        try:
            summary = generate(config, args.output, scheduler=args.scheduler, workers=args.workers,
                               progress=not args.no_progress)
        except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (budget.Terminated): the lock goes too
            from . import INTERRUPTED, TERMINATED

            print(f"exo-pin: {interrupted(Path(args.output))}", file=sys.stderr)
            return TERMINATED if isinstance(exc, Terminated) else INTERRUPTED
    ds = open_dataset(args.output)
    print(json.dumps(summary, indent=1))
    if ds.complete:
        print("\nInput-output correlation (Pearson r), as the paper's correlation analysis:\n")
        print(correlation_table(ds.attrs["correlation"]))
    return 0


def interrupted(path: Path) -> str:
    """What an interrupted ``generate`` left in ``path``, in words (the truth, read back from the folder)."""
    from ..dataset.store import is_store

    if is_store(path):
        try:
            import zarr

            done = zarr.open_group(str(path), mode="r")["run_done"][:]
            n, runs = int(done.sum()), int(done.size)
        except Exception:  # unreadable: say what is sure
            return f"interrupted; {path} holds the runs finished so far: run the same command to resume"
        if n:
            return f"interrupted; {n} of {runs} runs are stored in {path}: run the same command to resume"
        return f"interrupted before any run finished; {path} holds none yet: run the same command to resume"
    return f"interrupted before any run finished; nothing was kept in {path}: run the same command to start again"


def cmd_evalsets(args: argparse.Namespace) -> int:
    """Every held-out set into ``--output``, and its index ``sets.json``."""
    from ..dataset.evalsets import build_evalsets, check_evalsets, evalset_configs

    check_evalsets(args.output, evalset_configs(args.subjects, args.seed, args.motions), args.workers)
    sets = build_evalsets(args.output, subjects=args.subjects, seed=args.seed, motions=args.motions,
                          workers=args.workers, progress=not args.no_progress)
    for name, path in sets.items():
        print(f"{name}: {path}")
    print(f"wrote {Path(args.output) / 'sets.json'}; score a model with `exo-pin train ... --eval {args.output}` or "
          f"`exo-pin evaluate --network DIR --eval {args.output}`", file=sys.stderr)
    return 0


def register_generate(sub) -> None:
    p = sub.add_parser("generate", help="generate the training set (Table 2 grid) into a Zarr store",
                       description="Closed-loop CTC runs over the grid, recorded in a Zarr store; resumes an interrupted run.")
    p.add_argument("--grid", default="paper", choices=("paper", "none"),
                   help="paper: Table 2's range-of-motion movements (default); none: only the families below")
    p.add_argument("--speeds-deg-s", type=float_list, metavar="LIST", dest="speeds_deg_s")
    p.add_argument("--heights-in", type=float_list, metavar="LIST", dest="heights_in")
    p.add_argument("--weights-lb", type=float_list, metavar="LIST", dest="weights_lb")
    p.add_argument("--modes", type=name_list, metavar="LIST", help=",".join(TABLE2_MODES))
    p.add_argument("--subjects", type=subject_pairs, metavar="H:W,...",
                   help="explicit subjects, height in : weight lb (instead of heights x weights)")
    p.add_argument("--gait", action="append", type=gait_family, metavar="normative:N|random:N",
                   help="add N motions per subject of a walking family: normative (real gait data, varied) or random "
                        "(random periodic); repeatable")
    p.add_argument("--states", type=count0, default=0, metavar="N",
                   help="add N rows at random states (q over the range of motion, qd and qdd to running magnitudes, "
                        "subjects over the grid's envelope) labelled with the ideal inverse dynamics + friction")
    p.add_argument("--states-max-speed", type=non_negative, default=0.0, metavar="DEG_S",
                   help="cap the random states' joint speeds at DEG_S (a truncated normal; default 0: no cap)")
    p.add_argument("--gait-motions", type=count0, default=0, metavar="N", help="same as --gait random:N")
    p.add_argument("--gait-duration", type=positive, default=10.0, metavar="S", help="random gait motions' length")
    p.add_argument("--normative-duration", type=positive, default=4.0, metavar="S", help="normative motions' length")
    p.add_argument("--seed", type=count0, default=0, help="seed of the gait motions and states")
    p.add_argument("--labels", default="ctc", choices=("ctc", "ideal"),
                   help="ctc: the controller's torques (paper); ideal: rnea(q_d, qd_d, qdd_d) + friction(qd_d)")
    p.add_argument("--downsample", type=count1, default=1, metavar="N", help="keep every N-th sample (paper: 10)")
    add_coefficients_option(p, help="anthropometric coefficient set")
    add_actuator_option(p)
    p.add_argument("--control-rate", type=positive, default=1000.0, metavar="HZ")
    p.add_argument("--workers", type=count1, metavar="N", help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--output", "-o", required=True, metavar="STORE.zarr")
    declare_outputs(p, output=STORE)
    p.set_defaults(func=cmd_generate)


def register_evalsets(sub) -> None:
    p = sub.add_parser("evalsets", help="build the held-out evaluation sets (paper motions, walking) for two subjects",
                       description="Generate the held-out sets that `train --eval DIR` and `evaluate --eval DIR` score: the "
                                   "paper's movements, normative and random gait with other seeds, and both real walking "
                                   "classes, for subjects off the training grid; resumable.")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--subjects", type=subject_pairs, default=HELD_OUT_SUBJECTS, metavar="H:W,...",
                   help="held-out subjects, height in : weight lb (default "
                        + ",".join(f"{h:g}:{w:g}" for h, w in HELD_OUT_SUBJECTS) + ")")
    p.add_argument("--seed", type=count0, default=1000, help="seed of the gait motions (default 1000: not the training's)")
    p.add_argument("--motions", type=count1, default=3, metavar="N", help="normative and random gait motions each (default 3)")
    p.add_argument("--workers", type=count1, metavar="N")
    p.add_argument("--no-progress", action="store_true")
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_evalsets)


COMMANDS = {"generate": register_generate, "evalsets": register_evalsets}
"""The commands of this module, by name, with the function that registers each."""

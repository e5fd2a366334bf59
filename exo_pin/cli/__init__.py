"""The ``exo-pin`` command line (see ``docs/conventions.md``).

Bad input exits with status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from .._version import __version__
from ..controllers import CONTROLLERS
from ..errors import ExoPinError
from ..paper import TABLE2_MODES
from ..resources import COEFFICIENT_SETS
from ..subject import Subject

CONTROLLER_NAMES = tuple(CONTROLLERS)

__all__ = ["main", "build_parser"]


class UsageError(Exception):
    """Bad input from the command line: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise UsageError(f"{self.prog}: error: {message}")


def add_subject_options(p: argparse.ArgumentParser) -> None:
    """``--height-in/--height-m`` and ``--weight-lb/--mass-kg`` (default 70 in, 170 lb)."""
    g = p.add_argument_group("subject (default 70 in, 170 lb)")
    h = g.add_mutually_exclusive_group()
    h.add_argument("--height-in", type=float, metavar="IN", help="height, inches (paper units)")
    h.add_argument("--height-m", type=float, metavar="M", help="height, metres")
    w = g.add_mutually_exclusive_group()
    w.add_argument("--weight-lb", type=float, metavar="LB", help="weight, pounds (paper units)")
    w.add_argument("--mass-kg", type=float, metavar="KG", help="body mass, kilograms")
    g.add_argument("--coefficients", default="paper", metavar="SET",
                   help=f"anthropometric coefficient set: {', '.join(COEFFICIENT_SETS)} or a .yaml path (default paper)")


def subject_from_args(args: argparse.Namespace) -> Subject:
    """The subject the options describe; ``ValueError`` names the offending option."""
    return Subject.from_options(args.height_in, args.weight_lb, args.height_m, args.mass_kg)


def _armature(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        raise ExoPinError(f"--armature: expected one number or seven, got {text!r}") from None


def cmd_urdf(args: argparse.Namespace) -> int:
    from ..anthropometry import compute_anthropometry, resolve_coefficients
    from ..template import render_urdf

    subject = subject_from_args(args)
    coefficients = resolve_coefficients(args.coefficients)
    compute_anthropometry(subject, coefficients)  # physical segments, checked before a URDF is written
    urdf = render_urdf(subject, coefficients, _armature(args.armature))
    if args.output in (None, "-"):
        sys.stdout.write(urdf)
    else:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(urdf, encoding="utf-8")
        print(f"wrote {out} ({subject}, coefficients {args.coefficients})", file=sys.stderr)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from ..studies.demo import run_demo

    run_demo(subject_from_args(args), args.coefficients, Path(args.output), robustness=not args.no_robustness,
             progress=not args.no_progress, network=network_from_args(args))
    return 0


def _number(text: str, lo: float, lo_open: bool, what: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not math.isfinite(x) or x < lo or (lo_open and x == lo):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return x


def _positive(text: str) -> float:
    """A finite number above zero (rates, scales, durations, speeds)."""
    return _number(text, 0.0, True, "a positive finite number")


def _non_negative(text: str) -> float:
    """A finite number at or above zero (noise levels)."""
    return _number(text, 0.0, False, "a finite number >= 0")


def _count(text: str, lo: int) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {lo}, got {text!r}") from None
    if n < lo:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {lo}, got {text!r}")
    return n


def _count0(text: str) -> int:
    return _count(text, 0)


def _count1(text: str) -> int:
    return _count(text, 1)


def _floats(text: str) -> tuple[float, ...]:
    """A comma-separated list of distinct finite numbers (a grid axis: a duplicate would run twice)."""
    try:
        values = tuple(float(x) for x in text.replace(",", " ").split())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one number")
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    dupes = sorted({v for v in values if values.count(v) > 1})
    if dupes:
        raise argparse.ArgumentTypeError(f"{', '.join(f'{v:g}' for v in dupes)} given more than once")
    return values


def _gait_family(text: str) -> tuple[str, int]:
    family, sep, n = text.partition(":")
    if family not in ("normative", "random") or not sep:
        raise argparse.ArgumentTypeError(f"expected normative:N or random:N, got {text!r}")
    return family, _count0(n)


def _subject_pairs(text: str) -> tuple[tuple[float, float], ...]:
    out = []
    for item in _names(text):
        h, sep, w = item.partition(":")
        if not sep:
            raise argparse.ArgumentTypeError(f"expected HEIGHT_IN:WEIGHT_LB pairs, got {item!r}")
        out.append((_positive(h), _positive(w)))
    if not out:
        raise argparse.ArgumentTypeError("empty list")
    return tuple(out)


def _names(text: str) -> tuple[str, ...]:
    return tuple(x for x in text.replace(",", " ").split() if x)


def add_network_option(p: argparse.ArgumentParser) -> None:
    from ..networks.checkpoint import DEFAULT_NETWORK, SHIPPED

    p.add_argument("--network", default=DEFAULT_NETWORK, metavar="|".join(SHIPPED) + "|DIR",
                   help=f"the hybrid's network: a shipped one ({', '.join(SHIPPED)}; default {DEFAULT_NETWORK}) "
                        "or a checkpoint folder written by `exo-pin train`")


def network_from_args(args: argparse.Namespace):
    """``--network``, resolved now (a missing folder or a damaged checkpoint is bad input, before any run)."""
    from ..networks import resolve

    return resolve(args.network)


def load_reference(spec: str, rate_hz: float, subject: Subject | None = None, check_limits: bool = True):
    """``--trajectory``'s trajectory: :func:`exo_pin.motion.spec.reference_from_spec` (a CSV path,
    ``paper:MODE:SPEED`` or ``gait:SEED[:SECONDS]``), its messages naming the option."""
    from ..motion.spec import reference_from_spec

    return reference_from_spec(spec, rate_hz, what="--trajectory", subject=subject, check_limits=check_limits)


def limit_messages(report: dict) -> list[str]:
    """The stderr lines of ``track --limits warn|clip``: one per joint outside the range (warn) or changed (clip)."""
    lines = []
    for key, j in report["joints"].items():
        which = {"upper": "its upper limit", "lower": "its lower limit", "both": "its limits"}[j["limit"]]
        joint = f"{key} ({j['name']}, range of motion {j['lower_deg']:g} .. {j['upper_deg']:g} deg)"
        share = f"{j['samples']} samples ({100 * j['fraction']:.1f} % of the reference, {j['duration_s']:.3g} s)"
        if report["mode"] == "warn":
            lines.append(f"exo-pin: warning: {joint}: the reference goes up to {j['max_excess_deg']:.2f} deg beyond "
                         f"{which} for {share}; tracked as given (--limits warn)")
        elif report["mode"] == "clip":
            lines.append(f"exo-pin: {joint}: the reference, up to {j['max_excess_deg']:.2f} deg beyond {which}, was "
                         f"saturated smoothly inside the range: cut by up to {j['max_cut_deg']:.2f} deg, {share} "
                         f"changed (--limits clip)")
    return lines


def cmd_track(args: argparse.Namespace) -> int:
    import warnings

    from ..controllers import make_controller
    from ..errors import SingularityWarning
    from ..model import load_subject, warn_near_singularity
    from ..simulate import Plant, simulate

    subject = subject_from_args(args)
    robot = load_subject(subject, args.coefficients, geometry=False)
    opts = {"net": network_from_args(args)} if args.controller == "hybrid" else {}
    controller = make_controller(args.controller, robot, control_rate_hz=args.control_rate, **opts)
    from ..motion.limits import apply_limits

    trajectory = load_reference(args.trajectory, args.control_rate, subject, check_limits=args.limits == "refuse")
    trajectory, limits_report = apply_limits(trajectory, args.limits)
    for line in limit_messages(limits_report):
        print(line, file=sys.stderr)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SingularityWarning)
        warn_near_singularity(trajectory.q, what=f"trajectory {trajectory.name or args.trajectory}")
    for w in caught:
        print(f"exo-pin: warning: {w.message}", file=sys.stderr)
    if args.scheme == "zoh" and args.controller in ("hybrid", "pd", "pd_gravity"):
        from ..errors import SampledStabilityWarning
        from ..paper import HYBRID_KP, HYBRID_KV
        from ..stability import check_control_rate

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SampledStabilityWarning)
            check_control_rate(robot, args.control_rate, HYBRID_KP, HYBRID_KV)
        for w in caught:
            print(f"exo-pin: warning: {w.message}", file=sys.stderr)
    plant = Plant(robot, mass_scale=args.mass_scale, torque_limit=args.torque_limits or None,
                  noise_q=args.noise_q, noise_v=args.noise_v, seed=args.seed)
    print(f"track: {args.controller} on {trajectory.name or args.trajectory} ({trajectory.duration:.2f} s), "
          f"{subject}, {args.scheme} at {args.control_rate:g} Hz", file=sys.stderr)
    result = simulate(controller, plant, trajectory, scheme=args.scheme, control_rate_hz=args.control_rate)
    out = result.write(args.output, extra={"reference_limits": limits_report})  # what --limits did to the reference
    metrics = result.metrics()
    print(json.dumps({k: metrics[k] for k in ("max_abs_error_deg", "rms_error_deg", "peak_abs_torque_nm",
                                               "reference_ideal_peak_nm", "mean_tick_us", "diverged")}, indent=1))
    if result.diverged:
        print(f"exo-pin: {result.message}", file=sys.stderr)
    print(f"wrote {out}/metrics.json and timeseries.csv", file=sys.stderr)
    return 1 if result.diverged else 0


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
                            downsample=args.downsample, coefficients=args.coefficients)


def cmd_generate(args: argparse.Namespace) -> int:
    from ..dataset import correlation_table, generate, open_dataset

    config = generation_config(args)
    motions = config.motions()
    n_states = sum(m.family == "states" for m in motions)
    n_runs = (len(motions) - n_states) * len(config.subjects()) + n_states * config.states_subjects
    print(f"generate: {n_runs} runs ({len(motions) - n_states} motions x {len(config.subjects())} subjects"
          f"{f', {config.states} random states' if config.states else ''}), labels {config.labels}, into {args.output}",
          file=sys.stderr)
    try:
        summary = generate(config, args.output, scheduler=args.scheduler, workers=args.workers,
                           progress=not args.no_progress)
    except KeyboardInterrupt:
        print(f"exo-pin: interrupted; finished runs are stored in {args.output}: run the same command to resume",
              file=sys.stderr)
        return 130
    ds = open_dataset(args.output)
    print(json.dumps(summary, indent=1))
    if ds.complete:
        print("\nInput-output correlation (Pearson r), as the paper's correlation analysis:\n")
        print(correlation_table(ds.attrs["correlation"]))
    return 0


def train_options(args: argparse.Namespace):
    """``train``'s options as :class:`~exo_pin.training.run.TrainOptions`."""
    from ..training.run import TrainOptions

    return TrainOptions(optimizer=args.optimizer, epochs=args.epochs, lr=args.lr, batch_size=args.batch_size,
                        stride=args.stride, lm_samples=args.lm_samples, seed=args.seed, time_limit_s=args.time_limit,
                        progress=not args.no_progress, init=args.init, model=args.model, hidden=args.hidden,
                        scaler=args.scaler, loss=args.loss, family_weights=tuple(args.family_weight or ()),
                        family_strides=tuple(args.family_stride or ()),
                        lm_epochs=args.lm_epochs, lm_time_limit_s=args.lm_time_limit)


def cmd_train(args: argparse.Namespace) -> int:
    from ..training.run import run_training

    evals = _named_stores(args.eval, "--eval")
    report = run_training(args.data, args.output, train_options(args), evals)
    print(json.dumps(report["metrics"], indent=1))
    print(f"wrote {args.output}/model.safetensors, model.json, curves.png", file=sys.stderr)
    return 0


def _named_stores(items: list[str] | None, option: str) -> dict[str, str]:
    """``NAME=STORE.zarr`` items, or a folder written by ``exo-pin evalsets`` (all its sets)."""
    from ..dataset.evalsets import read_index

    out = {}
    for item in items or []:
        name, sep, path = item.partition("=")
        if not sep and Path(item).is_dir() and (Path(item) / "sets.json").is_file():
            out.update(read_index(item))
            continue
        if not sep or not name or not path:
            raise ExoPinError(f"{option}: expected NAME=STORE.zarr or an `exo-pin evalsets` folder, got {item!r}")
        out[name] = path
    return out


def _per_family(value, what: str):
    """An argparse type for ``FAMILY=VALUE``, the value read by ``value`` (``what`` names it in errors)."""
    def parse(text: str) -> tuple[str, float]:
        from ..dataset.plan import FAMILIES

        fam, sep, v = text.partition("=")
        if fam not in FAMILIES or not sep:
            raise argparse.ArgumentTypeError(f"expected FAMILY={what} with FAMILY one of {', '.join(FAMILIES)}, got {text!r}")
        return fam, value(v)

    return parse


_family_weight = _per_family(_non_negative, "WEIGHT")
_family_stride = _per_family(_count1, "N")


def _sizes(text: str) -> tuple[int, ...]:
    sizes = tuple(_count1(x) for x in _names(text))
    if not sizes:
        raise argparse.ArgumentTypeError("expected layer sizes such as 128,128")
    return sizes


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ..training.recipes import reproduce

    report = reproduce(args.name, args.work, args.output, workers=args.workers, progress=not args.no_progress)
    times = report["reproduce_seconds"]
    print(json.dumps(report["metrics"], indent=1))
    print(f"reproduce {args.name}: {times['total_s'] / 60:.1f} min (generate {times['generate_s'] / 60:.1f}, evalsets "
          f"{times['evalsets_s'] / 60:.1f}, train {times['train_s'] / 60:.1f})", file=sys.stderr)
    return 0


def cmd_evalsets(args: argparse.Namespace) -> int:
    from ..dataset.evalsets import build_evalsets

    sets = build_evalsets(args.output, subjects=args.subjects, seed=args.seed, motions=args.motions,
                          workers=args.workers, progress=not args.no_progress)
    for name, path in sets.items():
        print(f"{name}: {path}")
    print(f"wrote {Path(args.output) / 'sets.json'}; score a model with `exo-pin train ... --eval {args.output}` or "
          f"`exo-pin evaluate --network DIR --eval {args.output}`", file=sys.stderr)
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    """The learned M, gravity and friction of a Lagrangian model beside Pinocchio's for a subject."""
    from ..model import load_subject
    from ..networks import inspect_network, load_network

    net, _ = load_network(args.network)
    subject = subject_from_args(args)
    robot = load_subject(subject, args.coefficients, geometry=False)
    trajectory = load_reference(args.trajectory, 1000.0, subject)
    out = Path(args.output)
    s = inspect_network(net, robot, trajectory, out, {"network": str(args.network), "subject": str(subject),
                                                     "trajectory": args.trajectory})
    figs = s["figures"]
    print(f"M, relative Frobenius error along {args.trajectory}: median {s['mass_matrix_relative_error']['median']:.3g}, "
          f"max {s['mass_matrix_relative_error']['max']:.3g}")
    print("gravity, RMS error / RMS (N m): " + ", ".join(
        f"q{j + 1} {e:.3g}/{r:.3g}" for j, (e, r) in enumerate(zip(s["gravity_rms_error_nm"], s["gravity_rms_nm"]))))
    print("friction, Coulomb torque learned / model (N m): " + ", ".join(
        f"q{j + 1} {a:.3g}/{b:.3g}" for j, (a, b) in enumerate(zip(s["friction_learned"]["coulomb_torque"],
                                                                   (s["friction_model"] or {}).get("coulomb_torque",
                                                                                                   [0.0] * 7)))))
    print(f"wrote {out}/inspect.json and {', '.join(figs)}", file=sys.stderr)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from ..training.run import evaluate_checkpoint, metrics_table

    model = "paper" if args.network == "shipped" else args.network  # "shipped": the name before there were two
    result = evaluate_checkpoint(model, _named_stores(args.eval, "--eval"), test=args.test, seed=args.seed,
                                 max_rows=args.max_rows, normaliser=args.normaliser)
    if not result["metrics"]:
        raise ExoPinError("evaluate: give --test STORE.zarr and/or --eval NAME=STORE.zarr")
    print(f"model {result['model']} (sha256 {result['sha256'][:12]}): normalised MSE per joint\n")
    print(metrics_table(result["metrics"], "nmse"))
    print("\nRMSE per joint, N m\n")
    print(metrics_table(result["metrics"], "rmse_nm"))
    if args.output:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2), encoding="utf-8")
    return 0


def _names_of(text: str, allowed: Sequence[str], option: str) -> list[str]:
    names = [x.strip() for x in text.split(",") if x.strip()]
    bad = [x for x in names if x not in allowed]
    if bad or not names:
        raise ExoPinError(f"{option}: unknown {', '.join(bad) or 'empty list'}; choose from {', '.join(allowed)}")
    return names


def cmd_compare(args: argparse.Namespace) -> int:
    from ..model import load_subject
    from ..motion.spec import reference_from_spec
    from ..stability import stability_report
    from ..studies.compare import (
        COMPARE_MODES,
        ROBUSTNESS_SCENARIOS,
        Scenario,
        max_error_table,
        robustness_movements,
        robustness_table,
        run_comparison,
        run_robustness,
        write_report,
    )

    subject = subject_from_args(args)
    controllers = _names_of(args.controllers, CONTROLLER_NAMES, "--controllers")
    modes = _names_of(args.modes, COMPARE_MODES, "--modes")
    network = network_from_args(args) if "hybrid" in controllers else None
    if not args.speed > 0:
        raise ExoPinError(f"--speed: must be positive, got {args.speed:g}")
    extra = [Scenario(f"file:{Path(f).stem}" if ":" not in f else f, f"trajectory {f}",
                      trajectory=reference_from_spec(f, args.control_rate, what="--trajectory", subject=subject))
             for f in args.trajectory or []]
    print(f"compare: {len(controllers)} controllers x {len(modes)} movements at {args.speed:g} deg/s, {subject}, "
          f"{args.scheme} at {args.control_rate:g} Hz", file=sys.stderr)
    results = run_comparison(subject, controllers, modes, args.speed, args.control_rate, args.scheme,
                             args.coefficients, net=network, progress=not args.no_progress,
                             walking_seconds=args.walking_seconds)
    robustness = None
    if not args.no_robustness:
        movements = robustness_movements(modes)
        robustness = {mv: run_robustness(tuple(ROBUSTNESS_SCENARIOS) + (tuple(extra) if i == 0 else ()), subject,
                                         controllers, mode=mv, speed_deg_s=args.speed,
                                         control_rate_hz=args.control_rate, scheme=args.scheme,
                                         coefficients=args.coefficients, net=network, progress=not args.no_progress,
                                         walking_seconds=args.walking_seconds)
                      for i, mv in enumerate(movements)}
    stab = stability_report(load_subject(subject, args.coefficients, geometry=False), rate_hz=args.control_rate)
    settings = {"subject": str(subject), "speed_deg_s": args.speed, "control_rate_hz": args.control_rate,
                "scheme": args.scheme, "coefficients": args.coefficients,
                "network": args.network if network is not None else None,
                **({"walking_seconds": args.walking_seconds} if "walking" in modes else {})}
    report = write_report(results, args.output, robustness, settings, stab, plots=not args.no_plots)
    for mode, by_ctl in results.items():
        print(f"\nMaximum |error| (deg), {mode} movement:\n")
        print(max_error_table(by_ctl, mode))
    for mv, rob in (robustness or {}).items():
        print(f"\nRobustness, {mv} movement (worst joint's maximum |error|, deg):\n")
        print(robustness_table(rob))
    print(f"\nwrote {report}", file=sys.stderr)
    return 1 if any(r.diverged for by in results.values() for r in by.values()) else 0


def cmd_anova(args: argparse.Namespace) -> int:
    from ..paper import TABLE2_HEIGHTS_IN, TABLE2_WEIGHTS_LB
    from ..studies.anova import anova_tables, write_report

    heights = args.heights_in or list(TABLE2_HEIGHTS_IN)
    weights = args.weights_lb or list(TABLE2_WEIGHTS_LB)
    if len(heights) < 2 or len(weights) < 2:
        raise ExoPinError("--heights-in, --weights-lb: need at least two levels each")
    for h in heights:
        for w in weights:
            Subject.from_imperial(h, w)  # refuse subjects outside the model's envelope up front
    print(f"anova: {args.controller}, {len(heights)} heights x {len(weights)} weights, {args.mode} at {args.speed:g} deg/s",
          file=sys.stderr)
    t = anova_tables(heights, weights, args.fixed_height_in, args.fixed_weight_lb, controller=args.controller,
                     mode=args.mode, speed_deg_s=args.speed, coefficients=args.coefficients,
                     progress=not args.no_progress, net=network_from_args(args) if args.controller == "hybrid" else None)
    print(write_report(t, args.output, args.controller, args.mode, args.speed))
    print(f"wrote {Path(args.output)}/anova.md and anova.json", file=sys.stderr)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from ..studies.bench import format_bench, run_bench

    print("bench: timing the dynamics and the network side by side (one process)", file=sys.stderr)
    res = run_bench(quick=args.quick, progress=not args.no_progress)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(res, indent=1), encoding="utf-8")
    text = format_bench(res)
    (out / "bench.md").write_text(text, encoding="utf-8")
    print(text)
    print(f"wrote {out}/bench.json and bench.md", file=sys.stderr)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from ..model import load_subject
    from ..motion.files import read_csv
    from ..view import load_run, replay

    src = Path(args.source)
    if src.is_dir():
        t, q, q_ref, subj = load_run(src)
        subject = (Subject(height_m=subj["height_m"], mass_kg=subj["mass_kg"]) if subj and args.height_in is None
                   and args.height_m is None and args.weight_lb is None and args.mass_kg is None else subject_from_args(args))
        default_html = src / "replay.html"
    elif src.is_file() or src.suffix == ".csv":
        traj = read_csv(src)
        t, q, q_ref = traj.t, traj.q, None
        subject = subject_from_args(args)
        default_html = Path(src.stem + ".html")
    else:
        raise ExoPinError(f"view: {src}: not a run folder or a trajectory file")
    robot = load_subject(subject, args.coefficients)
    html = None if (args.open and args.html is None) else Path(args.html or default_html)
    out = replay(robot, t, q, q_ref, html=html, fps=args.fps, open_browser=args.open, wait=args.open)
    if out is not None:
        print(f"wrote {out} (self-contained; opens offline)", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from ..motion.limits import LIMIT_MODES
    from ..motion.movements import DEFAULT_SPEED_DEG_S
    from ..networks.checkpoint import DEFAULT_NETWORK, SHIPPED
    from ..simulate import SCHEMES
    from ..subject import DEFAULT_HEIGHT_IN, DEFAULT_WEIGHT_LB
    from ..training.recipes import RECIPES

    parser = _Parser(prog="exo-pin", description="Subject-parametric lower-limb exoskeleton models and controllers.")
    parser.add_argument("--version", action="version", version=f"exo_pin {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser, required=True)

    p = sub.add_parser("urdf", help="write a subject's URDF",
                       description="Render the subject's leg URDF from urdf/exo_leg.urdf.xacro.")
    add_subject_options(p)
    p.add_argument("--armature", metavar="KGM2",
                   help="reflected rotor inertia, kg m^2: one value or seven (default leg.yaml: 0.01)")
    p.add_argument("--output", "-o", metavar="FILE", help="output file (default stdout)")
    p.set_defaults(func=cmd_urdf)

    p = sub.add_parser("track", help="run one controller on one trajectory",
                       description="Closed-loop simulation of a controller on a trajectory; "
                                   "writes metrics.json and timeseries.csv.")
    p.add_argument("--controller", required=True, choices=CONTROLLER_NAMES,
                   help="controller (gains: the comparison's common tuning, exo_pin.controllers.tuning)")
    p.add_argument("--trajectory", required=True, metavar="FILE.csv|paper:MODE:SPEED|gait:SEED[:S]|walking:CLASS_OR_SPEED[:S]",
                   help="a trajectory CSV (docs/conventions.md) or a built-in motion: a paper movement, a random gait "
                        "motion, or normative walking at a class (slow, fast) or a speed in m/s")
    add_subject_options(p)
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--control-rate", type=_positive, default=1000.0, metavar="HZ", help="control rate (default 1000)")
    p.add_argument("--scheme", default="implicit", choices=SCHEMES,
                   help="integration scheme (default implicit: the continuous-time loop; zoh: sampled control)")
    p.add_argument("--mass-scale", type=_positive, default=1.0, help="plant masses and inertias relative to the model")
    p.add_argument("--noise-q", type=_non_negative, default=0.0, metavar="RAD", help="position sensor noise, std")
    p.add_argument("--noise-v", type=_non_negative, default=0.0, metavar="RAD_S", help="velocity sensor noise, std")
    p.add_argument("--torque-limits", action="store_true", help="saturate at the URDF's effort limits")
    p.add_argument("--limits", default="refuse", choices=LIMIT_MODES,
                   help="a reference outside the range of motion: refuse (default) a file more than 10 deg beyond it; "
                        "warn: track it as given, one warning per joint outside (how far, how long); clip: saturate it "
                        "smoothly inside the range (velocities and accelerations by the chain rule) and report the cut "
                        "on stderr and in metrics.json")
    p.add_argument("--seed", type=_count0, default=0, help="seed of the sensor noise")
    add_network_option(p)
    p.set_defaults(func=cmd_track)

    p = sub.add_parser("generate", help="generate the training set (Table 2 grid) into a Zarr store",
                       description="Closed-loop CTC runs over the grid, recorded in a Zarr store; resumes an interrupted run.")
    p.add_argument("--grid", default="paper", choices=("paper", "none"),
                   help="paper: Table 2's range-of-motion movements (default); none: only the families below")
    p.add_argument("--speeds-deg-s", type=_floats, metavar="LIST", dest="speeds_deg_s")
    p.add_argument("--heights-in", type=_floats, metavar="LIST", dest="heights_in")
    p.add_argument("--weights-lb", type=_floats, metavar="LIST", dest="weights_lb")
    p.add_argument("--modes", type=_names, metavar="LIST", help=",".join(TABLE2_MODES))
    p.add_argument("--subjects", type=_subject_pairs, metavar="H:W,...",
                   help="explicit subjects, height in : weight lb (instead of heights x weights)")
    p.add_argument("--gait", action="append", type=_gait_family, metavar="normative:N|random:N",
                   help="add N motions per subject of a walking family: normative (real gait data, varied) or random "
                        "(random periodic); repeatable")
    p.add_argument("--states", type=_count0, default=0, metavar="N",
                   help="add N rows at random states (q over the range of motion, qd and qdd to running magnitudes, "
                        "subjects over the grid's envelope) labelled with the ideal inverse dynamics + friction")
    p.add_argument("--states-max-speed", type=_non_negative, default=0.0, metavar="DEG_S",
                   help="cap the random states' joint speeds at DEG_S (a truncated normal; default 0: no cap)")
    p.add_argument("--gait-motions", type=_count0, default=0, metavar="N", help="same as --gait random:N")
    p.add_argument("--gait-duration", type=_positive, default=10.0, metavar="S", help="random gait motions' length")
    p.add_argument("--normative-duration", type=_positive, default=4.0, metavar="S", help="normative motions' length")
    p.add_argument("--seed", type=_count0, default=0, help="seed of the gait motions and states")
    p.add_argument("--labels", default="ctc", choices=("ctc", "ideal"),
                   help="ctc: the controller's torques (paper); ideal: rnea(q_d, qd_d, qdd_d) + friction(qd_d)")
    p.add_argument("--downsample", type=_count1, default=1, metavar="N", help="keep every N-th sample (paper: 10)")
    p.add_argument("--coefficients", default="paper", help="anthropometric coefficient set")
    p.add_argument("--control-rate", type=_positive, default=1000.0, metavar="HZ")
    p.add_argument("--workers", type=_count1, metavar="N", help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--output", "-o", required=True, metavar="STORE.zarr")
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("train", help="train the inverse-dynamics network on a data set",
                       description="Train the paper's 23-21-14-7-7 network or a wider MLP (Levenberg-Marquardt or Adam) "
                                   "on a Zarr data set; resumes an interrupted run from its state in --output.")
    p.add_argument("--data", required=True, metavar="STORE.zarr")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--model", default="paper", choices=("paper", "wide", "lagrangian"),
                   help="paper: 23-21-14-7-7 (default); wide: a wider MLP (--hidden, default 128,128); lagrangian: "
                        "M = L L^T + armature and a potential from a softplus trunk over (sin q, cos q, subject), "
                        "torque by the Euler-Lagrange equation, learned eqs 41-43 friction (--hidden: its trunk, "
                        "default 64,64; Adam)")
    p.add_argument("--hidden", type=_sizes, metavar="N,N,...", help="hidden layer sizes (overrides --model's)")
    p.add_argument("--scaler", default="standard", choices=("standard", "minmax"),
                   help="input/output scaling inside the model: standard (per column mean/SD, default) or minmax "
                        "(MATLAB mapminmax, the paper's)")
    p.add_argument("--loss", default="nmse", choices=("nmse", "mse"),
                   help="nmse: each joint's squared error over its torque variance (default); mse: on scaled outputs "
                        "(the paper's)")
    p.add_argument("--family-weight", action="append", type=_family_weight, metavar="FAMILY=W",
                   help="loss weight of a data family (paper, random, normative, walking, states); repeatable")
    p.add_argument("--family-stride", action="append", type=_family_stride, metavar="FAMILY=N",
                   help="use every N-th row of a data family (per-family sampling); repeatable")
    p.add_argument("--optimizer", choices=("lm", "adam", "adam+lm"),
                   help="lm: the paper's (default for --model paper); adam: at scale (default for wide); "
                        "adam+lm: Adam, then LM fine-tuning")
    p.add_argument("--epochs", type=_count1, help="epochs (default: lm 1000 with early stopping, adam 20)")
    p.add_argument("--lm-epochs", type=_count1, help="LM epochs after Adam (adam+lm; default 1000, early stopping)")
    p.add_argument("--lm-time-limit", type=_positive, metavar="S", help="stop LM after S seconds (adam+lm)")
    p.add_argument("--lr", type=_positive, default=1e-2, help="Adam's peak learning rate")
    p.add_argument("--batch-size", type=_count1, default=4096)
    p.add_argument("--stride", type=_count1, default=1, metavar="N", help="use every N-th row (10: the paper's downsample)")
    p.add_argument("--lm-samples", type=_count1, default=20000, metavar="N",
                   help="training rows for LM, drawn from the training split (its J'J costs 973^2 per row)")
    p.add_argument("--seed", type=_count0, default=0, help="seed of the 70/15/15 split and the initialisation")
    p.add_argument("--time-limit", type=_positive, metavar="S", help="stop training (adam+lm: Adam) after S seconds")
    p.add_argument("--eval", action="append", metavar="NAME=STORE.zarr|DIR",
                   help="also evaluate on another data set, or on every set of an `exo-pin evalsets` folder; repeatable")
    p.add_argument("--init", metavar="MODEL_DIR", help="start from a checkpoint (e.g. LM fine-tuning after Adam)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("evaluate", help="per-joint RMSE and NMSE of a trained network on data sets",
                       description="Score a checkpoint (default: the shipped network) on a training store's test "
                                   "split and on whole held-out stores; prints Markdown tables.")
    p.add_argument("--network", default=DEFAULT_NETWORK, metavar="|".join(SHIPPED) + "|DIR",
                   help=f"a shipped network ({', '.join(SHIPPED)}; default {DEFAULT_NETWORK}) or a checkpoint folder")
    p.add_argument("--test", metavar="STORE.zarr", help="a training store: score its test split (the one training held out)")
    p.add_argument("--eval", action="append", metavar="NAME=STORE.zarr|DIR",
                   help="a held-out store, scored whole, or every set of an `exo-pin evalsets` folder; repeatable")
    p.add_argument("--normaliser", metavar="STORE.zarr",
                   help="NMSE divides by the torque variance of this store's paper-grid test split (default: the one "
                        "recorded in the checkpoint)")
    p.add_argument("--seed", type=_count0, default=0, help="seed of the split (as given to train) and of the row sample")
    p.add_argument("--max-rows", type=_count1, default=200_000, metavar="N", help="rows scored per set, drawn at random")
    p.add_argument("--output", "-o", metavar="FILE.json", help="also write the metrics as JSON")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("inspect", help="a Lagrangian model's learned M, gravity and friction beside Pinocchio's",
                       description="Plot and print a Lagrangian model's mass matrix (eigenvalues along a motion), gravity "
                                   "torques and friction curves beside the subject's Pinocchio model and eqs 41-43.")
    p.add_argument("--network", default="lagrangian", metavar="lagrangian|DIR",
                   help="the shipped Lagrangian model (default) or a checkpoint of `exo-pin train --model lagrangian`")
    add_subject_options(p)
    p.add_argument("--trajectory", default="walking:slow", metavar="SPEC",
                   help="the motion along which M and gravity are compared (default walking:slow)")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.set_defaults(func=cmd_inspect)

    p = sub.add_parser("evalsets", help="build the held-out evaluation sets (paper motions, walking) for two subjects",
                       description="Generate the held-out sets that `train --eval DIR` and `evaluate --eval DIR` score: the "
                                   "paper's movements, normative and random gait with other seeds, and both real walking "
                                   "classes, for subjects off the training grid; resumable.")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    from ..dataset.evalsets import HELD_OUT_SUBJECTS

    p.add_argument("--subjects", type=_subject_pairs, default=HELD_OUT_SUBJECTS, metavar="H:W,...",
                   help="held-out subjects, height in : weight lb (default "
                        + ",".join(f"{h:g}:{w:g}" for h, w in HELD_OUT_SUBJECTS) + ")")
    p.add_argument("--seed", type=_count0, default=1000, help="seed of the gait motions (default 1000: not the training's)")
    p.add_argument("--motions", type=_count1, default=3, metavar="N", help="normative and random gait motions each (default 3)")
    p.add_argument("--workers", type=_count1, metavar="N")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_evalsets)

    p = sub.add_parser("reproduce", help="remake a shipped network from scratch: data, evaluation sets, training",
                       description="Run the recipe of a shipped network (exo_pin.training.recipes): generate its training store, "
                                   "the evaluation sets, and train it, in --work; every stage resumes after an interruption.")
    p.add_argument("name", choices=tuple(RECIPES), help="which shipped network")
    p.add_argument("--work", required=True, metavar="DIR", help="folder for the stores and the model (reused by both)")
    p.add_argument("--output", "-o", metavar="DIR", help="the model's folder (default WORK/model-NAME)")
    p.add_argument("--workers", type=_count1, metavar="N")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("compare", help="every controller on the paper's motions and on walking: Tables 6-7, Figs 14-28, "
                                       "robustness",
                       description="Run every controller on the sequential and simultaneous movements and on normative "
                                   "walking (slow and fast classes) under one plant, rate and integrator; write Tables 6-7 "
                                   "beside the paper's, the walking rows, figures and report.md.")
    add_subject_options(p)
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--controllers", default=",".join(CONTROLLER_NAMES), metavar="LIST")
    p.add_argument("--modes", default="sequential,simultaneous,walking", metavar="LIST",
                   help="movements: sequential, simultaneous (Fig 10, Tables 6-7), walking (normative slow and fast "
                        "classes); default all three")
    p.add_argument("--speed", type=_positive, default=DEFAULT_SPEED_DEG_S, metavar="DEG_S",
                   help="joint speed of the movements (default 100, Table 2's fastest; the paper does not say)")
    p.add_argument("--control-rate", type=_positive, default=1000.0, metavar="HZ")
    p.add_argument("--scheme", default="implicit", choices=SCHEMES)
    p.add_argument("--walking-seconds", type=_positive, default=5.0, metavar="S",
                   help="length of the walking runs, in the comparison and its robustness tables (default 5)")
    p.add_argument("--trajectory", action="append", metavar="SPEC",
                   help="add a trajectory (a CSV, paper:MODE:SPEED or gait:SEED[:S]) to the robustness table; repeatable")
    p.add_argument("--no-robustness", action="store_true",
                   help="skip the robustness tables (mass +-20 %%, sensor noise, torque limits, held-out subjects, on "
                        "the simultaneous movement and, when walking is compared, on both walking classes)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    add_network_option(p)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("anova", help="ANOVA of tracking error across subjects: Tables 4-5 and a two-way table",
                       description="One-way ANOVA across weights (height fixed) and heights (weight fixed), "
                                   "and a two-way ANOVA with interaction, of a controller's tracking error.")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--controller", default="hybrid", choices=CONTROLLER_NAMES)
    p.add_argument("--heights-in", type=_floats, metavar="LIST", help="default Table 2's heights")
    p.add_argument("--weights-lb", type=_floats, metavar="LIST", help="default Table 2's weights")
    p.add_argument("--fixed-height-in", type=_positive, default=DEFAULT_HEIGHT_IN, metavar="IN",
                   help="height of Table 4 (nearest level)")
    p.add_argument("--fixed-weight-lb", type=_positive, default=DEFAULT_WEIGHT_LB, metavar="LB",
                   help="weight of Table 5 (nearest level)")
    p.add_argument("--mode", default="simultaneous", choices=TABLE2_MODES)
    p.add_argument("--speed", type=_positive, default=DEFAULT_SPEED_DEG_S, metavar="DEG_S")
    p.add_argument("--coefficients", default="paper")
    p.add_argument("--no-progress", action="store_true")
    add_network_option(p)
    p.set_defaults(func=cmd_anova)

    p = sub.add_parser("bench", help="time RNEA, CTC and hybrid ticks and the network's inference paths",
                       description="Per-tick and batched costs of the dynamics and of the network, on the leg and the "
                                   "Panda, measured side by side in one process; writes bench.json and bench.md.")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--quick", action="store_true", help="fewer batch sizes (1, 256, 4096) and shorter throughput runs")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("view", help="meshcat replay of a run or a trajectory; self-contained HTML export",
                       description="Replay an `exo-pin track` output folder (actual leg and the reference as a "
                                   "translucent ghost) or a trajectory CSV in meshcat, and export a self-contained HTML page.")
    p.add_argument("source", metavar="RUN_DIR|FILE.csv")
    add_subject_options(p)
    p.add_argument("--html", metavar="FILE", help="HTML export (default RUN_DIR/replay.html or FILE.html)")
    p.add_argument("--open", action="store_true", help="open the live viewer in a browser and wait (Ctrl-C ends)")
    p.add_argument("--fps", type=_positive, default=30.0)
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("demo", help="the model, the comparison and replays on one subject",
                       description="On the default subject with the shipped network: the model, the controller comparison "
                                   "(Tables 6-7, Figs 14-28), robustness, stability, and meshcat replays, in one folder.")
    add_subject_options(p)
    p.add_argument("--output", "-o", default="exo-pin-demo", metavar="DIR", help="output folder (default exo-pin-demo)")
    p.add_argument("--no-robustness", action="store_true", help="skip the robustness table (about a minute)")
    p.add_argument("--no-progress", action="store_true")
    add_network_option(p)
    p.set_defaults(func=cmd_demo)
    return parser


def output_dir(path: str | Path, option: str = "--output") -> Path:
    """Make sure ``path`` is (or can become) a folder we can write into, before any work starts."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ExoPinError(f"{option}: {p} exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as exc:
        raise ExoPinError(f"{option}: cannot write into {p}: {exc.strerror or exc}") from None
    return p


def output_file(path: str | Path, option: str = "--output") -> Path:
    """Make sure ``path`` can be written as a file (its folder made if need be), before any work."""
    p = Path(path)
    if p.is_dir():
        raise ExoPinError(f"{option}: {p} is a folder; give a file name")
    output_dir(p.parent if str(p.parent) else Path("."), option)
    return p


def _check_outputs(args: argparse.Namespace) -> None:
    """File-system faults on outputs are bad input, found before any work (not after a simulation)."""
    out = getattr(args, "output", None)
    if out in (None, "-"):
        pass
    elif args.func in (cmd_urdf, cmd_evaluate):
        output_file(out)
    elif args.func is cmd_generate:
        from ..dataset.store import check_new_store, is_store

        p = Path(out)
        if not is_store(p):
            check_new_store(p)  # never overwrite a folder that is not one of our stores
        output_dir(p.parent if str(p.parent) else Path("."))
    else:
        output_dir(out)
    if getattr(args, "html", None):
        output_file(args.html, "--html")
    if args.func is cmd_reproduce:
        output_dir(args.work, "--work")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``exo-pin`` console script.

    Exit status: 0 done; 1 a run diverged (its files written), or a bug (with its traceback);
    2 bad input (:class:`~exo_pin.errors.ExoPinError` or a usage error: one line on stderr);
    130 interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        _check_outputs(args)
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except ExoPinError as exc:  # bad input: one line, no traceback
        print(f"exo-pin: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("exo-pin: interrupted", file=sys.stderr)
        return 130
    except Exception:  # not the user's mistake: ours, or a library's; show where
        import traceback

        traceback.print_exc()
        print(f"exo-pin: this is a bug (exo_pin {__version__}); please report it with the traceback above",
              file=sys.stderr)
        return 1


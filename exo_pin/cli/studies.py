"""``exo-pin compare``, ``anova``, ``bench`` and ``demo``: thin handlers over :mod:`exo_pin.studies`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import ExoPinError
from ..leg.subject import Subject
from ..paper import TABLE2_MODES
from ..util.writing import write_text
from .footprints import FOLDER, declare_outputs
from .gaitlab import add_gaitlab_options, announce_source, gaitlab_from_args, gaitlab_given
from .options import (
    CONTROLLER_NAMES,
    actuators_from_args,
    add_actuator_option,
    add_coefficients_option,
    add_digital_options,
    add_envelope_option,
    add_network_option,
    add_subject_options,
    envelope_demands,
    envelope_messages,
    envelope_record,
    load_reference,
    network_from_args,
    sampling_from_args,
    subject_from_args,
)
from .types import float_list, names_of, positive


def cmd_compare(args: argparse.Namespace) -> int:
    """The comparison study into ``--output``; its tables on stdout; status 1 if a run diverged."""
    from ..leg.model import load_subject
    from ..studies.compare import COMPARE_MODES, check_comparison, comparison_study, max_error_table
    from ..studies.robustness import Scenario, robustness_table

    subject = subject_from_args(args)
    sampling = sampling_from_args(args)
    actuators = actuators_from_args(args)
    controllers = names_of(args.controllers, CONTROLLER_NAMES, "--controllers")
    modes = names_of(args.modes, COMPARE_MODES, "--modes")
    network = network_from_args(args, controllers)
    if not args.speed > 0:
        raise ExoPinError(f"--speed: must be positive, got {args.speed:g}")
    check_comparison(7, controllers, modes, args.speed, args.control_rate, args.walking_seconds,
                     names={"speed": "--speed", "rate": "--control-rate", "walking": "--walking-seconds"})
    if args.grf_sensing is not None and not args.stance:
        raise ExoPinError("--grf-sensing: applies to the walking runs on the ground (--stance), and none is asked",
                          option="--grf-sensing")
    if args.stance and "walking" not in modes:
        raise ExoPinError("--stance: puts the walking runs on the ground; --modes has no walking", option="--stance")
    if not args.trajectory and (option := gaitlab_given(args)):
        raise ExoPinError(f"{option}: applies to the gait-lab files of --trajectory, and none is given", option=option)
    extra = [Scenario(f"file:{Path(f).stem}" if ":" not in f else f, f"trajectory {f}",
                      trajectory=load_reference(f, args.control_rate, subject, announce=False, **gaitlab_from_args(args)))
             for f in args.trajectory or []]
    robot = load_subject(subject, args.coefficients, geometry=False, actuators=actuators)
    demands = _compare_demands(args, robot, modes, extra)  # --envelope refuse: before any run, one line
    for scenario in extra:
        announce_source(scenario.trajectory)
    print(f"compare: {len(controllers)} controllers x {len(modes)} movements at {args.speed:g} deg/s, {subject}, "
          f"{sampling.label} at {args.control_rate:g} Hz"
          + (f", actuators {actuators.name}" if actuators is not None else ""), file=sys.stderr)
    for line in envelope_messages(args.envelope, demands):
        print(line, file=sys.stderr)
    study = comparison_study(robot, args.output, controllers, modes, args.speed, sampling, coefficients=args.coefficients,
                             net=network, robustness=not args.no_robustness,
                             extra_scenarios=extra, walking_seconds=args.walking_seconds, plots=not args.no_plots,
                             progress=not args.no_progress, stance=(args.grf_sensing or "insole") if args.stance else None,
                             record={"reference_envelope": envelope_record(args.envelope, demands, robot, by="movements")})
    for mode, by_ctl in study.results.items():
        print(f"\nMaximum |error| (deg), {mode} movement:\n")
        print(max_error_table(by_ctl, mode))
    for mv, rob in (study.robustness or {}).items():
        print(f"\nRobustness, {mv} movement (worst joint's maximum |error|, deg):\n")
        print(robustness_table(rob))
    print(f"\nwrote {study.report}", file=sys.stderr)
    return 1 if study.diverged else 0


def _compare_demands(args: argparse.Namespace, robot, modes, extra) -> dict:
    """``--envelope`` on each movement's reference and each ``--trajectory`` (the robustness table's), by label."""
    from ..studies.robustness import movement_trajectories

    if robot.actuators is None:  # nothing to check: the movements are not even built
        return {}
    from ..studies.compare import movement_plant

    refs = {name: traj for mode in modes
            for name, traj in movement_trajectories(mode, robot.subject, args.speed, args.control_rate,
                                                    args.walking_seconds).items()}
    demands = {}
    for name, traj in refs.items():  # --stance: the walking runs' demand under their load
        load = movement_plant(robot, name, traj, "insole" if args.stance else None).load
        demands.update(envelope_demands(args.envelope, robot, {f"the {name} movement": traj}, load=load))
    if not args.no_robustness:  # the robustness table runs them
        demands.update(envelope_demands(args.envelope, robot, {f"--trajectory {s.name}": s.trajectory for s in extra}))
    return demands


def cmd_anova(args: argparse.Namespace) -> int:
    """Tables 4-5 and the two-way table: ``anova.md`` (also on stdout) and ``anova.json``."""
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
                     progress=not args.no_progress, net=network_from_args(args, [args.controller]))
    print(write_report(t, args.output, args.controller, args.mode, args.speed))
    print(f"wrote {Path(args.output)}/anova.md and anova.json", file=sys.stderr)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """The timings: ``bench.json`` and ``bench.md`` (also on stdout)."""
    from ..studies.bench import format_bench, run_bench

    print("bench: timing the dynamics and the network side by side (one process)", file=sys.stderr)
    res = run_bench(quick=args.quick, progress=not args.no_progress)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "bench.json", json.dumps(res, indent=1))
    text = format_bench(res)
    write_text(out / "bench.md", text)
    print(text)
    print(f"wrote {out}/bench.json and bench.md", file=sys.stderr)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The demo (:func:`exo_pin.studies.demo.run_demo`) into ``--output``."""
    from ..studies.demo import run_demo

    subject = subject_from_args(args)
    run_demo(subject, args.coefficients, Path(args.output), robustness=not args.no_robustness,
             progress=not args.no_progress, net=network_from_args(args, CONTROLLER_NAMES),
             digital=not args.no_digital, stance=not args.no_stance)
    return 0


def register_compare(sub) -> None:
    from ..motion.movements import DEFAULT_SPEED_DEG_S
    from ..sim.simulator import SCHEMES

    p = sub.add_parser("compare", help="every controller on the paper's motions and on walking: Tables 6-7, Figs 14-28, "
                                       "robustness",
                       description="Run every controller on the sequential and simultaneous movements and on normative "
                                   "walking (the slow and fast classes and cgm23_spont, walking no network trained on) "
                                   "under one plant, rate and integrator; write Tables 6-7 beside the paper's, the walking "
                                   "rows, figures and report.md.")
    add_subject_options(p)
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--controllers", default=",".join(CONTROLLER_NAMES), metavar="LIST")
    p.add_argument("--modes", default="sequential,simultaneous,walking", metavar="LIST",
                   help="movements: sequential, simultaneous (Fig 10, Tables 6-7), walking (the normative slow and "
                        "fast classes and cgm23_spont); default all three")
    p.add_argument("--speed", type=positive, default=DEFAULT_SPEED_DEG_S, metavar="DEG_S",
                   help="joint speed of the movements (default 100, Table 2's fastest; the paper does not say)")
    p.add_argument("--control-rate", type=positive, default=1000.0, metavar="HZ")
    p.add_argument("--scheme", default=None, choices=SCHEMES,
                   help="integration scheme (default implicit, the paper's continuous loop; --digital implies zoh)")
    p.add_argument("--walking-seconds", type=positive, default=5.0, metavar="S",
                   help="length of the walking runs, in the comparison and its robustness tables (default 5)")
    p.add_argument("--stance", action="store_true",
                   help="the walking runs on the ground: the plant under the normative stance (as `track --stance`: "
                        "exo_pin.stance.walking_load), the model-based controllers and the hybrid adding what "
                        "--grf-sensing senses; the robustness tables stay on the hanging leg")
    p.add_argument("--grf-sensing", choices=("none", "insole", "exact"), default=None,
                   help="with --stance: what the controllers know of the load (default insole, with the residual "
                        "observer; as `track --grf-sensing`)")
    p.add_argument("--trajectory", action="append", metavar="SPEC",
                   help="add a trajectory (a CSV, a gait-lab .mot/.sto/.c3d file, paper:MODE:SPEED or random:SEED[:S]) "
                        "to the robustness table; repeatable")
    p.add_argument("--no-robustness", action="store_true",
                   help="skip the robustness tables (mass +-20 %%, sensor noise, torque limits, held-out subjects, on "
                        "the simultaneous movement and, when walking is compared, on both walking classes)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    add_gaitlab_options(p)
    add_actuator_option(p)
    add_envelope_option(p)
    add_digital_options(p)
    add_network_option(p)
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_compare)


def register_anova(sub) -> None:
    from ..leg.subject import DEFAULT_HEIGHT_IN, DEFAULT_WEIGHT_LB
    from ..motion.movements import DEFAULT_SPEED_DEG_S

    p = sub.add_parser("anova", help="ANOVA of tracking error across subjects: Tables 4-5 and a two-way table",
                       description="One-way ANOVA across weights (height fixed) and heights (weight fixed), "
                                   "and a two-way ANOVA with interaction, of a controller's tracking error.")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--controller", default="hybrid", choices=CONTROLLER_NAMES)
    p.add_argument("--heights-in", type=float_list, metavar="LIST", help="default Table 2's heights")
    p.add_argument("--weights-lb", type=float_list, metavar="LIST", help="default Table 2's weights")
    p.add_argument("--fixed-height-in", type=positive, default=DEFAULT_HEIGHT_IN, metavar="IN",
                   help="height of Table 4 (nearest level)")
    p.add_argument("--fixed-weight-lb", type=positive, default=DEFAULT_WEIGHT_LB, metavar="LB",
                   help="weight of Table 5 (nearest level)")
    p.add_argument("--mode", default="simultaneous", choices=TABLE2_MODES)
    p.add_argument("--speed", type=positive, default=DEFAULT_SPEED_DEG_S, metavar="DEG_S")
    add_coefficients_option(p)
    p.add_argument("--no-progress", action="store_true")
    add_network_option(p)
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_anova)


def register_bench(sub) -> None:
    p = sub.add_parser("bench", help="time RNEA, CTC and hybrid ticks and the network's inference paths",
                       description="Per-tick and batched costs of the dynamics and of the network, on the leg and the "
                                   "Panda, measured side by side in one process; writes bench.json and bench.md.")
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.add_argument("--quick", action="store_true", help="fewer batch sizes (1, 256, 4096) and shorter throughput runs")
    p.add_argument("--no-progress", action="store_true")
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_bench)


def register_demo(sub) -> None:
    p = sub.add_parser("demo", help="the model, the comparison and replays on one subject",
                       description="On the default subject with the shipped network: the model, the controller comparison "
                                   "(Tables 6-7, Figs 14-28), robustness, stability, and meshcat replays, in one folder.")
    add_subject_options(p)
    p.add_argument("--output", "-o", default="exo-pin-demo", metavar="DIR", help="output folder (default exo-pin-demo)")
    p.add_argument("--no-robustness", action="store_true", help="skip the robustness table (about a minute)")
    p.add_argument("--no-digital", action="store_true",
                   help="skip the digital setting's walking comparison (the default actuators and firmware at 1 kHz)")
    p.add_argument("--no-stance", action="store_true",
                   help="skip the walking comparison on the ground (the normative stance load, sensed by the insole)")
    p.add_argument("--no-progress", action="store_true")
    add_network_option(p)
    declare_outputs(p, output=FOLDER)
    p.set_defaults(func=cmd_demo)


COMMANDS = {"compare": register_compare, "anova": register_anova, "bench": register_bench, "demo": register_demo}
"""The commands of this module, by name, with the function that registers each."""

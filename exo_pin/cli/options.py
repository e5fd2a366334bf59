"""What the ``exo-pin`` commands share: the one-line parser and the shared options.

Each shared option is declared here once: the subject (:func:`add_subject_options`, with
``--coefficients``, :func:`add_coefficients_option`), ``--network`` (:func:`add_network_option`), the
loop's setting (:func:`add_digital_options`, :func:`sampling_from_args`) and the drives. The argparse types
are :mod:`.types`; the outputs a command declares when it registers and their checks before any work starts
are :mod:`.footprints` (``docs/conventions.md``, command line).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from ..controllers import CONTROLLERS
from ..errors import UsageError
from ..leg.subject import Subject
from ..util.resources import COEFFICIENT_SETS
from .types import count0, encoder_bits, filter_corner

CONTROLLER_NAMES = tuple(CONTROLLERS)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (:class:`~exo_pin.errors.UsageError`), no usage dump."""

    def error(self, message: str) -> None:
        # argparse's own messages quote what was given ("invalid int value: '...'"): a 10 MB argument stays out
        if len(message) > MAX_MESSAGE:
            message = message[: MAX_MESSAGE - 20] + f"... ({len(message):,} characters)"
        command = self.prog.partition(" ")[2]  # "exo-pin track": every error line starts "exo-pin: error: "
        raise UsageError(f"exo-pin: error: {command + ': ' if command else ''}{message}")


MAX_MESSAGE = 400
"""The longest usage message shown, characters: an argument echoed by argparse is cut there."""


# ---------------------------------------------------------------- the subject
def add_coefficients_option(p, metavar: str | None = None, help: str | None = None) -> None:
    """``--coefficients`` (default ``paper``) on ``p``, a parser or an argument group."""
    p.add_argument("--coefficients", default="paper", help=help, **({"metavar": metavar} if metavar else {}))


def add_subject_options(p: argparse.ArgumentParser) -> None:
    """``--height-in/--height-m``, ``--weight-lb/--mass-kg`` (default 70 in, 170 lb) and ``--coefficients``."""
    g = p.add_argument_group("subject (default 70 in, 170 lb)")
    h = g.add_mutually_exclusive_group()
    h.add_argument("--height-in", type=float, metavar="IN", help="height, inches (paper units)")
    h.add_argument("--height-m", type=float, metavar="M", help="height, metres")
    w = g.add_mutually_exclusive_group()
    w.add_argument("--weight-lb", type=float, metavar="LB", help="weight, pounds (paper units)")
    w.add_argument("--mass-kg", type=float, metavar="KG", help="body mass, kilograms")
    add_coefficients_option(g, "SET", f"anthropometric coefficient set: {', '.join(COEFFICIENT_SETS)} or a .yaml path "
                                      "(default paper)")


def subject_given(args: argparse.Namespace) -> bool:
    """Whether any of the subject's height or weight options was given."""
    return any(getattr(args, k) is not None for k in ("height_in", "height_m", "weight_lb", "mass_kg"))


def subject_from_args(args: argparse.Namespace) -> Subject:
    """The subject the options describe; ``ValueError`` names the offending option."""
    return Subject.from_options(args.height_in, args.weight_lb, args.height_m, args.mass_kg)


# ---------------------------------------------------------------- the network
HYBRID_NETWORK_HELP = ("the hybrid's network: a shipped one ({shipped}; default {default}) or a checkpoint folder "
                       "written by `exo-pin train`")


def add_network_option(p: argparse.ArgumentParser, shipped: Sequence[str] | None = None, default: str | None = None,
                       help: str = HYBRID_NETWORK_HELP) -> None:
    """``--network NAME|DIR``: a shipped network (default all of :data:`~exo_pin.networks.checkpoint.SHIPPED`) or a
    checkpoint folder; ``help``'s ``{shipped}`` and ``{default}`` are filled in."""
    from ..networks.checkpoint import DEFAULT_NETWORK, SHIPPED

    shipped = tuple(SHIPPED if shipped is None else shipped)
    default = DEFAULT_NETWORK if default is None else default
    p.add_argument("--network", default=default, metavar="|".join(shipped) + "|DIR",
                   help=help.format(shipped=", ".join(shipped), default=default))


def network_from_args(args: argparse.Namespace, controllers: Sequence[str]):
    """``--network``, resolved now for the ``controllers`` that take one (a missing folder or a damaged checkpoint is
    bad input, before any run; :func:`exo_pin.controllers.network_for`), None when none of them does."""
    from ..controllers import network_for

    return network_for(controllers, args.network)


def load_reference(spec: str, rate_hz: float, subject: Subject | None = None, check_limits: bool = True,
                   announce: bool = True, **gaitlab):
    """``--trajectory``'s trajectory: :func:`exo_pin.motion.spec.reference_from_spec` (a CSV or gait-lab file,
    ``paper:MODE:SPEED``, ``random:SEED[:SECONDS]`` ...), its messages naming the options; ``gaitlab``: ``side``,
    ``mapping``, ``gaps`` (:mod:`exo_pin.cli.gaitlab`); a gait-lab file's reading is said once on stderr
    (``announce=False``: the caller says it, after its own checks)."""
    from ..motion.spec import reference_from_spec
    from .gaitlab import announce_source

    traj = reference_from_spec(spec, rate_hz, what="--trajectory", subject=subject, check_limits=check_limits,
                               rate_what="--control-rate", **gaitlab)
    if announce:
        announce_source(traj)
    return traj


# ---------------------------------------------------------------- drives and the digital loop


def add_actuator_option(p) -> None:
    """``--actuators default|none|FILE.yaml`` (default ``none``, the paper's leg; ``default`` with ``--digital``)."""
    p.add_argument("--actuators", default=None, metavar="default|none|FILE.yaml",
                   help="the joints' drive trains: reflected rotor inertia, reducer friction, torque-speed envelope; "
                        "default: the shipped set (IHMC Mina v2's envelope, docs/guide.md), none: the paper's ideal "
                        "torque sources (the default without --digital), or a YAML set")


def add_digital_options(p) -> None:
    """``--digital`` and the firmware's ``--delay-ticks``, ``--encoder-bits``, ``--velocity-filter-hz``."""
    from .. import sampling as d

    g = p.add_argument_group("the digital loop (docs/guide.md, digital control)")
    g.add_argument("--digital", action="store_true",
                   help="the exoskeleton's computer: the default actuators, a loop sampled at --control-rate with a "
                        "zero-order hold, the delay, encoder and velocity estimate below, and every controller's gains "
                        "designed for it (without it: the paper's continuous setting)")
    g.add_argument("--delay-ticks", type=count0, default=None, metavar="N",
                   help=f"ticks between computing a torque and applying it, 0-{d.MAX_DELAY_TICKS} and at most "
                        f"{d.MAX_DELAY_S * 1e3:g} ms at --control-rate (default {d.DEFAULT_DELAY_TICKS} with --digital)")
    g.add_argument("--encoder-bits", type=encoder_bits, default=None, metavar="BITS|none",
                   help=f"joint encoder counts per revolution as a power of two, {d.MIN_ENCODER_BITS}-32 (coarser "
                        f"diverges; default {d.DEFAULT_ENCODER_BITS} with --digital; none: exact)")
    g.add_argument("--velocity-filter-hz", type=filter_corner, default=None, metavar="HZ|inf|none",
                   help="the velocity estimate: the encoder's backward difference through a first-order low-pass of "
                        f"this corner (default {d.DEFAULT_VELOCITY_FILTER_HZ:g} with --digital; inf: unfiltered; none: "
                        "the true velocity)")


def sampling_from_args(args: argparse.Namespace):
    """The :class:`~exo_pin.sampling.Sampling` the options ask for, checked here before any work: ``--control-rate``,
    ``--scheme`` (default ``implicit``; ``zoh``, the only one it takes, with a digital loop) and the digital loop.
    ``--digital`` starts the loop from the defaults; each of the three firmware options overrides its part, and given
    without ``--digital`` asks for a sampled loop with only that part; none of them: the continuous setting."""
    from dataclasses import replace

    from ..sampling import DigitalLoop, Sampling

    parts = {"delay_ticks": args.delay_ticks, "encoder_bits": args.encoder_bits,
             "velocity_filter_hz": args.velocity_filter_hz}
    given = {k: (None if v == "none" else v) for k, v in parts.items() if v is not None}
    loop = None
    if args.digital or given:
        loop = replace(DigitalLoop() if args.digital else DigitalLoop(0, None, None), **given)
    return Sampling(args.control_rate, loop, args.scheme)


def actuators_from_args(args: argparse.Namespace):
    """``--actuators``, resolved (``default`` where ``--digital`` is given and ``--actuators`` is not)."""
    from ..leg.actuators import load_actuators

    spec = args.actuators
    if spec is None:
        spec = "default" if getattr(args, "digital", False) else "none"
    return load_actuators(spec)


# ---------------------------------------------------------------- the reference against the drives
ENVELOPE_MODES = ("warn", "refuse", "run")
"""What ``--envelope`` does with a reference beyond the drives; the first is the default."""


def add_envelope_option(p) -> None:
    """``--envelope warn|refuse|run`` (default ``warn``): a reference's own inverse dynamics against the drives."""
    p.add_argument("--envelope", default=ENVELOPE_MODES[0], choices=ENVELOPE_MODES,
                   help="a reference beyond the drives (--actuators, --digital): its own inverse dynamics on the plant "
                        "(rnea + friction: what the drives must deliver to follow it exactly) against each drive's "
                        "torque at the sample's speed (peak torque, torque-speed line) and its no-load speed. warn "
                        "(default): one stderr line per joint beyond (its peak demand, the drive's limit, how long, "
                        "when first), then run into saturation; the default runs, as --limits's default tracks a file "
                        "within 10 deg of the range as given, because a motion the drives cannot follow is a real "
                        "motion and what the saturated loop does with it is the study, but it says so. refuse: exit 2, "
                        "naming the worst joint, before any simulation. run: run into saturation, nothing said. The "
                        "RMS torque against the continuous (thermal) rating is recorded, never refused. Without an "
                        "actuator set (--actuators none, the paper's ideal torque sources) there is nothing to check: "
                        "ignored")


def envelope_demands(mode: str, robot, references: dict, model=None, load=None) -> dict:
    """``--envelope``: each reference's :func:`~exo_pin.stance.envelope.reference_demand` on ``robot`` (``model``: the
    plant's, where it differs; ``load``: the stance load), ``{label: DriveDemand}``; empty without an actuator set
    (nothing to check). ``refuse``:
    an :class:`~exo_pin.errors.ExoPinError` naming the worst joint of the first reference beyond the drives."""
    from ..errors import ExoPinError
    from ..stance.envelope import reference_demand

    if robot.actuators is None:
        return {}
    demands = {label: reference_demand(robot, traj, model=model, load=load) for label, traj in references.items()}
    for label, demand in demands.items():
        worst = demand.worst()
        if mode == "refuse" and worst is not None:
            more = [j for j in demand.exceeding() if j != worst]
            raise ExoPinError(f"--envelope: {label} asks more than the {robot.actuators.name} drives deliver: "
                              f"{demand.describe(worst)}"
                              + (f"; {len(more)} more joint{'s' if len(more) > 1 else ''} beyond: {', '.join(more)}"
                                 if more else "")
                              + " (--envelope warn or run tracks it into saturation)", option="--envelope")
    return demands


def envelope_messages(mode: str, demands: dict) -> list[str]:
    """The stderr lines of ``--envelope warn``: one per joint of each reference beyond its drive (none otherwise)."""
    if mode != "warn":
        return []
    return [f"exo-pin: warning: --envelope: {label}: {demand.describe(joint)}; tracked into saturation (--envelope warn)"
            for label, demand in demands.items() for joint in demand.exceeding()]


def envelope_record(mode: str, demands: dict, robot, by: str | None = None) -> dict:
    """What ``--envelope`` found, for a run's JSON: ``{mode, checked}`` and the one reference's
    :meth:`~exo_pin.stance.envelope.DriveDemand.summary` (``by`` None: ``track``) or each one's under ``by``
    (``compare``: ``movements``, by label); without an actuator set, why nothing was checked."""
    if robot.actuators is None:
        return {"mode": mode, "checked": False,
                "reason": "no actuator set (--actuators none): the paper's ideal torque sources have no envelope"}
    if by is None:
        (demand,) = demands.values()
        return {"mode": mode, "checked": True, **demand.summary()}
    return {"mode": mode, "checked": True, by: {label: d.summary() for label, d in demands.items()}}

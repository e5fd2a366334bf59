"""What the ``exo-pin`` commands share: argparse types, the one-line parser, the shared options.

Each shared option is declared here once: the subject (:func:`add_subject_options`, with
``--coefficients``, :func:`add_coefficients_option`), ``--network`` (:func:`add_network_option`)
and the outputs a command declares when it registers (:func:`declare_outputs`), which
:func:`check_outputs` checks before any work starts (both live in :mod:`.footprints`, re-exported here;
``docs/conventions.md``, command line).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence

from ..controllers import CONTROLLERS
from ..errors import ExoPinError, UsageError
from ..leg.subject import Subject
from ..util.reading import shown
from ..util.resources import COEFFICIENT_SETS
from .footprints import (  # noqa: F401 - the outputs' and inputs' checks, re-exported where the commands import them
    DATA_FILE,
    FILE,
    FOLDER,
    INPUTS,
    PAGE,
    STORE,
    Footprint,
    Output,
    check_inputs_untouched,
    check_outputs,
    declare_outputs,
    output_dir,
    output_file,
    output_store,
    remove_created,
    view_page,
)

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


# ---------------------------------------------------------------- argparse types
def number(text: str, lo: float, lo_open: bool, what: str) -> float:
    """A finite number at or above ``lo`` (above it if ``lo_open``); ``what`` words the error."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {shown(text)}") from None
    if not math.isfinite(x) or x < lo or (lo_open and x == lo):
        raise argparse.ArgumentTypeError(f"expected {what}, got {shown(text)}")
    return x


def positive(text: str) -> float:
    """A finite number above zero (rates, scales, durations, speeds)."""
    return number(text, 0.0, True, "a positive finite number")


def non_negative(text: str) -> float:
    """A finite number at or above zero (noise levels)."""
    return number(text, 0.0, False, "a finite number >= 0")


def count(text: str, lo: int) -> int:
    """A whole number at or above ``lo``."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {lo}, got {shown(text)}") from None
    if n < lo:
        raise argparse.ArgumentTypeError(f"expected a whole number >= {lo}, got {shown(text)}")
    return n


def count0(text: str) -> int:
    """A whole number >= 0 (seeds, optional counts)."""
    return count(text, 0)


def count1(text: str) -> int:
    """A whole number >= 1 (workers, epochs, sizes)."""
    return count(text, 1)


def name_list(text: str) -> tuple[str, ...]:
    """Comma- or space-separated names."""
    return tuple(x for x in text.replace(",", " ").split() if x)


def float_list(text: str) -> tuple[float, ...]:
    """A comma-separated list of distinct finite numbers (a grid axis: a duplicate would run twice)."""
    try:
        values = tuple(float(x) for x in text.replace(",", " ").split())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {shown(text)}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one number")
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {shown(text)}")
    dupes = sorted({v for v in values if values.count(v) > 1})
    if dupes:
        raise argparse.ArgumentTypeError(f"{', '.join(f'{v:g}' for v in dupes)} given more than once")
    return values


def subject_pairs(text: str) -> tuple[tuple[float, float], ...]:
    """``HEIGHT_IN:WEIGHT_LB`` pairs, comma-separated."""
    out = []
    for item in name_list(text):
        h, sep, w = item.partition(":")
        if not sep:
            raise argparse.ArgumentTypeError(f"expected HEIGHT_IN:WEIGHT_LB pairs, got {shown(item)}")
        out.append((positive(h), positive(w)))
    if not out:
        raise argparse.ArgumentTypeError("empty list")
    return tuple(out)


def gait_family(text: str) -> tuple[str, int]:
    """``normative:N`` or ``random:N``: a walking family and its motion count."""
    family, sep, n = text.partition(":")
    if family not in ("normative", "random") or not sep:
        raise argparse.ArgumentTypeError(f"expected normative:N or random:N, got {shown(text)}")
    return family, count0(n)


def per_family(value: Callable[[str], float], what: str) -> Callable[[str], tuple[str, float]]:
    """An argparse type for ``FAMILY=VALUE``, the value read by ``value`` (``what`` names it in errors)."""
    def parse(text: str) -> tuple[str, float]:
        from ..dataset.plan import FAMILIES

        fam, sep, v = text.partition("=")
        if fam not in FAMILIES or not sep:
            raise argparse.ArgumentTypeError(f"expected FAMILY={what} with FAMILY one of {', '.join(FAMILIES)}, "
                                             f"got {shown(text)}")
        return fam, value(v)

    return parse


family_weight = per_family(non_negative, "WEIGHT")
family_stride = per_family(count1, "N")


def layer_sizes(text: str) -> tuple[int, ...]:
    """Hidden layer sizes, such as ``128,128``."""
    sizes = tuple(count1(x) for x in name_list(text))
    if not sizes:
        raise argparse.ArgumentTypeError("expected layer sizes such as 128,128")
    return sizes


def names_of(text: str, allowed: Sequence[str], option: str) -> list[str]:
    """The comma-separated names of ``text``, each one of ``allowed`` (else bad input naming ``option``)."""
    names = [x.strip() for x in text.split(",") if x.strip()]
    bad = [x for x in names if x not in allowed]
    if bad or not names:
        raise ExoPinError(f"{option}: unknown {', '.join(bad) or 'empty list'}; choose from {', '.join(allowed)}")
    return names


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


def network_from_args(args: argparse.Namespace):
    """``--network``, resolved now (a missing folder or a damaged checkpoint is bad input, before any run)."""
    from ..networks import resolve

    return resolve(args.network)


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
def encoder_bits(text: str) -> str | int:
    """``--encoder-bits``: counts per revolution as a power of two, 10-32 (coarser diverges), or ``none`` (exact)."""
    from ..sampling import MIN_ENCODER_BITS as lo
    if text.strip().lower() == "none":
        return "none"
    if not (text.strip().isdigit() and len(text.strip()) <= 2 and lo <= int(text) <= 32):
        raise argparse.ArgumentTypeError(f"expected {lo}-32 bits (coarser diverges) or none, got {text.strip()[:24]!r}")
    return int(text)


def filter_corner(text: str) -> str | float:
    """``--velocity-filter-hz``: a corner > 0 Hz, ``inf`` (the raw difference) or ``none`` (the true velocity)."""
    t = text.strip().lower()
    if t == "none":
        return "none"
    if t in ("inf", "infinity"):
        return math.inf
    return positive(text)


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


def digital_from_args(args: argparse.Namespace):
    """The :class:`~exo_pin.sampling.DigitalLoop` the options ask for, or None (the continuous setting); its delay
    checked against ``--control-rate`` here, before any work. ``--digital`` starts from the defaults; each of the three
    firmware options overrides its part, and given without ``--digital`` asks for a sampled loop with only that part."""
    from dataclasses import replace

    from ..sampling import DigitalLoop

    parts = {"delay_ticks": args.delay_ticks, "encoder_bits": args.encoder_bits,
             "velocity_filter_hz": args.velocity_filter_hz}
    given = {k: (None if v == "none" else v) for k, v in parts.items() if v is not None}
    if not args.digital and not given:
        return None
    loop = replace(DigitalLoop() if args.digital else DigitalLoop(0, None, None), **given)
    loop.check_rate(getattr(args, "control_rate", 1000.0))
    return loop


def actuators_from_args(args: argparse.Namespace):
    """``--actuators``, resolved (``default`` where ``--digital`` is given and ``--actuators`` is not)."""
    from ..leg.actuators import load_actuators

    spec = args.actuators
    if spec is None:
        spec = "default" if getattr(args, "digital", False) else "none"
    return load_actuators(spec)


def scheme_from_args(args: argparse.Namespace, digital) -> str:
    """``--scheme``: ``zoh`` for a digital loop (another one is refused), else the given one or ``implicit``."""
    if digital is None:
        return args.scheme or "implicit"
    if args.scheme not in (None, "zoh"):
        raise ExoPinError(f"--scheme: the digital loop is sampled (zoh); got --scheme {args.scheme}", option="--scheme")
    return "zoh"

"""The command line's argparse types: each turns one option's text into its value or refuses it in one line
(``argparse.ArgumentTypeError``, which :class:`~exo_pin.cli.options.Parser` reports as a usage error)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence

from ..errors import ExoPinError
from ..util.reading import shown

__all__ = ["number", "positive", "non_negative", "count", "count0", "count1", "name_list",
           "float_list", "subject_pairs", "gait_family", "per_family", "layer_sizes", "names_of", "encoder_bits",
           "filter_corner", "family_weight", "family_stride"]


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

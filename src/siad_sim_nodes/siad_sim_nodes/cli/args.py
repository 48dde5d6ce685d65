"""Argument types and option groups shared by the `siad-sim` sub-commands.

Every type raises argparse.ArgumentTypeError with one line that names the value and says what
is accepted; OneLineParser prints it as `siad-sim CMD: error: ...` with exit status 2.
"""

from __future__ import annotations

import argparse
import math
import sys

SIAD_CHOICES = {"iso": "isotensoid", "tc": "tension_cone", "none": None}


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports errors in one line, exit status 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


def finite_float(low: float | None = None, high: float | None = None, what: str = "a number"):
    """argparse type: a finite float within [low, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = math.isfinite(value) and (low is None or value >= low) and (high is None or value <= high)
        if not ok:
            bounds = ""
            if low is not None and high is not None:
                bounds = f" in [{low:g}, {high:g}]"
            elif low is not None:
                bounds = f" >= {low:g}"
            elif high is not None:
                bounds = f" <= {high:g}"
            raise argparse.ArgumentTypeError(f"{text!r} is not accepted; accepted is {what}{bounds}")
        return value

    return parse


def int_in_range(low: int, high: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not accepted; accepted is an integer in [{low}, {high}]"
            )
        return value

    return parse


def positive_float(what: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0.0):
            raise argparse.ArgumentTypeError(f"{text!r} is not accepted; accepted is {what} > 0")
        return value

    return parse


def float_list(text: str) -> list[float]:
    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not accepted; accepted is a comma-separated list of numbers, e.g. 0.5,1,1.5"
        )
    values = []
    for item in items:
        try:
            value = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{item!r} is not a number; accepted is a comma-separated list of numbers"
            ) from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{item!r} is not accepted; accepted are finite numbers")
        values.append(value)
    return values


def siad_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",")]
    bad = [n for n in names if n not in ("iso", "tc")]
    if not text.strip() or bad:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not accepted; accepted is a comma-separated list of iso and tc"
        )
    return [SIAD_CHOICES[n] for n in names]


def add_damping_options(parser):
    group = parser.add_argument_group("SIAD pitch-damping parameterization (paper Figs. 10-13)")
    group.add_argument(
        "--cmq-max",
        type=finite_float(-1.0, 10.0),
        default=None,
        metavar="X",
        help="cap C_mq at X (Fig. 10); default: no cap",
    )
    group.add_argument(
        "--cmq-scale",
        type=finite_float(0.0, 10.0),
        default=1.0,
        metavar="L",
        help="scale C_mq by lambda = L (Eq. 16, Fig. 11); default 1",
    )
    group.add_argument(
        "--cmq-dmach",
        type=finite_float(-3.0, 3.0),
        default=0.0,
        metavar="DM",
        help="shift the instability onset down by DM in Mach (Fig. 12); default 0",
    )
    group.add_argument(
        "--cmq-dalpha",
        type=finite_float(0.0, 20.0),
        default=0.0,
        metavar="DEG",
        help="shift the zero-alpha peak to DEG deg (Fig. 13); default 0",
    )


def damping_from(args):
    from ..core import DampingParameterization

    return DampingParameterization(
        cmq_max=args.cmq_max, scale=args.cmq_scale, delta_mach=args.cmq_dmach, delta_alpha_deg=args.cmq_dalpha
    )


def fmt(value, spec=".3f", none="never"):
    return none if value is None else format(value, spec)


def positive_int(what: str, allow_zero: bool = False, high: int | None = None):
    """argparse type: an integer >= 1 (>= 0 with allow_zero), at most high."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = -1
        low = 0 if allow_zero else 1
        if value < low or (high is not None and value > high):
            upper = f" and <= {high}" if high is not None else ""
            raise argparse.ArgumentTypeError(f"{text!r} is not accepted; accepted is {what} >= {low}{upper}")
        return value

    return parse


def port(text: str) -> int:
    """argparse type: a TCP port number."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not accepted; accepted is a port number in 1..65535")
    return value

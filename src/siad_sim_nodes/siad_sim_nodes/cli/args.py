"""Argument types and option groups shared by the `siad-sim` sub-commands.

Every type raises argparse.ArgumentTypeError with one line that names the value and says what
is accepted; OneLineParser prints it as `siad-sim CMD: error: ...` with exit status 2.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

SIAD_CHOICES = {"iso": "isotensoid", "tc": "tension_cone", "none": None}


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports errors in one line, exit status 2: the words it quotes (an
    unknown option, a bad value) shown with their line breaks and control characters escaped."""

    def error(self, message):
        from ..errors import one_line

        sys.stderr.write(f"{self.prog}: error: {one_line(message)}\n")
        sys.exit(2)

    def parse_known_args(self, args=None, namespace=None):
        # no process gets a NUL or a lone surrogate the file system cannot encode in its argv
        # (undecodable bytes arrive as encodable surrogate escapes); a caller in-process can,
        # and open() or stat() would fail with a ValueError
        for word in sys.argv[1:] if args is None else args:
            if not isinstance(word, str):
                continue
            if "\x00" in word:
                self.error(f"argument {word!r} holds a NUL character; accepted is text without NUL")
            try:
                os.fsencode(word)
            except UnicodeError:
                self.error(
                    f"argument {word!r} cannot be a file name; accepted is text the file system can encode"
                )
        return super().parse_known_args(args, namespace)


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


def schema_value(key: str):
    """argparse type: TEXT as a value of the schema parameter KEY (config/schema.py), checked
    exactly as a scenario value is; `null` (or `none`) for a nullable one."""
    from ..config import schema
    from ..errors import ConfigurationError

    param = schema.param(key)

    def parse(text: str):
        value: object = text
        if param.nullable and text.strip().lower() in ("null", "none"):
            value = None
        elif param.kind in ("float", "int"):
            try:
                value = int(text) if param.kind == "int" else float(text)
            except ValueError:
                value = text
        try:
            return param.check(value)
        except ConfigurationError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not accepted; accepted is {param.accepted()}"
            ) from None

    return parse


DAMPING_OPTIONS = {
    # option dest: (schema key, metavar, help)
    "cmq_max": ("damping.cmq_max", "X", "cap C_mq at X (Fig. 10); default: no cap"),
    "cmq_scale": ("damping.scale", "L", "scale C_mq by lambda = L (Eq. 16, Fig. 11); default 1"),
    "cmq_dmach": (
        "damping.delta_mach",
        "DM",
        "shift the instability onset down by DM in Mach (Fig. 12); default 0",
    ),
    "cmq_dalpha": (
        "damping.delta_alpha_deg",
        "DEG",
        "shift the zero-alpha peak to DEG deg (Fig. 13); default 0",
    ),
}


def add_damping_options(parser):
    """The damping options of `case`, from their schema entries (flag, range, default)."""
    from ..config import schema

    group = parser.add_argument_group("SIAD pitch-damping parameterization (paper Figs. 10-13)")
    for dest, (key, metavar, help_text) in DAMPING_OPTIONS.items():
        param = schema.param(key)
        group.add_argument(
            param.cli,
            dest=dest,
            type=schema_value(key),
            default=param.default,
            metavar=metavar,
            help=help_text,
        )


def override(text: str):
    """argparse type of `--set KEY=VALUE`."""
    from ..config.scenario import parse_override
    from ..errors import ConfigurationError

    try:
        return parse_override(text)
    except ConfigurationError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--set ")) from None


def add_scenario_options(parser, fsw: bool = True) -> None:
    """Options that override scenario keys (checked exactly like the file) and name the FSW."""
    group = parser.add_argument_group("scenario overrides (checked like the scenario file)")
    group.add_argument(
        "--set",
        dest="overrides",
        type=override,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set a scenario key, e.g. --set damping.cmq_max=1.5 (repeatable; keys in scenarios/README.md)",
    )
    group.add_argument(
        "--siad",
        type=schema_value("siad.type"),
        default=None,
        help="override the scenario's SIAD: iso, tc or none",
    )
    group.add_argument(
        "--rate",
        type=schema_value("rates.physics_hz"),
        default=None,
        metavar="HZ",
        help="physics exchange rate (default 100 Hz)",
    )
    if not fsw:
        return
    software = parser.add_argument_group("flight software under test (docs/fsw_interface.md)")
    software.add_argument(
        "--fsw",
        default=None,
        metavar="SPEC",
        help="a plug-in: PATH.py:Class or module:Class (builtin: the built-in logic)",
    )
    software.add_argument(
        "--fsw-command",
        default=None,
        metavar="CMD",
        help="start this command as the flight software (an external ROS 2 node)",
    )
    software.add_argument(
        "--fsw-node",
        default=None,
        metavar="NAME",
        help="the ROS node name of --fsw-command's node (default: discovered)",
    )
    software.add_argument(
        "--fsw-attach",
        default=None,
        metavar="NODE",
        help="the flight software is NODE, started by you in the run's ROS domain",
    )


def scenario_overrides(args) -> list:
    """The (dotted key, value) overrides of ARGS, in the order they apply."""
    out = list(getattr(args, "overrides", []) or [])
    if getattr(args, "siad", None) is not None:
        out.append(("siad.type", args.siad))
    if getattr(args, "rate", None) is not None:
        out.append(("rates.physics_hz", args.rate))
    given = [name for name in ("fsw", "fsw_command", "fsw_attach") if getattr(args, name, None)]
    if len(given) > 1:
        from ..errors import UsageError

        flags = " and ".join("--" + n.replace("_", "-") for n in given)
        raise UsageError(
            f"{flags}: accepted is one flight software (one of --fsw, --fsw-command, --fsw-attach)"
        )
    if getattr(args, "fsw", None):  # a PATH.py:Class on the command line is relative to here
        spec = args.fsw
        target, sep, name = spec.rpartition(":")
        if sep and target.endswith(".py") and not os.path.isabs(target):
            spec = f"{os.path.abspath(target)}:{name}"
        out.append(("deploy_logic.plugin", spec))
    if getattr(args, "fsw_command", None):
        external = {"command": args.fsw_command, "cwd": os.getcwd()}
        if getattr(args, "fsw_node", None):
            external["node"] = args.fsw_node
        out.append(("deploy_logic.external", external))
    elif getattr(args, "fsw_attach", None):
        out.append(("deploy_logic.external", {"node": args.fsw_attach}))
    return out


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


RUN_SETTING_HELP = {
    "run.ack_timeout_s": ("S", "stop the run when a node has not answered for S s of wall time (default 2)"),
    "run.start_timeout_s": ("S", "stop the run when the graph is not connected after S s (default 60)"),
    "run.realtime_factor": (
        "FACTOR",
        "pace sim time to the wall clock, FACTOR times real time (default "
        "without the flag: lockstep as fast as possible; with it: 1)",
    ),
    "run.recorder_flush_s": ("S", "wall seconds between the recorder's chunk flushes (default 1)"),
    "run.fsw_tick_timeout_s": ("S", "wall time a flight-software plug-in may take for one tick (default 1)"),
}


def add_run_settings(parser) -> None:
    """The run.* settings of the schema as options (--ack-timeout, --realtime, ...)."""
    from ..config import schema

    group = parser.add_argument_group("run settings")
    for key, (metavar, help_text) in RUN_SETTING_HELP.items():
        param = schema.param(key)
        dest = "setting_" + key.split(".", 1)[1]
        if key == "run.realtime_factor":
            group.add_argument(
                param.cli,
                dest=dest,
                type=schema_value(key),
                nargs="?",
                const=1.0,
                default=None,
                metavar=metavar,
                help=help_text,
            )
        else:
            group.add_argument(
                param.cli, dest=dest, type=schema_value(key), default=None, metavar=metavar, help=help_text
            )


def add_scheduler_options(parser, what: str) -> None:
    """--scheduler and --connect-timeout: WHAT runs on an existing dask.distributed cluster."""
    parser.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        default=None,
        help=f"run {what} on this existing dask.distributed scheduler",
    )
    parser.add_argument(
        "--connect-timeout",
        type=finite_float(0.1, 3600.0),
        default=10.0,
        metavar="S",
        help="seconds to wait for the scheduler (default 10)",
    )


def run_settings(args) -> dict:
    """{run.* key: value} of the settings given on the command line."""
    out = {}
    for key in RUN_SETTING_HELP:
        value = getattr(args, "setting_" + key.split(".", 1)[1], None)
        if value is not None:
            out[key] = value
    return out


def check_output_file(path, option: str, inputs=()) -> None:
    """An output file named on the command line must be neither a symbolic link (the write
    would go into whatever it points at: a recording, a file outside the run) nor one of the
    command's INPUTS (a recording folder, or a file), which the write would destroy."""
    from pathlib import Path

    from ..errors import UsageError

    out = Path(path)
    if out.is_symlink():
        raise UsageError(
            f"{option} {path}: a symbolic link; accepted is a file path that is not a link "
            "(writing would replace what it points at)"
        )
    if not out.exists():
        return
    for given in inputs:
        root = Path(given)
        try:
            candidates = [root] if not root.is_dir() else [p for p in root.rglob("*") if p.is_file()][:10_000]
            same = any(out.samefile(c) for c in candidates)
        except (OSError, ValueError):
            continue
        if same:
            raise UsageError(f"{option} {path}: one of the inputs ({given}); accepted is a new file path")

"""The `siad-sim` command line: `python -m siad_sim_nodes --help` lists the commands.

Every error in the user's input ends with exit status 2 and one line on stderr naming the
option (or file and key) and what is accepted; no traceback. Set SIAD_SIM_DEBUG=1 to see
tracebacks of unexpected errors. The sub-commands live in their own modules, each with an
`add_commands(sub)`; nothing below the command line imports this package (a test checks).
"""

from __future__ import annotations

import errno
import os
import sys
import time

from ..errors import ConfigurationError, IntegrationError, SiadSimError, one_line
from . import batch, campaign, case, fsw, recording, run, uq, visualization
from .args import OneLineParser

# errno values of an OSError that mean the path given was wrong (exit 2), not the system (exit 1)
BAD_PATH_ERRNOS = frozenset(
    (errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG, errno.ELOOP, errno.EACCES, errno.EPERM)
)
COMMAND_MODULES = (case, run, batch, recording, visualization, campaign, fsw, uq)


def build_parser() -> OneLineParser:
    parser = OneLineParser(
        prog="siad-sim",
        description=("Flight-software-in-the-loop simulator of SIAD-augmented Mars entry pitch oscillation."),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for module in COMMAND_MODULES:
        module.add_commands(sub)
    return parser


def main(argv=None) -> int:
    """Run the command line (ARGV, default sys.argv[1:]); returns the exit status."""
    # the command's start, kept across the re-exec into the ROS environment (graph/rosenv.py)
    os.environ.setdefault("SIAD_SIM_T0", repr(time.monotonic()))
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a bad option (one line already written, status 2)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return args.handler(args)
    except BrokenPipeError:  # the reader of stdout went away (`siad-sim bag info BAG | head -1`)
        _silence_stdout()
        return 0
    except ConfigurationError as exc:
        sys.stderr.write(f"siad-sim {args.command}: error: {one_line(exc)}\n")
        return 2
    except IntegrationError as exc:
        sys.stderr.write(f"siad-sim {args.command}: integration failed: {one_line(exc)}\n")
        return 1
    except SiadSimError as exc:
        sys.stderr.write(f"siad-sim {args.command}: error: {one_line(exc)}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write(f"siad-sim {args.command}: interrupted\n")
        return 130
    except RecursionError:
        sys.stderr.write(f"siad-sim {args.command}: error: input nested too deeply\n")
        return 2
    except OSError as exc:  # a file operation no check foresaw: one line naming the file
        where = f"{exc.filename}: " if exc.filename is not None else ""
        reason = exc.strerror or type(exc).__name__
        bad_input = exc.errno in BAD_PATH_ERRNOS
        sys.stderr.write(
            one_line(
                f"siad-sim {args.command}: error: {where}{reason}"
                + ("; accepted is a path that exists and can be used" if bad_input else "")
            )
            + "\n"
        )
        return 2 if bad_input else 1
    except MemoryError:
        sys.stderr.write(f"siad-sim {args.command}: error: out of memory\n")
        return 1
    except Exception as exc:  # last resort: one line, never a traceback unless debugging
        if os.environ.get("SIAD_SIM_DEBUG"):
            raise
        sys.stderr.write(
            f"siad-sim {args.command}: internal error: {type(exc).__name__}: {one_line(exc)} "
            "(set SIAD_SIM_DEBUG=1 for a traceback)\n"
        )
        return 1


def _silence_stdout() -> None:
    """Later writes (and the flush at exit) go to /dev/null instead of failing again."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is not a file (captured)
        pass

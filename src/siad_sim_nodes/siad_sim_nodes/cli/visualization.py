"""`siad-sim replay`: the Rerun commands of the command line.

cli adds them with `add_commands(subparsers)`. Bad input (a missing path, a folder that is not
a bag, a truncated MCAP, a bag of another project, a busy port) raises
ConfigurationError/UsageError, which cli.main prints as one line with exit status 2.

`siad-sim replay BAG` makes the recording of one run; `siad-sim replay RUN_A RUN_B ...` overlays
several in one recording (visualization/overlay.py).
"""

from __future__ import annotations

import argparse

from .args import port as _port


def _limit(text: str) -> float:
    import math

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value < 90.0):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not accepted; accepted is a number of degrees in (0, 90)"
        )
    return value


def add_commands(subparsers) -> None:
    """Add `replay` to the `siad-sim` sub-parsers (parser_class is cli.OneLineParser)."""
    from ..visualization.replay import DEFAULT_GRPC_PORT, DEFAULT_WEB_PORT

    replay = subparsers.add_parser(
        "replay",
        help="turn recordings (rosbag2 folder, .mcap or run folder) into a Rerun recording",
        description=(
            "Turn a siad-sim recording into a Rerun recording on the sim_time timeline: alpha "
            "against Mach with the limit, envelope, commands and M_alpha=10, alpha against time, "
            "sensed vs true alpha and Mach, dynamic pressure, C_mq, C_m_alpha, inflation fraction "
            "and the deploy events, with the default blueprint. Several recordings are overlaid "
            "in one recording, each under /runs/<name> in its own colour, with their differences. "
            "Without --rrd and without a viewer option it writes BAG.rrd next to BAG (several: "
            "overlay.rrd next to the first run)."
        ),
    )
    replay.add_argument(
        "bags",
        nargs="+",
        metavar="BAG",
        help="rosbag2 folder (metadata.yaml + .mcap), .mcap file or run folder; several: an overlay",
    )
    replay.add_argument("--rrd", metavar="OUT.rrd", help="write the Rerun recording to this file")
    viewer = replay.add_mutually_exclusive_group()
    viewer.add_argument("--spawn", action="store_true", help="send it to a newly spawned native Rerun viewer")
    viewer.add_argument(
        "--connect",
        metavar="ADDR",
        help="send it to a running viewer: PORT, HOST:PORT or rerun+http://HOST:PORT/proxy",
    )
    viewer.add_argument(
        "--web", action="store_true", help="serve it to the Rerun web viewer on 127.0.0.1 until Ctrl-C"
    )
    replay.add_argument(
        "--web-port",
        type=_port,
        default=DEFAULT_WEB_PORT,
        metavar="PORT",
        help=f"HTTP port of the web viewer (--web; default {DEFAULT_WEB_PORT})",
    )
    replay.add_argument(
        "--grpc-port",
        type=_port,
        default=DEFAULT_GRPC_PORT,
        metavar="PORT",
        help=f"gRPC port the web viewer reads the recording from (--web; default {DEFAULT_GRPC_PORT})",
    )
    replay.add_argument(
        "--alpha-limit",
        type=_limit,
        default=None,
        metavar="DEG",
        help="alpha limit drawn as +-DEG (default: the bag's custom_data alpha_limit_deg, else 10)",
    )
    replay.set_defaults(handler=cmd_replay)


def default_rrd_path(bag: str):
    """BAG.rrd next to BAG (bag folder runs/x/bag -> runs/x/bag.rrd; file a.mcap -> a.rrd)."""
    from pathlib import Path

    path = Path(bag)
    return path.with_suffix(".rrd") if path.suffix == ".mcap" else path.parent / f"{path.name}.rrd"


def default_overlay_path(first: str):
    """overlay.rrd next to the first run (runs/a/bag or runs/a -> runs/overlay.rrd)."""
    from pathlib import Path

    path = Path(first)
    run = path.parent if path.name == "bag" or path.suffix == ".mcap" else path
    return run.parent / "overlay.rrd"


def cmd_replay(args) -> int:
    from pathlib import Path

    from ..visualization.replay import replay_bags

    rrd = args.rrd
    if rrd is None and not (args.spawn or args.connect or args.web):
        if all(Path(b).exists() for b in args.bags):  # a missing BAG is reported by replay_bags
            rrd = (
                default_rrd_path(args.bags[0]) if len(args.bags) == 1 else default_overlay_path(args.bags[0])
            )

    if rrd is not None:
        from .args import check_output_file

        check_output_file(rrd, "--rrd", args.bags)

    def serving(url):
        print(f"siad-sim replay: web viewer at {url} (serving on 127.0.0.1; Ctrl-C to stop)", flush=True)

    result = replay_bags(
        args.bags,
        rrd_path=rrd,
        spawn=args.spawn,
        connect=args.connect,
        web=args.web,
        web_port=args.web_port,
        grpc_port=args.grpc_port,
        alpha_limit_deg=args.alpha_limit,
        on_serving=serving,
    )
    where = []
    if result.rrd is not None:
        where.append(f"wrote {result.rrd}")
    if args.spawn:
        where.append("sent to a spawned viewer")
    if args.connect:
        where.append(f"sent to {args.connect}")
    if args.web:
        where.append("served to the web viewer (stopped)")
    runs = (
        f"{result.bag}"
        if len(result.bags) <= 1
        else f"{len(result.bags)} runs ({', '.join(map(str, result.bags))})"
    )
    print(
        f"siad-sim replay: {result.alpha_samples} alpha samples from {runs}; " + ", ".join(where), flush=True
    )
    return 0

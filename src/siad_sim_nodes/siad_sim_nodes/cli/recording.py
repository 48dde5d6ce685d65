"""The recording commands of `siad-sim`: bag info, bag repair, play, compare.

`add_recording_commands(sub)` adds them to the sub-parsers of `siad-sim` (cli.build_parser).
Handlers return the exit status; bad input raises UsageError or a ConfigurationError
(BagError), which cli.main prints as one line with exit status 2.

- `siad-sim bag info BAG [--json]`: topics, types, counts, QoS, sim-time span of a recording.
- `siad-sim bag repair BAG`: rebuild the MCAP summary and metadata.yaml after a killed recorder
  (originals kept as *.orig).
- `siad-sim play BAG [--topics T,...] [--rate X] [--wait S]`: republish onto ROS with sim time.
- `siad-sim compare RUN_A RUN_B [--json] [--rerun OUT.rrd]`: differences in events and alpha
  history; exit 0 when equal within tolerance, 1 when not. --rerun also writes both runs
  overlaid in one Rerun recording, with these differences in its text panel.
"""

from __future__ import annotations

import json
import sys


def add_commands(sub) -> None:
    """Add `bag`, `play` and `compare` to SUB, the sub-parsers action of `siad-sim`."""
    from .args import OneLineParser, finite_float

    bag = sub.add_parser("bag", help="inspect or repair a recording (rosbag2 folder or .mcap)")
    actions = bag.add_subparsers(dest="bag_command", metavar="ACTION", parser_class=OneLineParser)
    actions.required = True
    info = actions.add_parser("info", help="topics, types, counts and sim-time span of a recording")
    info.add_argument("bag", metavar="BAG", help="rosbag2 folder, .mcap file or run folder")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(handler=cmd_bag_info)
    repair = actions.add_parser(
        "repair",
        help="rebuild the MCAP summary and metadata.yaml of a "
        "recording whose recorder was killed (originals kept as *.orig)",
    )
    repair.add_argument("bag", metavar="BAG", help="rosbag2 folder or .mcap file")
    repair.set_defaults(handler=cmd_bag_repair)

    play = sub.add_parser("play", help="publish a recording back onto ROS with its sim time on /clock")
    play.add_argument("bag", metavar="BAG", help="rosbag2 folder, .mcap file or run folder")
    play.add_argument(
        "--topics",
        type=topic_list,
        default=None,
        metavar="T,...",
        help="topics to publish (default: all recorded but /clock and /lockstep/ack)",
    )
    play.add_argument(
        "--rate",
        type=finite_float(0.0, None, "a rate factor"),
        default=1.0,
        metavar="X",
        help="X times real time; 0: as fast as possible (default 1)",
    )
    play.add_argument(
        "--wait",
        type=finite_float(0.0, 3600.0, "a time in s"),
        default=10.0,
        metavar="S",
        help="wait up to S wall seconds for subscribers (default 10)",
    )
    play.set_defaults(handler=cmd_play)

    compare = sub.add_parser(
        "compare",
        help="differences of two runs in events and alpha history; exit 0 when equal within tolerance",
    )
    compare.add_argument("run_a", metavar="RUN_A", help="recording or run folder")
    compare.add_argument("run_b", metavar="RUN_B", help="recording or run folder")
    compare.add_argument("--json", action="store_true", help="print one JSON object")
    compare.add_argument(
        "--rerun",
        metavar="OUT.rrd",
        default=None,
        help="also write both runs overlaid in one Rerun recording, with these differences",
    )
    compare.set_defaults(handler=cmd_compare)


def topic_list(text: str) -> list[str]:
    """argparse type: a comma-separated list of topic names."""
    import argparse

    names = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not n.startswith("/") for n in names):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not accepted; accepted is a comma-separated list of topics, e.g. "
            "/attitude/pitch,/vehicle/events"
        )
    return names


def _seconds(ns: int) -> float:
    return ns / 1e9


def _qos_summary(profiles: list[dict]) -> str:
    if not profiles:
        return "-"
    return ",".join(sorted({f"{p.get('reliability')}/{p.get('durability')}" for p in profiles}))


def cmd_bag_info(args) -> int:
    from ..recording.bag import open_bag

    reader = open_bag(args.bag)
    summary = {
        "bag": str(reader.path),
        "files": [str(f) for f in reader.files],
        "metadata_version": reader.metadata["version"] if reader.metadata else None,
        "message_count": reader.message_count,
        "chunk_count": reader.chunk_count,
        "start_sim_time_s": _seconds(reader.start_ns),
        "end_sim_time_s": _seconds(reader.end_ns),
        "topics": [
            {
                "name": t.name,
                "type": t.type,
                "message_count": t.message_count,
                "type_description_hash": t.type_description_hash,
                "offered_qos_profiles": t.offered_qos_profiles,
            }
            for t in reader.topics.values()
        ],
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    version = summary["metadata_version"]
    print(f"bag:       {reader.path}" + (f" (rosbag2 metadata v{version})" if version else " (bare MCAP)"))
    print(f"files:     {', '.join(f.name for f in reader.files)} ({reader.chunk_count} zstd chunks)")
    print(f"sim time:  {summary['start_sim_time_s']:.3f} .. {summary['end_sim_time_s']:.3f} s")
    print(f"messages:  {reader.message_count}")
    width = max((len(t.name) for t in reader.topics.values()), default=0)
    type_width = max((len(t.type) for t in reader.topics.values()), default=0)
    for t in reader.topics.values():
        print(
            f"  {t.name:<{width}}  {t.type:<{type_width}}  {t.message_count:>8}  "
            f"{_qos_summary(t.offered_qos_profiles)}"
        )
    return 0


def cmd_bag_repair(args) -> int:
    from ..recording.bag import repair_bag

    report = repair_bag(args.bag)
    print(f"siad-sim bag repair: {report.bag}: " + ("repaired" if report.changed else "nothing to repair"))
    for line in report.lines():
        print(f"  {line}")
    return 0


def cmd_play(args) -> int:
    from ..errors import UsageError
    from ..recording.bag import open_bag
    from ..recording.play import check_definitions, choose_topics, play

    reader = open_bag(args.bag)
    try:
        chosen = choose_topics(reader, args.topics)
    except ValueError as exc:
        raise UsageError(f"--topics: {exc}") from None
    if not chosen:
        raise UsageError(f"{reader.path}: no recorded topic to play")
    check_definitions(reader, chosen)
    report = play(reader, chosen, args.rate, args.wait)
    for topic in report.unmatched:
        sys.stderr.write(
            f"siad-sim play: warning: {topic} had no subscriber after {args.wait:g} s; played anyway\n"
        )
    for topic in report.unacknowledged:
        sys.stderr.write(
            f"siad-sim play: warning: {topic}: not every subscriber acknowledged the last messages\n"
        )
    span = ""
    if report.first_ns is not None:
        span = f", sim time {_seconds(report.first_ns):.3f} .. {_seconds(report.last_ns):.3f} s"
    rate = "as fast as possible" if args.rate == 0.0 else f"at {args.rate:g}x"
    print(
        f"siad-sim play: {sum(report.counts.values())} messages on {len(report.counts)} topics "
        f"and {report.clock_ticks} /clock ticks {rate}{span}"
    )
    return 0


def cmd_compare(args) -> int:
    from ..recording.compare import compare_runs

    if args.rerun is not None:
        from ..visualization.replay import check_rrd_output

        check_rrd_output(args.rerun, "--rerun")
    result = compare_runs(args.run_a, args.run_b)
    if args.rerun is not None:
        from ..visualization.replay import replay_bags

        replay_bags([args.run_a, args.run_b], rrd_path=args.rerun, notes=result.lines())
    if args.json:
        print(json.dumps(result.as_dict(), allow_nan=False))
    else:
        print("\n".join(result.lines()))
    return 0 if result.equal else 1

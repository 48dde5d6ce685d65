"""The recording commands of `siad-sim`: bag info, bag repair, play, compare.

`add_commands(sub)` adds them to the sub-parsers of `siad-sim` (cli.build_parser). Handlers
return the exit status; bad input raises UsageError or a ConfigurationError (BagError), which
cli.main prints as one line with exit status 2.

- `siad-sim bag info BAG [--verify] [--json]`: topics, types, counts, QoS, sim-time span of a
  recording; --verify also reads every chunk (CRC, decompression) and exits 2 naming the byte
  offset of the first damaged one.
- `siad-sim bag repair BAG`: rebuild a killed or damaged recording around its damaged chunks
  (originals kept as *.orig).
- `siad-sim play BAG [--topics T,...] [--rate X] [--wait S] [--ros-domain ID]`: republish onto
  ROS with sim time, in a domain it holds the lock of (graph.domains), so never into a running
  siad-sim run; works from .venv/bin/siad-sim (it re-executes itself in the ROS environment).
- `siad-sim compare RUN_A RUN_B [--json] [--rerun OUT.rrd]`: differences in events and alpha
  history; exit 0 when equal within tolerance, 1 when not. --rerun also writes both runs
  overlaid in one Rerun recording, with these differences in its text panel.

play and compare verify every chunk before they start. Output into a pipe that closes early
(`bag info BAG | head -1`) ends quietly with the command's own exit status.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys


def add_commands(sub) -> None:
    """Add `bag`, `play` and `compare` to SUB, the sub-parsers action of `siad-sim`."""
    from .args import OneLineParser, finite_float, int_in_range

    bag = sub.add_parser("bag", help="inspect or repair a recording (rosbag2 folder or .mcap)")
    actions = bag.add_subparsers(dest="bag_command", metavar="ACTION", parser_class=OneLineParser)
    actions.required = True
    info = actions.add_parser("info", help="topics, types, counts and sim-time span of a recording")
    info.add_argument("bag", metavar="BAG", help="rosbag2 folder, .mcap file or run folder")
    info.add_argument(
        "--verify",
        action="store_true",
        help="also read every chunk (CRC and decompression); exit 2 at the first damaged one",
    )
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
    play.add_argument(
        "--ros-domain",
        type=int_in_range(0, 232),
        default=None,
        metavar="ID",
        help="ROS domain to publish in (default: $ROS_DOMAIN_ID, else 0); refused while a "
        "siad-sim run holds it",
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


@contextlib.contextmanager
def _stdout_may_close():
    """Ends output quietly when the reader of stdout went away (`siad-sim bag info BAG | head -1`)."""
    try:
        yield
        sys.stdout.flush()
    except BrokenPipeError:
        try:  # later writes, and the flush at exit, go nowhere instead of failing again
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a file (captured)
            pass


def cmd_bag_info(args) -> int:
    from ..recording import open_bag

    reader = open_bag(args.bag)
    verified = reader.verify() if args.verify else None
    summary = {
        "bag": str(reader.path),
        "files": [str(f) for f in reader.files],
        "metadata_version": reader.metadata["version"] if reader.metadata else None,
        "message_count": reader.message_count,
        "chunk_count": reader.chunk_count,
        "verified": verified is not None,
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
    with _stdout_may_close():
        if args.json:
            print(json.dumps(summary))
            return 0
        version = summary["metadata_version"]
        print(
            f"bag:       {reader.path}" + (f" (rosbag2 metadata v{version})" if version else " (bare MCAP)")
        )
        print(f"files:     {', '.join(f.name for f in reader.files)} ({reader.chunk_count} chunks)")
        if verified is None:
            print("chunks:    not read (--verify reads and checks every chunk)")
        else:
            chunks = sum(v.chunks for v in verified)
            crcs = sum(v.chunk_crcs_checked for v in verified)
            checked = ["decompression", f"{sum(v.messages for v in verified)} messages"]
            if all(v.data_section_crc_checked for v in verified):
                checked.insert(0, "the data section CRC")
            if crcs:
                checked.insert(0, "CRCs" if crcs == chunks else f"CRCs of {crcs} of them")
            missing = "" if crcs else " (the writer recorded no CRCs)"
            print(f"chunks:    all {chunks} read: {', '.join(checked)} intact{missing}")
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
    from ..recording import repair_bag

    report = repair_bag(args.bag)
    with _stdout_may_close():
        print(
            f"siad-sim bag repair: {report.bag}: " + ("repaired" if report.changed else "nothing to repair")
        )
        for line in report.lines():
            print(f"  {line}")
    return 0


def _play_domain(args) -> int:
    """--ros-domain, else $ROS_DOMAIN_ID, else 0 (ROS 2's default)."""
    from ..errors import UsageError

    if args.ros_domain is not None:
        return args.ros_domain
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    if not text.isdigit() or not 0 <= int(text) <= 232:
        raise UsageError(f"ROS_DOMAIN_ID={text!r} is not accepted; accepted is an integer in [0, 232]")
    return int(text)


def _play_argv(args) -> list[str]:
    """The command line of this `play`, for re-executing it in the ROS environment (which
    keeps ROS_DOMAIN_ID)."""
    argv = ["play", str(args.bag), "--rate", repr(args.rate), "--wait", repr(args.wait)]
    if args.topics is not None:
        argv += ["--topics", ",".join(args.topics)]
    if args.ros_domain is not None:
        argv += ["--ros-domain", str(args.ros_domain)]
    return argv


def cmd_play(args) -> int:
    from ..errors import ConfigurationError, SiadSimError, UsageError
    from ..graph.domains import DomainLock
    from ..graph.rosenv import ensure_ros_environment
    from ..recording import open_bag
    from ..recording.play import check_definitions, choose_topics, play

    reader = open_bag(args.bag, verify=True)
    try:
        chosen = choose_topics(reader, args.topics)
    except ValueError as exc:
        raise UsageError(f"--topics: {exc}") from None
    if not chosen:
        raise UsageError(f"{reader.path}: no recorded topic to play")
    domain = _play_domain(args)
    try:
        ensure_ros_environment(_play_argv(args))
    except RuntimeError as exc:  # ros_ws not built
        raise SiadSimError(str(exc)) from None
    try:
        lock = DomainLock(domain)
    except ConfigurationError as exc:
        given = (
            "--ros-domain" if args.ros_domain is not None else "ROS_DOMAIN_ID (the default of --ros-domain)"
        )
        raise UsageError(
            f"{given} {domain}: a siad-sim run holds this domain; accepted is a free domain id"
        ) from exc
    try:
        check_definitions(reader, chosen)
        report = play(reader, chosen, args.rate, args.wait, domain_id=lock.domain)
    finally:
        lock.release()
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
    with _stdout_may_close():
        print(
            f"siad-sim play: {sum(report.counts.values())} messages on {len(report.counts)} topics "
            f"and {report.clock_ticks} /clock ticks {rate} in ROS domain {lock.domain}{span}"
        )
    return 0


def cmd_compare(args) -> int:
    from ..recording.compare import compare_runs

    if args.rerun is not None:
        from ..visualization.replay import check_rrd_output
        from .args import check_output_file

        check_output_file(args.rerun, "--rerun", (args.run_a, args.run_b))
        check_rrd_output(args.rerun, "--rerun")
    result = compare_runs(args.run_a, args.run_b)
    if args.rerun is not None:
        from ..visualization.replay import replay_bags

        replay_bags([args.run_a, args.run_b], rrd_path=args.rerun, notes=result.lines())
    with _stdout_may_close():
        if args.json:
            print(json.dumps(result.as_dict(), allow_nan=False))
        else:
            print("\n".join(result.lines()))
    return 0 if result.equal else 1

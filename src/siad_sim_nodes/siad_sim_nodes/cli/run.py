"""`siad-sim run`: one flight through the ROS 2 graph, or the deploy logic on a recorded stream."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from ..errors import RecordingError, SiadSimError, UsageError
from .args import add_run_settings, add_scenario_options, int_in_range, run_settings, scenario_overrides


def recorded_params_file(bag_path) -> Path:
    """The params.yaml of the run that made the recording at BAG_PATH (next to the bag)."""
    bag = Path(bag_path)
    for candidate in (bag.parent / "params.yaml", bag / "params.yaml"):
        if candidate.is_file():
            return candidate
    raise UsageError(
        f"--replay-sensors {bag_path}: no params.yaml of the recorded run next to "
        "it; accepted is the bag of a `siad-sim run` folder, or give a SCENARIO"
    )


def replay_differences(recorded_bag, replay_out):
    """Differences between the recorded deploy commands and the replayed deploy logic's."""
    from ..recording import open_bag

    bag = open_bag(recorded_bag)
    names = {1: "SIAD_DEPLOY", 2: "PARACHUTE_DEPLOY"}
    recorded = [bag.decode(m) for m in bag.messages([topics_module().DEPLOY_COMMAND])]
    recorded = [
        {
            "command": names.get(c.command, str(c.command)),
            "step": int(c.step),
            "sim_time": float(c.sim_time),
            "reason": c.reason,
        }
        for c in recorded
    ]
    stats = json.loads((replay_out / "stats" / "deploy_logic.json").read_text())
    replayed = [
        {
            "command": c["command"],
            "step": int(c["step"]),
            "sim_time": float(c["sim_time"]),
            "reason": c["reason"],
        }
        for c in stats["commands"]
    ]
    differences = []
    for kind in ("SIAD_DEPLOY", "PARACHUTE_DEPLOY"):
        a = next((c for c in recorded if c["command"] == kind), None)
        b = next((c for c in replayed if c["command"] == kind), None)
        if a is None and b is None:
            continue
        if a is None or b is None or a["step"] != b["step"] or a["reason"] != b["reason"]:
            differences.append({"command": kind, "recorded": a, "replayed": b})
    return recorded, replayed, differences


def topics_module():
    from ..interface import topics

    return topics


def cmd_run(args) -> int:
    from ..config.scenario import apply_overrides_to_spec, load_run_spec, recorded_run_spec

    overrides = scenario_overrides(args)
    if args.replay_sensors:
        from ..recording import open_bag

        # a clear exit-2 error for a bad or damaged recording, before anything starts
        open_bag(args.replay_sensors, verify=True)
        if args.scenario:
            spec = load_run_spec(args.scenario, overrides)
        else:
            spec = apply_overrides_to_spec(
                recorded_run_spec(recorded_params_file(args.replay_sensors)), overrides
            )
    else:
        spec = load_run_spec(args.scenario, overrides)
    from ..graph.rosenv import ensure_ros_environment

    ensure_ros_environment(sys.argv[1:])
    from ..graph.orchestrator import Run, RunOptions

    out = Path(args.out) if args.out else Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    options = RunOptions(
        out_dir=out,
        process_per_node=args.process_per_node,
        rerun=args.rerun,
        write_rrd=not args.no_rrd,
        settings=run_settings(args),
        started=float(os.environ.get("SIAD_SIM_T0", time.monotonic())),
        quiet=args.json,
        ros_domain=args.ros_domain,
        replay_sensors=args.replay_sensors,
    )
    if not args.json:
        mode = "process per node" if args.process_per_node else "composed"
        print(
            f"siad-sim run: SIAD {spec.case.siad or 'none'}, {1 / spec.case.dt:g} Hz, {mode}, "
            f"recording to {out}"
        )
    from ..graph.orchestrator import write_summary

    summary = Run(spec, options).execute()
    if args.replay_sensors and summary["status"] == "ok":
        recorded, replayed, differences = replay_differences(args.replay_sensors, out)
        summary["replay"] = {
            "recorded_commands": recorded,
            "replayed_commands": replayed,
            "differences": differences,
        }
        write_summary(out, summary)
        if not args.json:
            print_replay(summary["replay"])
        if args.json:
            print(json.dumps(summary))
        return 0 if not differences else 1
    summary["rrd"] = summary["rrd_error"] = None
    if options.write_rrd and summary["recording_error"] is None and summary["steps"] > 0:
        try:
            summary["rrd"] = write_run_rrd(out)
        except SiadSimError as exc:  # a bad bag, a full disk: the summary says so, exit status 1
            summary["rrd_error"] = str(exc)
        write_summary(out, summary)
    if args.json:
        print(json.dumps(summary))
    else:
        print_run_summary(summary)
    if summary["status"] == "interrupted":
        return 130
    if summary["rrd_error"] is not None:
        sys.stderr.write(f"siad-sim run: error: run.rrd: {summary['rrd_error']}\n")
        return 1
    return 0 if summary["status"] == "ok" else 1


def print_replay(replay):
    for c in replay["replayed_commands"]:
        print(f"  replayed {c['command']:<17} step {c['step']:6d}  t = {c['sim_time']:7.2f} s  {c['reason']}")
    if not replay["differences"]:
        print(f"  the deploy logic reproduced all {len(replay['recorded_commands'])} recorded commands")
    for d in replay["differences"]:
        rec, rep = d["recorded"], d["replayed"]

        def describe(c):
            if c is None:
                return "none"
            return f"step {c['step']} (t = {c['sim_time']:.2f} s): {c['reason']}"

        print(f"  DIFFERENCE {d['command']}: recorded {describe(rec)}; replayed {describe(rep)}")


def write_run_rrd(out):
    """DIR/run.rrd, written to a temporary file and renamed: never a truncated .rrd."""
    import os

    from ..visualization.replay import replay_bag

    path = out / "run.rrd"
    tmp = out / ".run.rrd.tmp"
    try:
        replay_bag(out / "bag", rrd_path=tmp)
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise RecordingError(f"{path}: the Rerun recording came out empty")
        os.replace(tmp, path)
    except OSError as exc:
        raise RecordingError(f"{path}: cannot write ({exc.strerror or type(exc).__name__})") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return str(path)


def print_run_summary(summary):
    if summary["status"] != "ok":
        print(f"  run {summary['status']}: {summary['fault']}")
    m = summary["mach_alpha_10"]
    print(f"  M_alpha=10: {'never' if m is None else f'{m:.3f}'}")
    rtf = summary["real_time_factor"]
    if rtf:
        print(
            f"  {summary['sim_time_s']:.2f} s of flight in {summary['wall_time_s']:.2f} s "
            f"(real-time factor {rtf:.1f}), {sum(summary['messages'].values())} messages, "
            f"recording {'complete' if summary['recording_complete'] else 'INCOMPLETE'}"
        )
    print(f"  summary: {summary['bag'].rsplit('/', 1)[0]}/summary.json")


def add_commands(sub) -> None:
    """Add `run` to the sub-parsers of `siad-sim`."""
    run = sub.add_parser("run", help="fly one run through the ROS 2 node graph (the main job)")
    run.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO.yaml",
        help="scenario file (default: the nominal isotensoid mission)",
    )
    run.add_argument("--out", metavar="DIR", help="run folder (default runs/<timestamp>)")
    run.add_argument(
        "--process-per-node",
        action="store_true",
        help="run every node in its own process (default: simulation nodes composed)",
    )
    run.add_argument(
        "--rerun",
        nargs="?",
        const="spawn",
        default=None,
        metavar="ADDR",
        help="stream live to a Rerun viewer: spawn one, or connect to ADDR",
    )
    run.add_argument("--no-rrd", action="store_true", help="do not write run.rrd after the run")
    run.add_argument(
        "--ros-domain",
        type=int_in_range(0, 232),
        default=None,
        metavar="ID",
        help="ROS domain of the run (default: a free one in 50-101)",
    )
    run.add_argument(
        "--replay-sensors",
        metavar="BAG",
        default=None,
        help="run only the deploy logic, open loop, on BAG's recorded air data, and "
        "report differences from its recorded commands (exit 1 if any)",
    )
    run.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_scenario_options(run)
    add_run_settings(run)
    run.set_defaults(handler=cmd_run)

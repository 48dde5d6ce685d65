"""`siad-sim run`: one flight through the ROS 2 graph, or the deploy logic on a recorded stream."""

from __future__ import annotations

import json
import os
import sys
import time

from ..errors import ConfigurationError, UsageError
from .args import SIAD_CHOICES, finite_float, int_in_range


def load_run_spec(scenario_path, siad=None, rate=None):
    """The RunSpec of `siad-sim run`: scenario file (or the nominal default) plus flag overrides.

    Everything is validated here, before any process starts; errors name the file and the key.
    """
    from ..config.scenario import default_scenario, load_scenario, scenario_from_dict

    where = scenario_path or "the default scenario"
    try:
        if scenario_path:
            if not os.path.isfile(scenario_path):
                raise UsageError(f"scenario {scenario_path}: no such file; accepted is a YAML file")
            scenario = load_scenario(scenario_path)
        else:
            scenario = default_scenario()
        spec = scenario.nominal()
        if siad is not None or rate is not None:
            data = spec.to_scenario()
            if siad is not None:
                data["siad"]["type"] = siad or "none"
            if rate is not None:
                data["rates"]["physics_hz"] = rate
            spec = scenario_from_dict(data, name=scenario.name).nominal()
    except ConfigurationError as exc:
        raise UsageError(f"{where}: {exc}") from None
    return spec


def recorded_run_spec(bag_path):
    """The RunSpec of the run that made a recording (its params.yaml, next to the bag)."""
    from pathlib import Path

    import yaml

    from ..config.scenario import scenario_from_dict

    bag = Path(bag_path)
    candidates = [bag.parent / "params.yaml", bag / "params.yaml"]
    params_file = next((p for p in candidates if p.is_file()), None)
    if params_file is None:
        raise UsageError(
            f"--replay-sensors {bag_path}: no params.yaml of the recorded run next to "
            "it; accepted is the bag of a `siad-sim run` folder, or give a SCENARIO"
        )
    params = yaml.safe_load(params_file.read_text())
    logic = dict(params["siad_deploy_logic"]["ros__parameters"])
    rate = logic.pop("rate_hz")
    for key in ("expected_subscribers", "stats_file", "use_sim_time"):
        logic.pop(key, None)
    logic_rate = logic.pop("logic_rate_hz")
    try:
        return scenario_from_dict(
            {"rates": {"physics_hz": rate, "deploy_logic_hz": logic_rate}, "deploy_logic": logic},
            name="replay",
        ).nominal()
    except ConfigurationError as exc:
        raise UsageError(f"{params_file}: {exc}") from None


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
    from pathlib import Path

    if args.replay_sensors:
        from ..recording import open_bag

        # a clear exit-2 error for a bad or damaged recording, before anything starts
        open_bag(args.replay_sensors, verify=True)
        spec = load_run_spec(args.scenario) if args.scenario else recorded_run_spec(args.replay_sensors)
    else:
        spec = load_run_spec(args.scenario, None if args.siad is None else SIAD_CHOICES[args.siad], args.rate)
    from ..graph.rosenv import ensure_ros_environment

    ensure_ros_environment(sys.argv[1:])
    from ..graph.orchestrator import Run, RunOptions

    out = Path(args.out) if args.out else Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    options = RunOptions(
        out_dir=out,
        process_per_node=args.process_per_node,
        rerun=args.rerun,
        write_rrd=not args.no_rrd,
        ack_timeout_s=args.ack_timeout,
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
    summary = Run(spec, options).execute()
    if args.replay_sensors and summary["status"] == "ok":
        recorded, replayed, differences = replay_differences(args.replay_sensors, out)
        summary["replay"] = {
            "recorded_commands": recorded,
            "replayed_commands": replayed,
            "differences": differences,
        }
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        if not args.json:
            print_replay(summary["replay"])
        if args.json:
            print(json.dumps(summary))
        return 0 if not differences else 1
    if options.write_rrd and summary["recording_error"] is None and summary["steps"] > 0:
        try:
            summary["rrd"] = write_run_rrd(out)
        except ConfigurationError as exc:
            summary["rrd_error"] = str(exc)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary))
    else:
        print_run_summary(summary)
    if summary["status"] == "interrupted":
        return 130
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
    try:
        from ..visualization.replay import replay_bag
    except ImportError:
        return None
    path = out / "run.rrd"
    replay_bag(out / "bag", rrd_path=path)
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
        "--siad",
        choices=list(SIAD_CHOICES),
        default=None,
        help="override the scenario's SIAD: iso, tc or none",
    )
    run.add_argument(
        "--rate",
        type=finite_float(10.0, 1000.0),
        default=None,
        metavar="HZ",
        help="physics exchange rate (default 100 Hz)",
    )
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
        "--ack-timeout",
        type=finite_float(0.1, 600.0),
        default=2.0,
        metavar="S",
        help="stop the run when a node has not answered for S s of wall time (default 2)",
    )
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
    run.set_defaults(handler=cmd_run)

"""`siad-sim bench graph`: real-time factor of the nominal run in both process modes, and the
next run on a graph kept up (what `campaign --graph` does between runs).

A benchmark: it measures and prints, it asserts nothing. For each mode it runs
the default scenario (`siad-sim run` with no scenario: nominal isotensoid,
100 Hz physics, 20 Hz deploy logic) and breaks the wall time per step into the
time each node spends in its callbacks (message handling, physics, publishing)
and the rest (DDS transport, executor wake-ups, waiting at the barrier).
The third mode, "composed, reset graph", flies the same run on one composed graph that a
warm-up run started and every run parks (orchestrator.GraphSession): its start is the reset of
the parked graph to step 0, its stop the park (the bag finished, the nodes gone).
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
from pathlib import Path

NODES = ("clock", "trajectory", "aero", "attitude", "sensors", "deploy_logic")


MODES = ("composed", "process-per-node", "composed, reset graph")
GOALS = {"composed": 10.0, "process-per-node": 5.0, "composed, reset graph": 10.0}  # issue 11's


def _median(values):
    """The median of the values that are not None (None if there are none)."""
    known = [v for v in values if v is not None]
    return statistics.median(known) if known else None


def bench_graph(args) -> int:
    """Runs the modes interleaved (composed, process per node, composed, ...) so that a load
    that drifts during the benchmark falls on both; reports medians and the spread."""
    import os

    from ..config.scenario import default_scenario
    from .orchestrator import GraphSession, Run, RunOptions
    from .rosenv import ensure_ros_environment

    ensure_ros_environment(sys.argv[1:])
    spec = default_scenario().nominal()
    runs: dict = {mode: [] for mode in MODES}
    load_before = os.getloadavg()
    session = GraphSession()
    try:
        with tempfile.TemporaryDirectory(prefix="siad-bench-") as tmp:
            for i in range(-1, max(1, args.runs)):
                for mode in MODES if i >= 0 else MODES[-1:]:  # i = -1: the warm-up run of the graph
                    options = RunOptions(
                        out_dir=Path(tmp) / f"{MODES.index(mode)}-{i}",
                        quiet=True,
                        process_per_node=mode == "process-per-node",
                        write_rrd=False,
                        session=session if mode == "composed, reset graph" else None,
                    )
                    summary = Run(spec, options).execute()
                    if summary["status"] != "ok":
                        sys.stderr.write(f"siad-sim bench graph: {mode} run failed: {summary['fault']}\n")
                        return 1
                    if i >= 0:
                        runs[mode].append(summary)
    finally:
        session.close()
    load_after = os.getloadavg()
    results: dict = {
        "runs_per_mode": max(1, args.runs),
        "load_average_before": list(load_before),
        "load_average_after": list(load_after),
        "modes": {},
    }
    for mode, summaries in runs.items():
        steps = summaries[0]["steps"]
        rtf = [s["real_time_factor"] for s in summaries]
        busy = {n: _median([(s["node_busy_s"].get(n) or 0.0) for s in summaries]) for n in NODES}
        results["modes"][mode] = {
            "real_time_factor_median": _median(rtf),
            "real_time_factor_min": min(rtf),
            "real_time_factor_max": max(rtf),
            "goal_real_time_factor": GOALS[mode],
            "sim_time_s": summaries[0]["sim_time_s"],
            "steps": steps,
            "wall_per_step_us_median": _median([s["wall_time_s"] / steps * 1e6 for s in summaries]),
            "callback_us_per_step_median": {n: busy[n] / steps * 1e6 for n in NODES},
            "messages_per_step": sum(summaries[0]["messages"].values()) / steps,
            "processes": len(summaries[0]["processes"]),
            # start: from the orchestrator's start (processes not yet spawned) to step 0
            "start_to_step0_s_median": _median([s["timing"]["to_step0_s"] for s in summaries]),
            "last_step_to_exit_s_median": _median([s["timing"]["shutdown_s"] for s in summaries]),
            "total_wall_s_median": _median([s["total_wall_time_s"] for s in summaries]),
            "all_runs_rtf": rtf,
        }
    if args.json:
        print(json.dumps(results))
        return 0
    n = results["runs_per_mode"]
    print(
        f"siad-sim bench graph: nominal isotensoid run (default scenario), 100 Hz physics, "
        f"{n} run(s) per mode, interleaved; medians"
    )
    print(
        "  load average (1/5/15 min) before "
        + "/".join(f"{x:.2f}" for x in load_before)
        + ", after "
        + "/".join(f"{x:.2f}" for x in load_after)
    )
    for mode, r in results["modes"].items():
        print(
            f"  {mode:21} real-time factor {r['real_time_factor_median']:5.1f} "
            f"(min {r['real_time_factor_min']:.1f}, max {r['real_time_factor_max']:.1f}; goal "
            f"{r['goal_real_time_factor']:g})  {r['sim_time_s']:.1f} s of flight, {r['steps']} steps, "
            f"{r['processes']} processes, {r['messages_per_step']:.1f} messages/step"
        )
        busy = r["callback_us_per_step_median"]
        parts = "  ".join(f"{name} {busy[name]:.0f}" for name in NODES)
        print(f"    per step: wall {r['wall_per_step_us_median']:.0f} us; in callbacks (us): {parts}")
        print(
            f"    start to step 0 {r['start_to_step0_s_median']:.2f} s (goal 2), last step to exit "
            f"{r['last_step_to_exit_s_median']:.2f} s (goal 1), whole run {r['total_wall_s_median']:.2f} s"
        )
    return 0

"""`siad-sim bench graph`: real-time factor of the nominal run in both process modes.

A benchmark: it measures and prints, it asserts nothing. For each mode it runs
the default scenario (`siad-sim run` with no scenario: nominal isotensoid,
100 Hz physics, 20 Hz deploy logic) and breaks the wall time per step into the
time each node spends in its callbacks (message handling, physics, publishing)
and the rest (DDS transport, executor wake-ups, waiting at the barrier).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

NODES = ("clock", "trajectory", "aero", "attitude", "sensors", "deploy_logic")


def bench_graph(args) -> int:
    from ..config.scenario import default_scenario
    from .orchestrator import Run, RunOptions
    from .rosenv import ensure_ros_environment

    ensure_ros_environment(sys.argv[1:])
    spec = default_scenario().nominal()
    results = {}
    with tempfile.TemporaryDirectory(prefix="siad-bench-") as tmp:
        for mode in ("composed", "process-per-node"):
            runs = []
            for i in range(max(1, args.runs)):
                options = RunOptions(
                    out_dir=Path(tmp) / f"{mode}-{i}",
                    quiet=True,
                    process_per_node=mode != "composed",
                    write_rrd=False,
                )
                summary = Run(spec, options).execute()
                if summary["status"] != "ok":
                    sys.stderr.write(f"siad-sim bench graph: {mode} run failed: {summary['fault']}\n")
                    return 1
                runs.append(summary)
            best = max(runs, key=lambda s: s["real_time_factor"])
            steps = best["steps"]
            per_step = {n: (best["node_busy_s"].get(n) or 0.0) / steps * 1e6 for n in NODES}
            results[mode] = {
                "real_time_factor": best["real_time_factor"],
                "sim_time_s": best["sim_time_s"],
                "wall_time_s": best["wall_time_s"],
                "steps": steps,
                "wall_per_step_us": best["wall_time_s"] / steps * 1e6,
                "callback_us_per_step": per_step,
                "messages_per_step": sum(best["messages"].values()) / steps,
                "processes": len(best["processes"]),
                "all_runs_rtf": [s["real_time_factor"] for s in runs],
            }
    if args.json:
        print(json.dumps(results))
        return 0
    print("siad-sim bench graph: nominal isotensoid run (default scenario), 100 Hz physics")
    for mode, r in results.items():
        print(
            f"  {mode:17} real-time factor {r['real_time_factor']:5.1f}  "
            f"({r['sim_time_s']:.1f} s of flight in {r['wall_time_s']:.2f} s, {r['steps']} steps, "
            f"{r['processes']} processes, {r['messages_per_step']:.1f} messages/step)"
        )
        busy = r["callback_us_per_step"]
        parts = "  ".join(f"{n} {busy[n]:.0f}" for n in NODES)
        rest = r["wall_per_step_us"]
        print(f"    per step: wall {rest:.0f} us; in callbacks (us): {parts}")
    return 0

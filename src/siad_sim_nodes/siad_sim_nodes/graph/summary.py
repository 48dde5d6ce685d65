"""DIR/summary.json of a graph run: figure of merit, events, timing and message counts."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..interface import layouts, topics

EVENT_NAMES = {
    1: "SIAD_INFLATION_START",
    2: "SIAD_INFLATED",
    3: "PARACHUTE_DEPLOYED",
    4: "RUN_END",
    5: "ALPHA_LIMIT_EXCEEDED",
}
COMMAND_NAMES = {1: "SIAD_DEPLOY", 2: "PARACHUTE_DEPLOY"}
_PITCH = layouts.PITCH_STATE.reader("stamp.sec", "stamp.nanosec", "alpha")


def pitch_history(bag_dir: Path):
    """(time s, alpha rad) arrays of /attitude/pitch from a recording (CDR layouts.PITCH_STATE)."""
    from ..recording import open_bag

    times, alphas = [], []
    for _message, (sec, nsec, alpha) in open_bag(bag_dir).fields({topics.PITCH: _PITCH}):
        times.append(sec + nsec * 1e-9)
        alphas.append(alpha)
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], np.asarray(alphas)[order]


def _nan_to_none(value):
    return None if value is None or (isinstance(value, float) and not math.isfinite(value)) else value


def build_summary(
    run, stats_dir: Path, bag_dir: Path, published: dict, fault, wall: float, domain: int
) -> dict:
    stats = {}
    for path in sorted(Path(stats_dir).glob("*.json")):
        try:
            stats[path.stem] = json.loads(path.read_text())
        except (OSError, ValueError):
            pass
    clock = stats.get("clock", {})
    run_wall = clock.get("run_wall_s") or None
    last_step = clock.get("last_step", -1)
    sim_time = max(last_step, 0) * run.spec.case.dt
    recorded, recording_error = {}, None
    alpha_t = alpha_v = None
    try:
        from ..recording import open_bag

        bag = open_bag(bag_dir)
        recorded = {t: info.message_count for t, info in bag.topics.items()}
        alpha_t, alpha_v = pitch_history(bag_dir)
    except Exception as exc:  # a faulted run may leave an unfinished bag; report, don't fail
        recording_error = f"{type(exc).__name__}: {exc}"

    def true_alpha_deg(t):
        if alpha_t is None or not len(alpha_t):
            return None
        return float(np.degrees(np.interp(t, alpha_t, alpha_v)))

    events, mach_alpha_10, time_alpha_10 = [], None, None
    for e in sorted(run.events, key=lambda e: (e.sim_time, e.event)):
        if e.event == 5 and mach_alpha_10 is None:
            mach_alpha_10, time_alpha_10 = float(e.true_mach), float(e.sim_time)
        events.append(
            {
                "event": EVENT_NAMES.get(e.event, str(e.event)),
                "detail": e.detail,
                "sim_time_s": float(e.sim_time),
                "step": int(e.step),
                "true_mach": _nan_to_none(float(e.true_mach)),
                "sensed_mach": _nan_to_none(float(e.sensed_mach)),
                "alpha_deg": true_alpha_deg(float(e.sim_time)),
                "sensed_alpha_deg": _nan_to_none(math.degrees(e.alpha)) if e.event in (1, 3) else None,
            }
        )
    status = "ok" if fault is None else ("interrupted" if run.interrupted else "fault")
    counts_match = (
        bool(recorded)
        and bool(published)
        and all(recorded.get(t, 0) == n for t, n in published.items() if t in topics.TYPES)
    )
    return {
        "status": status,
        "fault": fault,
        "siad": run.spec.case.siad or "none",
        "mach_alpha_10": mach_alpha_10,
        "time_alpha_10_s": time_alpha_10,
        "events": events,
        "sim_time_s": sim_time,
        "steps": last_step + 1,
        "wall_time_s": run_wall,
        "total_wall_time_s": wall,
        "real_time_factor": (sim_time / run_wall) if run_wall else None,
        "messages": {t: published[t] for t in sorted(published)},
        "recorded": {t: recorded[t] for t in sorted(recorded)},
        "recording_complete": counts_match,
        "recording_error": recording_error,
        "mode": "process-per-node" if run.options.process_per_node else "composed",
        "processes": [
            {
                "name": c.name,
                "pid": c.process.pid,
                "nodes": [n for n in c.nodes],
                "exit_status": c.process.returncode,
            }
            for c in run.children
        ],
        "node_busy_s": {name: s.get("busy_seconds") for name, s in stats.items()},
        "ros_domain": domain,
        "bag": str(bag_dir),
        "params": str(Path(run.out) / "params.yaml"),
    }

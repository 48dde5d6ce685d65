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
    6: "MODEL_RANGE_EXCEEDED",
    7: "OUTSIDE_MODEL",
    8: "ENVELOPE_LIMIT_EXCEEDED",
}
COMMAND_NAMES = {1: "SIAD_DEPLOY", 2: "PARACHUTE_DEPLOY"}
_PITCH = layouts.PITCH_STATE.reader("stamp.sec", "stamp.nanosec", "alpha")


def as_bag(bag):
    """BAG if it is an open recording, else the recording at that path (recording.open_bag)."""
    from ..recording import open_bag

    return open_bag(bag) if isinstance(bag, (str, Path)) else bag


def pitch_history(bag):
    """(time s, alpha rad) arrays of /attitude/pitch from a recording (a path or an open bag;
    CDR layouts.PITCH_STATE)."""
    times, alphas = [], []
    for _message, (sec, nsec, alpha) in as_bag(bag).fields({topics.PITCH: _PITCH}):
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
        alpha_t, alpha_v = pitch_history(bag)
    except Exception as exc:  # a faulted run may leave an unfinished bag; report, don't fail
        recording_error = f"{type(exc).__name__}: {exc}"

    if alpha_t is not None:
        # alpha is NaN from the step the parachute command reaches the vehicle (outside the
        # pitch model): an event at the command's time takes the last computed alpha, at most
        # one step earlier, rather than NaN
        computed = np.isfinite(alpha_v)
        alpha_t, alpha_v = alpha_t[computed], alpha_v[computed]

    def true_alpha_deg(t):
        if alpha_t is None or not len(alpha_t):
            return None
        return float(np.degrees(np.interp(t, alpha_t, alpha_v)))

    events, first = [], {}  # first: {event code: (true Mach, sim time)}
    for e in sorted(run.events, key=lambda e: (e.sim_time, e.event)):
        first.setdefault(int(e.event), (float(e.true_mach), float(e.sim_time)))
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
    # complete: no topic has fewer messages in the bag than its publishers counted. More is
    # possible and loses nothing: a node killed before it wrote its stats counted nothing.
    counts_match = (
        bool(recorded)
        and bool(published)
        and all(recorded.get(t, 0) >= n for t, n in published.items() if t in topics.TYPES)
    )
    if fault is None and not counts_match:
        # a run whose recording lost messages is not a good run, whatever else went right
        short = [
            f"{t} {recorded.get(t, 0)} of {n}"
            for t, n in sorted(published.items())
            if t in topics.TYPES and recorded.get(t, 0) < n
        ]
        fault = "the recording is incomplete: siad_recorder wrote " + (
            ", ".join(short) if short else "nothing"
        )
        if recording_error:
            fault += f" ({recording_error})"
    status = "ok" if fault is None else ("interrupted" if run.interrupted else "fault")
    return {
        "status": status,
        "fault": fault,
        "siad": run.spec.case.siad or "none",
        "mach_alpha_10": first.get(5, (None, None))[0],
        "time_alpha_10_s": first.get(5, (None, None))[1],
        "mach_alpha_10_envelope": first.get(8, (None, None))[0],
        "time_alpha_10_envelope_s": first.get(8, (None, None))[1],
        "attitude_model": attitude_model(events, alpha_t, alpha_v, stats.get("attitude", {})),
        "model_ranges": stats.get("attitude", {}).get("model_ranges"),
        "model_range_exceeded": [
            e["detail"].split(":")[0] for e in events if e["event"] == "MODEL_RANGE_EXCEEDED"
        ],
        "events": events,
        "sim_time_s": sim_time,
        "steps": last_step + 1,
        "wall_time_s": run_wall,
        "total_wall_time_s": wall,
        "timing": timing(getattr(run, "marks", {})),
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
        "fsw": fsw_summary(run, stats),
        "graph": {
            **getattr(run, "graph", {"sequence": 0, "fresh": True}),
            "parked": run_parked(run),
            "park_problem": getattr(run, "park_problem", None),
        },
        "ros_domain": domain,
        "bag": str(bag_dir),
        "params": str(Path(run.out) / "params.yaml"),
    }


def run_parked(run) -> bool:
    """Whether the graph stayed up after this run, for the next one (a GraphSession's)."""
    session = getattr(run, "session", None)
    return session is not None and session.parked is not None


def fsw_summary(run, stats: dict) -> dict:
    """The software under test, its mode, and what each of its commands took to act.

    latency_steps = effect_step - step: from the step the command says its input came from
    (DeployCommand.step: the tick) to the first step whose coefficients it changed; in lockstep
    that is 1 by construction. arrival_step: the step the aero node was about to compute when
    the command arrived. Pacing (paced mode): the clock's median and worst lateness per step."""
    from ..fsw.loader import fingerprint

    fsw = run.spec.fsw
    clock = stats.get("clock", {})
    commands = []
    for c in stats.get("aero", {}).get("fsw_commands", []):
        effect = c.get("effect_step")
        commands.append(
            {
                "command": c["command"],
                "step": c["step"],
                "arrival_step": c["arrival_step"],
                "effect_step": effect,
                "latency_steps": None if effect is None else effect - c["step"],
                "latency_s": None if effect is None else (effect - c["step"]) * run.spec.case.dt,
            }
        )
    lateness = clock.get("lateness_s")
    return {
        "kind": fsw.kind,
        "spec": fsw.plugin if fsw.kind != "external" else " ".join(fsw.command or ()) or None,
        "node": run.fsw_node,
        "fingerprint_sha256": fingerprint(fsw.plugin, fsw.command),
        "mode": "lockstep" if run.lockstep else "paced",
        "realtime_factor": clock.get("realtime_factor"),
        "pacing": None
        if not lateness
        else {
            "steps": lateness["steps"],
            "median_lateness_ms": 1e3 * lateness["median"],
            "worst_lateness_ms": 1e3 * lateness["worst"],
        },
        "commands": commands,
    }


def attitude_model(events: list, times, alphas, attitude_stats: dict) -> dict:
    """Where the pitch model applies: the attitude history ends at the parachute command (its
    OUTSIDE_MODEL event); the largest |alpha| it computed, deg (the attitude node's, peaks
    between steps included; else that of the recorded samples)."""
    end = next((e for e in events if e["event"] == "OUTSIDE_MODEL"), None)
    finite = attitude_stats.get("max_abs_alpha_deg")
    if finite is None and times is not None and len(times):
        values = np.abs(np.asarray(alphas, dtype=float))
        values = values[np.isfinite(values)]
        finite = float(np.degrees(values.max())) if values.size else None
    return {
        "ends_s": None if end is None else end["sim_time_s"],
        "ends_because": None if end is None else "parachute command (outside the pitch model after it)",
        "max_abs_alpha_deg": finite,
    }


def timing(marks: dict) -> dict:
    """Where the wall time of a run went, s: from the command to step 0 (processes, imports,
    discovery, matching), step 0 to the end of lockstep, and from there to the exit of the last
    process (the two-phase shutdown)."""

    def span(a: str, b: str):
        return marks[b] - marks[a] if a in marks and b in marks else None

    return {
        "to_step0_s": span("command", "step0"),
        "lockstep_s": span("step0", "end"),
        "shutdown_s": span("end", "stopped"),
    }

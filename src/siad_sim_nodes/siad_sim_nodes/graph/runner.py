"""The ROS graph as a campaign engine: one RunSpec through `siad-sim run`'s orchestrator.

`siad-sim campaign --graph` calls run_campaign_case for every run. The graph's
outcome is rebuilt from what the run left behind: the deploy-logic node's
commands, state history and faults (its stats file), the truth at each step
(the recorded trajectory and pitch topics) and the vehicle events, into the
same RunObservation the in-process engine produces, so both are judged alike.
Each call picks its own free ROS domain, so --jobs > 1 works.

One graph for many runs: by default (reuse_graph=True) a process keeps its graph up between
calls (one orchestrator.GraphSession per process: a local --jobs worker, or the campaign's own
process): the first run starts it, every later run resets it (orchestrator module docstring).
After a faulted run the graph is stopped and the next run starts a fresh one. close_sessions()
stops the graph; it also runs when the process exits.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..campaign.engine import RunObservation, observation_from_records
from ..interface import layouts, topics
from .summary import as_bag

_TRAJECTORY = layouts.TRAJECTORY_STATE.reader("step", "mach")
_PITCH = layouts.PITCH_STATE.reader("step", "alpha", "alpha_envelope")


def truth_by_step(bag):
    """{step: (true Mach, alpha rad, alpha envelope rad)} from a recording (a path or an open bag)."""
    mach, pitch = {}, {}
    for message, values in as_bag(bag).fields({topics.TRAJECTORY: _TRAJECTORY, topics.PITCH: _PITCH}):
        if message.topic == topics.TRAJECTORY:
            step, value = values
            mach[step] = value
        else:
            step, alpha, envelope = values
            pitch[step] = (alpha, envelope)
    return {k: (mach[k], *pitch[k]) for k in mach if k in pitch}


def fsw_commands(bag) -> list:
    """Every /deploy/command of a recording as Command.as_dict() keys, in step order: the
    commands of a team's external node, which writes no stats file."""
    from rclpy.serialization import deserialize_message
    from siad_msgs.msg import DeployCommand

    from ..fsw.ros import STATE_CODES

    names = {code: name for name, code in STATE_CODES.items()}
    commands = []
    for message in as_bag(bag).messages([topics.DEPLOY_COMMAND]):
        c = deserialize_message(bytes(message.data), DeployCommand)
        commands.append(
            {
                "command": "SIAD_DEPLOY" if c.command == DeployCommand.SIAD_DEPLOY else "PARACHUTE_DEPLOY",
                "reason": c.reason,
                "state": names.get(c.state, "OTHER"),
                "sensed_mach": c.sensed_mach,
                "sensed_alpha": c.sensed_alpha,
                "sensed_alpha_envelope": c.sensed_alpha_envelope,
                "sim_time": c.sim_time,
                "step": c.step,
            }
        )
    return sorted(commands, key=lambda c: c["step"])


def status_records(bag) -> tuple[list, dict]:
    """(state history, faults) of the flight software from the /deploy/status of a recording,
    in one pass: the states where they change (names from DeployLogicStatus.STATE_*, 'OTHER'
    for a plug-in's own) and {fault text, cut to fsw.protocol.MAX_REASON: the first step that
    reports it}, in the order they first appear."""
    from rclpy.serialization import deserialize_message
    from siad_msgs.msg import DeployLogicStatus

    from ..fsw.protocol import MAX_REASON
    from ..fsw.ros import STATE_CODES

    names = {code: name for name, code in STATE_CODES.items()}
    statuses = [
        deserialize_message(bytes(m.data), DeployLogicStatus)
        for m in as_bag(bag).messages([topics.DEPLOY_STATUS])
    ]
    history: list = []
    faults: dict = {}
    for status in sorted(statuses, key=lambda m: m.step):
        state = names.get(status.state, "OTHER")
        if not history or history[-1]["state"] != state:
            t = status.stamp.sec + status.stamp.nanosec * 1e-9
            history.append({"step": status.step, "time": t, "state": state})
        if status.fault:
            faults.setdefault(status.fault[:MAX_REASON], status.step)
    return history, faults


def faults_by_end(faults: list, first_steps: dict, end_step: int) -> list:
    """The faults the flight software had reported by END_STEP: the graph flies on for a moment
    after the parachute command (the recording's margin), the in-process engine stops there, and
    both judge the run by what happened up to its end. A fault the status stream never showed
    (a plug-in's own faults()) is kept."""
    from ..fsw.protocol import MAX_REASON

    return [f for f in faults if first_steps.get(f[:MAX_REASON], end_step) <= end_step]


def history_of(truth: dict, end_step: int, dt: float) -> dict:
    """RunObservation.history (campaign.engine.HISTORY_KEYS) from truth_by_step, steps 0..end_step."""
    steps = np.array(sorted(k for k in truth if k <= end_step), dtype=np.int64)
    rows = np.array([truth[k] for k in steps], dtype=np.float64).reshape(-1, 3)
    return {
        "time_s": steps * dt,
        "mach": rows[:, 0],
        "alpha_deg": np.degrees(rows[:, 1]),
        "alpha_envelope_deg": np.degrees(rows[:, 2]),
    }


_SESSIONS: dict = {}  # os.getpid(): the GraphSession of this process


def graph_session():
    """This process's GraphSession (created on first use; closed at exit)."""
    import atexit
    import multiprocessing.util
    import os

    from .orchestrator import GraphSession

    session = _SESSIONS.get(os.getpid())
    if session is None:  # (a forked pool worker inherits the parent's dict, not its graph)
        session = _SESSIONS[os.getpid()] = GraphSession()
        atexit.register(close_sessions)
        multiprocessing.util.Finalize(None, close_sessions, exitpriority=100)  # pool workers
    return session


def close_sessions() -> None:
    """Stop this process's parked graph, if any."""
    import os

    session = _SESSIONS.pop(os.getpid(), None)
    if session is not None:
        session.close()


def run_campaign_case(
    spec, keep_dir: str | None = None, settings: dict | None = None, reuse_graph: bool = True
) -> RunObservation:
    import os

    from .orchestrator import Run, RunOptions
    from .rosenv import ros_environment

    os.environ.update(ros_environment())  # child processes need the ROS environment
    tmp = Path(keep_dir) if keep_dir else Path(tempfile.mkdtemp(prefix="siad-graph-run-"))
    try:
        summary = Run(
            spec,
            RunOptions(
                out_dir=tmp / f"run-{spec.index:05d}",
                quiet=True,
                write_rrd=False,
                settings=settings or {},
                session=graph_session() if reuse_graph else None,
            ),
        ).execute()
        out = Path(summary["bag"]).parent
        if summary["status"] != "ok":
            return RunObservation(end_reason=f"error: {summary['fault']}", engine="ros-graph")
        bag = as_bag(out / "bag")
        history, first_faults = status_records(bag)
        if spec.fsw.kind == "external":
            stats = {"commands": fsw_commands(bag), "history": history, "faults": list(first_faults)}
        else:
            stats = json.loads((out / "stats" / "deploy_logic.json").read_text())
        truth = truth_by_step(bag)
        chute = [c for c in stats["commands"] if c["command"] == "PARACHUTE_DEPLOY"]
        end = next(e for e in summary["events"] if e["event"] == "RUN_END")
        if chute:
            end_reason, end_step, end_time = "parachute", int(chute[0]["step"]), float(chute[0]["sim_time"])
        else:
            end_reason, end_step, end_time = end["detail"], end["step"], end["sim_time_s"]

        def by_end(mach_key: str, time_key: str):
            """The figure of merit if it was reached by the end time (the in-process rule)."""
            return (
                summary[mach_key]
                if summary[time_key] is not None and summary[time_key] <= end_time + 1e-12
                else None
            )

        left = [
            r
            for r in summary["model_ranges"] or []
            if r["exceeded"] and r["first_time_s"] <= end_time + 1e-12
        ]
        faults = faults_by_end(stats["faults"], first_faults, end_step)
        observation = observation_from_records(
            stats["commands"],
            stats["history"],
            faults,
            lambda step: truth[step],
            end_reason,
            end_step,
            end_time,
            by_end("mach_alpha_10", "time_alpha_10_s"),
            mach_alpha_10_envelope=by_end("mach_alpha_10_envelope", "time_alpha_10_envelope_s"),
            max_abs_alpha_deg=summary["attitude_model"]["max_abs_alpha_deg"],
            model_range_exceeded=" ".join(r["name"] for r in left),
            model_range_first_time_s=min((r["first_time_s"] for r in left), default=None),
        )
        observation.history = history_of(truth, end_step, spec.case.dt)
        return observation
    finally:
        if not keep_dir:
            shutil.rmtree(tmp, ignore_errors=True)

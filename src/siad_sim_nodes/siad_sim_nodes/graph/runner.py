"""The ROS graph as a campaign engine: one RunSpec through `siad-sim run`'s orchestrator.

`siad-sim campaign --graph` calls run_campaign_case for every run. The graph's
outcome is rebuilt from what the run left behind: the deploy-logic node's
commands, state history and faults (its stats file), the truth at each step
(the recorded trajectory and pitch topics) and the vehicle events, into the
same RunObservation the in-process engine produces, so both are judged alike.
Each call picks its own free ROS domain, so --jobs > 1 works.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..campaign.engine import RunObservation, observation_from_records
from ..interface import layouts, topics

_TRAJECTORY = layouts.TRAJECTORY_STATE.reader("step", "mach")
_PITCH = layouts.PITCH_STATE.reader("step", "alpha", "alpha_envelope")


def truth_by_step(bag_dir: Path):
    """{step: (true Mach, alpha rad, alpha envelope rad)} from a recording."""
    from ..recording import open_bag

    bag = open_bag(bag_dir)
    mach, pitch = {}, {}
    for message, values in bag.fields({topics.TRAJECTORY: _TRAJECTORY, topics.PITCH: _PITCH}):
        if message.topic == topics.TRAJECTORY:
            step, value = values
            mach[step] = value
        else:
            step, alpha, envelope = values
            pitch[step] = (alpha, envelope)
    return {k: (mach[k], *pitch[k]) for k in mach if k in pitch}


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


def run_campaign_case(spec, keep_dir: str | None = None, settings: dict | None = None) -> RunObservation:
    import os

    from .orchestrator import Run, RunOptions
    from .rosenv import ros_environment

    os.environ.update(ros_environment())  # child processes need the ROS environment
    tmp = Path(keep_dir) if keep_dir else Path(tempfile.mkdtemp(prefix="siad-graph-run-"))
    try:
        summary = Run(
            spec,
            RunOptions(
                out_dir=tmp / f"run-{spec.index:05d}", quiet=True, write_rrd=False, settings=settings or {}
            ),
        ).execute()
        out = Path(summary["bag"]).parent
        if summary["status"] != "ok":
            return RunObservation(end_reason=f"error: {summary['fault']}", engine="ros-graph")
        stats = json.loads((out / "stats" / "deploy_logic.json").read_text())
        truth = truth_by_step(out / "bag")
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
        observation = observation_from_records(
            stats["commands"],
            stats["history"],
            stats["faults"],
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

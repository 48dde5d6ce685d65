"""Compare two recorded runs: their events and their alpha histories.

A run is a recording (rosbag2 folder or .mcap) or a run folder holding one (see
`reader.open_bag`); both are verified chunk by chunk before anything is compared. Decoding uses
the recorded `ros2msg` schemas (mcap_ros2), so no ROS is needed.

What is compared:
- Events, stream by stream and in order: `VehicleEvent` on /vehicle/events (kind, step,
  sim_time) and `DeployCommand` on /deploy/command (command, step, sim_time). Free text
  (`detail`, `reason`) is shown but not compared.
- The alpha history: `PitchState.alpha` on /attitude/pitch, matched by step. Steps present in
  one run only are differences.

Two runs are equal when the event kinds and steps match exactly, every event time agrees within
EVENT_TIME_TOLERANCE_S and every alpha within ALPHA_TOLERANCE_RAD, and no step is missing.

Why these tolerances: a lockstep run is deterministic, so rerunning one build on one machine
gives bit-identical recordings (difference 0). The tolerances only absorb last-bit differences
between machines or math libraries (1e-16 relative per operation, grown over ~1e5 integration
steps to far below 1e-9), while staying five orders of magnitude below anything that matters
physically: 1e-9 rad is 6e-8 deg (an alpha-limit crossing is judged at 10 deg, sensors resolve
~1e-4 rad) and 1e-9 s is 1e-7 of the simulation step (0.01 s). NaN equals NaN.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from ..interface import topics
from .reader import BagReader, open_bag

ALPHA_TOLERANCE_RAD = 1e-9
"""Largest |alpha_a - alpha_b| at one step for runs to count as equal, rad."""
EVENT_TIME_TOLERANCE_S = 1e-9
"""Largest difference of an event's sim_time for runs to count as equal, s."""
MAX_LISTED = 20
"""At most this many event differences are listed (all are counted)."""

_CONSTANT = re.compile(r"^\s*u?int\d+\s+([A-Z][A-Z0-9_]*)\s*=\s*(\d+)", re.MULTILINE)


@dataclass(frozen=True)
class Event:
    """One event of a run: a VehicleEvent or a DeployCommand."""

    stream: str  # topic
    kind: str  # constant name, e.g. SIAD_INFLATED, SIAD_DEPLOY
    step: int
    sim_time: float  # s
    text: str  # detail / reason (not compared)

    def as_dict(self) -> dict:
        return {
            "stream": self.stream,
            "kind": self.kind,
            "step": self.step,
            "sim_time_s": _json_float(self.sim_time),
            "text": self.text,
        }

    def __str__(self) -> str:
        return f"{self.kind} step {self.step} t={self.sim_time:.9f} s"


@dataclass(frozen=True)
class EventDifference:
    """Events at one index of one stream that differ (None: the run has no event there)."""

    stream: str
    index: int
    what: str
    a: Event | None
    b: Event | None

    def as_dict(self) -> dict:
        return {
            "stream": self.stream,
            "index": self.index,
            "what": self.what,
            "a": self.a.as_dict() if self.a else None,
            "b": self.b.as_dict() if self.b else None,
        }


@dataclass
class Comparison:
    """Differences between runs A and B (see the module docstring)."""

    run_a: str
    run_b: str
    events_a: int
    events_b: int
    event_differences: list[EventDifference] = field(default_factory=list)
    event_difference_count: int = 0
    alpha_samples_a: int = 0
    alpha_samples_b: int = 0
    alpha_common: int = 0
    alpha_only_a: int = 0
    alpha_only_b: int = 0
    alpha_max_abs_diff_rad: float = 0.0
    alpha_max_at_step: int | None = None
    alpha_max_at_sim_time_s: float | None = None

    @property
    def equal(self) -> bool:
        return (
            self.event_difference_count == 0
            and self.alpha_only_a == 0
            and self.alpha_only_b == 0
            and self.alpha_max_abs_diff_rad <= ALPHA_TOLERANCE_RAD
        )

    def as_dict(self) -> dict:
        return {
            "run_a": self.run_a,
            "run_b": self.run_b,
            "equal": self.equal,
            "tolerance": {"alpha_rad": ALPHA_TOLERANCE_RAD, "event_time_s": EVENT_TIME_TOLERANCE_S},
            "events": {
                "count_a": self.events_a,
                "count_b": self.events_b,
                "difference_count": self.event_difference_count,
                "differences": [d.as_dict() for d in self.event_differences],
            },
            "alpha": {
                "samples_a": self.alpha_samples_a,
                "samples_b": self.alpha_samples_b,
                "common": self.alpha_common,
                "only_a": self.alpha_only_a,
                "only_b": self.alpha_only_b,
                "max_abs_diff_rad": _json_float(self.alpha_max_abs_diff_rad),
                "at_step": self.alpha_max_at_step,
                "at_sim_time_s": self.alpha_max_at_sim_time_s,
            },
        }

    def lines(self) -> list[str]:
        out = [
            f"siad-sim compare: {self.run_a} vs {self.run_b}",
            f"  events: {self.events_a} vs {self.events_b}, {self.event_difference_count} differ",
        ]
        for diff in self.event_differences:
            out.append(
                f"    {diff.stream} #{diff.index}: {diff.what}: A {diff.a or 'none'} | B {diff.b or 'none'}"
            )
        if self.event_difference_count > len(self.event_differences):
            out.append(f"    ... {self.event_difference_count - len(self.event_differences)} more")
        where = ""
        if self.alpha_max_at_step is not None:
            where = f" at step {self.alpha_max_at_step} (t = {self.alpha_max_at_sim_time_s:.6f} s)"
        out.append(
            f"  alpha: {self.alpha_samples_a} vs {self.alpha_samples_b} samples, "
            f"{self.alpha_only_a} only in A, {self.alpha_only_b} only in B, "
            f"max |alpha_a - alpha_b| = {self.alpha_max_abs_diff_rad:.3g} rad{where}"
        )
        verdict = "equal" if self.equal else "DIFFERENT"
        out.append(
            f"  {verdict} within tolerance (alpha {ALPHA_TOLERANCE_RAD:g} rad, "
            f"event time {EVENT_TIME_TOLERANCE_S:g} s)"
        )
        return out


def _json_float(value: float):
    """VALUE, or its text ("nan", "inf") where JSON has no number for it."""
    return value if math.isfinite(value) else str(value)


def _constants(reader: BagReader, type_name: str) -> dict[int, str]:
    """Value -> name of the integer constants of TYPE_NAME, from the recorded definition."""
    definition = reader.definition(type_name).split("\n" + "=" * 80 + "\n")[0]
    return {int(value): name for name, value in _CONSTANT.findall(definition)}


def _events(reader: BagReader) -> dict[str, list[Event]]:
    out: dict[str, list[Event]] = {topics.VEHICLE_EVENTS: [], topics.DEPLOY_COMMAND: []}
    present = [t for t in out if reader.topics.get(t) and reader.topics[t].message_count]
    names = {t: _constants(reader, topics.TYPES[t]) for t in present}
    for message, decoded in reader.decoded_messages(present):
        if message.topic == topics.VEHICLE_EVENTS:
            code, text = decoded.event, decoded.detail
        else:
            code, text = decoded.command, decoded.reason
        out[message.topic].append(
            Event(
                message.topic,
                names[message.topic].get(code, str(code)),
                int(decoded.step),
                float(decoded.sim_time),
                text,
            )
        )
    return out


def _alpha(reader: BagReader) -> dict[int, tuple[float, float]]:
    """step -> (sim time s, alpha rad) from /attitude/pitch (the latest sample of a step wins)."""
    history: dict[int, tuple[float, float]] = {}
    info = reader.topics.get(topics.PITCH)
    if info is None or not info.message_count:
        return history
    for message, decoded in reader.decoded_messages([topics.PITCH]):
        history[int(decoded.step)] = (message.publish_time / 1e9, float(decoded.alpha))
    return history


def _abs_difference(a: float, b: float) -> float:
    """|a - b|, with NaN equal to NaN and infinitely far from any number."""
    if math.isnan(a) and math.isnan(b):
        return 0.0
    if math.isnan(a) or math.isnan(b):
        return math.inf
    return abs(a - b)


def compare_runs(run_a: str, run_b: str) -> Comparison:
    """Compare two runs (paths); raises BagError if either is not a readable recording."""
    reader_a, reader_b = open_bag(run_a, verify=True), open_bag(run_b, verify=True)
    events_a, events_b = _events(reader_a), _events(reader_b)
    result = Comparison(
        str(reader_a.path),
        str(reader_b.path),
        sum(map(len, events_a.values())),
        sum(map(len, events_b.values())),
    )
    for stream in events_a:
        list_a, list_b = events_a[stream], events_b[stream]
        for index in range(max(len(list_a), len(list_b))):
            ea = list_a[index] if index < len(list_a) else None
            eb = list_b[index] if index < len(list_b) else None
            what = _event_difference(ea, eb)
            if what is None:
                continue
            result.event_difference_count += 1
            if len(result.event_differences) < MAX_LISTED:
                result.event_differences.append(EventDifference(stream, index, what, ea, eb))
    alpha_a, alpha_b = _alpha(reader_a), _alpha(reader_b)
    common = sorted(alpha_a.keys() & alpha_b.keys())
    result.alpha_samples_a, result.alpha_samples_b = len(alpha_a), len(alpha_b)
    result.alpha_common = len(common)
    result.alpha_only_a = len(alpha_a.keys() - alpha_b.keys())
    result.alpha_only_b = len(alpha_b.keys() - alpha_a.keys())
    for step in common:
        diff = _abs_difference(alpha_a[step][1], alpha_b[step][1])
        if result.alpha_max_at_step is None or diff > result.alpha_max_abs_diff_rad:
            result.alpha_max_abs_diff_rad = diff
            result.alpha_max_at_step = step
            result.alpha_max_at_sim_time_s = alpha_a[step][0]
    return result


def _event_difference(a: Event | None, b: Event | None) -> str | None:
    """What differs between two events at one index, or None if equal within tolerance."""
    if a is None or b is None:
        return "only in A" if b is None else "only in B"
    if a.kind != b.kind:
        return "kind"
    if a.step != b.step:
        return "step"
    if _abs_difference(a.sim_time, b.sim_time) > EVENT_TIME_TOLERANCE_S:
        return f"time differs by {_abs_difference(a.sim_time, b.sim_time):.3g} s"
    return None

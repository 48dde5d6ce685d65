"""What a run looks like in Rerun: the entity tree, series styles and the message → entity mapping.

One `RunLogger` is fed decoded messages (rosbags dataclasses from a bag, or rclpy messages live:
both have the same field names) in time order and sends them to a Rerun recording stream in
columns (`rr.send_columns`), all on the `sim_time` timeline (a duration: the message stamp, or
for events their exact `sim_time`). The replay feeds a whole bag and flushes once; the live
bridge flushes every few tenths of a second. Both produce the same entities:

    /alpha/true              PitchState.alpha_deg (deg)            one row per /attitude/pitch message
    /alpha/sensed            AirData.alpha_deg where alpha_valid (deg)
    /alpha/envelope          two instances per row: +-PitchState.alpha_envelope_deg
    /alpha/limit             two instances per row: +-alpha limit (10 deg); rows at the first
                             and the latest alpha sample (one legend entry each: both
                             instances carry the same name)
    /alpha/events/<kind>     markers at the deploy commands, full inflation and the alpha-limit
                             crossing, y = true alpha there (inflation start and parachute
                             deployed coincide with the commands: event log only)
    /mach/true, /mach/sensed TrajectoryState.mach; AirData.mach where mach_valid
    /dynamic_pressure        TrajectoryState.dynamic_pressure (Pa)
    /trajectory/altitude     TrajectoryState.altitude (km)
    /aero/cmq, /aero/cm_alpha, /aero/inflation_fraction   AeroCoefficients (1, 1/rad, 1)
    /air_data/mach_valid, /air_data/alpha_valid           AirData validity flags (0/1)
    /events                  TextLog: deploy commands, vehicle events, deploy-logic state changes/faults
"""

from __future__ import annotations

import math

import numpy as np

from ..interface import topics as T

TIMELINE = "sim_time"
APPLICATION_ID = "siad-sim"
DEFAULT_ALPHA_LIMIT_DEG = 10.0

ALPHA_TRUE = "/alpha/true"
ALPHA_SENSED = "/alpha/sensed"
ALPHA_ENVELOPE = "/alpha/envelope"
ALPHA_LIMIT = "/alpha/limit"
ALPHA_EVENTS = "/alpha/events"
MACH_TRUE = "/mach/true"
MACH_SENSED = "/mach/sensed"
DYNAMIC_PRESSURE = "/dynamic_pressure"
ALTITUDE = "/trajectory/altitude"
CMQ = "/aero/cmq"
CM_ALPHA = "/aero/cm_alpha"
INFLATION = "/aero/inflation_fraction"
MACH_VALID = "/air_data/mach_valid"
ALPHA_VALID = "/air_data/alpha_valid"
EVENT_LOG = "/events"

# name, RGB, width (px) of every line series
LINES = {
    ALPHA_TRUE: ("alpha (true)", (31, 119, 180), 2.0),
    ALPHA_SENSED: ("alpha (sensed)", (255, 127, 14), 1.0),
    ALPHA_ENVELOPE: ("\u00b1envelope", (44, 160, 44), 1.5),
    ALPHA_LIMIT: ("\u00b1limit", (214, 39, 40), 1.5),
    MACH_TRUE: ("Mach (true)", (31, 119, 180), 2.0),
    MACH_SENSED: ("Mach (sensed)", (255, 127, 14), 1.0),
    DYNAMIC_PRESSURE: ("q (Pa)", (148, 103, 189), 2.0),
    ALTITUDE: ("altitude (km)", (140, 86, 75), 2.0),
    CMQ: ("C_mq", (23, 190, 207), 2.0),
    CM_ALPHA: ("C_m_alpha (1/rad)", (188, 189, 34), 2.0),
    INFLATION: ("inflation fraction", (227, 119, 194), 2.0),
    MACH_VALID: ("Mach valid", (127, 127, 127), 1.0),
    ALPHA_VALID: ("alpha valid", (255, 187, 120), 1.0),
}

PAIRED = {ALPHA_ENVELOPE: 2, ALPHA_LIMIT: 2}
"""Entities with two instances (upper, lower) per row."""

# event kind -> (marker name, marker shape, RGB); entities /alpha/events/<kind>
MARKERS = {
    "siad_deploy_command": ("SIAD deploy command", "Diamond", (214, 39, 40)),
    "siad_inflated": ("SIAD inflated", "Square", (44, 160, 44)),
    "parachute_deploy_command": ("parachute deploy command", "Diamond", (148, 103, 189)),
    "alpha_limit_exceeded": ("alpha limit exceeded", "Cross", (214, 39, 40)),
}

DEPLOY_COMMANDS = {
    1: ("SIAD_DEPLOY", "siad_deploy_command"),
    2: ("PARACHUTE_DEPLOY", "parachute_deploy_command"),
}
VEHICLE_EVENTS = {
    1: ("SIAD_INFLATION_START", None),
    2: ("SIAD_INFLATED", "siad_inflated"),
    3: ("PARACHUTE_DEPLOYED", None),
    4: ("RUN_END", None),
    5: ("ALPHA_LIMIT_EXCEEDED", "alpha_limit_exceeded"),
}


DEPLOY_STATES = {
    0: "CRUISE",
    1: "SIAD_ARMED",
    2: "SIAD_DEPLOYED",
    3: "CHUTE_ARMED",
    4: "CHUTE_DEPLOYED",
    5: "SAFE",
}
"""DeployLogicStatus.STATE_* (used when a message type carries no such constants)."""


def state_names(msg) -> dict:
    """value -> name of the STATE_* constants of a message (rosbags or rclpy), else DEPLOY_STATES."""
    names = {getattr(msg, n): n[len("STATE_") :] for n in dir(type(msg)) if n.startswith("STATE_")}
    return names or dict(DEPLOY_STATES)


def stamp_ns(msg) -> int:
    """The message's builtin_interfaces/Time stamp in ns of sim time."""
    return int(msg.stamp.sec) * 1_000_000_000 + int(msg.stamp.nanosec)


def seconds_to_ns(value: float) -> int:
    return int(round(value * 1e9))


def _event_time_ns(msg) -> int:
    """The exact event time (its sim_time field) when given, else the stamp."""
    value = getattr(msg, "sim_time", math.nan)
    return seconds_to_ns(value) if value is not None and math.isfinite(value) else stamp_ns(msg)


class RunLogger:
    """Buffers a run's messages as columns and sends them to a recording stream on flush()."""

    def __init__(self, alpha_limit_deg: float = DEFAULT_ALPHA_LIMIT_DEG):
        self.alpha_limit_deg = float(alpha_limit_deg)
        self.counts = dict.fromkeys(T.TYPES, 0)
        self._series: dict[str, tuple[list, list]] = {}
        self._log: tuple[list, list, list] = ([], [], [])  # time ns, text, level
        self._pending_markers: list[tuple[str, int]] = []  # (kind, t ns) awaiting alpha at t
        self._markers: dict[str, tuple[list, list]] = {}
        self._alpha_t: list[int] = []  # all true-alpha samples so far (for marker heights)
        self._alpha_v: list[float] = []
        self._limit_first_ns: int | None = None
        self._deploy_state: str | None = None
        self._state_names = dict(DEPLOY_STATES)
        self._deploy_fault = ""
        self._input_stale = False
        self._handlers = {
            T.PITCH: self._pitch,
            T.AIR_DATA: self._air_data,
            T.TRAJECTORY: self._trajectory,
            T.AERO: self._aero,
            T.DEPLOY_COMMAND: self._deploy_command,
            T.VEHICLE_EVENTS: self._vehicle_event,
            T.DEPLOY_STATUS: self._deploy_status,
        }

    topics = (T.PITCH, T.AIR_DATA, T.TRAJECTORY, T.AERO, T.DEPLOY_COMMAND, T.VEHICLE_EVENTS, T.DEPLOY_STATUS)
    """The topics this logger understands (others are ignored)."""

    # --- static styling ---------------------------------------------------------------------

    @staticmethod
    def log_styles(rec) -> None:
        """Series names, colours and marker shapes (static, logged once per recording)."""
        import rerun as rr

        for entity, (name, color, width) in LINES.items():
            count = PAIRED.get(entity, 1)  # same name on every instance: one legend entry
            rec.log(
                entity,
                rr.SeriesLines(names=[name] * count, colors=[color] * count, widths=[width] * count),
                static=True,
            )
        for kind, (name, marker, color) in MARKERS.items():
            rec.log(
                f"{ALPHA_EVENTS}/{kind}",
                rr.SeriesPoints(names=name, markers=marker, colors=[color], marker_sizes=8.0),
                static=True,
            )

    # --- input --------------------------------------------------------------------------------

    def add(self, topic: str, msg) -> None:
        """Take one decoded message of `topic` (ignored unless in `topics`)."""
        handler = self._handlers.get(topic)
        if handler is not None:
            self.counts[topic] += 1
            handler(msg)

    def _put(self, entity: str, t_ns: int, value) -> None:
        """One row: a float, or a tuple for the PAIRED entities."""
        times, values = self._series.setdefault(entity, ([], []))
        times.append(t_ns)
        values.append(value if isinstance(value, tuple) else float(value))

    def _text(self, t_ns: int, text: str, level: str = "INFO") -> None:
        self._log[0].append(t_ns)
        self._log[1].append(text)
        self._log[2].append(level)

    def _pitch(self, msg) -> None:
        t = stamp_ns(msg)
        alpha = float(msg.alpha_deg)
        envelope = float(msg.alpha_envelope_deg)
        self._put(ALPHA_TRUE, t, alpha)
        self._put(ALPHA_ENVELOPE, t, (envelope, -envelope))
        self._alpha_t.append(t)
        self._alpha_v.append(alpha)

    def _air_data(self, msg) -> None:
        t = stamp_ns(msg)
        if msg.alpha_valid:
            self._put(ALPHA_SENSED, t, msg.alpha_deg)
        if msg.mach_valid:
            self._put(MACH_SENSED, t, msg.mach)
        self._put(MACH_VALID, t, 1.0 if msg.mach_valid else 0.0)
        self._put(ALPHA_VALID, t, 1.0 if msg.alpha_valid else 0.0)

    def _trajectory(self, msg) -> None:
        t = stamp_ns(msg)
        self._put(MACH_TRUE, t, msg.mach)
        self._put(DYNAMIC_PRESSURE, t, msg.dynamic_pressure)
        self._put(ALTITUDE, t, msg.altitude / 1000.0)

    def _aero(self, msg) -> None:
        t = stamp_ns(msg)
        self._put(CMQ, t, msg.cmq)
        self._put(CM_ALPHA, t, msg.cm_alpha)
        self._put(INFLATION, t, msg.inflation_fraction)

    def _deploy_command(self, msg) -> None:
        t = _event_time_ns(msg)
        name, kind = DEPLOY_COMMANDS.get(int(msg.command), (f"command {int(msg.command)}", None))
        text = (
            f"{name} commanded: {msg.reason} "
            f"(sensed Mach {msg.sensed_mach:.3f}, sensed alpha {math.degrees(msg.sensed_alpha):.2f} deg, "
            f"state {self._state(msg.state)})"
        )
        self._text(t, text, "WARN" if kind is None else "INFO")
        if kind is not None:
            self._pending_markers.append((kind, t))

    def _vehicle_event(self, msg) -> None:
        t = _event_time_ns(msg)
        name, kind = VEHICLE_EVENTS.get(int(msg.event), (f"event {int(msg.event)}", None))
        detail = f": {msg.detail}" if msg.detail else ""
        sensed = "" if not math.isfinite(msg.sensed_mach) else f", sensed Mach {msg.sensed_mach:.3f}"
        alpha = f", alpha {math.degrees(msg.alpha):.2f} deg" if math.isfinite(msg.alpha) else ""
        text = f"{name}{detail} (Mach {msg.true_mach:.3f}{sensed}{alpha})"
        self._text(t, text, "WARN" if name == "ALPHA_LIMIT_EXCEEDED" else "INFO")
        if kind is not None:
            self._pending_markers.append((kind, t))

    def _deploy_status(self, msg) -> None:
        t = stamp_ns(msg)
        if not isinstance(msg.state, str):
            self._state_names.update(state_names(msg))
        state = self._state(msg.state)
        if state != self._deploy_state:
            before = "" if self._deploy_state is None else f"{self._deploy_state} -> "
            self._text(t, f"deploy logic state {before}{state}", "DEBUG" if not before else "INFO")
            self._deploy_state = state
        fault = str(msg.fault)
        if fault != self._deploy_fault:
            if fault:
                self._text(t, f"deploy logic fault: {fault}", "WARN")
            else:
                self._text(t, "deploy logic fault cleared", "INFO")
            self._deploy_fault = fault
        stale = bool(msg.input_stale)
        if stale != self._input_stale:
            self._text(
                t, f"deploy logic input {'stale' if stale else 'fresh again'}", "WARN" if stale else "INFO"
            )
            self._input_stale = stale

    def _state(self, value) -> str:
        """A deploy-logic state as its name (uint8 STATE_* of current messages, string of older ones)."""
        if isinstance(value, str):
            return value
        return self._state_names.get(int(value), f"state {int(value)}")

    # --- output -------------------------------------------------------------------------------

    def flush(self, rec, *, final: bool = False) -> int:
        """Send everything buffered to `rec` as columns; returns the number of rows sent.

        Markers wait until true alpha has reached their time (their height is alpha there);
        final=True places the remaining ones at the last alpha known.
        """
        import rerun as rr

        rows = 0
        if self._series.get(ALPHA_TRUE, ((), ()))[0]:  # new true alpha: extend the limit lines to it
            limit_times = [self._alpha_t[-1]]
            if self._limit_first_ns is None:
                self._limit_first_ns = self._alpha_t[0]
                limit_times.insert(0, self._alpha_t[0])
            for t in dict.fromkeys(limit_times):
                self._put(ALPHA_LIMIT, t, (self.alpha_limit_deg, -self.alpha_limit_deg))
        self._place_markers(final)

        for entity, (times, values) in self._series.items():
            if not times:
                continue
            columns = rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64).ravel())
            if entity in PAIRED:
                columns = columns.partition([PAIRED[entity]] * len(times))
            rec.send_columns(entity, indexes=[_time_column(times)], columns=columns)
            rows += len(times)
        self._series.clear()
        for kind, (times, values) in self._markers.items():
            if times:
                rec.send_columns(
                    f"{ALPHA_EVENTS}/{kind}",
                    indexes=[_time_column(times)],
                    columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
                )
                rows += len(times)
        self._markers.clear()
        times, texts, levels = self._log
        if times:
            rec.send_columns(
                EVENT_LOG, indexes=[_time_column(times)], columns=rr.TextLog.columns(text=texts, level=levels)
            )
            rows += len(times)
        self._log = ([], [], [])
        return rows

    def _place_markers(self, final: bool) -> None:
        if not self._pending_markers:
            return
        keep = []
        have = self._alpha_t[-1] if self._alpha_t else None
        for kind, t in self._pending_markers:
            if have is None and not final:
                keep.append((kind, t))
                continue
            if have is not None and t > have and not final:
                keep.append((kind, t))
                continue
            if self._alpha_t:
                y = float(
                    np.interp(
                        t,
                        np.asarray(self._alpha_t, dtype=np.float64),
                        np.asarray(self._alpha_v, dtype=np.float64),
                    )
                )
            else:
                y = 0.0
            times, values = self._markers.setdefault(kind, ([], []))
            times.append(t)
            values.append(y)
        self._pending_markers = keep


def _time_column(times_ns):
    import rerun as rr

    return rr.TimeColumn(TIMELINE, duration=np.asarray(times_ns, dtype=np.int64).astype("timedelta64[ns]"))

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
    /alpha/outside_model     two instances (+-axis edge) from the parachute command to the last
                             sample: the part of the run where the model no longer computes alpha
    /alpha/events/<kind>     markers at the deploy commands, full inflation and the alpha-limit
                             crossing, y = true alpha there (inflation start and parachute
                             deployed coincide with the commands: event log only)
    /sensed_error/alpha      AirData.alpha_deg - PitchState.alpha_deg at the same sim time (deg):
                             zero when the sensors are ideal, so sensed and true stay apart
    /sensed_error/mach       AirData.mach - TrajectoryState.mach at the same sim time (1)
    /mach/true, /mach/sensed TrajectoryState.mach; AirData.mach where mach_valid
    /dynamic_pressure        TrajectoryState.dynamic_pressure (Pa)
    /trajectory/altitude     TrajectoryState.altitude (km)
    /aero/cmq, /aero/cm_alpha, /aero/inflation_fraction   AeroCoefficients (1, 1/rad, 1)
    /air_data/mach_valid, /air_data/alpha_valid           AirData validity flags (0/1)
    /events                  TextLog: deploy commands, vehicle events, deploy-logic state changes/faults
    /alpha_mach/...          alpha against Mach (machplot.py; static, redrawn at every flush)
    /summary                 TextDocument (markdown): M_alpha=10, the events with their Mach

After the parachute command (the first PARACHUTE_DEPLOY command or PARACHUTE_DEPLOYED event)
the model no longer computes alpha: recordings made since carry NaN there, older ones and the
test fixtures still hold values. Either way no alpha-channel row (true, sensed, envelope,
sensed error) later than the parachute command is logged, and the ranges of the views are
set from the data up to it.

Every entity path above can take a prefix (`RunLogger(prefix="/runs/a")`): several runs in one
recording (the overlay of `siad-sim replay RUN_A RUN_B`).
"""

from __future__ import annotations

import math

import numpy as np

from ..interface import topics as T
from .trace import Marker, RunTrace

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
ALPHA_OUTSIDE_MODEL = "/alpha/outside_model"
SENSED_ERROR_ALPHA = "/sensed_error/alpha"
SENSED_ERROR_MACH = "/sensed_error/mach"
SUMMARY = "/summary"

# name, RGB(A), width (px) of every line series. Sensed alpha is a wide translucent band under
# the narrow true line: where they coincide (ideal sensors) the band frames the line.
LINES = {
    ALPHA_TRUE: ("alpha (true)", (31, 119, 180), 1.5),
    ALPHA_SENSED: ("alpha (sensed)", (255, 127, 14, 150), 5.0),
    ALPHA_ENVELOPE: ("\u00b1envelope", (44, 160, 44), 1.5),
    ALPHA_LIMIT: ("\u00b1limit", (214, 39, 40), 1.5),
    ALPHA_OUTSIDE_MODEL: ("outside the model", (130, 130, 130), 6.0),
    SENSED_ERROR_ALPHA: ("sensed - true alpha (deg)", (255, 127, 14), 1.5),
    SENSED_ERROR_MACH: ("sensed - true Mach", (255, 127, 14), 1.5),
    MACH_TRUE: ("Mach (true)", (31, 119, 180), 1.5),
    MACH_SENSED: ("Mach (sensed)", (255, 127, 14, 150), 5.0),
    DYNAMIC_PRESSURE: ("q (Pa)", (148, 103, 189), 2.0),
    ALTITUDE: ("altitude (km)", (140, 86, 75), 2.0),
    CMQ: ("C_mq", (23, 190, 207), 2.0),
    CM_ALPHA: ("C_m_alpha (1/rad)", (188, 189, 34), 2.0),
    INFLATION: ("inflation fraction", (227, 119, 194), 2.0),
    MACH_VALID: ("Mach valid", (127, 127, 127), 1.0),
    ALPHA_VALID: ("alpha valid", (255, 187, 120), 1.0),
}

PAIRED = {ALPHA_ENVELOPE: 2, ALPHA_LIMIT: 2, ALPHA_OUTSIDE_MODEL: 2}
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
PARACHUTE_DEPLOY_COMMAND = 2
PARACHUTE_DEPLOYED_EVENT = 3
ALPHA_LIMIT_EVENT = 5
MODEL_CHANNELS = (ALPHA_TRUE, ALPHA_ENVELOPE, ALPHA_SENSED, SENSED_ERROR_ALPHA)
"""Entities of the alpha channel: nothing later than the parachute command is logged there."""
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
    """Buffers a run's messages as columns and sends them to a recording stream on flush().

    prefix: entity path prefix ("" for a recording of one run, "/runs/<name>" in overlays);
    color: one RGB for every line of this run (overlays), else the LINES colours;
    name: the run's name (series names and the summary); mach_plot: also draw alpha against
    Mach under prefix + ALPHA_MACH and the run summary under prefix + SUMMARY.
    """

    def __init__(
        self,
        alpha_limit_deg: float = DEFAULT_ALPHA_LIMIT_DEG,
        *,
        prefix: str = "",
        color=None,
        name: str = "",
        mach_plot: bool = True,
    ):
        self.alpha_limit_deg = float(alpha_limit_deg)
        self.prefix = prefix.rstrip("/")
        self.color = tuple(color) if color is not None else None
        self.name = name
        self.mach_plot = mach_plot
        self.counts = dict.fromkeys(T.TYPES, 0)
        self._series: dict[str, tuple[list, list]] = {}
        self._log: tuple[list, list, list] = ([], [], [])  # time ns, text, level
        self._pending_markers: list[tuple[str, int]] = []  # (kind, t ns) awaiting alpha at t
        self._markers: dict[str, tuple[list, list]] = {}
        self._alpha_t: list[int] = []  # all true-alpha samples so far (for marker heights)
        self._alpha_v: list[float] = []
        self._envelope_v: list[float] = []
        self._mach_t: list[int] = []  # true Mach of every trajectory sample
        self._mach_v: list[float] = []
        self._sensed: list[tuple[int, float]] = []  # (t ns, deg) of every valid sensed alpha
        self._pending_errors: list[tuple[str, int, float]] = []  # (entity, t ns, sensed) awaiting truth at t
        self._events: dict[str, tuple[int, float | None]] = {}  # marker kind -> first (t ns, true Mach)
        self.commands: list[dict] = []  # every deploy command: command, step, time_s, reason
        self.model_end_ns: int | None = None  # the parachute command
        self.mach_alpha_10: float | None = None
        self.dropped_after_model = 0  # alpha-channel rows not logged: later than the parachute command
        self._limit_first_ns: int | None = None
        self._outside_logged = False
        self._changed = True  # something arrived since the Mach plot was last drawn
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

    def entity(self, path: str) -> str:
        """An entity path of this run (with the prefix)."""
        return f"{self.prefix}{path}"

    # --- static styling ---------------------------------------------------------------------

    def log_styles(self, rec) -> None:
        """Series names, colours and marker shapes (static, logged once per recording)."""
        import rerun as rr

        for entity, (name, color, width) in LINES.items():
            count = PAIRED.get(entity, 1)  # same name on every instance: one legend entry
            if self.color is not None and entity not in (ALPHA_LIMIT, ALPHA_OUTSIDE_MODEL):
                color = self.color if entity not in (ALPHA_SENSED, MACH_SENSED) else (*self.color[:3], 120)
            if self.name:
                name = f"{self.name}: {name}"
            rec.log(
                self.entity(entity),
                rr.SeriesLines(names=[name] * count, colors=[color] * count, widths=[width] * count),
                static=True,
            )
        for kind, (name, marker, color) in MARKERS.items():
            rec.log(
                self.entity(f"{ALPHA_EVENTS}/{kind}"),
                rr.SeriesPoints(
                    names=f"{self.name}: {name}" if self.name else name,
                    markers=marker,
                    colors=[color],
                    marker_sizes=8.0,
                ),
                static=True,
            )

    # --- input --------------------------------------------------------------------------------

    def add(self, topic: str, msg) -> None:
        """Take one decoded message of `topic` (ignored unless in `topics`)."""
        handler = self._handlers.get(topic)
        if handler is not None:
            self.counts[topic] += 1
            self._changed = True
            handler(msg)

    def _put(self, entity: str, t_ns: int, value) -> None:
        """One row: a float, or a tuple for the PAIRED entities."""
        times, values = self._series.setdefault(entity, ([], []))
        times.append(t_ns)
        values.append(value if isinstance(value, tuple) else float(value))

    def _text(self, t_ns: int, text: str, level: str = "INFO") -> None:
        self._log[0].append(t_ns)
        self._log[1].append(f"[{self.name}] {text}" if self.name else text)
        self._log[2].append(level)

    def _pitch(self, msg) -> None:
        t = stamp_ns(msg)
        alpha = float(msg.alpha_deg)
        envelope = float(msg.alpha_envelope_deg)
        self._put(ALPHA_TRUE, t, alpha)
        self._put(ALPHA_ENVELOPE, t, (envelope, -envelope))
        self._alpha_t.append(t)
        self._alpha_v.append(alpha)
        self._envelope_v.append(envelope)

    def _air_data(self, msg) -> None:
        t = stamp_ns(msg)
        if msg.alpha_valid:
            self._put(ALPHA_SENSED, t, msg.alpha_deg)
            self._sensed.append((t, float(msg.alpha_deg)))
            self._pending_errors.append((SENSED_ERROR_ALPHA, t, float(msg.alpha_deg)))
        if msg.mach_valid:
            self._put(MACH_SENSED, t, msg.mach)
            self._pending_errors.append((SENSED_ERROR_MACH, t, float(msg.mach)))
        self._put(MACH_VALID, t, 1.0 if msg.mach_valid else 0.0)
        self._put(ALPHA_VALID, t, 1.0 if msg.alpha_valid else 0.0)

    def _trajectory(self, msg) -> None:
        t = stamp_ns(msg)
        self._put(MACH_TRUE, t, msg.mach)
        self._put(DYNAMIC_PRESSURE, t, msg.dynamic_pressure)
        self._put(ALTITUDE, t, msg.altitude / 1000.0)
        self._mach_t.append(t)
        self._mach_v.append(float(msg.mach))

    def _aero(self, msg) -> None:
        t = stamp_ns(msg)
        self._put(CMQ, t, msg.cmq)
        self._put(CM_ALPHA, t, msg.cm_alpha)
        self._put(INFLATION, t, msg.inflation_fraction)

    def _end_model(self, t_ns: int) -> None:
        if self.model_end_ns is None or t_ns < self.model_end_ns:
            self.model_end_ns = t_ns

    def _event(self, kind: str | None, t_ns: int, true_mach: float | None) -> None:
        if kind is not None and kind not in self._events:
            mach = true_mach if true_mach is not None and math.isfinite(true_mach) else None
            self._events[kind] = (t_ns, mach)

    def _deploy_command(self, msg) -> None:
        t = _event_time_ns(msg)
        name, kind = DEPLOY_COMMANDS.get(int(msg.command), (f"command {int(msg.command)}", None))
        text = (
            f"{name} commanded: {msg.reason} "
            f"(sensed Mach {msg.sensed_mach:.3f}, sensed alpha {math.degrees(msg.sensed_alpha):.2f} deg, "
            f"state {self._state(msg.state)})"
        )
        self._text(t, text, "WARN" if kind is None else "INFO")
        self.commands.append(
            {
                "command": name,
                "step": int(getattr(msg, "step", -1)),
                "time_s": t / 1e9,
                "reason": str(msg.reason),
            }
        )
        if int(msg.command) == PARACHUTE_DEPLOY_COMMAND:
            self._end_model(t)
        self._event(kind, t, None)
        if kind is not None:
            self._pending_markers.append((kind, t))

    def _vehicle_event(self, msg) -> None:
        t = _event_time_ns(msg)
        code = int(msg.event)
        name, kind = VEHICLE_EVENTS.get(code, (f"event {code}", None))
        detail = f": {msg.detail}" if msg.detail else ""
        sensed = "" if not math.isfinite(msg.sensed_mach) else f", sensed Mach {msg.sensed_mach:.3f}"
        alpha = f", alpha {math.degrees(msg.alpha):.2f} deg" if math.isfinite(msg.alpha) else ""
        # the numbers first: a narrow event column still shows the Mach
        text = f"{name} (Mach {msg.true_mach:.3f}{sensed}{alpha}){detail}"
        self._text(t, text, "WARN" if name == "ALPHA_LIMIT_EXCEEDED" else "INFO")
        if code == PARACHUTE_DEPLOYED_EVENT:
            self._end_model(t)
        if code == ALPHA_LIMIT_EVENT and self.mach_alpha_10 is None and math.isfinite(msg.true_mach):
            self.mach_alpha_10 = float(msg.true_mach)
        self._event(kind, t, float(msg.true_mach))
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

    # --- what the run looks like so far --------------------------------------------------------

    def alpha_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """(sim time ns, true alpha deg) of every /attitude/pitch message so far."""
        return np.asarray(self._alpha_t, dtype=np.int64), np.asarray(self._alpha_v, dtype=np.float64)

    def _in_model(self, t_ns) -> np.ndarray:
        t = np.asarray(t_ns, dtype=np.int64)
        if self.model_end_ns is None:
            return np.ones(t.shape, dtype=bool)
        return t <= self.model_end_ns

    def _mach_at(self, t_ns) -> np.ndarray:
        if not self._mach_t:
            return np.full(np.shape(t_ns), np.nan)
        return np.interp(
            np.asarray(t_ns, dtype=np.float64),
            np.asarray(self._mach_t, dtype=np.float64),
            np.asarray(self._mach_v, dtype=np.float64),
        )

    def trace(self) -> RunTrace:
        """The run so far as a RunTrace (alpha up to the parachute command, events with their Mach)."""
        t = np.asarray(self._alpha_t, dtype=np.int64)
        keep = self._in_model(t)
        alpha = np.asarray(self._alpha_v, dtype=np.float64)
        envelope = np.asarray(self._envelope_v, dtype=np.float64)
        sensed_t = np.asarray([s[0] for s in self._sensed], dtype=np.int64)
        sensed_v = np.asarray([s[1] for s in self._sensed], dtype=np.float64)
        sensed_keep = self._in_model(sensed_t)
        markers = []
        for kind in MARKERS:
            if kind not in self._events:
                continue
            t_ns, mach = self._events[kind]
            if mach is None:
                mach = float(self._mach_at([t_ns])[0]) if self._mach_t else None
            y = float(np.interp(t_ns, t.astype(np.float64), alpha)) if t.size else None
            if kind == "alpha_limit_exceeded" and y is not None:
                y = math.copysign(self.alpha_limit_deg, y)
            markers.append(Marker(kind, t_ns / 1e9, mach, y))
        crossing = self._events.get("alpha_limit_exceeded")
        end_s = None if self.model_end_ns is None else self.model_end_ns / 1e9
        end_mach = None
        if self.model_end_ns is not None and self._mach_t:
            end_mach = float(self._mach_at([self.model_end_ns])[0])
        last_t = max(self._alpha_t[-1] if self._alpha_t else 0, self._mach_t[-1] if self._mach_t else 0)
        return RunTrace(
            self.name,
            t[keep] / 1e9,
            self._mach_at(t[keep]),
            alpha[keep],
            envelope[keep],
            sensed_time_s=sensed_t[sensed_keep] / 1e9,
            sensed_mach=self._mach_at(sensed_t[sensed_keep]),
            sensed_alpha_deg=sensed_v[sensed_keep],
            markers=markers,
            mach_alpha_10=self.mach_alpha_10,
            time_alpha_10_s=None if crossing is None else crossing[0] / 1e9,
            model_end_s=end_s,
            model_end_mach=end_mach,
            last_time_s=last_t / 1e9 if (self._alpha_t or self._mach_t) else None,
            last_mach=self._mach_v[-1] if self._mach_v else None,
        )

    # --- output -------------------------------------------------------------------------------

    def flush(self, rec, *, final: bool = False) -> int:
        """Send everything buffered to `rec` as columns; returns the number of rows sent.

        Markers wait until true alpha has reached their time (their height is alpha there);
        final=True places the remaining ones at the last alpha known. Alpha-channel rows later
        than the parachute command are dropped (module docstring).
        """
        import rerun as rr

        rows = 0
        self._sensed_errors(final)
        self._cut_model_channels()
        logged_alpha = self._series.get(ALPHA_TRUE, ((), ()))[0]
        if logged_alpha:  # new true alpha: extend the limit lines to it
            limit_times = [logged_alpha[-1]]
            if self._limit_first_ns is None:
                self._limit_first_ns = logged_alpha[0]
                limit_times.insert(0, logged_alpha[0])
            for t in dict.fromkeys(limit_times):
                self._put(ALPHA_LIMIT, t, (self.alpha_limit_deg, -self.alpha_limit_deg))
        self._outside_model(final)
        self._place_markers(final)

        for entity, (times, values) in self._series.items():
            if not times:
                continue
            columns = rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64).ravel())
            if entity in PAIRED:
                columns = columns.partition([PAIRED[entity]] * len(times))
            rec.send_columns(self.entity(entity), indexes=[_time_column(times)], columns=columns)
            rows += len(times)
        self._series.clear()
        for kind, (times, values) in self._markers.items():
            if times:
                rec.send_columns(
                    self.entity(f"{ALPHA_EVENTS}/{kind}"),
                    indexes=[_time_column(times)],
                    columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
                )
                rows += len(times)
        self._markers.clear()
        times, texts, levels = self._log
        if times:
            rec.send_columns(
                self.entity(EVENT_LOG),
                indexes=[_time_column(times)],
                columns=rr.TextLog.columns(text=texts, level=levels),
            )
            rows += len(times)
        self._log = ([], [], [])
        if self.mach_plot and self._changed:
            self.draw_mach_plot(rec)
        return rows

    def draw_mach_plot(self, rec) -> None:
        """(Re)draw alpha against Mach and the summary from everything received so far (static)."""
        import rerun as rr

        from .machplot import ALPHA_MACH, alpha_mach_plot, log_limit, log_run, summary_markdown

        self._changed = False
        trace = self.trace()
        if trace.time_s.size == 0 or not self._mach_t:
            return
        plot = alpha_mach_plot([trace], self.alpha_limit_deg, origin=self.entity(ALPHA_MACH))
        plot.log_frame(rec)
        log_limit(rec, plot, self.alpha_limit_deg)
        log_run(rec, plot, trace, plot.path("run"))
        rec.log(
            self.entity(SUMMARY),
            rr.TextDocument(summary_markdown(trace, self.alpha_limit_deg), media_type="text/markdown"),
            static=True,
        )

    def _cut_model_channels(self) -> None:
        if self.model_end_ns is None:
            return
        for entity in MODEL_CHANNELS:
            times, values = self._series.get(entity, ([], []))
            if times and times[-1] > self.model_end_ns:
                keep = [i for i, t in enumerate(times) if t <= self.model_end_ns]
                self.dropped_after_model += len(times) - len(keep)
                self._series[entity] = ([times[i] for i in keep], [values[i] for i in keep])

    def _sensed_errors(self, final: bool) -> None:
        """sensed - true at the sensed sample's sim time, once the truth of that time is in."""
        if not self._pending_errors:
            return
        truth = {
            SENSED_ERROR_ALPHA: (self._alpha_t, self._alpha_v),
            SENSED_ERROR_MACH: (self._mach_t, self._mach_v),
        }
        keep = []
        arrays = {
            k: (np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64))
            for k, (t, v) in truth.items()
        }
        for entity, t, value in self._pending_errors:
            times, values = arrays[entity]
            if times.size == 0 or t > times[-1]:
                if not final:
                    keep.append((entity, t, value))
                continue
            if t < times[0]:
                continue
            self._put(entity, t, value - float(np.interp(t, times, values)))
        self._pending_errors = keep

    def _outside_model(self, final: bool) -> None:
        """The +-edge band over the time after the parachute command, once the run has ended."""
        if self._outside_logged or self.model_end_ns is None or not final:
            return
        last = max(self._alpha_t[-1] if self._alpha_t else 0, self._mach_t[-1] if self._mach_t else 0)
        if last <= self.model_end_ns:
            return
        from .trace import alpha_range_deg

        half = alpha_range_deg([self.trace()], self.alpha_limit_deg)
        for t in (self.model_end_ns, last):
            self._put(ALPHA_OUTSIDE_MODEL, t, (half, -half))
        self._outside_logged = True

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

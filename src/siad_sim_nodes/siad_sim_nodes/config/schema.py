"""The one parameter schema: every scenario and run parameter of siad-sim, defined once.

Each `Param` holds a parameter's dotted key (as written in a scenario file), its type, unit,
accepted range, default, whether campaigns may disperse it, and the ROS parameter(s) that carry
it to the nodes. Everything else is derived from this table:

- scenario validation (config.scenario): one line naming the dotted key and what is accepted,
  exit status 2, before any process starts;
- the command-line options that override scenario keys (`--siad`, `--rate`, `--set KEY=VALUE`,
  the damping options of `case`);
- every node's `ros__parameters` (config.rosparams) and the nodes' own declarations, with
  rclpy ParameterDescriptor ranges and `read_only` (no parameter supports a change mid-run: the
  physics and the flight software are configured once, before step 0, so a change through the
  parameter service is refused instead of accepted and ignored);
- the reverse mapping from a recorded params.yaml back to a scenario;
- the ranges of the Monte Carlo dispersions (config.dispersions).

No sentinels: "no cap" is a null in a scenario and an unset (statically typed, valueless)
ROS parameter; "no faults" is an empty list.

Ranges are the model's: what the tables, the equations and the integrators are built for
(sources in the `doc` of each entry). Relations between parameters (a window's min below its
max, rates whose periods are whole multiples of the physics step, ...) are checked where the
resolved run is assembled (config.scenario), by the same code the nodes run.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigurationError
from .values import finite, key_name, short

SIAD_TYPES = ("isotensoid", "tension_cone", "none")
SIAD_ALIASES = {"iso": "isotensoid", "tc": "tension_cone"}
POLICIES = ("mach_target", "alpha_guard", "combined")
FAULT_KINDS = ("dropout", "frozen", "bias_step")
FAULT_CHANNELS = ("mach", "alpha", "both")
MAX_FAULTS = 64

# ROS node names (one place; the orchestrator and the nodes use these)
CLOCK = "siad_clock"
TRAJECTORY = "siad_trajectory"
AERO = "siad_aero"
ATTITUDE = "siad_attitude"
SENSORS = "siad_sensors"
DEPLOY_LOGIC = "siad_deploy_logic"
RECORDER = "siad_recorder"
LOCKSTEP_NODES = (CLOCK, TRAJECTORY, AERO, ATTITUDE, SENSORS, DEPLOY_LOGIC)


@dataclass(frozen=True)
class Param:
    """One parameter. `key` is its dotted scenario key; `ros` the (node, ROS name) pairs."""

    key: str
    kind: str  # "float", "int", "bool", "str", "choice", "path", "faults", "strings", "mapping"
    default: Any
    unit: str = "1"
    doc: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    nullable: bool = False
    null_means: str = ""
    dispersible: bool = False
    ros: tuple[tuple[str, str], ...] = ()
    cli: str | None = None
    scenario: bool = True  # False: a run option (command line), not a scenario key

    # --- what is accepted ---------------------------------------------------------------

    def accepted(self) -> str:
        """'a number in [-1, 10] (1), or null (no cap)' and the like."""
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        if self.kind in ("float", "int"):
            what = "a number" if self.kind == "float" else "an integer"
            if self.low is not None and self.high is not None:
                lo = "(" if self.low_open else "["
                hi = ")" if self.high_open else "]"
                text = f"{what} in {lo}{_g(self.low)}, {_g(self.high)}{hi}{unit}"
            elif self.low is not None:
                text = f"{what} {'>' if self.low_open else '>='} {_g(self.low)}{unit}"
            else:
                text = f"a finite {what[2:] if what.startswith('a ') else what}{unit}"
        elif self.kind == "bool":
            text = "true or false"
        elif self.kind == "choice":
            text = "one of " + ", ".join(self.choices)
        elif self.kind == "path":
            text = "a file path"
        elif self.kind == "faults":
            text = f"a list of at most {MAX_FAULTS} fault windows {{kind, channel, start_s, end_s, bias}}"
        elif self.kind == "strings":
            text = "a list of strings"
        elif self.kind == "mapping":
            text = "a mapping"
        else:
            text = "a string"
        if self.nullable:
            text += f", or null ({self.null_means})" if self.null_means else ", or null"
        return text

    def check(self, value: Any, where: str = "", shown: str | None = None) -> Any:
        """VALUE normalized (ints to float for float parameters); ConfigurationError otherwise.

        The message is `WHERE KEY=VALUE: accepted is ...` (one line, the value shown short;
        SHOWN replaces KEY where the value was given under another name)."""
        try:
            return self._check(value, where)
        except ConfigurationError as exc:
            if shown is None:
                raise
            raise ConfigurationError(str(exc).replace(f"{where}{self.key}=", f"{where}{shown}=", 1)) from None

    def _check(self, value: Any, where: str) -> Any:
        if value is None:
            if self.nullable:
                return None
            self._fail(value, where)
        kind = self.kind
        if kind in ("float", "int"):
            # finite first: an int beyond a float's range, NaN and infinities never reach math;
            # the range is compared exactly (Python compares int with float exactly), so that
            # 2**63 is out of a range that ends at 2**63 - 1, although both round to one float
            if not finite(value) or not self._in_range(value):
                self._fail(value, where)
            if kind == "int" and not (isinstance(value, int) or float(value).is_integer()):
                self._fail(value, where)
            return int(value) if kind == "int" else float(value)
        if kind == "bool":
            if not isinstance(value, bool):
                self._fail(value, where)
            return value
        if kind == "choice":
            if isinstance(value, str) and self.key == "siad.type":
                value = SIAD_ALIASES.get(value, value)
            if not isinstance(value, str) or value not in self.choices:
                self._fail(value, where)
            return value
        if kind in ("str", "path"):
            if not isinstance(value, str) or (kind == "path" and not value) or "\x00" in value:
                self._fail(value, where)
            if len(value) > 4096:
                self._fail(value, where)
            return value
        if kind == "strings":
            if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
                self._fail(value, where)
            return list(value)
        if kind == "mapping":
            if not isinstance(value, dict):
                self._fail(value, where)
            return dict(value)
        if kind == "faults":
            return check_faults(value, f"{where}{self.key}")
        raise AssertionError(f"unknown parameter kind {kind!r}")

    def _in_range(self, x: float | int) -> bool:
        if self.low is not None and (x <= self.low if self.low_open else x < self.low):
            return False
        return self.high is None or (x < self.high if self.high_open else x <= self.high)

    def _fail(self, value: Any, where: str) -> None:
        raise ConfigurationError(f"{where}{self.key}={_short(value)}: accepted is {self.accepted()}")

    def outside_values(self) -> list[Any]:
        """Values just outside the accepted range (for the schema-walking tests)."""
        if self.kind not in ("float", "int"):
            return []
        out = []
        step = 1 if self.kind == "int" else None
        for bound, sign, is_open in ((self.low, -1, self.low_open), (self.high, 1, self.high_open)):
            if bound is None:
                continue
            if is_open:
                out.append(bound)
            else:
                delta = step or max(abs(bound) * 1e-6, 1e-9)
                out.append(bound + sign * delta)
        return out


def _g(x: float) -> str:
    return f"{x:g}"


def _short(value: Any) -> str:
    return short(value)


def check_faults(value: Any, key: str) -> list[dict]:
    """Validated fault windows: [{kind, channel, start_s, end_s (None = to the end), bias}]."""
    if value is None:
        return []
    if not isinstance(value, list) or len(value) > MAX_FAULTS:
        raise ConfigurationError(
            f"{key}: accepted is a list of at most {MAX_FAULTS} fault windows "
            "{kind, channel, start_s, end_s, bias}"
        )
    out = []
    for i, item in enumerate(value):
        where = f"{key}[{i}]"
        if not isinstance(item, dict):
            raise ConfigurationError(f"{where}: accepted is a mapping with keys {', '.join(FAULT_KEYS)}")
        for name in item:
            if name not in FAULT_KEYS:
                raise ConfigurationError(
                    f"{where}.{key_name(name)}: unknown key; accepted are {', '.join(FAULT_KEYS)}"
                )
        for required in ("kind", "channel", "start_s"):
            if required not in item:
                raise ConfigurationError(
                    f"{where}.{required}: missing; accepted is a fault with kind, channel and start_s"
                )
        window = {
            name: FAULT_FIELDS[name].check(item.get(name, FAULT_FIELDS[name].default), f"{where}.")
            for name in FAULT_KEYS
        }
        if window["end_s"] is not None and window["end_s"] <= window["start_s"]:
            raise ConfigurationError(
                f"{where}.end_s={window['end_s']!r}: accepted is a time > start_s = {window['start_s']!r} s, "
                "or null (until the end of the run)"
            )
        bias_limit = 20.0 if window["channel"] != "mach" else 2.0
        if window["channel"] == "both":
            bias_limit = 2.0
        if abs(window["bias"]) > bias_limit:
            unit = "deg" if window["channel"] == "alpha" else "(Mach, 1)"
            raise ConfigurationError(
                f"{where}.bias={window['bias']!r}: accepted is a number in "
                f"[-{bias_limit:g}, {bias_limit:g}] {unit} for channel {window['channel']}"
            )
        out.append(window)
    return out


FAULT_FIELDS = {
    "kind": Param("kind", "choice", None, choices=FAULT_KINDS),
    "channel": Param("channel", "choice", None, choices=FAULT_CHANNELS),
    "start_s": Param("start_s", "float", 0.0, "s", low=0.0, high=1e4),
    "end_s": Param(
        "end_s", "float", None, "s", low=0.0, high=1e4, nullable=True, null_means="until the end of the run"
    ),
    "bias": Param("bias", "float", 0.0, "channel unit", low=-20.0, high=20.0),
}
FAULT_KEYS = tuple(FAULT_FIELDS)


# --- the table -------------------------------------------------------------------------------


# fmt: off
# (a table: one entry per parameter, kept compact on purpose)
def _channel_params(channel: str) -> list[Param]:
    deg = channel == "alpha"
    unit = "deg" if deg else "1"
    big = 10.0 if deg else 1.0
    key = f"sensors.{channel}."

    def ros(name: str) -> tuple[tuple[str, str], ...]:
        return ((SENSORS, f"{channel}.{name}"),)

    return [
        Param(key + "rate_hz", "float", 50.0, "Hz", "output rate; its period must be a whole "
              "multiple of the physics step", low=0.0, high=1000.0, low_open=True, ros=ros("rate_hz")),
        Param(key + "latency_s", "float", 0.02, "s", "transport + processing delay; a whole "
              "multiple of the physics step", low=0.0, high=5.0, ros=ros("latency_s")),
        Param(key + "white_sigma", "float", 0.0, unit, "white noise, 1-sigma per output",
              low=0.0, high=big, dispersible=True, ros=ros("white_sigma")),
        Param(key + "gm_sigma", "float", 0.0, unit, "first-order Gauss-Markov noise, steady-state "
              "1-sigma", low=0.0, high=big, dispersible=True, ros=ros("gm_sigma")),
        Param(key + "gm_tau_s", "float", 10.0, "s", "Gauss-Markov correlation time",
              low=1e-3, high=1e4, dispersible=True, ros=ros("gm_tau_s")),
        Param(key + "bias", "float", 0.0, unit, "constant bias", low=-2.0 * big, high=2.0 * big,
              dispersible=True, ros=ros("bias")),
        Param(key + "scale_factor_error", "float", 0.0, "1", "fractional scale factor error "
              "(0.01 = +1 %)", low=-0.5, high=0.5, dispersible=True, ros=ros("scale_factor_error")),
        Param(key + "quantization", "float", 0.0, unit, "output resolution; 0 = none",
              low=0.0, high=big / 2.0, ros=ros("quantization")),
    ]


def _logic(name: str, kind: str, default: Any, unit: str = "1", doc: str = "", **kw: Any) -> Param:
    """A parameter of the built-in deploy logic (flight_software.deploy_logic)."""
    return Param(f"deploy_logic.{name}", kind, default, unit, doc, ros=((DEPLOY_LOGIC, name),), **kw)


PARAMS: tuple[Param, ...] = (
    Param("seed", "int", 0, "1", "base seed: sensor noise of a single run, and of every campaign "
          "run through (seed, run index)", low=0, high=2**63 - 1, ros=((SENSORS, "seed"),)),
    Param("name", "str", "", "", "the scenario's name (default: the file's stem)"),
    Param("description", "str", "", "", "free text"),
    # SIAD (paper Tables 2-3, inflation at the deploy command, 1 s in the paper)
    Param("siad.type", "choice", "isotensoid", "", "the SIAD (iso, tc accepted as short names)",
          choices=SIAD_TYPES, ros=((AERO, "siad"),), cli="--siad"),
    Param("siad.inflation_duration_s", "float", 1.0, "s", "inflation time (paper: 1 s); 0 = instant",
          low=0.0, high=30.0, dispersible=True, ros=((AERO, "inflation_duration_s"),)),
    # pitch damping parameterizations (paper Figs. 10-13, Eq. 16); core/damping.py
    Param("damping.cmq_max", "float", None, "1", "cap of the SIAD C_mq (Fig. 10)", low=-1.0,
          high=10.0, nullable=True, null_means="no cap", dispersible=True, ros=((AERO, "cmq_max"),),
          cli="--cmq-max"),
    Param("damping.scale", "float", 1.0, "1", "lambda: scale of the SIAD C_mq (Eq. 16, Fig. 11)",
          low=0.0, high=10.0, dispersible=True, ros=((AERO, "cmq_scale"),), cli="--cmq-scale"),
    Param("damping.delta_mach", "float", 0.0, "1", "shift of the instability onset down in Mach "
          "(Fig. 12)", low=-3.0, high=3.0, dispersible=True, ros=((AERO, "cmq_delta_mach"),),
          cli="--cmq-dmach"),
    Param("damping.delta_alpha_deg", "float", 0.0, "deg", "shift of the zero-alpha C_mq peak "
          "(Fig. 13)", low=0.0, high=20.0, dispersible=True, ros=((AERO, "cmq_delta_alpha_deg"),),
          cli="--cmq-dalpha"),
    # initial state (paper Table 1); Mach within the aero tables (0.5-6.5), alpha within the
    # C_mq table (|alpha| <= 30 deg)
    Param("initial.mach", "float", 6.0, "1", "initial Mach (paper: 6)", low=0.6, high=6.5,
          dispersible=True, ros=((TRAJECTORY, "initial_mach"),)),
    Param("initial.altitude", "float", 13_500.0, "m", "initial altitude (paper: 13.5 km)",
          low=0.0, high=100_000.0, dispersible=True, ros=((TRAJECTORY, "initial_altitude"),)),
    Param("initial.flight_path_angle_deg", "float", 0.0, "deg", "initial flight-path angle, "
          "negative below the horizon (paper: 0)", low=-90.0, high=90.0, dispersible=True,
          ros=((TRAJECTORY, "initial_flight_path_angle_deg"),)),
    Param("initial.alpha_deg", "float", 2.0, "deg", "initial angle of attack (paper: 2 deg)",
          low=-30.0, high=30.0, dispersible=True,
          ros=((AERO, "initial_alpha_deg"), (ATTITUDE, "initial_alpha_deg"))),
    Param("initial.alpha_dot_deg", "float", 0.0, "deg/s", "initial pitch rate (paper: 0)",
          low=-1000.0, high=1000.0, dispersible=True, ros=((ATTITUDE, "initial_alpha_dot_deg"),)),
    # atmosphere (core/atmosphere.py: NASA Glenn Mars model, or a tabulated profile)
    Param("atmosphere.model", "choice", "glenn", "", "glenn (formula) or tabulated (a CSV profile)",
          choices=("glenn", "tabulated"), ros=((TRAJECTORY, "atmosphere"),)),
    Param("atmosphere.table", "path", None, "", "CSV profile (altitude_m, temperature_K, "
          "pressure_Pa, density_kg_m3), relative to the scenario file", nullable=True,
          null_means="none; required with model tabulated", ros=((TRAJECTORY, "atmosphere_table"),)),
    Param("atmosphere.density_scale", "float", 1.0, "1", "density factor on the profile",
          low=0.1, high=10.0, dispersible=True, ros=((TRAJECTORY, "density_scale"),)),
    # rates: the lockstep step and the flight software's tick
    Param("rates.physics_hz", "float", 100.0, "Hz", "lockstep rate (dt = 1 / rate): the Euler "
          "trajectory step and the pitch-coefficient node spacing", low=10.0, high=1000.0,
          ros=tuple((n, "rate_hz") for n in LOCKSTEP_NODES), cli="--rate"),
    Param("rates.deploy_logic_hz", "float", 20.0, "Hz", "the flight software's tick rate; its "
          "period must be a whole multiple of dt", low=0.0, high=1000.0, low_open=True,
          ros=((DEPLOY_LOGIC, "logic_rate_hz"),)),
    # sensors (core/sensors.py)
    *_channel_params("mach"),
    *_channel_params("alpha"),
    Param("sensors.faults", "faults", [], "", "injected fault windows (core/sensors.py)",
          ros=((SENSORS, "faults"),)),
    # the built-in deploy logic (flight_software/deploy_logic.py explains each one)
    _logic("policy", "choice", "combined", "", "parachute policy", choices=POLICIES),
    _logic("siad_arm_mach", "float", 5.5, "1", low=0.0, high=10.0, low_open=True),
    _logic("siad_mach", "float", 5.0, "1", low=0.0, high=10.0, low_open=True),
    _logic("siad_persistence", "int", 3, "ticks", low=1, high=100),
    _logic("mach_target", "float", 2.0, "1", low=0.0, high=10.0, low_open=True),
    _logic("chute_window_min_mach", "float", 1.1, "1", low=0.0, high=10.0, low_open=True),
    _logic("chute_window_max_mach", "float", 2.6, "1", low=0.0, high=10.0, low_open=True),
    _logic("chute_persistence", "int", 3, "ticks", low=1, high=100),
    _logic("alpha_guard_deg", "float", 5.0, "deg", low=0.0, high=90.0, low_open=True),
    _logic("envelope_window_s", "float", 1.0, "s", low=0.0, high=10.0, low_open=True),
    _logic("spike_filter_samples", "int", 3, "samples", "odd", low=1, high=15),
    _logic("staleness_limit_s", "float", 0.5, "s", low=0.0, high=60.0, low_open=True),
    _logic("frozen_samples", "int", 25, "samples", "0 = off", low=0, high=100_000),
    _logic("mach_jump_limit", "float", 0.1, "1", low=0.0, high=10.0, low_open=True),
    _logic("mach_max_rate", "float", 1.0, "1/s", low=0.0, high=100.0),
    _logic("mach_jump_samples", "int", 5, "samples", low=1, high=1000),
    _logic("siad_backup_time_s", "float", 7.2, "s", low=0.0, high=3600.0),
    _logic("chute_backup_delay_s", "float", 11.0, "s", low=0.0, high=3600.0, low_open=True),
    # end conditions
    Param("end.mach_floor", "float", 0.8, "1", "the run ends below this Mach", low=0.3, high=5.0,
          ros=((TRAJECTORY, "mach_floor"),)),
    Param("end.min_altitude", "float", 0.0, "m", "the run ends below this altitude (ground)",
          low=-10_000.0, high=100_000.0, ros=((TRAJECTORY, "min_altitude"),)),
    Param("end.max_time", "float", 600.0, "s", "the run ends at this sim time", low=0.0,
          high=3600.0, low_open=True, ros=((TRAJECTORY, "max_time"),)),
    Param("end.chute_margin_s", "float", 1.0, "s", "sim time the graph runs on after the "
          "parachute command (outside the pitch model)", low=0.0, high=60.0,
          ros=((TRAJECTORY, "parachute_margin_s"),)),
    # the model's limits and the pitch integrator (core/pitch.py)
    Param("model.alpha_limit_deg", "float", 10.0, "deg", "the |alpha| limit of the figure of "
          "merit (Phoenix parachute limit, paper)", low=0.1, high=89.0,
          ros=((ATTITUDE, "alpha_limit_deg"),)),
    Param("model.static_model", "choice", "linear", "", "static moment and lift in alpha: "
          "linear (the paper's Eq. 4) or newtonian (modified-Newtonian shape, large alpha)",
          choices=("linear", "newtonian"), ros=((ATTITUDE, "static_model"),)),
    Param("model.pitch_rtol", "float", 1e-6, "1", "RK45 relative tolerance of the pitch equation",
          low=1e-12, high=1e-2, ros=((ATTITUDE, "rtol"),)),
    Param("model.pitch_atol", "float", 1e-12, "rad", "RK45 absolute tolerance of the pitch "
          "equation", low=1e-20, high=1e-3, ros=((ATTITUDE, "atol"),)),
    # run settings: command line only
    Param("run.ack_timeout_s", "float", 2.0, "s", "stop the run when a lockstep participant has "
          "not answered for this long (wall time)", low=0.1, high=600.0, scenario=False,
          ros=((CLOCK, "ack_timeout_s"),), cli="--ack-timeout"),
    Param("run.start_timeout_s", "float", 60.0, "s", "stop the run when the graph is not connected "
          "after this long (wall time)", low=1.0, high=3600.0, scenario=False,
          ros=((CLOCK, "start_timeout_s"),), cli="--start-timeout"),
    Param("run.realtime_factor", "float", None, "1", "pace sim time to the wall clock at this "
          "factor (1 = real time)", low=0.0, high=1000.0, low_open=True, nullable=True,
          null_means="lockstep, as fast as possible", scenario=False,
          ros=((CLOCK, "realtime_factor"),), cli="--realtime"),
    Param("run.recorder_flush_s", "float", 1.0, "s", "wall seconds between the recorder's chunk "
          "flushes", low=0.0, high=60.0, low_open=True, scenario=False,
          ros=((RECORDER, "flush_interval_s"),), cli="--recorder-flush"),
    Param("run.fsw_tick_timeout_s", "float", 1.0, "s", "wall time a flight-software plug-in may "
          "take for one tick", low=0.001, high=600.0, scenario=False,
          ros=((DEPLOY_LOGIC, "tick_timeout_s"),), cli="--fsw-tick-timeout"),
)
# fmt: on

BY_KEY: dict[str, Param] = {p.key: p for p in PARAMS}
SCENARIO_KEYS = tuple(p.key for p in PARAMS if p.scenario)
LOGIC_KEYS = tuple(p.key for p in PARAMS if p.key.startswith("deploy_logic."))
DISPERSIBLE = tuple(p.key for p in PARAMS if p.dispersible)


def param(key: str) -> Param:
    return BY_KEY[key]


def defaults(keys: Iterable[str] | None = None) -> dict[str, Any]:
    """{key: default} of KEYS (default: every parameter); lists copied."""
    out = {}
    for key in keys if keys is not None else BY_KEY:
        default = BY_KEY[key].default
        out[key] = list(default) if isinstance(default, list) else default
    return out


def node_params(node: str) -> list[tuple[Param, str]]:
    """(parameter, ROS name) of every schema parameter node NODE declares."""
    return [(p, ros_name) for p in PARAMS for n, ros_name in p.ros if n == node]


def section_keys(section: str) -> tuple[str, ...]:
    """The second-level names of SECTION ('damping' -> ('cmq_max', 'scale', ...))."""
    prefix = section + "."
    names: list[str] = []
    for p in PARAMS:
        if p.scenario and p.key.startswith(prefix):
            name = p.key[len(prefix) :].split(".")[0]
            if name not in names:
                names.append(name)
    return tuple(names)

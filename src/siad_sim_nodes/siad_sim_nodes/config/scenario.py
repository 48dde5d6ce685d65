"""Scenario files: one YAML that drives a single run (`siad-sim run`) or a campaign.

Strict: every mapping rejects unknown keys, every number is checked, and every
error is a ConfigurationError whose message names the offending key by its
dotted path (e.g. `dispersions.sensors.mach.bias.sigma`) and says what is
accepted. The schema is documented in scenarios/README.md; in short:

    seed: 7                      # base seed (int >= 0)
    name: ...                    # optional, defaults to the file's stem
    description: ...             # optional
    siad: {type: isotensoid, inflation_duration_s: 1.0}   # or just: siad: isotensoid
    damping: {cmq_max: null, scale: 1.0, delta_mach: 0.0, delta_alpha_deg: 0.0}
    initial: {mach: 6.0, altitude: 13500.0, flight_path_angle_deg: 0.0, alpha_deg: 2.0,
              alpha_dot_deg: 0.0}
    atmosphere: {model: glenn, table: null, density_scale: 1.0}
    rates: {physics_hz: 100, deploy_logic_hz: 20}
    sensors: {mach: {...ChannelConfig...}, alpha: {...}, faults: [{kind, channel, start_s, end_s, bias}]}
    deploy_logic: {policy: combined, ...DeployLogicParameters...}   # policy is required
    end: {mach_floor: 0.8, min_altitude: 0.0, max_time: 600.0, chute_margin_s: 1.0}
    requirements: {...} or "path/to/requirements.yaml"
    dispersions: {...} or "path/to/dispersions.yaml"

Every section but deploy_logic.policy is optional and defaults to the paper's
nominal case (Table 1 initial state, SIAD at Mach 5) with ideal sensors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ..core import CaseConfig, DampingParameterization, EndConditions, InitialState
from ..core.sensors import CHANNELS, ChannelConfig, FaultWindow, SensorConfig
from ..errors import ConfigurationError
from ..flight_software import POLICIES, DeployLogicParameters
from ..yamlio import load_yaml_file

TOP_LEVEL = (
    "seed",
    "name",
    "description",
    "siad",
    "damping",
    "initial",
    "atmosphere",
    "rates",
    "sensors",
    "deploy_logic",
    "end",
    "requirements",
    "dispersions",
)
SIAD_KEYS = ("type", "inflation_duration_s")
SIAD_TYPES = ("isotensoid", "tension_cone", "none")
DAMPING_KEYS = tuple(f.name for f in fields(DampingParameterization))
INITIAL_KEYS = tuple(f.name for f in fields(InitialState))
ATMOSPHERE_KEYS = ("model", "table", "density_scale")
RATES_KEYS = ("physics_hz", "deploy_logic_hz")
SENSOR_KEYS = CHANNELS + ("faults",)
CHANNEL_KEYS = tuple(f.name for f in fields(ChannelConfig))
FAULT_KEYS = ("kind", "channel", "start_s", "end_s", "bias")
LOGIC_KEYS = tuple(
    f.name for f in fields(DeployLogicParameters) if f.name not in ("logic_rate_hz", "physics_dt")
)
END_KEYS = ("mach_floor", "min_altitude", "max_time", "chute_margin_s")


# --- small strict readers ------------------------------------------------------------------------


def mapping(value, key: str, allowed) -> dict:
    """value as a dict whose keys are all in allowed; ConfigurationError naming the key otherwise."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigurationError(
            f"{key}: accepted is a mapping with keys {', '.join(allowed)}; got {type(value).__name__}"
        )
    for name in value:
        if name not in allowed:
            where = f"{key}.{name}" if key else str(name)
            raise ConfigurationError(f"{where}: unknown key; accepted are {', '.join(allowed)}")
    return value


def number(value, key: str, low=None, high=None, low_open=False, nullable=False):
    if value is None and nullable:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigurationError(
            f"{key}={value!r}: accepted is a finite number" + (" or null" if nullable else "")
        )
    if low is not None and (value <= low if low_open else value < low):
        raise ConfigurationError(f"{key}={value!r}: accepted is a number {'>' if low_open else '>='} {low:g}")
    if high is not None and value > high:
        raise ConfigurationError(f"{key}={value!r}: accepted is a number <= {high:g}")
    return float(value)


def integer(value, key: str, low=None, high=None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigurationError(f"{key}={value!r}: accepted is an integer")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ConfigurationError(f"{key}={value!r}: accepted is an integer in [{low}, {high}]")
    return int(value)


def text(value, key: str, choices=None) -> str:
    if not isinstance(value, str):
        raise ConfigurationError(
            f"{key}={value!r}: accepted is a string" + (f", one of {', '.join(choices)}" if choices else "")
        )
    if choices is not None and value not in choices:
        raise ConfigurationError(f"{key}={value!r}: accepted are {', '.join(choices)}")
    return value


def read_yaml(path: Path, what: str):
    """The YAML document at PATH, read within bounds (yamlio); errors name WHAT and PATH."""
    return load_yaml_file(path, what)


def section_or_file(value, key: str, base: Path):
    """An inline mapping, or a string naming a YAML file (relative to the scenario) holding it.

    The file holds the mapping itself, or the mapping under a single top-level `key`.
    """
    if isinstance(value, str):
        path = (base / value) if not Path(value).is_absolute() else Path(value)
        data = read_yaml(path, f"{key} file")
        if isinstance(data, dict) and list(data) == [key]:
            data = data[key]
        if data is not None and not isinstance(data, dict):
            raise ConfigurationError(f"{key} file {path}: accepted is a YAML mapping")
        return data or {}, str(path)
    return value, None


def _core(section: str, build):
    """Run a core constructor, prefixing its error with the scenario section."""
    try:
        return build()
    except ConfigurationError as exc:
        message = str(exc)
        if message.startswith(section):
            raise
        raise ConfigurationError(f"{section}: {message}") from None


# --- the resolved run ------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs, fully resolved (no dispersions left)."""

    index: int  # run index in the campaign (0 for a single run)
    case: CaseConfig
    sensors: SensorConfig  # its seed is the run's sensor seed
    deploy: DeployLogicParameters
    chute_margin_s: float  # s the graph keeps running after the parachute command
    dispersed: dict = field(default_factory=dict)  # dotted path -> value drawn for this run
    scenario_name: str = ""

    @property
    def sensor_seed(self) -> int:
        return int(self.sensors.seed)

    def to_scenario(self) -> dict:
        """This run as a scenario mapping (no dispersions, no requirements): what
        `siad-sim run` takes to reproduce exactly this run in the ROS graph."""
        c, s, d = self.case, self.sensors, self.deploy
        logic = {k: v for k, v in d.to_parameters().items() if k in LOGIC_KEYS}
        return {
            "seed": int(s.seed),
            "name": f"{self.scenario_name}#{self.index}",
            "siad": {"type": c.siad or "none", "inflation_duration_s": c.inflation_duration},
            "damping": {k: getattr(c.damping, k) for k in DAMPING_KEYS},
            "initial": {k: getattr(c.initial, k) for k in INITIAL_KEYS},
            "atmosphere": {
                "model": c.atmosphere,
                "table": c.atmosphere_table,
                "density_scale": c.density_scale,
            },
            "rates": {"physics_hz": 1.0 / c.dt, "deploy_logic_hz": d.logic_rate_hz},
            "sensors": {
                **{ch: {k: getattr(getattr(s, ch), k) for k in CHANNEL_KEYS} for ch in CHANNELS},
                "faults": [
                    {
                        "kind": f.kind,
                        "channel": f.channel,
                        "start_s": f.start_s,
                        "end_s": f.end_s,
                        "bias": f.bias,
                    }
                    for f in s.faults
                ],
            },
            "deploy_logic": logic,
            "end": {
                "mach_floor": c.end.mach_floor,
                "min_altitude": c.end.min_altitude,
                "max_time": c.end.max_time,
                "chute_margin_s": self.chute_margin_s,
            },
        }


def derived_seed(base: int, run: int, stream: int) -> int:
    """A 63-bit seed for one stream of one run, from the scenario's base seed (stable)."""
    state = np.random.SeedSequence([int(base), int(run), int(stream)]).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


SENSOR_STREAM = 0x5E45  # stream id of the sensor seed


@dataclass
class Scenario:
    """A loaded, validated scenario file."""

    name: str
    description: str
    seed: int
    base: RunSpec  # the nominal run (sensor seed = seed)
    requirements: object  # campaign.requirements.Requirements or None
    dispersions: object  # campaign.dispersions.Dispersions
    path: str | None = None
    sources: dict = field(default_factory=dict)  # section -> file it came from

    def nominal(self) -> RunSpec:
        """The single run of `siad-sim run`: nominal values, sensor seed = the scenario's seed."""
        return self.base

    def run(self, index: int) -> RunSpec:
        """Campaign run `index`: dispersions drawn from (seed, index); its own sensor seed."""
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ConfigurationError(f"run index {index!r}: accepted is an integer >= 0")
        values = self.dispersions.draw(self.seed, index)
        spec = apply_values(self.base, values)
        sensors = replace(spec.sensors, seed=derived_seed(self.seed, index, SENSOR_STREAM))
        return replace(spec, index=index, sensors=sensors, dispersed=values)

    def runs(self, count: int) -> list[RunSpec]:
        return [self.run(i) for i in range(count)]


def apply_values(spec: RunSpec, values: dict) -> RunSpec:
    """A RunSpec with dispersed values (dotted paths) substituted; validates the result."""
    case, sensors = spec.case, spec.sensors
    by_section: dict = {}
    for path, value in values.items():
        head, _, rest = path.partition(".")
        by_section.setdefault(head, {})[rest] = value
    try:
        if "atmosphere" in by_section:
            case = replace(case, density_scale=by_section["atmosphere"]["density_scale"])
        if "initial" in by_section:
            case = replace(case, initial=replace(case.initial, **by_section["initial"]))
        if "damping" in by_section:
            case = replace(case, damping=replace(case.damping, **by_section["damping"]))
        if "sensors" in by_section:
            channels = {}
            for rest, value in by_section["sensors"].items():
                channel, _, name = rest.partition(".")
                channels.setdefault(channel, {})[name] = value
            sensors = replace(
                sensors, **{ch: replace(getattr(sensors, ch), **kw) for ch, kw in channels.items()}
            )
    except ConfigurationError as exc:
        raise ConfigurationError(f"dispersions: a drawn value is not accepted: {exc}") from None
    return replace(spec, case=case, sensors=sensors)


# --- loading ---------------------------------------------------------------------------------------


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file (see the module docstring)."""
    path = Path(path)
    data = read_yaml(path, "scenario")
    if not isinstance(data, dict):
        raise ConfigurationError(
            f"scenario {path}: accepted is a YAML mapping with keys {', '.join(TOP_LEVEL)}"
        )
    return scenario_from_dict(data, base_dir=path.parent, name=path.stem, path=str(path))


def scenario_from_dict(
    data: dict,
    base_dir=".",
    name: str = "scenario",
    path: str | None = None,
    require_requirements: bool = False,
) -> Scenario:
    from .dispersions import parse_dispersions
    from .requirements import parse_requirements

    base_dir = Path(base_dir)
    data = mapping(data, "", TOP_LEVEL)
    seed = integer(data.get("seed", 0), "seed", 0, 2**63 - 1)
    name = text(data.get("name", name), "name")
    description = text(data.get("description", ""), "description")

    # siad
    siad_value = data.get("siad", {"type": "isotensoid"})
    if isinstance(siad_value, str):
        siad_value = {"type": siad_value}
    siad = mapping(siad_value, "siad", SIAD_KEYS)
    siad_type = text(siad.get("type", "isotensoid"), "siad.type", SIAD_TYPES)
    inflation = number(siad.get("inflation_duration_s", 1.0), "siad.inflation_duration_s", 0.0, 30.0)

    damping_map = mapping(data.get("damping"), "damping", DAMPING_KEYS)
    damping_values = {k: number(v, f"damping.{k}", nullable=(k == "cmq_max")) for k, v in damping_map.items()}
    damping = _core("damping", lambda: DampingParameterization(**damping_values))

    initial_map = mapping(data.get("initial"), "initial", INITIAL_KEYS)
    initial = InitialState(**{k: number(v, f"initial.{k}") for k, v in initial_map.items()})

    atmosphere = mapping(data.get("atmosphere"), "atmosphere", ATMOSPHERE_KEYS)
    model = text(atmosphere.get("model", "glenn"), "atmosphere.model", ("glenn", "tabulated"))
    table = atmosphere.get("table")
    if table is not None:
        table = text(table, "atmosphere.table")
        table = str(base_dir / table) if not Path(table).is_absolute() else table
    if model == "tabulated" and table is None:
        raise ConfigurationError(
            "atmosphere.table: missing; accepted is the path of a CSV profile "
            "when atmosphere.model is tabulated"
        )
    density_scale = number(
        atmosphere.get("density_scale", 1.0), "atmosphere.density_scale", 0.0, 10.0, low_open=True
    )

    rates = mapping(data.get("rates"), "rates", RATES_KEYS)
    physics_hz = number(rates.get("physics_hz", 100.0), "rates.physics_hz", 1.0, 10_000.0)
    dt = 1.0 / physics_hz
    logic_hz = number(
        rates.get("deploy_logic_hz", 20.0), "rates.deploy_logic_hz", 0.0, physics_hz, low_open=True
    )

    end = mapping(data.get("end"), "end", END_KEYS)
    end_values = {
        k: number(end[k], f"end.{k}") for k in ("mach_floor", "min_altitude", "max_time") if k in end
    }
    end_conditions = _core("end", lambda: EndConditions(**end_values))
    margin = number(end.get("chute_margin_s", 1.0), "end.chute_margin_s", 0.0, 60.0)

    case = _core(
        "scenario",
        lambda: CaseConfig(
            siad=None if siad_type == "none" else siad_type,
            damping=damping,
            initial=initial,
            dt=dt,
            inflation_duration=inflation,
            end=end_conditions,
            atmosphere=model,
            atmosphere_table=table,
            density_scale=density_scale,
        ),
    )

    sensors = parse_sensors(data.get("sensors"), dt, seed)

    logic_map = mapping(data.get("deploy_logic"), "deploy_logic", LOGIC_KEYS)
    if "policy" not in logic_map:
        raise ConfigurationError(f"deploy_logic.policy: missing; accepted are {', '.join(POLICIES)}")
    text(logic_map["policy"], "deploy_logic.policy", POLICIES)
    logic_values = {}
    for key, value in logic_map.items():
        default = getattr(DeployLogicParameters, key)
        if key == "policy":
            logic_values[key] = value
        elif isinstance(default, int):
            logic_values[key] = integer(value, f"deploy_logic.{key}")
        else:
            logic_values[key] = number(value, f"deploy_logic.{key}")
    deploy = DeployLogicParameters(logic_rate_hz=logic_hz, physics_dt=dt, **logic_values)
    check_timing(sensors, deploy)

    sources = {}
    req_value, sources["requirements"] = section_or_file(data.get("requirements"), "requirements", base_dir)
    if require_requirements and req_value is None:
        raise ConfigurationError(
            "requirements: missing; a campaign needs a requirements section (inline or a file name)"
        )
    requirements = parse_requirements(req_value) if req_value is not None else None
    disp_value, sources["dispersions"] = section_or_file(data.get("dispersions"), "dispersions", base_dir)
    base = RunSpec(0, case, sensors, deploy, margin, {}, name)
    dispersions = parse_dispersions(disp_value, base)
    return Scenario(
        name,
        description,
        seed,
        base,
        requirements,
        dispersions,
        path,
        {k: v for k, v in sources.items() if v},
    )


def parse_sensors(value, dt: float, seed: int) -> SensorConfig:
    sensors = mapping(value, "sensors", SENSOR_KEYS)
    channels = {}
    for ch in CHANNELS:
        values = mapping(sensors.get(ch), f"sensors.{ch}", CHANNEL_KEYS)
        channels[ch] = ChannelConfig(**{k: number(v, f"sensors.{ch}.{k}") for k, v in values.items()})
    faults_value = sensors.get("faults") or []
    if not isinstance(faults_value, list):
        raise ConfigurationError(
            f"sensors.faults: accepted is a list of fault windows ({', '.join(FAULT_KEYS)})"
        )
    faults = []
    for i, item in enumerate(faults_value):
        key = f"sensors.faults[{i}]"
        item = mapping(item, key, FAULT_KEYS)
        for required in ("kind", "channel", "start_s"):
            if required not in item:
                raise ConfigurationError(
                    f"{key}.{required}: missing; a fault needs kind, channel and start_s"
                )
        faults.append(
            FaultWindow(
                text(item["kind"], f"{key}.kind"),
                text(item["channel"], f"{key}.channel"),
                number(item["start_s"], f"{key}.start_s"),
                number(item.get("end_s"), f"{key}.end_s", nullable=True),
                number(item.get("bias", 0.0), f"{key}.bias"),
            )
        )
    return SensorConfig(channels["mach"], channels["alpha"], tuple(faults), dt, seed)


def check_timing(sensors: SensorConfig, deploy: DeployLogicParameters) -> None:
    """The staleness limit must exceed what healthy sensors and the logic's ticks can produce."""
    for ch in CHANNELS:
        gap = sensors.output_period(ch) + deploy.logic_period_steps * deploy.physics_dt
        if deploy.staleness_limit_s <= gap:
            raise ConfigurationError(
                f"deploy_logic.staleness_limit_s={deploy.staleness_limit_s!r}: accepted is more than "
                f"the sensors.{ch} output period plus one logic period ({gap:g} s), or a healthy "
                "sensor would be declared stale"
            )


def default_scenario() -> Scenario:
    """The scenario of `siad-sim run` without a file: the nominal isotensoid mission."""
    return scenario_from_dict({"deploy_logic": {"policy": "combined"}}, name="nominal")

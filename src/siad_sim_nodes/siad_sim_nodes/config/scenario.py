"""Scenario files: one YAML that drives a single run (`siad-sim run`) or a campaign.

A scenario is a nested mapping whose leaves are the parameters of config/schema.py, plus the
`deploy_logic` section (fsw/spec.py), `requirements` and `dispersions` (inline or a file name,
relative to the scenario). Loading is strict and happens before anything starts:

1. the YAML is read within bounds (yamlio: no aliases, size and depth caps, UTF-8);
2. every mapping rejects unknown keys; every leaf is checked against its schema entry;
3. command-line overrides (`--set KEY=VALUE`, `--siad`, `--rate`, `--fsw ...`) are applied to
   the nested mapping, so they are checked exactly like the file;
4. the resolved run is assembled from the flat {dotted key: value} mapping by the core's own
   constructors, which check the relations between parameters (rates that are whole multiples
   of the step, a parachute window below the SIAD Mach, ...), and the atmosphere is loaded.

Every error is one ConfigurationError line naming the file and the dotted key and saying what is
accepted (`scenario s.yaml: damping.cmq_max=20.0: accepted is a number in [-1, 10], or null
(no cap)`). The sections and their keys are listed in scenarios/README.md; every section is
optional and defaults to the paper's nominal case (Table 1, SIAD at Mach 5) with ideal sensors,
except that `deploy_logic` must name the flight software (a policy for the built-in one).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..core import CaseConfig, DampingParameterization, EndConditions, InitialState
from ..core.atmosphere import make_atmosphere
from ..core.sensors import CHANNELS, ChannelConfig, FaultWindow, SensorConfig
from ..errors import ConfigurationError
from ..flight_software import DeployLogicParameters
from ..fsw.spec import BUILTIN, FswSpec, external_spec, plugin_spec
from ..yamlio import load_yaml_file, load_yaml_text
from . import schema
from .values import mapping, short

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
    "model",
    "requirements",
    "dispersions",
)
SECTIONS = ("siad", "damping", "initial", "atmosphere", "rates", "end", "model")
CHANNEL_KEYS = tuple(f.name for f in ChannelConfig.__dataclass_fields__.values())
LOGIC_NAMES = tuple(k.split(".", 1)[1] for k in schema.LOGIC_KEYS)
DEPLOY_FORMS = ("plugin", "params", "external")
SENSOR_STREAM = 0x5E45  # stream id of the sensor seed


def read_yaml(path: Path, what: str) -> Any:
    """The YAML document at PATH, read within bounds (yamlio); errors name WHAT and PATH."""
    return load_yaml_file(path, what)


def section_or_file(value: Any, key: str, base: Path) -> tuple[Any, str | None]:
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


# --- the resolved run --------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs, fully resolved (no dispersions left).

    `values` is the flat {dotted schema key: value} mapping the run was built from (its
    `seed` is this run's sensor seed); `case`, `sensors` and `deploy` are the core objects
    built from it; `fsw` names the flight software under test."""

    index: int  # run index in the campaign (0 for a single run)
    case: CaseConfig
    sensors: SensorConfig  # its seed is the run's sensor seed
    deploy: DeployLogicParameters  # the built-in logic's parameters and the tick rate
    chute_margin_s: float  # s the graph keeps running after the parachute command
    dispersed: dict = field(default_factory=dict)  # dotted path -> value drawn for this run
    scenario_name: str = ""
    values: dict = field(default_factory=dict)
    fsw: FswSpec = field(default_factory=FswSpec)

    @property
    def sensor_seed(self) -> int:
        return int(self.sensors.seed)

    def to_scenario(self) -> dict:
        """This run as a scenario mapping (no dispersions, no requirements): what
        `siad-sim run` takes to reproduce exactly this run in the ROS graph."""
        data = nest({k: v for k, v in self.values.items() if k not in ("name", "description")})
        data["name"] = f"{self.scenario_name}#{self.index}"
        logic = data.pop("deploy_logic")
        if self.fsw.kind == "builtin":
            data["deploy_logic"] = logic
        else:
            data["deploy_logic"] = self.fsw.to_scenario()
        return data


def nest(flat: dict) -> dict:
    """{a.b.c: v} -> {a: {b: {c: v}}} (lists copied)."""
    out: dict = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for name in parents:
            node = node.setdefault(name, {})
        node[leaf] = copy.deepcopy(value)
    return out


def derived_seed(base: int, run: int, stream: int) -> int:
    """A 63-bit seed for one stream of one run, from the scenario's base seed (stable)."""
    state = np.random.SeedSequence([int(base), int(run), int(stream)]).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


@dataclass
class Scenario:
    """A loaded, validated scenario file."""

    name: str
    description: str
    seed: int
    base: RunSpec  # the nominal run (sensor seed = seed)
    requirements: object  # config.requirements.Requirements or None
    dispersions: object  # config.dispersions.Dispersions
    path: str | None = None
    sources: dict = field(default_factory=dict)  # section -> file it came from

    def nominal(self) -> RunSpec:
        """The single run of `siad-sim run`: nominal values, sensor seed = the scenario's seed."""
        return self.base

    def run(self, index: int) -> RunSpec:
        """Campaign run `index`: dispersions drawn from (seed, index); its own sensor seed."""
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ConfigurationError(f"run index {index!r}: accepted is an integer >= 0")
        drawn = self.dispersions.draw(self.seed, index)
        values = {**self.base.values, **drawn, "seed": derived_seed(self.seed, index, SENSOR_STREAM)}
        try:
            spec = build_spec(values, self.base.fsw, self.name, index)
        except ConfigurationError as exc:
            raise ConfigurationError(f"dispersions: a drawn value is not accepted: {exc}") from None
        return replace(spec, dispersed=drawn)

    def runs(self, count: int) -> list[RunSpec]:
        return [self.run(i) for i in range(count)]


def apply_values(spec: RunSpec, values: dict) -> RunSpec:
    """A RunSpec with some values (dotted schema keys) substituted; validates the result."""
    for key, value in values.items():
        if key not in schema.BY_KEY:
            raise ConfigurationError(f"{key}: unknown key; accepted are the keys of the schema")
        values = {**values, key: schema.BY_KEY[key].check(value)}
    return build_spec({**spec.values, **values}, spec.fsw, spec.scenario_name, spec.index)


# --- overrides ---------------------------------------------------------------------------------


def parse_override(text: str) -> tuple[str, Any]:
    """`KEY=VALUE` of `--set`: a dotted scenario key and a YAML value (`null`, `2.5`, `tc`)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigurationError(f"--set {short(text)}: accepted is KEY=VALUE, e.g. damping.cmq_max=1.5")
    if key not in schema.SCENARIO_KEYS:
        close = [k for k in schema.SCENARIO_KEYS if k.split(".")[-1] == key.split(".")[-1]]
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise ConfigurationError(
            f"--set {short(key)}: unknown key{hint}; accepted are the dotted keys of scenarios/README.md"
        )
    value = load_yaml_text(raw, f"--set {key}", max_bytes=4096, max_depth=4)
    return key, value


def apply_overrides(data: dict, overrides: list[tuple[str, Any]]) -> dict:
    """A copy of the nested scenario DATA with OVERRIDES ((dotted key, value), in order) set."""
    data = copy.deepcopy(data)
    for key, value in overrides:
        if key.startswith("deploy_logic.") and key.split(".", 1)[1] in DEPLOY_FORMS:
            section = data.get("deploy_logic")
            section = dict(section) if isinstance(section, dict) else {}
            form = key.split(".", 1)[1]
            if form in ("plugin", "external"):  # a new flight software replaces the old one
                section = {k: v for k, v in section.items() if k == "params"} if form == "plugin" else {}
            section[form] = value
            data["deploy_logic"] = section
            continue
        node = data
        *parents, leaf = key.split(".")
        for name in parents:
            child = node.get(name)
            if name == "siad" and isinstance(child, str):
                child = {"type": child}
            if not isinstance(child, dict):
                child = {}
            node[name] = child = dict(child)
            node = child
        node[leaf] = value
    return data


# --- loading -----------------------------------------------------------------------------------


def load_scenario(path: str | Path, overrides: list[tuple[str, Any]] | None = None) -> Scenario:
    """Read and validate a scenario file; every error is prefixed with `scenario PATH:`."""
    path = Path(path)
    where = f"scenario {path}"
    data = read_yaml(path, "scenario")
    if not isinstance(data, dict):
        raise ConfigurationError(f"{where}: accepted is a YAML mapping with keys {', '.join(TOP_LEVEL)}")
    try:
        return scenario_from_dict(
            data, base_dir=path.parent, name=path.stem, path=str(path), overrides=overrides
        )
    except ConfigurationError as exc:
        message = str(exc)
        if message.startswith(("scenario ", "requirements file", "dispersions file")):
            raise
        raise ConfigurationError(f"{where}: {message}") from None


def default_scenario(overrides: list[tuple[str, Any]] | None = None) -> Scenario:
    """The scenario of `siad-sim run` without a file: the nominal isotensoid mission."""
    return scenario_from_dict({"deploy_logic": {"policy": "combined"}}, name="nominal", overrides=overrides)


def scenario_from_dict(
    data: dict,
    base_dir: str | Path = ".",
    name: str = "scenario",
    path: str | None = None,
    require_requirements: bool = False,
    overrides: list[tuple[str, Any]] | None = None,
) -> Scenario:
    from .dispersions import parse_dispersions
    from .requirements import parse_requirements

    base_dir = Path(base_dir)
    data = mapping(data, "", TOP_LEVEL)
    if overrides:
        data = apply_overrides(data, overrides)
    values, fsw = resolve_values(data, base_dir, name)
    base = build_spec(values, fsw, values["name"], 0)

    sources = {}
    req_value, sources["requirements"] = section_or_file(data.get("requirements"), "requirements", base_dir)
    if require_requirements and req_value is None:
        raise ConfigurationError(
            "requirements: missing; a campaign needs a requirements section (inline or a file name)"
        )
    requirements = parse_requirements(req_value) if req_value is not None else None
    disp_value, sources["dispersions"] = section_or_file(data.get("dispersions"), "dispersions", base_dir)
    dispersions = parse_dispersions(disp_value, base)
    return Scenario(
        values["name"],
        values["description"],
        int(values["seed"]),
        base,
        requirements,
        dispersions,
        path,
        {k: v for k, v in sources.items() if v},
    )


def resolve_values(data: dict, base_dir: Path, name: str) -> tuple[dict, FswSpec]:
    """The flat {dotted key: value} of every scenario parameter (defaults filled), and the FSW."""
    values = schema.defaults(schema.SCENARIO_KEYS)
    values["name"] = name
    for key in ("seed", "name", "description"):
        if key in data:
            values[key] = schema.param(key).check(data[key])
    for section in SECTIONS:
        raw = data.get(section)
        if section == "siad" and isinstance(raw, str):
            raw = {"type": raw}
        for leaf, value in mapping(raw, section, schema.section_keys(section)).items():
            key = f"{section}.{leaf}"
            values[key] = schema.param(key).check(value)
    sensors = mapping(data.get("sensors"), "sensors", CHANNELS + ("faults",))
    for channel in CHANNELS:
        for leaf, value in mapping(sensors.get(channel), f"sensors.{channel}", CHANNEL_KEYS).items():
            key = f"sensors.{channel}.{leaf}"
            values[key] = schema.param(key).check(value)
    if "faults" in sensors:
        values["sensors.faults"] = schema.param("sensors.faults").check(sensors["faults"])
    table = values["atmosphere.table"]
    if table is not None and not Path(table).is_absolute():
        values["atmosphere.table"] = str((base_dir / table).resolve())
    fsw, logic = deploy_logic(data.get("deploy_logic"), base_dir)
    values.update(logic)
    return values, fsw


def deploy_logic(value: Any, base_dir: Path) -> tuple[FswSpec, dict]:
    """The flight software of the `deploy_logic` section and the built-in logic's values."""
    section = mapping(value, "deploy_logic", LOGIC_NAMES + DEPLOY_FORMS)
    forms = [f for f in DEPLOY_FORMS if f in section]
    inline = {k: v for k, v in section.items() if k in LOGIC_NAMES}
    if "external" in section:
        if inline or "plugin" in section or "params" in section:
            raise ConfigurationError(
                "deploy_logic.external: accepted alone; an external node takes no plugin or "
                "built-in parameters"
            )
        return external_spec(section["external"], "deploy_logic.external", base_dir), {}
    if "plugin" in section or forms:
        if inline:
            first = sorted(inline)[0]
            raise ConfigurationError(
                f"deploy_logic.{first}: a built-in parameter beside deploy_logic.plugin; accepted "
                "is deploy_logic: {plugin: builtin, params: {...}} or the parameters inline"
            )
        spec = plugin_spec(section.get("plugin", BUILTIN), "deploy_logic.plugin", base_dir)
        params = section.get("params") or {}
        if not isinstance(params, dict):
            raise ConfigurationError("deploy_logic.params: accepted is a mapping of the plug-in's parameters")
        if spec == BUILTIN:
            return FswSpec(), builtin_values(params, "deploy_logic.params")
        return FswSpec(plugin=spec, params=dict(params)), {}
    if "policy" not in inline:
        raise ConfigurationError(
            "deploy_logic.policy: missing; accepted are "
            + ", ".join(schema.POLICIES)
            + " (the built-in logic), or deploy_logic.plugin / deploy_logic.external"
        )
    return FswSpec(), builtin_values(inline, "deploy_logic")


def builtin_values(params: dict, where: str) -> dict:
    out = {}
    for leaf, value in mapping(params, where, LOGIC_NAMES).items():
        out[f"deploy_logic.{leaf}"] = schema.param(f"deploy_logic.{leaf}").check(
            value, shown=f"{where}.{leaf}"
        )
    return out


TABLE_ACCEPTED = (
    "accepted is a UTF-8 CSV profile with columns altitude_m, temperature_K, pressure_Pa, "
    "density_kg_m3: altitude strictly increasing, every value finite, T, p and rho > 0"
)


def _atmosphere(model: str, density_scale: float, table: str | None):
    """make_atmosphere, with any fault of the table file (missing, a folder, not UTF-8, NUL
    bytes, bad CSV, wrong columns, non-numbers) one error naming atmosphere.table."""
    import csv

    try:
        return make_atmosphere(model, density_scale, table)
    except ConfigurationError as exc:
        if table is None:
            raise
        reason = str(exc)
    except UnicodeDecodeError as exc:
        reason = f"not UTF-8 (byte {exc.start})"
    except csv.Error as exc:  # a NUL byte, an unclosed quote
        reason = f"not CSV ({exc})"
    except OSError as exc:
        reason = f"cannot read ({exc.strerror or type(exc).__name__})"
    except (ValueError, OverflowError) as exc:  # a table too large for a field
        reason = f"{type(exc).__name__}: {exc}"
    reason = reason.replace(f"table {table}", "").replace(str(table), "").strip(" ,:;")
    reason = reason if len(reason) <= 160 else reason[:157] + "..."
    raise ConfigurationError(f"atmosphere.table={short(table)}: {reason}; {TABLE_ACCEPTED}") from None


def build_spec(values: dict, fsw: FswSpec, name: str, index: int) -> RunSpec:
    """The RunSpec of flat VALUES: the core objects check every relation between them."""
    v = values
    dt = 1.0 / v["rates.physics_hz"]
    if v["initial.mach"] <= v["end.mach_floor"]:
        raise ConfigurationError(
            f"initial.mach={v['initial.mach']!r}: accepted is a Mach above end.mach_floor = "
            f"{v['end.mach_floor']!r}, or the run would end at once"
        )
    if v["atmosphere.model"] == "tabulated" and v["atmosphere.table"] is None:
        raise ConfigurationError(
            "atmosphere.table: missing; accepted is the path of a CSV profile when atmosphere.model "
            "is tabulated"
        )
    table = v["atmosphere.table"] if v["atmosphere.model"] == "tabulated" else None
    atmosphere = _atmosphere(v["atmosphere.model"], v["atmosphere.density_scale"], table)
    try:
        atmosphere(v["initial.altitude"])
    except ConfigurationError as exc:
        raise ConfigurationError(f"initial.altitude={v['initial.altitude']!r}: {exc}") from None
    case = CaseConfig(
        siad=None if v["siad.type"] == "none" else v["siad.type"],
        damping=DampingParameterization(
            cmq_max=v["damping.cmq_max"],
            scale=v["damping.scale"],
            delta_mach=v["damping.delta_mach"],
            delta_alpha_deg=v["damping.delta_alpha_deg"],
        ),
        initial=InitialState(
            mach=v["initial.mach"],
            altitude=v["initial.altitude"],
            flight_path_angle_deg=v["initial.flight_path_angle_deg"],
            alpha_deg=v["initial.alpha_deg"],
            alpha_dot_deg=v["initial.alpha_dot_deg"],
        ),
        dt=dt,
        inflation_duration=v["siad.inflation_duration_s"],
        end=EndConditions(
            mach_floor=v["end.mach_floor"], min_altitude=v["end.min_altitude"], max_time=v["end.max_time"]
        ),
        atmosphere=v["atmosphere.model"],
        atmosphere_table=table,
        density_scale=v["atmosphere.density_scale"],
        alpha_limit_deg=v["model.alpha_limit_deg"],
        static_model=v["model.static_model"],
    )
    channels = {ch: ChannelConfig(**{k: v[f"sensors.{ch}.{k}"] for k in CHANNEL_KEYS}) for ch in CHANNELS}
    faults = tuple(
        FaultWindow(f["kind"], f["channel"], f["start_s"], f["end_s"], f["bias"]) for f in v["sensors.faults"]
    )
    sensors = SensorConfig(channels["mach"], channels["alpha"], faults, dt, int(v["seed"]))
    logic = {name: v[f"deploy_logic.{name}"] for name in LOGIC_NAMES}
    try:
        deploy = DeployLogicParameters(logic_rate_hz=v["rates.deploy_logic_hz"], physics_dt=dt, **logic)
    except ConfigurationError as exc:  # the tick rate is a `rates` key in a scenario
        raise ConfigurationError(
            str(exc).replace("deploy_logic.logic_rate_hz", "rates.deploy_logic_hz")
        ) from None
    if fsw.kind == "builtin":
        check_timing(sensors, deploy)
    return RunSpec(index, case, sensors, deploy, v["end.chute_margin_s"], {}, name, dict(values), fsw)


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


def load_run_spec(scenario_path: str | None, overrides: list[tuple[str, Any]] | None = None) -> RunSpec:
    """The RunSpec of `siad-sim run`: a scenario file (or the nominal default) plus overrides.

    Everything is validated here, before any process starts; errors name the file and the key."""
    if scenario_path is None:
        try:
            return default_scenario(overrides).nominal()
        except ConfigurationError as exc:
            raise ConfigurationError(f"the default scenario: {exc}") from None
    if not str(scenario_path).strip():
        raise ConfigurationError("scenario '': accepted is the path of a YAML scenario file")
    return load_scenario(scenario_path, overrides).nominal()


def recorded_run_spec(params_file: str | Path) -> RunSpec:
    """The RunSpec of the run whose params.yaml is PARAMS_FILE (the schema's reverse mapping)."""
    from .rosparams import values_from_parameters

    where = f"params file {params_file}"
    params = read_yaml(Path(params_file), "params file")
    values, fsw = values_from_parameters(params, where)
    values["name"] = "replay"
    try:
        return build_spec(values, fsw, "replay", 0)
    except ConfigurationError as exc:
        raise ConfigurationError(f"{where}: {exc}") from None


def apply_overrides_to_spec(spec: RunSpec, overrides: list[tuple[str, Any]] | None) -> RunSpec:
    """SPEC with command-line overrides applied (re-validated like a scenario)."""
    if not overrides:
        return spec
    data = spec.to_scenario()
    data["name"] = spec.scenario_name
    return scenario_from_dict(data, name=spec.scenario_name, overrides=overrides).nominal()

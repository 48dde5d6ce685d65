"""The schema's parameters as ROS 2 node parameters, both ways.

- `schema_parameters(values, options)`: {node: {ROS name: value}} of a resolved run (a
  RunSpec's flat values plus the run options), for the run's params.yaml.
- `values_from_parameters(params)`: the inverse, from a recorded params.yaml back to flat
  scenario values and the flight software, so a recording can be re-run or replayed.
- `declare(node, node_name)` (in nodes/parameters.py, which needs rclpy) declares them on a
  node with descriptors built from the same entries.

Encoding, chosen so that every value has a ROS type and nothing needs a sentinel:
- null (damping.cmq_max, atmosphere.table, run.realtime_factor) is an absent parameter;
  the node declares it with its static type and no value;
- the fault windows are one string parameter holding their JSON (a ROS parameter cannot hold
  a list of records, nor an empty untyped array);
- a plug-in's own parameters are one JSON string (`plugin_params`), since the schema cannot
  know a team's parameter names; the plug-in's name is `plugin`.
"""

from __future__ import annotations

import json
from typing import Any

from ..errors import ConfigurationError
from ..fsw.spec import BUILTIN, FswSpec
from . import schema

FSW_KEYS = ("plugin", "plugin_params", "external_node", "external_command", "external_cwd")


def ros_value(param: schema.Param, value: Any) -> Any:
    """VALUE of PARAM as a ROS parameter value (None: leave the parameter unset)."""
    if value is None:
        return None
    if param.kind == "faults":
        return json.dumps(value, sort_keys=True)
    if param.kind == "float":
        return float(value)
    if param.kind == "int":
        return int(value)
    return value


def from_ros_value(param: schema.Param, value: Any, where: str) -> Any:
    if param.kind == "faults":
        try:
            value = json.loads(value)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{where}: not the JSON of fault windows") from None
    return param.check(value, where + ": ")


def schema_parameters(values: dict, options: dict | None = None, sensor_seed: int | None = None) -> dict:
    """{node: {ROS name: value}} of every schema parameter a node declares.

    VALUES: a RunSpec's flat scenario values; OPTIONS: {run.* key: value} (defaults if absent);
    SENSOR_SEED: the run's sensor seed (default values['seed'])."""
    merged = {**schema.defaults([p.key for p in schema.PARAMS if not p.scenario]), **(options or {})}
    merged.update(values)
    if sensor_seed is not None:
        merged["seed"] = sensor_seed
    out: dict[str, dict] = {}
    for param in schema.PARAMS:
        if not param.ros:
            continue
        value = ros_value(param, merged[param.key])
        for node, name in param.ros:
            if value is not None:
                out.setdefault(node, {})[name] = value
            else:
                out.setdefault(node, {})
    return out


def fsw_parameters(fsw: FswSpec) -> dict:
    """The deploy-logic node's flight-software parameters (which plug-in, its parameters)."""
    if fsw.kind == "external":
        params: dict[str, Any] = {"external_node": fsw.node or ""}
        if fsw.command is not None:
            params["external_command"] = list(fsw.command)
        if fsw.cwd is not None:
            params["external_cwd"] = fsw.cwd
        return params
    return {"plugin": fsw.plugin, "plugin_params": json.dumps(fsw.params, sort_keys=True)}


def values_from_parameters(params: dict, where: str) -> tuple[dict, FswSpec]:
    """Flat scenario values and the FSW of a params.yaml (`{node: {ros__parameters: {...}}}`).

    Every scenario parameter is read from the first node that carries it; an absent nullable
    parameter is null, an absent other one an error naming the node and the parameter."""
    if not isinstance(params, dict):
        raise ConfigurationError(f"{where}: accepted is a ROS 2 parameters file")

    def node_params(node: str) -> dict:
        section = params.get(node)
        inner = section.get("ros__parameters") if isinstance(section, dict) else None
        return inner if isinstance(inner, dict) else {}

    values: dict[str, Any] = {}
    for param in schema.PARAMS:
        if not param.scenario or not param.ros:
            continue
        node, name = param.ros[0]
        carried = node_params(node)
        if name in carried:
            values[param.key] = from_ros_value(param, carried[name], f"{where}: {node}.{name}")
        elif param.nullable:
            values[param.key] = None
        elif param.key.startswith("deploy_logic."):
            values[param.key] = param.default  # an external FSW's run carries no built-in values
        else:
            raise ConfigurationError(
                f"{where}: {node}.{name} missing; accepted is the params.yaml of a siad-sim run"
            )
    for key in ("name", "description"):
        values[key] = schema.param(key).default
    return values, fsw_from_parameters(node_params(schema.DEPLOY_LOGIC), where)


def fsw_from_parameters(carried: dict, where: str) -> FswSpec:
    if "external_node" in carried:
        command = carried.get("external_command")
        return FswSpec(
            plugin=None,
            node=str(carried["external_node"]) or None,
            command=tuple(command) if command else None,
            cwd=carried.get("external_cwd"),
        )
    plugin = carried.get("plugin", BUILTIN)
    try:
        params = json.loads(carried.get("plugin_params", "{}"))
    except (TypeError, ValueError):
        raise ConfigurationError(f"{where}: siad_deploy_logic.plugin_params is not JSON") from None
    if not isinstance(plugin, str) or not isinstance(params, dict):
        raise ConfigurationError(f"{where}: siad_deploy_logic.plugin / plugin_params malformed")
    return FswSpec(plugin=plugin, params=params if plugin != BUILTIN else {})

"""Node parameters from the one schema (config/schema.py), declared the ROS 2 way.

`declare_schema_parameters(node)` declares every schema parameter of the node (by its name)
with a ParameterDescriptor built from the schema entry: its type, a description with the
dotted scenario key, the unit and what is accepted, the numeric range, and read_only=True.
A parameter set through the parameter service mid-run is therefore refused ("Trying to set a
read-only parameter"), never accepted and ignored: the physics and the flight software are
configured once, before step 0.

A bad value ends the node with a ParameterError (exit status 2) that names the node, the ROS
parameter, the scenario key and what is accepted -- the same words the scenario loader uses.
`declare_plumbing` declares the orchestrator's own parameters (expected subscribers, stats
file, ...), which are not user parameters and have no schema entry.
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..config import schema
from ..config.rosparams import from_ros_value, ros_value
from ..errors import ConfigurationError, ParameterError

_TYPES = {
    "float": (Parameter.Type.DOUBLE, ParameterType.PARAMETER_DOUBLE),
    "int": (Parameter.Type.INTEGER, ParameterType.PARAMETER_INTEGER),
    "bool": (Parameter.Type.BOOL, ParameterType.PARAMETER_BOOL),
}
_STRING = (Parameter.Type.STRING, ParameterType.PARAMETER_STRING)


def descriptor(param: schema.Param, name: str) -> ParameterDescriptor:
    """The ParameterDescriptor of a schema entry (range, type, read-only, description)."""
    kind = _TYPES.get(param.kind, _STRING)[1]
    unit = f" [{param.unit}]" if param.unit not in ("", "1") else ""
    description = f"{param.key}{unit}: {param.doc}".rstrip(": ") if param.doc else param.key + unit
    d = ParameterDescriptor(
        name=name,
        type=kind,
        description=description,
        additional_constraints=f"accepted is {param.accepted()}",
        read_only=True,
    )
    if param.kind == "float" and param.low is not None and param.high is not None:
        d.floating_point_range = [
            FloatingPointRange(from_value=float(param.low), to_value=float(param.high), step=0.0)
        ]
    elif param.kind == "int" and param.low is not None and param.high is not None:
        d.integer_range = [IntegerRange(from_value=int(param.low), to_value=int(param.high), step=1)]
    return d


def _refuse(node: Node, name: str, param: schema.Param) -> ParameterError:
    given = node._parameter_overrides.get(name)  # what the params file gave (rclpy keeps it)
    shown = f"={given.value!r}" if given is not None else ""
    return ParameterError(
        f"node {node.get_name()}: parameter {name}{shown} ({param.key}): accepted is {param.accepted()}"
    )


def declare_schema_parameters(node: Node) -> dict[str, Any]:
    """Declare and validate every schema parameter of NODE; {ROS name: checked value}."""
    values: dict[str, Any] = {}
    for param, name in schema.node_params(node.get_name()):
        default = ros_value(param, param.default)
        try:
            if default is None:
                declared = node.declare_parameter(
                    name, _TYPES.get(param.kind, _STRING)[0], descriptor(param, name)
                )
            else:
                declared = node.declare_parameter(name, default, descriptor(param, name))
        except (InvalidParameterValueException, InvalidParameterTypeException):
            raise _refuse(node, name, param) from None
        try:
            raw = declared.value
        except ParameterUninitializedException:
            raw = None
        try:
            values[name] = from_ros_value(param, raw, f"node {node.get_name()}: parameter {name}")
        except ConfigurationError as exc:
            raise ParameterError(str(exc)) from None
    return values


def declare_plumbing(node: Node, name: str, default: Any, accepted: str, check=None) -> Any:
    """An orchestrator-set parameter (not a user parameter): declared read-only and checked."""
    d = ParameterDescriptor(
        name=name, description=f"set by the orchestrator; accepted is {accepted}", read_only=True
    )
    try:
        value = node.declare_parameter(name, default, d).value
    except (InvalidParameterValueException, InvalidParameterTypeException):
        raise ParameterError(f"node {node.get_name()}: parameter {name}: accepted is {accepted}") from None
    if check is not None and not check(value):
        raise ParameterError(f"node {node.get_name()}: parameter {name}={value!r}: accepted is {accepted}")
    return value

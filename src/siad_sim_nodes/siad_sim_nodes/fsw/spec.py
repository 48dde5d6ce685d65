"""Which flight software is under test: the scenario's `deploy_logic` section, resolved.

Three forms (docs/fsw_interface.md):

    deploy_logic: {policy: combined, alpha_guard_deg: 5.0, ...}     # the built-in logic, inline
    deploy_logic: {plugin: team_rule.py:TeamRule, params: {...}}     # a Python plug-in
    deploy_logic: {external: {command: [...], cwd: DIR, node: NAME}} # a ROS 2 node of the team's

A plug-in is named `PATH.py:Class` (PATH relative to the scenario file) or `module:Class`;
`builtin` names the built-in state machine. An external node is started by siad-sim with
`command` (a list, or a string split like a shell would), or, without a command, attached: the
team starts it in the run's ROS domain. Either way `node` is its ROS node name.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigurationError

BUILTIN = "builtin"
NODE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,254}$")
_SPEC = re.compile(r"^(?P<target>[^:]+):(?P<name>[A-Za-z_][A-Za-z0-9_]*)$")


@dataclass(frozen=True)
class FswSpec:
    """The flight software under test (see the module docstring)."""

    plugin: str | None = BUILTIN  # None for an external node
    params: dict[str, Any] = field(default_factory=dict)  # a plug-in's own parameters
    command: tuple[str, ...] | None = None  # an external node siad-sim starts
    cwd: str | None = None
    node: str | None = None  # an external node's ROS node name (None: discovered at start-up)

    @property
    def kind(self) -> str:
        """'builtin', 'plugin' or 'external'."""
        if self.plugin is None:
            return "external"
        return "builtin" if self.plugin == BUILTIN else "plugin"

    @property
    def attach(self) -> bool:
        """An external node the team starts itself (no command)."""
        return self.kind == "external" and self.command is None

    def describe(self) -> str:
        if self.kind == "external":
            how = "attached" if self.attach else "started as " + " ".join(self.command or ())
            return f"external ROS 2 node {self.node or '(discovered)'} ({how})"
        return "built-in deploy logic" if self.kind == "builtin" else f"plug-in {self.plugin}"

    def to_scenario(self) -> dict[str, Any]:
        """The `deploy_logic` section for a non-built-in spec (the built-in one is inline)."""
        if self.kind == "external":
            ext: dict[str, Any] = {"node": self.node} if self.node else {}
            if self.command is not None:
                ext["command"] = list(self.command)
            if self.cwd is not None:
                ext["cwd"] = self.cwd
            return {"external": ext}
        return {"plugin": self.plugin, "params": dict(self.params)}


def plugin_spec(text: Any, key: str, base_dir: Path | None = None) -> str:
    """A validated plug-in name: `builtin`, `module:Class` or `PATH.py:Class` (made absolute)."""
    if not isinstance(text, str) or not text.strip():
        raise ConfigurationError(f"{key}={text!r}: accepted is builtin, PATH.py:Class or module:Class")
    text = text.strip()
    if text == BUILTIN:
        return text
    match = _SPEC.match(text)
    if match is None:
        raise ConfigurationError(
            f"{key}={text!r}: accepted is builtin, PATH.py:Class or module:Class (a colon, then a class name)"
        )
    target = match["target"]
    if target.endswith(".py"):
        path = Path(target)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        return f"{path.resolve()}:{match['name']}"
    if not all(part.isidentifier() for part in target.split(".")):
        raise ConfigurationError(
            f"{key}={text!r}: {target!r} is not a module name; accepted is PATH.py:Class or module:Class"
        )
    return text


def node_name(value: Any, key: str) -> str:
    if not isinstance(value, str) or not NODE_NAME.match(value):
        raise ConfigurationError(
            f"{key}={value!r}: accepted is a ROS node name (a letter, then letters, digits, _)"
        )
    return value


def command_line(value: Any, key: str) -> tuple[str, ...]:
    """A command as a tuple of words: a list of strings, or a string split like a shell."""
    if isinstance(value, str):
        try:
            words = shlex.split(value)
        except ValueError as exc:
            raise ConfigurationError(f"{key}: {exc}; accepted is a command line") from None
    elif isinstance(value, list) and all(isinstance(w, str) for w in value):
        words = list(value)
    else:
        raise ConfigurationError(f"{key}: accepted is a command (a list of strings or a string)")
    if not words or not all(words) or any("\x00" in w for w in words):
        raise ConfigurationError(f"{key}: accepted is a non-empty command")
    return tuple(words)


def external_spec(value: Any, key: str, base_dir: Path | None = None) -> FswSpec:
    from ..config.values import mapping

    ext = mapping(value, key, ("command", "cwd", "node"))
    if "node" not in ext and ext.get("command") is None:
        raise ConfigurationError(
            f"{key}.node: missing; an attached node (no command) needs its ROS node name (what it "
            "passes to rclpy / rclcpp as its name)"
        )
    command = command_line(ext["command"], f"{key}.command") if ext.get("command") is not None else None
    cwd = ext.get("cwd")
    if cwd is not None:
        if not isinstance(cwd, str) or not cwd:
            raise ConfigurationError(f"{key}.cwd={cwd!r}: accepted is a folder path")
        path = Path(cwd)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.is_dir():
            raise ConfigurationError(f"{key}.cwd={cwd!r}: no such folder; accepted is a folder path")
        cwd = str(path.resolve())
    elif command is not None and base_dir is not None:
        cwd = str(Path(base_dir).resolve())
    node = node_name(ext["node"], f"{key}.node") if ext.get("node") is not None else None
    return FswSpec(plugin=None, command=command, cwd=cwd, node=node)

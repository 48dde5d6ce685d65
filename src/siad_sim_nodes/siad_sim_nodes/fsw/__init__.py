"""Bring your own flight software: the public socket of siad-sim (docs/fsw_interface.md).

- `DeployLogic`, `Command`, `Sample`, `Status`: the plug-in protocol (protocol.py). A team
  subclasses DeployLogic and names it `PATH.py:Class` or `module:Class` in a scenario
  (`deploy_logic: {plugin: SPEC, params: {...}}`) or with `--fsw SPEC`.
- `PluginHost`: runs a plug-in identically in the deploy-logic node, in a team's own node and
  in the in-process campaign engine, and enforces the contract.
- `siad_sim_nodes.fsw.ros.LockstepFlightSoftware`: the rclpy helper that makes a team's own
  node a lockstep participant in a few lines (imports rclpy; not imported here).
- `FswSpec`: which software is under test (builtin, a plug-in, or an external node).
"""

from .host import IssuedCommand, PluginHost
from .loader import fingerprint, load_plugin_class, make_plugin
from .protocol import Command, CommandKind, DeployLogic, Sample, Status
from .spec import BUILTIN, FswSpec

__all__ = [
    "BUILTIN",
    "Command",
    "CommandKind",
    "DeployLogic",
    "FswSpec",
    "IssuedCommand",
    "PluginHost",
    "Sample",
    "Status",
    "fingerprint",
    "load_plugin_class",
    "make_plugin",
]

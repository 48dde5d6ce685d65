"""The team's deploy rule in its own ROS 2 node, in lockstep with siad-sim.

    python -m team_fsw.node [--ros-args -p mach_max:=2.2 ...]

siad-sim starts it with `--fsw-command "python -m team_fsw.node"` (or a scenario's
`deploy_logic: {external: {command: [...], node: team_fsw}}`) in the run's ROS domain and
environment; started by hand in that domain, `--fsw-attach team_fsw` takes it.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from siad_sim_nodes.fsw.ros import LockstepFlightSoftware

from .rule import DEFAULTS, TeamRule


def main(args=None) -> int:
    rclpy.init(args=args)
    node = Node("team_fsw")
    params = {name: node.declare_parameter(name, default).value for name, default in DEFAULTS.items()}
    LockstepFlightSoftware(node, TeamRule(params))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Composed simulation process: several siad-sim nodes in one process, one executor.

As ROS 2 composition does, the nodes stay separate nodes with their own
topics and parameters; they only share the process and the EventsExecutor.
Usage: python -m siad_sim_nodes.nodes.composed NODE[,NODE...] [--ros-args ...]
with NODE in clock, trajectory, aero, attitude, sensors, deploy_logic.
"""

from __future__ import annotations

import os
import sys

from .lockstep import run_nodes


def node_classes():
    from .aero import AeroNode
    from .attitude import AttitudeNode
    from .clock import ClockNode
    from .deploy_logic import DeployLogicNode
    from .sensor_replay import SensorReplayNode
    from .sensors import SensorsNode
    from .trajectory import TrajectoryNode

    return {
        "clock": ClockNode,
        "trajectory": TrajectoryNode,
        "aero": AeroNode,
        "attitude": AttitudeNode,
        "sensors": SensorsNode,
        "deploy_logic": DeployLogicNode,
        "sensor_replay": SensorReplayNode,
    }


def main(args=None):
    argv = list(sys.argv[1:] if args is None else args)
    if not argv or argv[0].startswith("-"):
        sys.stderr.write("usage: composed NODE[,NODE...] [--ros-args ...]\n")
        sys.exit(2)
    names = argv[0].split(",")
    classes = node_classes()
    unknown = [n for n in names if n not in classes]
    if unknown:
        sys.stderr.write(f"composed: unknown node {unknown[0]!r}; accepted are {', '.join(classes)}\n")
        sys.exit(2)
    created = {}

    def factory(name):
        def make(**kwargs):
            created[name] = classes[name](**kwargs)
            return created[name]

        return make

    profile = os.environ.get("SIAD_SIM_PROFILE")  # a folder: write a cProfile of this process
    if profile:
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    status = run_nodes([factory(n) for n in names], args=[sys.argv[0]] + argv[1:])
    if profile:
        profiler.disable()
        profiler.dump_stats(os.path.join(profile, f"{'_'.join(names)}.prof"))
    clock = created.get("clock")
    if status == 0 and clock is not None:
        status = clock.exit_status
    sys.exit(status)


if __name__ == "__main__":
    main()

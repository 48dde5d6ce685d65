"""The ROS 2 graph as a whole: starting, supervising and stopping one run, and its products.

- `rosenv`: the ROS environment of child processes (venv wheels, ros_ws install space).
- `orchestrator`: `siad-sim run` -- processes, ROS domain, lockstep start, faults, shutdown.
- `summary`: DIR/summary.json of a run.
- `runner`: the graph as a campaign engine (RunSpec -> RunObservation).
- `bench`: `siad-sim bench graph`.

The nodes themselves, and the lockstep base they share, are in `siad_sim_nodes.nodes`.
"""

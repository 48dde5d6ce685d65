"""An example flight-software team package for siad-sim (docs/fsw_interface.md).

- `team_fsw.rule.TeamRule`: the team's deploy rule as a siad-sim plug-in
  (`--fsw team_fsw.rule:TeamRule`, or `--fsw examples/team_fsw/team_fsw/rule.py:TeamRule`).
- `team_fsw.node`: the same rule in the team's own ROS 2 node (`python -m team_fsw.node`, or the
  console script `team_deploy_logic`), a lockstep participant through
  siad_sim_nodes.fsw.ros.LockstepFlightSoftware.
"""

#!/usr/bin/env bash
# The siad-sim ROS 2 environment: the venv from tools/setup.sh plus the colcon install space of
# ros_ws (siad_msgs, the example team_fsw), without sourcing ros_ws/install/setup.bash (which
# would also put a stale copy of siad_sim_nodes on PYTHONPATH).
#
#   tools/env.sh CMD [ARGS...]     run one command in it
#   source tools/env.sh            set it up in this (interactive) shell; never exits the shell
#
# Sourcing is safe in an interactive shell: no `set -e`, no `exit`, no `exec` in that case.

_siad_sourced=0
(return 0 2>/dev/null) && _siad_sourced=1

_siad_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_siad_venv="$_siad_root/.venv"
_siad_install="$_siad_root/ros_ws/install"

_siad_fail() { # message, exit status: return when sourced, exit when run
  echo "env.sh: $1" >&2
  if ((_siad_sourced)); then return "$2"; fi
  exit "$2"
}

_siad_prepend() { # prepend VAR VALUE: VALUE first, existing entries kept, duplicates of VALUE dropped
  local var="$1" val="$2" old="${!1:-}" out="$2" p
  local IFS=:
  for p in $old; do [[ -n "$p" && "$p" != "$val" ]] && out="$out:$p"; done
  export "$var=$out"
}

_siad_setup() {
  if [[ ! -x "$_siad_venv/bin/python" || ! -d "$_siad_install/siad_msgs" ]]; then
    echo "env.sh: $_siad_venv or $_siad_install/siad_msgs missing: run tools/setup.sh (or make setup)" >&2
    return 1
  fi
  export VIRTUAL_ENV="$_siad_venv"
  _siad_prepend PATH "$_siad_venv/bin"
  # ament index: the colcon packages first, then the venv prefix (rclpy, std_msgs, ...).
  # The generated siad_msgs libraries have no RUNPATH; the wheels' libraries live in .venv/lib,
  # and their vendored libraries (site-packages/ros_*.libs, hashed names) are NEEDED by
  # libraries without RPATH. This is what the ros-wheels-bootstrapper .pth hook would add (in
  # random order, then re-exec); doing it here, in a fixed order, lets
  # _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 skip that re-exec.
  _siad_prepend AMENT_PREFIX_PATH "$_siad_venv"
  local d pkg
  for d in $(ls -d "$_siad_venv"/lib/python3.11/site-packages/ros_*.libs 2>/dev/null | LC_ALL=C sort -r); do
    _siad_prepend LD_LIBRARY_PATH "$d"
  done
  _siad_prepend LD_LIBRARY_PATH "$_siad_venv/lib"
  for d in "$_siad_install"/*/; do
    pkg="$(basename "$d")"
    _siad_prepend AMENT_PREFIX_PATH "${d%/}"
    [[ -d "$d/lib" ]] && _siad_prepend LD_LIBRARY_PATH "${d}lib"
    # siad_sim_nodes itself comes from the editable install in the venv: its colcon copy is
    # deliberately NOT on PYTHONPATH
    if [[ "$pkg" != siad_sim_nodes && -d "$d/lib/python3.11/site-packages" ]]; then
      _siad_prepend PYTHONPATH "${d}lib/python3.11/site-packages"
    fi
  done
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 SIAD_SIM_ROS_ENV=1
  export ROS_VERSION=2 ROS_PYTHON_VERSION=3 ROS_DISTRO=kilted
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
  # Fast DDS defaults: 100 ms writer heartbeats, so lost samples are repaired quickly (see the file)
  export FASTDDS_DEFAULT_PROFILES_FILE="${FASTDDS_DEFAULT_PROFILES_FILE:-$_siad_root/src/siad_sim_nodes/config/fastdds.xml}"
  unset PYTHONHOME
}

if ((_siad_sourced)); then
  _siad_setup || true
  unset -f _siad_fail _siad_setup
else
  set -euo pipefail
  _siad_setup || exit 1
  if (($# == 0)); then
    _siad_fail "usage: tools/env.sh CMD [ARGS...], or: source tools/env.sh" 2
  fi
  exec "$@"
fi

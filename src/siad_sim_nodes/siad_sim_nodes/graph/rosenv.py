"""The ROS 2 environment of siad-sim, for re-exec'ing the command line and for child processes.

LD_LIBRARY_PATH only takes effect when a process starts, so a `siad-sim`
command that needs rclpy re-executes itself once with the environment that
tools/env.sh also builds: the venv's ROS wheels, their vendored libraries and
the colcon install space of ros_ws (siad_msgs).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

MARKER = "SIAD_SIM_ROS_ENV"


def repository_root() -> Path:
    """The checkout that holds .venv and ros_ws (this package is installed editable from it)."""
    return Path(__file__).resolve().parents[4]


def install_python_paths() -> list[str]:
    """The site-packages of the colcon-built packages of ros_ws (siad_msgs, team_fsw, ...), but
    siad_sim_nodes, which comes from the editable install."""
    install = repository_root() / "ros_ws" / "install"
    if not install.is_dir():
        return []
    paths = [
        p / "lib" / "python3.11" / "site-packages"
        for p in sorted(install.iterdir())
        if p.is_dir() and p.name != "siad_sim_nodes"
    ]
    return [str(p) for p in paths if p.is_dir()]


def ros_environment(base: dict | None = None) -> dict:
    env = dict(os.environ if base is None else base)
    root = repository_root()
    venv = Path(sys.prefix)
    install = root / "ros_ws" / "install"
    if not (install / "siad_msgs").is_dir():
        raise RuntimeError(f"{install}/siad_msgs is missing: run `make setup` (tools/setup.sh) first")

    def prepend(name, *values):
        old = [p for p in env.get(name, "").split(":") if p and p not in values]
        env[name] = ":".join([str(v) for v in values] + old)

    site = venv / "lib" / "python3.11" / "site-packages"
    vendored = sorted((str(p) for p in site.glob("ros_*.libs")), reverse=True)
    packages = sorted(p for p in install.iterdir() if p.is_dir())  # siad_msgs, team_fsw, ...
    libraries = [p / "lib" for p in packages if (p / "lib").is_dir()]
    prepend("LD_LIBRARY_PATH", *libraries, venv / "lib", *vendored)
    prepend("AMENT_PREFIX_PATH", *packages, venv)
    # siad_sim_nodes itself comes from the editable install in the venv, not from ros_ws
    python_paths = [
        p / "lib" / "python3.11" / "site-packages" for p in packages if p.name != "siad_sim_nodes"
    ]
    prepend("PYTHONPATH", *[str(p) for p in python_paths if p.is_dir()])
    prepend("PATH", venv / "bin")
    env.update(
        {
            "VIRTUAL_ENV": str(venv),
            "_ROS_WHEELS_BOOTSTRAP_COMPLETE": "1",
            MARKER: "1",
            "ROS_VERSION": "2",
            "ROS_PYTHON_VERSION": "3",
            "ROS_DISTRO": "kilted",
        }
    )
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault(
        "FASTDDS_DEFAULT_PROFILES_FILE", str(root / "src" / "siad_sim_nodes" / "config" / "fastdds.xml")
    )
    return env


def ensure_ros_environment(argv: list[str]) -> None:
    """Re-exec `python -m siad_sim_nodes.cli argv` in the ROS environment unless already in it."""
    if os.environ.get(MARKER) == "1":
        return
    env = ros_environment()
    os.execve(sys.executable, [sys.executable, "-m", "siad_sim_nodes.cli", *argv], env)

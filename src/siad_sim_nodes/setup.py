"""Packaging of siad_sim_nodes: an ament_python package (colcon) and a pip package."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "siad_sim_nodes"
HERE = Path(__file__).resolve().parent
CONFIG_FILES = sorted(str(p.relative_to(HERE)) for p in HERE.glob("config/*.yaml"))

setup(
    name=PACKAGE,
    version="0.1.0",
    description="ROS 2 nodes and command line of the siad-sim SIAD deployment simulator",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    # files inside the python package (data/*.csv, config/*.yaml, uq/*.yaml of siad_sim_nodes)
    package_data={PACKAGE: ["data/*.csv", "config/*.yaml", "uq/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        # src/siad_sim_nodes/config/*.yaml -> share/siad_sim_nodes/config (ament resource lookup)
        ("share/" + PACKAGE + "/config", CONFIG_FILES),
    ],
    python_requires=">=3.11",
    install_requires=[],  # all dependencies are pinned in tools/requirements.lock
    zip_safe=False,
    maintainer="siad-sim",
    maintainer_email="siad-sim@example.com",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "siad-sim = siad_sim_nodes.cli:main",
            "siad_clock = siad_sim_nodes.nodes.clock:main",
            "siad_trajectory = siad_sim_nodes.nodes.trajectory:main",
            "siad_aero = siad_sim_nodes.nodes.aero:main",
            "siad_attitude = siad_sim_nodes.nodes.attitude:main",
            "siad_sensors = siad_sim_nodes.nodes.sensors:main",
            "siad_deploy_logic = siad_sim_nodes.nodes.deploy_logic:main",
            "siad_recorder = siad_sim_nodes.nodes.recorder:main",
            "siad_rerun_bridge = siad_sim_nodes.nodes.rerun_bridge:main",
            "siad_sensor_replay = siad_sim_nodes.nodes.sensor_replay:main",
            "siad_composed = siad_sim_nodes.nodes.composed:main",
        ],
    },
)

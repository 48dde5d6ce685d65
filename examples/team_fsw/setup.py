"""Packaging of the example team_fsw package (an ament_python package, built by colcon)."""

from setuptools import setup

PACKAGE = "team_fsw"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=[],
    zip_safe=False,
    maintainer="team-fsw",
    maintainer_email="team-fsw@siad-sim.org",
    description="Example flight software for siad-sim: a deploy rule as a plug-in and as a node",
    license="Apache-2.0",
    entry_points={"console_scripts": ["team_deploy_logic = team_fsw.node:main"]},
)

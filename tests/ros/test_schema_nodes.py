"""The schema walk at the nodes: every node declares its schema parameters with the schema's
range and refuses a value just outside it (ParameterError, the process's exit status 2), with
the same words as the scenario loader (tests/unit/test_schema.py walks run and campaign)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

from siad_sim_nodes.config import schema
from siad_sim_nodes.errors import ParameterError
from siad_sim_nodes.nodes.aero import AeroNode
from siad_sim_nodes.nodes.attitude import AttitudeNode
from siad_sim_nodes.nodes.clock import ClockNode
from siad_sim_nodes.nodes.deploy_logic import DeployLogicNode
from siad_sim_nodes.nodes.sensors import SensorsNode
from siad_sim_nodes.nodes.trajectory import TrajectoryNode

NODES = {
    schema.CLOCK: ClockNode,
    schema.TRAJECTORY: TrajectoryNode,
    schema.AERO: AeroNode,
    schema.ATTITUDE: AttitudeNode,
    schema.SENSORS: SensorsNode,
    schema.DEPLOY_LOGIC: DeployLogicNode,
}
CASES = [
    (node, name, param.key, value)
    for node in NODES
    for param, name in schema.node_params(node)
    if param.kind in ("float", "int")
    for value in param.outside_values()
]


@pytest.fixture(scope="module")
def context(request):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=97)  # the nodes are built, never spun: no traffic
    yield ctx
    ctx.try_shutdown()


@pytest.mark.parametrize("node, name, key, value", CASES, ids=[f"{n}.{p}={v!r}" for n, p, _, v in CASES])
def test_a_value_just_outside_the_range_is_refused_by_the_node(context, node, name, key, value):
    ros_value = int(value) if schema.param(key).kind == "int" else float(value)
    with pytest.raises(ParameterError) as caught:
        NODES[node](
            context=context,
            parameter_overrides=[Parameter(name, value=ros_value)],
            start_parameter_services=False,
            enable_rosout=False,
        )
    message = str(caught.value)
    assert f"node {node}" in message and name in message and "accepted" in message, message


def test_the_node_s_parameters_are_read_only_with_the_schema_s_range(context):
    node = AeroNode(context=context, start_parameter_services=False, enable_rosout=False)
    try:
        descriptor = node.describe_parameter("cmq_scale")
        assert descriptor.read_only
        assert descriptor.floating_point_range[0].from_value == 0.0
        assert descriptor.floating_point_range[0].to_value == 10.0
        assert "damping.scale" in descriptor.description
        assert not node.set_parameters([Parameter("cmq_scale", value=2.0)])[0].successful
        with pytest.raises(ParameterUninitializedException):  # no cap: unset, not a sentinel
            _ = node.get_parameter("cmq_max").value
    finally:
        node.destroy_node()


def test_a_node_process_exits_2_with_one_line(ros_domain):
    argv = [
        sys.executable,
        "-m",
        "siad_sim_nodes.nodes.composed",
        "aero",
        "--ros-args",
        "-p",
        "cmq_scale:=11.0",
    ]
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain)}
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "cmq_scale" in lines[0] and "damping.scale" in lines[0]
    assert "[0, 10]" in lines[0]

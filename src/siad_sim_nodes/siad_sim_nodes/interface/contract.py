"""The flight-software interface contract as data, and the start-up check of a team's node.

docs/fsw_interface.md is the same contract in words. Everything here is plain Python (no
rclpy): the supervisor hands `check_endpoints` what the ROS graph reports about the flight
software's node, and prints the first violation as one line that says what to change.

Topics the flight software uses (QoS: reliability / durability / depth of history):

    reads  /sensors/air_data  siad_msgs/msg/AirData            RELIABLE / VOLATILE, depth >= 100
    writes /deploy/command    siad_msgs/msg/DeployCommand      RELIABLE / TRANSIENT_LOCAL (or VOLATILE)
    writes /deploy/status     siad_msgs/msg/DeployLogicStatus  RELIABLE / VOLATILE (or TRANSIENT_LOCAL)
    writes /lockstep/ack      siad_msgs/msg/StepAck            RELIABLE / TRANSIENT_LOCAL  (READY, once)
    may read /clock           rosgraph_msgs/msg/Clock          any (use_sim_time's own subscription)

/deploy/status and /lockstep/ack are owed in lockstep only; a paced (--realtime) flight software
may publish commands alone. It must never read truth (TRUTH_TOPICS).
"""

from __future__ import annotations

from dataclasses import dataclass

from . import topics

READY_STEP = 2**64 - 1
"""StepAck.step of READY: the participant is connected and ready for step 0."""


@dataclass(frozen=True)
class Endpoint:
    """One publisher or subscription of the graph, as the ROS graph reports it."""

    node: str
    topic: str
    type: str  # 'siad_msgs/msg/AirData'
    kind: str  # 'publisher' | 'subscription'
    reliability: str  # 'reliable' | 'best_effort'
    durability: str  # 'volatile' | 'transient_local'


@dataclass(frozen=True)
class Requirement:
    topic: str
    kind: str  # what the flight software must have on the topic
    reliability: tuple[str, ...]
    durability: tuple[str, ...]
    lockstep_only: bool = False
    why: str = ""


REQUIREMENTS = (
    Requirement(
        topics.AIR_DATA,
        "subscription",
        ("reliable",),
        ("volatile",),
        why="siad-sim offers RELIABLE/VOLATILE air data; a TRANSIENT_LOCAL subscription does "
        "not match it and a BEST_EFFORT one may lose samples",
    ),
    Requirement(
        topics.DEPLOY_COMMAND,
        "publisher",
        ("reliable",),
        ("transient_local", "volatile"),
        why="a BEST_EFFORT command may be lost",
    ),
    Requirement(
        topics.DEPLOY_STATUS,
        "publisher",
        ("reliable",),
        ("volatile", "transient_local"),
        lockstep_only=True,
        why="the status of each tick acknowledges it to the clock",
    ),
    Requirement(
        topics.STEP_ACK,
        "publisher",
        ("reliable",),
        ("transient_local",),
        lockstep_only=True,
        why="READY is published once and must reach the clock even if it subscribes later",
    ),
)
OWN_TOPICS = (topics.DEPLOY_COMMAND, topics.DEPLOY_STATUS)
"""Topics only the flight software under test may publish."""
TRUTH_TOPICS = (topics.TRAJECTORY, topics.AERO, topics.PITCH)
"""Truth: the flight software must not subscribe to these."""


def _qos_name(value: str) -> str:
    return value.upper()


def missing_endpoints(node: str, endpoints: list[Endpoint], lockstep: bool) -> list[str]:
    """What the flight software NODE still lacks (empty: every required endpoint exists)."""
    missing = []
    for req in REQUIREMENTS:
        if req.lockstep_only and not lockstep:
            continue
        if not any(e.node == node and e.topic == req.topic and e.kind == req.kind for e in endpoints):
            missing.append(f"a {req.kind} on {req.topic}")
    return missing


def check_endpoints(node: str, endpoints: list[Endpoint], lockstep: bool, own_nodes: set[str]) -> list[str]:
    """Contract violations of the flight software NODE (each a one-line instruction)."""
    problems = []
    for e in endpoints:
        expected = topics.TYPES.get(e.topic)
        if e.node == node and expected and e.type != expected:
            problems.append(f"{node} uses {e.topic} with type {e.type}; the contract's type is {expected}")
    for req in REQUIREMENTS:
        if req.lockstep_only and not lockstep:
            continue
        for e in endpoints:
            if e.node != node or e.topic != req.topic or e.kind != req.kind:
                continue
            if e.reliability not in req.reliability:
                problems.append(
                    f"{node}'s {req.kind} on {req.topic} is {_qos_name(e.reliability)}; the contract "
                    f"requires {_qos_name(req.reliability[0])} ({req.why}): change its QoS reliability"
                )
            if e.durability not in req.durability:
                problems.append(
                    f"{node}'s {req.kind} on {req.topic} has durability {_qos_name(e.durability)}; the "
                    f"contract accepts {' or '.join(_qos_name(d) for d in req.durability)} ({req.why})"
                )
    for e in endpoints:
        if e.kind == "publisher" and e.topic in OWN_TOPICS and e.node != node and e.node not in own_nodes:
            problems.append(
                f"unknown node {e.node} publishes {e.topic}; only the flight software under test "
                f"({node}) may: stop it, or run it in another ROS domain"
            )
        if e.kind == "subscription" and e.node == node and e.topic in TRUTH_TOPICS:
            problems.append(
                f"{node} subscribes to {e.topic}, which is truth; the flight software under test may "
                f"read sensed air data ({topics.AIR_DATA}) only"
            )
    return problems

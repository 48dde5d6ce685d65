"""The supervisor's side of the flight-software socket, for an external flight-software node.

When the software under test is a team's own ROS 2 node (started by siad-sim with a command, or
attached: started by the team), the orchestrator's supervisor node
- finds it: by its name, or -- when no name is given -- as the one new node that publishes
  /deploy/command or /deploy/status;
- checks it against the contract before sim time starts (interface/contract.py): every
  endpoint it owes exists, with the type and QoS the contract requires; nobody else publishes
  the flight software's topics; it reads no truth. The first problem ends the run at start-up
  with one line that says what to change. Only then does the supervisor open its start gate
  (a READY of its own that the clock waits for);
- counts what the node publishes (an independent subscriber), so that the run's
  recording-complete check covers it too;
- keeps watching the graph during the run: a node that starts publishing the flight
  software's topics, or a flight software that leaves the graph, is a fault.
"""

from __future__ import annotations

import time
from collections import Counter

from ..errors import FlightSoftwareError
from ..interface import contract, topics

OUR_NODES = frozenset(
    {
        "siad_clock",
        "siad_trajectory",
        "siad_aero",
        "siad_attitude",
        "siad_sensors",
        "siad_deploy_logic",
        "siad_recorder",
        "siad_rerun_bridge",
        "siad_supervisor",
        "siad_player",
    }
)


UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
"""What the ROS graph reports as the node of an endpoint whose participant is not fully known yet."""


def _policy(value) -> str:
    return value.name.lower()


class FswSocket:
    """Discovery, contract check, counting and watching of an external flight software."""

    def __init__(self, node, name: str | None, lockstep: bool):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from siad_msgs.msg import DeployCommand, DeployLogicStatus, StepAck

        self.node = node
        self.name = name
        self.lockstep = lockstep
        self.received: Counter = Counter()
        self.gone_since: float | None = None
        volatile = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=topics.QUEUE_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        latched = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=topics.QUEUE_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        node.create_subscription(
            DeployCommand, topics.DEPLOY_COMMAND, self._count(topics.DEPLOY_COMMAND), volatile
        )
        node.create_subscription(
            DeployLogicStatus, topics.DEPLOY_STATUS, self._count(topics.DEPLOY_STATUS), volatile
        )
        node.create_subscription(StepAck, topics.STEP_ACK, self._ack, latched)

    def _count(self, topic: str):
        def on_message(_msg) -> None:
            self.received[topic] += 1

        return on_message

    def _ack(self, msg) -> None:
        if self.name is not None and msg.node == self.name:
            self.received[topics.STEP_ACK] += 1

    # --- the graph ------------------------------------------------------------------------

    def endpoints(self) -> list[contract.Endpoint]:
        out = []
        for topic in (*topics.TYPES, topics.RECORDER_STATUS):
            for kind, infos in (
                ("publisher", self.node.get_publishers_info_by_topic(topic)),
                ("subscription", self.node.get_subscriptions_info_by_topic(topic)),
            ):
                for info in infos:
                    if info.node_name == UNKNOWN_NODE:  # discovery still incomplete: ask again later
                        continue
                    qos = info.qos_profile
                    out.append(
                        contract.Endpoint(
                            info.node_name,
                            topic,
                            info.topic_type,
                            kind,
                            _policy(qos.reliability),
                            _policy(qos.durability),
                        )
                    )
        return out

    def node_names(self) -> set[str]:
        return {name for name, _ns in self.node.get_node_names_and_namespaces()}

    def discover(self, spin, deadline: float, alive) -> str:
        """The flight software's node name (waits for it to appear; SPIN(seconds) serves ROS)."""
        while time.monotonic() < deadline:
            alive()
            names = self.node_names()
            if self.name is not None:
                if self.name in names:
                    return self.name
            else:
                found = sorted(
                    {
                        e.node
                        for e in self.endpoints()
                        if e.kind == "publisher"
                        and e.topic in contract.OWN_TOPICS
                        and e.node not in OUR_NODES
                    }
                )
                if len(found) > 1:
                    raise FlightSoftwareError(
                        f"flight software: {len(found)} nodes publish its topics ({', '.join(found)}); "
                        "name the one under test with --fsw-node (or deploy_logic.external.node)"
                    )
                if found:
                    self.name = found[0]
                    return self.name
            spin(0.1)
        what = f"node {self.name}" if self.name else "a node publishing /deploy/command"
        raise FlightSoftwareError(
            f"flight software: no {what} appeared in the run's ROS domain in time; start it with "
            "ROS_DOMAIN_ID set to the run's domain (printed above) and ROS_AUTOMATIC_DISCOVERY_RANGE="
            "LOCALHOST, and check its node name"
        )

    def check(self, spin, deadline: float, alive) -> None:
        """Wait until the flight software has every endpoint it owes, then check the contract."""
        settle = None
        while True:
            alive()
            endpoints = self.endpoints()
            missing = contract.missing_endpoints(self.name, endpoints, self.lockstep)
            if not missing:
                settle = settle or time.monotonic() + 0.3  # let the graph report every endpoint
                if time.monotonic() >= settle:
                    break
            elif time.monotonic() >= deadline:
                mode = "in lockstep" if self.lockstep else "paced"
                raise FlightSoftwareError(
                    f"flight software {self.name} lacks {', '.join(missing)} (owed {mode}; "
                    "docs/fsw_interface.md); for a node that only reads air data and publishes "
                    "commands, run with --realtime"
                    if self.lockstep
                    else f"flight software {self.name} lacks {', '.join(missing)}"
                )
            spin(0.05)
        problems = contract.check_endpoints(self.name, endpoints, self.lockstep, set(OUR_NODES))
        if problems:
            raise FlightSoftwareError(f"flight software contract: {problems[0]}")

    def wait_until_recorded(self, spin, deadline: float, alive, supervisor) -> None:
        """Until the recorder is matched with every publisher of the flight software's topics.

        Discovery is pairwise: the supervisor seeing the team's node says nothing about the
        recorder, and a publisher the recorder has not matched yet loses its messages to the
        recording (measured before this wait: 347 of 451 /deploy/status messages of a team's
        node missing, and a 20 s wait for them at the end)."""
        owed = [t for t in (*contract.OWN_TOPICS, topics.STEP_ACK) if t in topics.TYPES]
        while True:
            alive()
            # every publisher the supervisor's graph shows, but the supervisor's own start gate
            publishers = {
                t: sum(
                    1 for i in self.node.get_publishers_info_by_topic(t) if i.node_name != "siad_supervisor"
                )
                for t in owed
            }
            matched = supervisor.recorder_publishers
            short = [t for t in owed if matched.get(t, 0) < publishers[t]]
            if not short:
                return
            if time.monotonic() >= deadline:
                raise FlightSoftwareError(
                    f"the recorder did not discover {self.name}'s publishers on {', '.join(short)} in "
                    "time; check that the node runs in the run's ROS domain on this host"
                )
            spin(0.05)

    def watch(self) -> str | None:
        """A fault description if the graph broke the contract during the run, else None."""
        endpoints = self.endpoints()
        intruders = sorted(
            {
                e.node
                for e in endpoints
                if e.kind == "publisher"
                and e.topic in contract.OWN_TOPICS
                and e.node != self.name
                and e.node not in OUR_NODES
            }
        )
        if intruders:
            return (
                f"flight software contract: unknown node {intruders[0]} started publishing the flight "
                f"software's topics during the run; only {self.name} may"
            )
        if self.name not in self.node_names():
            self.gone_since = self.gone_since or time.monotonic()
            if time.monotonic() - self.gone_since > 1.0:
                return f"flight software {self.name} left the ROS graph during the run"
        else:
            self.gone_since = None
        return None

    def published(self) -> dict:
        """What the flight software published, as counted by this independent subscriber."""
        return dict(self.received)

"""The rclpy helper of the flight-software socket: a team's own node in lockstep in a few lines.

    import rclpy
    from rclpy.node import Node
    from siad_sim_nodes.fsw.ros import LockstepFlightSoftware
    from team_fsw.rule import TeamRule

    rclpy.init()
    node = Node("team_fsw")
    LockstepFlightSoftware(node, TeamRule({"mach_max": 2.2}))
    rclpy.spin(node)

It does what docs/fsw_interface.md asks of a lockstep participant, with the contract's QoS:
subscribes to /sensors/air_data; at every tick k (the tick rate from SIAD_SIM_FSW_RATE_HZ, set
by siad-sim when it starts the node, else the node parameter `fsw_rate_hz`, else 20 Hz; the
physics rate likewise from SIAD_SIM_PHYSICS_HZ / `physics_hz` / 100 Hz) it runs the DeployLogic
once the AirData message covering k has arrived, publishes its commands on /deploy/command
and then a DeployLogicStatus on /deploy/status (the tick's acknowledgement), and it announces
READY on /lockstep/ack once siad-sim's nodes are matched. The DeployLogic runs in the same
PluginHost as in siad-sim's own deploy-logic node, so it behaves identically.

In paced mode (SIAD_SIM_MODE=paced: `siad-sim run --realtime`) it does the same; siad-sim then
simply does not wait for it.

Many runs in one graph (`campaign --graph`, docs/fsw_interface.md): on a RunReset on /siad/run
whose sequence is new, it resets the DeployLogic (its reset(), else a new instance from
`factory`), forgets the run before, waits until its publishers are matched again as at the
first READY (siad-sim's nodes were built anew), and announces READY with next_step = the
RunReset's sequence.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from siad_msgs.msg import AirData, DeployCommand, DeployLogicStatus, RunReset, StepAck

from ..errors import FlightSoftwareError
from ..interface import topics
from ..interface.contract import READY_STEP
from .host import PluginHost
from .protocol import DeployLogic

STATE_CODES = {
    "CRUISE": 0,
    "SIAD_ARMED": 1,
    "SIAD_DEPLOYED": 2,
    "CHUTE_ARMED": 3,
    "CHUTE_DEPLOYED": 4,
    "SAFE": 5,
}
STATE_OTHER = 255

RELIABLE_VOLATILE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
RELIABLE_LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
RUN_RESET_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
READY_WHEN = {
    # our publisher topic: siad-sim nodes that must be subscribed before READY
    topics.DEPLOY_COMMAND: ("siad_aero",),
    topics.DEPLOY_STATUS: ("siad_aero", "siad_clock"),
}


def _rate(env: str, node: Node, name: str, default: float) -> float:
    if os.environ.get(env):
        return float(os.environ[env])
    if not node.has_parameter(name):
        node.declare_parameter(name, default)
    return float(node.get_parameter(name).value)


class LockstepFlightSoftware:
    """Makes NODE the flight software of a siad-sim run, running LOGIC (see the module docstring)."""

    def __init__(
        self,
        node: Node,
        logic: DeployLogic,
        tick_timeout_s: float = 1.0,
        factory: Callable[[], DeployLogic] | None = None,
    ) -> None:
        self.node = node
        physics_hz = _rate("SIAD_SIM_PHYSICS_HZ", node, "physics_hz", 100.0)
        fsw_hz = _rate("SIAD_SIM_FSW_RATE_HZ", node, "fsw_rate_hz", 20.0)
        self.dt = 1.0 / physics_hz
        self.host = PluginHost(
            logic,
            round(physics_hz / fsw_hz),
            self.dt,
            tick_timeout_s,
            name=f"{node.get_name()} ({type(logic).__name__})",
            factory=factory,
        )
        self.command_pub = node.create_publisher(DeployCommand, topics.DEPLOY_COMMAND, RELIABLE_LATCHED)
        self.status_pub = node.create_publisher(DeployLogicStatus, topics.DEPLOY_STATUS, RELIABLE_VOLATILE)
        self.ack_pub = node.create_publisher(StepAck, topics.STEP_ACK, RELIABLE_LATCHED)
        node.create_subscription(AirData, topics.AIR_DATA, self.on_air_data, RELIABLE_VOLATILE)
        node.create_subscription(RunReset, topics.RUN_RESET, self.on_reset, RUN_RESET_QOS)
        self.sequence = 0  # RunReset.sequence of the run being flown
        self.old_readers: set[bytes] = set()  # siad-sim's subscriptions of the runs before a reset
        self.run_readers: set[bytes] = set()  # ... and those of this run, taken at its READY
        self._forget_run()
        self._ready_timer = node.create_timer(0.05, self._announce_ready)

    def _forget_run(self) -> None:
        self.samples: dict[int, Any] = {}
        self.next_delivery = 0
        self.covered_through = -1
        self.next_tick = 0
        self.ready = False

    def _readers(self) -> dict[str, set]:
        """{topic of ours: {(node name, endpoint gid)} of siad-sim's subscriptions that READY waits for}."""
        return {
            topic: {
                (i.node_name, bytes(i.endpoint_gid))
                for i in self.node.get_subscriptions_info_by_topic(topic)
                if i.node_name in wanted
            }
            for topic, wanted in READY_WHEN.items()
        }

    def _announce_ready(self) -> None:
        # Every siad-sim node READY_WHEN names subscribes to our topic -- after a reset, with a
        # subscription the run before did not have (the nodes were built anew). Fast DDS matches
        # our writer with a reader when this participant discovers it.
        current = self._readers()
        for topic, readers in current.items():
            new = {name for name, gid in readers if gid not in self.old_readers}
            if not set(READY_WHEN[topic]) <= new:
                return
        if not self.node.get_publishers_info_by_topic(topics.AIR_DATA):
            return
        # taken now, before any reset: a later graph's readers cannot be among them
        self.run_readers = {gid for readers in current.values() for _name, gid in readers}
        self._ready_timer.cancel()
        self.ack_pub.publish(StepAck(step=READY_STEP, next_step=self.sequence, node=self.node.get_name()))
        self.ready = True

    def on_reset(self, msg: RunReset) -> None:
        """A new run of the same graph: reset, then READY with next_step = msg.sequence."""
        if msg.sequence <= self.sequence:
            return  # the run being flown (a fresh graph announces sequence 0)
        self.sequence = msg.sequence
        self.old_readers |= self.run_readers
        self._ready_timer.cancel()
        try:
            self.host.reset()
        except FlightSoftwareError as exc:  # no READY: siad-sim names this node as not reset
            self.node.get_logger().error(f"cannot reset for run sequence {msg.sequence}: {exc}")
            return
        self._forget_run()
        self._ready_timer = self.node.create_timer(0.05, self._announce_ready)

    def on_air_data(self, msg: AirData) -> None:
        self.samples[msg.step] = msg
        while True:
            pending = self.samples.get(self.next_delivery)
            if pending is not None and pending.step <= self.next_tick:
                del self.samples[self.next_delivery]
                self.host.deliver(
                    pending.step,
                    pending.mach,
                    pending.mach_valid,
                    pending.alpha_deg,
                    pending.alpha_valid,
                    pending.sample_time,
                )
                self.covered_through = pending.next_step - 1
                self.next_delivery = pending.next_step
                continue
            if self.covered_through >= self.next_tick:
                self.tick(self.next_tick)
                continue
            return

    def tick(self, k: int) -> None:
        t = k * self.dt
        stamp = _stamp(t)
        for command in self.host.tick(k):
            self.command_pub.publish(
                DeployCommand(
                    stamp=stamp,
                    step=k,
                    sim_time=t,
                    reason=command.reason,
                    command=DeployCommand.SIAD_DEPLOY
                    if command.command == "SIAD_DEPLOY"
                    else DeployCommand.PARACHUTE_DEPLOY,
                    state=STATE_CODES.get(command.state, STATE_OTHER),
                    sensed_mach=command.sensed_mach,
                    sensed_alpha=command.sensed_alpha,
                    sensed_alpha_envelope=command.sensed_alpha_envelope,
                )
            )
        status = self.host.last_status
        issued = {c.command: c.sim_time for c in self.host.issued}
        self.next_tick = k + self.host.period
        self.status_pub.publish(
            DeployLogicStatus(
                stamp=stamp,
                step=k,
                next_step=self.next_tick,
                commands_issued=len(self.host.issued),
                state=STATE_CODES.get(status.state, STATE_OTHER),
                fault=status.fault,
                sensed_mach=_nan(
                    status.sensed_mach if status.sensed_mach is not None else self.host.sample_at(k).mach
                ),
                sensed_alpha_envelope=_nan(math.radians(status.sensed_alpha_envelope_deg)),
                input_stale=bool(status.input_stale),
                siad_commanded="SIAD_DEPLOY" in issued,
                parachute_commanded="PARACHUTE_DEPLOY" in issued,
                siad_command_time=issued.get("SIAD_DEPLOY", math.nan),
                parachute_command_time=issued.get("PARACHUTE_DEPLOY", math.nan),
            )
        )


def _stamp(seconds: float) -> Any:
    from builtin_interfaces.msg import Time

    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _nan(value: float) -> float:
    return float(value) if value is not None and math.isfinite(value) else math.nan

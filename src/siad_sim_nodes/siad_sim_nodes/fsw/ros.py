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
"""

from __future__ import annotations

import math
import os
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from siad_msgs.msg import AirData, DeployCommand, DeployLogicStatus, StepAck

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

    def __init__(self, node: Node, logic: DeployLogic, tick_timeout_s: float = 1.0) -> None:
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
        )
        self.command_pub = node.create_publisher(DeployCommand, topics.DEPLOY_COMMAND, RELIABLE_LATCHED)
        self.status_pub = node.create_publisher(DeployLogicStatus, topics.DEPLOY_STATUS, RELIABLE_VOLATILE)
        self.ack_pub = node.create_publisher(StepAck, topics.STEP_ACK, RELIABLE_LATCHED)
        node.create_subscription(AirData, topics.AIR_DATA, self.on_air_data, RELIABLE_VOLATILE)
        self.samples: dict[int, Any] = {}
        self.next_delivery = 0
        self.covered_through = -1
        self.next_tick = 0
        self.ready = False
        self._ready_timer = node.create_timer(0.05, self._announce_ready)

    def _announce_ready(self) -> None:
        for topic, wanted in READY_WHEN.items():
            subscribers = {i.node_name for i in self.node.get_subscriptions_info_by_topic(topic)}
            if not set(wanted) <= subscribers:
                return
        if not self.node.get_publishers_info_by_topic(topics.AIR_DATA):
            return
        self._ready_timer.cancel()
        self.ack_pub.publish(StepAck(step=READY_STEP, next_step=0, node=self.node.get_name()))
        self.ready = True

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

"""Deploy-logic node: the flight software under test, hosted as a ROS 2 node.

It runs any flight-software plug-in (siad_sim_nodes.fsw: the built-in state machine by default,
or the team's `PATH.py:Class` / `module:Class` named by the `plugin` parameter, with its JSON
`plugin_params`) through fsw.host.PluginHost, the same host the in-process campaign engine uses.
It sees sensed air data only (never truth). Every delivered sample goes to the plug-in's
`on_sample`; at every tick (logic_rate_hz, first at step 0) it runs `step`, publishes each
command once and then its DeployLogicStatus, which acknowledges the tick to the clock.

A tick at step k runs once the clock has reached k and the AirData message that covers k (the
newest one with step <= k < next_step) has arrived -- and only deliveries at steps <= k are
shown to the plug-in before it -- so the commands are the same in every run, mode and engine.
A plug-in that raises, returns garbage, breaks the contract or takes longer than
tick_timeout_s stops this node with a fault naming the plug-in (exit status 1); the recorder
keeps everything published before.
"""

from __future__ import annotations

import json
import math

from rosgraph_msgs.msg import Clock as ClockMsg
from siad_msgs.msg import AirData, DeployCommand, DeployLogicStatus

from ..errors import ConfigurationError, FlightSoftwareError
from ..flight_software.deploy_logic import DEG
from ..fsw.host import PluginHost
from ..fsw.loader import make_plugin
from ..fsw.spec import BUILTIN
from ..interface import topics
from .lockstep import LockstepNode, NodeFault, ParameterError, from_stamp, run_nodes, step_of, to_stamp
from .parameters import declare_plumbing

STATE_CODES = {
    name: getattr(DeployLogicStatus, f"STATE_{name}")
    for name in ("CRUISE", "SIAD_ARMED", "SIAD_DEPLOYED", "CHUTE_ARMED", "CHUTE_DEPLOYED", "SAFE")
}


def state_code(name: str) -> int:
    """DeployLogicStatus.STATE_* of a state name; STATE_OTHER for a plug-in's own names."""
    return STATE_CODES.get(name, DeployLogicStatus.STATE_OTHER)


def builtin_parameters(node: LockstepNode) -> dict:
    """The built-in logic's params: the schema's deploy_logic.* values, the tick rate and dt."""
    from dataclasses import fields

    from ..flight_software.deploy_logic import DeployLogicParameters

    p = node.parameters
    values = {f.name: p[f.name] for f in fields(DeployLogicParameters) if f.name in p}
    values["physics_dt"] = node.dt
    return values


class DeployLogicNode(LockstepNode):
    def __init__(self, **kwargs):
        super().__init__("siad_deploy_logic", **kwargs)
        self.plugin = declare_plumbing(self, "plugin", BUILTIN, "builtin, PATH.py:Class or module:Class")
        raw = declare_plumbing(self, "plugin_params", "{}", "a JSON object of the plug-in's parameters")
        try:
            params = json.loads(raw)
        except ValueError:
            raise ParameterError(f"node {self.get_name()}: parameter plugin_params is not JSON") from None
        if not isinstance(params, dict):
            raise ParameterError(
                f"node {self.get_name()}: parameter plugin_params: accepted is a JSON object"
            )
        if self.plugin == BUILTIN:
            params = builtin_parameters(self)
        try:
            logic = make_plugin(self.plugin, params)
        except ConfigurationError as exc:
            raise ParameterError(f"node {self.get_name()}: {exc}") from None
        period = round(self.rate_hz / self.parameters["logic_rate_hz"])
        self.host = PluginHost(
            logic,
            period,
            self.dt,
            self.parameters["tick_timeout_s"],
            name=self.plugin,
            factory=lambda: make_plugin(self.plugin, params),
        )
        self.command_pub = self.make_publisher(DeployCommand, topics.DEPLOY_COMMAND)
        self.status_pub = self.make_publisher(DeployLogicStatus, topics.DEPLOY_STATUS)
        self.subscribe(ClockMsg, topics.CLOCK, self.on_clock)
        self.subscribe(AirData, topics.AIR_DATA, self.on_air_data)
        self.clock_step = -1
        self.samples = {}
        self.covered_through = -1  # every AirData delivery up to this step has arrived
        self.next_delivery = 0
        self.next_tick = 0

    def on_clock(self, msg):
        self.clock_step = step_of(from_stamp(msg.clock), self.dt)
        self.process()

    def on_air_data(self, msg):
        self.samples[msg.step] = msg
        self.process()

    def process(self):
        try:
            self._process()
        except FlightSoftwareError as exc:
            raise NodeFault(self.get_name(), exc) from exc

    def _process(self):
        while True:
            msg = self.samples.get(self.next_delivery)
            if msg is not None and msg.step <= self.next_tick:  # a delivery the next tick sees
                del self.samples[self.next_delivery]
                self.host.deliver(
                    msg.step, msg.mach, msg.mach_valid, msg.alpha_deg, msg.alpha_valid, msg.sample_time
                )
                self.covered_through = msg.next_step - 1
                self.next_delivery = msg.next_step
                continue
            if self.clock_step >= self.next_tick and self.covered_through >= self.next_tick:
                self.tick(self.next_tick)
                continue
            return

    def tick(self, k: int) -> None:
        t = k * self.dt
        for command in self.host.tick(k):
            self.send(
                topics.DEPLOY_COMMAND,
                DeployCommand(
                    stamp=to_stamp(t),
                    step=k,
                    command=DeployCommand.SIAD_DEPLOY
                    if command.command == "SIAD_DEPLOY"
                    else DeployCommand.PARACHUTE_DEPLOY,
                    reason=command.reason,
                    state=state_code(command.state),
                    sensed_mach=command.sensed_mach,
                    sensed_alpha=command.sensed_alpha,
                    sensed_alpha_envelope=command.sensed_alpha_envelope,
                    sim_time=command.sim_time,
                ),
            )
        status = self.host.last_status
        sample = self.host.sample_at(k)
        issued = {c.command: c for c in self.host.issued}
        self.next_tick = k + self.host.period
        mach = status.sensed_mach if status.sensed_mach is not None else sample.mach
        self.send(
            topics.DEPLOY_STATUS,
            DeployLogicStatus(
                stamp=to_stamp(t),
                step=k,
                next_step=self.next_tick,
                commands_issued=len(self.host.issued),
                state=state_code(status.state),
                sensed_mach=_finite_or_nan(mach),
                sensed_alpha_envelope=_finite_or_nan(status.sensed_alpha_envelope_deg * DEG),
                input_stale=bool(status.input_stale),
                siad_commanded="SIAD_DEPLOY" in issued,
                parachute_commanded="PARACHUTE_DEPLOY" in issued,
                siad_command_time=issued["SIAD_DEPLOY"].sim_time if "SIAD_DEPLOY" in issued else math.nan,
                parachute_command_time=issued["PARACHUTE_DEPLOY"].sim_time
                if "PARACHUTE_DEPLOY" in issued
                else math.nan,
                fault=status.fault,
            ),
        )
        self.steps_done += 1  # the status of tick k acknowledges it (ACK_TOPICS)

    def extra_stats(self):
        return {
            "plugin": self.plugin,
            "state": self.host.last_status.state,
            "commands": [c.as_dict() for c in self.host.issued],
            "history": [{"step": s, "time": t, "state": state} for s, t, state in self.host.history()],
            "faults": self.host.faults(),
            "plugin_busy_s": self.host.busy_seconds,
            "plugin_worst_tick_s": self.host.worst_tick_s,
        }


def _finite_or_nan(value):
    return float(value) if value is not None and math.isfinite(value) else math.nan


def main(args=None):
    import sys

    sys.exit(run_nodes([DeployLogicNode], args=args))


if __name__ == "__main__":
    main()

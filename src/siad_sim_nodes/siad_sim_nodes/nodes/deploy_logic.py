"""Deploy-logic node: the flight software under test, as a ROS 2 node.

Thin adapter around siad_sim_nodes.flight_software.deploy_logic.DeployStateMachine.
It sees sensed air data only (never truth). Every delivered sample goes to the
state machine's input monitors; on its logic ticks (logic_rate_hz) it runs the
state machine, publishes each command once (reliable, transient local) and
publishes its status. A tick runs once the clock has reached it and every
AirData delivery scheduled up to it has arrived, so the commands are the same
in every run. Thresholds are ROS parameters validated by
DeployLogicParameters; an invalid one stops the node with exit status 2.
"""

from __future__ import annotations

import math
from dataclasses import fields

from rosgraph_msgs.msg import Clock as ClockMsg
from siad_msgs.msg import AirData, DeployCommand, DeployLogicStatus

from ..core.sensors import SensedAirData
from ..errors import ConfigurationError
from ..flight_software.deploy_logic import CommandType, DeployLogicParameters, DeployStateMachine
from ..interface import topics
from .lockstep import LockstepNode, ParameterError, from_stamp, run_nodes, step_of, to_stamp

COMMAND_CODES = {
    CommandType.SIAD_DEPLOY: DeployCommand.SIAD_DEPLOY,
    CommandType.PARACHUTE_DEPLOY: DeployCommand.PARACHUTE_DEPLOY,
}


def state_code(name: str) -> int:
    """DeployLogicStatus.STATE_* of a state machine state name."""
    return getattr(DeployLogicStatus, f"STATE_{name}")


def declare_logic_parameters(node, dt: float) -> DeployLogicParameters:
    values = {}
    for f in fields(DeployLogicParameters):
        if f.name == "physics_dt":
            continue
        values[f.name] = node.declare_parameter(f.name, f.default).value
    values["physics_dt"] = dt
    try:
        return DeployLogicParameters.from_parameters(values)
    except ConfigurationError as exc:
        raise ParameterError(f"node {node.get_name()}: {exc}") from None


class DeployLogicNode(LockstepNode):
    def __init__(self, **kwargs):
        super().__init__("siad_deploy_logic", **kwargs)
        self.parameters = declare_logic_parameters(self, self.dt)
        self.logic = DeployStateMachine(self.parameters)
        self.period = self.parameters.logic_period_steps
        self.command_pub = self.make_publisher(DeployCommand, topics.DEPLOY_COMMAND)
        self.status_pub = self.make_publisher(DeployLogicStatus, topics.DEPLOY_STATUS)
        self.subscribe(ClockMsg, topics.CLOCK, self.on_clock)
        self.subscribe(AirData, topics.AIR_DATA, self.on_air_data)
        self.clock_step = -1
        self.samples = {}
        self.delivered_through = -1  # every scheduled AirData up to this step has arrived
        self.next_delivery = 0
        self.next_tick = 0
        self.issued = 0

    def on_clock(self, msg):
        self.clock_step = step_of(from_stamp(msg.clock), self.dt)
        self.process()

    def on_air_data(self, msg):
        self.samples[msg.step] = msg
        self.process()

    def _absorb_samples(self):
        """Feed, in step order, the samples whose predecessors have all arrived."""
        while self.next_delivery in self.samples:
            msg = self.samples.pop(self.next_delivery)
            if msg.mach_valid or msg.alpha_valid:
                self.logic.on_air_data(
                    SensedAirData(
                        msg.step,
                        from_stamp(msg.stamp),
                        msg.mach,
                        msg.mach_valid,
                        msg.alpha,
                        msg.alpha_valid,
                        msg.sample_time,
                    )
                )
            self.delivered_through = msg.next_step - 1
            self.next_delivery = msg.next_step

    def process(self):
        self._absorb_samples()
        while self.clock_step >= self.next_tick and self.delivered_through >= self.next_tick:
            k = self.next_tick
            t = k * self.dt
            for command in self.logic.update(k, t):
                self.issued += 1
                self.send(
                    topics.DEPLOY_COMMAND,
                    DeployCommand(
                        stamp=to_stamp(t),
                        step=k,
                        command=COMMAND_CODES[command.command],
                        reason=command.reason,
                        state=state_code(command.state),
                        sensed_mach=command.sensed_mach,
                        sensed_alpha=command.sensed_alpha,
                        sensed_alpha_envelope=command.sensed_alpha_envelope,
                        sim_time=command.sim_time,
                    ),
                )
            status = self.logic.status()
            self.next_tick = k + self.period
            self.send(
                topics.DEPLOY_STATUS,
                DeployLogicStatus(
                    stamp=to_stamp(t),
                    step=k,
                    next_step=self.next_tick,
                    commands_issued=self.issued,
                    state=state_code(status.state),
                    sensed_mach=_finite_or_nan(status.sensed_mach),
                    sensed_alpha_envelope=_finite_or_nan(status.sensed_alpha_envelope),
                    input_stale=status.input_stale,
                    siad_commanded=status.siad_commanded,
                    parachute_commanded=status.parachute_commanded,
                    siad_command_time=status.siad_command_time,
                    parachute_command_time=status.parachute_command_time,
                    fault=status.fault,
                ),
            )
            self.steps_done += 1  # the status of tick k acknowledges it (ACK_TOPICS)

    def extra_stats(self):
        from dataclasses import asdict

        return {
            "state": self.logic.state.value,
            "commands": [c.as_dict() for c in self.logic.commands],
            "history": [asdict(t) for t in self.logic.history],
            "faults": list(self.logic.faults),
        }


def _finite_or_nan(value):
    return float(value) if value is not None and math.isfinite(value) else math.nan


def main(args=None):
    import sys

    sys.exit(run_nodes([DeployLogicNode], args=args))


if __name__ == "__main__":
    main()

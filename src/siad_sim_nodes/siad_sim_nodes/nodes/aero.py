"""Aero node: coefficients and mass properties of the current configuration, each step.

Thin adapter around siad_sim_nodes.core.vehicle. Commands really act: the SIAD
starts inflating at the sim time of the DeployCommand that reaches this node
(the inflation fraction of step k is f(t_k - t_command)), and the parachute
command marks the vehicle as under parachute (the trajectory node ends the run
a margin later). To stay deterministic the node computes step k only when it
has the trajectory state of step k, the pitch state of step k-1 (for the
reported C_mq at the latest alpha) and the deploy logic's status of every
tick before k, with every command that status announces.
"""

from __future__ import annotations

import math
import time

from siad_msgs.msg import (
    AeroCoefficients,
    DeployCommand,
    DeployLogicStatus,
    PitchState,
    TrajectoryState,
    VehicleEvent,
)

from ..core.damping import DampingParameterization
from ..core.pitch import DEG
from ..core.vehicle import CONFIG_SIAD, Vehicle, inflation_fraction
from ..errors import ConfigurationError, FlightSoftwareError
from ..interface import topics
from .lockstep import LockstepNode, NodeFault, ParameterError, run_nodes, to_stamp
from .parameters import declare_plumbing

NAN = float("nan")
COMMAND_NAMES = {DeployCommand.SIAD_DEPLOY: "SIAD_DEPLOY", DeployCommand.PARACHUTE_DEPLOY: "PARACHUTE_DEPLOY"}
STATE_CODES = frozenset((*range(6), 255))  # DeployLogicStatus.STATE_*


class AeroNode(LockstepNode):
    def __init__(self, **kwargs):
        super().__init__("siad_aero", **kwargs)
        p = self.parameters
        try:
            damping = DampingParameterization(
                cmq_max=p["cmq_max"],
                scale=p["cmq_scale"],
                delta_mach=p["cmq_delta_mach"],
                delta_alpha_deg=p["cmq_delta_alpha_deg"],
            )
            siad = None if p["siad"] == "none" else p["siad"]
            self.vehicle = Vehicle(siad, damping, p["inflation_duration_s"])
        except ConfigurationError as exc:
            raise ParameterError(f"node siad_aero: {exc}") from None
        self.alpha0 = p["initial_alpha_deg"] * DEG
        self.wait_for_deploy_logic = declare_plumbing(
            self, "wait_for_deploy_logic", True, "true (lockstep with the flight software) or false"
        )
        self.fsw_node = declare_plumbing(self, "fsw_node", "siad_deploy_logic", "a ROS node name")
        self.alpha_step = self.vehicle.damping.alpha_step_deg * DEG
        self.pub = self.make_publisher(AeroCoefficients, topics.AERO)
        self.event_pub = self.make_publisher(VehicleEvent, topics.VEHICLE_EVENTS)
        self.trajectory = {}
        self.pitch = {}
        self.subscribe_by_step(TrajectoryState, topics.TRAJECTORY, self.trajectory)
        self.subscribe_by_step(PitchState, topics.PITCH, self.pitch)
        self.subscribe(DeployCommand, topics.DEPLOY_COMMAND, self.on_command)
        self.subscribe(DeployLogicStatus, topics.DEPLOY_STATUS, self.on_status)
        self.commands = []
        self.commands_applied = 0
        self.status_next_step = 0  # the deploy logic's first tick is step 0
        self.commands_announced = 0
        self.next_step = 0
        self.deploy_time = None
        self.deploy_mach = NAN
        self.parachute_time = None
        self.inflated_reported = False
        self.previous_mach = NAN
        self.command_log: list[dict] = []  # every command: its step, arrival and effect step

    def on_command(self, msg):
        try:
            self.check_command(msg)
        except FlightSoftwareError as exc:
            raise NodeFault(self.get_name(), exc) from exc
        self.commands.append(msg)
        self.command_log.append(
            {
                "command": COMMAND_NAMES[msg.command],
                "step": int(msg.step),
                "sim_time": float(msg.sim_time),
                "reason": msg.reason,
                "arrival_step": self.next_step,
                "arrival_wall": time.monotonic(),
                "effect_step": None,
            }
        )
        self.process()

    def check_command(self, msg) -> None:
        """The interface contract of a DeployCommand (docs/fsw_interface.md); FlightSoftwareError."""
        who = f"flight software {self.fsw_node} broke the contract"
        if msg.command not in COMMAND_NAMES:
            raise FlightSoftwareError(
                f"{who}: DeployCommand.command={msg.command}; accepted are "
                "SIAD_DEPLOY=1 and PARACHUTE_DEPLOY=2"
            )
        name = COMMAND_NAMES[msg.command]
        earlier = next((c for c in self.command_log if c["command"] == name), None)
        if earlier is not None:
            raise FlightSoftwareError(
                f"{who}: a second {name} at step {msg.step} (the first at step "
                f"{earlier['step']}); commands are latched: each kind once per run"
            )
        if name == "PARACHUTE_DEPLOY" and not any(c["command"] == "SIAD_DEPLOY" for c in self.command_log):
            raise FlightSoftwareError(
                f"{who}: PARACHUTE_DEPLOY at step {msg.step} before SIAD_DEPLOY; the SIAD comes first"
            )
        if msg.state not in STATE_CODES:
            raise FlightSoftwareError(
                f"{who}: DeployCommand.state={msg.state}; accepted are the "
                "DeployLogicStatus.STATE_* codes (0-5, 255 for a state of its own)"
            )
        if not self.wait_for_deploy_logic:
            return  # paced: a command takes effect when it arrives, whatever its step says
        stamp = msg.stamp.sec + msg.stamp.nanosec * 1e-9
        if (
            not math.isfinite(msg.sim_time)
            or abs(msg.sim_time - msg.step * self.dt) > 1e-6
            or abs(stamp - msg.sim_time) > 1e-6
        ):
            raise FlightSoftwareError(
                f"{who}: {name} has step {msg.step}, sim_time {msg.sim_time!r} and "
                f"stamp {stamp:.9f}; accepted is sim_time = stamp = step * dt "
                f"({self.dt:g} s)"
            )
        if msg.step > self.next_step:
            raise FlightSoftwareError(
                f"{who}: {name} has step {msg.step}, ahead of the simulation "
                f"(step {self.next_step}); accepted is the step of the tick"
            )

    def on_status(self, msg):
        self.status_next_step = max(self.status_next_step, msg.next_step)
        self.commands_announced = max(self.commands_announced, msg.commands_issued)
        self.process()

    def ready(self, k: int) -> bool:
        if k not in self.trajectory or (k > 0 and k - 1 not in self.pitch):
            return False
        if self.wait_for_deploy_logic and k > 0:
            return self.status_next_step > k - 1 and len(self.commands) >= self.commands_announced
        return True

    def process(self):
        while self.ready(self.next_step):
            k = self.next_step
            self.apply_commands(k)
            traj = self.trajectory.pop(k)
            alpha = self.pitch.pop(k - 1).alpha if k > 0 else self.alpha0
            self.publish_coefficients(k, traj, alpha)
            self.previous_mach = traj.mach
            self.next_step = k + 1  # the coefficients of step k acknowledge it (ACK_TOPICS)

    def apply_commands(self, k: int):
        """Apply, in issue order, the commands that act from step k on: in lockstep those issued
        at a tick before k; paced (not waiting for the flight software), those that arrived."""
        t = k * self.dt
        while self.commands_applied < len(self.commands) and (
            not self.wait_for_deploy_logic or self.commands[self.commands_applied].sim_time < t - 1e-9
        ):
            cmd = self.commands[self.commands_applied]
            self.command_log[self.commands_applied]["effect_step"] = k
            self.commands_applied += 1
            if not self.wait_for_deploy_logic:  # acts from k on, like a command of tick k - 1
                cmd.sim_time = (k - 1) * self.dt
            if (
                cmd.command == DeployCommand.SIAD_DEPLOY
                and self.deploy_time is None
                and self.vehicle.siad is not None
            ):
                self.deploy_time = cmd.sim_time
                self.event(
                    k,
                    VehicleEvent.SIAD_INFLATION_START,
                    f"command: {cmd.reason}",
                    cmd.sim_time,
                    cmd.sensed_mach,
                    cmd.sensed_alpha,
                )
            elif cmd.command == DeployCommand.PARACHUTE_DEPLOY and self.parachute_time is None:
                self.parachute_time = cmd.sim_time
                self.event(
                    k,
                    VehicleEvent.PARACHUTE_DEPLOYED,
                    f"command: {cmd.reason}",
                    cmd.sim_time,
                    cmd.sensed_mach,
                    cmd.sensed_alpha,
                )

    def event(self, k, kind, detail, sim_time, sensed_mach, alpha):
        """A command event; true Mach is that of the command's step (the previous step)."""
        self.send_event(k, kind, detail, sim_time, self.previous_mach, alpha, sensed_mach)

    def publish_coefficients(self, k: int, traj, alpha: float):
        t = k * self.dt
        fraction = inflation_fraction(t, self.deploy_time, self.vehicle.inflation_duration)
        state = self.vehicle.aero_state(traj.mach, fraction)
        # no alpha outside the pitch model (after the parachute command): no C_mq at it either
        cmq = self.vehicle.damping.curve(state.cmq_slice, alpha) if math.isfinite(alpha) else NAN
        self.send(
            topics.AERO,
            AeroCoefficients(
                stamp=to_stamp(t),
                step=k,
                configuration=state.configuration,
                siad_type=self.vehicle.siad_name,
                inflation_fraction=state.inflation_fraction,
                cd=state.cd,
                cl_alpha=state.cl_alpha,
                cm_alpha=state.cm_alpha,
                cmq=cmq,
                reference_diameter=state.reference_diameter,
                reference_area=state.reference_area,
                mass=state.mass,
                iyy=state.iyy,
                parachute_deployed=self.parachute_time is not None,
                parachute_time=NAN if self.parachute_time is None else self.parachute_time,
                siad_deploy_time=NAN if self.deploy_time is None else self.deploy_time,
                damping_alpha_step=self.alpha_step,
                damping_cmq=state.cmq_slice.tolist(),
            ),
        )
        if state.configuration == CONFIG_SIAD and not self.inflated_reported:
            self.inflated_reported = True
            self.send_event(k, VehicleEvent.SIAD_INFLATED, "inflation complete", t, traj.mach, alpha)

    def extra_stats(self):
        return {"fsw_node": self.fsw_node, "fsw_commands": self.command_log}


def main(args=None):
    import sys

    sys.exit(run_nodes([AeroNode], args=args))


if __name__ == "__main__":
    main()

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
from ..errors import ConfigurationError
from ..interface import topics
from .lockstep import LockstepNode, ParameterError, run_nodes, to_stamp
from .parameters import declare_plumbing

NAN = float("nan")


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

    def on_command(self, msg):
        self.commands.append(msg)
        self.process()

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
        """Apply, in issue order, the commands issued before step k (they act from k on)."""
        t = k * self.dt
        while (
            self.commands_applied < len(self.commands)
            and self.commands[self.commands_applied].sim_time < t - 1e-9
        ):
            cmd = self.commands[self.commands_applied]
            self.commands_applied += 1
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
        self.send(
            topics.VEHICLE_EVENTS,
            VehicleEvent(
                stamp=to_stamp(sim_time),
                step=k,
                event=kind,
                detail=detail,
                sim_time=sim_time,
                true_mach=self.previous_mach,
                sensed_mach=sensed_mach,
                alpha=alpha,
            ),
        )

    def publish_coefficients(self, k: int, traj, alpha: float):
        t = k * self.dt
        fraction = inflation_fraction(t, self.deploy_time, self.vehicle.inflation_duration)
        state = self.vehicle.aero_state(traj.mach, fraction)
        cmq = self.vehicle.damping.curve(state.cmq_slice, alpha)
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
            self.send(
                topics.VEHICLE_EVENTS,
                VehicleEvent(
                    stamp=to_stamp(t),
                    step=k,
                    event=VehicleEvent.SIAD_INFLATED,
                    detail="inflation complete",
                    sim_time=t,
                    true_mach=traj.mach,
                    sensed_mach=NAN,
                    alpha=alpha,
                ),
            )


def main(args=None):
    import sys

    sys.exit(run_nodes([AeroNode], args=args))


if __name__ == "__main__":
    main()

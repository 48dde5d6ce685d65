"""Trajectory node: the planar entry trajectory, Eqs. (1)-(3), one lockstep step at a time.

Thin adapter around siad_sim_nodes.core.trajectory. At step k it publishes the
state of step k, which acknowledges k (ACK_TOPICS: its next_step is k + 1, or 0 when
the run ends after k); when the aero coefficients of step k arrive it takes the
Euler step to k+1. It owns the end conditions (Mach floor, ground, time limit, and
`parachute_margin_s` after the parachute command reached the vehicle) and publishes
RUN_END when one is met.

The clock publishes step k+1 only after the pitch state of step k, which the attitude node
computes from the aero coefficients of k: those have been published by then, and process()
takes /clock k+1 and aero(k) in either order (DDS orders samples per writer only), so the
state of k+1 is always the Euler step from aero(k).
"""

from __future__ import annotations

from rosgraph_msgs.msg import Clock as ClockMsg
from siad_msgs.msg import AeroCoefficients, TrajectoryState, VehicleEvent

from ..core.atmosphere import make_atmosphere
from ..core.simulation import CaseConfig, InitialState, initial_trajectory_state
from ..core.trajectory import EndConditions, euler_step, flight_condition
from ..core.trajectory import TrajectoryState as CoreState
from ..errors import ConfigurationError
from ..interface import topics
from .lockstep import LockstepNode, ParameterError, from_stamp, run_nodes, step_of, to_stamp


class TrajectoryNode(LockstepNode):
    def __init__(self, **kwargs):
        super().__init__("siad_trajectory", **kwargs)
        p = self.parameters
        initial = InitialState(
            mach=p["initial_mach"],
            altitude=p["initial_altitude"],
            flight_path_angle_deg=p["initial_flight_path_angle_deg"],
        )
        try:
            self.end = EndConditions(
                mach_floor=p["mach_floor"], min_altitude=p["min_altitude"], max_time=p["max_time"]
            )
            table = p["atmosphere_table"] if p["atmosphere"] == "tabulated" else None
            self.atmosphere = make_atmosphere(p["atmosphere"], p["density_scale"], table)
        except ConfigurationError as exc:
            raise ParameterError(f"node siad_trajectory: {exc}") from None
        self.parachute_margin_s = p["parachute_margin_s"]
        self.state = initial_trajectory_state(CaseConfig(siad=None, initial=initial), self.atmosphere)
        self.air = flight_condition(self.state, self.atmosphere)
        self.pub = self.make_publisher(TrajectoryState, topics.TRAJECTORY)
        self.event_pub = self.make_publisher(VehicleEvent, topics.VEHICLE_EVENTS)
        self.subscribe(ClockMsg, topics.CLOCK, self.on_clock)
        self.aero = {}
        self.subscribe_by_step(AeroCoefficients, topics.AERO, self.aero)
        self.published_step = -1
        self.state_step = 0  # step index of self.state
        self.clock_step = -1
        self.last_aero = None
        self.ended = False

    def on_clock(self, msg: ClockMsg):
        self.clock_step = step_of(from_stamp(msg.clock), self.dt)
        self.process()

    def process(self):
        """Publish state k once the clock reaches step k; Euler-step once aero(k) is in.

        Loops: /clock k+1 may arrive before aero(k) (the clock has aero(k) already, and DDS
        orders samples per writer only); the Euler step that aero(k) then allows is followed
        at once by the state of k+1 (without the loop, a process-per-node run of
        `bench graph` hung at step 602 waiting for that state)."""
        while not self.ended:
            k = self.state_step
            if self.published_step < k <= self.clock_step:
                self.publish_state(k)
                if self.ended:
                    return
            if not (self.published_step == k and k in self.aero):
                return
            aero = self.aero.pop(k)
            new = euler_step(self.state, self.air.density, aero.cd, aero.reference_area, aero.mass, self.dt)
            self.state = CoreState((k + 1) * self.dt, new.velocity, new.flight_path_angle, new.altitude)
            self.air = flight_condition(self.state, self.atmosphere)
            self.state_step = k + 1
            self.last_aero = aero
            self.steps_done += 1

    def publish_state(self, k: int):
        s, air = self.state, self.air
        t = k * self.dt
        reason = self.end.reason(s, air.mach)
        last = self.last_aero
        if (
            reason is None
            and last is not None
            and last.parachute_deployed
            and t >= last.parachute_time + self.parachute_margin_s - 1e-9
        ):
            reason = "parachute_margin"
        self.send(
            topics.TRAJECTORY,
            TrajectoryState(
                stamp=to_stamp(t),
                step=k,
                time=t,
                mach=air.mach,
                velocity=s.velocity,
                altitude=s.altitude,
                flight_path_angle=s.flight_path_angle,
                density=air.density,
                dynamic_pressure=air.dynamic_pressure,
                speed_of_sound=air.speed_of_sound,
                next_step=0 if reason is not None else k + 1,  # acknowledges step k (ACK_TOPICS)
            ),
        )
        self.published_step = k
        if reason is not None:
            self.send_event(k, VehicleEvent.RUN_END, reason, t, air.mach)
            self.steps_done += 1
            self.ended = True


def main(args=None):
    import sys

    sys.exit(run_nodes([TrajectoryNode], args=args))


if __name__ == "__main__":
    main()

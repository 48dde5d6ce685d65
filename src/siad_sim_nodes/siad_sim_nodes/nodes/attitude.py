"""Attitude node: integrates the pitch equation, Eqs. (4)-(9), from the published coefficients.

Thin adapter around siad_sim_nodes.core.pitch. At step k, with the trajectory
state and the aero coefficients of steps k-1 and k, it integrates alpha over
[t_{k-1}, t_k] (coefficients linear in time, C_mq from the published damping
curves) and publishes the pitch state of step k. The first time |alpha|
reaches `alpha_limit_deg` it publishes ALPHA_LIMIT_EXCEEDED with the exact
crossing time and the Mach number interpolated there: that is M_alpha=10.
"""

from __future__ import annotations

import math

import numpy as np
from siad_msgs.msg import AeroCoefficients, PitchState, TrajectoryState, VehicleEvent

from ..core.pitch import DEG, PitchSegmentIntegrator, harmonic_envelope, pitch_terms
from ..interface import topics
from .lockstep import LockstepNode, run_nodes, to_stamp


class AttitudeNode(LockstepNode):
    def __init__(self, **kwargs):
        super().__init__("siad_attitude", **kwargs)
        p = self.parameters
        self.alpha = p["initial_alpha_deg"] * DEG
        self.alpha_dot = p["initial_alpha_dot_deg"] * DEG
        self.limit_deg = p["alpha_limit_deg"]
        self.rtol, self.atol = p["rtol"], p["atol"]
        self.integrator = None
        self.pub = self.make_publisher(PitchState, topics.PITCH)
        self.event_pub = self.make_publisher(VehicleEvent, topics.VEHICLE_EVENTS)
        self.trajectory = {}
        self.aero = {}
        self.subscribe_by_step(TrajectoryState, topics.TRAJECTORY, self.trajectory)
        self.subscribe_by_step(AeroCoefficients, topics.AERO, self.aero)
        self.next_step = 0
        self.previous = None  # (trajectory, terms, cmq) of the previous step
        self.crossed = abs(self.alpha) >= self.limit_deg * DEG
        self.outside_model = False  # after the parachute command

    def process(self):
        while self.next_step in self.trajectory and self.next_step in self.aero:
            k = self.next_step
            traj, aero = self.trajectory.pop(k), self.aero.pop(k)
            terms = pitch_terms(traj.density, traj.velocity, aero)
            cmq = np.asarray(aero.damping_cmq, dtype=float)
            if self.integrator is None:
                self.integrator = PitchSegmentIntegrator(
                    aero.damping_alpha_step / DEG, self.limit_deg, self.rtol, self.atol
                )
            if aero.parachute_deployed and not self.outside_model:
                self.end_model(k, traj, aero)
            if self.outside_model:
                self.alpha = self.alpha_dot = math.nan
            elif self.previous is not None:
                prev_traj, prev_terms, prev_cmq = self.previous
                t0, t1 = (k - 1) * self.dt, k * self.dt
                self.alpha, self.alpha_dot, crossing = self.integrator.advance(
                    t0, t1, self.alpha, self.alpha_dot, prev_terms, prev_cmq, terms, cmq
                )
                if crossing is not None and not self.crossed:
                    self.crossed = True
                    w = (crossing - t0) / self.dt
                    mach = prev_traj.mach + w * (traj.mach - prev_traj.mach)
                    self.send(
                        topics.VEHICLE_EVENTS,
                        VehicleEvent(
                            stamp=to_stamp(crossing),
                            step=k,
                            event=VehicleEvent.ALPHA_LIMIT_EXCEEDED,
                            detail=f"|alpha| reached {self.limit_deg:g} deg",
                            sim_time=crossing,
                            true_mach=mach,
                            sensed_mach=math.nan,
                            alpha=math.copysign(self.limit_deg * DEG, self.alpha),
                        ),
                    )
            envelope = (
                math.nan
                if self.outside_model
                else harmonic_envelope(float(self.alpha), float(self.alpha_dot), float(terms.stiffness))
            )
            self.send(
                topics.PITCH,
                PitchState(
                    stamp=to_stamp(k * self.dt),
                    step=k,
                    alpha=self.alpha,
                    alpha_dot=self.alpha_dot,
                    alpha_deg=self.alpha / DEG,
                    alpha_envelope=envelope,
                    alpha_envelope_deg=envelope / DEG,
                ),
            )
            self.previous = (traj, terms, cmq)
            self.next_step = k + 1  # the pitch state of step k acknowledges it (ACK_TOPICS)

    def end_model(self, k: int, traj, aero) -> None:
        """The parachute command reached the vehicle: the pitch model (Eqs. 4-9, a free body
        with its own aerodynamics) no longer describes it, and the paper gives no canopy, so
        alpha is not computed from the command's time on (NaN on /attitude/pitch), and an
        OUTSIDE_MODEL event marks where the attitude history ends."""
        self.outside_model = True
        last = self.alpha
        self.send(
            topics.VEHICLE_EVENTS,
            VehicleEvent(
                stamp=to_stamp(aero.parachute_time),
                step=k,
                event=VehicleEvent.OUTSIDE_MODEL,
                detail="parachute command: the attitude history ends here (outside the pitch model)",
                sim_time=aero.parachute_time,
                true_mach=traj.mach,
                sensed_mach=math.nan,
                alpha=last,
            ),
        )


def main(args=None):
    import sys

    sys.exit(run_nodes([AttitudeNode], args=args))


if __name__ == "__main__":
    main()

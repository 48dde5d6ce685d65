"""Attitude node: integrates the pitch equation, Eqs. (4)-(9), from the published coefficients.

Thin adapter around siad_sim_nodes.core.pitch. At step k, with the trajectory
state and the aero coefficients of steps k-1 and k, it integrates alpha over
[t_{k-1}, t_k] (coefficients linear in time, C_mq from the published damping
curves) and publishes the pitch state of step k. The first time |alpha|
reaches `alpha_limit_deg` it publishes ALPHA_LIMIT_EXCEEDED with the exact
crossing time and the Mach number interpolated there: that is M_alpha=10.
The first time the oscillation's envelope (through the integrator's exact peaks,
core/metrics.EnvelopeCrossing) reaches the limit it publishes
ENVELOPE_LIMIT_EXCEEDED: the envelope figure of merit. The first time |alpha|
leaves the range of a model or table (core/validity.py) it publishes
MODEL_RANGE_EXCEEDED, whose detail begins with the range's name.
"""

from __future__ import annotations

import math

import numpy as np
from siad_msgs.msg import AeroCoefficients, PitchState, TrajectoryState, VehicleEvent

from ..core.aerodynamics import StaticShape
from ..core.metrics import value_at
from ..core.pitch import DEG, PitchSegmentIntegrator, harmonic_envelope, pitch_terms
from ..core.validity import RangeMonitor, model_ranges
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
        self.static_model = p["static_model"]
        self.integrator = None
        self.ranges: RangeMonitor | None = None  # built from the first aero message (its C_mq grid)
        self.envelope_reported = False
        self.times: list[float] = []  # sim time and true Mach of every step, for the envelope's Mach
        self.machs: list[float] = []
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
            self.times.append(k * self.dt)
            self.machs.append(float(traj.mach))
            if self.integrator is None:
                self.start_models(aero)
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
                    self.send_event(
                        k,
                        VehicleEvent.ALPHA_LIMIT_EXCEEDED,
                        f"|alpha| reached {self.limit_deg:g} deg",
                        crossing,
                        mach,
                        self.integrator.crossing_alpha,
                    )
                self.check_envelope(k)
            if not self.outside_model:
                self.check_ranges(k, traj, aero)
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

    def start_models(self, aero) -> None:
        """The integrator and the model ranges, from the first aero message (its C_mq grid)."""
        shape = StaticShape.aeroshell() if self.static_model == "newtonian" else None
        step_deg = aero.damping_alpha_step / DEG
        self.integrator = PitchSegmentIntegrator(step_deg, self.limit_deg, self.rtol, self.atol, shape)
        cmq_limit_deg = step_deg * (len(aero.damping_cmq) - 1)
        self.ranges = RangeMonitor(model_ranges(self.static_model, cmq_limit_deg, aero.siad_type != "none"))

    def check_envelope(self, k: int) -> None:
        """ENVELOPE_LIMIT_EXCEEDED once the envelope's crossing is known (at the peak after it)."""
        crossing = self.integrator.envelope_crossing_time
        if crossing is None or self.envelope_reported:
            return
        self.envelope_reported = True
        self.send_event(
            k,
            VehicleEvent.ENVELOPE_LIMIT_EXCEEDED,
            f"the envelope of alpha reached {self.limit_deg:g} deg",
            crossing,
            value_at(crossing, self.times, self.machs),
            math.copysign(self.limit_deg * DEG, self.alpha),
        )

    def check_ranges(self, k: int, traj, aero) -> None:
        """MODEL_RANGE_EXCEEDED for each range |alpha| leaves for the first time at this step."""
        peaks = self.integrator.peaks if self.previous is not None else None
        siad_active = aero.configuration != AeroCoefficients.CONFIG_AEROSHELL
        for r in self.ranges.update(k * self.dt, float(traj.mach), float(self.alpha), siad_active, peaks):
            e = self.ranges.excursions[r.name]
            self.send_event(
                k,
                VehicleEvent.MODEL_RANGE_EXCEEDED,
                f"{r.name}: |alpha| beyond {r.limit_deg:g} deg; {r.beyond}",
                e.first_time_s,
                e.first_mach,
                self.alpha,
            )

    def extra_stats(self) -> dict:
        if self.ranges is None:
            return {"model_ranges": None, "max_abs_alpha_deg": None}
        # the largest |alpha| the model computed, peaks between steps included
        return {"model_ranges": self.ranges.summary(), "max_abs_alpha_deg": self.ranges.max_abs_alpha_deg}

    def end_model(self, k: int, traj, aero) -> None:
        """The parachute command reached the vehicle: the pitch model (Eqs. 4-9, a free body
        with its own aerodynamics) no longer describes it, and the paper gives no canopy, so
        alpha is not computed from the command's time on (NaN on /attitude/pitch), and an
        OUTSIDE_MODEL event marks where the attitude history ends."""
        self.outside_model = True
        self.send_event(
            k,
            VehicleEvent.OUTSIDE_MODEL,
            "parachute command: the attitude history ends here (outside the pitch model)",
            aero.parachute_time,
            traj.mach,
            self.alpha,
        )


def main(args=None):
    import sys

    sys.exit(run_nodes([AttitudeNode], args=args))


if __name__ == "__main__":
    main()

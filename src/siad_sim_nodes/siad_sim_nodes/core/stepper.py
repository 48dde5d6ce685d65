"""Step-by-step simulation, node interval by node interval, exactly as the ROS graph runs.

At step k (t_k = k dt) the trajectory, aero and pitch states of step k are
known. A SIAD command given at step k starts the inflation at t_k. advance()
then does what the graph's nodes do in one lockstep step: the Euler step of
the trajectory with the aero state of step k (trajectory node), the aero state
of step k+1 (aero node), and the pitch equation over [t_k, t_{k+1}] with the
coefficients of both ends (attitude node). Closed-loop engines (campaigns,
software-in-the-loop tests) use it with a deploy logic in the loop; the
reference `simulation.run_case` gives the same answer to solver tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import IntegrationError
from .atmosphere import make_atmosphere
from .pitch import DEG, PitchSegmentIntegrator, harmonic_envelope, pitch_terms
from .simulation import CaseConfig, build_vehicle, initial_trajectory_state
from .trajectory import TrajectoryState, euler_step, flight_condition
from .vehicle import inflation_fraction


@dataclass(frozen=True)
class Truth:
    """True state at one step (SI units, angles in rad)."""

    step: int
    time: float  # s
    mach: float  # 1
    velocity: float  # m/s
    altitude: float  # m
    flight_path_angle: float  # rad
    density: float  # kg/m^3
    dynamic_pressure: float  # Pa
    speed_of_sound: float  # m/s
    alpha: float  # rad
    alpha_dot: float  # rad/s
    alpha_envelope: float  # rad, harmonic amplitude sqrt(alpha^2 + alpha_dot^2 / C)
    inflation_fraction: float  # 1
    configuration: int


class StepSimulation:
    """Closed-loop stepping of one case; see the module docstring."""

    def __init__(self, config: CaseConfig | None = None):
        self.config = config = config or CaseConfig()
        self.atmosphere = make_atmosphere(config.atmosphere, config.density_scale, config.atmosphere_table)
        self.vehicle = build_vehicle(config)
        self.dt = config.dt
        self.deploy_time: float | None = None
        self.crossing_time: float | None = None
        self.crossing_mach: float | None = None
        self._pitch = PitchSegmentIntegrator(self.vehicle.damping.alpha_step_deg, config.alpha_limit_deg)
        self._state = initial_trajectory_state(config, self.atmosphere)
        self._alpha = math.radians(config.initial.alpha_deg)
        self._alpha_dot = math.radians(config.initial.alpha_dot_deg)
        self.step = 0
        self._update_node()
        if abs(self._alpha) >= self._pitch.threshold:
            self.crossing_time, self.crossing_mach = 0.0, self._air.mach
        self.end_reason = config.end.reason(self._state, self._air.mach)

    def _update_node(self):
        state = self._state
        self._air = flight_condition(state, self.atmosphere)
        fraction = inflation_fraction(state.time, self.deploy_time, self.vehicle.inflation_duration)
        self._aero = self.vehicle.aero_state(self._air.mach, fraction)
        self._terms = pitch_terms(self._air.density, state.velocity, self._aero)

    @property
    def aero(self):
        return self._aero

    @property
    def truth(self) -> Truth:
        s, air = self._state, self._air
        envelope = harmonic_envelope(float(self._alpha), float(self._alpha_dot), float(self._terms.stiffness))
        return Truth(
            self.step,
            s.time,
            air.mach,
            s.velocity,
            s.altitude,
            s.flight_path_angle,
            air.density,
            air.dynamic_pressure,
            air.speed_of_sound,
            self._alpha,
            self._alpha_dot,
            envelope,
            self._aero.inflation_fraction,
            self._aero.configuration,
        )

    def command_siad(self) -> bool:
        """Deploy the SIAD at the current step; False if already commanded or no SIAD."""
        if self.deploy_time is not None or self.vehicle.siad is None:
            return False
        self.deploy_time = self._state.time
        return True

    def advance(self) -> Truth:
        """One lockstep step: trajectory, aero and pitch from step k to k+1."""
        if self.end_reason is not None:
            raise IntegrationError(f"the run already ended ({self.end_reason}) at step {self.step}")
        old_state, old_air, old_aero, old_terms = self._state, self._air, self._aero, self._terms
        cd, area, mass = old_aero.cd, old_aero.reference_area, old_aero.mass
        new = euler_step(old_state, old_air.density, cd, area, mass, self.dt)
        self.step += 1
        self._state = TrajectoryState(self.step * self.dt, new.velocity, new.flight_path_angle, new.altitude)
        self._update_node()
        alpha, alpha_dot, crossing = self._pitch.advance(
            old_state.time,
            self._state.time,
            self._alpha,
            self._alpha_dot,
            old_terms,
            old_aero.cmq_slice,
            self._terms,
            self._aero.cmq_slice,
        )
        self._alpha, self._alpha_dot = alpha, alpha_dot
        if crossing is not None and self.crossing_time is None:
            w = (crossing - old_state.time) / self.dt
            self.crossing_time = crossing
            self.crossing_mach = old_air.mach + w * (self._air.mach - old_air.mach)
        self.end_reason = self.config.end.reason(self._state, self._air.mach)
        return self.truth

    @property
    def alpha_deg(self) -> float:
        return self._alpha / DEG

"""Step-by-step simulation, node interval by node interval, exactly as the ROS graph runs.

At step k (t_k = k dt) the trajectory, aero and pitch states of step k are
known. A SIAD command given at step k starts the inflation at t_k. advance()
then does what the graph's nodes do in one lockstep step: the Euler step of
the trajectory with the aero state of step k (trajectory node), the aero state
of step k+1 (aero node), and the pitch equation over [t_k, t_{k+1}] with the
coefficients of both ends (attitude node). Closed-loop engines (campaigns,
software-in-the-loop tests) use it with a deploy logic in the loop; the
reference `simulation.run_case` gives the same answer to solver tolerance.

Both figures of merit are followed: `crossing_time`/`crossing_mach` (the first
|alpha| >= alpha_limit_deg, located inside the step) and
`envelope_crossing_time`/`envelope_crossing_mach` (metrics module docstring),
and so are the model ranges (validity.RangeMonitor, `ranges`).

The parachute. The pitch model of Eqs. (4)-(9) describes a rigid vehicle in free
flight; it does not describe a vehicle hanging under a parachute, and the paper gives
no canopy data (C_D, area, inflation, riser geometry). So the attitude history ends
at the parachute command: `command_parachute()` at step k keeps truth_k (the state
the parachute is deployed in), and from step k+1 on the pitch equation is no longer
integrated: Truth.alpha, alpha_dot and alpha_envelope are NaN and
Truth.attitude_modelled is False. The trajectory still advances (the clock and the
end conditions need it), with the drag of the vehicle without a canopy: it too is
outside the model from then on (`outside_model_since`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import IntegrationError
from .aerodynamics import StaticShape
from .atmosphere import make_atmosphere
from .metrics import value_at
from .pitch import DEG, PitchSegmentIntegrator, PitchTerms, harmonic_envelope, pitch_terms
from .simulation import CaseConfig, build_vehicle, initial_trajectory_state
from .trajectory import FlightCondition, TrajectoryState, euler_step, flight_condition
from .validity import ModelRange, RangeMonitor, model_ranges
from .vehicle import CONFIG_AEROSHELL, AeroState, inflation_fraction


@dataclass(frozen=True)
class Truth:
    """True state at one step (SI units, angles in rad; NaN attitude once outside the model)."""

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
    attitude_modelled: bool = True  # False after the parachute command (module docstring)


class StepSimulation:
    """Closed-loop stepping of one case; see the module docstring."""

    def __init__(self, config: CaseConfig | None = None):
        self.config = config = config or CaseConfig()
        self.atmosphere = make_atmosphere(config.atmosphere, config.density_scale, config.atmosphere_table)
        self.vehicle = build_vehicle(config)
        self.dt = config.dt
        self.deploy_time: float | None = None
        self.parachute_time: float | None = None
        self.crossing_time: float | None = None
        self.crossing_mach: float | None = None
        self.envelope_crossing_time: float | None = None
        self.envelope_crossing_mach: float | None = None
        shape = StaticShape.aeroshell() if config.static_model == "newtonian" else None
        self._pitch = PitchSegmentIntegrator(
            self.vehicle.damping.alpha_step_deg, config.alpha_limit_deg, static_shape=shape
        )
        self.ranges: tuple[ModelRange, ...] = model_ranges(
            config.static_model, float(self.vehicle.damping.alpha_grid_deg[-1]), self.vehicle.siad is not None
        )
        self.range_monitor = RangeMonitor(self.ranges)
        self.new_range_excursions: list[ModelRange] = []  # ranges left at the last step
        self._state = initial_trajectory_state(config, self.atmosphere)
        self._alpha = math.radians(config.initial.alpha_deg)
        self._alpha_dot = math.radians(config.initial.alpha_dot_deg)
        self.step = 0
        self._update_node()
        self._times = [self._state.time]
        self._machs = [self._air.mach]
        self.new_range_excursions = self.range_monitor.update(
            self._state.time, self._air.mach, self._alpha, self._siad_active
        )
        if abs(self._alpha) >= self._pitch.threshold:
            self.crossing_time, self.crossing_mach = 0.0, self._air.mach
        self.end_reason = config.end.reason(self._state, self._air.mach)

    def _update_node(self) -> None:
        state = self._state
        self._air = flight_condition(state, self.atmosphere)
        fraction = inflation_fraction(state.time, self.deploy_time, self.vehicle.inflation_duration)
        self._aero = self.vehicle.aero_state(self._air.mach, fraction)
        self._terms = pitch_terms(self._air.density, state.velocity, self._aero)

    @property
    def _siad_active(self) -> bool:
        return self._aero.configuration != CONFIG_AEROSHELL

    @property
    def aero(self) -> AeroState:
        return self._aero

    @property
    def attitude_modelled(self) -> bool:
        """False from the step after the parachute command on (module docstring)."""
        return self.parachute_time is None or self._state.time <= self.parachute_time

    @property
    def outside_model_since(self) -> float | None:
        """The time (s) from which the run is outside the model (the parachute command), or None."""
        return self.parachute_time

    @property
    def truth(self) -> Truth:
        s, air = self._state, self._air
        modelled = self.attitude_modelled
        if modelled:
            alpha, rate = self._alpha, self._alpha_dot
            envelope = harmonic_envelope(float(alpha), float(rate), float(self._terms.stiffness))
        else:
            alpha = rate = envelope = math.nan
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
            alpha,
            rate,
            envelope,
            self._aero.inflation_fraction,
            self._aero.configuration,
            modelled,
        )

    def command_siad(self) -> bool:
        """Deploy the SIAD at the current step; False if already commanded or no SIAD."""
        if self.deploy_time is not None or self.vehicle.siad is None:
            return False
        self.deploy_time = self._state.time
        return True

    def command_parachute(self) -> bool:
        """Parachute command at the current step: the attitude history ends here (module
        docstring); False if already commanded."""
        if self.parachute_time is not None:
            return False
        self.parachute_time = self._state.time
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
        self._times.append(self._state.time)
        self._machs.append(self._air.mach)
        self.new_range_excursions = []
        if self.parachute_time is None:
            self._advance_pitch(old_state, old_air, old_terms, old_aero)
        self.end_reason = self.config.end.reason(self._state, self._air.mach)
        return self.truth

    def _advance_pitch(
        self, old_state: TrajectoryState, old_air: FlightCondition, old_terms: PitchTerms, old_aero: AeroState
    ) -> None:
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
        envelope = self._pitch.envelope_crossing_time
        if envelope is not None and self.envelope_crossing_time is None:
            self.envelope_crossing_time = envelope
            self.envelope_crossing_mach = value_at(envelope, self._times, self._machs)
        self.new_range_excursions = self.range_monitor.update(
            self._state.time, self._air.mach, alpha, self._siad_active, self._pitch.peaks
        )

    @property
    def alpha_deg(self) -> float:
        return self._alpha / DEG

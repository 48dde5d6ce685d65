"""Planar entry trajectory, the paper's Eqs. (1)-(3), by explicit Euler.

    dV/dt     = -rho V^2 S C_D / (2 m) - g sin(gamma)                       (1)
    dgamma/dt =  rho V S C_L / (2 m) - (g / V - V / (R + h)) cos(gamma)      (2)
    dh/dt     =  V sin(gamma)                                                (3)

As in the paper, the trajectory uses zero-alpha static aerodynamics (C_L = 0
for the axisymmetric vehicle), and the angle of attack does not feed back on
it. Explicit Euler is the paper's scheme; the step is configurable (default
0.01 s, the graph's 100 Hz exchange rate). Units: SI, angles in rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigurationError, IntegrationError
from .atmosphere import Atmosphere
from .planet import MARS, Planet
from .vehicle import AeroArrays, Vehicle, inflation_fraction


@dataclass(frozen=True)
class TrajectoryState:
    time: float  # s
    velocity: float  # m/s
    flight_path_angle: float  # rad
    altitude: float  # m


@dataclass(frozen=True)
class FlightCondition:
    """Air data derived from a trajectory state and the atmosphere."""

    mach: float  # 1
    density: float  # kg/m^3
    speed_of_sound: float  # m/s
    dynamic_pressure: float  # Pa


@dataclass(frozen=True)
class EndConditions:
    """When a run ends: the first node that meets any of these."""

    mach_floor: float = 0.8  # 1
    min_altitude: float = 0.0  # m (ground)
    max_time: float = 600.0  # s

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mach_floor) and 0.0 <= self.mach_floor < 6.0):
            raise ConfigurationError(f"mach_floor={self.mach_floor!r}: accepted is a number in [0, 6)")
        if not (math.isfinite(self.max_time) and self.max_time > 0.0):
            raise ConfigurationError(f"max_time={self.max_time!r}: accepted is a number > 0 s")
        if not math.isfinite(self.min_altitude):
            raise ConfigurationError(f"min_altitude={self.min_altitude!r}: accepted is a finite number")

    def reason(self, state: TrajectoryState, mach: float) -> str | None:
        if mach <= self.mach_floor:
            return "mach_floor"
        if state.altitude <= self.min_altitude:
            return "ground"
        if state.time >= self.max_time - 1e-9:
            return "time_limit"
        return None


def flight_condition(state: TrajectoryState, atmosphere: Atmosphere) -> FlightCondition:
    air = atmosphere(state.altitude)
    v = state.velocity
    return FlightCondition(v / air.speed_of_sound, air.density, air.speed_of_sound, 0.5 * air.density * v * v)


def derivatives(
    state: TrajectoryState,
    density: float,
    cd: float,
    area: float,
    mass: float,
    body: Planet = MARS,
    lift_coefficient: float = 0.0,
) -> tuple[float, float, float]:
    """(dV/dt, dgamma/dt, dh/dt) of Eqs. (1)-(3); cd (1), reference area (m^2), mass (kg)."""
    v, gamma, h = state.velocity, state.flight_path_angle, state.altitude
    k = density * v * area / (2.0 * mass)
    g = body.gravity
    dv = -k * v * cd - g * math.sin(gamma)
    dgamma = k * lift_coefficient - (g / v - v / (body.radius + h)) * math.cos(gamma)
    dh = v * math.sin(gamma)
    return dv, dgamma, dh


def euler_step(
    state: TrajectoryState,
    density: float,
    cd: float,
    area: float,
    mass: float,
    dt: float,
    body: Planet = MARS,
) -> TrajectoryState:
    """One explicit Euler step of Eqs. (1)-(3) from state, with the drag terms at state.time."""
    dv, dgamma, dh = derivatives(state, density, cd, area, mass, body)
    new = TrajectoryState(
        state.time + dt,
        state.velocity + dt * dv,
        state.flight_path_angle + dt * dgamma,
        state.altitude + dt * dh,
    )
    if (
        not all(map(math.isfinite, (new.velocity, new.flight_path_angle, new.altitude)))
        or new.velocity <= 0.0
    ):
        raise IntegrationError(
            f"trajectory became invalid at t={new.time:.3f} s (V={new.velocity!r} m/s); "
            "check dt and the initial state"
        )
    return new


@dataclass
class TrajectoryHistory:
    """Node-by-node trajectory and aero state (arrays of equal length, SI units)."""

    time: np.ndarray
    velocity: np.ndarray
    flight_path_angle: np.ndarray
    altitude: np.ndarray
    mach: np.ndarray
    density: np.ndarray
    speed_of_sound: np.ndarray
    dynamic_pressure: np.ndarray
    aero: AeroArrays = field(repr=False)
    deploy_time: float | None
    end_reason: str
    dt: float


class MachTrigger:
    """Deploy when Mach first falls to `mach` or below, checked every `check_every` steps.

    Mirrors the deploy logic of the node graph with perfect sensors; check_every
    = physics rate / logic rate (1 = every step).
    """

    def __init__(self, mach: float = 5.0, check_every: int = 1):
        if not (math.isfinite(mach) and 0.0 < mach <= 10.0):
            raise ConfigurationError(f"deploy mach={mach!r}: accepted is a number in (0, 10]")
        if int(check_every) < 1:
            raise ConfigurationError(f"check_every={check_every!r}: accepted is an integer >= 1")
        self.mach = float(mach)
        self.check_every = int(check_every)

    def __call__(self, step: int, time: float, mach: float) -> bool:
        return step % self.check_every == 0 and mach <= self.mach


def integrate_trajectory(
    vehicle: Vehicle,
    atmosphere: Atmosphere,
    initial: TrajectoryState,
    dt: float = 0.01,
    end: EndConditions | None = None,
    deploy_trigger: Callable[[int, float, float], bool] | None = None,
    body: Planet = MARS,
) -> TrajectoryHistory:
    """Euler-integrate Eqs. (1)-(3) from `initial` until an end condition.

    deploy_trigger(step, time, mach) -> bool is asked at every node until it
    first says yes; that node's time is the deploy time, and the inflation
    starts there (the command acts from the next node on, as in the graph).
    """
    if not (math.isfinite(dt) and 1e-7 <= dt <= 1.0):
        raise ConfigurationError(f"dt={dt!r}: accepted is a number in [1e-7, 1] s")
    end = end or EndConditions()
    if vehicle.siad is None:
        deploy_trigger = None
    elif deploy_trigger is None:
        deploy_trigger = MachTrigger()
    names = (
        "time",
        "velocity",
        "flight_path_angle",
        "altitude",
        "mach",
        "density",
        "speed_of_sound",
        "dynamic_pressure",
    )
    rows: list[tuple] = []
    fractions: list[float] = []
    deploy_time = None
    state = initial
    step = 0
    while True:
        air = flight_condition(state, atmosphere)
        fraction = inflation_fraction(state.time, deploy_time, vehicle.inflation_duration)
        rows.append(
            (
                state.time,
                state.velocity,
                state.flight_path_angle,
                state.altitude,
                air.mach,
                air.density,
                air.speed_of_sound,
                air.dynamic_pressure,
            )
        )
        fractions.append(fraction)
        reason = end.reason(state, air.mach)
        if reason is not None:
            break
        if deploy_time is None and deploy_trigger is not None and deploy_trigger(step, state.time, air.mach):
            deploy_time = state.time
        cd, area, mass = vehicle.drag_terms(air.mach, fraction)
        state = euler_step(state, air.density, cd, area, mass, dt, body)
        step += 1
        # Exact multiples of dt keep node times identical to the graph's clock.
        state = TrajectoryState(
            initial.time + step * dt, state.velocity, state.flight_path_angle, state.altitude
        )
    table = np.asarray(rows, dtype=float)
    arrays = {name: table[:, i].copy() for i, name in enumerate(names)}
    aero = vehicle.aero_arrays(arrays["mach"], np.asarray(fractions))
    return TrajectoryHistory(**arrays, aero=aero, deploy_time=deploy_time, end_reason=reason, dt=dt)

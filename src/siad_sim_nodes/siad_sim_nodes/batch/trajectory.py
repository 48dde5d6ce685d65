"""Trajectory groups of the batch engine: one Euler trajectory per distinct flight.

The damping parameterization and the initial attitude change only the pitch
equation, never Eqs. (1)-(3) (the angle of attack does not feed back on the
trajectory), so every case with the same SIAD, initial state, atmosphere,
deployment rule and end conditions flies the same trajectory. The batch engine
integrates each such *group* once.

`integrate_group` is a lean copy of `core.trajectory.integrate_trajectory`
with the Glenn atmosphere inlined: the same floating-point operations in the
same order (scalar Python floats, `math` functions), so its node arrays are
bitwise the reference's (tests/test_batch_engine.py checks this), at about a
fifth of the cost (no per-step dataclasses). Other atmosphere models go
through their own callable, still bitwise. The pitch coefficients at the
nodes are then computed with the reference's array formulas (`aero_arrays`
and `pitch_terms`), without the (nodes x alpha grid) C_mq slices, which the
batch pitch integrator looks up per case instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.atmosphere import GAMMA, GAS_CONSTANT, GlennMarsAtmosphere, make_atmosphere
from ..core.planet import MARS
from ..core.simulation import CaseConfig, build_vehicle
from ..core.vehicle import Vehicle
from ..errors import ConfigurationError, IntegrationError


def group_key(config: CaseConfig) -> tuple:
    """What the trajectory depends on: everything but damping and the initial attitude."""
    init = config.initial
    return (
        config.siad,
        init.mach,
        init.altitude,
        init.flight_path_angle_deg,
        config.dt,
        config.deploy_mach,
        config.deploy_check_every,
        config.inflation_duration,
        config.end.mach_floor,
        config.end.min_altitude,
        config.end.max_time,
        config.atmosphere,
        config.atmosphere_table,
        config.density_scale,
    )


@dataclass
class GroupTrajectory:
    """Node arrays of one trajectory group (SI units), plus the pitch coefficients."""

    config: CaseConfig  # the first case of the group (its damping is irrelevant here)
    vehicle: Vehicle
    time: np.ndarray
    mach: np.ndarray
    fraction: np.ndarray  # inflation fraction f in [0, 1]
    heave: np.ndarray  # PitchTerms fields at the nodes
    damping: np.ndarray
    stiffness: np.ndarray
    deploy_time: float | None
    end_reason: str
    dt: float

    @property
    def count(self) -> int:
        return self.time.size


_CACHE: dict = {}
CACHE_SIZE = 32  # trajectory groups kept per process (a worker reuses them across tasks)


def clear_cache() -> None:
    """Forget the trajectories computed so far in this process (benchmarks)."""
    _CACHE.clear()


def integrate_group(config: CaseConfig) -> GroupTrajectory:
    """The trajectory of config's group, computed once per process (see integrate_flight)."""
    key = group_key(config)
    group = _CACHE.get(key)
    if group is None:
        group = integrate_flight(config)
        if len(_CACHE) >= CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = group
    return group


def integrate_flight(config: CaseConfig) -> GroupTrajectory:
    """The reference trajectory of config (run_case's), node by node; see the module doc."""
    dt = config.dt
    if not (math.isfinite(dt) and 1e-7 <= dt <= 1.0):
        raise ConfigurationError(f"dt={dt!r}: accepted is a number in [1e-7, 1] s")
    atmosphere = make_atmosphere(config.atmosphere, config.density_scale, config.atmosphere_table)
    vehicle = build_vehicle(config)
    end = config.end
    siad = vehicle.siad
    shell = vehicle.aeroshell
    # C_D(Mach) tables: ScalarInterpolator's formula, with a moving bracket instead of a
    # bisection (the same bracket: xs[i] <= mach < xs[i+1])
    shell_x = [float(v) for v in vehicle.aeroshell_aero._mach]
    shell_y = [float(v) for v in vehicle.aeroshell_aero._cd]
    siad_x = [float(v) for v in vehicle.siad_aero._mach] if siad else [0.0, 1.0]
    siad_y = [float(v) for v in vehicle.siad_aero._cd] if siad else [0.0, 0.0]
    shell_last, siad_last = len(shell_x) - 2, len(siad_x) - 2
    si = shell_last
    ti = siad_last
    duration = vehicle.inflation_duration
    deploy_mach = config.deploy_mach
    check_every = int(config.deploy_check_every)
    if siad is not None and not (math.isfinite(deploy_mach) and 0.0 < deploy_mach <= 10.0):
        raise ConfigurationError(f"deploy mach={deploy_mach!r}: accepted is a number in (0, 10]")
    if siad is not None and check_every < 1:
        raise ConfigurationError(f"check_every={check_every!r}: accepted is an integer >= 1")
    glenn = isinstance(atmosphere, GlennMarsAtmosphere)
    scale = atmosphere.density_scale if glenn else 1.0
    sound_factor = GAMMA * GAS_CONSTANT
    g = MARS.gravity
    radius = MARS.radius
    floor, min_alt, time_limit = end.mach_floor, end.min_altitude, end.max_time - 1e-9
    s_diameter = siad.diameter if siad else 0.0
    shell_diameter, shell_mass = shell.diameter, shell.mass
    d_mass = (siad.inflated.mass - siad.stowed.mass) if siad else 0.0
    sin, cos, exp, sqrt, pi = math.sin, math.cos, math.exp, math.sqrt, math.pi

    init = config.initial
    h = init.altitude
    if glenn:
        tc = -31.0 - 0.000998 * h if h < 7000.0 else -23.4 - 0.00222 * h
        sound = sqrt(sound_factor * (tc + 273.15))
    else:
        sound = atmosphere(h).speed_of_sound
    t, v, gamma = 0.0, init.mach * sound, math.radians(init.flight_path_angle_deg)
    t0 = t
    times, machs, rhos, vels, fracs = [], [], [], [], []
    deploy_time = None
    step = 0
    while True:
        if glenn:
            tc = -31.0 - 0.000998 * h if h < 7000.0 else -23.4 - 0.00222 * h
            p = 0.699 * exp(-0.00009 * h)
            rho = p / (0.1921 * (tc + 273.1)) * scale
            sound = sqrt(sound_factor * (tc + 273.15))
        else:
            air = atmosphere(h)
            rho, sound = air.density, air.speed_of_sound
        mach = v / sound
        if deploy_time is None or t <= deploy_time:
            fraction = 0.0
        elif duration <= 0.0:
            fraction = 1.0
        else:
            fraction = min((t - deploy_time) / duration, 1.0)
        times.append(t)
        machs.append(mach)
        rhos.append(rho)
        vels.append(v)
        fracs.append(fraction)
        if mach <= floor:
            reason = "mach_floor"
            break
        if h <= min_alt:
            reason = "ground"
            break
        if t >= time_limit:
            reason = "time_limit"
            break
        if deploy_time is None and siad is not None and step % check_every == 0 and mach <= deploy_mach:
            deploy_time = t
        if mach <= shell_x[0]:
            cd = shell_y[0]
        elif mach >= shell_x[-1]:
            cd = shell_y[-1]
        else:
            while si > 0 and shell_x[si] > mach:
                si -= 1
            while si < shell_last and shell_x[si + 1] <= mach:
                si += 1
            cd = (shell_y[si + 1] - shell_y[si]) / (shell_x[si + 1] - shell_x[si]) * (
                mach - shell_x[si]
            ) + shell_y[si]
        diameter, mass = shell_diameter, shell_mass
        if siad is not None and fraction > 0.0:
            f = min(fraction, 1.0)
            if mach <= siad_x[0]:
                s_cd = siad_y[0]
            elif mach >= siad_x[-1]:
                s_cd = siad_y[-1]
            else:
                while ti > 0 and siad_x[ti] > mach:
                    ti -= 1
                while ti < siad_last and siad_x[ti + 1] <= mach:
                    ti += 1
                s_cd = (siad_y[ti + 1] - siad_y[ti]) / (siad_x[ti + 1] - siad_x[ti]) * (
                    mach - siad_x[ti]
                ) + siad_y[ti]
            cd += f * (s_cd - cd)
            diameter += f * (s_diameter - diameter)
            mass += f * d_mass
        area = pi * diameter * diameter / 4.0
        k = rho * v * area / (2.0 * mass)
        dv = -k * v * cd - g * sin(gamma)
        dgamma = k * 0.0 - (g / v - v / (radius + h)) * cos(gamma)
        dh = v * sin(gamma)
        v, gamma, h = v + dt * dv, gamma + dt * dgamma, h + dt * dh
        step += 1
        t = t0 + step * dt
        if not (math.isfinite(v) and math.isfinite(gamma) and math.isfinite(h)) or v <= 0.0:
            raise IntegrationError(
                f"trajectory became invalid at t={t:.3f} s (V={v!r} m/s); check dt and the initial state"
            )
    mach = np.array(machs)
    fraction = np.array(fracs)
    density, velocity = np.array(rhos), np.array(vels)
    heave, damping, stiffness = _pitch_coefficients(vehicle, mach, fraction, density, velocity)
    return GroupTrajectory(
        config,
        vehicle,
        np.array(times),
        mach,
        np.clip(fraction, 0.0, 1.0) if siad is not None else np.zeros_like(mach),
        heave,
        damping,
        stiffness,
        deploy_time,
        reason,
        dt,
    )


def _pitch_coefficients(vehicle: Vehicle, mach, fraction, density, velocity):
    """pitch_terms(density, velocity, vehicle.aero_arrays(mach, fraction)) without C_mq
    (the same array formulas, so the same values)."""
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
    if vehicle.siad is None:
        f = np.zeros_like(mach)
    shell = vehicle.aeroshell
    cd, cl, cm = vehicle.aeroshell_aero.arrays(mach)
    diameter = np.full_like(mach, shell.diameter)
    mass = np.full_like(mach, shell.mass)
    iyy = np.full_like(mach, shell.iyy)
    if vehicle.siad is not None:
        active = np.nonzero(f > 0.0)[0]
        if active.size:
            fa = f[active]
            s_cd, s_cl, s_cm = vehicle.siad_aero.arrays(mach[active])
            cl[active] += fa * (s_cl - cl[active])
            cm[active] += fa * (s_cm - cm[active])
            diameter[active] += fa * (vehicle.siad.diameter - shell.diameter)
            mass[active] += fa * (vehicle.siad.inflated.mass - vehicle.siad.stowed.mass)
            iyy[active] += fa * (vehicle.siad.inflated.iyy - vehicle.siad.stowed.iyy)
    s = np.pi * diameter**2 / 4.0
    d = diameter
    k = density * velocity * s / (2.0 * mass)
    heave = -k * cl
    damping = k * mass * d * d / (2.0 * iyy)
    stiffness = -(density * velocity * velocity * s * d / (2.0 * iyy)) * cm
    return heave, damping, stiffness

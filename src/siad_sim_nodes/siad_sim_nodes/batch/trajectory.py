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

from ..core.aerodynamics import StaticAeroTable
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
        config.tables.static_part,
        config.mass_reading,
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
    # integrate_flights: its shared (nodes, flights) arrays (mach, fraction, heave, damping,
    # stiffness) and this flight's column, for gathering many flights at once
    block: tuple[dict, int] | None = None

    @property
    def count(self) -> int:
        return self.time.size


_CACHE: dict = {}
CACHE_SIZE = 32  # trajectory groups kept per process (a worker reuses them across tasks)


def cached_groups() -> set:
    """The group keys whose trajectories this process holds."""
    return set(_CACHE)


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
    shell_diameter, shell_mass = shell.diameter, vehicle.base_mass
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


VECTOR_MIN_GROUPS = 4  # integrate_flights pays off from this many flights of one SIAD and dt
CHECK_EVERY = 32  # steps between integrate_flights' checks whether every flight has ended
END_REASONS = ("mach_floor", "ground", "time_limit")
PAD_ROWS = 2048  # rows integrate_flights reserves past the last node (engine.CHUNK_STEPS x 16)


def integrate_flights(configs) -> list[GroupTrajectory]:
    """integrate_flight of many configs at once: the same Euler arithmetic, vectorized over
    the flights with numpy (one array operation per scalar operation of integrate_flight),
    and the pitch coefficients of each node computed in the same loop from the same drag
    terms (each flight's TableVariant factors applied to the packaged C_L_alpha, C_m_alpha).

    Every config must use the Glenn atmosphere and share the SIAD and dt (`vectorizable`
    groups them). Elementwise +, -, *, / and sqrt round as the scalar code does; numpy's
    exp, sin and cos may differ from math's in the last bit, so the node arrays agree with
    integrate_flight to ~1e-12 relative, not bitwise (tests). The end conditions are found
    from the stored node rows after the loop, which runs until every flight has ended
    (checked every CHECK_EVERY steps). The GroupTrajectory arrays are views of shared
    (nodes, flights) arrays.
    """
    configs = list(configs)
    first = configs[0]
    dt = first.dt
    if not (math.isfinite(dt) and 1e-7 <= dt <= 1.0):
        raise ConfigurationError(f"dt={dt!r}: accepted is a number in [1e-7, 1] s")
    vehicles = [build_vehicle(c) for c in configs]
    siad = vehicles[0].siad
    shell = vehicles[0].aeroshell
    for c, veh in zip(configs, vehicles):
        if c.dt != dt or c.atmosphere != "glenn" or veh.siad is not siad:
            raise ConfigurationError(
                "integrate_flights: all flights need the Glenn atmosphere, one SIAD, one dt"
            )
        if siad is not None and not (math.isfinite(c.deploy_mach) and 0.0 < c.deploy_mach <= 10.0):
            raise ConfigurationError(f"deploy mach={c.deploy_mach!r}: accepted is a number in (0, 10]")
        if siad is not None and int(c.deploy_check_every) < 1:
            raise ConfigurationError(f"check_every={c.deploy_check_every!r}: accepted is an integer >= 1")
    n = len(configs)

    def column(values):
        return np.array(values, dtype=float)

    scale = column([c.density_scale for c in configs])
    duration = column([veh.inflation_duration for veh in vehicles])
    deploy_mach = column([c.deploy_mach for c in configs])
    check_every = np.array([int(c.deploy_check_every) for c in configs])
    every_step = bool(np.all(check_every == 1))
    floor = column([c.end.mach_floor for c in configs])
    min_alt = column([c.end.min_altitude for c in configs])
    time_limit = column([c.end.max_time - 1e-9 for c in configs])
    base_mass = column([veh.base_mass for veh in vehicles])
    base_iyy = column([veh.base_iyy for veh in vehicles])
    shell_columns = _Columns(StaticAeroTable.from_file(shell.table_file))
    shell_cm_scale = column([v.tables.aeroshell_cm_alpha_scale for v in vehicles])
    if siad is not None:
        siad_columns = _Columns(StaticAeroTable.from_file(siad.table_file))
        cl_scale = column([v.tables.siad_cl_alpha_scale for v in vehicles])
        cm_scale = column([v.tables.siad_cm_alpha_scale for v in vehicles])
        t_diameter, d_mass = siad.diameter, siad.inflated.mass - siad.stowed.mass
        d_iyy = siad.inflated.iyy - siad.stowed.iyy
    sound_factor = GAMMA * GAS_CONSTANT
    g, radius = MARS.gravity, MARS.radius
    h = column([c.initial.altitude for c in configs])
    tc = np.where(h < 7000.0, -31.0 - 0.000998 * h, -23.4 - 0.00222 * h)
    v = column([c.initial.mach for c in configs]) * np.sqrt(sound_factor * (tc + 273.15))
    gamma = np.radians(column([c.initial.flight_path_angle_deg for c in configs]))
    deploy = np.full(n, np.nan)
    waiting = siad is not None  # some flight has not deployed yet
    inflating = False  # some flight has deployed
    zeros, ones = np.zeros(n), np.ones(n)
    # every flight fully inflated: the SIAD's columns alone (integrate_flight's blend at f = 1,
    # shell + (siad - shell), equals them to rounding) and the inflated mass properties
    inflated = False
    if siad is not None:
        full_diameter = shell.diameter + (t_diameter - shell.diameter)
        full_mass, full_iyy = base_mass + d_mass, base_iyy + d_iyy
    names = ("mach", "f", "heave", "damping", "stiffness")
    end_node = np.full(n, -1)  # the node at which each flight ends (-1: not yet)
    end_reason = np.zeros(n, dtype=int)  # index into END_REASONS
    # rows for the longest flight allowed (np.empty reserves address space; only the rows
    # written are touched)
    max_nodes = int(max(c.end.max_time for c in configs) / dt) + 2
    buffers = {name: np.empty((max_nodes + PAD_ROWS, n)) for name in names}
    step = 0
    with np.errstate(all="ignore"):  # flights that ended keep going until the last one ends
        while True:
            row = step
            t = step * dt
            if float(h.min()) >= 7000.0:
                tc = -23.4 - 0.00222 * h
            else:
                tc = np.where(h < 7000.0, -31.0 - 0.000998 * h, -23.4 - 0.00222 * h)
            rho = 0.699 * np.exp(-0.00009 * h) / (0.1921 * (tc + 273.1)) * scale
            mach = v / np.sqrt(sound_factor * (tc + 273.15))
            if inflated:
                fraction = ones
            elif inflating:
                fraction = np.where(
                    t > deploy, np.where(duration <= 0.0, 1.0, np.minimum((t - deploy) / duration, 1.0)), 0.0
                )
                inflated = not waiting and bool(np.all(fraction >= 1.0))
            else:
                fraction = zeros
            if inflated:
                cd, cl, cm = siad_columns(mach)
                cl, cm = cl * cl_scale, cm * cm_scale
                diameter, mass, iyy = full_diameter, full_mass, full_iyy
            else:
                cd, cl, cm = shell_columns(mach)
                cm = cm * shell_cm_scale
                diameter, mass, iyy = shell.diameter, base_mass, base_iyy
            if inflating and not inflated:
                f = np.minimum(fraction, 1.0)
                t_cd, t_cl, t_cm = siad_columns(mach)
                cd = cd + f * (t_cd - cd)
                cl = cl + f * (t_cl * cl_scale - cl)
                cm = cm + f * (t_cm * cm_scale - cm)
                diameter = diameter + f * (t_diameter - diameter)
                mass = mass + f * d_mass
                iyy = iyy + f * d_iyy
            area = math.pi * diameter * diameter / 4.0
            k = rho * v * area / (2.0 * mass)
            buffers["mach"][row] = mach
            buffers["f"][row] = fraction
            buffers["heave"][row] = -k * cl
            buffers["damping"][row] = k * mass * diameter * diameter / (2.0 * iyy)
            buffers["stiffness"][row] = -(rho * v * v * area * diameter / (2.0 * iyy)) * cm
            # end conditions in integrate_flight's order: mach_floor, ground, time_limit
            ending = (mach <= floor) | (h <= min_alt) | (t >= time_limit)
            new = ending & (end_node < 0)
            if new.any():
                if not np.all(v[new] > 0.0):
                    raise IntegrationError(
                        f"trajectory became invalid at t={t:.3f} s (V={float(v[new].min())!r} m/s); "
                        "check dt and the initial state"
                    )
                end_node[new] = step
                end_reason[new] = np.where((mach <= floor)[new], 0, np.where((h <= min_alt)[new], 1, 2))
            step += 1
            if (step - 1) % CHECK_EVERY == 0 and bool(np.all(end_node >= 0)):
                break
            if step >= max_nodes:
                raise IntegrationError(f"integrate_flights: a flight did not end within {max_nodes} nodes")
            # the deploy decision at this node acts from the next node on (as in integrate_flight)
            if waiting and (every_step or np.any((step - 1) % check_every == 0)):
                trigger = np.isnan(deploy) & (mach <= deploy_mach)
                if not every_step:
                    trigger &= (step - 1) % check_every == 0
                if trigger.any():
                    deploy = np.where(trigger, t, deploy)
                    inflating = True
                    waiting = bool(np.isnan(deploy).any())
            sin_g = np.sin(gamma)
            dv = -k * v * cd - g * sin_g
            dgamma = -(g / v - v / (radius + h)) * np.cos(gamma)
            v, gamma, h = v + dt * dv, gamma + dt * dgamma, h + dt * (v * sin_g)
            # integrate_flight's check after each step, for the flights still flying (every
            # CHECK_EVERY steps: a non-finite state stays non-finite, and a flight whose speed
            # fell to 0 or below is caught where it would end, below)
            if step % CHECK_EVERY == 0:
                broken = ~(np.isfinite(v) & np.isfinite(gamma) & np.isfinite(h)) & (end_node < 0)
                if broken.any():
                    i = int(np.argmax(broken))
                    raise IntegrationError(
                        f"trajectory became invalid before t={step * dt:.3f} s (V={float(v[i])!r} m/s); "
                        "check dt and the initial state"
                    )
    nodes = step
    arrays = {name: buffers[name][:nodes] for name in names}
    # the batch engine pads these past each flight's end in place (engine._padded): the
    # whole buffers, with PAD_ROWS rows to spare beyond the last node
    reach = nodes + PAD_ROWS
    shared = {
        "mach": buffers["mach"][:reach],
        "fraction": buffers["f"][:reach],
        **{k: buffers[k][:reach] for k in ("heave", "damping", "stiffness")},
    }
    machs = arrays["mach"]
    times = dt * np.arange(nodes)
    last = end_node
    out = []
    for i, (config, vehicle) in enumerate(zip(configs, vehicles)):
        c = int(last[i]) + 1
        reason = END_REASONS[int(end_reason[i])]
        mach_i = machs[:c, i]
        heave, damping, stiffness = (arrays[k][:c, i] for k in ("heave", "damping", "stiffness"))
        out.append(
            GroupTrajectory(
                config,
                vehicle,
                times[:c],
                mach_i,
                np.clip(arrays["f"][:c, i], 0.0, 1.0) if siad is not None else np.zeros(c),
                heave,
                damping,
                stiffness,
                None if np.isnan(deploy[i]) or deploy[i] >= times[c - 1] else float(deploy[i]),
                reason,
                dt,
                (shared, i),
            )
        )
    return out


class _Columns:
    """np.interp of a static table's (cd, cl_alpha, cm_alpha) at many Mach numbers, with one
    bracket search and one gather for the three columns; the same arithmetic as np.interp
    inside the table (slope times the offset from the left node plus its value), end values
    held outside."""

    def __init__(self, table: StaticAeroTable):
        x = np.asarray(table._mach, dtype=float)
        self.x, self.lo, self.hi = x, float(x[0]), float(x[-1])
        ys = [np.asarray(y, dtype=float) for y in (table._cd, table._cl, table._cm)]
        slopes = [(y[1:] - y[:-1]) / (x[1:] - x[:-1]) for y in ys]
        # per interval: (slope, left value) of each column, shape (intervals, 2, 3)
        self.coefficients = np.stack(
            [np.stack(slopes, axis=1), np.stack([y[:-1] for y in ys], axis=1)], axis=1
        )
        self.last = x.size - 2

    def __call__(self, mach: np.ndarray) -> np.ndarray:
        """(3, flights): cd, cl_alpha, cm_alpha."""
        m = np.minimum(np.maximum(mach, self.lo), self.hi)
        i = np.minimum(np.searchsorted(self.x, m, side="right") - 1, self.last)
        c = self.coefficients[i]  # (flights, 2, 3)
        return (c[:, 0] * (m - self.x[i])[:, None] + c[:, 1]).T


def vectorizable(config: CaseConfig) -> tuple | None:
    """The key under which integrate_flights can take this flight together with others, or
    None (another atmosphere model)."""
    if config.atmosphere != "glenn":
        return None
    return (config.siad, config.dt)


def _pitch_coefficients(vehicle: Vehicle, mach, fraction, density, velocity):
    """pitch_terms(density, velocity, vehicle.aero_arrays(mach, fraction)) without C_mq
    (the same array formulas, so the same values)."""
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
    if vehicle.siad is None:
        f = np.zeros_like(mach)
    shell = vehicle.aeroshell
    cd, cl, cm = vehicle.aeroshell_aero.arrays(mach)
    diameter = np.full_like(mach, shell.diameter)
    mass = np.full_like(mach, vehicle.base_mass)
    iyy = np.full_like(mach, vehicle.base_iyy)
    if vehicle.siad is not None and vehicle.siad_aero is not None:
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

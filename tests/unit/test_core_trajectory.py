"""Unit tests of core.trajectory: the paper's Eqs. (1)-(3) by explicit Euler, end conditions,
deployment trigger and input checking.

Hand computations use the paper's Mars constants (g = 3.71 m/s^2, R = 3396 km, its
nomenclature) and Eqs. (1)-(3) written out below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.aerodynamics import StaticAeroTable
from siad_sim_nodes.core.atmosphere import ConstantAtmosphere, make_atmosphere
from siad_sim_nodes.core.damping import PitchDampingModel
from siad_sim_nodes.core.planet import FLAT_NO_GRAVITY, MARS
from siad_sim_nodes.core.trajectory import (
    EndConditions,
    MachTrigger,
    TrajectoryState,
    derivatives,
    euler_step,
    flight_condition,
    integrate_trajectory,
)
from siad_sim_nodes.core.vehicle import Aeroshell, Vehicle
from siad_sim_nodes.errors import ConfigurationError, IntegrationError


def test_mars_constants_are_the_papers():
    assert (MARS.gravity, MARS.radius) == (3.71, 3_396_000.0)


def test_derivatives_by_hand_level_flight():
    """V = 1000 m/s, gamma = 0, h = 0, rho = 0.01, C_D = 1.5, S = 10 m^2, m = 1000 kg:
    k = rho V S / 2m = 0.05 1/m*m/s; dV/dt = -k V C_D = -75 m/s^2;
    dgamma/dt = -(g/V - V/R) = -(0.00371 - 1000/3396000) = -0.003415535924... rad/s; dh/dt = 0."""
    state = TrajectoryState(0.0, 1000.0, 0.0, 0.0)
    dv, dgamma, dh = derivatives(state, 0.01, 1.5, 10.0, 1000.0)
    assert dv == pytest.approx(-75.0, rel=1e-14)
    assert dgamma == pytest.approx(-(3.71 / 1000.0 - 1000.0 / 3_396_000.0), rel=1e-14)
    assert dgamma == pytest.approx(-0.0034155359246, rel=1e-10)
    assert dh == 0.0


def test_derivatives_by_hand_descending():
    """gamma = -20 deg adds -g sin(gamma) to dV/dt and V sin(gamma) to dh/dt."""
    g = math.radians(-20.0)
    state = TrajectoryState(3.0, 1400.0, g, 13_500.0)
    dv, dgamma, dh = derivatives(state, 0.0049, 1.63, 17.349, 3500.0)
    k = 0.0049 * 1400.0 * 17.349 / (2 * 3500.0)
    assert dv == pytest.approx(-k * 1400.0 * 1.63 - 3.71 * math.sin(g), rel=1e-14)
    assert dgamma == pytest.approx(
        -(3.71 / 1400.0 - 1400.0 / (3_396_000.0 + 13_500.0)) * math.cos(g), rel=1e-14
    )
    assert dh == pytest.approx(1400.0 * math.sin(g), rel=1e-14)
    # lift (C_L = 0.1) adds rho V S C_L / 2m to dgamma/dt
    _, dgamma_lift, _ = derivatives(state, 0.0049, 1.63, 17.349, 3500.0, lift_coefficient=0.1)
    assert dgamma_lift - dgamma == pytest.approx(k * 0.1, rel=1e-12)


def test_euler_step_by_hand():
    """One step of dt = 0.01 s from the level-flight state above."""
    state = TrajectoryState(0.0, 1000.0, 0.0, 0.0)
    new = euler_step(state, 0.01, 1.5, 10.0, 1000.0, 0.01)
    assert new.time == pytest.approx(0.01, abs=1e-15)
    assert new.velocity == pytest.approx(1000.0 - 0.75, rel=1e-14)
    assert new.flight_path_angle == pytest.approx(-0.01 * 0.0034155359246, rel=1e-10)
    assert new.altitude == 0.0
    # a second step now descends: dh = dt V1 sin(gamma1)
    second = euler_step(new, 0.01, 1.5, 10.0, 1000.0, 0.01)
    assert second.altitude == pytest.approx(0.01 * 999.25 * math.sin(new.flight_path_angle), rel=1e-12)


def test_euler_step_rejects_an_invalid_state():
    with pytest.raises(IntegrationError, match="trajectory became invalid"):
        euler_step(TrajectoryState(0.0, 100.0, 0.0, 0.0), 1.0, 2.0, 100.0, 1.0, 1.0)


def test_flight_condition():
    atmosphere = make_atmosphere()
    air = atmosphere(13_500.0)
    cond = flight_condition(TrajectoryState(0.0, 1400.0, 0.0, 13_500.0), atmosphere)
    assert cond.mach == pytest.approx(1400.0 / air.speed_of_sound, rel=1e-15)
    assert cond.dynamic_pressure == pytest.approx(0.5 * air.density * 1400.0**2, rel=1e-15)


def ballistic_vehicle(cd=1.5, diameter=0.5, mass=10.0):
    return Vehicle(
        None,
        aeroshell=Aeroshell(diameter=diameter, mass=mass, iyy=1.0),
        damping_model=PitchDampingModel.constant(0.0),
        aeroshell_aero=StaticAeroTable.constant(cd, -cd, -0.1),
    )


def test_euler_is_first_order_against_the_exact_drag_decay():
    """Flat, no gravity, gamma = 0, constant rho and C_D: V = V0 / (1 + k V0 t), k = rho S C_D / 2m.
    Explicit Euler's global error is O(dt): halving dt halves it (ratio 2 within 5 %)."""
    rho, cd, d, m, v0, t_end = 1.0, 1.5, 0.5, 10.0, 500.0, 1.0
    k = rho * (math.pi * d * d / 4) * cd / (2 * m)
    exact = v0 / (1 + k * v0 * t_end)
    errors = []
    for dt in (0.004, 0.002, 0.001):
        history = integrate_trajectory(
            ballistic_vehicle(cd, d, m),
            ConstantAtmosphere(rho),
            TrajectoryState(0.0, v0, 0.0, 0.0),
            dt,
            EndConditions(mach_floor=0.0, min_altitude=-1.0, max_time=t_end),
            body=FLAT_NO_GRAVITY,
        )
        assert history.end_reason == "time_limit"
        assert history.time[-1] == pytest.approx(t_end, abs=1e-9)
        errors.append(abs(history.velocity[-1] - exact))
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.05)
    assert np.all(history.flight_path_angle == 0.0) and np.all(history.altitude == 0.0)


def nominal_start(atmosphere):
    return TrajectoryState(0.0, 6.0 * atmosphere(13_500.0).speed_of_sound, 0.0, 13_500.0)


def test_run_ends_at_the_mach_floor_with_exact_node_times():
    atmosphere = make_atmosphere()
    history = integrate_trajectory(
        Vehicle("iso"), atmosphere, nominal_start(atmosphere), 0.01, EndConditions(mach_floor=2.0)
    )
    assert history.end_reason == "mach_floor"
    assert history.mach[-1] <= 2.0 < history.mach[-2]
    np.testing.assert_array_equal(history.time, 0.01 * np.arange(history.time.size))
    assert np.all(np.diff(history.mach) < 0.0)  # decelerating the whole way
    assert history.mach[0] == pytest.approx(6.0, rel=1e-14)
    n = history.time.size
    for name in ("velocity", "flight_path_angle", "altitude", "density", "dynamic_pressure"):
        assert getattr(history, name).shape == (n,)
    assert history.aero.cmq_slice.shape[0] == n


def test_run_ends_on_the_time_limit_and_on_the_ground():
    atmosphere = make_atmosphere()
    timed = integrate_trajectory(
        Vehicle("tc"), atmosphere, nominal_start(atmosphere), 0.01, EndConditions(max_time=3.0)
    )
    assert timed.end_reason == "time_limit" and timed.time[-1] == pytest.approx(3.0, abs=1e-9)
    grounded = integrate_trajectory(
        Vehicle(None), atmosphere, nominal_start(atmosphere), 0.05, EndConditions(mach_floor=0.0)
    )
    assert grounded.end_reason == "ground"
    assert grounded.altitude[-1] <= 0.0 < grounded.altitude[-2]


def test_end_condition_reasons_and_priority():
    end = EndConditions(mach_floor=0.8, min_altitude=0.0, max_time=10.0)
    state = TrajectoryState(5.0, 300.0, 0.0, 1000.0)
    assert end.reason(state, 1.0) is None
    assert end.reason(state, 0.8) == "mach_floor"
    assert end.reason(TrajectoryState(5.0, 300.0, 0.0, 0.0), 1.0) == "ground"
    assert end.reason(TrajectoryState(10.0, 300.0, 0.0, 1000.0), 1.0) == "time_limit"
    # all three at once: the Mach floor is reported first
    assert end.reason(TrajectoryState(10.0, 300.0, 0.0, -1.0), 0.5) == "mach_floor"


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"mach_floor": 6.0}, "mach_floor"),
        ({"mach_floor": -0.1}, "mach_floor"),
        ({"mach_floor": math.nan}, "mach_floor"),
        ({"max_time": 0.0}, "max_time"),
        ({"max_time": math.inf}, "max_time"),
        ({"min_altitude": math.inf}, "min_altitude"),
    ],
)
def test_bad_end_conditions(kwargs, name):
    with pytest.raises(ConfigurationError, match=name):
        EndConditions(**kwargs)


@pytest.mark.parametrize("dt", [0.0, -0.01, 1e-8, 1.5, math.nan, math.inf])
def test_bad_dt_is_rejected_before_integrating(dt):
    atmosphere = make_atmosphere()
    with pytest.raises(ConfigurationError, match=r"dt=.*accepted is a number in \[1e-7, 1\] s"):
        integrate_trajectory(Vehicle("iso"), atmosphere, nominal_start(atmosphere), dt)


def test_deploy_trigger_and_no_deploy_without_a_siad():
    atmosphere = make_atmosphere()
    start, end = nominal_start(atmosphere), EndConditions(max_time=10.0)
    iso = integrate_trajectory(Vehicle("iso"), atmosphere, start, 0.01, end, MachTrigger(5.0))
    k = int(round(iso.deploy_time / 0.01))
    assert iso.mach[k] <= 5.0 < iso.mach[k - 1]
    none = integrate_trajectory(Vehicle(None), atmosphere, start, 0.01, end, MachTrigger(5.0))
    assert none.deploy_time is None and np.all(none.aero.inflation_fraction == 0.0)
    # checked every 10 steps: the deploy node is a multiple of 10 and at most 10 steps late
    late = integrate_trajectory(Vehicle("iso"), atmosphere, start, 0.01, end, MachTrigger(5.0, 10))
    k_late = int(round(late.deploy_time / 0.01))
    assert k_late % 10 == 0 and k <= k_late < k + 10


def test_iso_and_tc_trajectories_are_identical_until_inflation_starts():
    atmosphere = make_atmosphere()
    start, end = nominal_start(atmosphere), EndConditions(max_time=9.0)
    iso = integrate_trajectory(Vehicle("iso"), atmosphere, start, 0.01, end)
    tc = integrate_trajectory(Vehicle("tc"), atmosphere, start, 0.01, end)
    assert iso.deploy_time == tc.deploy_time
    k = int(round(iso.deploy_time / 0.01))
    # the node after the deploy node still uses f = 0 drag (inflation acts from the next step)
    for name in ("velocity", "altitude", "flight_path_angle", "mach"):
        np.testing.assert_array_equal(getattr(iso, name)[: k + 2], getattr(tc, name)[: k + 2])
    assert iso.velocity[k + 3] != tc.velocity[k + 3]


@pytest.mark.parametrize("kwargs", [{"mach": 0.0}, {"mach": 11.0}, {"check_every": 0}])
def test_bad_trigger(kwargs):
    with pytest.raises(ConfigurationError):
        MachTrigger(**kwargs)

"""Unit tests of core.vehicle: mass properties (paper Tables 2 and 3), inflation over 1 s,
coefficient blending, and identical vehicles before deployment.

Expected values: paper Table 2 (aeroshell 70 deg, d = 4.7 m, 3500 kg, 3800 kg m^2,
x_cg/d = 0.3), Table 3 (SIAD stowed / inflated mass and Iyy), Sec. II.C (inflation lasts 1 s,
linear interpolation of mass and diameter; SIAD diameters ~11 m and ~9.5 m), Sec. III.B
("the change in SIAD-aeroshell I_yy from ... stowed ... to ... deployed ... is less than 10%"),
and the physics notes (m d^2 / (2 Iyy) ~ 10 for the aeroshell, ~50 after isotensoid inflation).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.atmosphere import make_atmosphere
from siad_sim_nodes.core.trajectory import EndConditions, MachTrigger, TrajectoryState, integrate_trajectory
from siad_sim_nodes.core.vehicle import (
    CONFIG_AEROSHELL,
    CONFIG_INFLATING,
    CONFIG_SIAD,
    ISOTENSOID,
    TENSION_CONE,
    Aeroshell,
    Vehicle,
    inflation_fraction,
    resolve_siad,
)
from siad_sim_nodes.errors import ConfigurationError

FIELDS = ("cd", "cl_alpha", "cm_alpha", "reference_diameter", "reference_area", "mass", "iyy")


def test_aeroshell_is_table_2():
    shell = Aeroshell()
    assert (shell.half_angle_deg, shell.diameter, shell.mass, shell.iyy, shell.xcg_over_d) == (
        70.0,
        4.7,
        3500.0,
        3800.0,
        0.3,
    )


def test_siads_are_table_3():
    assert (ISOTENSOID.stowed.mass, ISOTENSOID.stowed.iyy) == (36.0, 104.0)
    assert (ISOTENSOID.inflated.mass, ISOTENSOID.inflated.iyy) == (42.0, 218.0)
    assert (TENSION_CONE.stowed.mass, TENSION_CONE.stowed.iyy) == (40.0, 116.0)
    assert (TENSION_CONE.inflated.mass, TENSION_CONE.inflated.iyy) == (40.0, 420.0)
    assert ISOTENSOID.diameter == 11.0 and TENSION_CONE.diameter == 9.5


def test_inflated_properties_and_the_papers_ratios():
    for siad in (ISOTENSOID, TENSION_CONE):
        state = Vehicle(siad).aero_state(4.0, 1.0)
        assert state.mass == 3500.0 + siad.inflated.mass - siad.stowed.mass
        assert state.iyy == 3800.0 + siad.inflated.iyy - siad.stowed.iyy
        assert state.reference_diameter == siad.diameter
        assert state.reference_area == pytest.approx(math.pi * siad.diameter**2 / 4, rel=1e-15)
        assert (state.iyy - 3800.0) / 3800.0 < 0.10  # paper Sec. III.B: less than 10 %
    shell = Vehicle(None).aero_state(4.0, 0.0)
    iso = Vehicle("iso").aero_state(4.0, 1.0)

    def ratio(s):
        return s.mass * s.reference_diameter**2 / (2 * s.iyy)

    assert ratio(shell) == pytest.approx(10.0, rel=0.05)  # physics notes: ~10
    assert ratio(iso) == pytest.approx(50.0, rel=0.10)  # physics notes: ~50


@pytest.mark.parametrize(
    "name,expected",
    [
        ("iso", "isotensoid"),
        ("Isotensoid", "isotensoid"),
        ("tc", "tension_cone"),
        ("tension-cone", "tension_cone"),
        (" TC ", "tension_cone"),
        ("none", None),
        ("aeroshell", None),
        (None, None),
    ],
)
def test_resolve_siad_aliases(name, expected):
    siad = resolve_siad(name)
    assert (siad.name if siad else None) == expected


def test_unknown_siad_names_what_is_accepted():
    with pytest.raises(ConfigurationError, match="siad 'disk-gap-band': accepted are iso"):
        resolve_siad("disk-gap-band")


def test_inflation_fraction_over_one_second():
    td = 7.15
    assert inflation_fraction(100.0, None, 1.0) == 0.0
    assert inflation_fraction(7.0, td, 1.0) == 0.0
    assert inflation_fraction(td, td, 1.0) == 0.0
    assert inflation_fraction(td + 0.25, td, 1.0) == pytest.approx(0.25, abs=1e-12)
    assert inflation_fraction(td + 0.5, td, 1.0) == pytest.approx(0.5, abs=1e-12)
    assert inflation_fraction(td + 1.0, td, 1.0) == 1.0
    assert inflation_fraction(td + 30.0, td, 1.0) == 1.0  # clipped
    assert inflation_fraction(td + 1e-9, td, 0.0) == 1.0  # instantaneous inflation


@pytest.mark.parametrize("siad", [ISOTENSOID, TENSION_CONE], ids=lambda s: s.name)
@pytest.mark.parametrize("f", [0.25, 0.5, 0.8])
def test_mass_inertia_and_diameter_interpolate_linearly(siad, f):
    state = Vehicle(siad).aero_state(4.5, f)
    assert state.mass == pytest.approx(3500.0 + f * (siad.inflated.mass - siad.stowed.mass), rel=1e-15)
    assert state.iyy == pytest.approx(3800.0 + f * (siad.inflated.iyy - siad.stowed.iyy), rel=1e-15)
    assert state.reference_diameter == pytest.approx(4.7 + f * (siad.diameter - 4.7), rel=1e-15)
    assert state.configuration == CONFIG_INFLATING


@pytest.mark.parametrize("siad", ["iso", "tc"])
def test_blend_is_linear_and_continuous_in_f(siad):
    vehicle = Vehicle(siad)
    for mach in (1.2, 2.79, 2.8, 4.9):
        a0, a1, ah = (vehicle.aero_state(mach, f) for f in (0.0, 1.0, 0.5))
        # end points: each configuration exactly
        shell = vehicle.aeroshell_aero(mach)
        assert (a0.cd, a0.cl_alpha, a0.cm_alpha) == (shell.cd, shell.cl_alpha, shell.cm_alpha)
        np.testing.assert_array_equal(a0.cmq_slice, vehicle.damping.aeroshell_slice(mach))
        siad_aero = vehicle.siad_aero(mach)
        for got, want in (
            (a1.cd, siad_aero.cd),
            (a1.cl_alpha, siad_aero.cl_alpha),
            (a1.cm_alpha, siad_aero.cm_alpha),
        ):
            assert got == pytest.approx(want, rel=1e-14)
        assert (a0.configuration, a1.configuration) == (CONFIG_AEROSHELL, CONFIG_SIAD)
        # linear: the midpoint is the mean of the ends (to rounding)
        for name in ("cd", "cl_alpha", "cm_alpha", "mass", "iyy", "reference_diameter"):
            mean = 0.5 * (getattr(a0, name) + getattr(a1, name))
            assert getattr(ah, name) == pytest.approx(mean, rel=1e-14)
        np.testing.assert_allclose(ah.cmq_slice, 0.5 * (a0.cmq_slice + a1.cmq_slice), rtol=0, atol=1e-14)
        # continuous at both ends: a step of 1e-9 in f moves a field by at most
        # 1e-9 |X(1) - X(0)| (the blend's slope), plus rounding (1e-12 relative)
        for f_a, f_b in ((0.0, 1e-9), (1.0 - 1e-9, 1.0)):
            x, y = vehicle.aero_state(mach, f_a), vehicle.aero_state(mach, f_b)
            for name in FIELDS:
                # the area is pi d^2 / 4 of the linear diameter: its slope is at most twice
                # its span
                span = abs(getattr(a1, name) - getattr(a0, name)) * (2 if name == "reference_area" else 1)
                bound = 1e-9 * span + 1e-12 * (1.0 + abs(getattr(x, name)))
                assert abs(getattr(x, name) - getattr(y, name)) <= bound, name
            span = np.abs(a1.cmq_slice - a0.cmq_slice)
            assert np.all(np.abs(x.cmq_slice - y.cmq_slice) <= 1e-9 * span + 1e-12)


def test_identical_vehicle_before_deployment_for_iso_tc_and_none():
    """Paper Sec. III.B: the two runs are identical before deployment; the SIAD is stowed."""
    vehicles = [Vehicle(s) for s in ("iso", "tc", None)]
    mach = np.linspace(0.5, 6.5, 61)
    arrays = [v.aero_arrays(mach, np.zeros_like(mach)) for v in vehicles]
    for other in arrays[1:]:
        for name in FIELDS + ("cmq_slice", "configuration"):
            np.testing.assert_array_equal(getattr(arrays[0], name), getattr(other, name))
    for m in (6.0, 5.5, 5.0):
        states = [v.aero_state(m, 0.0) for v in vehicles]
        assert all(s.mass == 3500.0 and s.iyy == 3800.0 for s in states)
        assert states[0].cd == states[1].cd == states[2].cd
        assert [v.drag_terms(m, 0.0) for v in vehicles].count(vehicles[0].drag_terms(m, 0.0)) == 3


def test_vectorized_and_scalar_aero_agree():
    vehicle = Vehicle("iso")
    rng = np.random.default_rng(7)
    mach = rng.uniform(0.5, 6.5, 50)
    f = np.clip(rng.uniform(-0.3, 1.3, 50), 0.0, 1.0)
    arrays = vehicle.aero_arrays(mach, f)
    for i in range(mach.size):
        state = vehicle.aero_state(float(mach[i]), float(f[i]))
        row = arrays.at(i)
        for name in FIELDS:
            assert getattr(row, name) == pytest.approx(getattr(state, name), rel=1e-14)
        np.testing.assert_allclose(row.cmq_slice, state.cmq_slice, rtol=0, atol=1e-14)
        assert row.configuration == state.configuration
        cd, area, mass = vehicle.drag_terms(float(mach[i]), float(f[i]))
        assert (cd, area, mass) == (
            pytest.approx(state.cd, rel=1e-14),
            pytest.approx(state.reference_area, rel=1e-14),
            pytest.approx(state.mass, rel=1e-14),
        )


def test_inflation_in_a_trajectory_starts_at_mach_5_and_lasts_one_second():
    """Deploy at the first node with Mach <= 5, then f = (t - t_deploy) / 1 s, clipped."""
    atmosphere = make_atmosphere()
    start = TrajectoryState(0.0, 6.0 * atmosphere(13_500.0).speed_of_sound, 0.0, 13_500.0)
    history = integrate_trajectory(
        Vehicle("iso"), atmosphere, start, 0.01, EndConditions(max_time=12.0), MachTrigger(5.0)
    )
    td = history.deploy_time
    k = int(round(td / 0.01))
    assert history.mach[k] <= 5.0 < history.mach[k - 1]
    expected = np.clip((history.time - td) / 1.0, 0.0, 1.0)
    np.testing.assert_allclose(history.aero.inflation_fraction, expected, rtol=0, atol=1e-9)
    config = history.aero.configuration
    assert np.all(config[history.time <= td] == CONFIG_AEROSHELL)
    assert np.all(config[(history.time > td) & (history.time < td + 1.0 - 1e-9)] == CONFIG_INFLATING)
    assert np.all(config[history.time >= td + 1.0] == CONFIG_SIAD)


@pytest.mark.parametrize("duration", [-0.1, 31.0, math.nan])
def test_bad_inflation_duration(duration):
    with pytest.raises(ConfigurationError, match="inflation_duration"):
        Vehicle("iso", inflation_duration=duration)

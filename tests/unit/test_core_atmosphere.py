"""Unit tests of core.atmosphere: the NASA Glenn Mars model, tabulated and constant atmospheres.

Expected values: the Glenn formulas quoted in core/atmosphere.py and in
shared/notes/physics.md ("At 13.5 km: T ~ 219.7 K, rho ~ 0.0049 kg/m^3 ... ~233 m/s,
so Mach 6 is ~1400 m/s"), recomputed by hand below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.atmosphere import (
    GAMMA,
    GAS_CONSTANT,
    ConstantAtmosphere,
    GlennMarsAtmosphere,
    TabulatedAtmosphere,
    make_atmosphere,
    speed_of_sound,
)
from siad_sim_nodes.errors import ConfigurationError


def glenn_by_hand(h):
    """The Glenn model written out independently of the module (h in m)."""
    t_c = -31.0 - 0.000998 * h if h < 7000.0 else -23.4 - 0.00222 * h
    p_kpa = 0.699 * math.exp(-0.00009 * h)
    return t_c, p_kpa, p_kpa / (0.1921 * (t_c + 273.1))


@pytest.mark.parametrize("h", [0.0, 3000.0, 6999.0, 7000.0, 13_500.0, 25_000.0])
def test_glenn_matches_the_formula(h):
    air = GlennMarsAtmosphere()(h)
    t_c, p_kpa, rho = glenn_by_hand(h)
    # Same arithmetic, different order: agreement to a few ulp (rel 1e-12).
    assert air.density == pytest.approx(rho, rel=1e-12)
    assert air.pressure == pytest.approx(1000.0 * p_kpa, rel=1e-12)
    # The module converts deg C to K with 273.15 (the density formula keeps Glenn's 273.1).
    assert air.temperature == pytest.approx(t_c + 273.15, abs=1e-9)
    assert air.speed_of_sound == pytest.approx(math.sqrt(GAMMA * GAS_CONSTANT * air.temperature), rel=1e-12)


def test_initial_altitude_values_of_the_physics_notes():
    """physics.md: at 13.5 km T ~ 219.7 K, rho ~ 0.0049 kg/m^3, a ~ 233 m/s, Mach 6 ~ 1400 m/s.

    Tolerances are half a unit in the last digit the notes quote.
    """
    air = GlennMarsAtmosphere()(13_500.0)
    assert air.temperature == pytest.approx(219.7, abs=0.1)
    assert air.density == pytest.approx(0.0049, abs=0.00005)
    assert air.speed_of_sound == pytest.approx(233.0, abs=0.5)
    assert 6.0 * air.speed_of_sound == pytest.approx(1400.0, abs=5.0)


def test_branch_switch_at_7000_m():
    """Below 7000 m the lower-atmosphere temperature line applies, from 7000 m the upper one."""
    model = GlennMarsAtmosphere()
    below, above = model(6999.999), model(7000.0)
    assert below.temperature == pytest.approx(273.15 - 31.0 - 0.000998 * 6999.999, abs=1e-9)
    assert above.temperature == pytest.approx(273.15 - 23.4 - 0.00222 * 7000.0, abs=1e-9)
    # The Glenn fit itself is discontinuous there by ~0.95 K; nothing larger.
    assert abs(below.temperature - above.temperature) < 1.0


def test_density_and_pressure_fall_with_altitude():
    model = GlennMarsAtmosphere()
    heights = np.linspace(0.0, 40_000.0, 81)
    rho = np.array([model(h).density for h in heights])
    p = np.array([model(h).pressure for h in heights])
    assert np.all(np.diff(rho) < 0.0)
    assert np.all(np.diff(p) < 0.0)


def test_density_scale_multiplies_density_only():
    nominal, scaled = GlennMarsAtmosphere()(13_500.0), GlennMarsAtmosphere(0.8)(13_500.0)
    assert scaled.density == pytest.approx(0.8 * nominal.density, rel=1e-15)
    assert scaled.temperature == nominal.temperature
    assert scaled.speed_of_sound == nominal.speed_of_sound  # Mach is unaffected
    assert scaled.pressure == nominal.pressure


@pytest.mark.parametrize("scale", [0.0, -1.0, math.nan, math.inf])
def test_bad_density_scale_is_rejected(scale):
    with pytest.raises(ConfigurationError, match="density_scale"):
        GlennMarsAtmosphere(scale)


def test_speed_of_sound_formula():
    assert speed_of_sound(200.0) == pytest.approx(math.sqrt(1.29 * 192.1 * 200.0), rel=1e-15)


def _glenn_profile(heights):
    model = GlennMarsAtmosphere()
    samples = [model(h) for h in heights]
    return ([s.temperature for s in samples], [s.pressure for s in samples], [s.density for s in samples])


def test_tabulated_reproduces_its_nodes_and_interpolates_in_log_space():
    heights = np.array([10_000.0, 12_000.0, 14_000.0, 16_000.0])
    t, p, rho = _glenn_profile(heights)
    table = TabulatedAtmosphere(heights, t, p, rho, source="glenn nodes")
    for i, h in enumerate(heights):
        assert table(h).density == pytest.approx(rho[i], rel=1e-12)
        assert table(h).temperature == pytest.approx(t[i], rel=1e-12)
    mid = table(13_000.0)
    # log-linear density: the geometric mean of the neighbours; temperature: arithmetic mean
    assert mid.density == pytest.approx(math.sqrt(rho[1] * rho[2]), rel=1e-12)
    assert mid.pressure == pytest.approx(math.sqrt(p[1] * p[2]), rel=1e-12)
    assert mid.temperature == pytest.approx(0.5 * (t[1] + t[2]), rel=1e-12)
    # The Glenn density is exactly exponential in h up to the slow 1/T factor, so log-linear
    # interpolation over 2 km is within 0.1 % of the formula.
    assert mid.density == pytest.approx(GlennMarsAtmosphere()(13_000.0).density, rel=1e-3)


def test_tabulated_from_csv_and_density_scale(tmp_path):
    heights = [0.0, 10_000.0, 20_000.0]
    t, p, rho = _glenn_profile(heights)
    path = tmp_path / "profile.csv"
    rows = "\n".join(f"{h},{a},{b},{c}" for h, a, b, c in zip(heights, t, p, rho))
    path.write_text(
        "# title: test profile\naltitude_m,temperature_K,pressure_Pa,density_kg_m3\n" + rows + "\n"
    )
    table = make_atmosphere("tabulated", density_scale=1.1, table=str(path))
    assert table(10_000.0).density == pytest.approx(1.1 * rho[1], rel=1e-12)
    assert table(10_000.0).temperature == pytest.approx(t[1], rel=1e-12)


def test_tabulated_out_of_range_names_the_table():
    table = TabulatedAtmosphere(
        [0.0, 1000.0], [210.0, 209.0], [600.0, 550.0], [0.015, 0.014], source="my-profile.csv"
    )
    with pytest.raises(ConfigurationError, match="my-profile.csv"):
        table(1500.0)
    with pytest.raises(ConfigurationError, match="outside"):
        table(-1.0)


@pytest.mark.parametrize(
    "heights,temps,what",
    [
        ([0.0, 0.0], [200.0, 200.0], "strictly increasing"),
        ([1000.0, 0.0], [200.0, 200.0], "strictly increasing"),
        ([0.0], [200.0], "at least two rows"),
        ([0.0, 1000.0], [200.0, -1.0], "must be > 0"),
    ],
)
def test_tabulated_rejects_bad_profiles(heights, temps, what):
    n = len(heights)
    with pytest.raises(ConfigurationError, match=what):
        TabulatedAtmosphere(heights, temps, [500.0] * n, [0.01] * n)


def test_constant_atmosphere_is_uniform_and_ideal_gas():
    air = ConstantAtmosphere(1.2, 288.15)
    assert air(0.0) == air(-5000.0) == air(30_000.0)
    assert air(0.0).pressure == pytest.approx(1.2 * GAS_CONSTANT * 288.15, rel=1e-15)
    with pytest.raises(ConfigurationError, match="density"):
        ConstantAtmosphere(0.0)
    with pytest.raises(ConfigurationError, match="temperature"):
        ConstantAtmosphere(1.0, -10.0)


def test_make_atmosphere_by_name():
    assert isinstance(make_atmosphere(), GlennMarsAtmosphere)
    with pytest.raises(ConfigurationError, match="needs a table"):
        make_atmosphere("tabulated")
    with pytest.raises(ConfigurationError, match="accepted are 'glenn' and 'tabulated'"):
        make_atmosphere("marsgram")

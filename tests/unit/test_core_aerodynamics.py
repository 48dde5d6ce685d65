"""Unit tests of core.aerodynamics: modified Newtonian sphere-cone, Rayleigh pitot Cp_max, tables.

Expected values: shared/notes/physics.md ("For delta = 70 deg, eps = 0.5, Cp_max = 1.84:
C_A ~ 1.63, C_L_alpha ~ -1.42 /rad"), classical Newtonian limits (sharp cone
C_A = Cp_max sin^2 delta; hemisphere C_D = Cp_max / 2), and the Rayleigh pitot formula
(NACA Report 1135, Eq. 100; high-Mach limit ~1.839 for gamma = 1.4). The paper's Sec. II.C
gives the SIAD target C_D A = 105 m^2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.aerodynamics import (
    StaticAeroTable,
    StaticShape,
    cp_max,
    newtonian_forebody,
    newtonian_lift_drag_slopes,
    newtonian_sphere_cone,
)
from siad_sim_nodes.core.tables import data_path, read_table
from siad_sim_nodes.core.vehicle import ISOTENSOID, TENSION_CONE, Aeroshell


def lift_slope_fd(cp, delta=70.0, eps=0.5, h=1e-6):
    """dC_L/dalpha at 0 by central differences of C_L = C_N cos a - C_A sin a."""

    def cl(a):
        ca, cn = newtonian_sphere_cone(cp, delta, eps, a)
        return cn * math.cos(a) - ca * math.sin(a)

    return (cl(h) - cl(-h)) / (2 * h)


def test_msl_like_sphere_cone_numbers_of_the_physics_notes():
    """C_A ~ 1.63 and C_L_alpha ~ -1.42 /rad; tolerance: half a unit of the quoted 2nd decimal."""
    c_a, c_n = newtonian_sphere_cone(1.84, 70.0, 0.5, 0.0)
    assert c_a == pytest.approx(1.63, abs=0.005)
    assert c_n == 0.0
    assert lift_slope_fd(1.84) == pytest.approx(-1.42, abs=0.005)


def test_closed_form_written_out_by_hand():
    """The notes' formula evaluated independently (delta = 70 deg, eps = 0.5, alpha = 3 deg)."""
    d, e2, a, cp = math.radians(70.0), 0.25, math.radians(3.0), 1.84
    s, c = math.sin(d), math.cos(d)
    ca = (
        cp
        / 2
        * (
            e2 * ((1 - s**4) * math.cos(a) ** 2 + 0.5 * c**4 * math.sin(a) ** 2)
            + (1 - e2 * c**2) * (2 * s**2 * math.cos(a) ** 2 + c**2 * math.sin(a) ** 2)
        )
    )
    cn = cp / 2 * (0.5 * e2 * c**4 + (1 - e2 * c**2) * c**2) * math.sin(2 * a)
    got = newtonian_sphere_cone(cp, 70.0, 0.5, a)
    assert got == (pytest.approx(ca, rel=1e-14), pytest.approx(cn, rel=1e-14))


def test_newtonian_limits():
    cp = 2.0
    # sharp cone (eps = 0): C_A = Cp_max sin^2(delta) at alpha = 0
    for delta in (10.0, 45.0, 70.0):
        ca, _ = newtonian_sphere_cone(cp, delta, 0.0, 0.0)
        assert ca == pytest.approx(cp * math.sin(math.radians(delta)) ** 2, rel=1e-14)
    # hemisphere (eps = 1, delta -> 0): Newtonian C_D = Cp_max / 2
    ca, _ = newtonian_sphere_cone(cp, 0.0, 1.0, 0.0)
    assert ca == pytest.approx(cp / 2.0, rel=1e-14)


def test_symmetry_in_alpha():
    for a in (0.01, 0.1, 0.3):
        ca_p, cn_p = newtonian_sphere_cone(1.84, 70.0, 0.5, a)
        ca_m, cn_m = newtonian_sphere_cone(1.84, 70.0, 0.5, -a)
        assert ca_p == pytest.approx(ca_m, rel=1e-15)  # even
        assert cn_p == pytest.approx(-cn_m, rel=1e-15)  # odd


@pytest.mark.parametrize("mach", [0.5, 0.95, 1.0, 1.5, 2.8, 5.0, 6.5])
def test_closed_form_slopes_match_finite_differences(mach):
    """newtonian_lift_drag_slopes uses a closed-form derivative; central differences with
    h = 1e-6 rad are accurate to ~1e-10, so rel 1e-7 is a safe bound."""
    cd0, cl_alpha = newtonian_lift_drag_slopes(mach)
    cp = cp_max(mach)
    assert cd0 == pytest.approx(newtonian_sphere_cone(cp, 70.0, 0.5, 0.0)[0], rel=1e-14)
    assert cl_alpha == pytest.approx(lift_slope_fd(cp), rel=1e-7)


def rayleigh_high_mach_limit(gamma):
    return ((gamma + 1) ** 2 / (4 * gamma)) ** (gamma / (gamma - 1)) * 4 / (gamma + 1)


def test_cp_max_rayleigh_limit_for_air():
    """gamma = 1.4: Cp_max -> 1.839 as M -> infinity (the notes' 1.84)."""
    limit = rayleigh_high_mach_limit(1.4)
    assert limit == pytest.approx(1.839, abs=5e-4)
    assert cp_max(100.0, 1.4) == pytest.approx(limit, rel=1e-3)  # O(1/M^2) from the limit
    assert cp_max(10.0, 1.4) == pytest.approx(1.84, abs=0.01)
    # Mars CO2 (gamma = 1.29, the module default) gives a somewhat higher stagnation value
    assert cp_max(100.0) == pytest.approx(rayleigh_high_mach_limit(1.29), rel=1e-3)
    assert cp_max(100.0) > cp_max(100.0, 1.4)


@pytest.mark.parametrize("gamma", [1.29, 1.4])
def test_cp_max_is_continuous_at_mach_1(gamma):
    """Normal-shock and isentropic branches meet at Mach 1: both are (2/g)((1+(g-1)/2)^(g/(g-1))-1)."""
    at_one = 2.0 / gamma * ((1.0 + 0.5 * (gamma - 1.0)) ** (gamma / (gamma - 1.0)) - 1.0)
    assert cp_max(1.0, gamma) == pytest.approx(at_one, rel=1e-14)
    eps = 1e-9
    # both branches have a finite slope at M = 1, so the jump over 2e-9 is O(1e-9)
    assert abs(cp_max(1.0 - eps, gamma) - cp_max(1.0 + eps, gamma)) < 1e-7


def test_cp_max_low_mach_and_monotone():
    # incompressible limit: Cp_max = 1 + M^2/4 + ...
    assert cp_max(0.01, 1.4) == pytest.approx(1.0 + 0.01**2 / 4, abs=1e-8)
    mach = np.linspace(0.05, 20.0, 400)
    values = np.array([cp_max(m, 1.4) for m in mach])
    assert np.all(np.diff(values) > 0.0)
    with pytest.raises(ValueError, match="mach"):
        cp_max(0.0)


# --- packaged static tables ---------------------------------------------------------------------


def test_aeroshell_table_columns_are_the_newtonian_formulas():
    """cd and cl_alpha are formulas (table header); rounding to 6 decimals allows 1e-6."""
    aero = StaticAeroTable.from_file(Aeroshell().table_file)
    for mach in aero.table.mach:
        cd, cl, cm = aero.scalars(float(mach))
        cd0, cl_alpha = newtonian_lift_drag_slopes(float(mach))
        assert cd == pytest.approx(cd0, abs=1e-6)
        assert cl == pytest.approx(cl_alpha, abs=1e-6)
        # header: -0.16 /rad at Cp_max = 1.84, scaled with Cp_max(Mach)
        assert cm == pytest.approx(-0.16 * cp_max(float(mach)) / 1.84, abs=1e-6)


@pytest.mark.parametrize("siad", [ISOTENSOID, TENSION_CONE], ids=lambda s: s.name)
def test_siad_drag_area_is_105_m2_at_mach_5(siad):
    """Paper Sec. II.C: target supersonic C_D A = 105 m^2, about 4x the aeroshell's."""
    aero = StaticAeroTable.from_file(siad.table_file)
    area = math.pi * siad.diameter**2 / 4.0
    assert aero(5.0).cd * area == pytest.approx(105.0, rel=1e-5)  # 6-decimal rounding of cd
    shell = StaticAeroTable.from_file(Aeroshell().table_file)
    shell_cda = shell(5.0).cd * math.pi * Aeroshell().diameter ** 2 / 4.0
    assert 3.5 < 105.0 / shell_cda < 4.5


@pytest.mark.parametrize(
    "file_name", ["aeroshell_static.csv", "isotensoid_static.csv", "tension_cone_static.csv"]
)
def test_static_signs(file_name):
    """All three configurations are statically stable with negative lift slope (paper Sec. III.B)."""
    aero = StaticAeroTable.from_file(file_name)
    _, cl, cm = aero.arrays(aero.table.mach)
    assert np.all(cm < 0.0) and np.all(cl < 0.0)
    assert np.all(aero.table.values["cd"] > 0.0)


def test_isotensoid_restoring_moment_is_stronger():
    """Paper Sec. III.B / Fig. 4: stronger static restoring moment (C_m_alpha S d) for the
    isotensoid than the tension cone, at every Mach of the SIAD phase."""
    iso, tc = (StaticAeroTable.from_file(s.table_file) for s in (ISOTENSOID, TENSION_CONE))
    mach = np.linspace(0.5, 5.0, 46)
    _, _, cm_iso = iso.arrays(mach)
    _, _, cm_tc = tc.arrays(mach)
    sd_iso = math.pi * ISOTENSOID.diameter**3 / 4.0
    sd_tc = math.pi * TENSION_CONE.diameter**3 / 4.0
    assert np.all(cm_iso * sd_iso < cm_tc * sd_tc)


def test_scalar_and_array_paths_agree():
    aero = StaticAeroTable.from_file("isotensoid_static.csv")
    mach = np.linspace(0.2, 7.0, 101)  # includes both held ends
    cd, cl, cm = aero.arrays(mach)
    for i, m in enumerate(mach):
        state = aero(float(m))
        assert (state.cd, state.cl_alpha, state.cm_alpha) == (cd[i], cl[i], cm[i])


def test_constant_table():
    aero = StaticAeroTable.constant(1.6, -1.6, -0.15)
    for m in (0.1, 3.0, 50.0, 500.0):
        assert aero.scalars(m) == [1.6, -1.6, -0.15]


# --- large angles: modified Newtonian forebody (the `newtonian` static model) --------------------


def test_numerical_newtonian_matches_the_closed_forms_without_shadow():
    """Below alpha = half-angle (70 deg) no surface is shadowed and the closed forms of the
    physics notes are exact; the Gauss-Legendre / midpoint integral matches them to 1e-6."""
    alpha = np.radians([0.0, 5.0, 20.0, 45.0, 69.0])
    c_a, c_n, _ = newtonian_forebody(alpha, 1.84)
    for a, ca, cn in zip(alpha, c_a, c_n):
        ca_closed, cn_closed = newtonian_sphere_cone(1.84, 70.0, 0.5, float(a))
        assert ca == pytest.approx(ca_closed, abs=1e-6) and cn == pytest.approx(cn_closed, abs=1e-6)


def test_newtonian_moment_slope_is_the_physics_notes_value():
    """C_m_alpha about x_cg/d = 0.3 at Cp_max = 1.84: ~ -0.16 /rad (physics notes); the
    integral gives -0.1559, within the notes' two significant digits (5 %)."""
    a = 1e-4
    _, _, c_m = newtonian_forebody(np.array([a]), 1.84)
    assert c_m[0] / a == pytest.approx(-0.16, rel=0.05)


def test_large_alpha_table_is_the_formula_and_its_shapes_are_odd_and_even():
    table = read_table(data_path("aeroshell_large_alpha.csv"), require_provenance=True)
    alpha = np.radians(table.column("alpha_deg"))
    pick = np.arange(0, alpha.size, 60)  # every 15 deg
    c_a, c_n, c_m = newtonian_forebody(alpha[pick], 1.84)
    for name, values in (("ca", c_a), ("cn", c_n), ("cm", c_m)):
        np.testing.assert_allclose(table.column(name)[pick], values, atol=1e-6)  # 6 decimals written
    shape = StaticShape.aeroshell()
    for deg in (5.0, 40.0, 100.0):
        a = math.radians(deg)
        assert shape.moment(-a) == -shape.moment(a) and shape.lift_ratio(-a) == shape.lift_ratio(a)
    assert shape.moment(1e-3) == pytest.approx(1e-3, rel=1e-3)  # ~alpha for small alpha
    assert shape.lift_ratio(0.0) == 1.0
    assert shape.moment(math.radians(179.0)) == pytest.approx(0.0, abs=1e-6)  # forebody in shadow

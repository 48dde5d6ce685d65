"""Unit tests of core.damping: the composite aeroshell C_mq table and the four SIAD
parameterizations (cap, scale, Mach shift, alpha shift), as documented in core/damping.py.

Table statements come from the paper (Sec. II.G and III.C, Fig. 1/5) as summarised in
shared/notes/physics.md: stable above Mach 2.8; -0.46 at alpha = 0 just above 2.8; about
-0.4 at high Mach; +2.7 at alpha = 0 just below 2.8; "the instability becomes weaker as the
vehicle decelerates but extends over a larger angle-of-attack region". The paper quotes two
significant figures, so its numbers are checked to +-0.05 (half a unit of the last digit).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.damping import DampingParameterization, PitchDampingModel, interpolate_slice
from siad_sim_nodes.core.tables import GridTable
from siad_sim_nodes.core.vehicle import Vehicle
from siad_sim_nodes.errors import ConfigurationError

PAPER_DIGITS = 0.05


@pytest.fixture(scope="module")
def model():
    return PitchDampingModel()


def grid_values(model, mach):
    """The table row at a Mach number that is on the grid (no interpolation)."""
    i = int(np.argmin(np.abs(model.table.mach - mach)))
    assert model.table.mach[i] == pytest.approx(mach, abs=1e-9)
    return model.table.values[i]


# --- the table against the paper's statements ---------------------------------------------


def test_stable_at_every_alpha_from_mach_2_8_up(model):
    stable = model.table.values[model.table.mach >= 2.8]
    assert stable.size and np.all(stable < 0.0)
    # and between grid rows too
    for mach in np.linspace(2.8, 6.5, 75):
        assert np.all(model.aeroshell_slice(float(mach)) < 0.0)


def test_just_above_2_8_is_minus_0_46(model):
    assert model.aeroshell_slice(2.8)[0] == pytest.approx(-0.46, abs=PAPER_DIGITS)
    assert model.aeroshell_slice(2.81)[0] == pytest.approx(-0.46, abs=PAPER_DIGITS)


def test_high_mach_is_about_minus_0_4(model):
    """Paper Sec. III.C (Fig. 11): 'the high Mach number pitch-damping coefficient of -0.4'."""
    assert model.aeroshell_slice(6.5)[0] == pytest.approx(-0.4, abs=PAPER_DIGITS)
    assert model.aeroshell_slice(6.0)[0] == pytest.approx(-0.4, abs=PAPER_DIGITS)


def test_just_below_2_8_is_plus_2_7_at_zero_alpha(model):
    values = grid_values(model, 2.79)
    assert values[0] == pytest.approx(2.7, abs=PAPER_DIGITS)
    assert values.max() == values[0]  # the peak is at zero alpha


def unstable_band_edge(values, alpha):
    """Largest |alpha| (deg) with C_mq > 0."""
    positive = alpha[values > 0.0]
    return float(positive.max()) if positive.size else 0.0


def test_instability_weakens_and_widens_as_mach_falls_coarse(model):
    """Weakens: the peak at Mach 2.79 > 2.3 > 1.5 > 0.8; widens: the band edge grows."""
    alpha = model.alpha_grid_deg
    machs = [2.79, 2.3, 1.5, 0.8]
    peaks = [grid_values(model, m).max() for m in machs]
    edges = [unstable_band_edge(grid_values(model, m), alpha) for m in machs]
    assert all(a > b for a, b in zip(peaks, peaks[1:])), peaks
    assert all(a < b for a, b in zip(edges, edges[1:])), edges


def test_unstable_band_widens_monotonically_as_mach_falls(model):
    alpha = model.alpha_grid_deg
    rows = model.table.values[model.table.mach < 2.8][::-1]  # from 2.79 downwards
    edges = [unstable_band_edge(row, alpha) for row in rows]
    assert all(b >= a for a, b in zip(edges, edges[1:]))
    assert all(row.max() > 0.0 for row in rows)  # unstable somewhere at every Mach below 2.8


def test_peak_never_grows_as_mach_falls(model):
    rows = model.table.values[model.table.mach < 2.8][::-1]
    peaks = np.array([row.max() for row in rows])
    assert np.all(np.diff(peaks) <= 1e-12), peaks


def test_table_is_indexed_by_absolute_alpha(model):
    slice_ = model.aeroshell_slice(2.5)
    for a_deg in (0.0, 0.37, 4.2, 12.9):
        a = math.radians(a_deg)
        assert model.curve(slice_, a) == model.curve(slice_, -a)


# --- the four parameterizations -------------------------------------------------------------

MACHS = [0.6, 1.3, 2.0, 2.45, 2.79, 2.81, 3.5, 4.99, 6.0]


@pytest.mark.parametrize("cap", [-0.5, 0.18, 0.6, 1.5, 2.7])
def test_cap_truncates_at_cmq_max_only(model, cap):
    p = DampingParameterization(cmq_max=cap)
    for mach in MACHS:
        base, capped = model.aeroshell_slice(mach), model.siad_slice(mach, p)
        np.testing.assert_array_equal(capped, np.minimum(base, cap))
        below = base <= cap
        np.testing.assert_array_equal(capped[below], base[below])  # untouched below the cap


@pytest.mark.parametrize("scale", [0.0, 0.25, 0.5, 1.0, 2.0])
def test_scale_is_eq_16(model, scale):
    """(C_mq)_SIAD = lambda (C_mq)_MSL; lambda = 1 nominal, lambda = 0 neutral."""
    p = DampingParameterization(scale=scale)
    for mach in MACHS:
        np.testing.assert_allclose(
            model.siad_slice(mach, p), scale * model.aeroshell_slice(mach), rtol=1e-15, atol=0.0
        )
    if scale == 0.0:
        assert not np.any(model.siad_slice(2.5, p))


def test_scale_half_gives_the_papers_example(model):
    """Paper Fig. 11 text: 'the high Mach number pitch-damping coefficient of -0.4 is reduced to -0.2'."""
    value = model.siad_slice(6.5, DampingParameterization(scale=0.5))[0]
    assert value == pytest.approx(-0.2, abs=PAPER_DIGITS / 2)


@pytest.mark.parametrize("dmach", [0.25, 0.5, 1.0, 1.5])
def test_mach_shift_reads_the_table_at_mach_plus_shift(model, dmach):
    p = DampingParameterization(delta_mach=dmach)
    for mach in (0.6, 1.0, 1.7, 2.2, 3.0):
        np.testing.assert_array_equal(model.siad_slice(mach, p), model.aeroshell_slice(mach + dmach))
    # the onset of instability moves from 2.8 down to 2.8 - dmach
    assert np.all(model.siad_slice(2.8 - dmach + 0.005, p) < 0.0)
    assert model.siad_slice(2.8 - dmach - 0.011, p)[0] > 2.0


@pytest.mark.parametrize("dalpha", [0.5, 1.0, 2.5, 4.0])
def test_alpha_shift_moves_the_peak_and_reflects(model, dalpha):
    """C_mq,SIAD(M, a) = C_mq,MSL(M, ||a| - dalpha|): peak at |a| = dalpha, continuous, even."""
    p = DampingParameterization(delta_alpha_deg=dalpha)
    alpha = model.alpha_grid_deg
    for mach in (1.5, 2.45, 2.7, 2.79):
        base, shifted = model.aeroshell_slice(mach), model.siad_slice(mach, p)
        expected = np.interp(np.abs(alpha - dalpha), alpha, base)
        # linear interpolation on the same uniform grid; only rounding of the position differs
        np.testing.assert_allclose(shifted, expected, rtol=0, atol=1e-12)
        # the zero-alpha value now sits at |a| = dalpha (dalpha is on the 0.1 deg grid)
        at = int(round(dalpha / model.alpha_step_deg))
        assert shifted[at] == pytest.approx(base[0], abs=1e-12)
        # a small oscillation (|alpha| -> 0) now sees the weaker MSL value at |a| = dalpha
        assert shifted[0] == pytest.approx(np.interp(dalpha, alpha, base), abs=1e-12)
        assert shifted[0] <= base[0]
    # where the MSL peak is a sharp core (Mach 2.79: +2.7 over ~0.3 deg) the peak itself moves
    shifted = model.siad_slice(2.79, p)
    assert alpha[np.argmax(shifted)] == pytest.approx(dalpha, abs=model.alpha_step_deg / 2)


def test_composition_order_is_mach_alpha_scale_cap(model):
    p = DampingParameterization(cmq_max=0.9, scale=0.5, delta_mach=0.5, delta_alpha_deg=1.0)
    alpha = model.alpha_grid_deg
    for mach in (1.8, 2.2, 2.4):
        step1 = model.aeroshell_slice(mach + 0.5)  # 1. Mach shift
        step2 = np.interp(np.abs(alpha - 1.0), alpha, step1)  # 2. alpha shift
        step3 = 0.5 * step2  # 3. scale
        step4 = np.minimum(step3, 0.9)  # 4. cap
        np.testing.assert_allclose(model.siad_slice(mach, p), step4, rtol=0, atol=1e-12)


def test_scale_is_applied_before_the_cap(model):
    """At the +2.7 peak: min(0.5 * 2.7, 1.0) = 1.0; cap-then-scale would give 0.5."""
    p = DampingParameterization(cmq_max=1.0, scale=0.5)
    assert model.siad_slice(2.79, p)[0] == pytest.approx(1.0, abs=1e-15)


def test_vectorized_and_scalar_slices_agree(model):
    p = DampingParameterization(cmq_max=0.8, scale=0.7, delta_mach=0.3, delta_alpha_deg=1.5)
    mach = np.array([0.3, 0.5, 1.234, 2.79, 2.795, 2.8, 4.0, 6.5, 7.2])
    many = model.siad_slices(mach, p)
    shell = model.aeroshell_slices(mach)
    for i, m in enumerate(mach):
        np.testing.assert_allclose(many[i], model.siad_slice(float(m), p), rtol=0, atol=1e-14)
        np.testing.assert_allclose(shell[i], model.aeroshell_slice(float(m)), rtol=0, atol=1e-14)


def test_mach_outside_the_table_holds_the_end_rows(model):
    np.testing.assert_array_equal(model.aeroshell_slice(0.1), model.table.values[0])
    np.testing.assert_array_equal(model.aeroshell_slice(9.0), model.table.values[-1])


def test_parameterizations_apply_to_the_siad_phase_only():
    """Before inflation (f = 0) and for the aeroshell alone the parameters change nothing."""
    p = DampingParameterization(cmq_max=0.18, scale=0.3, delta_mach=1.0, delta_alpha_deg=2.0)
    nominal_iso, param_iso = Vehicle("iso"), Vehicle("iso", damping=p)
    nominal_none, param_none = Vehicle(None), Vehicle(None, damping=p)
    for mach in (2.0, 2.5, 3.0, 5.5):
        np.testing.assert_array_equal(
            param_iso.aero_state(mach, 0.0).cmq_slice, nominal_iso.aero_state(mach, 0.0).cmq_slice
        )
        for f in (0.0, 0.5, 1.0):
            np.testing.assert_array_equal(
                param_none.aero_state(mach, f).cmq_slice, nominal_none.aero_state(mach, f).cmq_slice
            )
        # fully inflated: the parameterized SIAD slice (to the rounding of the blend
        # cmq + f (s - cmq) at f = 1, a few 1e-17)
        np.testing.assert_allclose(
            param_iso.aero_state(mach, 1.0).cmq_slice,
            param_iso.damping.siad_slice(mach, p),
            rtol=0,
            atol=1e-15,
        )
    mach = np.array([2.0, 2.5, 3.0])
    np.testing.assert_array_equal(
        param_none.aero_arrays(mach, np.ones(3)).cmq_slice,
        nominal_none.aero_arrays(mach, np.ones(3)).cmq_slice,
    )


# --- parameter checking and helpers ----------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"cmq_max": math.nan}, "cmq_max"),
        ({"cmq_max": math.inf}, "cmq_max"),
        ({"scale": -0.1}, "scale"),
        ({"scale": 10.5}, "scale"),
        ({"delta_mach": 3.5}, "delta_mach"),
        ({"delta_mach": math.nan}, "delta_mach"),
        ({"delta_alpha_deg": -1.0}, "delta_alpha_deg"),
        ({"delta_alpha_deg": 25.0}, "delta_alpha_deg"),
    ],
)
def test_out_of_range_parameters_name_the_field(kwargs, name):
    with pytest.raises(ConfigurationError, match=f"damping.{name}=.*accepted is"):
        DampingParameterization(**kwargs)


def test_is_nominal():
    assert DampingParameterization().is_nominal
    for kw in ({"cmq_max": 2.7}, {"scale": 0.9}, {"delta_mach": 0.1}, {"delta_alpha_deg": 0.1}):
        assert not DampingParameterization(**kw).is_nominal


def test_curve_interpolates_in_abs_alpha_and_holds_the_end():
    model = PitchDampingModel(
        GridTable(
            "t",
            np.array([0.0, 10.0]),
            np.array([0.0, 1.0, 2.0]),
            np.array([[1.0, 3.0, 2.0], [1.0, 3.0, 2.0]]),
            {},
        )
    )
    s = model.aeroshell_slice(5.0)
    assert model.curve(s, math.radians(0.5)) == pytest.approx(2.0, abs=1e-12)
    assert model.curve(s, -math.radians(1.5)) == pytest.approx(2.5, abs=1e-12)
    assert model.curve(s, math.radians(40.0)) == 2.0
    assert interpolate_slice([1.0, 3.0], 0.25) == pytest.approx(1.5)
    assert interpolate_slice([1.0, 3.0], 7.0) == 3.0


def test_alpha_grid_must_start_at_zero_and_be_uniform():
    with pytest.raises(ConfigurationError, match="uniformly spaced"):
        PitchDampingModel(
            GridTable("t", np.array([0.0, 1.0]), np.array([0.0, 1.0, 3.0]), np.zeros((2, 3)), {})
        )
    with pytest.raises(ConfigurationError, match="start at 0"):
        PitchDampingModel(GridTable("t", np.array([0.0, 1.0]), np.array([1.0, 2.0]), np.zeros((2, 2)), {}))


def test_constant_model():
    model = PitchDampingModel.constant(-0.3)
    for mach in (0.1, 5.0, 99.0):
        assert np.all(model.aeroshell_slice(mach) == -0.3)

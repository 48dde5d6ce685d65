"""Unit tests of core.pitch and core.rk45: the pitch equation (paper Eqs. 4-9) integrated by
scipy's RK45 (reference path) and by the lean DormandPrince2 (step-by-step path).

Reference solution: the constant-coefficient damped oscillator
alpha'' + B alpha' + C alpha = 0 (paper Eq. 15 with B = 2 zeta w_n, C = w_n^2), whose exact
solution is e^(-zeta w_n t) (a0 cos w_d t + (r0 + zeta w_n a0) / w_d sin w_d t).

Tolerances follow scipy's own ODE tests (scipy/integrate/_ivp/tests/test_ivp.py,
compute_error and `assert np.all(e < 5)`): the error is measured in units of the requested
tolerance, e = |y - y_true| / (atol + rtol |y_scale|), and must stay below 5. For an
oscillator y_true passes through zero, where a pointwise relative error is meaningless,
so |y_scale| is the local amplitude (the exact envelope a0 e^(-zeta w_n t), times w_d for the
rate). RK45 controls the local error per step; the global error of an oscillator grows about
linearly with the number of cycles (measured: e ~ 0.8 per cycle at rtol = 1e-6), so the spans
below are 3 cycles, where e ~ 2.5.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from siad_sim_nodes.core.pitch import (
    ATOL,
    DEG,
    RTOL,
    PitchNodes,
    PitchSegmentIntegrator,
    PitchTerms,
    harmonic_envelope,
    integrate_pitch,
    pitch_terms,
)
from siad_sim_nodes.core.rk45 import DormandPrince2, StepFailure
from siad_sim_nodes.core.vehicle import Vehicle
from siad_sim_nodes.errors import IntegrationError

W0 = 2 * math.pi * 1.5  # rad/s, 1.5 Hz: the nominal SIAD pitch frequency is of this order
DT = 0.01  # s, node spacing of the simulator
SCIPY_BOUND = 5.0  # scipy test_ivp: e < 5


class Oscillator:
    """alpha'' + 2 zeta w0 alpha' + w0^2 alpha = 0 expressed as constant PitchNodes.

    B = -(heave + damping * C_mq): the damping sum is split over the heave term and a constant
    C_mq slice so that both paths of the right-hand side are exercised.
    """

    def __init__(self, zeta, span, w0=W0):
        self.zeta, self.w0 = zeta, w0
        b = 2 * zeta * w0
        self.heave, self.damping = -0.3 * b, 2.0
        self.cmq = (-b - self.heave) / self.damping
        n = int(round(span / DT)) + 1
        self.nodes = PitchNodes(
            0.0, DT, [self.heave] * n, [self.damping] * n, [w0**2] * n, np.full((n, 4), self.cmq), 10.0
        )
        self.terms = PitchTerms(self.heave, self.damping, w0**2)

    def exact(self, t, a0, r0):
        s, wd = self.zeta * self.w0, self.w0 * math.sqrt(1 - self.zeta**2)
        t = np.asarray(t, dtype=float)
        e = np.exp(-s * t)
        a = e * (a0 * np.cos(wd * t) + (r0 + s * a0) / wd * np.sin(wd * t))
        r = e * ((r0 + s * a0) * np.cos(wd * t) - a0 * wd * np.sin(wd * t)) - s * a
        return a, r

    def scaled_error(self, t, alpha, rate, a0):
        """scipy-style error in units of the tolerance (module docstring), max over both states."""
        a_true, r_true = self.exact(t, a0, 0.0)
        envelope = abs(a0) * np.exp(-self.zeta * self.w0 * np.asarray(t))
        ea = np.abs(alpha - a_true) / (ATOL + RTOL * envelope)
        er = np.abs(rate - r_true) / (ATOL + RTOL * envelope * self.w0)
        return float(max(ea.max(), er.max()))


def segment_solve(osc, a0, r0, threshold_deg=89.0):
    seg = PitchSegmentIntegrator(10.0, threshold_deg)
    a, r, alphas, rates, crossing = a0, r0, [a0], [r0], None
    for k in range(osc.nodes.count - 1):
        a, r, c = seg.advance(
            k * DT, (k + 1) * DT, a, r, osc.terms, osc.nodes.cmq[0], osc.terms, osc.nodes.cmq[0]
        )
        alphas.append(a)
        rates.append(r)
        if c is not None and crossing is None:
            crossing = c
    return np.array(alphas), np.array(rates), crossing


THREE_CYCLES = 3 / 1.5  # s


@pytest.mark.parametrize("zeta", [0.05, 0.0, -0.05], ids=["damped", "neutral", "growing"])
def test_reference_rk45_matches_the_damped_oscillator(zeta):
    osc = Oscillator(zeta, THREE_CYCLES)
    a0 = 2.0 * DEG
    sol = integrate_pitch(osc.nodes, a0, 0.0, threshold_deg=89.0)
    np.testing.assert_allclose(sol.time, DT * np.arange(osc.nodes.count), rtol=0, atol=1e-12)
    assert osc.scaled_error(sol.time, sol.alpha, sol.alpha_dot, a0) < SCIPY_BOUND


@pytest.mark.parametrize("zeta", [0.05, 0.0, -0.05], ids=["damped", "neutral", "growing"])
def test_segment_integrator_matches_the_damped_oscillator(zeta):
    """The step-by-step path lands on every 10 ms node, so it takes shorter steps than the
    reference and its error is smaller still (measured e ~ 0.08); scipy's bound applies."""
    osc = Oscillator(zeta, THREE_CYCLES)
    a0 = 2.0 * DEG
    alpha, rate, _ = segment_solve(osc, a0, 0.0)
    t = DT * np.arange(osc.nodes.count)
    assert osc.scaled_error(t, alpha, rate, a0) < SCIPY_BOUND


def test_lean_dormand_prince_is_scipys_rk45_step_for_step():
    """Over one interval DormandPrince2 makes the same steps as solve_ivp's RK45 (same tableau,
    initial step, error norm and step factors): same number of evaluations, and results equal
    to rounding. Bound: 1e-12 of the amplitude, ~10^4 ulp, far below the 1e-6 tolerance
    and far above the observed ~1e-14."""
    osc = Oscillator(-0.05, 4.0)
    a0 = 2.0 * DEG
    ref = solve_ivp(osc.nodes.right_hand_side(), (0.0, 4.0), [a0, 0.0], method="RK45", rtol=RTOL, atol=ATOL)
    lean = DormandPrince2(RTOL, ATOL)
    y0, y1, _ = lean.advance(osc.nodes.scalar_right_hand_side(), 0.0, 4.0, a0, 0.0)
    assert lean.evaluations == ref.nfev
    amplitude = a0 * math.exp(0.05 * W0 * 4.0)
    assert abs(y0 - ref.y[0, -1]) < 1e-12 * amplitude
    assert abs(y1 - ref.y[1, -1]) < 1e-12 * amplitude * W0


def varying_problem(cmq_grid):
    """3 s, frequency rising from 1.5 to 1.95 Hz (~5 cycles), damping weight 1 -> 2.5, C_mq on
    a 0.1 deg grid; returns (nodes, node times, terms per node)."""
    n = 301
    t = DT * np.arange(n)
    stiffness = list((W0 * (1 + 0.1 * t)) ** 2)
    heave, damping = [0.2] * n, list(1.0 + 0.5 * t)
    cmq = np.tile(np.asarray(cmq_grid, dtype=float), (n, 1))
    nodes = PitchNodes(0.0, DT, heave, damping, stiffness, cmq, 0.1)
    terms = [PitchTerms(heave[k], damping[k], stiffness[k]) for k in range(n)]
    return nodes, t, terms


def both_paths(nodes, t, terms, a0):
    ref = integrate_pitch(nodes, a0, 0.0, threshold_deg=89.0)
    tight = integrate_pitch(nodes, a0, 0.0, threshold_deg=89.0, rtol=1e-12, atol=1e-20)
    seg = PitchSegmentIntegrator(0.1, 89.0)
    a, r, out = a0, 0.0, [a0]
    for k in range(t.size - 1):
        a, r, _ = seg.advance(t[k], t[k + 1], a, r, terms[k], nodes.cmq[k], terms[k + 1], nodes.cmq[k + 1])
        out.append(a)
    amplitude = np.max(np.abs(tight.alpha))

    def scaled(x):
        return float(np.max(np.abs(x - tight.alpha)) / (RTOL * amplitude))

    return scaled(ref.alpha), scaled(np.array(out))


def test_both_paths_on_a_smooth_time_varying_problem():
    """Coefficients vary linearly in time between nodes, C_mq constant. Against an rtol = 1e-12
    solution, in units of rtol x amplitude: measured 4.2 (reference; ~5 cycles, so scipy's 5
    for 3 cycles scaled by the cycle count: bound 10) and 0.14 (segment path, bound 5)."""
    nodes, t, terms = varying_problem(np.full(31, 0.15))
    ref, seg = both_paths(nodes, t, terms, 1.0 * DEG)
    assert ref < 2 * SCIPY_BOUND
    assert seg < SCIPY_BOUND


def test_both_paths_with_an_alpha_dependent_cmq():
    """C_mq(|alpha|) with a slope at alpha = 0 (as the table's first 0.1 deg cell has) makes the
    right-hand side kink at every zero crossing of alpha; RK45's embedded error estimate does
    not see the kink, so the global error rises above the smooth case. Measured against an
    rtol = 1e-12 solution: 145 rtol x amplitude for the reference path, 22 for the segment
    path (which also lands on every node). Bounds: 300 and 50 (2x margin). This is the
    mechanism behind the ~1e-4 deg differences between run_case and the stepper
    (test_core_stepper.py)."""
    nodes, t, terms = varying_problem(np.linspace(0.0, 0.3, 31))
    ref, seg = both_paths(nodes, t, terms, 1.0 * DEG)
    assert ref < 300.0
    assert seg < 50.0


def exact_first_crossing(osc, a0, threshold):
    """First t with |alpha(t)| = threshold: bracket on a fine grid, then brentq."""
    t = np.linspace(0.0, osc.nodes.t_end, 200_001)
    a, _ = osc.exact(t, a0, 0.0)
    i = int(np.argmax(np.abs(a) >= threshold))
    assert i > 0
    sign = math.copysign(1.0, a[i])
    return brentq(lambda x: sign * osc.exact(x, a0, 0.0)[0] - threshold, t[i - 1], t[i], xtol=1e-14)


@pytest.mark.parametrize("threshold_deg,a0_deg", [(5.0, 2.0), (5.0, -2.0), (10.0, 2.0)])
def test_first_crossing_is_located_accurately(threshold_deg, a0_deg):
    """Both paths find the first |alpha| = threshold crossing of a growing oscillation (either
    sign). Accuracy, in scipy's units: the exact |alpha| at the reported time differs from the
    threshold by less than 5 (atol + rtol threshold), i.e. the event error is no larger than
    the solution error; the time error is then <= that over |alpha'| (~1e-6 s here)."""
    osc = Oscillator(-0.08, 4.0)
    a0, threshold = a0_deg * DEG, threshold_deg * DEG
    t_star = exact_first_crossing(osc, a0, threshold)
    ref = integrate_pitch(osc.nodes, a0, 0.0, threshold_deg=threshold_deg, sample=False)
    _, _, seg = segment_solve(osc, a0, 0.0, threshold_deg)
    bound = SCIPY_BOUND * (ATOL + RTOL * threshold)
    for t_found in (ref.crossing_time, seg):
        assert t_found is not None
        assert abs(abs(osc.exact(t_found, a0, 0.0)[0]) - threshold) < bound
        _, rate = osc.exact(t_star, a0, 0.0)
        assert abs(t_found - t_star) < 2 * bound / abs(rate)


def test_no_crossing():
    osc = Oscillator(0.05, 1.0)
    assert integrate_pitch(osc.nodes, 2.0 * DEG, 0.0, threshold_deg=10.0).crossing_time is None


def test_crossing_at_the_start_when_alpha0_is_beyond_the_threshold():
    osc = Oscillator(0.05, 1.0)
    sol = integrate_pitch(osc.nodes, 12.0 * DEG, 0.0, threshold_deg=10.0)
    assert sol.crossing_time == 0.0


def test_unsampled_run_returns_the_end_state_only():
    osc = Oscillator(0.05, 1.0)
    full = integrate_pitch(osc.nodes, 2.0 * DEG, 0.0)
    end = integrate_pitch(osc.nodes, 2.0 * DEG, 0.0, sample=False)
    assert end.time.tolist() == [pytest.approx(1.0)]
    # same solver, same steps: the same end state
    assert end.alpha[0] == pytest.approx(full.alpha[-1], rel=1e-12, abs=1e-18)


def test_right_hand_side_interpolates_in_time_and_alpha_by_hand():
    """Two nodes 0.01 s apart, C_mq grid [0, 1, 3] at |alpha| = 0, 0.5, 1 deg on node 0 and
    [0, 2, 4] on node 1. At t = 0.0025 (w = 0.25) and |alpha| = 0.75 deg (u = 0.5):
    C_mq = 0.75 * 2 + 0.25 * 3 = 2.25; heave 0.1 -> 0.5: 0.2; damping 1 -> 3: 1.5;
    stiffness 100 -> 200: 125."""
    nodes = PitchNodes(
        0.0, 0.01, [0.1, 0.5], [1.0, 3.0], [100.0, 200.0], np.array([[0.0, 1.0, 3.0], [0.0, 2.0, 4.0]]), 0.5
    )
    alpha, rate = -0.75 * DEG, 0.3
    da, dr = nodes.scalar_right_hand_side()(0.0025, alpha, rate)
    assert da == rate
    assert dr == pytest.approx((0.2 + 1.5 * 2.25) * rate - 125.0 * alpha, rel=1e-13)
    # beyond the alpha grid the end column is held: C_mq = 3.25 at w = 0.25
    da, dr = nodes.scalar_right_hand_side()(0.0025, 5 * DEG, rate)
    assert dr == pytest.approx((0.2 + 1.5 * 3.25) * rate - 125.0 * 5 * DEG, rel=1e-13)
    # the solve_ivp form gives the same numbers
    assert nodes.right_hand_side()(0.0025, [alpha, rate]) == nodes.scalar_right_hand_side()(
        0.0025, alpha, rate
    )


def test_pitch_terms_are_eq_6():
    """B = -(rho V S / 2m)(-C_L_alpha + m d^2 / (2 Iyy) C_mq) = -(heave + damping C_mq) and
    C = -(rho V^2 S d / 2 Iyy) C_m_alpha, for the inflated isotensoid at Mach 3."""
    aero = Vehicle("iso").aero_state(3.0, 1.0)
    rho, v = 0.004, 800.0
    terms = pitch_terms(rho, v, aero)
    s, d, m, iyy = aero.reference_area, aero.reference_diameter, aero.mass, aero.iyy
    cmq = 0.37
    b_eq6 = -(rho * v * s / (2 * m)) * (-aero.cl_alpha + m * d * d / (2 * iyy) * cmq)
    assert -(terms.heave + terms.damping * cmq) == pytest.approx(b_eq6, rel=1e-14)
    assert terms.stiffness == pytest.approx(-(rho * v * v * s * d / (2 * iyy)) * aero.cm_alpha, rel=1e-14)
    assert terms.stiffness > 0 and terms.heave > 0  # stable static moment; lift slope < 0


def test_harmonic_envelope_is_the_amplitude_of_an_undamped_oscillation():
    osc = Oscillator(0.0, 2.0)
    sol = integrate_pitch(osc.nodes, 3.0 * DEG, 0.0)
    env = harmonic_envelope(sol.alpha, sol.alpha_dot, np.full(sol.alpha.size, W0**2))
    # invariant of the exact solution; the integrator's error is < 5 rtol (as above)
    np.testing.assert_allclose(env, 3.0 * DEG, rtol=SCIPY_BOUND * RTOL)
    assert harmonic_envelope(0.1, 0.2, 4.0) == pytest.approx(math.sqrt(0.01 + 0.04 / 4.0))
    assert harmonic_envelope(-0.1, 5.0, 0.0) == 0.1  # no restoring moment: |alpha|
    np.testing.assert_array_equal(
        harmonic_envelope(np.array([-0.1]), np.array([1.0]), np.array([-1.0])), [0.1]
    )


def test_non_finite_coefficients_raise_integration_error():
    n = 11
    nodes = PitchNodes(0.0, DT, [math.nan] * n, [1.0] * n, [1.0] * n, np.zeros((n, 2)), 10.0)
    with pytest.raises(IntegrationError, match="pitch integration failed"):
        integrate_pitch(nodes, 0.01, 0.0)


def test_segment_integrator_raises_integration_error_on_nan():
    seg = PitchSegmentIntegrator(10.0)
    bad = PitchTerms(math.nan, 1.0, 1.0)
    with pytest.raises(IntegrationError, match="pitch integration failed"):
        seg.advance(0.0, DT, 0.01, 0.0, bad, np.zeros(2), bad, np.zeros(2))


def test_step_failure_is_an_arithmetic_error():
    assert issubclass(StepFailure, ArithmeticError)


# --- crossings and peaks inside a step (core.pitch and core.rk45 module docstrings) -----------


def exact_peaks(osc, a0, span):
    """Times and values of the extrema of the exact solution: alpha' = 0, by brentq between
    sign changes of alpha' on a fine grid."""
    t = np.linspace(0.0, span, 400_001)
    _, r = osc.exact(t, a0, 0.0)
    idx = np.nonzero(np.sign(r[1:]) != np.sign(r[:-1]))[0]
    times = [brentq(lambda x: osc.exact(x, a0, 0.0)[1], t[i], t[i + 1], xtol=1e-14) for i in idx if i > 0]
    return np.array(times), osc.exact(np.array(times), a0, 0.0)[0]


@pytest.mark.parametrize("margin", [1e-5, 1e-4])
def test_a_peak_that_barely_reaches_the_threshold_is_a_crossing(margin):
    """The threshold sits just below the 4th peak: |alpha| stays above it for ~1-3 ms, far
    shorter than a solver step (~30 ms), so neither step end sees it. Both integrators must
    report the crossing on the rise to that peak (not half a cycle later at the next one).
    Accuracy as test_first_crossing_is_located_accurately (5 x the solution tolerance)."""
    osc = Oscillator(-0.08, 3.0)
    a0 = 2.0 * DEG
    peak_t, peak_a = exact_peaks(osc, a0, 3.0)
    k = 3
    threshold = abs(peak_a[k]) * (1.0 - margin)
    sign = math.copysign(1.0, peak_a[k])
    t_star = brentq(
        lambda x: sign * osc.exact(x, a0, 0.0)[0] - threshold, peak_t[k - 1], peak_t[k], xtol=1e-14
    )
    ref = integrate_pitch(osc.nodes, a0, 0.0, threshold_deg=threshold / DEG, sample=False)
    _, _, seg = segment_solve(osc, a0, 0.0, threshold / DEG)
    bound = SCIPY_BOUND * (ATOL + RTOL * threshold)
    _, rate = osc.exact(t_star, a0, 0.0)
    for t_found in (ref.crossing_time, seg):
        assert t_found is not None and peak_t[k - 1] < t_found < peak_t[k] + 1e-9
        # within the error of the solution in |alpha|, converted to time by the slope there
        # (small this close to the peak: ~1e-4 s)
        assert abs(abs(osc.exact(t_found, a0, 0.0)[0]) - threshold) < 2 * bound
        assert abs(t_found - t_star) < 2 * bound / abs(rate)


def test_a_peak_just_below_the_threshold_is_not_a_crossing():
    """The sawtooth of the instantaneous figure of merit: 1e-4 above the 4th peak, the first
    crossing is on the rise to the 5th, half a cycle (~1/3 s) later."""
    osc = Oscillator(-0.08, 3.0)
    a0 = 2.0 * DEG
    peak_t, peak_a = exact_peaks(osc, a0, 3.0)
    threshold = abs(peak_a[3]) * (1.0 + 1e-4)
    ref = integrate_pitch(osc.nodes, a0, 0.0, threshold_deg=threshold / DEG, sample=False)
    assert peak_t[3] < ref.crossing_time < peak_t[4]


def test_both_integrators_report_the_exact_peaks_and_the_envelope_crossing():
    """Every extremum of alpha is found (alpha-dot events on the dense output) to the solver's
    accuracy (5 x tolerance in alpha; 1e-6 s in time, alpha' being ~0 there makes the time the
    ill-conditioned one); the envelope crossing is the log-linear one through those peaks."""
    from siad_sim_nodes.core.metrics import EnvelopeCrossing

    osc = Oscillator(-0.08, 3.0)
    a0 = 2.0 * DEG
    peak_t, peak_a = exact_peaks(osc, a0, 3.0)
    threshold_deg = 7.0
    ref = integrate_pitch(osc.nodes, a0, 0.0, threshold_deg=threshold_deg)
    seg = PitchSegmentIntegrator(10.0, threshold_deg)
    a, r, found = a0, 0.0, []
    for k in range(osc.nodes.count - 1):
        a, r, _ = seg.advance(
            k * DT, (k + 1) * DT, a, r, osc.terms, osc.nodes.cmq[0], osc.terms, osc.nodes.cmq[0]
        )
        found += seg.peaks
    inner = ref.peak_time > 1e-9  # scipy reports the start (alpha' = 0) as an event too
    for times, values in ((ref.peak_time[inner], ref.peak_alpha[inner]), tuple(np.array(found).T)):
        assert len(times) == len(peak_t)
        np.testing.assert_allclose(times, peak_t, atol=1e-4)
        np.testing.assert_allclose(
            values, peak_a, rtol=0, atol=SCIPY_BOUND * (ATOL + RTOL * np.abs(peak_a).max())
        )
    exact = EnvelopeCrossing(threshold_deg * DEG, 0.0, a0)
    for tp, ap in zip(peak_t, peak_a):
        exact.add_peak(tp, ap)
    assert ref.envelope_crossing_time == pytest.approx(exact.time, abs=1e-4)
    assert seg.envelope_crossing_time == pytest.approx(exact.time, abs=1e-4)

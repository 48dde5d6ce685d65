"""Cauchy-Euler validation (paper Sec. III.A, Eqs. 10-14; core/validation.py).

The simulator's own integrators (Euler trajectory + RK45 pitch) against Schoenenberger's
analytic solution alpha = A t^mu cos(nu ln t + delta) with the exact nu = sqrt(b0 - mu^2)
(shared/notes/physics.md). Acceptance: max |alpha_numeric - alpha_analytic| < 0.01 deg
(the brief), for the issue's ballistic-range shot and for other physically reasonable shots.

Error budget (measured and explained): the RK45 pitch error is ~1e-6 relative; the error
that shows is explicit Euler's O(dt) velocity error, which becomes a phase error. For
V' = -k V^2 the Euler relative velocity error is eps(t) = (dt / t) ln(t / t0) (t the
analytic time of Eq. 10), so the accumulated phase error is
phi(t) = nu dt / t0 [1 - (1 + ln(t/t0)) t0 / t], and the largest alpha error is about
max_t phi(t) A t^mu. test_error_is_eulers_phase_error checks that model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.core.validation import BallisticRangeProblem, default_step, solve_numerically
from siad_sim_nodes.errors import ConfigurationError

TOLERANCE_DEG = 0.01  # brief / paper Fig. 6 ("recreate the analytic solution nearly perfectly")

# The issue's shot (a small ballistic-range model at sea-level density).
ISSUE = dict(
    mass=0.08,
    iyy=1.0e-5,
    diameter=0.05,
    density=1.2,
    ca=1.6,
    cm_alpha=-0.15,
    v0=850.0,
    v1=425.0,
    alpha0_deg=5.0,
)

# Other shots, each physically reasonable; measured max error in the comment.
OTHER_SHOTS = {
    # 0.5 kg, 10 cm model at half sea-level density, stable damping, 9.6 cycles: 2.4e-3 deg
    "heavier-model": dict(
        mass=0.5,
        iyy=2e-4,
        diameter=0.1,
        density=0.6,
        ca=1.5,
        cm_alpha=-0.2,
        cmq=-0.3,
        v0=1200.0,
        v1=500.0,
        alpha0_deg=3.0,
    ),
    # dynamically unstable (C_mq = +0.4, mu = 2.3), amplitude grows 2.5x in 3 cycles: 2.9e-4 deg
    "unstable": dict(
        mass=0.2,
        iyy=4e-5,
        diameter=0.06,
        density=1.0,
        ca=1.4,
        cm_alpha=-0.1,
        cmq=0.4,
        v0=900.0,
        v1=600.0,
        alpha0_deg=2.0,
    ),
    # full-scale aeroshell of Table 2 at Mars density, 11.5 cycles: 1.3e-3 deg
    "full-scale-mars": dict(
        mass=3500.0,
        iyy=3800.0,
        diameter=4.7,
        density=0.01,
        ca=1.6,
        cm_alpha=-0.16,
        cmq=-0.4,
        v0=1400.0,
        v1=700.0,
        alpha0_deg=2.0,
    ),
    # low-density range, strongly damped (mu = -1.3), 18.6 cycles, 8 deg start: 5.3e-3 deg
    "low-density-many-cycles": dict(
        mass=1.2,
        iyy=1.5e-3,
        diameter=0.15,
        density=0.05,
        ca=1.55,
        cm_alpha=-0.12,
        cmq=-0.8,
        v0=1000.0,
        v1=400.0,
        alpha0_deg=8.0,
    ),
    # stiff static moment (C_m_alpha = -0.25), 7.2 cycles over a 1.5:1 speed range: 5.3e-4 deg
    "stiff": dict(
        mass=0.3,
        iyy=3e-5,
        diameter=0.05,
        density=1.2,
        ca=1.6,
        cm_alpha=-0.25,
        cmq=-0.2,
        v0=1500.0,
        v1=1000.0,
        alpha0_deg=3.0,
    ),
    # strongly unstable (C_mq = +1.0, mu = 4.1): 1.5e-4 deg
    "strongly-unstable": dict(ISSUE, cmq=1.0, v1=600.0, alpha0_deg=1.0),
}

# 70 cycles over a 5:1 speed range: Euler's phase error at the default step is 0.24 deg.
LONG_SHOT = dict(
    mass=0.05,
    iyy=2e-6,
    diameter=0.03,
    density=0.3,
    ca=1.2,
    cm_alpha=-0.3,
    cmq=-0.1,
    v0=2000.0,
    v1=400.0,
    alpha0_deg=4.0,
)


@pytest.mark.parametrize("cmq", [-0.5, 0.0, 0.2])
def test_issue_shot_matches_the_analytic_solution(cmq):
    problem = BallisticRangeProblem(cmq=cmq, **ISSUE)
    result = solve_numerically(problem)
    assert result.max_abs_error_deg < TOLERANCE_DEG
    assert result.cycles == pytest.approx(4.40, abs=0.01)  # nu ln 2 / 2 pi, nu ~ 39.9
    assert result.alpha_numeric_deg[0] == pytest.approx(5.0, abs=1e-12)
    assert result.time.size == result.alpha_analytic_deg.size == result.alpha_numeric_deg.size


@pytest.mark.parametrize("name", sorted(OTHER_SHOTS))
def test_other_shots_match_the_analytic_solution(name):
    result = solve_numerically(BallisticRangeProblem(**OTHER_SHOTS[name]))
    assert result.max_abs_error_deg < TOLERANCE_DEG
    assert result.cycles > 2.0


def alpha_with_nu(problem, t_since_start, nu):
    t0 = problem.analytic_time(problem.v0)
    t = t0 + np.asarray(t_since_start)
    return np.degrees(math.radians(problem.alpha0_deg) * (t / t0) ** problem.mu * np.cos(nu * np.log(t / t0)))


@pytest.mark.parametrize(
    "shot",
    [dict(ISSUE, cmq=0.2), OTHER_SHOTS["unstable"], OTHER_SHOTS["strongly-unstable"]],
    ids=["issue-cmq+0.2", "unstable", "strongly-unstable"],
)
def test_papers_eq14_without_mu_squared_would_not_match(shot):
    """Eq. 14 writes nu = sqrt(b0); with |mu| of 1.6-4 the missing mu^2 shifts the frequency
    enough that the numerical solution misses that curve by more than 5x the tolerance,
    while it matches the exact nu = sqrt(b0 - mu^2) within it."""
    problem = BallisticRangeProblem(**shot)
    result = solve_numerically(problem)
    paper = alpha_with_nu(problem, result.time, problem.nu_paper)
    exact = alpha_with_nu(problem, result.time, problem.nu)
    np.testing.assert_allclose(exact, result.alpha_analytic_deg, rtol=0, atol=1e-12)
    assert result.max_abs_error_deg < TOLERANCE_DEG
    assert np.max(np.abs(result.alpha_numeric_deg - paper)) > 5 * TOLERANCE_DEG


def cauchy_euler_residual(problem, nu, t):
    """|t^2 a'' + a1 t a' + b0 a| / |b0 a|max for a = t^mu cos(nu ln t), derivatives in closed
    form: with L = ln t, a' = t^(mu-1) (mu c - nu s), a'' = t^(mu-2) ((mu(mu-1) - nu^2) c
    - nu (2 mu - 1) s)."""
    mu = problem.mu
    a1 = -(1.0 + problem.mass * problem.diameter**2 * problem.cmq / (2 * problem.iyy * problem.ca))
    c, s = np.cos(nu * np.log(t)), np.sin(nu * np.log(t))
    a = t**mu * c
    da = t ** (mu - 1) * (mu * c - nu * s)
    dda = t ** (mu - 2) * ((mu * (mu - 1) - nu**2) * c - nu * (2 * mu - 1) * s)
    residual = t**2 * dda + a1 * t * da + problem.b0 * a
    return float(np.max(np.abs(residual)) / np.max(np.abs(problem.b0 * a)))


def test_only_the_exact_nu_solves_eq_11():
    """Independent of any integrator: Eq. 12 with nu = sqrt(b0 - mu^2) solves Eq. 11 to rounding;
    with the paper's nu = sqrt(b0) it leaves a residual of order mu^2 / b0."""
    problem = BallisticRangeProblem(cmq=0.2, **ISSUE)
    t = np.linspace(problem.analytic_time(850.0), problem.analytic_time(425.0), 1001)
    assert cauchy_euler_residual(problem, problem.nu, t) < 1e-12
    assert cauchy_euler_residual(problem, problem.nu_paper, t) > 0.5 * problem.mu**2 / problem.b0
    assert problem.b0 > problem.mu**2  # oscillatory


@pytest.mark.parametrize(
    "shot",
    [
        pytest.param(dict(ISSUE, cmq=0.0), id="issue-cmq0"),
        pytest.param(OTHER_SHOTS["heavier-model"], id="heavier-model"),
        pytest.param(OTHER_SHOTS["full-scale-mars"], id="full-scale-mars"),
        pytest.param(LONG_SHOT, id="long-shot", marks=pytest.mark.slow),  # 15-17 s
    ],
)
def test_error_is_eulers_phase_error(shot):
    """Measured error / predicted (module docstring) is 0.92-0.99 on these shots: the
    prediction is the envelope of the phase error, so the ratio lies in (0.7, 1.1]."""
    problem = BallisticRangeProblem(**shot)
    result = solve_numerically(problem)
    t0, t1 = problem.analytic_time(problem.v0), problem.analytic_time(problem.v1)
    t = np.linspace(t0, t1, 20001)
    phi = problem.nu * result.dt / t0 * (1.0 - (1.0 + np.log(t / t0)) * t0 / t)
    predicted = float(np.max(phi * problem.alpha0_deg * (t / t0) ** problem.mu))
    assert 0.7 < result.max_abs_error_deg / predicted <= 1.1


def test_error_halves_with_the_step():
    """First order: halving dt halves the error (ratio 2 within 5 %)."""
    problem = BallisticRangeProblem(cmq=0.0, **ISSUE)
    dt = default_step(problem)
    coarse = solve_numerically(problem, dt).max_abs_error_deg
    fine = solve_numerically(problem, dt / 2).max_abs_error_deg
    assert coarse / fine == pytest.approx(2.0, rel=0.05)


@pytest.mark.slow  # 15-37 s
def test_long_shot_within_tolerance_at_the_default_step():
    assert solve_numerically(BallisticRangeProblem(**LONG_SHOT)).max_abs_error_deg < TOLERANCE_DEG


def test_analytic_solution_properties():
    problem = BallisticRangeProblem(cmq=-0.5, **ISSUE)
    t0 = problem.analytic_time(850.0)
    # Eq. 10: V = 2m / (rho S C_A t)
    assert 2 * problem.mass / (problem.density * problem.area * problem.ca * t0) == pytest.approx(850.0)
    assert problem.analytic_time(425.0) == pytest.approx(2 * t0, rel=1e-14)
    assert math.degrees(problem.analytic_alpha(t0)) == pytest.approx(5.0, rel=1e-14)
    h = 1e-6 * t0
    slope = (problem.analytic_alpha(t0 + h) - problem.analytic_alpha(t0 - h)) / (2 * h)
    assert slope == pytest.approx(problem.analytic_alpha_dot0, rel=1e-5)
    assert problem.mu == pytest.approx(1 + 0.08 * 0.05**2 * -0.5 / (4 * 1e-5 * 1.6), rel=1e-14)
    assert problem.cycles == pytest.approx(problem.nu * math.log(2.0) / (2 * math.pi), rel=1e-14)


@pytest.mark.parametrize(
    "change,name",
    [
        ({"mass": 0.0}, "mass"),
        ({"iyy": -1.0}, "iyy"),
        ({"density": math.nan}, "density"),
        ({"v1": 900.0}, "v1"),
        ({"cm_alpha": 0.1}, "cm_alpha"),
        ({"cmq": math.inf}, "cmq"),
        ({"alpha0_deg": 0.0}, "alpha0_deg"),
        ({"alpha0_deg": 25.0}, "alpha0_deg"),
    ],
)
def test_bad_problems_name_the_parameter(change, name):
    kwargs = dict(ISSUE, cmq=0.0)
    kwargs.update(change)
    with pytest.raises(ConfigurationError, match=f"{name}=.*accepted"):
        BallisticRangeProblem(**kwargs)


def test_non_oscillatory_problem_is_rejected():
    with pytest.raises(ConfigurationError, match="no oscillation"):
        BallisticRangeProblem(**dict(ISSUE, cm_alpha=-1e-5, cmq=0.0))

"""Cauchy-Euler validation of the integrators (paper Sec. III.A, Eqs. 10-14).

Schoenenberger's analytic solution for a body decelerating at constant density
with constant coefficients (ballistic-range conditions). With constant drag,
V = 2m / (rho S C_A t) (Eq. 10), and with C_L_alpha = -C_A Eq. (4) becomes the
Cauchy-Euler equation

    t^2 alpha'' + a1 t alpha' + b0 alpha = 0,
    a1 = -(1 + m d^2 C_mq / (2 Iyy C_A)),   b0 = -2 m^2 d C_m_alpha / (rho S Iyy C_A^2),

whose solution is alpha = A t^mu cos(nu ln t + delta) with
mu = 1 + m d^2 C_mq / (4 Iyy C_A) and the exact nu = sqrt(b0 - mu^2). The
paper's Eq. (14) writes nu = sqrt(b0), dropping mu^2; the exact value is the
one a numerical solution has to match (physics notes).

Initial conditions: alpha(t0) = alpha0 with delta = -nu ln t0, i.e. the
oscillation starts at a crest of the cosine, so the analytic
alpha'(t0) = mu alpha0 / t0. t0 = 2m / (rho S C_A v0) is the analytic time at
which V = v0.

`solve_numerically` runs the same problem through the simulator's own
integrators: the Euler trajectory of trajectory.py (constant density, gravity
and curvature off, C_D = C_A) and the RK45 pitch solution of pitch.py, with
C_L_alpha = -C_A and C_mq constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError
from .aerodynamics import StaticAeroTable
from .atmosphere import ConstantAtmosphere
from .damping import PitchDampingModel
from .numbers import Floats
from .pitch import DEG, PitchNodes, integrate_pitch, pitch_terms
from .planet import FLAT_NO_GRAVITY
from .trajectory import EndConditions, TrajectoryState, integrate_trajectory
from .vehicle import Aeroshell, Vehicle

MAX_CYCLES = 1000  # with default_step's 2e6 steps at most, >= 2000 steps per cycle


@dataclass(frozen=True)
class BallisticRangeProblem:
    """A constant-coefficient ballistic-range shot (SI units)."""

    mass: float  # kg
    iyy: float  # kg m^2
    diameter: float  # m
    density: float  # kg/m^3
    ca: float  # axial force coefficient, 1
    cm_alpha: float  # 1/rad
    cmq: float  # pitch-damping sum, 1
    v0: float  # initial speed, m/s
    v1: float  # final speed, m/s
    alpha0_deg: float  # deg

    def __post_init__(self) -> None:
        positive = {
            "mass": self.mass,
            "iyy": self.iyy,
            "diameter": self.diameter,
            "density": self.density,
            "ca": self.ca,
            "v0": self.v0,
            "v1": self.v1,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigurationError(f"{name}={value!r}: accepted is a finite number > 0")
        if not self.v1 < self.v0:
            raise ConfigurationError(f"v1={self.v1!r}: accepted is a speed below v0={self.v0!r} m/s")
        if not (math.isfinite(self.cm_alpha) and self.cm_alpha < 0.0):
            raise ConfigurationError(
                f"cm_alpha={self.cm_alpha!r}: accepted is a negative number (statically stable)"
            )
        if not math.isfinite(self.cmq):
            raise ConfigurationError(f"cmq={self.cmq!r}: accepted is a finite number")
        if not (math.isfinite(self.alpha0_deg) and 0.0 < abs(self.alpha0_deg) <= 20.0):
            raise ConfigurationError(
                f"alpha0_deg={self.alpha0_deg!r}: accepted is a non-zero angle within +-20 deg"
            )
        try:
            b0, mu = self.b0, self.mu
            finite = math.isfinite(b0) and math.isfinite(mu) and math.isfinite(b0 - mu * mu)
        except (OverflowError, ZeroDivisionError):
            finite = False
        if not finite:
            raise ConfigurationError(
                "these parameters overflow double precision in b0 or mu (Eqs. 11-13): accepted are "
                "physical magnitudes (the paper's shot: mass 3500 kg, iyy 5000 kg m^2, diameter 4.5 m)"
            )
        if b0 <= mu**2:
            raise ConfigurationError(
                "these parameters give no oscillation (b0 <= mu^2): make cm_alpha more negative "
                "or |cmq| smaller"
            )
        if not self.cycles <= MAX_CYCLES:
            raise ConfigurationError(
                f"these parameters give {self.cycles:.3g} oscillation cycles between v0 and v1: "
                f"accepted are at most {MAX_CYCLES} (the Euler step resolves each cycle)"
            )

    @property
    def area(self) -> float:
        return math.pi * self.diameter**2 / 4.0

    @property
    def mu(self) -> float:
        return 1.0 + self.mass * self.diameter**2 * self.cmq / (4.0 * self.iyy * self.ca)

    @property
    def b0(self) -> float:
        return (
            -2.0
            * self.mass**2
            * self.diameter
            * self.cm_alpha
            / (self.density * self.area * self.iyy * self.ca**2)
        )

    @property
    def nu(self) -> float:
        """Exact Cauchy-Euler frequency sqrt(b0 - mu^2)."""
        return math.sqrt(self.b0 - self.mu**2)

    @property
    def nu_paper(self) -> float:
        """The paper's Eq. (14), sqrt(b0), which drops mu^2."""
        return math.sqrt(self.b0)

    def analytic_time(self, speed: float) -> float:
        """Eq. (10) solved for t: the analytic time (s) at which V = speed."""
        return 2.0 * self.mass / (self.density * self.area * self.ca * speed)

    @property
    def cycles(self) -> float:
        """Oscillation cycles between v0 and v1."""
        return self.nu * math.log(self.analytic_time(self.v1) / self.analytic_time(self.v0)) / (2 * math.pi)

    def analytic_alpha(self, t: Floats) -> np.ndarray:
        """alpha (rad) at analytic time t (s), Eq. (12) with the initial conditions above."""
        t0 = self.analytic_time(self.v0)
        amplitude = math.radians(self.alpha0_deg) / t0**self.mu
        t = np.asarray(t, dtype=float)
        return amplitude * t**self.mu * np.cos(self.nu * np.log(t / t0))

    @property
    def analytic_alpha_dot0(self) -> float:
        """alpha'(t0) = mu alpha0 / t0 (rad/s)."""
        return self.mu * math.radians(self.alpha0_deg) / self.analytic_time(self.v0)


@dataclass(frozen=True)
class ValidationResult:
    time: np.ndarray  # s since the start of the shot
    alpha_numeric_deg: np.ndarray
    alpha_analytic_deg: np.ndarray
    max_abs_error_deg: float
    cycles: float
    dt: float  # s, trajectory step

    def summary(self) -> dict:
        return {
            "max_abs_error_deg": self.max_abs_error_deg,
            "cycles": self.cycles,
            "samples": int(self.time.size),
            "dt_s": self.dt,
        }


def predicted_euler_error_deg(problem: BallisticRangeProblem, dt: float) -> float:
    """First-order estimate of the alpha error (deg) that Euler's speed error causes.

    Euler's V lags Eq. (10) by a relative ~dt/(2 t); the phase nu ln t then drifts by
    nu dt/t0 (1 - (1 + ln(t/t0)) t0/t) and the error is that phase times the
    amplitude alpha0 (t/t0)^mu. Measured errors are 0.8-1.0 times this estimate.
    """
    t0 = problem.analytic_time(problem.v0)
    t = t0 * np.linspace(1.0, problem.analytic_time(problem.v1) / t0, 400)
    drift = problem.nu * dt / t0 * np.abs(1.0 - (1.0 + np.log(t / t0)) * t0 / t)
    return float(np.max(drift * abs(problem.alpha0_deg) * (t / t0) ** problem.mu))


def default_step(
    problem: BallisticRangeProblem, error_budget_deg: float = 1e-3, max_steps: int = 2_000_000
) -> float:
    """Euler step: 1/20000 of the flight time, or smaller until the predicted error
    (predicted_euler_error_deg) is within error_budget_deg; at most max_steps steps."""
    duration = problem.analytic_time(problem.v1) - problem.analytic_time(problem.v0)
    dt = duration / 20000.0
    predicted = predicted_euler_error_deg(problem, dt)
    if predicted > error_budget_deg:
        dt *= error_budget_deg / predicted
    return max(dt, duration / max_steps)


def solve_numerically(problem: BallisticRangeProblem, dt: float | None = None) -> ValidationResult:
    """Integrate the shot with the simulator's own integrators and compare with Eq. (12)."""
    dt = dt or default_step(problem)
    atmosphere = ConstantAtmosphere(problem.density)
    sound = atmosphere(0.0).speed_of_sound
    vehicle = Vehicle(
        None,
        aeroshell=Aeroshell(diameter=problem.diameter, mass=problem.mass, iyy=problem.iyy),
        damping_model=PitchDampingModel.constant(problem.cmq),
        aeroshell_aero=StaticAeroTable.constant(problem.ca, -problem.ca, problem.cm_alpha),
    )
    duration = problem.analytic_time(problem.v1) - problem.analytic_time(problem.v0)
    end = EndConditions(mach_floor=problem.v1 / sound, min_altitude=-1.0e9, max_time=2.0 * duration)
    trajectory = integrate_trajectory(
        vehicle, atmosphere, TrajectoryState(0.0, problem.v0, 0.0, 0.0), dt, end, body=FLAT_NO_GRAVITY
    )
    terms = pitch_terms(trajectory.density, trajectory.velocity, trajectory.aero)
    nodes = PitchNodes.from_terms(0.0, dt, terms, trajectory.aero.cmq_slice, vehicle.damping.alpha_step_deg)
    pitch = integrate_pitch(
        nodes, math.radians(problem.alpha0_deg), problem.analytic_alpha_dot0, threshold_deg=89.0
    )
    analytic = problem.analytic_alpha(problem.analytic_time(problem.v0) + pitch.time)
    error = np.abs(pitch.alpha - analytic) / DEG
    return ValidationResult(
        pitch.time, pitch.alpha / DEG, analytic / DEG, float(error.max()), problem.cycles, dt
    )

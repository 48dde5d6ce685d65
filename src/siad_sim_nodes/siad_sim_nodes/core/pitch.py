"""Pitch oscillation, the paper's Eqs. (4)-(9), integrated with scipy's RK45.

    alpha'' + B alpha' + C alpha = 0                                          (5)
    B = -(rho V S / 2m) (-C_L_alpha + m d^2 / (2 Iyy) C_mq(M, alpha))          (6a)
    C = -(rho V^2 S d / 2 Iyy) C_m_alpha                                      (6b)

written as the first-order system x = [alpha, alpha'] of Eqs. (7)-(9).
C_mq is the pitch-damping sum; it depends on |alpha|, which makes Eq. (5)
non-linear. The coefficients are known at the trajectory nodes (every dt);
between two nodes they are interpolated linearly in time, C_mq slice by slice
and then linearly in |alpha| on the damping table's alpha grid. The node graph's
attitude node integrates the same right-hand side one node interval at a time.

Tolerances: rtol = 1e-6 and atol = 1e-12 (rad, rad/s). The stable SIAD phase
damps alpha by orders of magnitude before the Mach 2.8 instability, and
M_alpha=10 depends on the logarithm of that residual, so the solver must keep
relative accuracy on a small alpha: the absolute tolerance sits far below any
alpha the run reaches, leaving rtol in control. Convergence on the nominal
isotensoid case: M_alpha=10 moves by 6e-6 between rtol 1e-6 and 1e-10, while
rtol 1e-8 costs three times the right-hand-side evaluations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import IntegrationError

RTOL = 1e-6
ATOL = 1e-12
DEG = math.pi / 180.0


@dataclass(frozen=True)
class PitchTerms:
    """The coefficients of Eq. (5) at one node, split so that C_mq can vary with alpha.

    B(alpha) = -(heave + damping * C_mq(alpha)) and C = stiffness.
    """

    heave: float  # (rho V S / 2m)(-C_L_alpha), 1/s
    damping: float  # (rho V S / 2m) m d^2 / (2 Iyy), 1/s
    stiffness: float  # -(rho V^2 S d / 2 Iyy) C_m_alpha, 1/s^2


def pitch_terms(density, velocity, aero) -> PitchTerms:
    """Eq. (6) coefficients from the air data and an AeroState (or AeroArrays: arrays out)."""
    s, d, m, iyy = aero.reference_area, aero.reference_diameter, aero.mass, aero.iyy
    k = density * velocity * s / (2.0 * m)
    return PitchTerms(
        heave=-k * aero.cl_alpha,
        damping=k * m * d * d / (2.0 * iyy),
        stiffness=-(density * velocity * velocity * s * d / (2.0 * iyy)) * aero.cm_alpha,
    )


@dataclass
class PitchNodes:
    """Pitch coefficients at uniformly spaced nodes t0 + k dt (k = 0..N-1)."""

    t0: float  # s
    dt: float  # s
    heave: list  # 1/s
    damping: list  # 1/s
    stiffness: list  # 1/s^2
    cmq: np.ndarray  # C_mq on the alpha grid per node, shape (nodes, alpha grid), 1
    alpha_step_deg: float  # alpha grid spacing, deg

    @property
    def count(self) -> int:
        return len(self.heave)

    @property
    def t_end(self) -> float:
        return self.t0 + (self.count - 1) * self.dt

    @classmethod
    def from_terms(cls, t0, dt, terms: PitchTerms, slices, alpha_step_deg):
        """Nodes from PitchTerms whose fields are sequences over the nodes."""
        return cls(
            t0,
            dt,
            [float(v) for v in terms.heave],
            [float(v) for v in terms.damping],
            [float(v) for v in terms.stiffness],
            np.asarray(slices, dtype=float),
            alpha_step_deg,
        )

    def right_hand_side(self):
        """f(t, x) of Eq. (9), the solve_ivp form of scalar_right_hand_side."""
        scalar = self.scalar_right_hand_side()

        def rhs(t, x):
            return scalar(t, x[0], x[1])

        return rhs

    def scalar_right_hand_side(self):
        """f(t, alpha, alpha_dot) -> (alpha_dot, alpha_ddot) of Eq. (9), coefficients
        interpolated as the module docstring says."""
        t0, inv_dt, last_segment = self.t0, 1.0 / self.dt, self.count - 2
        heave, damping, stiffness, cmq = self.heave, self.damping, self.stiffness, self.cmq
        to_index = 1.0 / (DEG * self.alpha_step_deg)
        last_alpha = cmq.shape[1] - 1

        def rhs(t, alpha, rate):
            pos = (t - t0) * inv_dt
            k = int(pos)
            if k < 0:
                k = 0
            elif k > last_segment:
                k = last_segment
            w = pos - k
            a = abs(alpha) * to_index
            if a >= last_alpha:
                c0 = cmq.item(k, last_alpha)
                c1 = cmq.item(k + 1, last_alpha)
            else:
                j = int(a)
                u = a - j
                c00, c01 = cmq.item(k, j), cmq.item(k, j + 1)
                c10, c11 = cmq.item(k + 1, j), cmq.item(k + 1, j + 1)
                c0 = c00 + u * (c01 - c00)
                c1 = c10 + u * (c11 - c10)
            c_mq = c0 + w * (c1 - c0)
            h = heave[k] + w * (heave[k + 1] - heave[k])
            dmp = damping[k] + w * (damping[k + 1] - damping[k])
            stf = stiffness[k] + w * (stiffness[k + 1] - stiffness[k])
            return rate, (h + dmp * c_mq) * rate - stf * alpha

        return rhs


@dataclass
class PitchSolution:
    """Alpha history at the nodes and the exact first crossing of the threshold."""

    time: np.ndarray  # s
    alpha: np.ndarray  # rad
    alpha_dot: np.ndarray  # rad/s
    crossing_time: float | None  # s, first time |alpha| reaches threshold
    threshold: float  # rad
    evaluations: int


def _crossing_events(threshold):
    def up(t, x):
        return x[0] - threshold

    def down(t, x):
        return x[0] + threshold

    return [up, down]


def integrate_pitch(
    nodes: PitchNodes,
    alpha0: float,
    alpha_dot0: float,
    threshold_deg: float = 10.0,
    t_start: float | None = None,
    t_stop: float | None = None,
    rtol: float = RTOL,
    atol: float = ATOL,
    sample: bool = True,
) -> PitchSolution:
    """Integrate Eq. (9) over the nodes with RK45; sample alpha at the node times.

    The first crossing of |alpha| = threshold_deg is located exactly by the
    solver's event root-finding, not from the samples.
    """
    t_start = nodes.t0 if t_start is None else t_start
    t_stop = nodes.t_end if t_stop is None else t_stop
    threshold = threshold_deg * DEG
    times = None
    if sample:
        first = max(0, int(round((t_start - nodes.t0) / nodes.dt)))
        last = int(round((t_stop - nodes.t0) / nodes.dt))
        times = nodes.t0 + nodes.dt * np.arange(first, last + 1)
        times = times[(times >= t_start - 1e-12) & (times <= t_stop + 1e-12)]
        times[0], times[-1] = max(times[0], t_start), min(times[-1], t_stop)
    events = _crossing_events(threshold)
    try:
        result = solve_ivp(
            nodes.right_hand_side(),
            (t_start, t_stop),
            [alpha0, alpha_dot0],
            method="RK45",
            rtol=rtol,
            atol=atol,
            t_eval=times,
            events=events,
        )
    except (ValueError, ArithmeticError) as exc:
        raise IntegrationError(
            f"pitch integration failed between t={t_start:.3f} s and t={t_stop:.3f} s: {exc}"
        ) from None
    if result.status != 0 or not np.all(np.isfinite(result.y)):
        raise IntegrationError(
            f"pitch integration failed between t={t_start:.3f} s and t={t_stop:.3f} s: {result.message}"
        )
    crossings = [float(ev[0]) for ev in result.t_events if len(ev)]
    if abs(alpha0) >= threshold:  # already beyond the limit at the start
        crossing = t_start
    else:
        crossing = min(crossings) if crossings else None
    if sample:
        t_out, a_out, r_out = result.t, result.y[0], result.y[1]
    else:
        t_out = np.array([t_stop])
        a_out, r_out = result.y[0][-1:], result.y[1][-1:]
    return PitchSolution(t_out, a_out, r_out, crossing, threshold, int(result.nfev))


def harmonic_envelope(alpha, alpha_dot, stiffness):
    """Oscillation amplitude sqrt(alpha^2 + alpha_dot^2 / C) (rad); |alpha| where C <= 0.

    This is the amplitude of the local harmonic oscillator of Eq. (15) with
    omega_n^2 = C; it is smooth and available at every instant. Floats in,
    float out; arrays in, array out.
    """
    if isinstance(alpha, float) and isinstance(alpha_dot, float) and isinstance(stiffness, float):
        if stiffness > 0.0:
            return math.sqrt(alpha * alpha + alpha_dot * alpha_dot / stiffness)
        return abs(alpha)
    alpha = np.asarray(alpha, dtype=float)
    alpha_dot = np.asarray(alpha_dot, dtype=float)
    c = np.asarray(stiffness, dtype=float)
    safe = np.where(c > 0.0, c, 1.0)
    return np.where(c > 0.0, np.sqrt(alpha * alpha + alpha_dot * alpha_dot / safe), np.abs(alpha))


class PitchSegmentIntegrator:
    """Integrates Eq. (9) one node interval at a time (node graph and step-by-step engines).

    Same right-hand side as the reference path; the integrator is the lean
    RK45 of rk45.py (scipy's method and error control), which keeps its step
    size across intervals. The first crossing of |alpha| = threshold is located
    inside the interval with the dense output.
    """

    def __init__(
        self, alpha_step_deg: float, threshold_deg: float = 10.0, rtol: float = RTOL, atol: float = ATOL
    ):
        from .rk45 import DormandPrince2

        self.alpha_step_deg = alpha_step_deg
        self.threshold = threshold_deg * DEG
        self._solver = DormandPrince2(rtol, atol)
        limit = self.threshold
        self._events = (lambda a, r: a - limit, lambda a, r: a + limit)
        self.crossed = False

    @property
    def evaluations(self) -> int:
        return self._solver.evaluations

    def advance(
        self,
        t0: float,
        t1: float,
        alpha: float,
        alpha_dot: float,
        terms0: PitchTerms,
        cmq0,
        terms1: PitchTerms,
        cmq1,
    ):
        """(alpha, alpha_dot, first crossing time in (t0, t1] or None) at t1."""
        from .rk45 import StepFailure

        nodes = PitchNodes(
            t0,
            t1 - t0,
            [terms0.heave, terms1.heave],
            [terms0.damping, terms1.damping],
            [terms0.stiffness, terms1.stiffness],
            np.vstack([cmq0, cmq1]),
            self.alpha_step_deg,
        )
        try:
            # Only the first crossing is wanted: stop looking once it is found.
            events = () if self.crossed else self._events
            a, r, crossings = self._solver.advance(
                nodes.scalar_right_hand_side(), t0, t1, alpha, alpha_dot, events
            )
        except (StepFailure, ValueError, ArithmeticError) as exc:  # NaN coefficients included
            raise IntegrationError(
                f"pitch integration failed between t={t0:.3f} s and t={t1:.3f} s: {exc}"
            ) from None
        if crossings:
            self.crossed = True
            return a, r, min(crossings)
        return a, r, None

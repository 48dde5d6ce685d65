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

Large angles (static_model "newtonian", aerodynamics.StaticShape): C alpha becomes
C shape(alpha) = -(rho V^2 S d / 2 Iyy) C_m(alpha) and the heave term uses the local
lift slope, heave lift_ratio(alpha); the paper's linear model is the default.

The first time |alpha| reaches the threshold (M_alpha=10) is found inside every
step: scipy's events locate sign changes of |alpha| - threshold between step
ends on the dense output, and an alpha-dot event locates every peak, so a peak
that reaches the threshold and falls back within one step is a crossing too
(located on the dense output between the previous extremum and that peak). The
peaks also give the oscillation envelope (metrics.EnvelopeCrossing).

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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..errors import IntegrationError
from .aerodynamics import StaticShape
from .metrics import EnvelopeCrossing
from .rk45 import DormandPrince2, StepFailure

RTOL = 1e-6
ATOL = 1e-12
DEG = math.pi / 180.0

ScalarRhs = Callable[[float, float, float], tuple[float, float]]


@dataclass(frozen=True)
class PitchTerms:
    """The coefficients of Eq. (5) at one node, split so that C_mq can vary with alpha.

    B(alpha) = -(heave + damping * C_mq(alpha)) and C = stiffness.
    """

    heave: float  # (rho V S / 2m)(-C_L_alpha), 1/s
    damping: float  # (rho V S / 2m) m d^2 / (2 Iyy), 1/s
    stiffness: float  # -(rho V^2 S d / 2 Iyy) C_m_alpha, 1/s^2


def pitch_terms(density: Any, velocity: Any, aero: Any) -> PitchTerms:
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
    """Pitch coefficients at uniformly spaced nodes t0 + k dt (k = 0..N-1).

    static_shape: None for the paper's linear static model, else the large-angle shapes.
    """

    t0: float  # s
    dt: float  # s
    heave: Sequence[float]  # 1/s
    damping: Sequence[float]  # 1/s
    stiffness: Sequence[float]  # 1/s^2
    cmq: np.ndarray  # C_mq on the alpha grid per node, shape (nodes, alpha grid), 1
    alpha_step_deg: float  # alpha grid spacing, deg
    static_shape: StaticShape | None = None

    @property
    def count(self) -> int:
        return len(self.heave)

    @property
    def t_end(self) -> float:
        return self.t0 + (self.count - 1) * self.dt

    @classmethod
    def from_terms(
        cls,
        t0: float,
        dt: float,
        terms: PitchTerms,
        slices: Any,
        alpha_step_deg: float,
        static_shape: StaticShape | None = None,
    ) -> PitchNodes:
        """Nodes from PitchTerms whose fields are sequences over the nodes."""
        return cls(
            t0,
            dt,
            [float(v) for v in np.asarray(terms.heave)],
            [float(v) for v in np.asarray(terms.damping)],
            [float(v) for v in np.asarray(terms.stiffness)],
            np.asarray(slices, dtype=float),
            alpha_step_deg,
            static_shape,
        )

    def stiffness_at(self, t: float) -> float:
        """C (1/s^2) interpolated linearly in time, held beyond the nodes."""
        pos = min(max((t - self.t0) / self.dt, 0.0), self.count - 1.0)
        k = min(int(pos), self.count - 2)
        w = pos - k
        return self.stiffness[k] + w * (self.stiffness[k + 1] - self.stiffness[k])

    def right_hand_side(self) -> Callable[[float, Any], tuple[float, float]]:
        """f(t, x) of Eq. (9), the solve_ivp form of scalar_right_hand_side."""
        scalar = self.scalar_right_hand_side()

        def rhs(t: float, x: Any) -> tuple[float, float]:
            return scalar(t, x[0], x[1])

        return rhs

    def scalar_right_hand_side(self) -> ScalarRhs:
        """f(t, alpha, alpha_dot) -> (alpha_dot, alpha_ddot) of Eq. (9), coefficients
        interpolated as the module docstring says."""
        t0, inv_dt, last_segment = self.t0, 1.0 / self.dt, self.count - 2
        heave, damping, stiffness, cmq = self.heave, self.damping, self.stiffness, self.cmq
        to_index = 1.0 / (DEG * self.alpha_step_deg)
        last_alpha = cmq.shape[1] - 1
        shape = self.static_shape

        def rhs(t: float, alpha: float, rate: float) -> tuple[float, float]:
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
            if shape is None:
                return rate, (h + dmp * c_mq) * rate - stf * alpha
            return rate, (h * shape.lift_ratio(alpha) + dmp * c_mq) * rate - stf * shape.moment(alpha)

        return rhs


@dataclass
class PitchSolution:
    """Alpha history at the nodes, the exact first crossing of the threshold, the peaks and
    the envelope's first crossing (metrics module docstring)."""

    time: np.ndarray  # s
    alpha: np.ndarray  # rad
    alpha_dot: np.ndarray  # rad/s
    crossing_time: float | None  # s, first time |alpha| reaches threshold
    threshold: float  # rad
    evaluations: int
    peak_time: np.ndarray | None = None  # s, every extremum of alpha
    peak_alpha: np.ndarray | None = None  # rad, alpha at those extrema
    envelope_crossing_time: float | None = None  # s, first time the envelope reaches threshold


def _events(threshold: float) -> list[Callable[[float, Any], float]]:
    def up(t: float, x: Any) -> float:
        return float(x[0] - threshold)

    def down(t: float, x: Any) -> float:
        return float(x[0] + threshold)

    def peak(t: float, x: Any) -> float:
        return float(x[1])

    return [up, down, peak]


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

    The first crossing of |alpha| = threshold_deg, the peaks and the envelope crossing are
    located by the solver's event root-finding on its dense output, not from the samples.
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
    try:
        result = solve_ivp(
            nodes.right_hand_side(),
            (t_start, t_stop),
            [alpha0, alpha_dot0],
            method="RK45",
            rtol=rtol,
            atol=atol,
            t_eval=times,
            events=_events(threshold),
            dense_output=True,
        )
    except (ValueError, ArithmeticError) as exc:
        raise IntegrationError(
            f"pitch integration failed between t={t_start:.3f} s and t={t_stop:.3f} s: {exc}"
        ) from None
    if result.status != 0 or not np.all(np.isfinite(result.y)):
        raise IntegrationError(
            f"pitch integration failed between t={t_start:.3f} s and t={t_stop:.3f} s: {result.message}"
        )
    peak_time = np.asarray(result.t_events[2], dtype=float)
    peak_alpha = np.asarray(result.y_events[2], dtype=float).reshape(-1, 2)[:, 0]
    crossing = _first_crossing(result, alpha0, threshold, t_start, peak_time, peak_alpha)
    amplitude0 = harmonic_envelope(float(alpha0), float(alpha_dot0), float(nodes.stiffness_at(t_start)))
    envelope = EnvelopeCrossing(threshold, t_start, amplitude0)
    for tp, ap in zip(peak_time, peak_alpha):
        if envelope.add_peak(float(tp), float(ap)) is not None:
            break
    if sample:
        t_out, a_out, r_out = result.t, result.y[0], result.y[1]
    else:
        t_out = np.array([t_stop])
        a_out, r_out = result.y[0][-1:], result.y[1][-1:]
    return PitchSolution(
        t_out, a_out, r_out, crossing, threshold, int(result.nfev), peak_time, peak_alpha, envelope.time
    )


def _first_crossing(
    result: Any,
    alpha0: float,
    threshold: float,
    t_start: float,
    peak_time: np.ndarray,
    peak_alpha: np.ndarray,
) -> float | None:
    """The first time |alpha| reaches threshold: sign changes at step ends (scipy's events),
    or the monotone rise to the first peak at or above it (module docstring)."""
    if abs(alpha0) >= threshold:  # already beyond the limit at the start
        return t_start
    candidates = [float(ev[0]) for ev in result.t_events[:2] if len(ev)]
    above = np.nonzero(np.abs(peak_alpha) >= threshold)[0]
    if above.size:
        i = int(above[0])
        lo = float(peak_time[i - 1]) if i > 0 else t_start
        hi = float(peak_time[i])
        target = math.copysign(threshold, float(peak_alpha[i]))
        # alpha is monotone on [lo, hi] (no extremum in between) and |alpha(lo)| < threshold:
        # one root, located as scipy locates events (brentq, to 4 ulp)
        root = brentq(lambda t: float(result.sol(t)[0]) - target, lo, hi, xtol=4 * np.finfo(float).eps)
        candidates.append(float(root))
    return min(candidates) if candidates else None


def harmonic_envelope(alpha: Any, alpha_dot: Any, stiffness: Any) -> Any:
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
    inside every step on the dense output, peaks that reach it included; every peak
    feeds the envelope, whose first crossing is `envelope_crossing_time` (s, None
    until known). `crossing_alpha` is the signed alpha (rad) at the crossing.
    static_shape: None (the paper's linear model) or the large-angle shapes.
    """

    def __init__(
        self,
        alpha_step_deg: float,
        threshold_deg: float = 10.0,
        rtol: float = RTOL,
        atol: float = ATOL,
        static_shape: StaticShape | None = None,
    ):
        self.alpha_step_deg = alpha_step_deg
        self.threshold = threshold_deg * DEG
        self.static_shape = static_shape
        self._solver = DormandPrince2(rtol, atol)
        self.crossed = False
        self.crossing_alpha: float | None = None
        self.envelope: EnvelopeCrossing | None = None
        self.peaks: list[tuple[float, float]] = []  # (t s, alpha rad) of the last advance()

    @property
    def evaluations(self) -> int:
        return self._solver.evaluations

    @property
    def envelope_crossing_time(self) -> float | None:
        return None if self.envelope is None else self.envelope.time

    def advance(
        self,
        t0: float,
        t1: float,
        alpha: float,
        alpha_dot: float,
        terms0: PitchTerms,
        cmq0: Any,
        terms1: PitchTerms,
        cmq1: Any,
    ) -> tuple[float, float, float | None]:
        """(alpha, alpha_dot, first crossing time in (t0, t1] or None) at t1."""
        nodes = PitchNodes(
            t0,
            t1 - t0,
            [terms0.heave, terms1.heave],
            [terms0.damping, terms1.damping],
            [terms0.stiffness, terms1.stiffness],
            np.vstack([cmq0, cmq1]),
            self.alpha_step_deg,
            self.static_shape,
        )
        if self.envelope is None:
            amplitude0 = harmonic_envelope(float(alpha), float(alpha_dot), float(terms0.stiffness))
            self.envelope = EnvelopeCrossing(self.threshold, t0, amplitude0)
            if abs(alpha) >= self.threshold:
                self.crossed, self.crossing_alpha = True, float(alpha)
        self.peaks = []
        try:
            # Only the first crossing is wanted: stop looking once it is found.
            limit = None if self.crossed else self.threshold
            a, r, crossings = self._solver.advance(
                nodes.scalar_right_hand_side(), t0, t1, alpha, alpha_dot, limit, self.peaks
            )
        except (StepFailure, ValueError, ArithmeticError) as exc:  # NaN coefficients included
            raise IntegrationError(
                f"pitch integration failed between t={t0:.3f} s and t={t1:.3f} s: {exc}"
            ) from None
        for tp, ap in self.peaks:
            self.envelope.add_peak(tp, ap)
        if crossings:
            self.crossed = True
            first = min(crossings)
            self.crossing_alpha = math.copysign(self.threshold, self._sign_at(first, a))
            return a, r, first
        return a, r, None

    def _sign_at(self, t: float, alpha_end: float) -> float:
        """Sign of alpha at the crossing: that of the first peak after it, else of the end."""
        after = [ap for tp, ap in self.peaks if tp >= t]
        return after[0] if after else alpha_end

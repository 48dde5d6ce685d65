"""A lean Dormand-Prince 5(4) integrator for the 2-state pitch equation, step by step.

scipy's RK45 (`solve_ivp`) is the reference integrator of siad-sim. Called once
per 10 ms lockstep interval, as the node graph and the step-by-step engines
need, its per-call set-up costs ~0.5-1 ms, more than the whole step budget.
This module implements the same method with scipy's coefficients and its
error control (Dormand & Prince 1980, as in scipy.integrate._ivp.rk: the same
Butcher tableau, error estimator E, RMS error norm with
scale = atol + max(|y|, |y_new|) rtol, safety 0.9, step factors in
[0.2, 10]), in plain Python floats for two states, and keeps the step size
from one interval to the next. Event location uses scipy's dense-output
polynomial (its P matrix) and bisection, as solve_ivp does with brentq. Tests
check it against solve_ivp.

Crossings and peaks inside a step. A threshold |y0| = limit is looked for inside every
step, not only at its ends: a peak of y0 (a sign change of y1 = y0', located on the dense
output) that reaches the limit and falls back within one step is a crossing too, located
on the monotone part of the step before the peak. Every peak found is reported, which is
what the oscillation envelope needs (metrics.EnvelopeCrossing). One sign change of y1 per
step is assumed: a step shorter than half an oscillation period, which the error control
gives at any tolerance where the solution is meaningful (measured: >= 20 steps per period).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

EPS = 2.220446049250313e-16

# Dormand-Prince 5(4) tableau (scipy.integrate._ivp.rk.RK45).
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
E1, E3, E4, E5, E6, E7 = (-71 / 57600, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40)
P: list[list[float]] = [
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
]
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1 / 5


class StepFailure(ArithmeticError):
    """The step size underflowed or the state became non-finite."""


class DormandPrince2:
    """Adaptive RK45 for y' = f(t, y), y = (y0, y1), advanced interval by interval.

    advance(f, t0, t1, y0, y1, limit, peaks) integrates from t0 to t1 exactly (the last
    step is shortened to land on t1) and returns (y0, y1, crossing times): the times in
    (t0, t1] at which |y0| reaches `limit` from below (module docstring); with a list as
    `peaks`, every extremum of y0 (y1 = 0) in the interval is appended to it as (t, y0).
    """

    def __init__(self, rtol: float, atol: float):
        self.rtol, self.atol = rtol, atol
        self.h: float | None = None
        self.evaluations = 0

    def _initial_step(
        self,
        f: Callable[[float, float, float], tuple[float, float]],
        t: float,
        y0: float,
        y1: float,
        f0: float,
        f1: float,
    ) -> float:
        # scipy's select_initial_step (Hairer, Norsett & Wanner, II.4) for order 4 error.
        s0 = self.atol + abs(y0) * self.rtol
        s1 = self.atol + abs(y1) * self.rtol
        d0 = math.sqrt(((y0 / s0) ** 2 + (y1 / s1) ** 2) / 2)
        d1 = math.sqrt(((f0 / s0) ** 2 + (f1 / s1) ** 2) / 2)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        g0, g1 = f(t + h0, y0 + h0 * f0, y1 + h0 * f1)
        self.evaluations += 1
        d2 = math.sqrt((((g0 - f0) / s0) ** 2 + ((g1 - f1) / s1) ** 2) / 2) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1 / 5)
        return min(100 * h0, h1)

    def advance(
        self,
        f: Callable[[float, float, float], tuple[float, float]],
        t0: float,
        t1: float,
        y0: float,
        y1: float,
        limit: float | None = None,
        peaks: list[tuple[float, float]] | None = None,
    ) -> tuple[float, float, list[float]]:
        """Integrate f from t0 to t1 > t0; returns (y0, y1, [crossing times of |y0| = limit])."""
        rtol, atol = self.rtol, self.atol
        t = t0
        k10, k11 = f(t, y0, y1)
        self.evaluations += 1
        if self.h is None:
            self.h = self._initial_step(f, t, y0, y1, k10, k11)
        found: list[float] = []
        watch = limit is not None or peaks is not None
        rejected = False
        step_h = 0.0
        while t < t1:
            min_step = 10 * abs(math.nextafter(t, math.inf) - t)
            h = min(self.h, t1 - t)
            if h < min_step:
                h = min_step
            while True:
                if h < min_step:
                    raise StepFailure(f"step size underflow at t={t!r}")
                k20, k21 = f(t + C2 * h, y0 + h * A21 * k10, y1 + h * A21 * k11)
                k30, k31 = f(t + C3 * h, y0 + h * (A31 * k10 + A32 * k20), y1 + h * (A31 * k11 + A32 * k21))
                k40, k41 = f(
                    t + C4 * h,
                    y0 + h * (A41 * k10 + A42 * k20 + A43 * k30),
                    y1 + h * (A41 * k11 + A42 * k21 + A43 * k31),
                )
                k50, k51 = f(
                    t + C5 * h,
                    y0 + h * (A51 * k10 + A52 * k20 + A53 * k30 + A54 * k40),
                    y1 + h * (A51 * k11 + A52 * k21 + A53 * k31 + A54 * k41),
                )
                k60, k61 = f(
                    t + h,
                    y0 + h * (A61 * k10 + A62 * k20 + A63 * k30 + A64 * k40 + A65 * k50),
                    y1 + h * (A61 * k11 + A62 * k21 + A63 * k31 + A64 * k41 + A65 * k51),
                )
                n0 = y0 + h * (B1 * k10 + B3 * k30 + B4 * k40 + B5 * k50 + B6 * k60)
                n1 = y1 + h * (B1 * k11 + B3 * k31 + B4 * k41 + B5 * k51 + B6 * k61)
                t_new = t + h
                k70, k71 = f(t_new, n0, n1)
                self.evaluations += 6
                e0 = h * (E1 * k10 + E3 * k30 + E4 * k40 + E5 * k50 + E6 * k60 + E7 * k70)
                e1 = h * (E1 * k11 + E3 * k31 + E4 * k41 + E5 * k51 + E6 * k61 + E7 * k71)
                s0 = atol + max(abs(y0), abs(n0)) * rtol
                s1 = atol + max(abs(y1), abs(n1)) * rtol
                err = math.sqrt(((e0 / s0) ** 2 + (e1 / s1) ** 2) / 2)
                if not math.isfinite(err):
                    raise StepFailure(f"non-finite state at t={t!r}")
                if err < 1.0:
                    factor = MAX_FACTOR if err == 0 else min(MAX_FACTOR, SAFETY * err**ERROR_EXPONENT)
                    if rejected:
                        factor = min(1.0, factor)
                    step_h = h
                    self.h = h * factor
                    rejected = False
                    break
                h *= max(MIN_FACTOR, SAFETY * err**ERROR_EXPONENT)
                self.h = h
                rejected = True
            if watch:
                ks = ((k10, k11), (k20, k21), (k30, k31), (k40, k41), (k50, k51), (k60, k61), (k70, k71))
                self._inspect_step(t, step_h, y0, y1, n0, n1, ks, limit, peaks, found)
            t, y0, y1, k10, k11 = t_new, n0, n1, k70, k71
        return y0, y1, found

    @staticmethod
    def _inspect_step(
        t: float,
        h: float,
        y0: float,
        y1: float,
        n0: float,
        n1: float,
        ks: Sequence[tuple[float, float]],
        limit: float | None,
        peaks: list[tuple[float, float]] | None,
        found: list[float],
    ) -> None:
        """Peaks of y0 and the crossing of |y0| = limit inside the accepted step [t, t + h]."""
        interpolant = DenseOutput(h, y0, y1, ks)
        x_peak = None
        a_peak = 0.0
        if (y1 > 0.0 and n1 <= 0.0) or (y1 < 0.0 and n1 >= 0.0):
            x_peak = _root(interpolant.y1, 0.0, 1.0, y1)
            a_peak = interpolant.y0(x_peak)
            if peaks is not None:
                peaks.append((t + x_peak * h, a_peak))
        if limit is None or abs(y0) >= limit:
            return
        if x_peak is not None and abs(a_peak) >= limit:
            # |y0| reaches the limit before the peak: y0 is monotone on [0, x_peak]
            target = math.copysign(limit, a_peak)
        elif abs(n0) >= limit:
            x_peak, target = 1.0, math.copysign(limit, n0)
        else:
            return
        x = _root(lambda x: interpolant.y0(x) - target, 0.0, x_peak, y0 - target)
        found.append(t + x * h)


class DenseOutput:
    """scipy's RK45 dense output of one step of size h from (y0, y1): a quartic in the step
    fraction x in [0, 1] per state, from the stage derivatives ks and scipy's P matrix."""

    def __init__(self, h: float, y0: float, y1: float, ks: Sequence[tuple[float, float]]):
        self.h, self.a0, self.a1 = h, y0, y1
        self.q0 = [sum(ks[i][0] * P[i][j] for i in range(7)) for j in range(4)]
        self.q1 = [sum(ks[i][1] * P[i][j] for i in range(7)) for j in range(4)]

    def y0(self, x: float) -> float:
        q = self.q0
        return self.a0 + self.h * x * (q[0] + x * (q[1] + x * (q[2] + x * q[3])))

    def y1(self, x: float) -> float:
        q = self.q1
        return self.a1 + self.h * x * (q[0] + x * (q[1] + x * (q[2] + x * q[3])))


def dense(x: float, h: float, y0: float, y1: float, ks: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """scipy's RK45 dense output at fraction x in [0, 1] of a step of size h."""
    interpolant = DenseOutput(h, y0, y1, ks)
    return interpolant.y0(x), interpolant.y1(x)


def _root(
    g: Callable[[float], float], lo: float, hi: float, g_lo: float, tolerance: float = 4 * EPS
) -> float:
    """Root of g on [lo, hi], where g(lo) = g_lo and g(hi) has the other sign or is zero,
    by bisection (as solve_ivp locates events with brentq, to ~4 ulp of the step)."""
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g_mid = g(mid)
        if (g_mid < 0.0) == (g_lo < 0.0) and g_mid != 0.0:
            lo, g_lo = mid, g_mid
        else:
            hi = mid
        if hi - lo < tolerance:
            break
    return hi

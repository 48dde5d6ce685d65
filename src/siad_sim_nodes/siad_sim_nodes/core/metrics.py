"""Figures of merit: M_alpha=10 by the instantaneous |alpha| and by the oscillation envelope.

M_alpha=10 is the paper's figure of merit: the Mach number at which |alpha|
first exceeds 10 deg, the Mars Phoenix parachute deployment limit (ref. 27).
It jumps by half an oscillation cycle when an input moves the peak that first
reaches 10 deg below the limit (the next peak, half a cycle later, then does),
so it is a sawtooth in every input.

The envelope figure of merit is continuous in its inputs. The envelope A(t) is
the curve through the successive peaks of |alpha| (the extrema of alpha, where
alpha_dot = 0), interpolated log-linearly in time between them (exponential
growth or decay from one peak to the next, which is what a linear oscillator with
slowly varying coefficients does), starting at the harmonic amplitude at the
initial time. M_alpha=10,envelope is the Mach number at which A(t) first reaches
10 deg. When an input moves a peak through 10 deg, the crossing moves through
that peak's time continuously (at the peak A = |alpha|), so there is no jump while
the peaks grow. The integrators find the peaks exactly (alpha-dot events on their
dense output); `peaks_from_samples` finds them in a recorded history.
"""

from __future__ import annotations

import math

import numpy as np

from .numbers import Floats


def value_at(time: float | None, times: Floats, values: Floats) -> float | None:
    """Linear interpolation of a node history at time (None passes through)."""
    if time is None:
        return None
    return float(np.interp(time, times, values))


def first_crossing_time(times: Floats, alpha: Floats, threshold: float) -> float | None:
    """First time |alpha| reaches threshold, interpolated linearly between samples (s).

    For recorded histories. A crossing between two samples whose |alpha| both
    stay below the threshold (a peak between samples) cannot be seen here; the
    integrators locate crossings exactly with event detection instead.
    """
    times = np.asarray(times, dtype=float)
    magnitude = np.abs(np.asarray(alpha, dtype=float))
    above = np.nonzero(magnitude >= threshold)[0]
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(times[0])
    a0, a1 = magnitude[i - 1], magnitude[i]
    return float(times[i - 1] + (threshold - a0) / (a1 - a0) * (times[i] - times[i - 1]))


def running_peak(alpha: Floats) -> np.ndarray:
    """max |alpha| so far, at every sample (rad)."""
    return np.maximum.accumulate(np.abs(np.asarray(alpha, dtype=float)))


def envelope_reach_time(t0: float, a0: float, t1: float, a1: float, threshold: float) -> float:
    """Time in (t0, t1] at which the envelope, log-linear from amplitude a0 at t0 to a1 at t1
    (a0 < threshold <= a1, amplitudes > 0 in any one unit), reaches threshold (s)."""
    if a0 <= 0.0:  # no amplitude to grow from (alpha = alpha_dot = 0): linear instead
        return t0 + (threshold - a0) / (a1 - a0) * (t1 - t0)
    return t0 + (t1 - t0) * math.log(threshold / a0) / math.log(a1 / a0)


class EnvelopeCrossing:
    """The first time the oscillation envelope reaches `threshold` (module docstring), fed the
    peaks in time order: add_peak(t, alpha) returns the crossing time once it is known.

    t0, amplitude0: the initial time (s) and the harmonic amplitude there (rad, as threshold).
    """

    def __init__(self, threshold: float, t0: float, amplitude0: float):
        self.threshold = float(threshold)
        self.last = (float(t0), abs(float(amplitude0)))
        self.time: float | None = float(t0) if abs(amplitude0) >= threshold else None
        self.peaks = 0

    def add_peak(self, t: float, alpha: float) -> float | None:
        """Record the peak |alpha| at time t; the crossing time if reached (now or before)."""
        if self.time is not None:
            return self.time
        self.peaks += 1
        a = abs(float(alpha))
        t_last, a_last = self.last
        if a >= self.threshold:
            self.time = envelope_reach_time(t_last, a_last, float(t), a, self.threshold)
        self.last = (float(t), a)
        return self.time


def peaks_from_samples(times: Floats, alpha: Floats, alpha_dot: Floats) -> tuple[np.ndarray, np.ndarray]:
    """Extrema of alpha in a sampled history: (times s, alpha values).

    Between two samples where alpha_dot changes sign, the extremum of the cubic Hermite
    interpolant of (alpha, alpha_dot) at both samples. Its error in |alpha| is of order
    (omega dt)^4 / 384 of the amplitude: ~1e-6 at omega = 12.6 rad/s and dt = 10 ms.
    A sample with alpha_dot exactly 0 is a peak only if alpha_dot had another sign before.
    """
    t = np.asarray(times, dtype=float)
    a = np.asarray(alpha, dtype=float)
    r = np.asarray(alpha_dot, dtype=float)
    r0, r1 = r[:-1], r[1:]
    k = np.nonzero(((r0 > 0.0) & (r1 <= 0.0)) | ((r0 < 0.0) & (r1 >= 0.0)))[0]
    if k.size == 0:
        return np.empty(0), np.empty(0)
    h = t[k + 1] - t[k]
    p0, p1, d0, d1 = a[k], a[k + 1], r0[k] * h, r1[k] * h
    # p(x) = c3 x^3 + c2 x^2 + c1 x + c0 on x in [0, 1]; p'(x) = 3 c3 x^2 + 2 c2 x + c1
    c1 = d0
    c2 = -3 * p0 - 2 * d0 + 3 * p1 - d1
    c3 = 2 * p0 + d0 - 2 * p1 + d1
    x = np.empty(k.size)
    for i in range(k.size):
        x[i] = _derivative_root(float(c3[i]), float(c2[i]), float(c1[i]), float(d0[i]))
    value = ((c3 * x + c2) * x + c1) * x + p0
    return t[k] + x * h, value


def _derivative_root(c3: float, c2: float, c1: float, d0: float) -> float:
    """The root in [0, 1] of p'(x) = 3 c3 x^2 + 2 c2 x + c1 where p' changes sign (from d0 =
    p'(0) to p'(1)), by bisection (p' is a quadratic with one sign change on [0, 1] here)."""
    lo, hi, g_lo = 0.0, 1.0, d0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g = (3.0 * c3 * mid + 2.0 * c2) * mid + c1
        if (g < 0.0) == (g_lo < 0.0) and g != 0.0:
            lo, g_lo = mid, g
        else:
            hi = mid
        if hi - lo < 1e-15:
            break
    return hi


def envelope_crossing_time(
    times: Floats, alpha: Floats, alpha_dot: Floats, threshold: float, amplitude0: float | None = None
) -> float | None:
    """First time (s) the envelope of a sampled history reaches threshold, or None.

    amplitude0: the harmonic amplitude at times[0] (default |alpha[0]|, exact when
    alpha_dot[0] = 0). For recorded histories (the ROS graph's PitchState); the integrators
    feed their exact peaks to EnvelopeCrossing instead.
    """
    t = np.asarray(times, dtype=float)
    start = abs(float(np.asarray(alpha, dtype=float)[0])) if amplitude0 is None else amplitude0
    tracker = EnvelopeCrossing(threshold, float(t[0]), start)
    for tp, ap in zip(*peaks_from_samples(t, alpha, alpha_dot)):
        if tracker.add_peak(float(tp), float(ap)) is not None:
            break
    return tracker.time


class SampledEnvelope:
    """EnvelopeCrossing fed one sample at a time (a node that sees alpha and alpha_dot once per
    step): update(t, alpha, alpha_dot) returns the crossing time once the envelope reached
    threshold, else None."""

    def __init__(self, threshold: float, t0: float, alpha0: float, alpha_dot0: float, amplitude0: float):
        self.crossing = EnvelopeCrossing(threshold, t0, amplitude0)
        self._last = (float(t0), float(alpha0), float(alpha_dot0))

    @property
    def time(self) -> float | None:
        return self.crossing.time

    def update(self, t: float, alpha: float, alpha_dot: float) -> float | None:
        if self.crossing.time is None:
            t0, a0, r0 = self._last
            peak_t, peak_a = peaks_from_samples([t0, t], [a0, alpha], [r0, alpha_dot])
            if peak_t.size:
                self.crossing.add_peak(float(peak_t[0]), float(peak_a[0]))
        self._last = (float(t), float(alpha), float(alpha_dot))
        return self.crossing.time

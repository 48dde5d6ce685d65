"""A run's alpha history against Mach, whatever it came from (a bag, a campaign run, a sweep case).

`RunTrace` holds what the alpha-against-Mach views draw: true alpha (deg), its envelope and the
sensed alpha at the true Mach (1) of their sim times (s), up to the end of the model (the
parachute command: after it the model no longer computes alpha), and the event markers. The
ranges of the views come from here too, from the model's part of the data only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

MARKER_ORDER = ("siad_deploy_command", "siad_inflated", "parachute_deploy_command", "alpha_limit_exceeded")


@dataclass(frozen=True)
class Marker:
    """An event on the alpha history: kind (a series.MARKERS key), sim time (s), true Mach (1) and
    true alpha (deg) there (None where unknown)."""

    kind: str
    time_s: float
    mach: float | None
    alpha_deg: float | None


@dataclass
class RunTrace:
    """One run's alpha history (see the module docstring). Arrays are float64, by time."""

    name: str
    time_s: np.ndarray
    mach: np.ndarray
    alpha_deg: np.ndarray
    envelope_deg: np.ndarray | None = None
    sensed_time_s: np.ndarray | None = None
    sensed_mach: np.ndarray | None = None  # true Mach at the sensed samples' times
    sensed_alpha_deg: np.ndarray | None = None
    markers: list[Marker] = field(default_factory=list)
    mach_alpha_10: float | None = None  # first |alpha| >= limit, at or before model_end_s
    time_alpha_10_s: float | None = None
    model_end_s: float | None = None  # parachute command: no alpha after it
    model_end_mach: float | None = None
    last_time_s: float | None = None  # last sample of the run (also after model_end_s)
    last_mach: float | None = None
    passed: bool | None = None  # campaign verdict, None outside campaigns
    note: str = ""

    def marker(self, kind: str) -> Marker | None:
        return next((m for m in self.markers if m.kind == kind), None)

    @property
    def limit_after_model_end(self) -> bool:
        """The alpha-limit crossing was recorded after the parachute command (older recordings)."""
        crossing = self.marker("alpha_limit_exceeded")
        return (
            crossing is not None
            and self.model_end_s is not None
            and crossing.time_s > self.model_end_s + 1e-9
        )

    def peak_alpha_deg(self) -> float:
        """max |alpha| and envelope of the model's part (0 if empty), deg."""
        values = [np.abs(self.alpha_deg)]
        if self.envelope_deg is not None:
            values.append(np.abs(self.envelope_deg))
        if self.sensed_alpha_deg is not None:
            values.append(np.abs(self.sensed_alpha_deg))
        finite = [v[np.isfinite(v)] for v in values]
        return float(max((v.max() for v in finite if v.size), default=0.0))


def trace_from_arrays(
    name: str,
    time_s,
    mach,
    alpha_deg,
    envelope_deg=None,
    *,
    alpha_limit_deg: float = 10.0,
    model_end_s: float | None = None,
    markers=(),
    mach_alpha_10: float | None = None,
    passed: bool | None = None,
) -> RunTrace:
    """A RunTrace from history arrays (campaign RunObservation.history, batch histories): cut at
    model_end_s; M_alpha=10 found in the arrays (linear interpolation) when not given."""
    t = np.asarray(time_s, dtype=np.float64)
    m = np.asarray(mach, dtype=np.float64)
    a = np.asarray(alpha_deg, dtype=np.float64)
    e = None if envelope_deg is None else np.asarray(envelope_deg, dtype=np.float64)
    last_t = float(t[-1]) if t.size else None
    last_m = float(m[-1]) if m.size else None
    if model_end_s is not None:
        keep = t <= model_end_s + 1e-9
        t, m, a = t[keep], m[keep], a[keep]
        e = None if e is None else e[keep]
    markers = list(markers)
    time_10 = None
    if mach_alpha_10 is None:
        time_10, mach_alpha_10 = first_crossing(t, m, a, alpha_limit_deg)
    else:
        time_10 = next((mk.time_s for mk in markers if mk.kind == "alpha_limit_exceeded"), None)
    if mach_alpha_10 is not None and not any(mk.kind == "alpha_limit_exceeded" for mk in markers):
        sign = 1.0
        if time_10 is not None and t.size:
            sign = math.copysign(1.0, float(np.interp(time_10, t, a)))
        markers.append(
            Marker(
                "alpha_limit_exceeded",
                time_10 if time_10 is not None else math.nan,
                mach_alpha_10,
                sign * alpha_limit_deg,
            )
        )
    end_mach = None
    if model_end_s is not None and t.size:
        end_mach = float(m[-1])
    return RunTrace(
        name,
        t,
        m,
        a,
        e,
        markers=markers,
        mach_alpha_10=mach_alpha_10,
        time_alpha_10_s=time_10,
        model_end_s=model_end_s,
        model_end_mach=end_mach,
        last_time_s=last_t,
        last_mach=last_m,
        passed=passed,
    )


def first_crossing(time_s, mach, alpha_deg, limit_deg: float) -> tuple[float | None, float | None]:
    """(time s, Mach) where |alpha| first reaches limit_deg, linearly interpolated; (None, None)."""
    magnitude = np.abs(np.asarray(alpha_deg, dtype=np.float64))
    above = np.flatnonzero(magnitude >= limit_deg)
    if above.size == 0:
        return None, None
    i = int(above[0])
    if i == 0:
        return float(time_s[0]), float(mach[0])
    w = (limit_deg - magnitude[i - 1]) / (magnitude[i] - magnitude[i - 1])
    return (
        float(time_s[i - 1] + w * (time_s[i] - time_s[i - 1])),
        float(mach[i - 1] + w * (mach[i] - mach[i - 1])),
    )


def alpha_range_deg(traces, alpha_limit_deg: float, *, step: float = 5.0) -> float:
    """Half-height of the alpha axes (deg): the model's peak |alpha| (up to each run's parachute
    command) or 1.25 x the limit, whichever is larger, rounded up to `step`."""
    peak = max((tr.peak_alpha_deg() for tr in traces), default=0.0)
    wanted = max(1.25 * alpha_limit_deg, 1.08 * peak)
    return step * math.ceil(wanted / step - 1e-9)


def mach_range(traces, *, step: float = 0.5, include_run_end: bool = True) -> tuple[float, float]:
    """(low, high) Mach of the axes: the runs' Mach span (to the last sample when include_run_end,
    else to the parachute command), rounded out to `step`, at least one step wide."""
    lows, highs = [], []
    for tr in traces:
        values = [tr.mach[np.isfinite(tr.mach)]]
        if include_run_end and tr.last_mach is not None and math.isfinite(tr.last_mach):
            values.append(np.asarray([tr.last_mach]))
        values = np.concatenate(values) if values else np.empty(0)
        if values.size:
            lows.append(float(values.min()))
            highs.append(float(values.max()))
    if not lows:
        return 0.5, 6.5
    lo = step * math.floor(min(lows) / step + 1e-9)
    hi = step * math.ceil(max(highs) / step - 1e-9)
    if hi - lo < step:
        hi = lo + step
    return lo, hi

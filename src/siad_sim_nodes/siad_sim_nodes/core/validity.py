"""Where the models hold in angle of attack, and when a run leaves them.

Every model and table of the pitch equation has an |alpha| range (names are an interface:
the run summary, `case --json`, campaign rows and the bag's MODEL_RANGE_EXCEEDED events use
them):

- `cmq_table`: the composite C_mq table ends at |alpha| = 30 deg (its alpha axis); beyond,
  the 30 deg value is held (tables.py extrapolation policy), which is no data.
- `linear_static` (static_model "linear", the paper's Eq. 4): C_m = C_m_alpha alpha and
  C_L = C_L_alpha alpha. The limit is the largest |alpha| at which the linear moment stays
  within 10 % of the aeroshell's modified-Newtonian C_m(alpha)
  (aerodynamics.StaticShape.linear_range_deg; 22.5 deg with the packaged table).
- `newtonian_static` (static_model "newtonian"): the forebody-only modified-Newtonian
  moment, meaningful to 90 deg (beyond, the backshell faces the flow; not modelled).
- `siad_static_extrapolation` (static_model "newtonian", SIAD inflating or inflated): the
  SIAD-aeroshell C_m(alpha) is the aeroshell's Newtonian shape scaled to the SIAD's slope,
  an extrapolation without data beyond the linear range.

`RangeMonitor` follows a run step by step (stepper, graph); `range_report` reads a sampled
history (reference). Both report, per range, whether it was left, the first time and Mach
(to the sample interval: linear interpolation between the samples around the first sample
beyond the limit, or the time of a peak between samples) and the largest |alpha| beyond it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .aerodynamics import StaticShape

DEG = math.pi / 180.0
LINEAR_TOLERANCE = 0.1  # relative departure of the linear moment that ends its range
NEWTONIAN_LIMIT_DEG = 90.0


@dataclass(frozen=True)
class ModelRange:
    """One |alpha| range: name (interface key), limit (deg) and what holds beyond it."""

    name: str
    limit_deg: float
    beyond: str
    siad_only: bool = False  # applies only while the SIAD is inflating or inflated


def model_ranges(static_model: str, cmq_limit_deg: float, with_siad: bool) -> tuple[ModelRange, ...]:
    """The ranges of a case: its static model, the C_mq table's end (deg), and whether it has a SIAD."""
    linear_limit = StaticShape.aeroshell().linear_range_deg(LINEAR_TOLERANCE)
    ranges = [
        ModelRange(
            "cmq_table",
            float(cmq_limit_deg),
            f"C_mq is held at its |alpha| = {cmq_limit_deg:g} deg value: the table ends there",
        )
    ]
    if static_model == "linear":
        ranges.append(
            ModelRange(
                "linear_static",
                linear_limit,
                "the linear static moment of Eq. 4 departs by more than 10 % from modified Newtonian",
            )
        )
    else:
        ranges.append(
            ModelRange(
                "newtonian_static",
                NEWTONIAN_LIMIT_DEG,
                "forebody-only Newtonian moment: the backshell faces the flow, not modelled",
            )
        )
        if with_siad:
            ranges.append(
                ModelRange(
                    "siad_static_extrapolation",
                    linear_limit,
                    "SIAD C_m(alpha) is the aeroshell's Newtonian shape scaled to the SIAD slope, no data",
                    siad_only=True,
                )
            )
    return tuple(ranges)


def ranges_left(alpha: float, ranges: tuple[ModelRange, ...], siad_active: bool = True) -> list[ModelRange]:
    """The ranges that |alpha| (rad) is outside of at this instant."""
    magnitude = abs(alpha) / DEG
    return [r for r in ranges if magnitude > r.limit_deg and (siad_active or not r.siad_only)]


@dataclass
class RangeExcursion:
    """What a run did beyond one range (None/False while it stayed inside)."""

    name: str
    limit_deg: float
    beyond: str
    exceeded: bool = False
    first_time_s: float | None = None
    first_mach: float | None = None
    max_abs_alpha_deg: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "limit_deg": self.limit_deg,
            "exceeded": self.exceeded,
            "first_time_s": self.first_time_s,
            "first_mach": self.first_mach,
            "max_abs_alpha_deg": self.max_abs_alpha_deg,
            "beyond": self.beyond,
        }


class RangeMonitor:
    """Follows |alpha| sample by sample; update() returns the ranges left at this sample for
    the first time (the graph publishes MODEL_RANGE_EXCEEDED for each)."""

    def __init__(self, ranges: tuple[ModelRange, ...]):
        self.ranges = ranges
        self.excursions = {r.name: RangeExcursion(r.name, r.limit_deg, r.beyond) for r in ranges}
        self.max_abs_alpha_deg = 0.0
        self._last: tuple[float, float, float] | None = None  # (t, mach, |alpha| deg)

    def update(
        self,
        t: float,
        mach: float,
        alpha: float,
        siad_active: bool = True,
        peaks: list[tuple[float, float]] | None = None,
    ) -> list[ModelRange]:
        """Sample (t s, mach, alpha rad); `peaks` (t, alpha) between the last sample and this one."""
        if not math.isfinite(alpha):
            return []
        magnitude = abs(alpha) / DEG
        inner = [(tp, abs(ap) / DEG) for tp, ap in (peaks or []) if math.isfinite(ap)]
        self.max_abs_alpha_deg = max([self.max_abs_alpha_deg, magnitude] + [m for _, m in inner])
        new = []
        for r in self.ranges:
            if r.siad_only and not siad_active:
                continue
            e = self.excursions[r.name]
            highest = max([magnitude] + [m for _, m in inner])
            if highest <= r.limit_deg:
                continue
            e.max_abs_alpha_deg = max(e.max_abs_alpha_deg or 0.0, highest)
            if not e.exceeded:
                e.exceeded = True
                e.first_time_s, e.first_mach = self._first(r.limit_deg, t, mach, magnitude, inner)
                new.append(r)
        self._last = (t, mach, magnitude)
        return new

    def _first(
        self, limit: float, t: float, mach: float, magnitude: float, inner: list[tuple[float, float]]
    ) -> tuple[float, float]:
        last = self._last
        beyond_peaks = [tp for tp, m in inner if m > limit]
        if last is None:
            return t, mach
        t0, m0, a0 = last
        if beyond_peaks and not magnitude > limit:
            tp = beyond_peaks[0]
        elif magnitude > limit and a0 <= limit and magnitude != a0:
            tp = t0 + (limit - a0) / (magnitude - a0) * (t - t0)
            if beyond_peaks:
                tp = min(tp, beyond_peaks[0])
        else:
            tp = t
        w = 0.0 if t == t0 else (tp - t0) / (t - t0)
        return tp, m0 + w * (mach - m0)

    def summary(self) -> list[dict[str, Any]]:
        return [self.excursions[r.name].as_dict() for r in self.ranges]


def range_report(
    time: Any,
    mach: Any,
    alpha: Any,
    ranges: tuple[ModelRange, ...],
    siad_active: Any = None,
    peak_time: Any = None,
    peak_alpha: Any = None,
) -> list[dict[str, Any]]:
    """RangeMonitor's summary of a sampled history (alpha rad; siad_active per sample; the exact
    peaks of the integrator, if known, placed between their samples)."""
    t = np.asarray(time, dtype=float)
    a = np.asarray(alpha, dtype=float)
    m = np.asarray(mach, dtype=float)
    active = np.ones(t.size, dtype=bool) if siad_active is None else np.asarray(siad_active, dtype=bool)
    limit = min((r.limit_deg for r in ranges), default=math.inf)
    monitor = RangeMonitor(ranges)
    pt = np.empty(0) if peak_time is None else np.asarray(peak_time, dtype=float)
    pa = np.empty(0) if peak_alpha is None else np.asarray(peak_alpha, dtype=float)
    # only the samples (and peaks) at or beyond the smallest limit can change the report
    candidates = np.nonzero(np.abs(a) / DEG > limit)[0]
    peak_slots = np.searchsorted(t, pt[np.abs(pa) / DEG > limit]) if pt.size else np.empty(0, dtype=int)
    slots = sorted(set(candidates.tolist()) | set(int(s) for s in peak_slots if s < t.size))
    monitor.max_abs_alpha_deg = float(np.max(np.abs(a))) / DEG if a.size else 0.0
    for i in slots:
        if i > 0:
            monitor._last = (float(t[i - 1]), float(m[i - 1]), abs(float(a[i - 1])) / DEG)
        lo = float(t[i - 1]) if i > 0 else -math.inf
        first, last = np.searchsorted(pt, lo, side="right"), np.searchsorted(pt, t[i], side="left")
        inner = [(float(pt[j]), float(pa[j])) for j in range(first, last)]
        monitor.update(float(t[i]), float(m[i]), float(a[i]), bool(active[i]), inner)
    return monitor.summary()

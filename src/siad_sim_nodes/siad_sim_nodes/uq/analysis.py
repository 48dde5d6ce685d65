"""Statistics of a uq run: percentiles, one-at-a-time (tornado) and Sobol sensitivities.

A case that never reached 10 deg before the run's Mach floor (0.8) has no M_alpha=10; it
counts as below the floor (the figure of merit is "at most 0.8"), so percentiles stay
defined and say "< 0.8" when they fall among such cases.

First-order Sobol indices S_i = Var(E[Y | X_i]) / Var(Y) are estimated from the Latin
hypercube sample itself ("given data", Plischke 2010, Reliab. Eng. Syst. Saf. 95): the
sample is cut into BINS equiprobable bins of X_i (a choice input: one bin per category),
Var(E[Y | X_i]) is the count-weighted variance of the bin means, less its expected value
for an input without effect, Var(Y) (B - 1) / N, and clipped at 0. With N = 2000 and 20
bins that noise floor is 0.0095; an index below ~0.02 is indistinguishable from none.
The C_mq factors vary across `table_variants` sets only, so their bins hold few distinct
values (documented in docs/uq.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

PERCENTILES = (5, 50, 95)
BINS = 20
FLOOR = 0.8  # the run's Mach floor (EndConditions.mach_floor)
FIGURES = ("mach_alpha_10", "mach_alpha_10_envelope")


def values(cases, figure: str) -> np.ndarray:
    """The figure of merit of each case, never-reached as the floor."""
    return np.array([FLOOR if getattr(c, figure) is None else float(getattr(c, figure)) for c in cases])


def percentiles(cases, figure: str) -> dict[str, Any]:
    y = values(cases, figure)
    never = sum(1 for c in cases if getattr(c, figure) is None)
    out: dict[str, Any] = {f"p{p}": float(np.percentile(y, p)) for p in PERCENTILES}
    out.update({"mean": float(np.mean(y)), "std": float(np.std(y)), "never": never, "cases": len(cases)})
    for p in PERCENTILES:
        if out[f"p{p}"] <= FLOOR:
            out[f"p{p}"] = None  # below the floor: "< 0.8"
    return out


def oat(nominal, oat_cases, figure: str) -> list[dict[str, Any]]:
    """Tornado rows, largest swing first: per input, the figure at each end and the swing."""
    base = getattr(nominal, figure)
    rows: dict[str, dict[str, Any]] = {}
    for c in oat_cases:
        row = rows.setdefault(c.varied, {"input": c.varied, "ends": []})
        row["ends"].append((c.values[c.varied], getattr(c, figure)))
    out = []
    for row in rows.values():
        ys = [FLOOR if y is None else y for _, y in row["ends"]]
        row["nominal"] = base
        row["low"], row["high"] = row["ends"][0], row["ends"][-1]
        row["swing"] = float(max(ys) - min(ys))
        row["deltas"] = [None if base is None else float(y - base) for y in ys]
        out.append(row)
    return sorted(out, key=lambda r: -r["swing"])


def sobol_first_order(samples, figure: str, names, categorical) -> dict[str, float]:
    """Given-data first-order Sobol indices (module docstring)."""
    y = values(samples, figure)
    n = y.size
    total = float(np.var(y))
    out = {}
    for name in names:
        x = [c.values[name] for c in samples]
        if categorical(name):
            labels = np.array([str(v) for v in x])
            groups = [y[labels == key] for key in np.unique(labels)]
        else:
            xs = np.asarray(x, dtype=float)
            order = np.argsort(xs, kind="stable")
            groups = [y[chunk] for chunk in np.array_split(order, min(BINS, n))]
        groups = [g for g in groups if g.size]
        if total <= 0.0 or len(groups) < 2:
            out[name] = 0.0
            continue
        means = np.array([g.mean() for g in groups])
        weights = np.array([g.size for g in groups], dtype=float) / n
        between = float(np.sum(weights * (means - y.mean()) ** 2))
        noise = total * (len(groups) - 1) / n
        out[name] = max(0.0, (between - noise) / total)
    return out


def inside(band_low: float | None, band_high: float | None, value: float) -> bool:
    lo = -math.inf if band_low is None else band_low
    hi = -math.inf if band_high is None else band_high
    return lo <= value <= hi

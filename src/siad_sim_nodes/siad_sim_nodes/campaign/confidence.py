"""Confidence bounds on a campaign's pass rate: k of n runs passed.

Two bounds, each named in the report (both at 95 %):

- Wilson score interval, two-sided (Wilson 1927): with p = k/n and z = Phi^-1(1 - alpha/2),

      center    = (p + z^2 / (2n)) / (1 + z^2 / n)
      half      = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))
      [low, high] = [center - half, center + half]   (clipped to [0, 1] against rounding)

- Clopper-Pearson ("exact") lower bound, one-sided (Clopper & Pearson 1934): the smallest
  true pass rate that is not rejected at level alpha by k or more passes in n runs,

      low = Beta^-1(alpha; k, n - k + 1)   (low = 0 for k = 0),

  i.e. P(X >= k | n, low) = alpha for X ~ Binomial(n, low); for k = n it is alpha^(1/n).
  It is the bound a reviewer signs: "the pass rate is at least `low` with 95 % confidence".
"""

from __future__ import annotations

import math

CONFIDENCE = 0.95
WILSON_NAME = "Wilson score interval, two-sided 95 %"
CLOPPER_PEARSON_NAME = "Clopper-Pearson exact lower bound, one-sided 95 %"


def _check(passed: int, runs: int, confidence: float) -> None:
    if not (isinstance(runs, int) and isinstance(passed, int) and 0 <= passed <= runs):
        raise ValueError(f"passed={passed!r}, runs={runs!r}: accepted are integers 0 <= passed <= runs")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence={confidence!r}: accepted is a number in (0, 1)")


def wilson_interval(passed: int, runs: int, confidence: float = CONFIDENCE) -> tuple[float, float] | None:
    """The two-sided Wilson score interval of the pass rate (None without runs)."""
    _check(passed, runs, confidence)
    if runs == 0:
        return None
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + confidence / 2.0))
    n, p = float(runs), passed / runs
    denominator = 1.0 + z * z / n
    center = (p + z * z / (2.0 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    return max(0.0, center - half), min(1.0, center + half)


def clopper_pearson_lower(passed: int, runs: int, confidence: float = CONFIDENCE) -> float | None:
    """The one-sided Clopper-Pearson lower bound of the pass rate (None without runs)."""
    _check(passed, runs, confidence)
    if runs == 0:
        return None
    if passed == 0:
        return 0.0
    from scipy.stats import beta

    return float(beta.ppf(1.0 - confidence, passed, runs - passed + 1))


def pass_rate_bounds(passed: int, runs: int) -> dict:
    """The report's `pass_rate` entry: the estimate and both named bounds."""
    wilson = wilson_interval(passed, runs)
    return {
        "passed": passed,
        "runs": runs,
        "estimate": passed / runs if runs else None,
        "wilson_95": {
            "method": WILSON_NAME,
            "low": wilson[0] if wilson else None,
            "high": wilson[1] if wilson else None,
        },
        "clopper_pearson_95_lower": {
            "method": CLOPPER_PEARSON_NAME,
            "low": clopper_pearson_lower(passed, runs),
        },
    }

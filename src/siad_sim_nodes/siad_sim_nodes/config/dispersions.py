"""Monte Carlo dispersions: which scenario values vary from run to run, and how.

    dispersions:
      atmosphere: {density_scale: {dist: normal, sigma: 0.05}}
      initial:    {alpha_deg: {dist: normal, sigma: 1.0}, alpha_dot_deg: {dist: uniform, min: -2, max: 2}}
      damping:    {scale: {dist: normal, sigma: 0.1}, delta_mach: {dist: normal, sigma: 0.1}}
      sensors:
        mach:  {bias: {dist: normal, sigma: 0.01}, scale_factor_error: {dist: normal, sigma: 0.002}}
        alpha: {bias: {dist: normal, sigma: 0.3}}

Distributions:
- normal: sigma (>= 0, required), mean (default: the scenario's nominal value
  of that parameter), optional min/max. Draws are clipped to [min, max] and to
  the parameter's accepted range (e.g. damping.scale to [0, 10]).
- uniform: min and max (required, min <= max, inside the parameter's range).

Seeding: the value of parameter P in run i comes from its own numpy Generator
seeded with (scenario seed, i, crc32(P)), so adding, removing or reordering
another dispersion never changes P's draws, and run i is the same whatever
the number of runs or jobs.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError
from . import schema
from .values import mapping, number, text


def _domain(param) -> tuple[float, float]:
    """A dispersible parameter's accepted range as closed bounds (open ones nudged inside)."""
    low = -math.inf if param.low is None else param.low
    high = math.inf if param.high is None else param.high
    if param.low_open:
        low = math.nextafter(low, math.inf)
    if param.high_open:
        high = math.nextafter(high, -math.inf)
    return low, high


# dispersible parameter -> accepted range: the schema's (config/schema.py, `dispersible`)
DOMAINS = {key: _domain(schema.param(key)) for key in schema.DISPERSIBLE}
DISTRIBUTIONS = ("normal", "uniform")
SPEC_KEYS = ("dist", "mean", "sigma", "min", "max")


@dataclass(frozen=True)
class Distribution:
    path: str  # dotted scenario path of the parameter
    dist: str
    low: float  # clip / uniform bounds (already intersected with the domain)
    high: float
    mean: float = 0.0
    sigma: float = 0.0

    def draw(self, seed: int, run: int) -> float:
        rng = np.random.default_rng([int(seed), int(run), zlib.crc32(self.path.encode())])
        if self.dist == "uniform":
            return float(rng.uniform(self.low, self.high)) if self.high > self.low else self.low
        value = self.mean + self.sigma * float(rng.standard_normal())
        return float(min(max(value, self.low), self.high))


@dataclass(frozen=True)
class Dispersions:
    items: tuple = ()

    def draw(self, seed: int, run: int) -> dict:
        return {d.path: d.draw(seed, run) for d in self.items}

    @property
    def paths(self) -> list[str]:
        return [d.path for d in self.items]


def _nominal(base, path: str):
    """The nominal value of PATH in the base run (None for a null such as damping.cmq_max)."""
    return base.values[path]


def _tree(value, key: str, prefix: str):
    """Walk the nested mapping down to distribution specs; yields (path, spec)."""
    children = sorted({p[len(prefix) :].split(".")[0] for p in DOMAINS if p.startswith(prefix)})
    value = mapping(value, key, children)
    for name, item in value.items():
        path = prefix + name
        child_key = f"{key}.{name}"
        if path in DOMAINS:
            yield path, mapping(item, child_key, SPEC_KEYS)
        else:
            yield from _tree(item, child_key, path + ".")


def parse_distribution(path: str, spec: dict, key: str, base) -> Distribution:
    if "dist" not in spec:
        raise ConfigurationError(f"{key}.dist: missing; accepted are {', '.join(DISTRIBUTIONS)}")
    dist = text(spec["dist"], f"{key}.dist", DISTRIBUTIONS)
    lo_domain, hi_domain = DOMAINS[path]
    low = number(spec["min"], f"{key}.min") if "min" in spec else None
    high = number(spec["max"], f"{key}.max") if "max" in spec else None
    if low is not None and high is not None and low > high:
        raise ConfigurationError(f"{key}: min={low:g} > max={high:g}; accepted is min <= max")
    for bound, name in ((low, "min"), (high, "max")):
        if bound is not None and not lo_domain <= bound <= hi_domain:
            raise ConfigurationError(
                f"{key}.{name}={bound:g}: outside the accepted range of "
                f"{path}, [{lo_domain:g}, {hi_domain:g}]"
            )
    if dist == "uniform":
        for name in ("mean", "sigma"):
            if name in spec:
                raise ConfigurationError(
                    f"{key}.{name}: not a parameter of dist uniform; accepted are min and max"
                )
        if low is None or high is None:
            raise ConfigurationError(
                f"{key}.{'min' if low is None else 'max'}: missing; accepted for dist uniform are min and max"
            )
        return Distribution(path, dist, low, high)
    if "sigma" not in spec:
        raise ConfigurationError(f"{key}.sigma: missing; accepted for dist normal is sigma >= 0")
    sigma = number(spec["sigma"], f"{key}.sigma")
    if sigma < 0.0:
        raise ConfigurationError(f"{key}.sigma={sigma:g}: accepted is a number >= 0")
    if "mean" in spec:
        mean = number(spec["mean"], f"{key}.mean")
    else:
        mean = _nominal(base, path)
        if mean is None:
            raise ConfigurationError(
                f"{key}.mean: missing; {path} has no nominal value (null), so accepted for "
                "dist normal is an explicit mean"
            )
        mean = float(mean)
    low = lo_domain if low is None else low
    high = hi_domain if high is None else high
    if not low <= mean <= high:
        raise ConfigurationError(f"{key}.mean={mean:g}: accepted is a mean inside [{low:g}, {high:g}]")
    return Distribution(path, dist, low, high, mean, sigma)


def parse_dispersions(value, base) -> Dispersions:
    """Dispersions from the scenario's `dispersions` mapping (None: no dispersions)."""
    if value is None:
        return Dispersions()
    items = [
        parse_distribution(path, spec, f"dispersions.{path}", base)
        for path, spec in _tree(value, "dispersions", "")
    ]
    return Dispersions(tuple(sorted(items, key=lambda d: d.path)))

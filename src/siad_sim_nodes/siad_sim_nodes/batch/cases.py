"""Case sets of the batch engine: sweep grids (paper Figs. 10-13) and random cases."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..core import CaseConfig, DampingParameterization
from ..errors import ConfigurationError

# the four parameterizations of the paper (Figs. 10-13) and the ranges drawn from
RANDOM_RANGES = {
    "cmq_max": (0.1, 3.0),
    "scale": (0.0, 2.0),
    "delta_mach": (-0.5, 1.5),
    "delta_alpha_deg": (0.0, 5.0),
}
SIADS = ("isotensoid", "tension_cone")


def random_cases(count: int, seed: int = 20240611, base: CaseConfig | None = None):
    """count cases: a random SIAD, a random parameterization, a random value in its range."""
    rng = np.random.default_rng(seed)
    base = base or CaseConfig()
    names = list(RANDOM_RANGES)
    cases = []
    for _ in range(int(count)):
        siad = SIADS[int(rng.integers(len(SIADS)))]
        name = names[int(rng.integers(len(names)))]
        low, high = RANDOM_RANGES[name]
        value = float(rng.uniform(low, high))
        cases.append(replace(base, siad=siad, damping=DampingParameterization(**{name: value})))
    return cases


PARAMETERS = {
    # command-line name: (DampingParameterization field, accepted range, paper figure)
    "cmq-max": ("cmq_max", (-1.0, 10.0), "Fig. 10"),
    "cmq-scale": ("scale", (0.0, 10.0), "Fig. 11"),
    "cmq-dmach": ("delta_mach", (-3.0, 3.0), "Fig. 12"),
    "cmq-dalpha": ("delta_alpha_deg", (0.0, 20.0), "Fig. 13"),
}


def damping_for(
    parameter: str, value: float, base: DampingParameterization | None = None
) -> DampingParameterization:
    """The parameterization with one of the four parameters set to value."""
    if parameter not in PARAMETERS:
        raise ConfigurationError(f"sweep parameter {parameter!r}: accepted are {', '.join(PARAMETERS)}")
    field, (low, high), _ = PARAMETERS[parameter]
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigurationError(f"{parameter} value {value!r}: accepted is a number in [{low}, {high}]")
    return replace(base or DampingParameterization(), **{field: value})


def sweep_cases(parameter: str, values, siads, base: CaseConfig | None = None):
    """The CaseConfigs of a sweep, in (siad, value) order."""
    base = base or CaseConfig()
    if not values:
        raise ConfigurationError(f"sweep {parameter}: no values given; accepted is a list of numbers")
    return [
        (siad, value, replace(base, siad=siad, damping=damping_for(parameter, value, base.damping)))
        for siad in siads
        for value in values
    ]

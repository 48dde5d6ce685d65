"""The uq input file: declared uncertainties, each with a distribution and its basis.

Read with the bounded YAML reader; strict: unknown keys, missing bases, impossible ranges
and values outside what the model accepts are ConfigurationErrors naming the file and the
key (exit status 2). The packaged default, default_uncertainties.yaml, documents the format.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from ..core import CaseConfig
from ..core.reconstruction import TableVariant
from ..core.vehicle import MASS_READINGS
from ..errors import ConfigurationError
from ..yamlio import load_yaml_file

DEFAULT_SPEC = "default_uncertainties.yaml"
TOP_LEVEL = ("cases_per_siad", "seed", "siads", "table_variants", "inputs")
DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "sigma"),
    "triangular": ("low", "mode", "high"),
    "choice": ("values",),
}
OPTIONAL = {"normal": ("low", "high"), "choice": ("weights",)}
SIADS = ("isotensoid", "tension_cone")

# input name -> (nominal value, accepted range or accepted values, where it goes)
TABLE_FACTORS = (
    "cmq_shoulder_scale",
    "cmq_edge_scale",
    "cmq_core_width_scale",
    "siad_cm_alpha_scale",
    "siad_cl_alpha_scale",
    "aeroshell_cm_alpha_scale",
)
CMQ_FACTORS = TABLE_FACTORS[:3]
INPUTS: dict[str, tuple[Any, Any]] = {
    "density_scale": (1.0, (0.01, 10.0)),
    "initial_alpha_deg": (2.0, (-89.0, 89.0)),
    "initial_alpha_dot_deg": (0.0, (-1e3, 1e3)),
    "mass_reading": (MASS_READINGS[0], MASS_READINGS),
    "inflation_duration_s": (1.0, (0.0, 30.0)),
    "deploy_mach": (5.0, (0.5, 5.99)),
    **{name: (1.0, (0.05, 20.0)) for name in TABLE_FACTORS},
}


@dataclass(frozen=True)
class Uncertainty:
    """One declared input: its distribution's parameters and the basis of its range."""

    name: str
    distribution: str
    parameters: dict
    basis: str

    @property
    def categorical(self) -> bool:
        return self.distribution == "choice"

    @property
    def nominal(self) -> Any:
        return INPUTS[self.name][0]

    def quantile(self, u: float) -> Any:
        """The value at cumulative probability u in [0, 1) (inverse CDF; Latin hypercube)."""
        p = self.parameters
        if self.distribution == "uniform":
            return p["low"] + u * (p["high"] - p["low"])
        if self.distribution == "triangular":
            low, mode, high = p["low"], p["mode"], p["high"]
            if high == low:
                return low
            split = (mode - low) / (high - low)
            if u < split:
                return low + math.sqrt(u * (high - low) * (mode - low))
            return high - math.sqrt((1.0 - u) * (high - low) * (high - mode))
        if self.distribution == "normal":
            from scipy.stats import norm

            value = p["mean"] + p["sigma"] * float(norm.ppf(min(max(u, 1e-12), 1.0 - 1e-12)))
            return min(max(value, p.get("low", -math.inf)), p.get("high", math.inf))
        values, weights = p["values"], p.get("weights") or [1.0] * len(p["values"])
        total, acc = float(sum(weights)), 0.0
        for value, weight in zip(values, weights):
            acc += weight / total
            if u < acc:
                return value
        return values[-1]

    def extremes(self) -> list[Any]:
        """The one-at-a-time values of the tornado: the range's ends (normal: mean +- 2 sigma,
        clipped), every category of a choice."""
        p = self.parameters
        if self.distribution in ("uniform", "triangular"):
            return [p["low"], p["high"]]
        if self.distribution == "normal":
            return [self.quantile(0.02275), self.quantile(1.0 - 0.02275)]
        return list(p["values"])


@dataclass(frozen=True)
class UqSpec:
    """A uq run: the SIADs, cases per SIAD, seed, C_mq table variants and the inputs."""

    siads: tuple[str, ...]
    cases_per_siad: int
    seed: int
    table_variants: int
    inputs: tuple[Uncertainty, ...]
    source: str

    def input(self, name: str) -> Uncertainty | None:
        return next((u for u in self.inputs if u.name == name), None)

    def with_overrides(
        self, cases: int | None = None, seed: int | None = None, siads: list[str] | None = None
    ) -> UqSpec:
        return replace(
            self,
            cases_per_siad=self.cases_per_siad if cases is None else int(cases),
            seed=self.seed if seed is None else int(seed),
            siads=self.siads if siads is None else tuple(siads),
        )


def default_spec_path() -> Path:
    return Path(str(resources.files("siad_sim_nodes.uq").joinpath(DEFAULT_SPEC)))


def load_spec(path: str | Path | None = None) -> UqSpec:
    """The uq spec in the YAML file at path (default: the packaged default)."""
    source = Path(path) if path is not None else default_spec_path()
    data = load_yaml_file(source, "uq spec")
    where = f"uq spec {source}"
    if not isinstance(data, dict):
        raise ConfigurationError(f"{where}: accepted is a YAML mapping with keys {', '.join(TOP_LEVEL)}")
    unknown = sorted(set(data) - set(TOP_LEVEL))
    if unknown:
        raise ConfigurationError(f"{where}: {unknown[0]}: unknown key; accepted are {', '.join(TOP_LEVEL)}")
    cases = _integer(data.get("cases_per_siad", 2000), f"{where}: cases_per_siad", 1, 1_000_000)
    seed = _integer(data.get("seed", 0), f"{where}: seed", 0, 2**63 - 1)
    variants = _integer(data.get("table_variants", 64), f"{where}: table_variants", 1, 64)
    siads = data.get("siads", list(SIADS))
    if not isinstance(siads, list) or not siads or any(s not in SIADS for s in siads):
        raise ConfigurationError(f"{where}: siads={siads!r}: accepted is a list of {' and '.join(SIADS)}")
    inputs = data.get("inputs")
    if not isinstance(inputs, dict) or not inputs:
        raise ConfigurationError(f"{where}: inputs: accepted is a mapping of input names to distributions")
    parsed = tuple(_uncertainty(name, spec, f"{where}: inputs.{name}") for name, spec in inputs.items())
    return UqSpec(tuple(dict.fromkeys(siads)), cases, seed, variants, parsed, str(source))


def _integer(value: Any, where: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigurationError(f"{where}={value!r}: accepted is an integer in [{low}, {high}]")
    return value


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigurationError(f"{where}={value!r}: accepted is a finite number")
    return float(value)


def _uncertainty(name: str, spec: Any, where: str) -> Uncertainty:
    if name not in INPUTS:
        raise ConfigurationError(f"{where}: unknown input; accepted are {', '.join(INPUTS)}")
    if not isinstance(spec, dict):
        raise ConfigurationError(
            f"{where}: accepted is a mapping with distribution, its parameters and basis"
        )
    distribution = spec.get("distribution")
    if distribution not in DISTRIBUTIONS:
        raise ConfigurationError(
            f"{where}.distribution={distribution!r}: accepted are {', '.join(DISTRIBUTIONS)}"
        )
    required = DISTRIBUTIONS[distribution]
    allowed = set(required) | set(OPTIONAL.get(distribution, ())) | {"distribution", "basis"}
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise ConfigurationError(
            f"{where}.{unknown[0]}: unknown key; accepted are {', '.join(sorted(allowed))}"
        )
    missing = [k for k in required if k not in spec]
    if missing:
        raise ConfigurationError(f"{where}.{missing[0]}: missing; {distribution} needs {', '.join(required)}")
    basis = spec.get("basis")
    if not isinstance(basis, str) or not basis.strip():
        raise ConfigurationError(
            f"{where}.basis: missing; accepted is a sentence saying where the range comes from"
        )
    nominal, domain = INPUTS[name]
    parameters: dict[str, Any] = {}
    if distribution == "choice":
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise ConfigurationError(f"{where}.values: accepted is a non-empty list")
        categorical = isinstance(nominal, str)
        for v in values:
            ok = v in domain if categorical else (isinstance(v, int | float) and domain[0] <= v <= domain[1])
            if not ok:
                accepted = ", ".join(domain) if categorical else f"numbers in [{domain[0]}, {domain[1]}]"
                raise ConfigurationError(f"{where}.values: {v!r} is not accepted; accepted are {accepted}")
        parameters["values"] = list(values)
        if "weights" in spec:
            weights = spec["weights"]
            if (
                not isinstance(weights, list)
                or len(weights) != len(values)
                or any(_number(w, f"{where}.weights") < 0 for w in weights)
                or sum(weights) <= 0
            ):
                raise ConfigurationError(f"{where}.weights: accepted is one weight >= 0 per value, not all 0")
            parameters["weights"] = [float(w) for w in weights]
    else:
        if isinstance(nominal, str):
            raise ConfigurationError(f"{where}.distribution: {name} is categorical; accepted is choice")
        for key in spec:
            if key not in ("distribution", "basis"):
                parameters[key] = _number(spec[key], f"{where}.{key}")
        lo, hi = domain
        if distribution == "normal" and parameters["sigma"] < 0:
            raise ConfigurationError(f"{where}.sigma={parameters['sigma']!r}: accepted is a number >= 0")
        ends = [parameters[k] for k in ("low", "mode", "high", "mean") if k in parameters]
        if any(not lo <= x <= hi for x in ends):
            raise ConfigurationError(
                f"{where}: values outside [{lo}, {hi}], what the model accepts for {name}"
            )
        order = [parameters[k] for k in ("low", "mode", "high") if k in parameters]
        if order != sorted(order):
            raise ConfigurationError(f"{where}: accepted is low <= mode <= high (low <= high)")
    return Uncertainty(name, distribution, parameters, " ".join(basis.split()))


def apply(base: CaseConfig, values: dict[str, Any]) -> CaseConfig:
    """base with the input values set (names of INPUTS; missing ones stay nominal)."""
    tables = TableVariant(**{k: float(values[k]) for k in TABLE_FACTORS if k in values})
    initial = replace(
        base.initial,
        alpha_deg=float(values.get("initial_alpha_deg", base.initial.alpha_deg)),
        alpha_dot_deg=float(values.get("initial_alpha_dot_deg", base.initial.alpha_dot_deg)),
    )
    return replace(
        base,
        initial=initial,
        density_scale=float(values.get("density_scale", base.density_scale)),
        mass_reading=str(values.get("mass_reading", base.mass_reading)),
        inflation_duration=float(values.get("inflation_duration_s", base.inflation_duration)),
        deploy_mach=float(values.get("deploy_mach", base.deploy_mach)),
        tables=tables,
    )

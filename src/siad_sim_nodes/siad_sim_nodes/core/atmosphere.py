"""Mars atmosphere models: density, temperature, pressure and speed of sound.

Default: the NASA Glenn Research Center Mars model ("Mars Atmosphere Model -
Metric Units", NASA GRC Beginner's Guide to Aeronautics), with h in m:

    T [degC] = -31    - 0.000998 h    for h <  7000 m
    T [degC] = -23.4  - 0.00222  h    for h >= 7000 m
    p [kPa]  = 0.699 exp(-0.00009 h)
    rho      = p / (0.1921 (T + 273.1))        [kg/m^3]

The Glenn formula's 0.1921 kJ/(kg K) is the gas constant of the Mars CO2/N2/Ar
mixture; the speed of sound uses that same R = 192.1 J/(kg K) and a ratio of
specific heats gamma = 1.29 (CO2-dominated gas near 200-250 K), which gives
~233 m/s at 13.5 km, where Mach 6 is ~1400 m/s.

A tabulated (h, T, p, rho) profile can replace the formula (for example a
MarsGRAM average), and every model takes a density scale factor for dispersions:
the scale multiplies density only, not temperature, so Mach is unaffected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigurationError
from .tables import read_table

GAS_CONSTANT = 192.1
"""Specific gas constant of the Mars atmosphere, J/(kg K) (Glenn model's 0.1921 kJ/(kg K))."""

GAMMA = 1.29
"""Ratio of specific heats of the Mars atmosphere, 1."""


@dataclass(frozen=True)
class AtmosphereSample:
    """Atmospheric state at one altitude (SI units)."""

    temperature: float  # K
    pressure: float  # Pa
    density: float  # kg/m^3
    speed_of_sound: float  # m/s


class Atmosphere(Protocol):
    """Anything that gives the atmospheric state at an altitude (m)."""

    def __call__(self, altitude: float) -> AtmosphereSample: ...


def speed_of_sound(temperature: float) -> float:
    """Speed of sound sqrt(gamma R T) in m/s for a temperature in K."""
    return math.sqrt(GAMMA * GAS_CONSTANT * temperature)


class GlennMarsAtmosphere:
    """NASA Glenn Mars atmosphere (formula in the module docstring).

    density_scale multiplies the density (1 = nominal). Altitudes in m.
    """

    name = "glenn"

    def __init__(self, density_scale: float = 1.0):
        if not (math.isfinite(density_scale) and density_scale > 0.0):
            raise ConfigurationError(
                f"atmosphere density_scale={density_scale!r}: accepted is a finite number > 0"
            )
        self.density_scale = float(density_scale)

    def __call__(self, altitude: float) -> AtmosphereSample:
        """Atmospheric state at altitude (m)."""
        if altitude < 7000.0:
            t_celsius = -31.0 - 0.000998 * altitude
        else:
            t_celsius = -23.4 - 0.00222 * altitude
        pressure_kpa = 0.699 * math.exp(-0.00009 * altitude)
        density = pressure_kpa / (0.1921 * (t_celsius + 273.1)) * self.density_scale
        temperature = t_celsius + 273.15
        return AtmosphereSample(
            temperature=temperature,
            pressure=pressure_kpa * 1000.0,
            density=density,
            speed_of_sound=speed_of_sound(temperature),
        )


class TabulatedAtmosphere:
    """Atmosphere interpolated linearly in a tabulated (h, T, p, rho) profile.

    Columns: altitude_m, temperature_K, pressure_Pa, density_kg_m3, with altitude
    strictly increasing. Density and pressure are interpolated in log space
    (they are near-exponential in h); temperature linearly. Outside the table the
    end values are held and a ConfigurationError is raised if the altitude is
    more than `extrapolation_margin` (m) beyond either end.
    """

    name = "tabulated"

    def __init__(
        self,
        altitude: ArrayLike,
        temperature: ArrayLike,
        pressure: ArrayLike,
        density: ArrayLike,
        density_scale: float = 1.0,
        source: str = "user table",
        extrapolation_margin: float = 0.0,
    ):
        h = np.asarray(altitude, dtype=float)
        arrays = [np.asarray(a, dtype=float) for a in (temperature, pressure, density)]
        if h.ndim != 1 or h.size < 2 or any(a.shape != h.shape for a in arrays):
            raise ConfigurationError(
                f"atmosphere table {source}: needs at least two rows of h, T, p, rho of equal length"
            )
        if not np.all(np.diff(h) > 0):
            raise ConfigurationError(f"atmosphere table {source}: altitude must be strictly increasing")
        if any(not np.all(a > 0) for a in arrays):
            raise ConfigurationError(f"atmosphere table {source}: T, p and rho must be > 0")
        if not (math.isfinite(density_scale) and density_scale > 0.0):
            raise ConfigurationError(
                f"atmosphere density_scale={density_scale!r}: accepted is a finite number > 0"
            )
        self._h = h
        self._t = arrays[0]
        self._log_p = np.log(arrays[1])
        self._log_rho = np.log(arrays[2])
        self.density_scale = float(density_scale)
        self.source = source
        self.extrapolation_margin = float(extrapolation_margin)

    @classmethod
    def from_csv(cls, path: str | Path, density_scale: float = 1.0) -> TabulatedAtmosphere:
        """Load a profile CSV with columns altitude_m, temperature_K, pressure_Pa, density_kg_m3."""
        table = read_table(
            path, required_columns=("altitude_m", "temperature_K", "pressure_Pa", "density_kg_m3")
        )
        return cls(
            table.column("altitude_m"),
            table.column("temperature_K"),
            table.column("pressure_Pa"),
            table.column("density_kg_m3"),
            density_scale=density_scale,
            source=str(path),
        )

    def __call__(self, altitude: float) -> AtmosphereSample:
        """Atmospheric state at altitude (m)."""
        lo, hi = self._h[0] - self.extrapolation_margin, self._h[-1] + self.extrapolation_margin
        if not lo <= altitude <= hi:
            raise ConfigurationError(
                f"altitude {altitude:.1f} m is outside the atmosphere table {self.source} "
                f"({self._h[0]:.1f} to {self._h[-1]:.1f} m)"
            )
        temperature = float(np.interp(altitude, self._h, self._t))
        pressure = math.exp(float(np.interp(altitude, self._h, self._log_p)))
        density = math.exp(float(np.interp(altitude, self._h, self._log_rho))) * self.density_scale
        return AtmosphereSample(temperature, pressure, density, speed_of_sound(temperature))


class ConstantAtmosphere:
    """Uniform atmosphere (ballistic-range conditions): the same state at every altitude."""

    name = "constant"

    def __init__(self, density: float, temperature: float = 288.15):
        if not (math.isfinite(density) and density > 0.0):
            raise ConfigurationError(f"density={density!r}: accepted is a finite number > 0 kg/m^3")
        if not (math.isfinite(temperature) and temperature > 0.0):
            raise ConfigurationError(f"temperature={temperature!r}: accepted is a number > 0 K")
        self._sample = AtmosphereSample(
            temperature, density * GAS_CONSTANT * temperature, density, speed_of_sound(temperature)
        )

    def __call__(self, altitude: float) -> AtmosphereSample:
        return self._sample


def make_atmosphere(model: str = "glenn", density_scale: float = 1.0, table: str | None = None) -> Atmosphere:
    """Build an atmosphere by name: "glenn" (default) or "tabulated" (needs `table`, a CSV path)."""
    if model == "glenn":
        return GlennMarsAtmosphere(density_scale)
    if model == "tabulated":
        if not table:
            raise ConfigurationError("atmosphere model 'tabulated' needs a table: path to a CSV")
        return TabulatedAtmosphere.from_csv(table, density_scale)
    raise ConfigurationError(f"atmosphere model {model!r}: accepted are 'glenn' and 'tabulated'")

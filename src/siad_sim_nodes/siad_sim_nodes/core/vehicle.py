"""The entry vehicle: aeroshell, SIAD options, inflation and the blended aero state.

Sources: the paper's Table 2 (aeroshell: 70 deg sphere-cone, d = 4.7 m,
m = 3500 kg, Iyy = 3800 kg m^2, x_cg/d = 0.3) and Table 3 (SIAD mass
properties, stowed and inflated), SIAD diameters from Sec. II.C (~11 m
isotensoid, ~9.5 m tension cone, for a supersonic C_D A of ~105 m^2).

Decisions the paper leaves open, and why:
- Mass before deployment. The paper's isotensoid and tension-cone histories are
  identical before Mach 5, which needs identical mass properties, so the
  aeroshell's 3500 kg and 3800 kg m^2 are taken to include the stowed SIAD.
  Inflation adds the Table 3 increments, inflated minus stowed (isotensoid
  +6 kg, +114 kg m^2; tension cone +0 kg, +304 kg m^2).
- Inflation. It starts on the deploy command and lasts `inflation_duration`
  (1 s). Mass, Iyy and reference diameter interpolate linearly in the inflation
  fraction f = (t - t_deploy) / duration, clipped to [0, 1] (paper, Sec. II.C).
- Aerodynamics during inflation. The paper notes that the shape is uncertain
  and the coefficients cannot be predicted while the SIAD inflates. Every
  coefficient (C_D, C_L_alpha, C_m_alpha, C_mq) is therefore blended linearly in
  f between the aeroshell value and the SIAD-augmented value, and applied with
  the interpolated reference diameter. This is the simplest rule that is
  continuous and equals each configuration exactly at f = 0 and f = 1; the
  1 s transient is short against the ~2 s growth that sets M_alpha=10.
- The SIAD damping parameterizations apply to the SIAD-augmented coefficients
  only, so they phase in with f and do nothing before deployment.
- The other mass reading (`mass_reading="excludes_stowed_siad"`): the 3500 kg and
  3800 kg m^2 are the aeroshell alone, and the stowed SIAD of Table 3 is added to
  them before deployment (its histories before Mach 5 then differ by 1 %; an input
  of `siad-sim uq`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError
from .aerodynamics import StaticAeroTable
from .damping import DampingParameterization, PitchDampingModel
from .reconstruction import PACKAGED, TableVariant

CONFIG_AEROSHELL, CONFIG_INFLATING, CONFIG_SIAD = 0, 1, 2
MASS_READINGS = ("includes_stowed_siad", "excludes_stowed_siad")


@dataclass(frozen=True)
class MassProperties:
    mass: float  # kg
    iyy: float  # pitch moment of inertia, kg m^2


@dataclass(frozen=True)
class Aeroshell:
    """Rigid 70 deg sphere-cone aeroshell (paper Table 2)."""

    diameter: float = 4.7  # m
    mass: float = 3500.0  # kg, includes the stowed SIAD (see module docstring)
    iyy: float = 3800.0  # kg m^2
    xcg_over_d: float = 0.3  # 1
    half_angle_deg: float = 70.0  # deg
    bluntness: float = 0.5  # r_nose / r_base, 1
    table_file: str = "aeroshell_static.csv"


@dataclass(frozen=True)
class Siad:
    """A supersonic inflatable aerodynamic decelerator (paper Table 3 and Sec. II.C)."""

    name: str  # "isotensoid" or "tension_cone"
    diameter: float  # inflated reference diameter, m
    stowed: MassProperties
    inflated: MassProperties
    table_file: str


ISOTENSOID = Siad(
    "isotensoid", 11.0, MassProperties(36.0, 104.0), MassProperties(42.0, 218.0), "isotensoid_static.csv"
)
TENSION_CONE = Siad(
    "tension_cone", 9.5, MassProperties(40.0, 116.0), MassProperties(40.0, 420.0), "tension_cone_static.csv"
)
SIADS = {"isotensoid": ISOTENSOID, "tension_cone": TENSION_CONE}
SIAD_ALIASES = {
    "iso": "isotensoid",
    "isotensoid": "isotensoid",
    "tc": "tension_cone",
    "tension_cone": "tension_cone",
    "tension-cone": "tension_cone",
    "none": None,
    "aeroshell": None,
}


def resolve_siad(name: str | None) -> Siad | None:
    """Siad for a name or alias (iso, tc, none); ConfigurationError if unknown."""
    if name is None:
        return None
    key = str(name).strip().lower()
    if key not in SIAD_ALIASES:
        raise ConfigurationError(f"siad {name!r}: accepted are iso (isotensoid), tc (tension_cone) and none")
    canonical = SIAD_ALIASES[key]
    return SIADS[canonical] if canonical else None


def inflation_fraction(time: float, deploy_time: float | None, duration: float) -> float:
    """Inflation fraction f in [0, 1] at time (s) for a deploy command at deploy_time (s)."""
    if deploy_time is None or time <= deploy_time:
        return 0.0
    if duration <= 0.0:
        return 1.0
    return min((time - deploy_time) / duration, 1.0)


@dataclass(frozen=True)
class AeroState:
    """Everything the trajectory and pitch equations need at one instant.

    cmq_slice holds C_mq (1) on the damping model's alpha grid
    (`Vehicle.damping.alpha_grid_deg`) at this Mach and configuration.
    """

    configuration: int  # CONFIG_AEROSHELL, CONFIG_INFLATING or CONFIG_SIAD
    inflation_fraction: float  # 1
    cd: float  # 1
    cl_alpha: float  # 1/rad
    cm_alpha: float  # 1/rad
    reference_diameter: float  # m
    reference_area: float  # m^2
    mass: float  # kg
    iyy: float  # kg m^2
    cmq_slice: np.ndarray  # 1, on the alpha grid


@dataclass(frozen=True)
class AeroArrays:
    """AeroState fields as arrays over trajectory nodes; cmq_slice has shape (nodes, alpha grid)."""

    configuration: np.ndarray
    inflation_fraction: np.ndarray
    cd: np.ndarray
    cl_alpha: np.ndarray
    cm_alpha: np.ndarray
    reference_diameter: np.ndarray
    reference_area: np.ndarray
    mass: np.ndarray
    iyy: np.ndarray
    cmq_slice: np.ndarray

    def at(self, i: int) -> AeroState:
        return AeroState(
            int(self.configuration[i]),
            float(self.inflation_fraction[i]),
            float(self.cd[i]),
            float(self.cl_alpha[i]),
            float(self.cm_alpha[i]),
            float(self.reference_diameter[i]),
            float(self.reference_area[i]),
            float(self.mass[i]),
            float(self.iyy[i]),
            self.cmq_slice[i].copy(),
        )


class Vehicle:
    """Aeroshell plus an optional SIAD with its damping parameterization.

    tables: the reconstructed tables' variant (default: the packaged tables); mass_reading:
    whether the aeroshell's 3500 kg / 3800 kg m^2 include the stowed SIAD (module docstring).
    base_mass and base_iyy are the vehicle's mass properties before deployment.
    """

    def __init__(
        self,
        siad: Siad | str | None = None,
        damping: DampingParameterization | None = None,
        inflation_duration: float = 1.0,
        aeroshell: Aeroshell | None = None,
        damping_model: PitchDampingModel | None = None,
        aeroshell_aero: StaticAeroTable | None = None,
        tables: TableVariant = PACKAGED,
        mass_reading: str = MASS_READINGS[0],
    ):
        self.siad = resolve_siad(siad) if isinstance(siad, str) or siad is None else siad
        if not (math.isfinite(inflation_duration) and 0.0 <= inflation_duration <= 30.0):
            raise ConfigurationError(
                f"inflation_duration={inflation_duration!r}: accepted is a number in [0, 30] s"
            )
        if mass_reading not in MASS_READINGS:
            raise ConfigurationError(
                f"mass_reading={mass_reading!r}: accepted are {', '.join(MASS_READINGS)}"
            )
        self.inflation_duration = float(inflation_duration)
        self.damping_parameters = damping or DampingParameterization()
        self.aeroshell = aeroshell or Aeroshell()
        self.tables = tables
        self.mass_reading = mass_reading
        self._damping_model = damping_model
        self.aeroshell_aero = aeroshell_aero or StaticAeroTable.from_file(self.aeroshell.table_file).scaled(
            cm_alpha=tables.aeroshell_cm_alpha_scale
        )
        self.siad_aero: StaticAeroTable | None = None
        if self.siad is not None:
            self.siad_aero = StaticAeroTable.from_file(self.siad.table_file).scaled(
                cm_alpha=tables.siad_cm_alpha_scale, cl_alpha=tables.siad_cl_alpha_scale
            )
        self.base_mass, self.base_iyy = self.aeroshell.mass, self.aeroshell.iyy
        if self.siad is not None and mass_reading == "excludes_stowed_siad":
            self.base_mass += self.siad.stowed.mass
            self.base_iyy += self.siad.stowed.iyy

    @property
    def damping(self) -> PitchDampingModel:
        """The C_mq model (built on first use: a trajectory alone does not need it)."""
        if self._damping_model is None:
            self._damping_model = PitchDampingModel.for_variant(self.tables)
        return self._damping_model

    @property
    def siad_name(self) -> str:
        return self.siad.name if self.siad else "none"

    def drag_terms(self, mach: float, fraction: float) -> tuple[float, float, float]:
        """(C_D, reference area m^2, mass kg) for the trajectory step; same blend as aero_state."""
        cd = self.aeroshell_aero.scalars(mach)[0]
        diameter, mass = self.aeroshell.diameter, self.base_mass
        if self.siad is not None and self.siad_aero is not None and fraction > 0.0:
            f = min(fraction, 1.0)
            cd += f * (self.siad_aero.scalars(mach)[0] - cd)
            diameter += f * (self.siad.diameter - diameter)
            mass += f * (self.siad.inflated.mass - self.siad.stowed.mass)
        return cd, math.pi * diameter * diameter / 4.0, mass

    def aero_arrays(self, mach: np.ndarray, fraction: np.ndarray) -> AeroArrays:
        """aero_state at many nodes at once (vectorized; identical blend)."""
        mach = np.asarray(mach, dtype=float)
        f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0)
        if self.siad is None:
            f = np.zeros_like(mach)
        shell = self.aeroshell
        cd, cl, cm = self.aeroshell_aero.arrays(mach)
        cmq = self.damping.aeroshell_slices(mach)
        diameter = np.full_like(mach, shell.diameter)
        mass = np.full_like(mach, self.base_mass)
        iyy = np.full_like(mach, self.base_iyy)
        configuration = np.full(mach.shape, CONFIG_AEROSHELL, dtype=int)
        if self.siad is not None and self.siad_aero is not None:
            active = np.nonzero(f > 0.0)[0]
            if active.size:
                fa = f[active]
                s_cd, s_cl, s_cm = self.siad_aero.arrays(mach[active])
                s_cmq = self.damping.siad_slices(mach[active], self.damping_parameters)
                cd[active] += fa * (s_cd - cd[active])
                cl[active] += fa * (s_cl - cl[active])
                cm[active] += fa * (s_cm - cm[active])
                cmq[active] += fa[:, None] * (s_cmq - cmq[active])
                diameter[active] += fa * (self.siad.diameter - shell.diameter)
                mass[active] += fa * (self.siad.inflated.mass - self.siad.stowed.mass)
                iyy[active] += fa * (self.siad.inflated.iyy - self.siad.stowed.iyy)
                configuration[active] = np.where(fa >= 1.0, CONFIG_SIAD, CONFIG_INFLATING)
        return AeroArrays(configuration, f, cd, cl, cm, diameter, np.pi * diameter**2 / 4.0, mass, iyy, cmq)

    def aero_state(self, mach: float, fraction: float) -> AeroState:
        """Blended aero and mass state at this Mach for inflation fraction f (see module doc)."""
        shell = self.aeroshell
        cd, cl, cm = self.aeroshell_aero.scalars(mach)
        cmq = self.damping.aeroshell_slice(mach)
        diameter, mass, iyy = shell.diameter, self.base_mass, self.base_iyy
        configuration = CONFIG_AEROSHELL
        if self.siad is not None and self.siad_aero is not None and fraction > 0.0:
            f = min(fraction, 1.0)
            s_cd, s_cl, s_cm = self.siad_aero.scalars(mach)
            s_cmq = self.damping.siad_slice(mach, self.damping_parameters)
            cd += f * (s_cd - cd)
            cl += f * (s_cl - cl)
            cm += f * (s_cm - cm)
            cmq = cmq + f * (s_cmq - cmq)
            diameter += f * (self.siad.diameter - diameter)
            mass += f * (self.siad.inflated.mass - self.siad.stowed.mass)
            iyy += f * (self.siad.inflated.iyy - self.siad.stowed.iyy)
            configuration = CONFIG_SIAD if f >= 1.0 else CONFIG_INFLATING
        return AeroState(
            configuration,
            float(fraction if self.siad else 0.0),
            cd,
            cl,
            cm,
            diameter,
            math.pi * diameter * diameter / 4.0,
            mass,
            iyy,
            cmq,
        )

"""Static aerodynamics of the aeroshell and of the two SIAD-aeroshell systems.

Aeroshell (70 deg sphere-cone, bluntness r_nose/r_base = 0.5): C_D and C_L_alpha
follow modified Newtonian theory, the paper's method (Grant's code, ref. 17),
with the stagnation pressure coefficient Cp_max from the Rayleigh pitot formula
(isentropic stagnation below Mach 1). Small-alpha forms, reference area
pi r_base^2 (see ../../shared/notes/physics.md):

    C_A = (Cp_max/2) { eps^2 [(1 - sin^4 d) cos^2 a + 0.5 cos^4 d sin^2 a]
                       + (1 - eps^2 cos^2 d)(2 sin^2 d cos^2 a + cos^2 d sin^2 a) }
    C_N = (Cp_max/2) [0.5 eps^2 cos^4 d + (1 - eps^2 cos^2 d) cos^2 d] sin 2a
    C_L = C_N cos a - C_A sin a,   C_D = C_A cos a + C_N sin a

The aeroshell C_m_alpha and the isotensoid and tension-cone coefficients come
from the tables in siad_sim_nodes/data/, whose headers give the provenance of
each column (the paper's sources, MER ballistic range and Hill's flexible-SIAD
database, are not public; the tables say how they were reconstructed).
Coefficients are per radian and referenced to the configuration's own
reference diameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .atmosphere import GAMMA
from .tables import MachTable, ScalarInterpolator, data_path, load_mach_table

STATIC_COLUMNS = ("cd", "cl_alpha", "cm_alpha")


def cp_max(mach: float, gamma: float = GAMMA) -> float:
    """Stagnation-point pressure coefficient, 1.

    Rayleigh pitot formula behind a normal shock for mach >= 1, isentropic
    stagnation for mach < 1; the two agree at mach = 1.
    """
    if mach <= 0.0:
        raise ValueError(f"mach={mach!r}: accepted is a number > 0")
    m2 = mach * mach
    if mach < 1.0:
        p0_over_p = (1.0 + 0.5 * (gamma - 1.0) * m2) ** (gamma / (gamma - 1.0))
    else:
        p0_over_p = (
            ((gamma + 1.0) ** 2 * m2 / (4.0 * gamma * m2 - 2.0 * (gamma - 1.0))) ** (gamma / (gamma - 1.0))
            * (1.0 - gamma + 2.0 * gamma * m2)
            / (gamma + 1.0)
        )
    return 2.0 / (gamma * m2) * (p0_over_p - 1.0)


def newtonian_sphere_cone(
    cp_stagnation: float, half_angle_deg: float, bluntness: float, alpha: float
) -> tuple[float, float]:
    """Modified Newtonian (C_A, C_N) of a blunted cone at angle of attack alpha (rad).

    half_angle_deg: cone half-angle, deg; bluntness: r_nose / r_base, 1.
    Small-alpha expressions (valid while alpha is below the cone half-angle).
    """
    d = math.radians(half_angle_deg)
    e2 = bluntness * bluntness
    sd, cd = math.sin(d), math.cos(d)
    sa, ca = math.sin(alpha), math.cos(alpha)
    k = 0.5 * cp_stagnation
    c_a = k * (
        e2 * ((1.0 - sd**4) * ca**2 + 0.5 * cd**4 * sa**2)
        + (1.0 - e2 * cd**2) * (2.0 * sd**2 * ca**2 + cd**2 * sa**2)
    )
    c_n = k * (0.5 * e2 * cd**4 + (1.0 - e2 * cd**2) * cd**2) * math.sin(2.0 * alpha)
    return c_a, c_n


def newtonian_lift_drag_slopes(
    mach: float, half_angle_deg: float = 70.0, bluntness: float = 0.5
) -> tuple[float, float]:
    """Zero-alpha C_D and lift slope C_L_alpha (1/rad) of a sphere-cone, modified Newtonian.

    C_L_alpha = dC_N/dalpha - C_A at alpha = 0, from the closed forms above.
    """
    cpm = cp_max(mach)
    c_a0, _ = newtonian_sphere_cone(cpm, half_angle_deg, bluntness, 0.0)
    d = math.radians(half_angle_deg)
    e2 = bluntness * bluntness
    cd = math.cos(d)
    c_n_alpha = cpm * (0.5 * e2 * cd**4 + (1.0 - e2 * cd**2) * cd**2)
    return c_a0, c_n_alpha - c_a0


@dataclass(frozen=True)
class StaticCoefficients:
    """Zero-alpha static aerodynamic coefficients of one configuration."""

    cd: float  # drag coefficient, 1
    cl_alpha: float  # lift slope, 1/rad
    cm_alpha: float  # pitching-moment slope about the cg, 1/rad


class StaticAeroTable:
    """Static coefficients versus Mach (linear interpolation, end values held)."""

    def __init__(self, table: MachTable):
        self.table = table
        self._mach = self.table.mach
        self._cd, self._cl, self._cm = (self.table.values[c] for c in STATIC_COLUMNS)
        self._scalar = ScalarInterpolator(self._mach, (self._cd, self._cl, self._cm))

    @classmethod
    def from_file(cls, file_name: str) -> StaticAeroTable:
        """Load siad_sim_nodes/data/<file_name>."""
        return cls(load_mach_table(str(data_path(file_name)), STATIC_COLUMNS))

    @classmethod
    def constant(cls, cd: float, cl_alpha: float, cm_alpha: float) -> StaticAeroTable:
        """Mach-independent coefficients (validation problems)."""
        mach = np.array([0.0, 100.0])
        values = {"cd": np.full(2, cd), "cl_alpha": np.full(2, cl_alpha), "cm_alpha": np.full(2, cm_alpha)}
        return cls(MachTable("constant", mach, values, {}))

    def __call__(self, mach: float) -> StaticCoefficients:
        return StaticCoefficients(*self._scalar(mach))

    def scalars(self, mach: float) -> list[float]:
        """[cd, cl_alpha, cm_alpha] at one Mach number."""
        return self._scalar(mach)

    def arrays(self, mach):
        """(cd, cl_alpha, cm_alpha) at mach; works on floats and numpy arrays."""
        return (
            np.interp(mach, self._mach, self._cd),
            np.interp(mach, self._mach, self._cl),
            np.interp(mach, self._mach, self._cm),
        )

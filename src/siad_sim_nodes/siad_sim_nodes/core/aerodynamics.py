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

Large angles of attack (the `newtonian` static model). The paper's Eq. (4) is
linear: C_m = C_m_alpha alpha, C_L = C_L_alpha alpha. `newtonian_forebody`
integrates modified-Newtonian pressure, Cp = Cp_max sin^2(theta) on windward
surface and 0 in its shadow, over the 70 deg sphere-cone forebody at any alpha
(the closed forms above are exact up to alpha = 70 deg, where the first
generator of the cone turns leeward). The backshell is not modelled: it would
only add load once it faces the flow. The table aeroshell_large_alpha.csv holds
the result to 180 deg, and `StaticShape` turns it into the two shape functions
the pitch equation needs: the moment shape C_m(alpha) / C_m_alpha (rad; ~alpha
for small alpha) and the lift-slope ratio C_L'(alpha) / C_L_alpha (~1). Both are
ratios, so Cp_max (Mach) cancels. For the SIAD-aeroshell configurations no
large-angle data exist (Hill's database gives slopes): their C_m and C_L are
extrapolated with the aeroshell's shapes, C_m(alpha) = C_m_alpha,SIAD * shape(alpha)
-- an assumption, flagged as such (validity.py).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError
from .atmosphere import GAMMA
from .numbers import Floats
from .tables import MachTable, ScalarInterpolator, data_path, load_mach_table, read_table

STATIC_COLUMNS = ("cd", "cl_alpha", "cm_alpha")
LARGE_ALPHA_TABLE_FILE = "aeroshell_large_alpha.csv"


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


def newtonian_forebody(
    alpha: Floats,
    cp_stagnation: float = 1.84,
    half_angle_deg: float = 70.0,
    bluntness: float = 0.5,
    xcg_over_d: float = 0.3,
    azimuth_points: int = 720,
    generator_points: int = 200,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Modified-Newtonian (C_A, C_N, C_m) of a sphere-cone forebody at angles of attack alpha (rad).

    Numerical integration of Cp = cp_stagnation (V.n)^2 over the windward surface (Cp = 0
    where the surface faces away from the flow): Gauss-Legendre along the nose cap and the
    cone generator, the midpoint rule in azimuth. Reference area pi r_base^2 and length
    d = 2 r_base; C_m about the axis point x_cg = xcg_over_d d behind the nose, positive
    nose up (C_m < 0 for alpha > 0: statically stable). C_A along the axis (positive aft),
    C_N normal to it (positive for alpha > 0). Matches the closed forms of the module
    docstring below alpha = half_angle_deg to 1e-6 (tests).
    """
    delta = math.radians(half_angle_deg)
    r_base = 1.0
    r_nose = bluntness * r_base
    d = 2.0 * r_base
    area = math.pi * r_base * r_base
    nodes, weights = np.polynomial.legendre.leggauss(generator_points)
    phi = (np.arange(azimuth_points) + 0.5) * 2.0 * math.pi / azimuth_points
    dphi = 2.0 * math.pi / azimuth_points
    # nose cap: polar angle theta from the axis, 0 .. 90 deg - delta (tangent to the cone)
    theta_t = 0.5 * math.pi - delta
    theta = 0.5 * theta_t * (nodes + 1.0)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    cap_n = (np.cos(th), np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph))
    cap_x, cap_z = -r_nose + r_nose * cap_n[0], r_nose * cap_n[2]
    cap_area = r_nose * r_nose * np.sin(th) * (0.5 * theta_t * weights)[:, None] * dphi
    # cone: local radius r_t .. r_base; the outward normal is at 90 deg - delta to the axis
    r_t = r_nose * math.cos(delta)
    x_t = -r_nose + r_nose * math.sin(delta)
    radius = r_t + 0.5 * (r_base - r_t) * (nodes + 1.0)
    rr, ph2 = np.meshgrid(radius, phi, indexing="ij")
    cone_n = (np.full_like(rr, math.sin(delta)), math.cos(delta) * np.cos(ph2), math.cos(delta) * np.sin(ph2))
    cone_x, cone_z = x_t - (rr - r_t) / math.tan(delta), rr * np.sin(ph2)
    cone_area = rr * (0.5 * (r_base - r_t) * weights)[:, None] * dphi / math.sin(delta)
    nx = np.concatenate([cap_n[0].ravel(), cone_n[0].ravel()])
    nz = np.concatenate([cap_n[2].ravel(), cone_n[2].ravel()])
    arm_x = np.concatenate([cap_x.ravel(), cone_x.ravel()]) + xcg_over_d * d
    arm_z = np.concatenate([cap_z.ravel(), cone_z.ravel()])
    da = np.concatenate([cap_area.ravel(), cone_area.ravel()]) / area
    alphas = np.atleast_1d(np.asarray(alpha, dtype=float))
    c_a, c_n, c_m = (np.empty(alphas.size) for _ in range(3))
    for i, a in enumerate(alphas):
        # the flow comes from ahead and, for alpha > 0, from +z: impact where n.(cos a, 0, sin a) > 0
        impact = nx * math.cos(a) + nz * math.sin(a)
        load = cp_stagnation * np.where(impact > 0.0, impact * impact, 0.0) * da
        c_a[i] = float(np.sum(load * nx))
        c_n[i] = float(np.sum(load * nz))
        # force per element -Cp n; moment about the cg: (arm x F)_y = arm_z F_x - arm_x F_z
        c_m[i] = float(np.sum(load * (arm_x * nz - arm_z * nx))) / d
    return c_a, c_n, c_m


class StaticShape:
    """Large-angle shape functions of the static moment and lift (module docstring).

    moment(alpha): C_m(alpha) / C_m_alpha in rad (odd in alpha, ~alpha when small);
    lift_ratio(alpha): C_L'(alpha) / C_L_alpha (even, 1 at alpha = 0). Linear interpolation
    on the table's uniform alpha grid, end values held beyond it.
    """

    def __init__(self, alpha_deg: np.ndarray, moment_shape: np.ndarray, lift_ratio: np.ndarray, source: str):
        steps = np.diff(alpha_deg)
        if alpha_deg[0] != 0.0 or not np.allclose(steps, steps[0], rtol=0, atol=1e-9):
            raise ConfigurationError(f"table {source}: alpha_deg must start at 0 and be uniformly spaced")
        self.alpha_deg = np.asarray(alpha_deg, dtype=float)
        self.step_deg = float(steps[0])
        self.moment_values = [float(v) for v in moment_shape]
        self.lift_values = [float(v) for v in lift_ratio]
        self.source = source
        self._to_index = 1.0 / math.radians(self.step_deg)
        self._last = len(self.moment_values) - 1

    @classmethod
    def aeroshell(cls) -> StaticShape:
        return _packaged_shape()

    def _locate(self, alpha: float) -> tuple[int, float]:
        x = abs(alpha) * self._to_index
        if x >= self._last:
            return self._last - 1, 1.0
        j = int(x)
        return j, x - j

    def moment(self, alpha: float) -> float:
        j, u = self._locate(alpha)
        m = self.moment_values
        value = m[j] + u * (m[j + 1] - m[j])
        return value if alpha >= 0.0 else -value

    def lift_ratio(self, alpha: float) -> float:
        j, u = self._locate(alpha)
        v = self.lift_values
        return v[j] + u * (v[j + 1] - v[j])

    def linear_range_deg(self, tolerance: float = 0.1) -> float:
        """The largest |alpha| (deg) up to which the linear moment C_m_alpha alpha stays within
        `tolerance` (relative) of this shape's C_m(alpha)."""
        alpha = np.radians(self.alpha_deg[1:])
        ratio = np.asarray(self.moment_values[1:]) / alpha
        bad = np.nonzero(np.abs(ratio - 1.0) > tolerance)[0]
        return float(self.alpha_deg[1:][bad[0] - 1]) if bad.size and bad[0] > 0 else float(self.alpha_deg[-1])


@functools.cache
def _packaged_shape() -> StaticShape:
    path = data_path(LARGE_ALPHA_TABLE_FILE)
    table = read_table(path, ("alpha_deg", "cm_shape", "lift_slope_ratio"), require_provenance=True)
    return StaticShape(
        table.column("alpha_deg"), table.column("cm_shape"), table.column("lift_slope_ratio"), str(path)
    )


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

    def scaled(self, cm_alpha: float = 1.0, cl_alpha: float = 1.0) -> StaticAeroTable:
        """This table with its C_m_alpha and C_L_alpha columns multiplied (TableVariant)."""
        if cm_alpha == 1.0 and cl_alpha == 1.0:
            return self
        values = dict(self.table.values)
        values["cm_alpha"] = values["cm_alpha"] * cm_alpha
        values["cl_alpha"] = values["cl_alpha"] * cl_alpha
        label = f"{self.table.path} (C_m_alpha x {cm_alpha:g}, C_L_alpha x {cl_alpha:g})"
        return StaticAeroTable(MachTable(label, self.table.mach, values, self.table.metadata))

    def __call__(self, mach: float) -> StaticCoefficients:
        return StaticCoefficients(*self._scalar(mach))

    def scalars(self, mach: float) -> list[float]:
        """[cd, cl_alpha, cm_alpha] at one Mach number."""
        return self._scalar(mach)

    def arrays(self, mach: Floats) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cd, cl_alpha, cm_alpha) at mach; works on floats and numpy arrays."""
        return (
            np.interp(mach, self._mach, self._cd),
            np.interp(mach, self._mach, self._cl),
            np.interp(mach, self._mach, self._cm),
        )

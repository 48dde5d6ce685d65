"""The reconstructed tables' formulas and free parameters, and their perturbed variants.

The paper's source data (MER ballistic-range C_m_alpha, Hill's flexible-SIAD database, the
MSL AerospaceComputing C_mq reduction, Mitcheltree's subsonic data) are not public, so
siad_sim_nodes/data/ holds reconstructions (physics notes, "Not given by the paper"). This
module is where they are defined: `tools/reconstruct_tables.py` writes the packaged CSV
tables from the parameters below (each table's header says what every number is based on),
`tools/calibrate.py` scores the parameters against the paper's statements
(docs/calibration.md), and `TableVariant` rebuilds a table with its free parameters moved
within the range that calibration admits (`siad-sim uq`).

- Aeroshell C_D, C_L_alpha: modified Newtonian formulas (aerodynamics.py), not free.
- Aeroshell C_m_alpha: the modified-Newtonian slope about x_cg/d = 0.3, -0.16 /rad at
  Cp_max = 1.84 (physics notes), scaled with Cp_max(Mach). Free: its magnitude, standing in
  for the MER ballistic-range data.
- SIAD C_D: the Mach shape in SIAD_KNOTS scaled to C_D A = 105 m^2 at Mach 5 (paper
  Sec. II.C). C_L_alpha, C_m_alpha: knots in SIAD_KNOTS (calibrated, see the table headers).
- Composite C_mq(Mach, |alpha|), the paper's Fig. 5 form (CMQ below; cmq_surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigurationError
from .numbers import Floats

MACH_GRID = np.round(np.arange(0.5, 6.5001, 0.1), 10)
"""Mach grid of the static tables, 1."""

AEROSHELL_CM_ALPHA_AT_CPMAX_184 = -0.16
"""Aeroshell C_m_alpha (1/rad) about x_cg/d = 0.3 at Cp_max = 1.84 (physics notes, Newtonian)."""

TARGET_DRAG_AREA = 105.0
"""SIAD-aeroshell supersonic C_D A at Mach 5, m^2 (paper Sec. II.C)."""

# SIAD static aerodynamics, knots in Mach (linear in between). C_D: a blunt-body transonic
# fall-off shape, scaled to TARGET_DRAG_AREA at Mach 5. C_L_alpha: negative for both (paper
# Sec. III.B), near -C_A as for blunt bodies. C_m_alpha: calibrated (docs/calibration.md):
# referenced, like every coefficient here, to the configuration's own diameter and area (the
# paper's nomenclature: "d = diameter of aeroshell or SIAD"), so the restoring moment
# q S d C_m_alpha of the isotensoid is the stronger one although its coefficient is not the
# more negative (the constraint table says why).
SIAD_KNOTS: dict[str, dict] = {
    "isotensoid": {
        "diameter": 11.0,
        "mach": [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.5],
        "cd_shape": [0.72, 0.80, 0.86, 0.90, 1.03, 1.005, 1.0, 0.985],
        "cl_alpha": [-0.70, -0.80, -0.88, -0.92, -0.95, -0.95, -0.95, -0.94],
        # calibrated (docs/calibration.md): 0.70 x the previous [-0.14, -0.16, -0.18, -0.19,
        # -0.20, ...], which gave an iso / tc frequency ratio of 1.65 at Mach 5 (now 1.29,
        # "slightly higher") and 4.45 cycles from Mach 2.8 to 10 deg against 3.70 (now 3.63
        # against 4.07, "similar")
        "cm_alpha": [-0.0982, -0.1122, -0.1263, -0.1333, -0.1403, -0.1403, -0.1403, -0.1403],
    },
    "tension_cone": {
        "diameter": 9.5,
        "mach": [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.5],
        "cd_shape": [0.95, 1.10, 1.20, 1.067, 1.056, 1.01, 1.0, 0.985],
        "cl_alpha": [-1.00, -1.10, -1.20, -1.26, -1.30, -1.30, -1.30, -1.29],
        # calibrated: 1.15 x the previous [-0.09, -0.10, -0.11, -0.12, -0.12, ...] (with the
        # isotensoid's, it sets the oscillation phase at deployment, docs/calibration.md)
        "cm_alpha": [-0.1035, -0.115, -0.1265, -0.138, -0.138, -0.138, -0.138, -0.138],
    },
}

CMQ_ALPHA_GRID_DEG = np.round(np.arange(0.0, 30.0001, 0.1), 10)
"""|alpha| grid of the C_mq table, deg (0.1 deg steps to 30 deg)."""

CMQ_MACH_GRID = np.unique(np.round(np.concatenate([np.arange(0.5, 6.5001, 0.05), [2.79]]), 10))
"""Mach grid of the C_mq table: 0.05 steps plus 2.79, which resolves the jump at the onset."""

# Composite aeroshell C_mq(Mach, |alpha|). Above the onset: stable, -0.46 at the onset rising
# linearly to -0.40 at Mach 6.5 (paper Sec. II.G, III.C). Below it,
#   C_mq(M, a) = outer + (core - shoulder) exp(-(a / core_width)^2)
#                + (shoulder - outer) / (1 + exp((a - edge) / edge_width)),   a = |alpha| deg:
# a narrow strong core at alpha = 0 (+2.7 just below Mach 2.8, paper Sec. II.G and III.C), a
# weaker unstable shoulder out to the band edge, stable values beyond it. The core weakens and
# the edge moves out as Mach falls ("the instability becomes weaker as the vehicle decelerates
# but extends over a larger angle-of-attack region"). Knots are linear in Mach.
CMQ: dict = {
    "onset_mach": 2.8,  # paper: instability appears below Mach 2.8
    "stable_at_onset": -0.46,  # paper: -0.46 at alpha = 0 just above Mach 2.8
    "stable_high_mach": -0.40,  # paper: about -0.4 at high Mach
    "knot_mach": [0.5, 0.8, 1.0, 1.5, 2.0, 2.15, 2.3, 2.45, 2.6, 2.7, 2.79],
    # shoulder (and the core where it equals the shoulder): 0.97 x the previous
    # [0.40, 0.45, 0.50, 0.60, 0.90, 1.00, 1.34, 1.50, 1.51, 1.51, 1.51] (docs/calibration.md)
    "core": [0.388, 0.4365, 0.485, 0.582, 0.873, 0.97, 1.2998, 1.455, 1.4647, 2.07, 2.70],
    "core_width": [0.3] * 11,
    "shoulder": [0.388, 0.4365, 0.485, 0.582, 0.873, 0.97, 1.2998, 1.455, 1.4647, 1.4647, 1.4647],
    "edge": [22.0, 20.0, 18.0, 15.0, 13.0, 12.0, 11.0, 10.0, 8.0, 6.0, 4.0],
    "edge_width": 1.0,
    "outer": -0.30,  # stable value approached well outside the unstable band
}


def cmq_surface(mach_grid: Floats, alpha_grid: Floats, p: dict | None = None) -> np.ndarray:
    """C_mq (1) on (Mach, |alpha| deg): stable above the onset, core + shoulder + stable band
    below (formula above); shape (mach_grid.size, alpha_grid.size)."""
    p = CMQ if p is None else p
    mach = np.asarray(mach_grid, dtype=float)[:, None]
    alpha = np.asarray(alpha_grid, dtype=float)[None, :]
    slope = (p["stable_high_mach"] - p["stable_at_onset"]) / (6.5 - p["onset_mach"])
    out = np.broadcast_to(
        p["stable_at_onset"] + slope * (mach - p["onset_mach"]), (mach.size, alpha.size)
    ).copy()
    below = mach[:, 0] < p["onset_mach"]
    m = mach[below]
    knots = {k: np.interp(m, p["knot_mach"], p[k]) for k in ("core", "core_width", "shoulder", "edge")}
    outer = p["outer"]
    core = (knots["core"] - knots["shoulder"]) * np.exp(-((alpha / knots["core_width"]) ** 2))
    step = 1.0 / (1.0 + np.exp((alpha - knots["edge"]) / p["edge_width"]))
    out[below] = outer + core + (knots["shoulder"] - outer) * step
    return out


def siad_static_columns(name: str, knots: dict | None = None) -> dict[str, np.ndarray]:
    """mach, cd, cl_alpha (1/rad), cm_alpha (1/rad) of a SIAD-aeroshell table on MACH_GRID."""
    k = (knots or SIAD_KNOTS)[name]
    area = math.pi * k["diameter"] ** 2 / 4.0
    cd_scale = TARGET_DRAG_AREA / area / float(np.interp(5.0, k["mach"], k["cd_shape"]))
    return {
        "mach": MACH_GRID.copy(),
        "cd": cd_scale * np.interp(MACH_GRID, k["mach"], k["cd_shape"]),
        "cl_alpha": np.interp(MACH_GRID, k["mach"], k["cl_alpha"]),
        "cm_alpha": np.interp(MACH_GRID, k["mach"], k["cm_alpha"]),
    }


# --- variants: the free parameters moved (siad-sim uq) --------------------------------------------


@dataclass(frozen=True)
class TableVariant:
    """The reconstructed tables with their free parameters moved; the defaults are the packaged
    tables (every field 1, or the packaged reading). All fields are dimensionless factors.

    cmq_shoulder_scale: multiplies the unstable shoulder level of C_mq below the Mach 2.8 onset
        (the `shoulder` knots; where the core equals the shoulder it moves with it; the paper's
        +2.7 onset peak and the stable values above the onset stay).
    cmq_edge_scale: multiplies the |alpha| edge of the unstable band below the onset.
    cmq_core_width_scale: multiplies the width of the zero-alpha core.
    siad_cm_alpha_scale, siad_cl_alpha_scale: multiply the SIAD-aeroshell C_m_alpha and
        C_L_alpha columns.
    aeroshell_cm_alpha_scale: multiplies the aeroshell C_m_alpha column (the MER data stand-in).
    """

    cmq_shoulder_scale: float = 1.0
    cmq_edge_scale: float = 1.0
    cmq_core_width_scale: float = 1.0
    siad_cm_alpha_scale: float = 1.0
    siad_cl_alpha_scale: float = 1.0
    aeroshell_cm_alpha_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "cmq_shoulder_scale",
            "cmq_edge_scale",
            "cmq_core_width_scale",
            "siad_cm_alpha_scale",
            "siad_cl_alpha_scale",
            "aeroshell_cm_alpha_scale",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0.05 <= value <= 20.0):
                raise ConfigurationError(f"tables.{name}={value!r}: accepted is a factor in [0.05, 20]")

    @property
    def cmq_is_packaged(self) -> bool:
        return (
            self.cmq_shoulder_scale == 1.0 and self.cmq_edge_scale == 1.0 and self.cmq_core_width_scale == 1.0
        )

    @property
    def static_part(self) -> TableVariant:
        """This variant with the C_mq factors at 1: what the static coefficients depend on."""
        return TableVariant(
            siad_cm_alpha_scale=self.siad_cm_alpha_scale,
            siad_cl_alpha_scale=self.siad_cl_alpha_scale,
            aeroshell_cm_alpha_scale=self.aeroshell_cm_alpha_scale,
        )

    @property
    def cmq_part(self) -> TableVariant:
        """This variant with the static factors at 1: what the C_mq table depends on."""
        return TableVariant(
            cmq_shoulder_scale=self.cmq_shoulder_scale,
            cmq_edge_scale=self.cmq_edge_scale,
            cmq_core_width_scale=self.cmq_core_width_scale,
        )

    def cmq_parameters(self, base: dict | None = None) -> dict:
        """The CMQ parameters with this variant's factors applied."""
        p = dict(CMQ if base is None else base)
        shoulder = [self.cmq_shoulder_scale * s for s in p["shoulder"]]
        p["core"] = [c if c != s else s2 for c, s, s2 in zip(p["core"], p["shoulder"], shoulder)]
        p["shoulder"] = shoulder
        p["edge"] = [self.cmq_edge_scale * e for e in p["edge"]]
        p["core_width"] = [self.cmq_core_width_scale * w for w in p["core_width"]]
        return p

    def cmq_values(self) -> np.ndarray:
        """C_mq on (CMQ_MACH_GRID, CMQ_ALPHA_GRID_DEG), rounded as the packaged table is (1e-6)."""
        return np.round(cmq_surface(CMQ_MACH_GRID, CMQ_ALPHA_GRID_DEG, self.cmq_parameters()), 6)


PACKAGED = TableVariant()

CM_ALPHA_CHOICE = (
    "calibrated -- statically stable; referenced to this configuration's own diameter and area "
    "(the paper's Eq. 4 with d = SIAD diameter); levels set by the paper's qualitative statements: "
    "omega_iso / omega_tc = 1.29 at Mach 5 ('slightly higher frequency', accepted (1, 1.30]), "
    "cycles from Mach 2.8 to 10 deg within 15 % ('similar number of cycles'), isotensoid C_m_alpha "
    "1.7 % more negative than the tension cone's ('stronger (more negative)'), which with these "
    "reference areas leaves a window of 0 to 3.9 %; with the damping table to M_alpha=10 = 2.37 / "
    "2.15 within 0.03 (docs/calibration.md, tools/calibrate.py)"
)
CALIBRATION_NOTE = (
    "docs/calibration.md: every constraint of the paper with its tolerance and the value these tables "
    "give (python tools/calibrate.py --markdown)"
)

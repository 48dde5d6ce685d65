#!/usr/bin/env python3
"""Write the aerodynamic data tables of siad_sim_nodes/data/ from their stated sources.

Run it with `python tools/reconstruct_tables.py` after changing a source or a
calibration parameter below; the tables it writes are committed. What each
number is based on is written into the header of each table.

The paper's own sources are not public here (MER ballistic-range C_m_alpha,
Hill's flexible-SIAD database for the isotensoid and tension cone, the MSL
AerospaceComputing C_mq reduction and Mitcheltree's subsonic data). Where a
formula exists (modified Newtonian aeroshell C_D and C_L_alpha) it is used.
Everything else is a reconstruction: a smooth shape chosen to respect every
statement the paper makes, with free parameters calibrated against the
paper's published results (M_alpha=10 = 2.37 isotensoid, 2.15 tension cone,
and the sweep trends). tools/calibrate.py holds that calibration.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "siad_sim_nodes"))

from siad_sim_nodes.core.aerodynamics import cp_max, newtonian_lift_drag_slopes  # noqa: E402

DATA = ROOT / "src" / "siad_sim_nodes" / "siad_sim_nodes" / "data"
MACH_GRID = np.round(np.arange(0.5, 6.5001, 0.1), 10)
RECONSTRUCTED_NOTE = (
    "yes -- the paper's source data are not public; see each source.* line. "
    "Calibrated numbers are tuned to the paper's published results, not measured."
)

# --- Aeroshell C_m_alpha: modified Newtonian about x_cg/d = 0.3 ------------------------
# -0.16 /rad at Cp_max = 1.84 (physics notes); Newtonian coefficients scale with Cp_max.
AEROSHELL_CM_ALPHA_AT_CPMAX_184 = -0.16

# --- SIAD static aerodynamics (reconstructed, Mach knots -> value) ----------------------
# C_D: supersonic plateau set so that C_D A = 105 m^2 at Mach 5 (paper Sec. II.C) for each
# SIAD's reference area; transonic/subsonic fall-off is a typical blunt-body shape.
# C_L_alpha: negative for both (paper Sec. III.B), near -C_A as for blunt bodies.
# C_m_alpha: statically stable for both, the isotensoid more strongly (paper Sec. III.B,
# Fig. 4): the values are calibrated together with the damping table.
SIAD_KNOTS = {
    "isotensoid": {
        "diameter": 11.0,
        "mach": [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.5],
        "cd_shape": [0.72, 0.80, 0.86, 0.90, 1.03, 1.005, 1.0, 0.985],
        "cl_alpha": [-0.70, -0.80, -0.88, -0.92, -0.95, -0.95, -0.95, -0.94],
        "cm_alpha": [-0.14, -0.16, -0.18, -0.19, -0.20, -0.20, -0.20, -0.20],
    },
    "tension_cone": {
        "diameter": 9.5,
        "mach": [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.5],
        "cd_shape": [0.95, 1.10, 1.20, 1.067, 1.056, 1.01, 1.0, 0.985],
        "cl_alpha": [-1.00, -1.10, -1.20, -1.26, -1.30, -1.30, -1.30, -1.29],
        "cm_alpha": [-0.09, -0.10, -0.11, -0.12, -0.12, -0.12, -0.12, -0.12],
    },
}
TARGET_DRAG_AREA = 105.0  # m^2 at Mach 5, paper Sec. II.C

# --- Composite aeroshell C_mq(Mach, |alpha|) (reconstructed) ------------------------------
CMQ_ALPHA_GRID_DEG = np.round(np.arange(0.0, 30.0001, 0.1), 10)
CMQ_MACH_GRID = np.unique(np.round(np.concatenate([np.arange(0.5, 6.5001, 0.05), [2.79]]), 10))
CMQ = {
    "onset_mach": 2.8,  # paper: instability appears below Mach 2.8
    "stable_at_onset": -0.46,  # paper: -0.46 at alpha = 0 just above Mach 2.8
    "stable_high_mach": -0.40,  # paper: about -0.4 at high Mach
    # Below the onset, C_mq(M, a) = outer + (core - shoulder) exp(-(a / core_width)^2)
    #                              + (shoulder - outer) / (1 + exp((a - edge) / edge_width)),
    # a = |alpha| in deg: a narrow strong core at alpha = 0 (+2.7 just below Mach 2.8,
    # paper Sec. II.G and III.C), a weaker unstable shoulder out to the band edge, and stable
    # values beyond it. The core weakens and the edge moves out as Mach falls ("the
    # instability becomes weaker as the vehicle decelerates but extends over a larger
    # angle-of-attack region"). Knots are linear in Mach.
    "knot_mach": [0.5, 0.8, 1.0, 1.5, 2.0, 2.15, 2.3, 2.45, 2.6, 2.7, 2.79],
    "core": [0.40, 0.45, 0.50, 0.60, 0.90, 1.00, 1.34, 1.50, 1.51, 2.07, 2.70],
    "core_width": [0.3] * 11,
    "shoulder": [0.40, 0.45, 0.50, 0.60, 0.90, 1.00, 1.34, 1.50, 1.51, 1.51, 1.51],
    "edge": [22.0, 20.0, 18.0, 15.0, 13.0, 12.0, 11.0, 10.0, 8.0, 6.0, 4.0],
    "edge_width": 1.0,
    "outer": -0.30,  # stable value approached well outside the unstable band
}


def header(lines: dict[str, str]) -> str:
    return "".join(f"# {k}: {v}\n" for k, v in lines.items())


def interp_knots(x, knots_x, knots_y):
    return np.interp(x, knots_x, knots_y)


def aeroshell_table() -> str:
    rows = []
    cp_ref = 1.84
    for mach in MACH_GRID:
        cd0, cl_alpha = newtonian_lift_drag_slopes(float(mach), 70.0, 0.5)
        cm_alpha = AEROSHELL_CM_ALPHA_AT_CPMAX_184 * cp_max(float(mach)) / cp_ref
        rows.append(f"{mach:.2f},{cd0:.6f},{cl_alpha:.6f},{cm_alpha:.6f}")
    head = header(
        {
            "title": "Aeroshell static aerodynamics, 70 deg sphere-cone, r_nose/r_base = 0.5, d = 4.7 m",
            "reconstructed": "partly -- cd and cl_alpha are formulas; cm_alpha is a Newtonian estimate "
            "standing in for the MER ballistic-range data the paper used (not public)",
            "extrapolation": "hold the end values outside Mach 0.5-6.5",
            "units.mach": "1",
            "units.cd": "1",
            "units.cl_alpha": "1/rad",
            "units.cm_alpha": "1/rad",
            "source.mach": "grid",
            "source.cd": "formula -- modified Newtonian C_A at alpha = 0 with Cp_max(Mach) from the "
            "Rayleigh pitot formula (isentropic below Mach 1), gamma = 1.29",
            "source.cl_alpha": "formula -- modified Newtonian dC_N/dalpha - C_A at alpha = 0, same Cp_max",
            "source.cm_alpha": "formula-based estimate -- modified Newtonian slope about x_cg/d = 0.3, "
            "-0.16 /rad at Cp_max = 1.84, scaled with Cp_max(Mach); below Mach ~2 "
            "Newtonian theory overstates stability (known limitation)",
        }
    )
    return head + "mach,cd,cl_alpha,cm_alpha\n" + "\n".join(rows) + "\n"


def siad_table(name: str) -> str:
    k = SIAD_KNOTS[name]
    area = math.pi * k["diameter"] ** 2 / 4.0
    cd_scale = TARGET_DRAG_AREA / area / np.interp(5.0, k["mach"], k["cd_shape"])
    rows = []
    for mach in MACH_GRID:
        cd = cd_scale * interp_knots(mach, k["mach"], k["cd_shape"])
        cl = interp_knots(mach, k["mach"], k["cl_alpha"])
        cm = interp_knots(mach, k["mach"], k["cm_alpha"])
        rows.append(f"{mach:.2f},{cd:.6f},{cl:.6f},{cm:.6f}")
    label = {"isotensoid": "attached isotensoid", "tension_cone": "tension cone"}[name]
    head = header(
        {
            "title": f"SIAD-aeroshell static aerodynamics, {label}, reference d = {k['diameter']} m",
            "reconstructed": RECONSTRUCTED_NOTE + " The paper's source is Hill's flexible-article "
            "wind-tunnel database (its ref. 19, Fig. 4).",
            "extrapolation": "hold the end values outside Mach 0.5-6.5",
            "units.mach": "1",
            "units.cd": "1",
            "units.cl_alpha": "1/rad",
            "units.cm_alpha": "1/rad",
            "source.mach": "grid",
            "source.cd": f"calibrated -- scaled so that C_D A = {TARGET_DRAG_AREA} m^2 at Mach 5 "
            "(paper Sec. II.C); Mach shape assumed (blunt-body transonic fall-off), "
            "linear between knots " + str(k["mach"]),
            "source.cl_alpha": "assumed -- negative, near -C_A as for blunt bodies (paper Sec. III.B "
            "says both lift slopes are negative and minor); knots " + str(k["cl_alpha"]),
            "source.cm_alpha": "calibrated -- statically stable, isotensoid stronger than tension cone "
            "(paper Sec. III.B, Fig. 4); values tuned with the damping table to "
            "M_alpha=10 = 2.37 / 2.15; knots " + str(k["cm_alpha"]),
        }
    )
    return head + "mach,cd,cl_alpha,cm_alpha\n" + "\n".join(rows) + "\n"


def cmq_surface(mach_grid, alpha_grid, p=CMQ):
    """C_mq on (Mach, |alpha| deg): stable above the onset, core + shoulder + stable band below."""
    mach = np.asarray(mach_grid, dtype=float)[:, None]
    alpha = np.asarray(alpha_grid, dtype=float)[None, :]
    slope = (p["stable_high_mach"] - p["stable_at_onset"]) / (6.5 - p["onset_mach"])
    stable = p["stable_at_onset"] + slope * (mach - p["onset_mach"]) + 0.0 * alpha
    knots = {k: np.interp(mach, p["knot_mach"], p[k]) for k in ("core", "core_width", "shoulder", "edge")}
    outer = p["outer"]
    core = (knots["core"] - knots["shoulder"]) * np.exp(-((alpha / knots["core_width"]) ** 2))
    step = 1.0 / (1.0 + np.exp((alpha - knots["edge"]) / p["edge_width"]))
    unstable = outer + core + (knots["shoulder"] - outer) * step
    return np.where(mach >= p["onset_mach"], stable, unstable)


def cmq_table(p=CMQ) -> str:
    values = cmq_surface(CMQ_MACH_GRID, CMQ_ALPHA_GRID_DEG, p)
    rows = [
        f"{m:.2f},{a:.2f},{values[i, j]:.6f}"
        for i, m in enumerate(CMQ_MACH_GRID)
        for j, a in enumerate(CMQ_ALPHA_GRID_DEG)
    ]
    head = header(
        {
            "title": "Composite aeroshell pitch-damping sum C_mq + C_m_alphadot (MSL form, paper Fig. 5)",
            "reconstructed": RECONSTRUCTED_NOTE + " The paper's sources are the MSL ballistic-range data "
            "reduced by AerospaceComputing (ref. 7, Fig. 1) and Mitcheltree's subsonic "
            "blunt-body study (ref. 6).",
            "extrapolation": "hold the end values outside Mach 0.5-6.5 and beyond |alpha| = "
            f"{CMQ_ALPHA_GRID_DEG[-1]:g} deg; the table is symmetric in alpha and "
            "indexed by |alpha|",
            "units.mach": "1",
            "units.alpha_deg": "deg",
            "units.cmq": "1 (per q d / 2V); positive = unstable",
            "source.mach": "grid (0.05 steps, plus 2.79 to resolve the jump at the Mach 2.8 onset)",
            "source.alpha_deg": f"grid ({CMQ_ALPHA_GRID_DEG[1] - CMQ_ALPHA_GRID_DEG[0]:g} deg steps)",
            "source.cmq": (
                "calibrated reconstruction -- Mach >= 2.8: stable, -0.46 at the onset rising linearly "
                "to -0.40 at Mach 6.5, independent of alpha (paper Sec. II.G, III.C). Mach < 2.8: "
                "C_mq = outer + (core - shoulder) exp(-(a/core_width)^2) + (shoulder - outer) / "
                "(1 + exp((a - edge)/edge_width)), a = |alpha| in deg; knots linear in Mach "
                f"{p['knot_mach']}: core {p['core']}, core_width {p['core_width']}, shoulder "
                f"{p['shoulder']}, edge {p['edge']}; edge_width {p['edge_width']}, outer {p['outer']}. "
                "Peak +2.7 just below Mach 2.8 over a narrow band, weakening and widening as Mach falls "
                "(paper Fig. 1, Sec. II.G); subsonic knots (Mach <= 1) stand in for Mitcheltree's "
                "data. Knot values calibrated to M_alpha=10 = 2.37 (isotensoid) and 2.15 (tension cone) "
                "and the sweep trends of Figs. 10-13, see tools/calibrate.py"
            ),
        }
    )
    return head + "mach,alpha_deg,cmq\n" + "\n".join(rows) + "\n"


def write_all() -> None:
    DATA.mkdir(parents=True, exist_ok=True)
    (DATA / "aeroshell_static.csv").write_text(aeroshell_table())
    (DATA / "isotensoid_static.csv").write_text(siad_table("isotensoid"))
    (DATA / "tension_cone_static.csv").write_text(siad_table("tension_cone"))
    (DATA / "msl_composite_cmq.csv").write_text(cmq_table())
    if not (DATA / "__init__.py").exists():
        (DATA / "__init__.py").write_text('"""Aerodynamic data tables (CSV with provenance headers)."""\n')


if __name__ == "__main__":
    write_all()
    print(f"wrote tables to {DATA}")

#!/usr/bin/env python3
"""Write the aerodynamic data tables of siad_sim_nodes/data/ from their stated sources.

Run it with `python tools/reconstruct_tables.py` after changing a source or a
calibration parameter in siad_sim_nodes/core/reconstruction.py; the tables it writes are
committed. What each number is based on is written into the header of each table.

The paper's own sources are not public here (MER ballistic-range C_m_alpha,
Hill's flexible-SIAD database for the isotensoid and tension cone, the MSL
AerospaceComputing C_mq reduction and Mitcheltree's subsonic data). Where a
formula exists (modified Newtonian aeroshell C_D, C_L_alpha and the large-angle
C_A, C_N, C_m) it is used. Everything else is a reconstruction: a smooth shape
chosen to respect every statement the paper makes, with free parameters calibrated
against the paper's published results and statements (docs/calibration.md);
tools/calibrate.py holds that calibration.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "siad_sim_nodes"))

from siad_sim_nodes.core import reconstruction as rc  # noqa: E402
from siad_sim_nodes.core.aerodynamics import (  # noqa: E402
    cp_max,
    newtonian_forebody,
    newtonian_lift_drag_slopes,
)

DATA = ROOT / "src" / "siad_sim_nodes" / "siad_sim_nodes" / "data"
RECONSTRUCTED_NOTE = (
    "yes -- the paper's source data are not public; see each source.* line. "
    "Calibrated numbers are tuned to the paper's published results and statements "
    "(docs/calibration.md), not measured."
)
LARGE_ALPHA_GRID_DEG = np.round(np.arange(0.0, 180.0001, 0.25), 10)


def header(lines: dict[str, str]) -> str:
    return "".join(f"# {k}: {v}\n" for k, v in lines.items())


def aeroshell_table() -> str:
    rows = []
    cp_ref = 1.84
    for mach in rc.MACH_GRID:
        cd0, cl_alpha = newtonian_lift_drag_slopes(float(mach), 70.0, 0.5)
        cm_alpha = rc.AEROSHELL_CM_ALPHA_AT_CPMAX_184 * cp_max(float(mach)) / cp_ref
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
    k = rc.SIAD_KNOTS[name]
    cols = rc.siad_static_columns(name)
    rows = [
        f"{m:.2f},{cd:.6f},{cl:.6f},{cm:.6f}"
        for m, cd, cl, cm in zip(cols["mach"], cols["cd"], cols["cl_alpha"], cols["cm_alpha"])
    ]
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
            "source.cd": f"calibrated -- scaled so that C_D A = {rc.TARGET_DRAG_AREA} m^2 at Mach 5 "
            "(paper Sec. II.C); Mach shape assumed (blunt-body transonic fall-off), "
            "linear between knots " + str(k["mach"]),
            "source.cl_alpha": "assumed -- negative, near -C_A as for blunt bodies (paper Sec. III.B "
            "says both lift slopes are negative and minor); knots " + str(k["cl_alpha"]),
            "source.cm_alpha": rc.CM_ALPHA_CHOICE + "; knots " + str(k["cm_alpha"]),
            "calibration": rc.CALIBRATION_NOTE,
        }
    )
    return head + "mach,cd,cl_alpha,cm_alpha\n" + "\n".join(rows) + "\n"


def cmq_table(p=rc.CMQ) -> str:
    values = rc.cmq_surface(rc.CMQ_MACH_GRID, rc.CMQ_ALPHA_GRID_DEG, p)
    rows = [
        f"{m:.2f},{a:.2f},{values[i, j]:.6f}"
        for i, m in enumerate(rc.CMQ_MACH_GRID)
        for j, a in enumerate(rc.CMQ_ALPHA_GRID_DEG)
    ]
    head = header(
        {
            "title": "Composite aeroshell pitch-damping sum C_mq + C_m_alphadot (MSL form, paper Fig. 5)",
            "reconstructed": RECONSTRUCTED_NOTE + " The paper's sources are the MSL ballistic-range data "
            "reduced by AerospaceComputing (ref. 7, Fig. 1) and Mitcheltree's subsonic "
            "blunt-body study (ref. 6).",
            "extrapolation": "hold the end values outside Mach 0.5-6.5 and beyond |alpha| = "
            f"{rc.CMQ_ALPHA_GRID_DEG[-1]:g} deg; the table is symmetric in alpha and "
            "indexed by |alpha|",
            "units.mach": "1",
            "units.alpha_deg": "deg",
            "units.cmq": "1 (per q d / 2V); positive = unstable",
            "source.mach": "grid (0.05 steps, plus 2.79 to resolve the jump at the Mach 2.8 onset)",
            "source.alpha_deg": f"grid ({rc.CMQ_ALPHA_GRID_DEG[1] - rc.CMQ_ALPHA_GRID_DEG[0]:g} deg steps)",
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
            "calibration": rc.CALIBRATION_NOTE,
        }
    )
    return head + "mach,alpha_deg,cmq\n" + "\n".join(rows) + "\n"


def large_alpha_table() -> str:
    """Modified-Newtonian forebody coefficients of the aeroshell to 180 deg (Cp_max = 1.84)."""
    cp_ref = 1.84
    alpha = np.radians(LARGE_ALPHA_GRID_DEG)
    c_a, c_n, c_m = newtonian_forebody(alpha, cp_ref)
    c_l = c_n * np.cos(alpha) - c_a * np.sin(alpha)
    c_d = c_a * np.cos(alpha) + c_n * np.sin(alpha)
    step = math.radians(1e-3)
    lift = []
    for a in (alpha - step, alpha + step):
        ca_, cn_, _ = newtonian_forebody(np.clip(a, 0.0, math.pi), cp_ref)
        lift.append(cn_ * np.cos(a) - ca_ * np.sin(a))
    cl_slope = (lift[1] - lift[0]) / (2 * step)
    cl_slope[0] = (lift[1][0] - c_l[0]) / step  # one-sided at 0 (C_L is odd: the same slope)
    _, cn0, cm0 = newtonian_forebody(np.array([step]), cp_ref)
    cm_alpha0 = float(cm0[0]) / step
    cl_alpha0 = float(cl_slope[0])
    rows = [
        f"{a:.2f},{ca:.6f},{cn:.6f},{cm:.6f},{cl:.6f},{cd:.6f},{cm / cm_alpha0:.6f},{s / cl_alpha0:.6f}"
        for a, ca, cn, cm, cl, cd, s in zip(LARGE_ALPHA_GRID_DEG, c_a, c_n, c_m, c_l, c_d, cl_slope)
    ]
    head = header(
        {
            "title": "Aeroshell forebody static coefficients at large angle of attack, modified Newtonian",
            "reconstructed": "no -- a formula: modified-Newtonian pressure Cp = Cp_max sin^2(theta) on the "
            "windward surface of the 70 deg sphere-cone (r_nose/r_base = 0.5), 0 in its shadow, "
            "integrated numerically (core/aerodynamics.py newtonian_forebody) at Cp_max = 1.84; the "
            "backshell is not modelled",
            "extrapolation": "hold the end values beyond 180 deg; the coefficients are odd (cn, cm, cl, "
            "cm_shape) or even (ca, cd, lift_slope_ratio) in alpha and indexed by |alpha|",
            "validity": "the closed small-alpha forms are exact to 70 deg (no shadowed surface); "
            "beyond 90 deg the forebody alone is a poor model of the vehicle (backshell in the flow)",
            "units.alpha_deg": "deg",
            "units.ca": "1",
            "units.cn": "1",
            "units.cm": "1 (about x_cg/d = 0.3, reference d = 4.7 m, positive nose up)",
            "units.cl": "1",
            "units.cd": "1",
            "units.cm_shape": "rad (C_m(alpha) / C_m_alpha(0))",
            "units.lift_slope_ratio": "1 (C_L'(alpha) / C_L_alpha(0))",
            "source.alpha_deg": "grid (0.25 deg steps)",
            "source.ca": "formula -- modified Newtonian, numerical surface integral",
            "source.cn": "formula -- modified Newtonian, numerical surface integral",
            "source.cm": "formula -- modified Newtonian, numerical surface integral about the cg",
            "source.cl": "formula -- cn cos(alpha) - ca sin(alpha)",
            "source.cd": "formula -- ca cos(alpha) + cn sin(alpha)",
            "source.cm_shape": f"formula -- cm / C_m_alpha(0), C_m_alpha(0) = {cm_alpha0:.6f} /rad; "
            "independent of Cp_max (Mach)",
            "source.lift_slope_ratio": f"formula -- dC_L/dalpha / C_L_alpha(0), C_L_alpha(0) = "
            f"{cl_alpha0:.6f} /rad, central differences of 1e-3 deg",
        }
    )
    columns = "alpha_deg,ca,cn,cm,cl,cd,cm_shape,lift_slope_ratio\n"
    return head + columns + "\n".join(rows) + "\n"


def write_all() -> None:
    DATA.mkdir(parents=True, exist_ok=True)
    (DATA / "aeroshell_static.csv").write_text(aeroshell_table())
    (DATA / "isotensoid_static.csv").write_text(siad_table("isotensoid"))
    (DATA / "tension_cone_static.csv").write_text(siad_table("tension_cone"))
    (DATA / "msl_composite_cmq.csv").write_text(cmq_table())
    (DATA / "aeroshell_large_alpha.csv").write_text(large_alpha_table())
    if not (DATA / "__init__.py").exists():
        (DATA / "__init__.py").write_text('"""Aerodynamic data tables (CSV with provenance headers)."""\n')


if __name__ == "__main__":
    write_all()
    print(f"wrote tables to {DATA}")

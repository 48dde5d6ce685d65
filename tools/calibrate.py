#!/usr/bin/env python3
"""Calibration of the reconstructed C_mq table and SIAD C_m_alpha against the paper.

The targets are the paper's published results (physics notes, "Given by the
paper"): M_alpha=10 = 2.37 (isotensoid) and 2.15 (tension cone) with nominal
damping, and the sweep trends of Figs. 10-13. `python tools/calibrate.py`
evaluates the parameters in reconstruct_tables.py against all of them and
prints a score card; it changes nothing on disk.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src" / "siad_sim_nodes"))
sys.path.insert(0, str(ROOT / "tools"))

import reconstruct_tables as rt  # noqa: E402

from siad_sim_nodes.core import simulation as sim  # noqa: E402
from siad_sim_nodes.core.atmosphere import make_atmosphere  # noqa: E402
from siad_sim_nodes.core.damping import DampingParameterization, PitchDampingModel  # noqa: E402
from siad_sim_nodes.core.pitch import integrate_pitch  # noqa: E402
from siad_sim_nodes.core.tables import GridTable  # noqa: E402
from siad_sim_nodes.core.trajectory import EndConditions, MachTrigger, integrate_trajectory  # noqa: E402
from siad_sim_nodes.core.vehicle import Vehicle  # noqa: E402


def damping_model(params) -> PitchDampingModel:
    values = rt.cmq_surface(rt.CMQ_MACH_GRID, rt.CMQ_ALPHA_GRID_DEG, params)
    return PitchDampingModel(GridTable("calibration", rt.CMQ_MACH_GRID, rt.CMQ_ALPHA_GRID_DEG, values, {}))


def mach_alpha_10(model, siad, damping=None):
    damping = damping or DampingParameterization()
    config = sim.CaseConfig(siad=siad, damping=damping)
    atmosphere = make_atmosphere()
    vehicle = Vehicle(config.siad, damping, 1.0, damping_model=model)
    traj = integrate_trajectory(
        vehicle,
        atmosphere,
        sim.initial_trajectory_state(config, atmosphere),
        0.01,
        EndConditions(),
        MachTrigger(5.0),
    )
    pitch = integrate_pitch(sim.pitch_nodes(traj, vehicle), math.radians(2.0), 0.0, sample=False)
    if pitch.crossing_time is None:
        return None
    return float(np.interp(pitch.crossing_time, traj.time, traj.mach))


def score(params=None, verbose=True):
    params = params or rt.CMQ
    model = damping_model(params)
    out = {}
    for siad in ("isotensoid", "tension_cone"):
        nominal = mach_alpha_10(model, siad)
        row = {"nominal": nominal}
        for cap in (0.18, 0.6, 1.0, 1.5, 2.0):
            row[f"cap{cap}"] = mach_alpha_10(model, siad, DampingParameterization(cmq_max=cap))
        for dm in (0.5, 1.0):
            row[f"dM{dm}"] = mach_alpha_10(model, siad, DampingParameterization(delta_mach=dm))
        for da in (0.5, 1.0, 2.0, 3.0):
            row[f"da{da}"] = mach_alpha_10(model, siad, DampingParameterization(delta_alpha_deg=da))
        for lam in (0.0, 0.25, 0.5, 0.75):
            row[f"lam{lam}"] = mach_alpha_10(model, siad, DampingParameterization(scale=lam))
        out[siad] = row
    if verbose:
        keys = list(out["isotensoid"])
        print("case      " + " ".join(f"{k:>8}" for k in keys))
        for siad, row in out.items():
            print(
                f"{siad[:9]:9} "
                + " ".join(f"{'none':>8}" if row[k] is None else f"{row[k]:8.3f}" for k in keys)
            )
    return out


if __name__ == "__main__":
    score()

"""The reference oracle of two slow tests, shared by the tests and by the tools that store it.

The reference engine (core.pitch.integrate_pitch, solve_ivp RK45, exact crossings) is the cost of
tests/integration/test_engine_agreement.py and tests/unit/test_batch_engine.py. Its values are
stored in tests/fixtures/*.json by tools/engine_agreement_reference.py and tools/batch_reference.py
(both import this module, so the stored values are computed by the very code the tests recompute
live on a subset); the tests read them with load_fixture and recompute every LIVE_EVERY-th case.

- agreement (test_engine_agreement): SWEEPS x SIADS, sweep_configs, stop_time (the t_stop rule
  from the batch engine's result), reference (the two figures of merit) on siad_trajectory;
- batch (test_batch_engine): reference_summary (run_case's summary plus the oracle crossing) on
  random_cases(BATCH_CASES, BATCH_SEED), of which BATCH_FIELDS are stored.
"""

from __future__ import annotations

import datetime
import functools
import json
import math
import subprocess
from dataclasses import asdict
from pathlib import Path

import numpy as np

from siad_sim_nodes.core import CaseConfig, DampingParameterization, run_case
from siad_sim_nodes.core import simulation as sim
from siad_sim_nodes.core.atmosphere import make_atmosphere
from siad_sim_nodes.core.metrics import first_crossing_time, value_at
from siad_sim_nodes.core.pitch import integrate_pitch
from siad_sim_nodes.core.trajectory import MachTrigger, TrajectoryHistory, integrate_trajectory

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures"
ENGINE = "core.pitch.integrate_pitch (solve_ivp RK45, exact crossings): the reference engine"
LIVE_EVERY = 10  # the tests recompute cases 0, 10, 20, ... of the stored ones live
LIVE_TOLERANCE = 1e-9  # live vs stored float (Mach, s, deg): same code and inputs give the same floats

# --- tests/integration/test_engine_agreement.py ---------------------------------------------------

AGREEMENT_FIXTURE = "engine_agreement_reference.json"
AGREEMENT_TOOL = "tools/engine_agreement_reference.py"
SWEEPS = {
    "scale": np.round(np.linspace(0.0, 1.0, 101), 10),  # lambda 0:1:0.01, the sweep
    "cmq_max": np.round(np.linspace(0.1, 3.1, 101), 10),
    "delta_mach": np.round(np.linspace(0.0, 1.5, 101), 10),
    "delta_alpha_deg": np.round(np.linspace(0.0, 4.0, 101), 10),
}
SIADS = ("isotensoid", "tension_cone")
STOP_AFTER_S = 1.5
FIGURES = ("mach_alpha_10", "mach_alpha_10_envelope")


def sweep_configs(parameter, siad):
    return [
        CaseConfig(siad=siad, damping=DampingParameterization(**{parameter: float(v)}))
        for v in SWEEPS[parameter]
    ]


@functools.cache
def siad_trajectory(siad):
    """run_case's trajectory of the SIAD (damping does not change it); once per process."""
    config = CaseConfig(siad=siad)
    atmosphere = make_atmosphere()
    vehicle = sim.build_vehicle(config)
    return integrate_trajectory(
        vehicle,
        atmosphere,
        sim.initial_trajectory_state(config, atmosphere),
        config.dt,
        config.end,
        MachTrigger(config.deploy_mach, config.deploy_check_every),
    )


def stop_time(batch_result):
    """STOP_AFTER_S after the later of the batch engine's two crossings; None (to the end) without both."""
    b = batch_result
    times = [t for t in (b.time_alpha_limit, b.time_alpha_limit_envelope) if t is not None]
    return max(times) + STOP_AFTER_S if len(times) == 2 else None


def reference(config, trajectory, t_stop):
    """(mach_alpha_10, mach_alpha_10_envelope) of the reference engine, None where absent."""
    vehicle = sim.build_vehicle(config)
    tr = trajectory
    aero = vehicle.aero_arrays(tr.mach, tr.aero.inflation_fraction)
    history = TrajectoryHistory(
        tr.time,
        tr.velocity,
        tr.flight_path_angle,
        tr.altitude,
        tr.mach,
        tr.density,
        tr.speed_of_sound,
        tr.dynamic_pressure,
        aero,
        tr.deploy_time,
        tr.end_reason,
        tr.dt,
    )
    nodes = sim.pitch_nodes(history, vehicle)
    stop = None if t_stop is None else min(t_stop, nodes.t_end)
    init = config.initial
    pitch = integrate_pitch(
        nodes, math.radians(init.alpha_deg), math.radians(init.alpha_dot_deg), t_stop=stop, sample=False
    )
    return (
        value_at(pitch.crossing_time, tr.time, tr.mach),
        value_at(pitch.envelope_crossing_time, tr.time, tr.mach),
    )


def reference_case(config, t_stop):
    """reference on the case's SIAD trajectory (a process pool's task)."""
    return reference(config, siad_trajectory(config.siad), t_stop)


# --- tests/unit/test_batch_engine.py --------------------------------------------------------------

BATCH_FIXTURE = "batch_reference_200.json"
BATCH_TOOL = "tools/batch_reference.py"
BATCH_SEED = 20240611
BATCH_CASES = 200
# the fields of reference_summary the tests read: compared exactly (None-ness included) ...
BATCH_EXACT = ("corrected", "mach_final", "time_final_s", "end_reason", "deploy_time_s", "deploy_mach")
# ... and within LIVE_TOLERANCE (floats the tests compare with a tolerance, or None in both)
BATCH_CLOSE = ("mach_alpha_10", "time_alpha_10_s", "max_abs_alpha_deg")
BATCH_FIELDS = BATCH_CLOSE + BATCH_EXACT


def reference_summary(config):
    """run_case's summary plus the oracle crossing described in test_batch_engine's docstring."""
    result = run_case(config)
    summary = result.summary()
    t_samples = first_crossing_time(result.time, result.alpha_deg, config.alpha_limit_deg)
    t_event = summary["time_alpha_10_s"]
    summary["corrected"] = False
    if t_samples is not None and (t_event is None or t_samples < t_event - config.dt):
        summary["time_alpha_10_s"] = t_samples
        summary["mach_alpha_10"] = float(np.interp(t_samples, result.time, result.mach))
        summary["corrected"] = True
    summary["alpha_deg"] = result.alpha_deg
    return summary


def case_key(config):
    """What identifies a random case in the fixture: its SIAD and its damping parameterization."""
    return {"siad": config.siad, "damping": asdict(config.damping)}


def stored_summary(config):
    """The stored fields of reference_summary (a process pool's task)."""
    summary = reference_summary(config)
    return {name: summary[name] for name in BATCH_FIELDS}


# --- fixture files --------------------------------------------------------------------------------


def close(a, b, tolerance=LIVE_TOLERANCE):
    """Both None, or both numbers within tolerance."""
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= tolerance


def regenerate_hint(tool):
    return f"regenerate the fixture with: tools/env.sh .venv/bin/python {tool}"


def header(about, tool, **extra):
    """The self-description at the top of a fixture file."""
    describe = subprocess.run(
        ["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return {
        "about": about,
        "regenerate": f"tools/env.sh .venv/bin/python {tool}",
        "git_commit": describe.stdout.strip(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "engine": ENGINE,
        **extra,
    }


def write_fixture(name, head, cases):
    """head's keys, then "cases": one JSON object per line (floats as repr: they read back exactly)."""
    body = ",\n".join("  " + json.dumps(case, allow_nan=False) for case in cases)
    text = json.dumps(head, indent=1, allow_nan=False)[:-2] + ',\n "cases": [\n' + body + "\n ]\n}\n"
    assert json.loads(text) == {**head, "cases": list(cases)}
    path = FIXTURES / name
    path.write_text(text)
    return path


def load_fixture(name):
    with open(FIXTURES / name) as handle:
        return json.load(handle)

"""The reference, the stepper and the batch engine agree on M_alpha=10 on dense sweeps.

Issue 13: "The reference, the stepper, the graph and the batch engine then agree within
0.005 Mach on every case of dense lambda, cap, Delta Mach and Delta alpha sweeps over both
SIADs (a test, on sweeps of at least 100 values each)." The graph integrates with the
stepper's PitchSegmentIntegrator unchanged (tests/ros/test_graph.py holds graph and core to
1.5e-6 Mach), so the three in-process engines stand for the four here.

Each of the four parameterizations is swept over 101 values for each SIAD: 101 cases per
test, eight tests, 808 cases in all. Per case:
- batch: run_batch over all cases of the sweep at once;
- reference: core.pitch.integrate_pitch (solve_ivp RK45, exact crossings) on the run_case
  trajectory, stopped 1.5 s (three half-periods) after the later of the batch engine's two
  crossings, or run to the end when the batch engine finds none; a reference crossing later
  than that would show as a missing one and fail;
- stepper: core.stepper.StepSimulation node by node, with run_case's deploy rule, until
  both crossings are known or the run ends.
Both figures of merit are compared: the instantaneous |alpha| (the paper's) and the
envelope, each within TOLERANCE of the others, or absent in all three. Measured (largest
pairwise difference over each sweep's 202 cases, instantaneous / envelope; 12 min for the four
at load 8 on 2 cores): lambda 3.5e-5 / 1.0e-4, cap 7.2e-5 / 5.4e-5, Delta Mach 2.0e-5 /
2.2e-5, Delta alpha 1.0e-5 / 1.9e-5 -- fifty times inside the tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from siad_sim_nodes.batch import run_batch
from siad_sim_nodes.core import CaseConfig, DampingParameterization
from siad_sim_nodes.core import simulation as sim
from siad_sim_nodes.core.atmosphere import make_atmosphere
from siad_sim_nodes.core.metrics import value_at
from siad_sim_nodes.core.pitch import integrate_pitch
from siad_sim_nodes.core.stepper import StepSimulation
from siad_sim_nodes.core.trajectory import MachTrigger, TrajectoryHistory, integrate_trajectory

TOLERANCE = 0.005  # Mach, the issue's
SWEEPS = {
    "scale": np.round(np.linspace(0.0, 1.0, 101), 10),  # lambda 0:1:0.01, the sweep
    "cmq_max": np.round(np.linspace(0.1, 3.1, 101), 10),
    "delta_mach": np.round(np.linspace(0.0, 1.5, 101), 10),
    "delta_alpha_deg": np.round(np.linspace(0.0, 4.0, 101), 10),
}
SIADS = ("isotensoid", "tension_cone")
STOP_AFTER_S = 1.5


@pytest.fixture(scope="module")
def trajectories():
    """run_case's trajectory per SIAD (damping does not change it)."""
    out = {}
    for siad in SIADS:
        config = CaseConfig(siad=siad)
        atmosphere = make_atmosphere()
        vehicle = sim.build_vehicle(config)
        out[siad] = integrate_trajectory(
            vehicle,
            atmosphere,
            sim.initial_trajectory_state(config, atmosphere),
            config.dt,
            config.end,
            MachTrigger(config.deploy_mach, config.deploy_check_every),
        )
    return out


def reference(config, trajectory, t_stop):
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


def stepper(config):
    step = StepSimulation(config)
    truth = step.truth
    while step.end_reason is None and (step.crossing_time is None or step.envelope_crossing_time is None):
        if truth.mach <= config.deploy_mach:
            step.command_siad()
        truth = step.advance()
    return step.crossing_mach, step.envelope_crossing_mach


def difference(a, b):
    if a is None and b is None:
        return 0.0
    if a is None or b is None:
        return math.inf
    return abs(a - b)


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize("siad", SIADS)  # one SIAD per test: eight tests balance over xdist workers
@pytest.mark.parametrize("parameter", list(SWEEPS))
def test_engines_agree_on_a_dense_sweep(parameter, siad, trajectories):
    configs = [
        CaseConfig(siad=siad, damping=DampingParameterization(**{parameter: float(v)}))
        for v in SWEEPS[parameter]
    ]
    batch = run_batch(configs)
    worst = {"mach_alpha_10": 0.0, "mach_alpha_10_envelope": 0.0}
    failures = []
    for config, b in zip(configs, batch):
        times = [t for t in (b.time_alpha_limit, b.time_alpha_limit_envelope) if t is not None]
        t_stop = max(times) + STOP_AFTER_S if len(times) == 2 else None
        ref = reference(config, trajectories[config.siad], t_stop)
        stp = stepper(config)
        bat = (b.mach_alpha_limit, b.mach_alpha_limit_envelope)
        for k, name in enumerate(worst):
            d = max(difference(ref[k], bat[k]), difference(ref[k], stp[k]), difference(stp[k], bat[k]))
            worst[name] = max(worst[name], d)
            if d > TOLERANCE:
                value = getattr(config.damping, parameter)
                failures.append(
                    f"{config.siad} {parameter}={value} {name}: ref {ref[k]}, step {stp[k]}, batch {bat[k]}"
                )
    print(f"{siad} {parameter}: largest pairwise differences {worst}")
    assert not failures, "\n".join(failures[:10])

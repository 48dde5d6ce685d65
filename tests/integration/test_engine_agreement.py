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
  than that would show as a missing one and fail. Its answers for all 808 cases are stored in
  tests/fixtures/engine_agreement_reference.json (written by tools/engine_agreement_reference.py
  with the same code, tests/engine_reference.py) and read from there;
- stepper: core.stepper.StepSimulation node by node, with run_case's deploy rule, until
  both crossings are known or the run ends.
Both figures of merit are compared: the instantaneous |alpha| (the paper's) and the
envelope, each within TOLERANCE of the others, or absent in all three. Measured (largest
pairwise difference over each sweep's 202 cases, instantaneous / envelope; 12 min for the four
at load 8 on 2 cores): lambda 3.5e-5 / 1.0e-4, cap 7.2e-5 / 5.4e-5, Delta Mach 2.0e-5 /
2.2e-5, Delta alpha 1.0e-5 / 1.9e-5 -- fifty times inside the tolerance.

The stored reference is checked against the live one on every 10th value of each sweep
(indices 0, 10, ..., 100: 11 cases per test, 88 in all), each run with the t_stop of today's
batch result, and must equal it within 1e-9 Mach (or be absent in both); a mismatch names the
tool that regenerates the file. Why a subset suffices: the reference is deterministic -- the
same code on the same inputs gives the same floats -- so the stored values can only go stale
through a change of the code or data they come from (the integrator, the trajectory, the
tables, the sweeps), and such a change moves the answers of many cases of a sweep at once; 11
values spread evenly over each parameter's range, on both SIADs, catch it at about a tenth of
the former reference cost (the full 808 remain one tool run away). Why 1e-9 Mach: on one
machine the comparison could be exact, but another CPU, BLAS or libm may round the last bits
differently; 1e-9 leaves room for that only, five orders below the engines' agreement (1e-4)
and the tolerance (0.005), so any real change of the reference fails.
"""

from __future__ import annotations

import math

import pytest
from engine_reference import (
    AGREEMENT_FIXTURE,
    AGREEMENT_TOOL,
    FIGURES,
    LIVE_EVERY,
    LIVE_TOLERANCE,
    SIADS,
    SWEEPS,
    close,
    load_fixture,
    reference,
    regenerate_hint,
    siad_trajectory,
    stop_time,
    sweep_configs,
)

from siad_sim_nodes.batch import run_batch
from siad_sim_nodes.core.stepper import StepSimulation

TOLERANCE = 0.005  # Mach, the issue's


@pytest.fixture(scope="module")
def stored():
    """The stored reference answers per (siad, parameter): a list of rows in sweep order."""
    out = {}
    for row in load_fixture(AGREEMENT_FIXTURE)["cases"]:
        out.setdefault((row["siad"], row["parameter"]), []).append(row)
    return out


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
def test_engines_agree_on_a_dense_sweep(parameter, siad, stored):
    configs = sweep_configs(parameter, siad)
    rows = stored.get((siad, parameter), [])
    values = [float(v) for v in SWEEPS[parameter]]
    assert [r["value"] for r in rows] == values, f"{siad} {parameter}: not the stored sweep; " + (
        regenerate_hint(AGREEMENT_TOOL)
    )
    batch = run_batch(configs)
    worst = {name: 0.0 for name in FIGURES}
    failures, stale = [], []
    for i, (config, b, row) in enumerate(zip(configs, batch, rows)):
        ref = tuple(row[name] for name in FIGURES)
        if i % LIVE_EVERY == 0:  # the stored reference is today's: recompute it live
            live = reference(config, siad_trajectory(config.siad), stop_time(b))
            stale += [
                f"{config.siad} {parameter}={row['value']} {name}: live {live[k]}, stored {ref[k]}"
                for k, name in enumerate(FIGURES)
                if not close(live[k], ref[k], LIVE_TOLERANCE)
            ]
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
    assert not stale, (
        f"the stored reference differs from the live one by more than {LIVE_TOLERANCE} Mach; "
        + regenerate_hint(AGREEMENT_TOOL)
        + "\n"
        + "\n".join(stale[:10])
    )
    assert not failures, "\n".join(failures[:10])

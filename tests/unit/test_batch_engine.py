"""The batch engine (siad_sim_nodes.batch) against the reference oracle (core.run_case).

Agreement (the issue's acceptance test): 200 random cases, fixed seed, all four pitch-damping
parameterizations and both SIADs (batch.cases.random_cases): |Delta M_alpha=10| <= 0.005 and
the same answer on every case to "is 10 deg exceeded at all". Measured on this code
(docs/batch_engine.md): max |Delta M| 5.5e-5, no disagreement.

The reference's event location only sees sign changes of alpha -+ 10 deg at the ends of its
RK45 steps (~30 ms), so a peak that crosses 10 deg and returns inside one step is missed, although
the reference's own samples at the nodes show it above 10 deg (reported to the lead with a fix
for core/pitch.py). The oracle of this test is therefore the reference's event crossing or, if
its own node samples reach the limit earlier, the crossing in those samples
(metrics.first_crossing_time); `corrected` counts such cases (none with the current tables and
seed).

The 200 reference summaries (engine_reference.reference_summary, the fields the tests read) are
stored in tests/fixtures/batch_reference_200.json, written by tools/batch_reference.py with the
same code. Every 10th case (20 cases: 0, 10, ..., 190, those whose alpha histories
test_histories_follow_the_reference compares) is recomputed live and must equal the stored one:
exactly in the fields the tests compare exactly (end of run, deployment, `corrected`, and
whether 10 deg is reached), within 1e-9 in the floats they compare with a tolerance (M_alpha=10,
its time, the peak |alpha|); a mismatch names the tool that regenerates the file. The reference
is deterministic (same code, same inputs, same floats), so stored values go stale only through
a change of the code or data they come from, which moves many of the cases at once; 20 cases
spread over the seed's draws catch it at a tenth of the former cost, and 1e-9 (five orders
below the 0.005 Mach tolerance and the measured 5.5e-5) leaves room only for BLAS/libm rounding
differences across machines.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
import pytest
from engine_reference import (
    BATCH_CASES,
    BATCH_CLOSE,
    BATCH_FIELDS,
    BATCH_FIXTURE,
    BATCH_SEED,
    BATCH_TOOL,
    LIVE_EVERY,
    LIVE_TOLERANCE,
    case_key,
    close,
    load_fixture,
    reference_summary,
    regenerate_hint,
)

from siad_sim_nodes.batch import engine as batch_engine
from siad_sim_nodes.batch.cases import random_cases
from siad_sim_nodes.batch.engine import _hermite_first_reach, run_batch
from siad_sim_nodes.batch.trajectory import integrate_flight
from siad_sim_nodes.core import CaseConfig, DampingParameterization, InitialState, run_case
from siad_sim_nodes.core.atmosphere import make_atmosphere
from siad_sim_nodes.core.pitch import pitch_terms
from siad_sim_nodes.core.simulation import build_vehicle, initial_trajectory_state
from siad_sim_nodes.core.trajectory import MachTrigger, integrate_trajectory
from siad_sim_nodes.errors import ConfigurationError

MACH_TOLERANCE = 0.005  # the issue's; measured 5.5e-5
SEED = BATCH_SEED
CASES = BATCH_CASES


def reference_trajectory(config):
    atmosphere = make_atmosphere(config.atmosphere, config.density_scale, config.atmosphere_table)
    vehicle = build_vehicle(config)
    return integrate_trajectory(
        vehicle,
        atmosphere,
        initial_trajectory_state(config, atmosphere),
        config.dt,
        config.end,
        MachTrigger(config.deploy_mach, config.deploy_check_every),
    )


# --- trajectory groups: bitwise the reference ----------------------------------------------


@pytest.mark.parametrize(
    "config",
    [
        CaseConfig(siad="isotensoid"),
        CaseConfig(siad="tension_cone"),
        CaseConfig(siad=None),
        CaseConfig(siad="isotensoid", density_scale=1.07, deploy_check_every=5, inflation_duration=0.5),
        CaseConfig(
            siad="tension_cone",
            inflation_duration=0.0,
            initial=InitialState(mach=5.5, altitude=9000.0, flight_path_angle_deg=-5.0),
        ),
    ],
    ids=["iso", "tc", "none", "iso-dispersed", "tc-instant-inflation"],
)
def test_trajectory_group_is_bitwise_the_reference(config):
    group = integrate_flight(config)
    ref = reference_trajectory(config)
    terms = pitch_terms(ref.density, ref.velocity, ref.aero)
    assert group.end_reason == ref.end_reason and group.deploy_time == ref.deploy_time
    for mine, theirs in (
        (group.time, ref.time),
        (group.mach, ref.mach),
        (group.fraction, ref.aero.inflation_fraction),
        (group.heave, terms.heave),
        (group.damping, terms.damping),
        (group.stiffness, terms.stiffness),
    ):
        assert np.array_equal(mine, theirs)


def test_tabulated_atmosphere_trajectory_is_bitwise_the_reference(tmp_path):
    glenn = make_atmosphere("glenn")
    heights = [float(h) for h in np.linspace(0.0, 20_000.0, 81)]
    rows = [glenn(h) for h in heights]
    path = tmp_path / "profile.csv"
    with open(path, "w") as handle:
        handle.write("altitude_m,temperature_K,pressure_Pa,density_kg_m3\n")
        for h, s in zip(heights, rows):
            handle.write(f"{h!r},{s.temperature!r},{s.pressure!r},{s.density!r}\n")
    config = CaseConfig(atmosphere="tabulated", atmosphere_table=str(path), density_scale=0.95)
    group, ref = integrate_flight(config), reference_trajectory(config)
    assert np.array_equal(group.mach, ref.mach)
    terms = pitch_terms(ref.density, ref.velocity, ref.aero)
    assert np.array_equal(group.stiffness, terms.stiffness)


# --- agreement with the reference -------------------------------------------------------------


@pytest.fixture(scope="module")
def agreement():
    """The random cases, their reference summaries and the batch engine's results.

    The summaries are the stored ones except every LIVE_EVERY-th, recomputed here (with its
    alpha history) once checked against the stored one (the module docstring)."""
    cases = random_cases(CASES, SEED)
    rows = load_fixture(BATCH_FIXTURE)["cases"]
    hint = regenerate_hint(BATCH_TOOL)
    stored_cases = [{"siad": row["siad"], "damping": row["damping"]} for row in rows]
    assert stored_cases == [case_key(c) for c in cases], (
        f"not the stored random_cases({CASES}, {SEED}); {hint}"
    )
    reference = [{name: row[name] for name in BATCH_FIELDS} for row in rows]
    live_cases = list(range(0, CASES, LIVE_EVERY))
    with ProcessPoolExecutor(max_workers=2) as pool:
        live = list(pool.map(reference_summary, [cases[i] for i in live_cases], chunksize=2))
    stale = []
    for i, summary in zip(live_cases, live):
        stored = reference[i]
        stale += [
            f"case {i} {name}: live {summary[name]!r}, stored {stored[name]!r}"
            for name in BATCH_FIELDS
            if not (
                close(summary[name], stored[name], LIVE_TOLERANCE)
                if name in BATCH_CLOSE
                else summary[name] == stored[name]
            )
        ]
        reference[i] = summary
    assert not stale, f"the stored reference summaries differ from the live ones; {hint}\n" + "\n".join(
        stale[:10]
    )
    batch = run_batch(cases)
    return cases, reference, batch


@pytest.mark.slow
def test_random_cases_span_every_parameterization_and_both_siads(agreement):
    cases, _, _ = agreement
    used = {
        (c.siad, name)
        for c in cases
        for name, default in (
            ("cmq_max", None),
            ("scale", 1.0),
            ("delta_mach", 0.0),
            ("delta_alpha_deg", 0.0),
        )
        if getattr(c.damping, name) != default
    }
    assert used == {
        (s, p)
        for s in ("isotensoid", "tension_cone")
        for p in ("cmq_max", "scale", "delta_mach", "delta_alpha_deg")
    }


@pytest.mark.slow
def test_batch_matches_the_reference_on_200_random_cases(agreement):
    cases, reference, batch = agreement
    deltas, disagreements = [], []
    for i, (config, ref, res) in enumerate(zip(cases, reference, batch)):
        a, b = ref["mach_alpha_10"], res.mach_alpha_limit
        if (a is None) != (b is None):
            disagreements.append((i, config.siad, config.damping, a, b))
        elif a is not None:
            deltas.append((abs(a - b), i))
        # everything that does not depend on the pitch integrator is the reference's, exactly
        assert res.mach_final == ref["mach_final"] and res.time_final == ref["time_final_s"]
        assert res.end_reason == ref["end_reason"] and res.deploy_time == ref["deploy_time_s"]
        assert res.deploy_mach == ref["deploy_mach"]
    assert not disagreements, f"exceeded-at-all disagreements: {disagreements}"
    worst, where = max(deltas)
    assert worst <= MACH_TOLERANCE, f"case {where}: |dM| = {worst:.2e}"
    corrected = sum(r["corrected"] for r in reference)
    assert corrected <= CASES // 50, f"{corrected} reference crossings taken from its samples"
    # both outcomes are represented: cases that exceed 10 deg and cases that never do
    assert len(deltas) >= CASES // 2 and any(r["mach_alpha_10"] is None for r in reference)


@pytest.mark.slow
def test_histories_follow_the_reference(agreement):
    """alpha at every node (histories=True) against the reference's samples, up to the crossing
    (after it both grow past 60 deg); and the full run gives the same M_alpha=10."""
    cases, reference, batch = agreement
    picked = list(range(0, CASES, LIVE_EVERY))  # the live reference summaries, with alpha_deg
    full = run_batch([cases[i] for i in picked], histories=True)
    for i, res in zip(picked, full):
        ref = reference[i]
        assert res.mach_alpha_limit == batch[i].mach_alpha_limit
        assert res.alpha_deg.shape == ref["alpha_deg"].shape == res.mach.shape == res.time.shape
        stop = ref["alpha_deg"].size
        if ref["time_alpha_10_s"] is not None:
            stop = int(ref["time_alpha_10_s"] / cases[i].dt)
        error = res.alpha_deg[:stop] - ref["alpha_deg"][:stop]
        assert math.sqrt(np.mean(error**2)) < 2e-3, i  # deg; measured < 5e-4
        assert res.max_abs_alpha_deg == pytest.approx(ref["max_abs_alpha_deg"], rel=0.05)


# --- properties of the engine --------------------------------------------------------------------


def test_a_case_gives_bitwise_the_same_result_alone_or_in_any_batch(monkeypatch):
    cases = random_cases(12, 7)
    together = run_batch(cases)
    monkeypatch.setattr(batch_engine, "MAX_BLOCK", 5)  # other block boundaries
    monkeypatch.setattr(batch_engine, "MAX_TABLES", 1)
    split = run_batch(list(reversed(cases)))[::-1]
    alone = [run_batch([c])[0] for c in cases[:4]]
    for a, b in zip(together, split):
        assert (a.mach_alpha_limit, a.time_alpha_limit) == (b.mach_alpha_limit, b.time_alpha_limit)
    for a, b in zip(together, alone):
        assert (a.mach_alpha_limit, a.time_alpha_limit) == (b.mach_alpha_limit, b.time_alpha_limit)


@pytest.mark.integration
def test_campaign_style_cases_agree_with_the_reference():
    """Dispersed density, initial attitude and rates, a slow deploy check and a long inflation:
    each case its own trajectory group."""
    cases = [
        CaseConfig(
            siad="isotensoid", density_scale=1.08, initial=InitialState(alpha_deg=3.1, alpha_dot_deg=-2.5)
        ),
        CaseConfig(
            siad="tension_cone",
            density_scale=0.93,
            damping=DampingParameterization(scale=0.9, delta_mach=0.1),
            initial=InitialState(alpha_deg=-1.2, alpha_dot_deg=1.0),
        ),
        CaseConfig(
            siad="isotensoid",
            inflation_duration=3.0,
            deploy_check_every=7,
            damping=DampingParameterization(cmq_max=0.8, delta_alpha_deg=1.5),
        ),
        CaseConfig(siad=None, initial=InitialState(alpha_deg=0.5)),
    ]
    for res, config in zip(run_batch(cases), cases):
        ref = run_case(config).summary()
        assert (ref["mach_alpha_10"] is None) == (res.mach_alpha_limit is None)
        if res.mach_alpha_limit is not None:
            assert abs(res.mach_alpha_limit - ref["mach_alpha_10"]) <= MACH_TOLERANCE


def test_alpha_beyond_the_limit_at_the_start_crosses_at_t0():
    config = CaseConfig(initial=InitialState(alpha_deg=-12.0))
    result = run_batch([config])[0]
    assert result.time_alpha_limit == 0.0
    assert result.mach_alpha_limit == pytest.approx(6.0, abs=1e-12)


def test_a_peak_inside_one_step_is_found():
    """A cubic that rises from 9.9 to a peak above 10 and falls back to 9.9 inside the unit step
    (both ends below the limit): the crossing is found, at the root of p(x) = 10."""
    a0 = a1 = 9.9
    d0, d1 = 1.0, -1.0  # p(x) = 9.9 + x - x^2: peak 10.15 at x = 0.5
    x = _hermite_first_reach(a0, a1, d0, d1, 10.0)
    assert x == pytest.approx((1 - math.sqrt(1 - 0.4)) / 2, abs=1e-12)
    assert _hermite_first_reach(a0, a1, 0.2, -0.2, 10.0) is None  # peak 9.95
    assert _hermite_first_reach(-9.9, -9.9, -1.0, 1.0, 10.0) == pytest.approx(x, abs=1e-12)


def test_bad_input_is_rejected():
    with pytest.raises(ConfigurationError):
        run_batch([object()])
    with pytest.raises(ConfigurationError):
        run_batch([CaseConfig()], scheme="euler")
    assert run_batch([]) == []


def test_without_histories_a_crossed_case_reports_no_peak():
    never, crossed = run_batch([CaseConfig(damping=DampingParameterization(scale=0.0)), CaseConfig()])
    assert never.mach_alpha_limit is None and 0.0 < never.max_abs_alpha_deg < 10.0
    assert crossed.mach_alpha_limit is not None and crossed.max_abs_alpha_deg is None
    assert crossed.summary()["siad"] == "isotensoid" and crossed.time is None
    full = run_batch([replace(CaseConfig())], histories=True)[0]
    assert full.mach_alpha_limit == crossed.mach_alpha_limit and full.max_abs_alpha_deg > 10.0


@pytest.mark.integration
def test_a_finer_node_spacing_keeps_the_40_ms_step_and_agrees():
    """dt = 5 ms: the step spans 8 node intervals (batch.engine.default_intervals)."""
    assert batch_engine.default_intervals(0.005) == 8 and batch_engine.default_intervals(0.01) == 4
    config = CaseConfig(siad="tension_cone", dt=0.005)
    ref = run_case(config).summary()
    res = run_batch([config])[0]
    assert abs(res.mach_alpha_limit - ref["mach_alpha_10"]) <= MACH_TOLERANCE
    assert res.mach_final == ref["mach_final"]

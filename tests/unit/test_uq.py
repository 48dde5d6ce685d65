"""Unit tests of siad_sim_nodes.uq: the input file, the sampling and the statistics."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from siad_sim_nodes.core import CaseConfig
from siad_sim_nodes.errors import ConfigurationError
from siad_sim_nodes.uq import analysis
from siad_sim_nodes.uq.run import build_cases, latin_hypercube
from siad_sim_nodes.uq.spec import CMQ_FACTORS, INPUTS, apply, load_spec


def test_default_spec_declares_every_input_with_a_basis():
    spec = load_spec()
    assert spec.cases_per_siad == 2000 and spec.table_variants == 64
    assert spec.siads == ("isotensoid", "tension_cone")
    assert {u.name for u in spec.inputs} == set(INPUTS)
    for u in spec.inputs:
        assert len(u.basis) > 40, u.name  # a sentence, not a placeholder
        low, high = u.extremes()[0], u.extremes()[-1]
        assert u.categorical or low < high


def write(tmp_path, text):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


GOOD = "inputs:\n  density_scale: {distribution: uniform, low: 0.9, high: 1.1, basis: a stated reason}\n"


@pytest.mark.parametrize(
    "text,key",
    [
        ("cases: 3\n" + GOOD, "cases: unknown key"),
        (
            "inputs:\n  density: {distribution: uniform, low: 0.9, high: 1.1, basis: b}\n",
            "inputs.density: unknown input",
        ),
        (
            "inputs:\n  density_scale: {distribution: uniform, low: 0.9, high: 1.1}\n",
            "inputs.density_scale.basis",
        ),
        (
            "inputs:\n  density_scale: {distribution: uniform, low: 1.2, high: 1.1, basis: b}\n",
            "low <= mode <= high",
        ),
        (
            "inputs:\n  density_scale: {distribution: lognormal, low: 1, high: 2, basis: b}\n",
            "distribution='lognormal'",
        ),
        (
            "inputs:\n  mass_reading: {distribution: choice, values: [heavy], basis: b}\n",
            "'heavy' is not accepted",
        ),
        ("inputs:\n  deploy_mach: {distribution: uniform, low: 4, high: 7, basis: b}\n", "values outside"),
        ("cases_per_siad: 0\n" + GOOD, "cases_per_siad=0"),
        ("table_variants: 65\n" + GOOD, "table_variants=65"),
    ],
)
def test_bad_spec_is_one_configuration_error_naming_the_key(tmp_path, text, key):
    path = write(tmp_path, text)
    with pytest.raises(ConfigurationError) as info:
        load_spec(path)
    message = str(info.value)
    assert str(path) in message and key in message and "\n" not in message


def test_latin_hypercube_has_one_point_per_stratum():
    u = latin_hypercube(50, 3, np.random.default_rng(1))
    assert u.shape == (50, 3) and np.all((u >= 0.0) & (u < 1.0))
    for d in range(3):
        assert sorted(np.floor(u[:, d] * 50).astype(int).tolist()) == list(range(50))


def test_quantiles_of_the_distributions(tmp_path):
    spec = load_spec(
        write(
            tmp_path,
            "inputs:\n"
            "  density_scale: {distribution: triangular, low: 0.8, mode: 1.0, high: 1.1, basis: b}\n"
            "  deploy_mach: {distribution: normal, mean: 5.0, sigma: 0.1, high: 5.05, basis: b}\n"
            "  mass_reading: {distribution: choice, values: [includes_stowed_siad, excludes_stowed_siad],"
            " weights: [3, 1], basis: b}\n",
        )
    )
    tri, normal, choice = spec.inputs
    assert tri.quantile(0.0) == 0.8 and tri.quantile(2.0 / 3.0) == pytest.approx(1.0)
    assert normal.quantile(0.5) == pytest.approx(5.0) and normal.quantile(0.999) == 5.05  # clipped
    assert normal.extremes()[0] == pytest.approx(4.8, abs=1e-6)  # mean - 2 sigma
    assert choice.quantile(0.74) == "includes_stowed_siad" and choice.quantile(0.76) == "excludes_stowed_siad"


def test_cases_sample_pool_and_one_at_a_time():
    spec = load_spec().with_overrides(cases=128, siads=["tension_cone"])
    cases = build_cases(spec)
    samples = [c for c in cases if c.kind == "sample"]
    oat = [c for c in cases if c.kind.startswith("oat_")]
    nominal = [c for c in cases if c.kind == "nominal"]
    assert len(samples) == 128 and len(nominal) == 1
    assert len(oat) == sum(len(u.extremes()) for u in spec.inputs)
    for name in CMQ_FACTORS:  # drawn from the table-variant pool
        assert len({c.values[name] for c in samples}) <= spec.table_variants
    assert len({c.values["density_scale"] for c in samples}) == 128  # per case
    base = nominal[0].values
    for c in oat:
        moved = [k for k in base if c.values[k] != base[k]]
        assert moved == [c.varied] or (moved == [] and c.values[c.varied] == base[c.varied])
    assert nominal[0].config == CaseConfig(siad="tension_cone")  # nominal = the packaged case
    again = build_cases(spec)
    assert [c.values for c in again] == [c.values for c in cases]  # seeded


def test_apply_sets_every_input():
    config = apply(
        CaseConfig(siad="iso"),
        {
            "density_scale": 0.9,
            "initial_alpha_deg": 1.5,
            "initial_alpha_dot_deg": -3.0,
            "mass_reading": "excludes_stowed_siad",
            "inflation_duration_s": 2.0,
            "deploy_mach": 4.95,
            "cmq_edge_scale": 1.1,
            "siad_cm_alpha_scale": 0.95,
        },
    )
    assert (config.density_scale, config.inflation_duration, config.deploy_mach) == (0.9, 2.0, 4.95)
    assert (config.initial.alpha_deg, config.initial.alpha_dot_deg) == (1.5, -3.0)
    assert config.mass_reading == "excludes_stowed_siad"
    assert config.tables.cmq_edge_scale == 1.1 and config.tables.siad_cm_alpha_scale == 0.95


def test_first_order_sobol_on_a_known_function():
    """y = x1 + 0.3 x2^2 on uniform [0, 1]^3: S1 = Var(x1) / Var(y) = (1/12) / (1/12 + 0.09 * 4/45)
    = 0.913, S2 = 0.087, S3 = 0; the estimator's noise floor is ~0.01 at n = 2000 (module
    docstring), so 0.02 absolute."""
    rng = np.random.default_rng(3)
    x = latin_hypercube(2000, 3, rng)
    cases = [SimpleNamespace(values={"a": a, "b": b, "c": c}, mach_alpha_10=a + 0.3 * b * b) for a, b, c in x]
    s = analysis.sobol_first_order(cases, "mach_alpha_10", ["a", "b", "c"], lambda name: False)
    var1, var2 = 1 / 12, 0.09 * (1 / 5 - 1 / 9)
    assert s["a"] == pytest.approx(var1 / (var1 + var2), abs=0.02)
    assert s["b"] == pytest.approx(var2 / (var1 + var2), abs=0.02)
    assert s["c"] == pytest.approx(0.0, abs=0.02)


def test_percentiles_count_never_as_below_the_floor():
    cases = [SimpleNamespace(m=v) for v in [None] * 10 + list(np.linspace(1.0, 2.0, 90))]
    p = analysis.percentiles(cases, "m")
    assert p["never"] == 10 and p["p5"] is None and p["p50"] is not None and p["p95"] > p["p50"]
    assert analysis.inside(None, 2.0, 0.5) and not analysis.inside(1.0, 2.0, 2.5)
    assert math.isclose(p["mean"], np.mean([0.8] * 10 + list(np.linspace(1.0, 2.0, 90))))

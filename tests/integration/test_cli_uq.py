"""`siad-sim uq` end to end: files, statistics, and that its cases are ordinary cases.

A small run (48 Latin-hypercube cases per SIAD, one process) of the packaged default
inputs; the 2000-per-SIAD timing is a measurement (docs/uq.md), not a test."""

from __future__ import annotations

import csv
import json

import pytest
from helpers import run_cli

from siad_sim_nodes.core import CaseConfig, run_case
from siad_sim_nodes.uq.spec import INPUTS, apply, load_spec

CASES = 48


@pytest.fixture(scope="module")
def uq_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("uq")
    done = run_cli("uq", "--cases", CASES, "--jobs", "1", "--out", out, "--no-progress", timeout=900)
    assert done.returncode == 0, done.stderr
    return out, done.stdout


def test_uq_writes_its_files_and_the_paper_table(uq_run):
    out, stdout = uq_run
    for name in (
        "cases.csv",
        "summary.json",
        "report.md",
        "tornado_isotensoid.png",
        "tornado_tension_cone.png",
    ):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["paper_vs_ours"]
    assert [(r["siad"], r["figure_of_merit"]) for r in rows] == [
        (s, f) for s in ("isotensoid", "tension_cone") for f in ("mach_alpha_10", "mach_alpha_10_envelope")
    ]
    for r in rows:
        assert r["p5"] <= r["p50"] <= r["p95"]
        assert r["paper_inside_5_95"] == (r["p5"] <= r["paper"] <= r["p95"])
    for entry in summary["siads"].values():
        for figure in ("mach_alpha_10", "mach_alpha_10_envelope"):
            data = entry[figure]
            assert {row["input"] for row in data["tornado"]} == set(INPUTS)
            swings = [row["swing"] for row in data["tornado"]]
            assert swings == sorted(swings, reverse=True)
            assert set(data["sobol_first_order"]) == set(INPUTS)
            assert all(0.0 <= v <= 1.0 for v in data["sobol_first_order"].values())
            assert data["percentiles"]["cases"] == CASES
    report = (out / "report.md").read_text()
    assert "## Paper against ours" in report and "first-order Sobol" in report
    assert "inside" in stdout and "largest one-at-a-time swings" in stdout


def test_uq_cases_are_ordinary_cases(uq_run):
    """Rebuilt from cases.csv and run through the reference (run_case), three sample cases
    give the batch engine's M_alpha=10 within 1e-4 (the engines' agreement,
    tests/integration/test_engine_agreement.py, is 1e-4 on both figures)."""
    out, _ = uq_run
    with open(out / "cases.csv", newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["kind"] == "sample"]
    assert len(rows) == 2 * CASES
    spec = load_spec()
    kinds = {u.name: u.categorical for u in spec.inputs}
    for row in rows[:: len(rows) // 3][:3]:
        values = {k: (row[k] if kinds[k] else float(row[k])) for k in INPUTS}
        result = run_case(apply(CaseConfig(siad=row["siad"]), values))
        assert result.mach_alpha_limit == pytest.approx(float(row["mach_alpha_10"]), abs=1e-4)
        assert result.mach_alpha_limit_envelope == pytest.approx(
            float(row["mach_alpha_10_envelope"]), abs=1e-4
        )


def test_uq_bad_spec_exits_2_in_one_line(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("inputs:\n  density_scale: {distribution: uniform, low: 0.9, high: 1.1}\n")
    done = run_cli("uq", spec, "--cases", 4, "--no-progress")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "inputs.density_scale.basis" in lines[0] and "Traceback" not in done.stderr
    done = run_cli("uq", tmp_path / "missing.yaml")
    assert done.returncode == 2 and "no such file" in done.stderr

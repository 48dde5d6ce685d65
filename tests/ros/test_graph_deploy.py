"""The deploy logic as flight software in the ROS graph (issue 5): SIAD command near Mach 5,
the paper's point about parachute policies, and the graph campaign engine against the
in-process one."""

from __future__ import annotations

import pytest
from helpers import ROOT, run_cli
from test_graph import SCENARIOS, graph_run


def command_events(summary):
    return {e["event"]: e for e in summary["events"]}


@pytest.mark.slow
def test_policies_in_the_graph(tmp_path):
    """Nominal sensors: the SIAD command within 0.05 of Mach 5 (true Mach at the command);
    mach_target 2.0 opens the parachute beyond 10 deg; alpha_guard opens it within 10 deg
    with the window's upper bound at Mach 2.5 or above."""
    result, naive, _ = graph_run(tmp_path, SCENARIOS / "policy_mach_target.yaml", name="naive")
    assert result.returncode == 0, result.stderr
    result, guard, out = graph_run(tmp_path, SCENARIOS / "policy_alpha_guard.yaml", name="guard")
    assert result.returncode == 0, result.stderr
    for summary in (naive, guard):
        siad = command_events(summary)["SIAD_INFLATION_START"]
        assert abs(siad["true_mach"] - 5.0) <= 0.05
    chute = command_events(naive)["PARACHUTE_DEPLOYED"]
    assert chute["true_mach"] == pytest.approx(2.0, abs=0.05)
    assert abs(chute["alpha_deg"]) > 10.0
    chute = command_events(guard)["PARACHUTE_DEPLOYED"]
    assert abs(chute["alpha_deg"]) <= 10.0
    params = (out / "params.yaml").read_text()
    assert "chute_window_max_mach: 2.6" in params


@pytest.mark.slow
def test_graph_campaign_matches_in_process(tmp_path):
    """A 4-run --graph campaign on two jobs (two graphs in their own ROS domains, each flying
    its runs on one graph reset between runs) writes the runs.csv of the in-process engine,
    byte for byte: the same seeds give the same commands, states, faults and figures of merit
    (issue 11). Faults count up to the run's end, where the in-process engine stops
    (graph.runner.faults_by_end)."""
    scenario = ROOT / "scenarios" / "nominal_iso_noise.yaml"
    for engine, extra in (("graph", ["--graph", "--jobs", 2]), ("inprocess", [])):
        out = tmp_path / engine
        result = run_cli(
            "campaign", scenario, "--runs", 4, "--out", out, "--no-progress", *extra, timeout=900
        )
        assert result.returncode == 0, result.stderr
    graph, inprocess = ((tmp_path / e / "runs.csv").read_text() for e in ("graph", "inprocess"))
    assert len(graph.splitlines()) == 5
    assert graph == inprocess

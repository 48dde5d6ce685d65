"""One graph for many runs (issue 11): a parked graph reset to the next run's spec records what
a fresh graph records, a team's external node resets through the interface contract, and a node
that does not reset is a named fault after which the next run gets a fresh graph.

The runs go through graph.orchestrator.Run with a GraphSession in this test process (as a
one-job `campaign --graph` does); each graph holds its own ROS domain (DomainLock).
"""

from __future__ import annotations

import sys

import pytest
from helpers import ROOT, recorded_messages

from siad_sim_nodes.campaign import load_scenario, simulate
from siad_sim_nodes.graph.orchestrator import GraphSession, Run, RunOptions

SHORT = ROOT / "scenarios" / "graph" / "short_noisy_iso.yaml"
TEAM = ROOT / "scenarios" / "fsw" / "team_rule_tc.yaml"
FIXTURES = ROOT / "tests" / "fixtures" / "fsw"

pytestmark = pytest.mark.slow


def fly(spec, out, session=None, **options):
    return Run(
        spec, RunOptions(out_dir=out, quiet=True, write_rrd=False, session=session, **options)
    ).execute()


def pids(summary):
    return {p["name"]: p["pid"] for p in summary["processes"]}


@pytest.fixture
def session():
    s = GraphSession()
    yield s
    s.close()


def test_a_reset_graph_records_exactly_what_a_fresh_graph_records(tmp_path, session):
    """Three runs (different sensor seeds) on one graph: the second and third reset it, keep
    every process, and the third run's recording equals, topic by topic and byte for byte
    (publish time and CDR; tests/helpers.recorded_messages), that of a fresh graph given the
    same spec. The runs before must leave nothing behind: the reset run's sensor stream is
    its own seed's, not the previous run's."""
    specs = load_scenario(SHORT).runs(3)
    reused = [fly(spec, tmp_path / f"reused-{spec.index}", session) for spec in specs]
    for summary in reused:
        assert summary["status"] == "ok", summary["fault"]
        assert summary["recording_complete"], summary["messages"]
    assert [s["graph"]["sequence"] for s in reused] == [0, 1, 2]
    assert [s["graph"]["fresh"] for s in reused] == [True, False, False]
    assert pids(reused[0]) == pids(reused[1]) == pids(reused[2])
    assert session.graphs_started == 1 and session.resets == 2

    fresh = fly(specs[2], tmp_path / "fresh-2")
    assert fresh["status"] == "ok" and fresh["graph"]["fresh"]
    assert set(pids(fresh).values()).isdisjoint(pids(reused[2]).values())
    expected = recorded_messages(tmp_path / "fresh-2")
    got = recorded_messages(tmp_path / "reused-2")
    assert set(got) == set(expected)
    for topic in expected:
        assert got[topic] == expected[topic], f"{topic} differs from a fresh graph's"
    first = recorded_messages(tmp_path / "reused-1")
    assert first["/sensors/air_data"] != got["/sensors/air_data"]  # another run's seed
    assert reused[2]["mach_alpha_10"] == fresh["mach_alpha_10"]


def test_a_team_node_resets_through_the_contract_and_flies_like_the_plugin(tmp_path, session):
    """The example team's external node (fsw.ros.LockstepFlightSoftware, which answers RunReset)
    flies two dispersed runs on one process-per-node graph: one start, one reset, the same
    team process, and each run's command steps equal the in-process engine's."""
    team = {"command": [sys.executable, "-m", "team_fsw.node"], "cwd": str(ROOT)}
    scenario = load_scenario(TEAM, [("deploy_logic.external", team)])
    summaries = [
        fly(spec, tmp_path / f"run-{spec.index}", session, process_per_node=True) for spec in scenario.runs(2)
    ]
    for summary in summaries:
        assert summary["status"] == "ok", summary["fault"]
        assert summary["recording_complete"], summary["messages"]
    assert [s["graph"]["fresh"] for s in summaries] == [True, False]
    assert pids(summaries[0])["fsw"] == pids(summaries[1])["fsw"]
    for spec, summary in zip(scenario.runs(2), summaries):
        plugin = [(c.command, c.step) for c in simulate(load_scenario(TEAM).runs(2)[spec.index]).commands]
        assert [(c["command"], c["step"]) for c in summary["fsw"]["commands"]] == plugin


def test_a_node_that_does_not_reset_is_named_and_the_next_run_gets_a_fresh_graph(tmp_path, session):
    """The node written from the interface document alone (tests/fixtures/fsw/blind_node.py)
    predates resets: it never answers RunReset. Its second run on a parked graph is a fault
    naming it and what it owes; the graph is stopped, and the session flies that layout on
    fresh graphs from then on (one lost run, not every second one)."""
    blind = {"command": [sys.executable, str(FIXTURES / "blind_node.py")], "cwd": str(ROOT)}
    scenario = load_scenario(TEAM, [("deploy_logic.external", blind)])
    specs = scenario.runs(3)
    settings = {"run.start_timeout_s": 5.0}
    first = fly(specs[0], tmp_path / "first", session, settings=settings)
    assert first["status"] == "ok", first["fault"]
    second = fly(specs[1], tmp_path / "second", session, settings=settings)
    assert second["status"] == "fault"
    assert "did not reset" in second["fault"] and "next_step=1" in second["fault"], second["fault"]
    assert "/siad/run" in second["fault"]
    assert not second["graph"]["parked"] and session.parked is None
    third = fly(specs[2], tmp_path / "third", session, settings=settings)
    assert third["status"] == "ok", third["fault"]
    assert third["graph"] == {"sequence": 0, "fresh": True, "parked": False, "park_problem": None}
    assert session.graphs_started == 2 and len(session.no_reuse) == 1

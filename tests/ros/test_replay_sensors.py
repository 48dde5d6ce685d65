"""Playback as a test fixture (issue 4): a recorded run's sensor stream, replayed into the
deploy logic open loop, reproduces the recorded commands at the same sim times; a changed
trigger threshold shows up as a reported difference."""

from __future__ import annotations

import json

import pytest
from helpers import ROOT, run_cli

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def nominal_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("nominal") / "run"
    result = run_cli("run", "--out", out, "--no-rrd", "--json", timeout=400)
    assert result.returncode == 0, result.stderr
    return out


def test_replay_reproduces_the_recorded_commands(nominal_run, tmp_path):
    result = run_cli(
        "run",
        "--replay-sensors",
        nominal_run / "bag",
        "--out",
        tmp_path / "replay",
        "--no-rrd",
        "--json",
        timeout=400,
    )
    assert result.returncode == 0, result.stderr
    replay = json.loads(result.stdout)["replay"]
    assert replay["differences"] == []
    recorded = [(c["command"], c["step"], c["sim_time"]) for c in replay["recorded_commands"]]
    replayed = [(c["command"], c["step"], c["sim_time"]) for c in replay["replayed_commands"]]
    assert len(recorded) == 2 and recorded == replayed


def test_a_changed_threshold_is_reported(nominal_run, tmp_path):
    scenario = tmp_path / "lower_guard.yaml"
    scenario.write_text("deploy_logic: {policy: combined, alpha_guard_deg: 3.0}\n")
    result = run_cli(
        "run",
        scenario,
        "--replay-sensors",
        nominal_run / "bag",
        "--out",
        tmp_path / "replay",
        "--no-rrd",
        "--json",
        timeout=400,
    )
    assert result.returncode == 1, result.stderr
    differences = json.loads(result.stdout)["replay"]["differences"]
    assert [d["command"] for d in differences] == ["PARACHUTE_DEPLOY"]
    assert differences[0]["replayed"]["step"] < differences[0]["recorded"]["step"]


def test_a_team_plug_in_replays_its_own_run_and_differs_from_the_builtin(nominal_run, tmp_path):
    """--fsw SPEC with --replay-sensors: the example team's rule (examples/team_fsw, installed
    by the set-up) replayed on the sensors of its own graph run gives the recorded commands;
    on the built-in logic's nominal run it opens the parachute elsewhere (a reported difference:
    the team rule waits for sensed Mach < 2.2, the built-in one opens at its window)."""
    scenario = ROOT / "scenarios" / "fsw" / "team_rule_tc.yaml"
    team_run = tmp_path / "team"
    result = run_cli("run", scenario, "--out", team_run, "--no-rrd", "--json", timeout=400)
    assert result.returncode == 0, result.stderr
    spec = "team_fsw.rule:TeamRule"
    replay = run_cli(
        "run", scenario, "--replay-sensors", team_run / "bag", "--fsw", spec,
        "--out", tmp_path / "replay_team", "--no-rrd", "--json", timeout=400,
    )  # fmt: skip
    assert replay.returncode == 0, replay.stderr
    summary = json.loads(replay.stdout)["replay"]
    assert summary["differences"] == [] and len(summary["replayed_commands"]) == 2
    other = run_cli(
        "run", scenario, "--replay-sensors", nominal_run / "bag", "--fsw", spec,
        "--out", tmp_path / "replay_nominal", "--no-rrd", "--json", timeout=400,
    )  # fmt: skip
    assert other.returncode == 1, other.stderr
    assert json.loads(other.stdout)["replay"]["differences"]

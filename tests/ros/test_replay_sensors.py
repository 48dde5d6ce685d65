"""Playback as a test fixture (issue 4): a recorded run's sensor stream, replayed into the
deploy logic open loop, reproduces the recorded commands at the same sim times; a changed
trigger threshold shows up as a reported difference."""

from __future__ import annotations

import json

import pytest
from helpers import run_cli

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

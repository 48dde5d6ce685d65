"""The flight-software socket through the ROS 2 graph (docs/fsw_interface.md).

The example team's rule (examples/team_fsw) gives the same command steps as a plug-in in the
deploy-logic node, as the team's own external node in lockstep, and as a plug-in in the
in-process campaign engine; every way a team's software can break the contract is a named
fault, exit status 1, with a readable recording; an unmodified node runs paced; parameters of
the running deploy logic are read-only."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from helpers import ROOT, SIAD_SIM, run_cli

from siad_sim_nodes.campaign.engine import simulate
from siad_sim_nodes.config.scenario import load_scenario
from siad_sim_nodes.recording import open_bag

SCENARIO = ROOT / "scenarios" / "fsw" / "team_rule_tc.yaml"
FIXTURES = ROOT / "tests" / "fixtures" / "fsw"


def run_json(tmp_path, name, *args, timeout=300):
    done = run_cli("run", SCENARIO, "--out", tmp_path / name, "--no-rrd", "--json", *args, timeout=timeout)
    summary = json.loads((tmp_path / name / "summary.json").read_text())
    return done, summary


def command_steps(summary):
    return [(c["command"], c["step"]) for c in summary["fsw"]["commands"]]


@pytest.mark.slow
def test_plugin_external_node_and_in_process_engine_give_the_same_steps(tmp_path):
    spec = load_scenario(SCENARIO).nominal()
    in_process = [(c.command, c.step) for c in simulate(spec).commands]
    plugin_run, plugin = run_json(tmp_path, "plugin")
    node_run, node = run_json(tmp_path, "node", "--fsw-command", f"{sys.executable} -m team_fsw.node")
    assert plugin_run.returncode == 0 and node_run.returncode == 0, (plugin["fault"], node["fault"])
    assert len(in_process) == 2 and in_process[0][0] == "SIAD_DEPLOY"
    assert command_steps(plugin) == in_process == command_steps(node)
    assert plugin["fsw"]["kind"] == "plugin" and plugin["fsw"]["spec"] == "team_fsw.rule:TeamRule"
    assert node["fsw"]["kind"] == "external" and node["fsw"]["node"] == "team_fsw"
    assert plugin["recording_complete"] and node["recording_complete"]
    assert all(c["latency_steps"] == 1 for c in node["fsw"]["commands"])  # lockstep: acts at k + 1
    assert len(node["fsw"]["fingerprint_sha256"]) == 64


@pytest.mark.slow
def test_a_node_written_from_the_interface_document_alone_runs_in_lockstep(tmp_path):
    """tests/fixtures/fsw/blind_node.py: plain rclpy, written from docs/fsw_interface.md by
    someone who had not read the code; it worked at its first run. Its rule is the example
    team's without the 2-tick Mach confirmation, so its SIAD command comes earlier (measured:
    step 725 against 730) and its parachute at the same step (2150)."""
    done, summary = run_json(
        tmp_path, "blind", "--fsw-command", f"{sys.executable} {FIXTURES / 'blind_node.py'}"
    )
    assert done.returncode == 0, summary["fault"]
    assert summary["status"] == "ok" and summary["recording_complete"]
    assert summary["fsw"]["kind"] == "external" and summary["fsw"]["mode"] == "lockstep"
    steps = command_steps(summary)
    assert [c for c, _ in steps] == ["SIAD_DEPLOY", "PARACHUTE_DEPLOY"]
    plugin = [(c.command, c.step) for c in simulate(load_scenario(SCENARIO).nominal()).commands]
    assert steps[0][1] < plugin[0][1] and steps[1][1] == plugin[1][1]
    assert all(c["latency_steps"] == 1 for c in summary["fsw"]["commands"])


@pytest.mark.slow
def test_a_graph_campaign_of_the_plugin_equals_the_in_process_one(tmp_path):
    for engine in ("in-process", "graph"):
        args = ["campaign", SCENARIO, "--runs", "2", "--out", tmp_path / engine, "--no-progress"]
        done = run_cli(*(args + (["--graph"] if engine == "graph" else [])), timeout=600)
        assert done.returncode in (0, 1), done.stderr
    rows = {e: (tmp_path / e / "runs.csv").read_text().splitlines() for e in ("in-process", "graph")}
    # the SIAD and parachute command times of every run (columns 4 and 8 of runs.csv)
    steps = {e: [r.split(",")[4] + "," + r.split(",")[8] for r in rows[e][1:]] for e in rows}
    assert steps["in-process"] == steps["graph"]


FAULTS = {
    "crash": ["process 'fsw' (team_bad) exited with status 1", "crashed at tick 100"],
    "hang": ["team_bad did not acknowledge step 100 within"],
    "flood": ["flight software team_bad broke the contract", "a second SIAD_DEPLOY", "latched"],
    "chute_first": ["team_bad broke the contract", "PARACHUTE_DEPLOY at step 100 before SIAD_DEPLOY"],
    "bad_fields": ["team_bad broke the contract", "DeployCommand.command=7"],
    "wrong_qos": ["team_bad's publisher on /deploy/command is BEST_EFFORT", "requires RELIABLE"],
}

STARTUP_FAULTS = {"wrong_qos"}  # the start gate refuses these before step 0


@pytest.mark.slow
@pytest.mark.parametrize("mode", list(FAULTS))
def test_a_fault_of_the_team_s_software_is_named_and_leaves_a_readable_recording(tmp_path, mode):
    command = f"{sys.executable} {FIXTURES / 'faulty_fsw.py'} {mode}"
    done, summary = run_json(tmp_path, mode, "--fsw-command", command)
    assert done.returncode == 1
    assert summary["status"] == "fault"
    assert all(w in summary["fault"] for w in FAULTS[mode]), summary["fault"]
    assert summary["recording_error"] is None
    bag = open_bag(tmp_path / mode / "bag", verify=True)
    if mode in STARTUP_FAULTS:  # refused at start-up, before step 0: the recording is empty
        assert bag.message_count == 0 and summary["timing"]["lockstep_s"] is None
    else:
        assert bag.message_count > 0


@pytest.mark.slow
def test_a_plugin_that_raises_in_the_graph_is_named(tmp_path):
    done, summary = run_json(tmp_path, "raising", "--fsw", f"{FIXTURES / 'plugins.py'}:Raising")
    assert done.returncode == 1 and summary["status"] == "fault"
    assert all(w in summary["fault"] for w in ("plug-in", "Raising", "ZeroDivisionError")), summary["fault"]
    assert open_bag(tmp_path / "raising" / "bag", verify=True).message_count > 0


@pytest.mark.slow
def test_an_unmodified_node_runs_paced_and_its_latency_is_reported(tmp_path):
    done, summary = run_json(
        tmp_path,
        "paced",
        "--realtime",
        "4",
        "--fsw-command",
        f"{sys.executable} {FIXTURES / 'plain_paced_fsw.py'}",
    )
    assert done.returncode == 0, summary["fault"]
    fsw = summary["fsw"]
    assert fsw["mode"] == "paced" and fsw["realtime_factor"] == 4.0 and fsw["node"] == "plain_fsw"
    assert [c["command"] for c in fsw["commands"]] == ["SIAD_DEPLOY", "PARACHUTE_DEPLOY"]
    for c in fsw["commands"]:
        assert c["effect_step"] >= c["arrival_step"] >= c["step"] and c["latency_steps"] >= 1
    assert fsw["pacing"]["steps"] > 1000 and fsw["pacing"]["median_lateness_ms"] >= 0.0
    assert summary["recording_complete"]


@pytest.mark.slow
def test_an_attached_node_in_a_pinned_domain(tmp_path, ros_domain):
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain)}
    team = subprocess.Popen(
        [sys.executable, "-m", "team_fsw.node"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        args = ("--ros-domain", str(ros_domain), "--fsw-attach", "team_fsw")
        done, summary = run_json(tmp_path, "attached", *args)
        assert done.returncode == 0, summary["fault"]
        assert summary["ros_domain"] == ros_domain and summary["fsw"]["node"] == "team_fsw"
        assert [c["command"] for c in summary["fsw"]["commands"]] == ["SIAD_DEPLOY", "PARACHUTE_DEPLOY"]
    finally:
        team.send_signal(signal.SIGINT)
        team.wait(10)


def test_a_missing_node_is_reported_in_one_line(tmp_path, ros_domain):
    done = run_cli(
        "run",
        SCENARIO,
        "--out",
        tmp_path / "x",
        "--no-rrd",
        "--ros-domain",
        str(ros_domain),
        "--fsw-attach",
        "nobody_here",
        "--start-timeout",
        "3",
        timeout=120,
    )
    summary = json.loads((tmp_path / "x" / "summary.json").read_text())
    assert done.returncode == 1 and "no node nobody_here appeared" in summary["fault"]
    assert "Traceback" not in done.stderr


@pytest.mark.slow
def test_parameters_of_the_running_deploy_logic_are_read_only(tmp_path, ros_domain):
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    out = tmp_path / "ro"
    run = subprocess.Popen(
        SIAD_SIM + ["run", "--out", str(out), "--no-rrd", "--realtime", "1", "--ros-domain", str(ros_domain)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
    )
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor

        node = Node("ro_probe", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        client = node.create_client(SetParameters, "/siad_deploy_logic/set_parameters")
        deadline = time.monotonic() + 60
        while not client.wait_for_service(timeout_sec=0.5):
            assert time.monotonic() < deadline, "the deploy logic never offered its parameter service"
        lower_guard = Parameter("alpha_guard_deg", value=3.0).to_parameter_msg()
        request = SetParameters.Request(parameters=[lower_guard])
        future = client.call_async(request)
        deadline = time.monotonic() + 30
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        result = future.result().results[0]
        assert not result.successful and "read-only" in result.reason
    finally:
        run.send_signal(signal.SIGINT)
        run.wait(60)
        context.try_shutdown()

"""ROS graph tests of `siad-sim run`: agreement with the core, processes, topics, determinism,
faults and bad input. Each run gets its own ROS domain (the orchestrator's lock), and the
outside-subscriber test pins its own.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT, SIAD_SIM, recorded_messages, run_cli

SCENARIOS = ROOT / "scenarios" / "graph"


def graph_run(tmp_path, *args, name="run", timeout=400):
    out = tmp_path / name
    result = run_cli("run", *args, "--out", out, "--json", "--no-rrd", timeout=timeout)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return result, summary, out


def pids_alive(pids):
    alive = []
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        try:  # a zombie waiting for its parent is not running anything
            state = Path(f"/proc/{pid}/stat").read_text().split()[2]
        except OSError:
            continue
        if state != "Z":
            alive.append(pid)
    return alive


@pytest.mark.slow
@pytest.mark.parametrize(
    "siad, static_model",
    [("isotensoid", "linear"), ("tension_cone", "linear"), ("isotensoid", "newtonian")],
)
def test_graph_agrees_with_core(tmp_path, siad, static_model):
    """Both figures of merit within 0.02 in Mach, alpha within 0.1 deg RMS up to the crossing,
    and the same model ranges left at the same Mach (issues 3 and 13).

    The oracle scenario configures the graph exactly as `siad-sim case` (ideal sensors,
    deploy at the first step with Mach <= 5, parachute only at Mach 1.1). The tolerances are
    the issue's; the two integrate the same equations with the same RK45 (rtol 1e-6), so they
    agree far inside them (measured on the linear model: 1.1e-6 / 1.5e-6 in Mach and 3.2e-5 /
    8.7e-5 deg RMS in alpha, iso / tc). Ranges: those the core left before the graph's
    attitude history ended (the parachute command at Mach 1.1; the core flies on to 0.8).
    """
    from siad_sim_nodes.core import CaseConfig, run_case
    from siad_sim_nodes.graph.summary import pitch_history

    extra = ("--set", f"model.static_model={static_model}")
    result, summary, out = graph_run(tmp_path, SCENARIOS / f"oracle_{siad}.yaml", *extra)
    assert result.returncode == 0, result.stderr
    core = run_case(CaseConfig(siad=siad, static_model=static_model)).summary()
    for key in ("mach_alpha_10", "mach_alpha_10_envelope"):
        assert summary[key] is not None, key
        assert abs(summary[key] - core[key]) < 0.02, key
    times, alpha = pitch_history(out / "bag")
    upto = times <= core["time_alpha_10_s"]
    reference = run_case(CaseConfig(siad=siad, static_model=static_model))
    expected = np.interp(times[upto], reference.time, reference.alpha_deg)
    rms = math.sqrt(np.mean((np.degrees(alpha[upto]) - expected) ** 2))
    assert rms < 0.1
    assert summary["recording_complete"]
    ends = summary["attitude_model"]["ends_s"]
    core_left = {r["name"]: r for r in core["model_ranges"] if r["exceeded"] and r["first_time_s"] <= ends}
    graph_left = {r["name"]: r for r in summary["model_ranges"] if r["exceeded"]}
    assert set(graph_left) == set(core_left) and summary["model_range_exceeded"] == sorted(
        graph_left, key=lambda name: graph_left[name]["first_time_s"]
    )
    for name, r in graph_left.items():
        assert abs(r["first_mach"] - core_left[name]["first_mach"]) < 0.02, name
    events = [e for e in summary["events"] if e["event"] == "MODEL_RANGE_EXCEEDED"]
    assert [e["detail"].split(":")[0] for e in events] == summary["model_range_exceeded"]


def test_separate_processes_and_identical_modes(tmp_path):
    """Deploy logic and recorder have their own PIDs in both modes, every node its own with
    --process-per-node, and both modes publish byte-identical message sequences; two runs of
    the same scenario do too (determinism, issue 3)."""
    scenario = SCENARIOS / "short_noisy_iso.yaml"
    runs = {}
    for name, extra in (("composed_a", ()), ("composed_b", ()), ("per_node", ("--process-per-node",))):
        result, summary, out = graph_run(tmp_path, scenario, *extra, name=name)
        assert result.returncode == 0, result.stderr
        assert summary["recording_complete"], summary
        runs[name] = (summary, out)
    for name, (summary, out) in runs.items():
        pids = {p["name"]: p["pid"] for p in summary["processes"]}
        assert len(set(pids.values())) == len(pids)
        assert {"deploy_logic", "recorder"} <= set(pids)
        node_pids = {
            json.loads(p.read_text())["node"]: json.loads(p.read_text())["pid"]
            for p in (out / "stats").glob("*.json")
        }
        assert node_pids["siad_deploy_logic"] != node_pids["siad_aero"]
        if name == "per_node":
            assert len(set(node_pids.values())) == len(node_pids) == 6
        else:
            sim = {
                node_pids[n]
                for n in ("siad_clock", "siad_trajectory", "siad_aero", "siad_attitude", "siad_sensors")
            }
            assert len(sim) == 1
    reference = recorded_messages(runs["composed_a"][1])
    assert sum(len(v) for v in reference.values()) > 5000
    for name in ("composed_b", "per_node"):
        other = recorded_messages(runs[name][1])
        assert set(other) == set(reference)
        for topic in reference:
            assert other[topic] == reference[topic], f"{name}: {topic} differs"


def test_outside_node_receives_topics(tmp_path, ros_domain):
    """An rclpy node outside the graph, in the run's domain, hears trajectory, coefficient
    and pitch messages during a run."""
    script = r"""
import sys, time, rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from siad_msgs.msg import TrajectoryState, AeroCoefficients, PitchState
rclpy.init()
node = Node("outside_listener")
got = {"traj": 0, "aero": 0, "pitch": 0}
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
def counter(key):
    return lambda m: got.__setitem__(key, got[key] + 1)
node.create_subscription(TrajectoryState, "/trajectory/state", counter("traj"), qos)
node.create_subscription(AeroCoefficients, "/aero/coefficients", counter("aero"), qos)
node.create_subscription(PitchState, "/attitude/pitch", counter("pitch"), qos)
deadline = time.time() + float(sys.argv[1])
while time.time() < deadline and min(got.values()) < 50:
    rclpy.spin_once(node, timeout_sec=0.1)
print(got["traj"], got["aero"], got["pitch"])
"""
    listener = subprocess.Popen([sys.executable, "-c", script, "120"], stdout=subprocess.PIPE, text=True)
    try:
        result = run_cli(
            "run",
            SCENARIOS / "long_noisy_iso.yaml",
            "--out",
            tmp_path / "run",
            "--ros-domain",
            ros_domain,
            "--no-rrd",
            "--json",
            timeout=400,
        )
        assert result.returncode == 0, result.stderr
        output, _ = listener.communicate(timeout=130)
    finally:
        listener.kill()
    counts = [int(v) for v in output.split()]
    assert all(c >= 50 for c in counts), counts


def start_run(tmp_path, scenario, *extra):
    out = tmp_path / "run"
    process = subprocess.Popen(
        SIAD_SIM + ["run", str(scenario), "--out", str(out), "--json", "--no-rrd", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    deadline = time.time() + 60
    while not (out / "processes.json").exists():
        assert process.poll() is None, process.communicate()
        assert time.time() < deadline
        time.sleep(0.1)
    time.sleep(0.2)
    info = json.loads((out / "processes.json").read_text())
    return process, out, info


def wait_for_steps(out, info, steps=300, timeout=60):
    """Wait until the recording shows the run is flying (the recorder's file grows)."""
    deadline = time.time() + timeout
    bag = out / "bag"
    while time.time() < deadline:
        if any(p.stat().st_size > 200_000 for p in bag.glob("*.mcap")):
            return
        time.sleep(0.1)
    raise AssertionError("the run did not start flying")


def assert_readable_recording(out):
    from siad_sim_nodes.recording import open_bag

    bag = open_bag(out / "bag")
    assert bag.topics["/attitude/pitch"].message_count > 100


@pytest.mark.parametrize("how", ["kill", "stop"])
def test_fault_in_a_node_stops_the_run(tmp_path, how):
    """A dead node (SIGKILL) or a hung one (SIGSTOP) stops the run within the 2 s ack
    timeout (plus shutdown), names the node, exits non-zero, leaves a readable recording
    and no orphan process."""
    process, out, info = start_run(tmp_path, SCENARIOS / "long_noisy_iso.yaml")
    wait_for_steps(out, info)
    victim = info["processes"]["deploy_logic"]["pid"]
    os.kill(victim, signal.SIGKILL if how == "kill" else signal.SIGSTOP)
    started = time.time()
    stdout, stderr = process.communicate(timeout=60)
    elapsed = time.time() - started
    assert process.returncode == 1, stderr
    summary = json.loads(stdout)
    assert summary["status"] == "fault"
    assert "siad_deploy_logic" in summary["fault"]
    assert elapsed < 20  # the fault is seen within 2 s; the rest is an orderly shutdown
    assert_readable_recording(out)
    pids = [p["pid"] for p in info["processes"].values()]
    assert pids_alive(pids) == []


def test_ctrl_c_stops_the_run(tmp_path):
    """SIGINT: exit status 130, a readable recording, no orphan process."""
    process, out, info = start_run(tmp_path, SCENARIOS / "long_noisy_iso.yaml")
    wait_for_steps(out, info)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert json.loads(stdout)["status"] == "interrupted"
    assert_readable_recording(out)
    assert pids_alive([p["pid"] for p in info["processes"].values()]) == []


@pytest.mark.parametrize(
    "text, key",
    [
        ("siad: [isotensoid\n", "scenario"),  # malformed YAML
        ("seed: 1\nwarp_drive: true\n", "warp_drive"),  # unknown key
        ("rates: {physics_hz: fast}\n", "rates.physics_hz"),  # wrong type
        ("damping: {scale: -2}\n", "damping.scale"),  # out of range
        ("deploy_logic: {policy: hope}\n", "deploy_logic.policy"),  # not an accepted value
    ],
)
def test_bad_scenario_is_rejected_before_start(tmp_path, text, key):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(text)
    out = tmp_path / "never"
    result = run_cli("run", scenario, "--out", out)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert str(scenario) in lines[0] and key in lines[0] and "accepted" in lines[0]
    assert "Traceback" not in result.stderr
    assert not out.exists()


@pytest.mark.slow
def test_bench_graph_reports_both_modes_with_start_and_stop_times():
    """The benchmark measures and asserts nothing; this checks only that it reports what
    issue 11 asks of it: both modes, medians, start-to-step-0 and last-step-to-exit, the load,
    and the next run on a reset graph (its start is the reset)."""
    result = run_cli("bench", "graph", "--runs", "1", "--json", timeout=300)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert len(report["load_average_before"]) == 3 and report["runs_per_mode"] == 1
    for mode in ("composed", "process-per-node", "composed, reset graph"):
        r = report["modes"][mode]
        assert r["real_time_factor_median"] > 0 and r["steps"] > 2000
        assert r["start_to_step0_s_median"] > 0 and r["last_step_to_exit_s_median"] > 0

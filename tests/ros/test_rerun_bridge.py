"""The live Rerun bridge node (`siad-sim run --rerun`): what it receives over ROS it logs to Rerun.

A fixture bag's messages are published over rclpy (their CDR bytes as recorded) to a bridge
process with viewer:=none and rrd:=FILE; the live .rrd then holds the same alpha samples as
the bag, on the same sim_time stamps, with the same styles and events as a replay.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from bagfactory import write_run_bag
from helpers import has_ros

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(not has_ros(), reason="needs the ROS 2 environment (run through tools/env.sh)"),
]


@pytest.mark.slow
def test_bridge_logs_what_it_receives(tmp_path, ros_domain):
    import rclpy
    from rrdread import rrd_series, rrd_texts

    from siad_sim_nodes.interface import topics as T
    from siad_sim_nodes.interface.messages import message_class
    from siad_sim_nodes.nodes.lockstep import qos_for
    from siad_sim_nodes.recording import open_bag
    from siad_sim_nodes.visualization import series as S

    run = write_run_bag(tmp_path / "bag", t_end=23.0)  # deploy at 7.15 s, |alpha| > 10 deg at ~22.4 s
    live_rrd, stats = tmp_path / "live.rrd", tmp_path / "bridge.json"
    bridge = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "siad_sim_nodes.nodes.rerun_bridge",
            "--ros-args",
            "-p",
            "viewer:=none",
            "-p",
            f"rrd:={live_rrd}",
            "-p",
            f"stats_file:={stats}",
            "-p",
            "flush_period_s:=0.05",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ.copy(),
    )
    try:
        from mcap.reader import make_reader

        rclpy.init()
        node = rclpy.create_node("bag_player")
        topics = list(S.RunLogger.topics)
        pubs = {t: node.create_publisher(message_class(T.TYPES[t]), t, qos_for(t)) for t in topics}
        deadline = time.monotonic() + 60
        while any(p.get_subscription_count() < 1 for p in pubs.values()):
            assert time.monotonic() < deadline, "the bridge did not subscribe to every topic"
            assert bridge.poll() is None, bridge.stderr.read()
            rclpy.spin_once(node, timeout_sec=0.05)
        bag = open_bag(run.path)
        sent = dict.fromkeys(topics, 0)
        with open(bag.files[0], "rb") as handle:
            for _schema, channel, message in make_reader(handle).iter_messages(topics=topics):
                pubs[channel.topic].publish(message.data)  # the recorded CDR bytes
                sent[channel.topic] += 1
                if channel.topic == T.PITCH:
                    time.sleep(0.001)  # about 7 messages per ms: far inside the QoS depth
        deadline = time.monotonic() + 120
        while True:  # the bridge rewrites its stats file as it goes
            received = json.loads(stats.read_text())["received"] if stats.exists() else {}
            if received == sent or time.monotonic() > deadline:
                break
            assert bridge.poll() is None, bridge.stderr.read()
            time.sleep(0.1)
        bridge.send_signal(signal.SIGINT)
        assert bridge.wait(60) == 0, bridge.stderr.read()
        node.destroy_node()
        rclpy.shutdown()
    finally:
        if bridge.poll() is None:
            bridge.kill()
            bridge.wait(10)

    final = json.loads(stats.read_text())
    assert final["closed"] and final["received"] == {t: run.counts.get(t, 0) for t in topics} == sent
    times, values = rrd_series(live_rrd, S.ALPHA_TRUE)
    assert len(values) == run.counts[T.PITCH]
    np.testing.assert_array_equal(times, run.pitch_stamp_ns)
    np.testing.assert_array_equal(values, run.alpha_deg)
    t_cross, y_cross = rrd_series(live_rrd, f"{S.ALPHA_EVENTS}/alpha_limit_exceeded")
    assert list(t_cross) == [round(run.time_alpha_limit * 1e9)] and abs(abs(y_cross[0]) - 10.0) < 0.5
    texts = [text for _, text, _ in rrd_texts(live_rrd)]
    assert any(text.startswith("SIAD_DEPLOY commanded") for text in texts)
    t_lim, upper = rrd_series(live_rrd, S.ALPHA_LIMIT)
    assert t_lim[0] == times[0] and t_lim[-1] == times[-1] and set(upper) == {10.0}
    # the live view also draws alpha against Mach, the summary and sensed - true, as a replay does
    from rerun.chunk import RrdReader

    found = {chunk.entity_path for chunk in RrdReader(str(live_rrd)).stream().to_chunks()}
    assert {"/alpha_mach/run/alpha/true", S.SUMMARY, S.SENSED_ERROR_ALPHA} <= found


def test_bridge_rejects_a_bad_viewer_address(ros_domain):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "siad_sim_nodes.nodes.rerun_bridge",
            "--ros-args",
            "-p",
            "viewer:=not a/viewer",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert "parameter viewer='not a/viewer'" in done.stderr and "Traceback" not in done.stderr


def test_bridge_without_a_display_runs_on_without_a_viewer(ros_domain, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    stats = tmp_path / "bridge.json"
    bridge = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "siad_sim_nodes.nodes.rerun_bridge",
            "--ros-args",
            "-p",
            "viewer:=spawn",
            "-p",
            f"stats_file:={stats}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        deadline = time.monotonic() + 60
        line = ""
        while "streaming to" not in line and time.monotonic() < deadline:
            line = bridge.stderr.readline() or bridge.stdout.readline()
            assert bridge.poll() is None, bridge.stderr.read()
        assert "no viewer (spawn: no display here" in line
        assert stats.exists() and json.loads(stats.read_text())["closed"] is False
        bridge.send_signal(signal.SIGINT)
        assert bridge.wait(60) == 0
        assert json.loads(stats.read_text())["closed"] is True, (
            stats.read_text(),
            bridge.stderr.read(),
            bridge.stdout.read(),
        )
    finally:
        if bridge.poll() is None:
            bridge.kill()
            bridge.wait(10)

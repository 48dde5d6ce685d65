"""The recorder node, `siad-sim play` and repair after SIGKILL, against a synthetic publisher.

Also: the recorder on a full disk (a real tmpfs, or a real file-size limit) and `play` run from
.venv/bin/siad-sim without the ROS environment.

The synthetic publisher (SYNTHETIC below, run as its own process) publishes every topic of
topics.TYPES with the graph's QoS for STEPS lockstep-like steps of 0.01 s sim time: /clock,
then one message per data topic stamped with that sim time, a VehicleEvent every 10 steps and
two DeployCommands. It prints what it sent as JSON.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from bagfactory import siad_sim
from helpers import run_cli
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from siad_sim_nodes import recording as bag
from siad_sim_nodes.interface import topics

SYNTHETIC = r"""
import json, math, sys, time
import rclpy
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from siad_msgs.msg import (AeroCoefficients, AirData, DeployCommand, DeployLogicStatus, PitchState,
                           StepAck, TrajectoryState, VehicleEvent)
from siad_sim_nodes.interface import topics
from siad_sim_nodes.nodes.lockstep import qos_for

steps, period, pause_after = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
CLASSES = {topics.CLOCK: Clock, topics.TRAJECTORY: TrajectoryState, topics.AERO: AeroCoefficients,
           topics.PITCH: PitchState, topics.AIR_DATA: AirData, topics.DEPLOY_COMMAND: DeployCommand,
           topics.DEPLOY_STATUS: DeployLogicStatus, topics.VEHICLE_EVENTS: VehicleEvent,
           topics.STEP_ACK: StepAck}
rclpy.init()
node = rclpy.create_node("synthetic_run")
pubs = {t: node.create_publisher(cls, t, qos_for(t)) for t, cls in CLASSES.items()}
while any(p.get_subscription_count() == 0 for p in pubs.values()):
    time.sleep(0.01)
sent = {t: 0 for t in pubs}

def publish(topic, msg, k):
    target = msg.clock if topic == topics.CLOCK else msg.stamp
    target.sec, target.nanosec = divmod(k * 10_000_000, 1_000_000_000)
    if topic != topics.CLOCK:
        msg.step = k
    pubs[topic].publish(msg)
    sent[topic] += 1

for k in range(1, steps + 1):
    if pause_after and k == pause_after + 1:
        print(json.dumps({"paused": sent}), flush=True)
        sys.stdin.readline()
    t = k * 0.01
    publish(topics.CLOCK, Clock(), k)
    publish(topics.TRAJECTORY, TrajectoryState(time=t), k)
    publish(topics.AERO, AeroCoefficients(damping_cmq=[0.5 * i - k for i in range(k % 4)]), k)
    publish(topics.PITCH, PitchState(alpha=0.1 * math.sin(0.05 * k)), k)
    publish(topics.AIR_DATA, AirData(), k)
    publish(topics.DEPLOY_STATUS, DeployLogicStatus(), k)
    publish(topics.STEP_ACK, StepAck(), k)
    if k % 10 == 0:
        publish(topics.VEHICLE_EVENTS, VehicleEvent(event=1 + (k // 10) % 5, detail=f"event {k}",
                                                    sim_time=t + 0.004, sensed_mach=math.nan), k)
    if k in (steps // 3, 2 * steps // 3):
        publish(topics.DEPLOY_COMMAND, DeployCommand(command=1 if k == steps // 3 else 2,
                                                     reason=f"step {k}", sim_time=t), k)
    if period:
        time.sleep(period)
hashes = {t: str(i.topic_type_hash) for t in pubs for i in node.get_publishers_info_by_topic(t)}
print(json.dumps({"sent": sent, "hashes": hashes}), flush=True)
for p in pubs.values():
    p.wait_for_all_acked(Duration(seconds=10))
"""


_started: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _end_started_processes():
    """Kill whatever a test started and left running (e.g. after a failed assertion)."""
    yield
    while _started:
        process = _started.pop()
        if process.poll() is None:
            process.kill()
        process.communicate(timeout=30)


def start_recorder(folder, flush_interval_s=0.2):
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "siad_sim_nodes.nodes.recorder",
            "--ros-args",
            "-p",
            f"output_dir:={folder}",
            "-p",
            f"flush_interval_s:={flush_interval_s}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _started.append(process)
    return process


def start_synthetic(tmp_path, steps, period=0.001, pause_after=0):
    script = tmp_path / "synthetic.py"
    script.write_text(SYNTHETIC)
    process = subprocess.Popen(
        [sys.executable, str(script), str(steps), str(period), str(pause_after)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _started.append(process)
    return process


class StatusWatcher:
    """Listens to the recorder's RecorderStatus in this process (own rclpy context)."""

    def __init__(self, domain):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from siad_msgs.msg import RecorderStatus

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("test_status_watcher", context=self.context)
        self.latest = None
        qos = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        self.node.create_subscription(RecorderStatus, topics.RECORDER_STATUS, self._on, qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on(self, msg):
        self.latest = msg

    def counts(self):
        return dict(zip(self.latest.topics, self.latest.counts)) if self.latest else {}

    def wait_for(self, predicate, what, timeout=60.0):
        """The first status for which PREDICATE(status) holds; fails after TIMEOUT s."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            if self.latest is not None and predicate(self.latest):
                return self.latest
        pytest.fail(f"recorder status never showed {what}; last counts {self.counts()}")

    def close(self):
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def watcher(ros_domain):
    w = StatusWatcher(ros_domain)
    yield w
    w.close()


def received_all(expected):
    return lambda status: all(
        dict(zip(status.topics, status.counts)).get(t, 0) >= n for t, n in expected.items()
    )


def finish(process, sig=signal.SIGINT, timeout=30):
    process.send_signal(sig)
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def read_json_line(process, key):
    for line in process.stdout:
        data = json.loads(line)
        if key in data:
            return data
    pytest.fail(f"synthetic publisher ended without {key!r}: {process.stderr.read()}")


def sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_recorder_counts_equal_what_the_publishers_sent(tmp_path, watcher, stop):
    folder = tmp_path / "bag"
    recorder = start_recorder(folder)
    publisher = start_synthetic(tmp_path, steps=150)
    report = read_json_line(publisher, "sent")
    sent, hashes = report["sent"], report["hashes"]
    publisher.wait(timeout=60)
    watcher.wait_for(received_all(sent), f"counts {sent}")
    code, _, err = finish(recorder, stop)
    assert code == 0, err

    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {name: t["message_count"] for name, t in listed.items()} == sent
    assert set(sent) == set(topics.TYPES)
    for name, entry in listed.items():
        metadata = entry["topic_metadata"]
        assert metadata["type"] == topics.TYPES[name]
        assert metadata["type_description_hash"] == hashes[name]  # as the publisher reports it
        (offered,) = metadata["offered_qos_profiles"]  # one publisher per topic
        assert offered["reliability"] == "reliable"
        assert offered["durability"] == "transient_local"  # every publisher's (nodes.lockstep.qos_for)

    with open(folder / "bag_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        counts = summary.statistics.channel_message_counts
        assert {c.topic: counts[c.id] for c in summary.channels.values()} == sent
        clock_times, last_log = {0}, 0
        for _, channel, message in reader.iter_messages(log_time_order=False):  # receipt order
            if channel.topic == topics.CLOCK:
                assert message.log_time == message.publish_time
                clock_times.add(message.log_time)
            assert message.log_time >= last_log  # the latest /clock never goes back
            assert message.log_time in clock_times
            last_log = message.log_time
            assert message.publish_time % 10_000_000 == 0 and message.publish_time > 0

    decoded = {}
    with AnyReader([folder]) as any_reader:
        for connection, _, raw in any_reader.messages():
            msg = any_reader.deserialize(raw, connection.msgtype)
            decoded[connection.topic] = decoded.get(connection.topic, 0) + 1
            if connection.topic == topics.PITCH:
                assert msg.alpha == 0.1 * math.sin(0.05 * msg.step)
            if connection.topic == topics.AERO:
                assert list(msg.damping_cmq) == [0.5 * i - msg.step for i in range(msg.step % 4)]
            if connection.topic == topics.DEPLOY_COMMAND:
                assert msg.reason == f"step {msg.step}"
    assert decoded == sent


@pytest.mark.slow
def test_sigkill_loses_at_most_the_last_flush(tmp_path, watcher, capsys):
    folder = tmp_path / "bag"
    recorder = start_recorder(folder, flush_interval_s=0.2)
    publisher = start_synthetic(tmp_path, steps=400, period=0.005, pause_after=100)
    phase_one = read_json_line(publisher, "paused")["paused"]
    status = watcher.wait_for(received_all(phase_one), f"counts {phase_one}")
    # a flush after that status: every phase-one message is in a complete chunk on disk
    flushed_at = status.last_flush_wall_time
    watcher.wait_for(lambda s: s.last_flush_wall_time > flushed_at, "a later flush")
    publisher.stdin.write("go\n")
    publisher.stdin.flush()
    # mid phase two: wait for a flush after a status, then kill while messages keep coming
    status = watcher.wait_for(lambda s: sum(s.counts) > sum(phase_one.values()) + 200, "phase two")
    before_kill = dict(zip(status.topics, status.counts))
    watcher.wait_for(lambda s: s.last_flush_wall_time > status.last_flush_wall_time, "a flush")
    assert publisher.poll() is None  # still publishing
    recorder.kill()
    recorder.wait(timeout=10)
    publisher.kill()
    publisher.wait(timeout=10)

    mcap = folder / "bag_0.mcap"
    assert not (folder / "metadata.yaml").exists()
    assert siad_sim(capsys, "bag", "info", folder).returncode == 2
    killed = sha256(mcap)
    result = siad_sim(capsys, "bag", "repair", folder, check=True)
    assert "repaired" in result.stdout
    assert sha256(folder / "bag_0.mcap.orig") == killed  # the original is kept

    reader = bag.open_bag(folder)
    recovered = {t: info.message_count for t, info in reader.topics.items()}
    for topic, n in before_kill.items():  # everything received before the last flush
        assert recovered.get(topic, 0) >= n >= phase_one[topic], topic
    steps = {t: [] for t in topics.TYPES}
    for message in reader.messages():
        steps[message.topic].append(message.publish_time // 10_000_000)
    for topic in set(topics.TYPES) - {topics.VEHICLE_EVENTS, topics.DEPLOY_COMMAND}:
        assert sorted(steps[topic])[:100] == list(range(1, 101)), topic  # all of phase one
        assert len(set(steps[topic])) == len(steps[topic]) <= 400  # each sent once
    assert steps[topics.VEHICLE_EVENTS][:10] == list(range(10, 101, 10))
    assert sum(recovered.values()) < 400 * 7 + 40 + 2  # the run did not finish
    with AnyReader([folder]) as any_reader:
        assert sum(1 for _ in any_reader.messages()) == reader.message_count


@pytest.mark.slow
def test_play_republishes_a_recording_with_its_sim_time(tmp_path, watcher, capsys):
    original = tmp_path / "original"
    recorder = start_recorder(original)
    publisher = start_synthetic(tmp_path, steps=120)
    sent = read_json_line(publisher, "sent")["sent"]
    publisher.wait(timeout=60)
    watcher.wait_for(received_all(sent), f"counts {sent}")
    assert finish(recorder)[0] == 0

    replay = tmp_path / "replay"
    recorder = start_recorder(replay)
    result = run_cli("play", original, "--rate", "0", "--wait", "30")
    assert result.returncode == 0, result.stderr
    played = {t: n for t, n in sent.items() if t not in (topics.CLOCK, topics.STEP_ACK)}
    expected = {**played, topics.CLOCK: sent[topics.CLOCK]}  # the recorded clock, played again
    watcher.wait_for(received_all(expected), f"counts {expected}")
    assert finish(recorder)[0] == 0

    counts = {t: i.message_count for t, i in bag.open_bag(replay).topics.items()}
    assert counts == {**expected, topics.STEP_ACK: 0}
    compared = siad_sim(capsys, "compare", original, replay, "--json")
    assert compared.returncode == 0, compared.stdout
    assert json.loads(compared.stdout)["alpha"]["common"] == 120
    # the replayed clock carries the recorded sim times
    reader = bag.open_bag(replay)
    ticks = [m.publish_time for m in reader.messages([topics.CLOCK])]
    assert ticks == [k * 10_000_000 for k in range(1, 121)]


@pytest.mark.slow
def test_play_publishes_only_the_chosen_topics(tmp_path, watcher):
    original = tmp_path / "original"
    recorder = start_recorder(original)
    publisher = start_synthetic(tmp_path, steps=60)
    sent = read_json_line(publisher, "sent")["sent"]
    publisher.wait(timeout=60)
    watcher.wait_for(received_all(sent), f"counts {sent}")
    assert finish(recorder)[0] == 0

    replay = tmp_path / "replay"
    recorder = start_recorder(replay)
    result = run_cli(
        "play",
        original,
        "--topics",
        f"{topics.PITCH},{topics.VEHICLE_EVENTS}",
        "--rate",
        "20",
        "--wait",
        "30",
    )
    assert result.returncode == 0, result.stderr
    expected = {topics.PITCH: sent[topics.PITCH], topics.VEHICLE_EVENTS: sent[topics.VEHICLE_EVENTS]}
    watcher.wait_for(received_all(expected), f"counts {expected}")
    assert finish(recorder)[0] == 0
    counts = {t: i.message_count for t, i in bag.open_bag(replay).topics.items() if i.message_count}
    assert counts == {**expected, topics.CLOCK: sent[topics.CLOCK]}


@pytest.mark.parametrize(
    "arguments, complaint",
    [
        (["-p", "flush_interval_s:=0"], "flush_interval_s"),
        (["-p", "topics:=[/not/a/topic]"], "topics"),
        (["-p", "output_dir:=EXISTING"], "never overwritten"),
    ],
)
def test_recorder_rejects_bad_parameters_with_status_2(tmp_path, ros_domain, arguments, complaint):
    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "x").write_text("x")
    arguments = [a.replace("EXISTING", str(existing)) for a in arguments]
    if not any(a.startswith("output_dir") for a in arguments):
        arguments += ["-p", f"output_dir:={tmp_path / 'new'}"]
    result = subprocess.run(
        [sys.executable, "-m", "siad_sim_nodes.nodes.recorder", "--ros-args", *arguments],
        capture_output=True,
        text=True,
        timeout=60,
        env=os.environ.copy(),
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and complaint in lines[0]
    assert not (tmp_path / "new").exists()


# --- a full disk, play outside tools/env.sh ------------------------------------------------------


@pytest.fixture
def full_disk_folder(request, tmp_path):
    """A folder on which the recorder runs out of space after about 96 kB, and how.

    "tmpfs": a real 96 kB tmpfs (ENOSPC; needs the right to mount, skipped without it);
    "file size limit": the recorder process may not grow a file beyond 96 kB (RLIMIT_FSIZE:
    the kernel cuts the write short, then refuses it with EFBIG). Fast DDS's shared-memory
    segments are files too, so that recorder talks over UDP only.
    """
    limit = 96 * 1024
    if request.param == "tmpfs":
        mount = tmp_path / "tmpfs"
        mount.mkdir()
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={limit}", "tmpfs", str(mount)],
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip()})")
        try:
            yield mount / "bag", None, None
        finally:
            subprocess.run(["umount", "-l", str(mount)], capture_output=True)
        return

    def limit_file_size():
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    yield tmp_path / "bag", limit_file_size, {**os.environ, "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


@pytest.mark.parametrize("full_disk_folder", ["tmpfs", "file size limit"], indirect=True)
def test_recorder_on_a_full_disk_exits_1_with_one_line_and_a_repairable_bag(
    tmp_path, watcher, capsys, full_disk_folder
):
    folder, preexec, env = full_disk_folder
    recorder = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "siad_sim_nodes.nodes.recorder",
            "--ros-args",
            "-p",
            f"output_dir:={folder}",
            "-p",
            "flush_interval_s:=0.2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=preexec,
        env=env,
    )
    _started.append(recorder)
    publisher = start_synthetic(tmp_path, steps=20_000, period=0.002)
    try:
        _, err = recorder.communicate(timeout=120)  # it ends by itself when the disk is full
    finally:
        publisher.kill()
        publisher.wait(timeout=30)
    assert recorder.returncode == 1
    errors = [line for line in err.splitlines() if line.startswith(("siad_recorder", "Traceback"))]
    assert len(errors) == 1 and errors[0] == err.strip().splitlines()[-1], err
    assert errors[0].startswith(f"siad_recorder: error: {folder}: cannot write the recording (")
    assert "siad-sim bag repair" in errors[0] and "Traceback" not in err
    mcap = folder / "bag_0.mcap"
    assert not (folder / "metadata.yaml").exists()
    if preexec is None:  # on the full disk itself, repair cannot write and changes nothing
        before = sha256(mcap)
        result = siad_sim(capsys, "bag", "repair", folder)
        assert result.returncode == 1 and len(result.stderr.strip().splitlines()) == 1
        assert "No space left on device" in result.stderr and "nothing was changed" in result.stderr
        assert sorted(p.name for p in folder.iterdir()) == ["bag_0.mcap"] and sha256(mcap) == before
        shutil.copytree(folder, tmp_path / "freed")  # the user frees space: here, by moving it
        folder = tmp_path / "freed"
    siad_sim(capsys, "bag", "repair", folder, check=True)
    reader = bag.open_bag(folder, verify=True)
    steps = {t: [] for t in topics.TYPES}
    for message in reader.messages():
        steps[message.topic].append(message.publish_time // 10_000_000)
    assert len(steps[topics.PITCH]) > 100
    for topic in (topics.CLOCK, topics.TRAJECTORY, topics.PITCH, topics.STEP_ACK):
        assert steps[topic] == list(range(1, len(steps[topic]) + 1)), topic  # whole steps, in order


def test_play_works_from_the_venv_without_tools_env_sh(tmp_path, watcher, ros_domain):
    """`.venv/bin/siad-sim play` with none of the ROS environment set: it re-executes itself in
    it (graph.rosenv.ensure_ros_environment), then plays into the recorder's domain."""
    original = tmp_path / "original"
    recorder = start_recorder(original)
    publisher = start_synthetic(tmp_path, steps=40)
    sent = read_json_line(publisher, "sent")["sent"]
    publisher.wait(timeout=60)
    watcher.wait_for(received_all(sent), f"counts {sent}")
    assert finish(recorder)[0] == 0

    replay = tmp_path / "replay"
    recorder = start_recorder(replay)
    bare = {
        "PATH": "/usr/bin:/bin",
        "HOME": os.environ.get("HOME", "/root"),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    }
    done = subprocess.run(
        [
            str(Path(sys.executable).with_name("siad-sim")),
            "play",
            str(original),
            "--topics",
            topics.PITCH,
            "--rate",
            "0",
            "--wait",
            "30",
            "--ros-domain",
            str(ros_domain),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=bare,
    )
    assert done.returncode == 0, done.stderr
    assert f"in ROS domain {ros_domain}" in done.stdout
    expected = {topics.PITCH: sent[topics.PITCH], topics.CLOCK: sent[topics.CLOCK]}
    watcher.wait_for(received_all(expected), f"counts {expected}")
    assert finish(recorder)[0] == 0
    counts = {t: i.message_count for t, i in bag.open_bag(replay).topics.items() if i.message_count}
    assert counts == expected

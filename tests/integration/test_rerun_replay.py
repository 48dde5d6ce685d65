"""`siad-sim replay`: bag → Rerun recording (.rrd), checked with the rerun CLI and RrdReader.

The bags come from tests/bagfactory.py (the physics core's histories written as a rosbag2
folder the way the node graph publishes them); the expected values are read back from the bag
with rosbags' own reader, independently of the replay's reader.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from bagfactory import (
    ALPHA_LIMIT_EXCEEDED,
    SIAD_INFLATION_START,
    write_foreign_bag,
    write_run_bag,
    write_truncated_bag,
)

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402
from rrdread import RERUN, bag_pitch, rrd_series, rrd_texts  # noqa: E402

from siad_sim_nodes.interface import topics as T  # noqa: E402
from siad_sim_nodes.visualization import series as S  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def replay_argv() -> list[str]:
    """`siad-sim replay` as a subprocess."""
    return [sys.executable, "-m", "siad_sim_nodes.cli", "replay"]


def replay(*args, timeout=300, env=None):
    return subprocess.run(
        replay_argv() + [str(a) for a in args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
        env=env,
    )


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory):
    """25 s of a run: SIAD deploy at Mach 5 (7.15 s), inflation, air-data dropout at 15 s,
    |alpha| > 10 deg at ~22.4 s."""
    run = write_run_bag(tmp_path_factory.mktemp("bag") / "bag", t_end=25.0)
    assert run.deploy_time is not None and run.time_alpha_limit is not None
    return run


@pytest.fixture(scope="module")
def replayed(run_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp("rrd") / "run.rrd"
    done = replay(run_bag.path, "--rrd", out)
    assert done.returncode == 0, done.stderr
    return out, done


def test_replay_writes_an_rrd_that_rerun_verifies(replayed, run_bag):
    out, done = replayed
    assert done.stdout.count("\n") == 1 and done.stderr == ""
    assert f"{len(run_bag.alpha_deg)} alpha samples" in done.stdout
    verify = subprocess.run(RERUN + ["rrd", "verify", str(out)], capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stdout + verify.stderr
    assert "1 file verified without error" in verify.stdout + verify.stderr


def test_alpha_samples_and_values_match_the_bag(replayed, run_bag):
    out, _ = replayed
    stamps, alpha, envelope = bag_pitch(run_bag.path)
    assert len(stamps) == run_bag.counts[T.PITCH] > 1000
    times, values = rrd_series(out, S.ALPHA_TRUE)
    assert len(values) == len(alpha)
    np.testing.assert_array_equal(times, stamps)
    np.testing.assert_array_equal(values, alpha)  # bit for bit: float64 all the way
    t_env, upper = rrd_series(out, S.ALPHA_ENVELOPE, 0)
    np.testing.assert_array_equal(upper, envelope)
    _, lower = rrd_series(out, S.ALPHA_ENVELOPE, 1)
    np.testing.assert_array_equal(lower, -envelope)


def test_sensed_truth_and_aero_series(replayed, run_bag):
    out, _ = replayed
    n = run_bag.counts[T.PITCH]
    for entity in (S.MACH_TRUE, S.DYNAMIC_PRESSURE, S.CMQ, S.CM_ALPHA, S.INFLATION, S.MACH_VALID):
        times, values = rrd_series(out, entity)
        assert len(values) == n, entity
        assert np.all(np.isfinite(values)), entity
    _, inflation = rrd_series(out, S.INFLATION)
    assert inflation[0] == 0.0 and inflation[-1] == 1.0
    _, q = rrd_series(out, S.DYNAMIC_PRESSURE)
    assert q.min() > 0.0
    # sensed alpha only where valid: the fixture's air data drop out at 15.00-15.05 s
    _, valid = rrd_series(out, S.ALPHA_VALID)
    t_sensed, sensed = rrd_series(out, S.ALPHA_SENSED)
    assert 0 < len(sensed) == int(valid.sum()) < n
    t_true, alpha = rrd_series(out, S.ALPHA_TRUE)
    lagged = np.interp(t_sensed - 10_000_000, t_true, alpha)  # one step of latency
    assert np.max(np.abs(sensed - lagged)) < 1.0  # noise sigma 0.15 deg
    _, mach_valid = rrd_series(out, S.MACH_VALID)
    _, sensed_mach = rrd_series(out, S.MACH_SENSED)
    _, mach = rrd_series(out, S.MACH_TRUE)
    assert 0 < len(sensed_mach) == int(mach_valid.sum()) < n
    assert abs(np.median(sensed_mach) - np.median(mach)) < 0.05


def test_limit_lines_markers_and_event_log(replayed, run_bag):
    out, _ = replayed
    t_true, _ = rrd_series(out, S.ALPHA_TRUE)
    t_lim, upper = rrd_series(out, S.ALPHA_LIMIT, 0)
    _, lower = rrd_series(out, S.ALPHA_LIMIT, 1)
    assert list(t_lim) == [t_true[0], t_true[-1]]
    assert list(upper) == [10.0, 10.0] and list(lower) == [-10.0, -10.0]

    t_deploy, y_deploy = rrd_series(out, f"{S.ALPHA_EVENTS}/siad_deploy_command")
    assert list(t_deploy) == [round(run_bag.deploy_time * 1e9)]
    assert abs(y_deploy[0]) < 10.0
    t_cross, y_cross = rrd_series(out, f"{S.ALPHA_EVENTS}/alpha_limit_exceeded")
    assert list(t_cross) == [round(run_bag.time_alpha_limit * 1e9)]
    assert abs(abs(y_cross[0]) - 10.0) < 0.5  # the marker sits on the limit line
    t_inflated, _ = rrd_series(out, f"{S.ALPHA_EVENTS}/siad_inflated")
    assert list(t_inflated) == [round((run_bag.deploy_time + 1.0) * 1e9)]  # 1 s inflation

    log = rrd_texts(out)
    texts = [text for _, text, _ in log]
    assert any(text.startswith("SIAD_DEPLOY commanded") for text in texts)
    assert any(text.startswith("SIAD_INFLATION_START") for text in texts)
    crossing = [(t, level) for t, text, level in log if text.startswith("ALPHA_LIMIT_EXCEEDED")]
    assert crossing == [(round(run_bag.time_alpha_limit * 1e9), "WARN")]
    assert any("deploy logic state SIAD_ARMED -> SIAD_DEPLOYED" in text for text in texts)
    assert [e for _, e in run_bag.events].count(SIAD_INFLATION_START) == 1
    assert ALPHA_LIMIT_EXCEEDED in [e for _, e in run_bag.events]


def test_recording_is_reproducible_and_has_no_wall_clock(replayed, run_bag, tmp_path):
    out, _ = replayed
    reader = RrdReader(str(out))
    (recording,) = reader.recordings()
    assert recording.application_id == "siad-sim"
    assert len(reader.blueprints()) == 1  # the default blueprint travels in the file
    timelines = set()
    for chunk in reader.stream().to_chunks():
        timelines.update(chunk.timeline_names)
    assert timelines == {S.TIMELINE}  # no log_time, no log_tick
    again = tmp_path / "again.rrd"
    done = replay(run_bag.path, "--rrd", again)
    assert done.returncode == 0, done.stderr
    (recording_again,) = RrdReader(str(again)).recordings()
    assert recording_again.recording_id == recording.recording_id
    compare = subprocess.run(
        RERUN + ["rrd", "compare", str(out), str(again)], capture_output=True, text=True, timeout=120
    )
    assert compare.returncode == 0, compare.stdout + compare.stderr


def test_default_output_is_bag_rrd_next_to_the_bag(tmp_path):
    run = write_run_bag(tmp_path / "short", t_end=3.0)
    done = replay(run.path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "short.rrd").is_file()
    assert f"wrote {tmp_path / 'short.rrd'}" in done.stdout
    times, _ = rrd_series(tmp_path / "short.rrd", S.ALPHA_TRUE)
    assert len(times) == run.counts[T.PITCH] > 250


def test_alpha_limit_option_and_bare_mcap(tmp_path):
    bag = write_run_bag(tmp_path / "short", t_end=2.0)
    out = tmp_path / "x.rrd"
    done = replay(bag.mcap, "--rrd", out, "--alpha-limit", "12.5")
    assert done.returncode == 0, done.stderr
    _, upper = rrd_series(out, S.ALPHA_LIMIT, 0)
    _, lower = rrd_series(out, S.ALPHA_LIMIT, 1)
    assert list(upper) == [12.5, 12.5] and list(lower) == [-12.5, -12.5]
    times, values = rrd_series(out, S.ALPHA_TRUE)
    np.testing.assert_array_equal(values, bag.alpha_deg)


# --- bad input: exit status 2 and one clear line --------------------------------------------------


@pytest.fixture(scope="module")
def bad_inputs(run_bag, tmp_path_factory):
    root = tmp_path_factory.mktemp("bad")
    (root / "not_a_bag").mkdir()
    (root / "not_a_bag" / "notes.txt").write_text("hello\n")
    truncated = write_truncated_bag(run_bag.path, root / "truncated")
    write_foreign_bag(root / "foreign")
    write_foreign_bag(root / "wrong_type", pitch_topic_type="std_msgs/msg/Float64")
    (root / "garbage.mcap").write_bytes(b"this is not an mcap file\n" * 10)
    return {
        "missing path": (root / "does_not_exist", "no such file or folder"),
        "folder that is not a bag": (root / "not_a_bag", "not a rosbag2 recording: no metadata.yaml"),
        "truncated MCAP (bag folder)": (truncated, "truncated MCAP"),
        "truncated MCAP (file)": (next(truncated.glob("*.mcap")), "truncated MCAP"),
        "bag from another project": (
            root / "foreign",
            "not a siad-sim recording: no /attitude/pitch of type siad_msgs/msg/PitchState",
        ),
        "pitch topic of another type": (root / "wrong_type", "/attitude/pitch has type std_msgs/msg/Float64"),
        "not an MCAP file": (root / "garbage.mcap", "not an MCAP file"),
    }


@pytest.mark.parametrize(
    "case",
    [
        "missing path",
        "folder that is not a bag",
        "truncated MCAP (bag folder)",
        "truncated MCAP (file)",
        "bag from another project",
        "pitch topic of another type",
        "not an MCAP file",
    ],
)
def test_bad_input_exits_2_with_one_line(bad_inputs, case, tmp_path):
    path, phrase = bad_inputs[case]
    out = tmp_path / "out.rrd"
    done = replay(path, "--rrd", out)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("siad-sim replay: error: ") and phrase in lines[0]
    assert "Traceback" not in done.stderr
    assert not out.exists() or out.stat().st_size == 0


@pytest.mark.parametrize(
    "args, phrase",
    [
        (["--web-port", "0"], "--web-port"),
        (["--connect", "no/such host"], "not a viewer address"),
        (["--alpha-limit", "95"], "--alpha-limit"),
        (["--spawn", "--web"], "not allowed with argument"),
    ],
)
def test_bad_options_exit_2_with_one_line(run_bag, args, phrase):
    done = replay(run_bag.path, *args)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and phrase in lines[0], done.stderr


def test_spawn_without_a_display_exits_2(run_bag):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = replay(run_bag.path, "--spawn", env=env)
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and "--spawn: no display" in lines[0] and "--web" in lines[0], done.stderr


def test_unwritable_rrd_exits_2(run_bag, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    done = replay(run_bag.path, "--rrd", blocker / "sub" / "run.rrd")
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1 and "--rrd" in done.stderr


# --- --web: served on 127.0.0.1 only ------------------------------------------------------------


def _free_port():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _listening_addresses(port: int) -> set[str]:
    """Local addresses with a TCP socket listening on port (from /proc/net/tcp{,6})."""
    found = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:
                found.add(address)
    return found


def test_web_serves_the_viewer_on_localhost_until_interrupted(tmp_path):
    run = write_run_bag(tmp_path / "short", t_end=5.0)
    bag = run.path
    web_port, grpc_port = _free_port(), _free_port()
    process = subprocess.Popen(
        replay_argv() + [str(bag), "--web", "--web-port", str(web_port), "--grpc-port", str(grpc_port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        line = process.stdout.readline()
        assert (
            f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy" in line
        )
        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
        for port in (web_port, grpc_port):
            assert _listening_addresses(port) == {"0100007F"}, port  # 127.0.0.1 and nothing else
        process.send_signal(signal.SIGINT)
        assert process.wait(30) == 0
        rest = process.stdout.read()
        assert f"{run.counts[T.PITCH]} alpha samples" in rest
        assert process.stderr.read() == ""
        assert not _listening_addresses(web_port) and not _listening_addresses(grpc_port)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(10)


def _children(pid: int) -> list[int]:
    """Process ids whose parent is pid (from /proc/*/stat)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    """pid exists and is not a zombie (a killed child nobody reaped yet counts as dead)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_web_server_dies_with_replay_killed_by_sigkill(tmp_path):
    """Reliability issue: SIGKILL of `replay --web` left `rerun --serve-web` listening. The
    server now has PR_SET_PDEATHSIG(SIGKILL): it dies with its parent, and its ports close."""
    import time

    run = write_run_bag(tmp_path / "short", t_end=3.0)
    web_port, grpc_port = _free_port(), _free_port()
    process = subprocess.Popen(
        replay_argv() + [str(run.path), "--web", "--web-port", str(web_port), "--grpc-port", str(grpc_port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    servers = []
    try:
        assert "web viewer at" in process.stdout.readline()
        servers = [
            pid for pid in _children(process.pid) if "rerun" in Path(f"/proc/{pid}/cmdline").read_text()
        ]
        assert len(servers) == 1, servers
        assert _listening_addresses(web_port) and _listening_addresses(grpc_port)
        process.kill()
        process.wait(10)
        deadline = time.monotonic() + 20
        while _alive(servers[0]) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(servers[0]), "the rerun server outlived its SIGKILLed parent"
        while (
            _listening_addresses(web_port) or _listening_addresses(grpc_port)
        ) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _listening_addresses(web_port) and not _listening_addresses(grpc_port)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(10)
        for pid in servers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)

"""Helpers shared by the test tiers: repository paths and the siad-sim command."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIAD_SIM = [sys.executable, "-m", "siad_sim_nodes.cli"]


def run_cli(*args, timeout=600, env=None, check=False):
    """Run `siad-sim ARGS...` in a subprocess; returns CompletedProcess (text).

    Use it where the test needs a real process (exit status of the executable, signals,
    the ROS environment); otherwise call siad_sim_nodes.cli.main([...]) in-process."""
    result = subprocess.run(
        SIAD_SIM + [str(a) for a in args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env or os.environ.copy(),
        cwd=ROOT,
    )
    if check and result.returncode != 0:
        raise AssertionError(
            f"siad-sim {' '.join(map(str, args))} exited {result.returncode}:\n"
            f"{result.stdout}\n{result.stderr}"
        )
    return result


def has_ros() -> bool:
    try:
        import rclpy  # noqa: F401
        import siad_msgs.msg  # noqa: F401
    except Exception:
        return False
    return True


def recorded_messages(out: Path):
    """Per topic of the recording in OUT/bag: the list of (publish time ns, CDR bytes), sorted by
    time, then bytes.

    Topics with one publisher keep their publication order under this sort (stamps grow);
    topics with several (/vehicle/events, /lockstep/ack) have no defined interleaving across
    publishers, so the sort compares what each publisher sent, not the arrival order. Log
    times (the latest /clock at arrival) are left out for the same reason.
    """
    from collections import defaultdict

    from siad_sim_nodes.recording import open_bag

    per_topic = defaultdict(list)
    for message in open_bag(Path(out) / "bag").messages():
        per_topic[message.topic].append((message.publish_time, bytes(message.data)))
    return {topic: sorted(values) for topic, values in per_topic.items()}


def local_cluster(processes: bool, threads_per_worker: int):
    """A dask.distributed LocalCluster of one worker on a tcp:// scheduler address (the test is
    skipped without distributed); use it as a context manager."""
    import pytest

    distributed = pytest.importorskip("distributed")
    return distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=threads_per_worker,
        processes=processes,
        protocol="tcp",
        dashboard_address=None,
    )

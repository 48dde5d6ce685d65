"""`siad-sim sweep --scheduler` on a real dask.distributed cluster: a scheduler and two workers,
each its own local process (the venv's `dask scheduler` / `dask worker` commands, bound to
127.0.0.1), started for this module and stopped at its end. The sweep's results are identical,
byte for byte in the output file, to the same sweep run in this machine's own process."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import run_cli

DASK = str(Path(sys.executable).with_name("dask"))
SWEEP = ("sweep", "cmq-scale", "--values", "0:1.5:0.1", "--no-progress")


def _stop(process):
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(scheduler address, worker processes); everything torn down afterwards."""
    if not os.path.exists(DASK):
        pytest.skip(f"{DASK} not found")
    work = tmp_path_factory.mktemp("dask")
    scheduler_file = work / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    processes = []
    logs = []

    def start(*args, name):
        log = open(work / f"{name}.log", "w")
        logs.append(log)
        processes.append(
            subprocess.Popen([DASK, *args], stdout=log, stderr=subprocess.STDOUT, cwd=work, env=env)
        )
        return processes[-1]

    try:
        start(
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(scheduler_file),
            name="scheduler",
        )
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert scheduler_file.exists(), (work / "scheduler.log").read_text()
        time.sleep(0.2)  # the file is written in one go, but be safe against a partial read
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for i in range(2):
            start(
                "worker",
                address,
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
                "--name",
                f"w{i}",
                "--local-directory",
                str(work),
                "--death-timeout",
                "60",
                name=f"worker{i}",
            )
        import distributed

        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            assert len(client.scheduler_info()["workers"]) == 2
        yield address, processes[1:]
    finally:
        for process in reversed(processes):
            _stop(process)
        for log in logs:
            log.close()


def test_sweep_on_the_cluster_equals_the_local_run(cluster, tmp_path):
    address, workers = cluster
    remote_out, local_out = tmp_path / "dask.csv", tmp_path / "local.csv"
    remote = run_cli(
        *SWEEP, "--scheduler", address, "--task-size", "4", "--out", remote_out, "--json", timeout=300
    )
    assert remote.returncode == 0, remote.stderr
    assert f"[batch engine, {address}, 2 worker(s)" in remote.stderr
    local = run_cli(*SWEEP, "--jobs", "1", "--out", local_out, "--json", timeout=300)
    assert local.returncode == 0, local.stderr
    assert json.loads(remote.stdout) == json.loads(local.stdout)
    assert remote_out.read_bytes() == local_out.read_bytes()
    assert len(json.loads(remote.stdout)) == 2 * 16
    assert all(w.poll() is None for w in workers)  # the cluster is still up: it is not ours


def test_tasks_are_spread_over_both_workers(cluster):
    address, _ = cluster
    import distributed

    from siad_sim_nodes.batch.cases import random_cases
    from siad_sim_nodes.batch.executor import run_chunk

    cases = [(str(i), c) for i, c in enumerate(random_cases(8, 3))]
    with distributed.Client(address, timeout="30s") as client:
        futures = [client.submit(run_chunk, "batch", [item], pure=False) for item in cases]
        rows = [row for task in client.gather(futures) for row in task]
        holders = {w for ws in client.who_has(futures).values() for w in ws}
    assert [k for k, _ in rows] == [k for k, _ in cases]
    assert len(holders) == 2


def test_uq_on_the_cluster_equals_the_local_run(cluster):
    """`siad-sim uq --scheduler`: the same cases, the same statistics as in one process."""
    address, _ = cluster
    args = ("uq", "--cases", "24", "--siad", "tc", "--json", "--no-progress")
    remote = run_cli(*args, "--scheduler", address, timeout=600)
    local = run_cli(*args, "--jobs", "1", timeout=600)
    assert remote.returncode == 0 and local.returncode == 0, remote.stderr + local.stderr
    a, b = json.loads(remote.stdout), json.loads(local.stdout)
    assert a["paper_vs_ours"] == b["paper_vs_ours"] and a["siads"] == b["siads"]
    assert a["where"] == address and b["where"] == "in-process"

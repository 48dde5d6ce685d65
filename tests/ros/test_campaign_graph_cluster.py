"""`siad-sim campaign --graph` on a dask.distributed cluster of local worker processes, compared
with a local campaign that starts a fresh graph for every run (issue 11).

The cluster is a LocalCluster with one worker process (processes=True, over a real tcp://
scheduler address). Its task thread hands the graph runs to one persistent helper process
(campaign/isolated.py, MainThread(persistent=True)), which flies them all on one graph, reset
between runs; the local campaign runs with --no-graph-reuse. Both must write the same runs.csv
byte for byte.
"""

from __future__ import annotations

import pytest
from helpers import ROOT, local_cluster, run_cli

SCENARIO = ROOT / "scenarios" / "nominal_iso_noise.yaml"
RUNS = 2

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cluster():
    with local_cluster(processes=True, threads_per_worker=1) as local:
        yield local


def campaign(out, *extra):
    return run_cli(
        "campaign",
        SCENARIO,
        "--graph",
        "--runs",
        RUNS,
        "--out",
        out,
        "--no-progress",
        "--require-pass-rate",
        "0",
        *extra,
        timeout=600,
    )


def test_a_graph_campaign_on_a_local_process_cluster_equals_fresh_graphs(tmp_path, cluster):
    address = cluster.scheduler_address
    on_cluster = campaign(tmp_path / "dask", "--scheduler", address)
    assert on_cluster.returncode == 0, on_cluster.stderr
    assert f"{RUNS} run(s) computed, 0 resumed [ros-graph engine, {address}, 1 worker(s)" in on_cluster.stderr
    local = campaign(tmp_path / "local", "--no-graph-reuse")
    assert local.returncode == 0, local.stderr
    assert "[ros-graph engine, in-process, 1 worker(s)" in local.stderr
    assert (tmp_path / "dask" / "runs.csv").read_bytes() == (tmp_path / "local" / "runs.csv").read_bytes()

"""`siad-sim campaign --scheduler ADDRESS` on a dask.distributed cluster.

The cluster is a LocalCluster in this process (processes=False: its worker runs tasks on its own
thread pool, over a real tcp:// scheduler address), so the test costs no worker start-up; the
separate-process case is `sweep --scheduler`'s (test_batch_dask.py), through the same
batch.executor.map_unordered. The in-process engine's runs on the cluster must give a runs.csv
byte-identical to a local campaign's. A graph run off the main thread (a dask worker's task
thread) goes through campaign.isolated.MainThread, checked here with the in-process engine as
the wrapped runner (the graph itself needs ROS; tests/ros)."""

from __future__ import annotations

import functools
import json
import socket
import threading

import pytest
from helpers import ROOT, local_cluster

from siad_sim_nodes import cli
from siad_sim_nodes.campaign import load_scenario, run_campaign, simulate
from siad_sim_nodes.campaign.isolated import MainThread
from siad_sim_nodes.errors import ConfigurationError
from siad_sim_nodes.fsw.spec import FswSpec

SCENARIO = ROOT / "scenarios" / "nominal_iso_noise.yaml"
RUNS = 4


@pytest.fixture(scope="module")
def cluster():
    with local_cluster(processes=False, threads_per_worker=2) as local:
        yield local


def campaign(out, *extra):
    return cli.main(
        ["campaign", str(SCENARIO), "--runs", str(RUNS), "--out", str(out), "--no-progress", *extra]
    )


def test_a_campaign_on_a_cluster_equals_the_local_one(tmp_path, cluster, capsys):
    address = cluster.scheduler_address
    assert address.startswith("tcp://")
    distributed = pytest.importorskip("distributed")
    done: list = []

    class Finished(distributed.diagnostics.plugin.SchedulerPlugin):
        name = "campaign-test-finished"

        def transition(self, key, start, finish, *args, **kwargs):
            if finish == "memory" and str(key).startswith("_run_one"):
                done.append(key)

    cluster.scheduler.add_plugin(Finished())
    assert campaign(tmp_path / "dask", "--scheduler", address, "--require-pass-rate", "0") == 0
    err = capsys.readouterr().err
    assert f"{RUNS} run(s) computed, 0 resumed [in-process engine, {address}, 2 worker(s)" in err
    # the runs were the scheduler's tasks: RUNS _run_one tasks finished there, each once
    cluster.scheduler.remove_plugin(name=Finished.name)
    assert len(done) == len(set(done)) == RUNS
    assert campaign(tmp_path / "local", "--require-pass-rate", "0") == 0
    assert (tmp_path / "dask" / "runs.csv").read_bytes() == (tmp_path / "local" / "runs.csv").read_bytes()
    summary = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert (summary["where"], summary["jobs"], summary["computed_runs"]) == (address, 2, RUNS)


def test_the_cluster_resumes_a_journal_too(tmp_path, cluster, capsys):
    """Half the runs on this machine, killed (simulated: the journal cut after 2 runs), the rest
    on the cluster: the journal does not care where runs were computed."""
    full = tmp_path / "full"
    assert campaign(full, "--require-pass-rate", "0") == 0
    out = tmp_path / "half"
    out.mkdir()
    lines = (full / ".runs.jsonl").read_bytes().splitlines(keepends=True)
    (out / ".runs.jsonl").write_bytes(b"".join(lines[:3]))  # the header and 2 runs
    capsys.readouterr()
    assert campaign(out, "--scheduler", cluster.scheduler_address, "--require-pass-rate", "0") == 0
    assert f"{RUNS - 2} run(s) computed, 2 resumed" in capsys.readouterr().err
    assert (out / "runs.csv").read_bytes() == (full / "runs.csv").read_bytes()


def closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.parametrize("kind", ["nobody listens", "not an address"])
def test_an_unreachable_scheduler_exits_2_with_one_line(tmp_path, capsys, kind):
    address = f"tcp://127.0.0.1:{closed_port()}" if kind == "nobody listens" else "tcp://no port here"
    out = tmp_path / "o"
    code = campaign(out, "--scheduler", address, "--connect-timeout", "2")
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert f"--scheduler {address}: " in err
    assert "accepted is the address of a running dask.distributed scheduler" in err
    assert not out.exists()  # refused before the report folder (and its journal) is made


def test_main_thread_runs_in_a_fresh_process_off_the_main_thread():
    spec = load_scenario(SCENARIO).run(1)
    runner = MainThread(functools.partial(simulate, history=False))
    direct = simulate(spec)
    assert runner(spec).commands == direct.commands  # on the main thread: in this process
    got: dict = {}

    def off_main():
        try:
            got["observation"] = runner(spec)
        except Exception as exc:  # handed to the assertions below
            got["error"] = exc

    thread = threading.Thread(target=off_main)
    thread.start()
    thread.join()
    observation = got["observation"]
    # the same run through pickles and another interpreter: identical records, exactly
    assert observation.commands == direct.commands and observation.states == direct.states
    assert (observation.end_step, observation.end_reason) == (direct.end_step, direct.end_reason)


def test_main_thread_keeps_a_configuration_error_one():
    """A runner's ConfigurationError (exit 2 in the CLI) stays one across the process boundary:
    the in-process engine refuses an external flight-software node."""
    from dataclasses import replace

    spec = load_scenario(SCENARIO).run(0)
    spec = replace(spec, fsw=FswSpec(plugin=None, command=("true",)))
    runner = MainThread(simulate)
    errors: list = []
    thread = threading.Thread(target=lambda: _catch(runner, spec, errors))
    thread.start()
    thread.join()
    assert len(errors) == 1 and type(errors[0]) is ConfigurationError, errors
    assert "accepted is --graph for an external flight-software node" in str(errors[0])


def _catch(runner, spec, errors):
    try:
        runner(spec)
    except Exception as exc:
        errors.append(exc)


def test_run_campaign_takes_a_client(cluster):
    """The API: run_campaign(client=...) uses the caller's client and leaves it open."""
    distributed = pytest.importorskip("distributed")
    scenario = load_scenario(SCENARIO)
    with distributed.Client(cluster, set_as_default=False) as client:
        remote = run_campaign(scenario, RUNS, client=client)
        assert remote.where == cluster.scheduler_address and client.status == "running"
    assert remote.rows == run_campaign(scenario, RUNS).rows


def test_a_persistent_main_thread_serves_every_call_of_a_thread_from_one_process():
    """MainThread(persistent=True), as `campaign --graph --scheduler` uses it: the calls of one
    worker thread go to one helper process (which is what lets it keep a graph between runs),
    give what the runner gives in this process, and a helper that died is replaced."""
    import os
    import signal

    from siad_sim_nodes.campaign import isolated

    specs = load_scenario(SCENARIO).runs(3)
    runner = MainThread(functools.partial(simulate, history=False), persistent=True)
    got: dict = {"pids": [], "observations": []}

    def off_main():
        key = (os.getpid(), threading.get_ident())
        for i, spec in enumerate(specs):
            got["observations"].append(runner(spec))
            process = isolated._SERVERS[key][0]
            got["pids"].append(process.pid)
            if i == 1:  # the helper dies between calls
                process.send_signal(signal.SIGKILL)
                process.wait()

    thread = threading.Thread(target=off_main)
    thread.start()
    thread.join()
    helper = isolated._SERVERS[(os.getpid(), thread.ident)][0]
    isolated.close_servers()
    assert helper.poll() == 0  # it ended on the closed pipe
    assert [o.commands for o in got["observations"]] == [simulate(s).commands for s in specs]
    first, second, third = got["pids"]
    assert first == second != third

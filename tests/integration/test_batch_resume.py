"""Streaming results, resume after a kill, and bad input of `siad-sim sweep` / `bench engine`.

A sweep killed midway (SIGKILL: nothing gets to clean up) and re-run with the same --out
computes only the missing cases -- checked through SIAD_SIM_CASE_LOG, where every worker
appends the key of each case it computed -- and ends with a file equal, byte for byte, to an
uninterrupted run's."""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import time

import pytest
from helpers import ROOT, SIAD_SIM, run_cli

# 31 values x 2 SIADs; one case per task, so the run takes long enough to be killed midway
SWEEP = ("sweep", "cmq-scale", "--values", "0:1.5:0.05", "--no-progress")
CASES = 62


def data_rows(path):
    with open(path, newline="") as handle:
        text = handle.read()
    return [line for line in text.splitlines()[1:] if line]


def keys_of(path):
    with open(path, newline="") as handle:
        return [row["case_key"] for row in csv.DictReader(handle)]


def kill_midway(out, extra=(), at_least=6, journal=None):
    """Start the sweep, SIGKILL it once `at_least` rows are on disk; the rows on disk then."""
    journal = journal or out
    process = subprocess.Popen(
        SIAD_SIM + [*SWEEP, "--jobs", "1", "--task-size", "1", "--out", str(out), *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        cwd=ROOT,
    )
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if os.path.exists(journal) and len(data_rows(journal)) >= at_least:
                break
            time.sleep(0.01)
        assert process.poll() is None, "the sweep ended before it could be killed"
        process.send_signal(signal.SIGKILL)
    finally:
        process.wait(timeout=30)
    return data_rows(journal)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "full.csv"
    done = run_cli(*SWEEP, "--out", out, "--jobs", "1")
    assert done.returncode == 0, done.stderr
    return out


def test_killed_sweep_resumes_with_only_the_missing_cases(tmp_path, uninterrupted):
    out, log = tmp_path / "sweep.csv", tmp_path / "computed.log"
    before = kill_midway(out)
    assert 6 <= len(before) < CASES
    on_disk = set(keys_of(out))
    env = {**os.environ, "SIAD_SIM_CASE_LOG": str(log)}
    done = run_cli(*SWEEP, "--out", out, env=env)
    assert done.returncode == 0, done.stderr
    computed = log.read_text().split()
    all_keys = set(keys_of(uninterrupted))
    assert sorted(computed) == sorted(all_keys - on_disk)  # each missing case once, no other
    assert f"{len(computed)} case(s) computed, {len(on_disk)} resumed" in done.stderr
    assert out.read_bytes() == uninterrupted.read_bytes()


def test_a_line_cut_short_is_recomputed(tmp_path, uninterrupted):
    out = tmp_path / "torn.csv"
    text = uninterrupted.read_text()
    lines = text.splitlines(keepends=True)
    out.write_text("".join(lines[:10]) + lines[10][:25])  # 9 rows, then half a row
    done = run_cli(*SWEEP, "--out", out, "--jobs", "1")
    assert done.returncode == 0, done.stderr
    assert f"{CASES - 9} case(s) computed, 9 resumed" in done.stderr
    assert out.read_bytes() == uninterrupted.read_bytes()


def test_a_finished_sweep_reruns_without_computing(tmp_path, uninterrupted):
    out = tmp_path / "again.csv"
    out.write_bytes(uninterrupted.read_bytes())
    done = run_cli(*SWEEP, "--out", out, "--json")
    assert done.returncode == 0, done.stderr
    assert f"0 case(s) computed, {CASES} resumed" in done.stderr
    assert len(json.loads(done.stdout)) == CASES
    assert out.read_bytes() == uninterrupted.read_bytes()


def test_killed_parquet_sweep_resumes(tmp_path, uninterrupted):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "sweep.parquet"
    journal = tmp_path / "sweep.parquet.partial.csv"
    before = kill_midway(out, journal=journal)
    assert 6 <= len(before) < CASES and not out.exists()
    done = run_cli(*SWEEP, "--out", out)
    assert done.returncode == 0, done.stderr
    assert f"{CASES - len(before)} case(s) computed, {len(before)} resumed" in done.stderr
    assert not journal.exists()
    full = tmp_path / "full.parquet"
    assert run_cli(*SWEEP, "--out", full, "--jobs", "1").returncode == 0
    assert out.read_bytes() == full.read_bytes()
    table = pq.read_table(out).to_pylist()
    with open(uninterrupted, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["case_key"] for r in table] == [r["case_key"] for r in rows]
    for mine, theirs in zip(table, rows):
        assert (mine["mach_alpha_10"] is None) == (theirs["mach_alpha_10"] == "")
        if mine["mach_alpha_10"] is not None:
            assert mine["mach_alpha_10"] == float(theirs["mach_alpha_10"])


def test_engines_agree_through_the_command_line(tmp_path):
    batch = run_cli("sweep", "cmq-dmach", "--values", "0.25,1", "--siad", "tc", "--json")
    reference = run_cli(
        "sweep",
        "cmq-dmach",
        "--values",
        "0.25,1",
        "--siad",
        "tc",
        "--json",
        "--engine",
        "reference",
        "--jobs",
        "2",
    )
    assert batch.returncode == 0 and reference.returncode == 0, batch.stderr + reference.stderr
    b, r = json.loads(batch.stdout), json.loads(reference.stdout)
    assert [p["engine"] for p in b] == ["batch"] * 2
    assert [p["engine"] for p in r] == ["reference"] * 2
    for x, y in zip(b, r):
        assert (x["parameter"], x["value"], x["siad"]) == (y["parameter"], y["value"], y["siad"])
        assert abs(x["mach_alpha_10"] - y["mach_alpha_10"]) <= 0.005
        assert x["mach_final"] == y["mach_final"]


# --- bad input: exit status 2, one clear line, finished cases stay on disk ---------------------


def one_line_error(done, *needles):
    assert done.returncode == 2, (done.returncode, done.stderr)
    errors = [line for line in done.stderr.splitlines() if "error" in line]
    assert len(errors) == 1, done.stderr
    for needle in needles:
        assert needle in errors[0], errors[0]
    assert "Traceback" not in done.stderr


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_exits_2_and_keeps_the_finished_rows(tmp_path, uninterrupted):
    out = tmp_path / "partial.csv"
    lines = uninterrupted.read_text().splitlines(keepends=True)
    out.write_text("".join(lines[:21]))  # 20 finished cases
    address = f"tcp://127.0.0.1:{free_port()}"
    done = run_cli(*SWEEP, "--out", out, "--scheduler", address, "--connect-timeout", "1", timeout=120)
    one_line_error(done, "--scheduler", address, "cannot connect")
    assert out.read_text() == "".join(lines[:21])
    fresh = tmp_path / "fresh.csv"
    done = run_cli(*SWEEP, "--out", fresh, "--scheduler", address, "--connect-timeout", "1", timeout=120)
    one_line_error(done, "cannot connect")
    assert not fresh.exists()  # nothing was finished: no empty file left behind


@pytest.mark.parametrize("where", ["parent-is-a-file", "directory", "proc"])
def test_unwritable_output_exits_2(tmp_path, where):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    out = {"parent-is-a-file": blocker / "out.csv", "directory": tmp_path, "proc": "/proc/siad-sim-out.csv"}[
        where
    ]
    done = run_cli(*SWEEP, "--out", out)
    one_line_error(done, "--out", str(out))


def test_another_sweeps_file_is_not_overwritten(tmp_path, uninterrupted):
    out = tmp_path / "other.csv"
    out.write_bytes(uninterrupted.read_bytes())
    done = run_cli("sweep", "cmq-max", "--values", "0.5", "--out", out)
    one_line_error(done, "--out", "another sweep")
    assert out.read_bytes() == uninterrupted.read_bytes()
    stranger = tmp_path / "stranger.csv"
    stranger.write_text("a,b\n1,2\n")
    one_line_error(run_cli(*SWEEP, "--out", stranger), "not a result file")
    assert stranger.read_text() == "a,b\n1,2\n"


@pytest.mark.parametrize("values", ["2:1:0.1", "1:2:0", "", "1,,2", "0:1"])
def test_an_empty_or_malformed_grid_exits_2(values):
    done = run_cli("sweep", "cmq-scale", "--values", values)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    if values == "2:1:0.1":
        assert "no cases" in done.stderr


def test_out_of_range_values_exit_2_before_anything_runs(tmp_path):
    out = tmp_path / "x.csv"
    done = run_cli("sweep", "cmq-scale", "--values", "0.5,11", "--out", out)
    one_line_error(done, "cmq-scale value 11")
    assert not out.exists()


def test_bench_engine_json_keys():
    done = run_cli("bench", "engine", "--cases", "2", "--json", timeout=300)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    keys = {"reference_cases_per_s", "batch_cases_per_s", "ratio", "max_abs_delta_mach"}
    assert keys <= set(result)
    assert result["cases"] == 2 and result["reference_cases_per_s"] > 0 and result["ratio"] > 0
    assert result["max_abs_delta_mach"] is None or result["max_abs_delta_mach"] <= 0.005
    one_line_error(run_cli("bench", "engine", "--cases", "0"), "--cases")

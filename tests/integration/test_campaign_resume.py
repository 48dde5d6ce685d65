"""A killed campaign resumes with only its missing runs, and ends with a runs.csv byte-identical
to an uninterrupted campaign's.

The campaign is killed with SIGKILL (nothing gets to clean up) once k runs are journaled in
DIR/.runs.jsonl; re-run into the same DIR it computes only the others -- checked through
SIAD_SIM_CASE_LOG, where the process that runs a case appends `run-NNNNN` (independent of the
journal, which the parent writes), and through the printed count. A different campaign in the
same DIR is refused (exit 2, one line) unless --fresh."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from helpers import ROOT, SIAD_SIM, run_cli

from siad_sim_nodes import cli

SCENARIO = ROOT / "scenarios" / "nominal_iso_noise.yaml"
RUNS = 16
PLUGIN = f"{ROOT / 'tests' / 'fixtures' / 'fsw' / 'plugins.py'}:AtSteps"


def argv(out, *extra, runs=RUNS):
    return [
        "campaign",
        str(SCENARIO),
        "--runs",
        str(runs),
        "--jobs",
        "1",
        "--no-progress",
        "--require-pass-rate",
        "0",
        "--out",
        str(out),
        *extra,
    ]


def journaled(out):
    """The run indices in DIR/.runs.jsonl (complete lines only)."""
    path = out / ".runs.jsonl"
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data[: data.rfind(b"\n") + 1].splitlines()[1:]
    return [json.loads(line)["run"] for line in lines]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "report"
    done = run_cli(*argv(out), timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"{RUNS} run(s) computed, 0 resumed" in done.stderr
    return out


def kill_after(out, k: int):
    """Start the campaign, SIGKILL it once at least k runs are journaled; the journaled runs."""
    process = subprocess.Popen(
        SIAD_SIM + argv(out),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        cwd=ROOT,
    )
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if len(journaled(out)) >= k:
                break
            time.sleep(0.005)
        assert process.poll() is None, "the campaign ended before it could be killed"
        process.send_signal(signal.SIGKILL)
    finally:
        process.wait(timeout=30)
    assert process.returncode == -signal.SIGKILL
    return journaled(out)


def test_a_killed_campaign_resumes_with_only_its_missing_runs(tmp_path, uninterrupted):
    out, log = tmp_path / "report", tmp_path / "computed.log"
    before = kill_after(out, 4)
    assert 4 <= len(before) < RUNS and len(set(before)) == len(before)
    assert not (out / "runs.csv").exists()  # killed before the report
    env = {**os.environ, "SIAD_SIM_CASE_LOG": str(log)}
    done = run_cli(*argv(out), env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    computed = log.read_text().split()
    missing = sorted(f"run-{i:05d}" for i in set(range(RUNS)) - set(before))
    assert sorted(computed) == missing  # each missing run once, no other
    assert f"{RUNS - len(before)} run(s) computed, {len(before)} resumed from {out}" in done.stderr
    assert (out / "runs.csv").read_bytes() == (uninterrupted / "runs.csv").read_bytes()
    assert sorted(journaled(out)) == list(range(RUNS))
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["computed_runs"], summary["resumed_runs"]) == (RUNS - len(before), len(before))


def test_a_torn_last_line_is_computed_again(tmp_path, uninterrupted, capsys):
    out = tmp_path / "report"
    out.mkdir()
    lines = (uninterrupted / ".runs.jsonl").read_bytes().splitlines(keepends=True)
    kept = lines[:6]  # the header and 5 runs
    (out / ".runs.jsonl").write_bytes(b"".join(kept) + lines[6][: len(lines[6]) // 2])
    code = cli.main(argv(out))
    err = capsys.readouterr().err
    assert code == 0, err
    assert f"{RUNS - 5} run(s) computed, 5 resumed" in err
    assert (out / "runs.csv").read_bytes() == (uninterrupted / "runs.csv").read_bytes()
    # the journal holds every run once: the torn line was cut away, not kept beside its rewrite
    assert sorted(journaled(out)) == list(range(RUNS))


def test_a_finished_campaign_reruns_without_computing(tmp_path, uninterrupted, capsys):
    out = tmp_path / "again"
    out.mkdir()
    (out / ".runs.jsonl").write_bytes((uninterrupted / ".runs.jsonl").read_bytes())
    code = cli.main(argv(out))
    assert code == 0
    assert f"0 run(s) computed, {RUNS} resumed" in capsys.readouterr().err
    assert (out / "runs.csv").read_bytes() == (uninterrupted / "runs.csv").read_bytes()


@pytest.mark.parametrize(
    "extra, runs, words",
    [
        ([], RUNS + 1, ["runs 16 there, 17 now"]),
        (["--set", "damping.scale=0.9"], RUNS, ["scenario_sha256"]),
        (["--set", "seed=7"], RUNS, ["seed 20240611 there, 7 now"]),
        (["--fsw", PLUGIN], RUNS, ["software_sha256"]),
    ],
    ids=["runs", "scenario", "seed", "software"],
)
def test_another_campaign_in_the_same_folder_is_refused_unless_fresh(
    tmp_path, uninterrupted, capsys, extra, runs, words
):
    out = tmp_path / "other"
    out.mkdir()
    journal = (uninterrupted / ".runs.jsonl").read_bytes()
    (out / ".runs.jsonl").write_bytes(journal)
    code = cli.main(argv(out, *extra, runs=runs))
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert f"--out {out}: holds runs of another campaign" in err and "--fresh to start over" in err
    assert all(w in err for w in words), err
    assert (out / ".runs.jsonl").read_bytes() == journal  # refused: nothing touched
    code = cli.main(argv(out, *extra, "--fresh", runs=2))  # --fresh starts over
    assert code == 0 and "2 run(s) computed, 0 resumed" in capsys.readouterr().err
    assert journaled(out) == [0, 1]


def test_a_journal_of_an_edited_siad_sim_is_refused(tmp_path, uninterrupted, capsys):
    """The journal names the siad-sim source it was computed with (provenance.source_sha256): a
    journal from another source -- here its header says so -- is refused, naming the part."""
    out = tmp_path / "edited"
    out.mkdir()
    header, *rows = (uninterrupted / ".runs.jsonl").read_bytes().splitlines(keepends=True)
    entry = json.loads(header)
    entry["parts"]["siad_sim_source_sha256"] = "0" * 64
    entry["fingerprint"] = "1" * 64
    (out / ".runs.jsonl").write_bytes(json.dumps(entry).encode() + b"\n" + b"".join(rows))
    code = cli.main(argv(out))
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert f"siad_sim_source_sha256 '{'0' * 64}' there" in err
    assert "scenario_sha256" not in err  # only what differs is named


def test_a_second_campaign_into_a_folder_in_use_is_refused(tmp_path, uninterrupted):
    """While one campaign holds DIR's journal, another into DIR is refused (exit 2) instead of
    interleaving runs; the lock goes with the first (close, or however its process ends), and a
    refused open leaves no lock behind."""
    from siad_sim_nodes.campaign.journal import CampaignJournal
    from siad_sim_nodes.errors import UsageError

    out = tmp_path / "busy"
    out.mkdir()
    (out / ".runs.jsonl").write_bytes((uninterrupted / ".runs.jsonl").read_bytes())
    header = json.loads((out / ".runs.jsonl").read_bytes().splitlines()[0])
    fingerprint = {"sha256": header["fingerprint"], "parts": header["parts"]}
    first = CampaignJournal(out, fingerprint, RUNS).open()
    try:
        with pytest.raises(UsageError, match="another campaign is writing there now"):
            CampaignJournal(out, fingerprint, RUNS).open()
        assert cli.main(argv(out)) == 2
    finally:
        first.close()
    other = {"sha256": "0" * 64, "parts": {**header["parts"], "seed": 1}}
    with pytest.raises(UsageError, match="holds runs of another campaign"):
        CampaignJournal(out, other, RUNS).open()
    again = CampaignJournal(out, fingerprint, RUNS).open()  # neither refusal kept the lock
    assert sorted(again.rows) == list(range(RUNS))
    again.close()

"""The signal fault matrix: every signal to every process of a run, at three phases, ends the run
promptly with an exit status that says what happened, no orphans, the domain lock released and
a readable (or repairable) recording (tests/signal_matrix.py drives one cell).

The composed layout (parent, sim, deploy_logic, recorder) is walked whole; the process-per-node
layout for the clock, whose loss stops sim time. The time from the signal to the exit is
measured and bounded loosely here (the machine is shared); tools/fault_matrix.py measures it."""

from __future__ import annotations

import pytest
from signal_matrix import run_cell

SIGNALS = ("SIGKILL", "SIGTERM", "SIGINT", "SIGSTOP")
PHASES = ("start", "lockstep", "shutdown")
CELLS = [
    (phase, process, sig)
    for phase in PHASES
    for process in ("parent", "sim", "deploy_logic", "recorder")
    for sig in SIGNALS
    if not (process == "parent" and sig == "SIGSTOP")
]
NODES = {
    "sim": "siad_clock",
    "deploy_logic": "siad_deploy_logic",
    "recorder": "siad_recorder",
    "clock": "siad_clock",
}


def check(outcome, process, sig, phase):
    assert outcome.exit_status is not None, f"the run did not end: {outcome.stderr[-400:]}"
    assert outcome.seconds_to_exit < 30.0
    assert not outcome.orphans and outcome.lock_free
    # before step 0 the recorder may not have created its bag yet: nothing to lose then
    accepted = ("readable", "repaired", "no bag") if phase == "start" else ("readable", "repaired")
    assert outcome.bag in accepted, outcome.bag
    if process == "parent":
        expected = {"SIGINT": (130,), "SIGTERM": (130,), "SIGKILL": (-9,)}[sig]
        assert outcome.exit_status in expected, outcome.stderr[-400:]
        if sig != "SIGKILL":
            assert outcome.summary["status"] == "interrupted"
        return
    summary = outcome.summary
    assert summary is not None
    if phase == "shutdown":  # the run was over: a fault only if something was lost
        assert outcome.exit_status in (0, 1)
        assert (outcome.exit_status == 0) == (summary["status"] == "ok")
    elif process == "recorder" and sig in ("SIGINT", "SIGTERM") and outcome.exit_status == 0:
        # the recorder's documented stop: it keeps taking messages for up to DRAIN_MAX_S (2 s)
        # before it closes the bag; a run that ends within that (the rest of a nominal run
        # after the SIAD command takes ~2 s at 6x real time) lost nothing, and says so
        assert summary["status"] == "ok" and summary["recording_complete"], summary
    else:
        assert outcome.exit_status == 1 and summary["status"] == "fault", summary["fault"]
    if outcome.exit_status == 1:
        fault = summary["fault"] or ""
        assert f"'{process}'" in fault or NODES[process] in fault or "clock has not advanced" in fault, fault


@pytest.mark.slow
@pytest.mark.parametrize("phase, process, sig", CELLS, ids=[f"{p}-{q}-{s}" for p, q, s in CELLS])
def test_a_signal_to_a_process_of_a_run(tmp_path, phase, process, sig):
    check(run_cell(process, sig, phase, tmp_path / "run"), process, sig, phase)


@pytest.mark.slow
@pytest.mark.parametrize("sig", SIGNALS)
def test_a_signal_to_the_clock_process_per_node(tmp_path, sig):
    check(
        run_cell("clock", sig, "lockstep", tmp_path / "run", process_per_node=True), "clock", sig, "lockstep"
    )

"""One cell of the signal fault matrix: a signal to one process of a `siad-sim run`, at one phase.

Used by tests/ros/test_signals.py (which asserts) and tools/fault_matrix.py (which measures and
prints the table). Phases:
- start: as soon as the run's processes exist (DIR/processes.json), before step 0;
- lockstep: when the SIAD inflation starts (sim time 7.3 s);
- shutdown: when the run's RUN_END event arrives (the two-phase shutdown follows).
The run is the default scenario cut at FLIGHT_S of sim time (`--set end.max_time=10.0`): every
phase is still there, and the shutdown cells do not fly the 21.1 s of the whole default run.
Processes: `parent` (the siad-sim command itself) or a child of DIR/processes.json.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from helpers import ROOT, SIAD_SIM

PHASE_MARKERS = {"lockstep": "SIAD inflation start", "shutdown": "run end"}
FLIGHT_S = 10.0
"""Sim time the cells fly at most: 2.7 s after the lockstep phase's marker (0.5 s of wall time
at the graph's 5x real time), so a signal sent at the marker lands in lockstep."""


@dataclass
class Outcome:
    process: str
    signal: str
    phase: str
    exit_status: int | None  # None: it did not end within the deadline
    seconds_to_exit: float | None  # from the signal to the command's exit, wall s
    summary: dict | None
    orphans: list[int]
    lock_free: bool
    bag: str  # "readable", "repaired", or what went wrong
    stderr: str


def _pids_alive(pids: list[int]) -> list[int]:
    alive = []
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as handle:
                state = handle.read().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state != "Z":
            alive.append(pid)
    return alive


def run_cell(
    process: str,
    signame: str,
    phase: str,
    out: Path,
    process_per_node: bool = False,
    ack_timeout: float = 0.5,
    deadline_s: float = 90.0,
) -> Outcome:
    from siad_sim_nodes.graph.domains import DomainLock
    from siad_sim_nodes.recording import open_bag, repair_bag

    argv = SIAD_SIM + ["run", "--out", str(out), "--no-rrd", "--ack-timeout", str(ack_timeout)]
    argv += ["--set", f"end.max_time={FLIGHT_S}"]
    if process_per_node:
        argv.append("--process-per-node")
    run = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, bufsize=1
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(run.stderr.readline, "")), daemon=True)
    reader.start()
    processes_file = out / "processes.json"
    give_up = time.monotonic() + deadline_s
    info = None
    marker = PHASE_MARKERS.get(phase)
    while time.monotonic() < give_up and run.poll() is None:
        if marker is None and processes_file.exists():
            break
        if marker is not None and any(marker in line for line in list(lines)):
            break
        time.sleep(0.005)
    if processes_file.exists():
        info = json.loads(processes_file.read_text())
    children = {name: entry["pid"] for name, entry in (info or {}).get("processes", {}).items()}
    pid = run.pid if process == "parent" else children.get(process)
    signum = getattr(signal, signame)
    sent = time.monotonic()
    if pid is not None and run.poll() is None:
        os.kill(pid, signum)
    try:
        run.wait(timeout=max(1.0, give_up - time.monotonic()))
        seconds = time.monotonic() - sent
    except subprocess.TimeoutExpired:
        seconds = None
        run.kill()
        run.wait()
    if signame == "SIGSTOP" and pid is not None:  # never leave a frozen process behind
        try:
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:
            pass
    reader.join(timeout=5)
    # children of a killed parent get SIGTERM (PR_SET_PDEATHSIG) and finish their files first
    orphans = _pids_alive(list(children.values()))
    wait_until = time.monotonic() + (5.0 if process == "parent" else 1.0)
    while orphans and time.monotonic() < wait_until:
        time.sleep(0.05)
        orphans = _pids_alive(orphans)
    for stray in orphans:
        os.kill(stray, signal.SIGKILL)
    lock_free = True
    if info is not None:
        try:
            DomainLock(info["ros_domain"]).release()
        except Exception:
            lock_free = False
    summary = None
    if (out / "summary.json").exists():
        summary = json.loads((out / "summary.json").read_text())
    bag = "no bag"
    if (out / "bag").exists():
        try:
            open_bag(out / "bag", verify=True)
            bag = "readable"
        except Exception as exc:
            try:
                repair_bag(out / "bag")
                open_bag(out / "bag", verify=True)
                bag = "repaired"
            except Exception as again:
                bag = f"unreadable: {exc}; repair: {again}"
    return Outcome(
        process,
        signame,
        phase,
        None if seconds is None else run.returncode,
        seconds,
        summary,
        orphans,
        lock_free,
        bag,
        "".join(lines),
    )

#!/usr/bin/env python3
"""Measure the signal fault matrix: every process of a run x every signal x three phases.

    tools/env.sh .venv/bin/python tools/fault_matrix.py [--process-per-node] [--only PROCESS,...]

Prints, per cell, the exit status, the wall seconds from the signal to the command's exit, the
fault the summary names, orphans, whether the domain lock was released and whether the bag
was readable or repairable. A measurement, not a test (tests/ros/test_signals.py asserts).
"""

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from signal_matrix import run_cell  # noqa: E402 (tests/ is not a package)

SIGNALS = ("SIGKILL", "SIGTERM", "SIGINT", "SIGSTOP")
PHASES = ("start", "lockstep", "shutdown")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--process-per-node", action="store_true")
    parser.add_argument("--only", default=None, help="comma-separated processes")
    parser.add_argument("--phases", default=",".join(PHASES))
    args = parser.parse_args()
    if args.process_per_node:
        processes = [
            "parent",
            "clock",
            "trajectory",
            "aero",
            "attitude",
            "sensors",
            "deploy_logic",
            "recorder",
        ]
    else:
        processes = ["parent", "sim", "deploy_logic", "recorder"]
    if args.only:
        processes = args.only.split(",")
    worst = 0.0
    with tempfile.TemporaryDirectory(prefix="siad-fault-matrix-") as tmp:
        for phase in args.phases.split(","):
            for process in processes:
                for signame in SIGNALS:
                    if process == "parent" and signame == "SIGSTOP":
                        continue  # a frozen command can only be continued by its user
                    out = Path(tmp) / f"{phase}-{process}-{signame}"
                    o = run_cell(process, signame, phase, out, args.process_per_node)
                    fault = (o.summary or {}).get("fault") or ""
                    worst = max(worst, o.seconds_to_exit or 999.0)
                    secs = f"{o.seconds_to_exit:.2f}" if o.seconds_to_exit is not None else "HUNG"
                    print(
                        f"{phase:9} {process:13} {signame:8} exit {o.exit_status!s:>4} {secs:>6} s "
                        f"orphans {len(o.orphans)} lock {'free' if o.lock_free else 'HELD'} bag {o.bag:9} "
                        f"{fault[:70]}",
                        flush=True,
                    )
    print(f"worst time from signal to exit: {worst:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

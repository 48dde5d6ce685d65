#!/usr/bin/env python3
"""CPU time per step of each process of a `siad-sim run`, from two flights of different length.

    tools/env.sh .venv/bin/python tools/process_cpu.py [--short 5] [--long 21.4] [-- RUN ARGS...]

Each flight runs `siad-sim run --no-rrd --json --set end.max_time=T` and samples every child's
utime + stime from /proc/PID/stat until it exits; the difference between the two flights,
divided by the difference in steps, is each process's CPU per lockstep step (start-up, imports
and shutdown cancel out). A measurement tool: it prints and asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cpu_seconds(pid: int) -> float | None:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def flight(max_time: float, extra: list[str]) -> tuple[int, dict]:
    with tempfile.TemporaryDirectory(prefix="siad-cpu-") as tmp:
        out = Path(tmp) / "run"
        command = [sys.executable, "-m", "siad_sim_nodes.cli", "run", "--out", str(out), "--no-rrd", "--json"]
        command += ["--set", f"end.max_time={max_time}", *extra]
        run = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
        while not (out / "processes.json").exists():
            if run.poll() is not None:
                raise SystemExit(f"the run exited with status {run.returncode} before its processes started")
            time.sleep(0.01)
        processes = json.loads((out / "processes.json").read_text())["processes"]
        last: dict = {}
        while run.poll() is None:
            for name, entry in processes.items():
                value = cpu_seconds(entry["pid"])
                if value is not None:
                    last[name] = value
            time.sleep(0.02)
        steps = json.loads((out / "summary.json").read_text())["steps"]
    return steps, last


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", type=float, default=5.0, help="sim seconds of the short flight")
    parser.add_argument("--long", type=float, default=21.4, help="sim seconds of the long flight")
    parser.add_argument("run_args", nargs="*", help="more `siad-sim run` arguments (after --)")
    args = parser.parse_args()
    (n_short, short), (n_long, long) = flight(args.short, args.run_args), flight(args.long, args.run_args)
    steps = n_long - n_short
    print(f"CPU per step over {steps} steps (load average {'/'.join(f'{x:.2f}' for x in os.getloadavg())}):")
    total = 0.0
    for name in long:
        per_step = (long[name] - short.get(name, 0.0)) / steps * 1e6
        total += per_step
        print(f"  {name:14} {per_step:7.0f} us")
    print(f"  {'all':14} {total:7.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())

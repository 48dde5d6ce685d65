#!/usr/bin/env python3
"""Store the reference engine's answers of tests/integration/test_engine_agreement.py.

`tools/env.sh .venv/bin/python tools/engine_agreement_reference.py` runs, for each of the test's
eight sweeps (4 damping parameters x 2 SIADs, 101 values each: 808 cases), the batch engine over
the sweep, takes the test's t_stop from each case's batch result and runs the reference engine
(core.pitch.integrate_pitch, solve_ivp RK45) on run_case's trajectory, on a process pool of two
workers (about a minute on 2 cores). It writes tests/fixtures/engine_agreement_reference.json:
per case the SIAD, the parameter and its value, t_stop and the reference's mach_alpha_10 and
mach_alpha_10_envelope (null when absent). The computation is the test's own (tests/engine_reference.py).

Regenerate whenever the reference engine, the trajectory, the tables or the sweeps change; the test
recomputes every 10th case live and fails, naming this tool, when the stored values are stale.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import engine_reference as er  # noqa: E402

from siad_sim_nodes.batch import run_batch  # noqa: E402

WORKERS = 2


def main():
    start = time.monotonic()
    sweeps = [(parameter, siad) for parameter in er.SWEEPS for siad in er.SIADS]
    rows, tasks = [], []
    for parameter, siad in sweeps:
        configs = er.sweep_configs(parameter, siad)
        for config, value, b in zip(configs, er.SWEEPS[parameter], run_batch(configs)):
            t_stop = er.stop_time(b)
            rows.append({"siad": siad, "parameter": parameter, "value": float(value), "t_stop": t_stop})
            tasks.append((config, t_stop))
    print(f"{len(tasks)} cases over {len(sweeps)} sweeps; reference on {WORKERS} workers", flush=True)
    with ProcessPoolExecutor(max_workers=WORKERS) as pool:
        answers = list(pool.map(er.reference_case, *zip(*tasks), chunksize=4))
    for row, answer in zip(rows, answers):
        for name, mach in zip(er.FIGURES, answer):
            row[name] = mach
    head = er.header(
        "The reference engine's M_alpha=10 (instantaneous and envelope, Mach; null = never reached) on "
        "the dense sweeps of tests/integration/test_engine_agreement.py, each case run with the test's "
        "t_stop (1.5 s after the later of the batch engine's two crossings, null = to the end of the "
        "run) on run_case's trajectory; the test compares the stepper and the batch engine with these "
        "values and recomputes every 10th case of each sweep live.",
        er.AGREEMENT_TOOL,
        sweeps=[f"{siad} {parameter}: 101 values" for parameter, siad in sweeps],
        fields=["siad", "parameter", "value", "t_stop", *er.FIGURES],
    )
    path = er.write_fixture(er.AGREEMENT_FIXTURE, head, rows)
    print(f"wrote {path.relative_to(ROOT)}: {len(rows)} cases in {time.monotonic() - start:.0f} s")


if __name__ == "__main__":
    main()

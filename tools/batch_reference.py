#!/usr/bin/env python3
"""Store the reference summaries of the 200 random cases of tests/unit/test_batch_engine.py.

`tools/env.sh .venv/bin/python tools/batch_reference.py` runs the test's reference_summary (run_case,
whose pitch integrator is core.pitch.integrate_pitch, solve_ivp RK45, plus the test's oracle
correction from the reference's own samples) on random_cases(200, 20240611), on a process pool of
two workers (under a minute on 2 cores), and writes tests/fixtures/batch_reference_200.json: per
case its SIAD and damping parameterization and the summary fields the tests read (null when absent).
The computation is the test's own (tests/engine_reference.py).

Regenerate whenever the reference engine, the trajectory, the tables or random_cases change; the
test recomputes every 10th case live and fails, naming this tool, when the stored values are stale.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import engine_reference as er  # noqa: E402

from siad_sim_nodes.batch.cases import random_cases  # noqa: E402

WORKERS = 2


def main():
    start = time.monotonic()
    cases = random_cases(er.BATCH_CASES, er.BATCH_SEED)
    print(f"{len(cases)} random cases (seed {er.BATCH_SEED}); reference on {WORKERS} workers", flush=True)
    with ProcessPoolExecutor(max_workers=WORKERS) as pool:
        summaries = list(pool.map(er.stored_summary, cases, chunksize=5))
    rows = [{"index": i, **er.case_key(c), **s} for i, (c, s) in enumerate(zip(cases, summaries))]
    head = er.header(
        "The reference summaries (core.run_case's summary, with the oracle crossing of "
        "tests/unit/test_batch_engine.py's reference_summary) of the test's random cases, "
        f"random_cases({er.BATCH_CASES}, {er.BATCH_SEED}); only the fields the tests read "
        "(null = absent). The test compares the batch engine with these values and recomputes "
        "every 10th case live.",
        er.BATCH_TOOL,
        seed=er.BATCH_SEED,
        count=er.BATCH_CASES,
        exact_fields=list(er.BATCH_EXACT),
        close_fields=list(er.BATCH_CLOSE),
    )
    path = er.write_fixture(er.BATCH_FIXTURE, head, rows)
    print(f"wrote {path.relative_to(ROOT)}: {len(rows)} cases in {time.monotonic() - start:.0f} s")


if __name__ == "__main__":
    main()

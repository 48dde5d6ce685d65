"""`siad-sim sweep` on an engine and an executor, streaming to a resumable result file."""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..errors import UsageError
from .cases import sweep_cases
from .executor import auto_jobs, cluster_workers, connect, run_tasks, split
from .results import ResultFile, case_key

COLUMNS = [
    "parameter",
    "value",
    "siad",
    "mach_alpha_10",
    "time_alpha_10_s",
    "mach_alpha_10_envelope",
    "time_alpha_10_envelope_s",
    "mach_final",
    "engine",
    "case_key",
]
KINDS = {
    "parameter": "str",
    "value": "float",
    "siad": "str",
    "mach_alpha_10": "float?",
    "time_alpha_10_s": "float?",
    "mach_alpha_10_envelope": "float?",
    "time_alpha_10_envelope_s": "float?",
    "mach_final": "float",
    "engine": "str",
    "case_key": "str",
}


@dataclass
class SweepRun:
    rows: list  # one dict per (siad, value), in sweep order (COLUMNS)
    computed: int  # cases run now
    resumed: int  # cases read back from the output file
    engine: str
    workers: int
    where: str  # "in-process", "local pool" or the scheduler address
    wall_time_s: float


def run_sweep(
    parameter: str,
    values,
    siads,
    engine: str = "batch",
    out: str | None = None,
    jobs: int = 0,
    scheduler: str | None = None,
    task_size: int | None = None,
    progress=None,
    base=None,
    connect_timeout: float | None = None,
) -> SweepRun:
    """Run (or resume) a sweep; see batch/results.py for the output file.

    jobs: local worker processes (0: automatic, 1: in this process); ignored with a scheduler.
    progress: callable(done, total, computed) or None.
    """
    started = time.perf_counter()
    cases = sweep_cases(parameter, values, siads, base)
    if not cases:
        raise UsageError(
            f"sweep {parameter}: the grid has no cases; accepted is at least one value and one SIAD"
        )
    labels = [(siad, float(value)) for siad, value, _ in cases]
    keys = [
        case_key(config, engine, {"parameter": parameter, "value": value})
        for (_, value), (_, _, config) in zip(labels, cases)
    ]
    store = ResultFile(out, COLUMNS, KINDS) if out else None
    done: dict = {}
    if store is not None:
        on_disk = store.load()
        foreign = [k for k in on_disk if k not in set(keys)]
        if foreign:
            engines = sorted({on_disk[k]["engine"] for k in foreign})
            raise UsageError(
                f"--out {out}: holds {len(foreign)} result(s) of another sweep "
                f"(engine {', '.join(engines)}, or other parameters, values or "
                "SIADs); accepted is the output of this same sweep (to resume it), "
                "a new file, or remove it"
            )
        done.update(on_disk)
        store.open()
    resumed = len({k for k in keys if k in done})
    todo, seen = [], set()
    for key, (_, _, config) in zip(keys, cases):
        if key not in done and key not in seen:
            seen.add(key)
            todo.append((key, config))
    label_of = dict(zip(keys, zip(labels, (c for _, _, c in cases))))
    client = None
    try:
        if scheduler is not None:
            client = connect(scheduler, connect_timeout)
            workers, where = cluster_workers(client), scheduler
        else:
            workers = auto_jobs(engine, len(todo)) if jobs == 0 else jobs
            where = "local pool" if workers > 1 else "in-process"
        tasks = split(todo, engine, workers, task_size)
        total = len(set(keys))
        finished = resumed
        computed = 0
        if progress and resumed:
            progress(finished, total, 0)
        for task_rows in run_tasks(tasks, engine, workers, client=client):
            rows = []
            for key, summary in task_rows:
                (siad, value), _ = label_of[key]
                rows.append(
                    {
                        "parameter": parameter,
                        "value": value,
                        "siad": summary["siad"],
                        "mach_alpha_10": summary["mach_alpha_10"],
                        "time_alpha_10_s": summary["time_alpha_10_s"],
                        "mach_alpha_10_envelope": summary["mach_alpha_10_envelope"],
                        "time_alpha_10_envelope_s": summary["time_alpha_10_envelope_s"],
                        "mach_final": summary["mach_final"],
                        "engine": engine,
                        "case_key": key,
                    }
                )
            if store is not None:
                store.append(rows)
            for row in rows:
                done[row["case_key"]] = row
            finished += len(rows)
            computed += len(rows)
            if progress:
                progress(finished, total, computed)
    except BaseException:
        if store is not None:
            store.discard_if_unused()
        raise
    finally:
        if client is not None:
            try:
                client.close()
            except Exception:
                pass
        if store is not None:
            store.close()
    ordered = [done[k] for k in keys]
    if store is not None:
        store.finalize(ordered)
    return SweepRun(ordered, computed, resumed, engine, workers, where, time.perf_counter() - started)


def to_points(rows) -> list[dict]:
    """The JSON of `siad-sim sweep --json`: the sweep fields of every row (and its engine)."""
    return [{k: row[k] for k in COLUMNS if k != "case_key"} for row in rows]

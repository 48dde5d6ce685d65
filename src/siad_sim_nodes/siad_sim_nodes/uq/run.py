"""`siad-sim uq`: M_alpha=10 as a distribution, on the batch engine (locally or on dask).

Cases per SIAD:
- `sample`: cases_per_siad Latin-hypercube draws of every declared input (each input's
  range cut into as many equiprobable strata as cases, one draw per stratum, strata
  paired at random). The three C_mq factors are drawn as `table_variants` Latin-hypercube
  sets, each used by an equal share of the cases (a C_mq table is rebuilt per set; the
  batch engine holds at most 64 per block); every other input is drawn per case.
- `nominal`: every input at its nominal value (the packaged tables, the paper's Table 1).
- `oat`: one at a time, each input at each end of its range (every category of a choice),
  the others nominal: the tornado.

Every case is an ordinary CaseConfig, so any one can be re-run with `siad-sim case`-level
tools (run_case) and gives the same M_alpha=10 to solver tolerance. The cases run through
batch.executor.run_tasks: in this process, on a local process pool (--jobs) or on a
dask.distributed scheduler (--scheduler); results do not depend on where they ran.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..batch.executor import connect, run_tasks
from ..core import CaseConfig
from .spec import CMQ_FACTORS, UqSpec, apply

TASK_SIZE = 512  # cases per task: the batch engine integrates a task's trajectories together


@dataclass
class UqCase:
    siad: str
    kind: str  # "sample", "nominal", "oat_low", "oat_high", "oat_<category>"
    varied: str  # the input an oat case moves ("" otherwise)
    values: dict[str, Any]
    config: CaseConfig
    mach_alpha_10: float | None = None
    mach_alpha_10_envelope: float | None = None
    time_alpha_10_s: float | None = None
    mach_final: float | None = None


@dataclass
class UqRun:
    spec: UqSpec
    cases: list[UqCase]
    wall_time_s: float
    workers: int
    where: str
    timings: dict = field(default_factory=dict)

    def of(self, siad: str, kind: str | None = None) -> list[UqCase]:
        return [c for c in self.cases if c.siad == siad and (kind is None or c.kind == kind)]


def latin_hypercube(count: int, dims: int, rng: np.random.Generator) -> np.ndarray:
    """(count, dims) points in [0, 1): one per stratum of every dimension, paired at random."""
    u = (np.arange(count)[:, None] + rng.random((count, dims))) / count
    for d in range(dims):
        u[:, d] = u[rng.permutation(count), d]
    return u


def build_cases(spec: UqSpec) -> list[UqCase]:
    """The sample, nominal and one-at-a-time cases of every SIAD (module docstring)."""
    cases: list[UqCase] = []
    nominal = {u.name: u.nominal for u in spec.inputs}
    per_case = [u for u in spec.inputs if u.name not in CMQ_FACTORS]
    pooled = [u for u in spec.inputs if u.name in CMQ_FACTORS]
    for index, siad in enumerate(spec.siads):
        rng = np.random.default_rng([spec.seed, index])
        base = CaseConfig(siad=siad)
        draws = latin_hypercube(spec.cases_per_siad, len(per_case), rng)
        pool = latin_hypercube(spec.table_variants, len(pooled), rng)
        pick = rng.permutation(np.arange(spec.cases_per_siad) % spec.table_variants)
        for i in range(spec.cases_per_siad):
            values = {u.name: u.quantile(float(draws[i, d])) for d, u in enumerate(per_case)}
            values.update({u.name: u.quantile(float(pool[pick[i], d])) for d, u in enumerate(pooled)})
            cases.append(UqCase(siad, "sample", "", values, apply(base, values)))
        cases.append(UqCase(siad, "nominal", "", dict(nominal), apply(base, nominal)))
        for u in spec.inputs:
            ends = u.extremes()
            for j, value in enumerate(ends):
                values = dict(nominal, **{u.name: value})
                kind = f"oat_{value}" if u.categorical else ("oat_low", "oat_high")[min(j, 1)]
                cases.append(UqCase(siad, kind, u.name, values, apply(base, values)))
    return cases


def run_uq(
    spec: UqSpec,
    jobs: int = 1,
    scheduler: str | None = None,
    connect_timeout: float | None = None,
    progress=None,  # noqa: ANN001 - callable(done, total)
) -> UqRun:
    """Build and run every case of spec on the batch engine; see the module docstring."""
    started = time.perf_counter()
    cases = build_cases(spec)
    built = time.perf_counter()
    items = [(str(i), c.config) for i, c in enumerate(cases)]
    # tasks of one SIAD each (integrate_flights takes one SIAD at a time)
    tasks = []
    for siad in spec.siads:
        mine = [item for item, case in zip(items, cases) if case.siad == siad]
        per = max(1, math.ceil(len(mine) / max(1, math.ceil(len(mine) / TASK_SIZE))))
        tasks += [mine[i : i + per] for i in range(0, len(mine), per)]
    client = connect(scheduler, connect_timeout) if scheduler else None
    workers = jobs
    where = "in-process" if jobs <= 1 else "local pool"
    if client is not None:
        from ..batch.executor import cluster_workers

        workers, where = cluster_workers(client), str(scheduler)
    done = 0
    try:
        for rows in run_tasks(tasks, "batch", jobs, client=client):
            for key, summary in rows:
                case = cases[int(key)]
                case.mach_alpha_10 = summary["mach_alpha_10"]
                case.mach_alpha_10_envelope = summary["mach_alpha_10_envelope"]
                case.time_alpha_10_s = summary["time_alpha_10_s"]
                case.mach_final = summary["mach_final"]
            done += len(rows)
            if progress:
                progress(done, len(cases))
    finally:
        if client is not None:
            try:
                client.close()
            except Exception:  # best effort on the way out
                pass
    wall = time.perf_counter() - started
    return UqRun(spec, cases, wall, workers, where, {"build_s": built - started, "total_s": wall})

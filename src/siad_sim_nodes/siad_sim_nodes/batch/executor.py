"""Where the cases run: in this process, on a local process pool, or on a dask cluster.

    for rows in run_tasks(tasks, engine="batch", jobs=2):             # local pool
    for rows in run_tasks(tasks, engine="batch", scheduler="tcp://h:8786"):  # dask
        ...  # rows of one finished task, in completion order

A task is a list of (key, CaseConfig); a finished task gives one
(key, summary dict) per case (`CaseResult.summary()` / `BatchResult.summary()`
fields). Tasks are independent and a case's result does not depend on the
task it ran in (the batch engine's arithmetic is per case), so the same cases
give bitwise the same results locally, on a pool or on a cluster, whatever
the task size.

dask: `Client(address)` to an existing dask.distributed scheduler; its workers
need the same siad_sim_nodes (and numpy/scipy) as this process, which they
have when they are started from this environment (`dask worker ADDRESS` from
the venv). An unreachable scheduler, and a cluster lost during the run, are
`UsageError`s (exit status 2); the rows finished before stay on disk.
"""

from __future__ import annotations

import math
import os
import socket

from ..errors import UsageError

ENGINES = ("batch", "reference")
CASE_LOG_ENV = "SIAD_SIM_CASE_LOG"  # if set: every computed case key is appended to this file
CONNECT_TIMEOUT_S = 10.0  # default of --connect-timeout
MIN_CASES_PER_JOB = {"batch": 64, "reference": 1}  # automatic --jobs: no pool below this
MAX_TASK = {"batch": 256, "reference": 4}


def run_chunk(engine: str, items) -> list:
    """Worker side: run the cases of one task; [(key, summary)] in task order."""
    keys = [k for k, _ in items]
    configs = [c for _, c in items]
    if engine == "batch":
        from .engine import run_batch

        summaries = [r.summary() for r in run_batch(configs)]
    elif engine == "reference":
        from ..core import run_case

        summaries = [run_case(c).summary() for c in configs]
    else:
        raise ValueError(f"engine {engine!r}: accepted are {', '.join(ENGINES)}")
    log = os.environ.get(CASE_LOG_ENV)
    if log:
        with open(log, "a") as handle:  # one write per task, O_APPEND: safe across processes
            handle.write("".join(f"{k}\n" for k in keys))
    return list(zip(keys, summaries))


def auto_jobs(engine: str, cases: int) -> int:
    """Default worker processes: one per CPU, but none for a batch too small to share."""
    cpus = max(1, os.cpu_count() or 1)
    return max(1, min(cpus, cases // MIN_CASES_PER_JOB[engine]))


def split(items, engine: str, workers: int, size: int | None = None) -> list:
    """Tasks of at most `size` cases (default: two per worker, at most MAX_TASK cases each:
    the batch engine's cost per step hardly depends on the number of cases, so few large
    tasks are cheapest; two per worker keep the workers busy and the progress moving)."""
    items = list(items)
    if not items:
        return []
    if size is None:
        size = math.ceil(len(items) / (2 * max(1, workers))) if workers > 1 else len(items)
        size = max(1, min(size, MAX_TASK[engine]))
    return [items[i : i + size] for i in range(0, len(items), size)]


def connect(address: str, timeout: float | None = None):
    """A dask.distributed Client to the scheduler at address, or UsageError."""
    timeout = CONNECT_TIMEOUT_S if timeout is None else float(timeout)
    try:
        import distributed
    except ImportError:  # pragma: no cover - pinned in tools/requirements.lock
        raise UsageError("--scheduler needs dask.distributed, which is not installed") from None

    def refuse(why: str) -> UsageError:
        return UsageError(
            f"--scheduler {address}: {why}; accepted is the address of a running "
            "dask.distributed scheduler, e.g. tcp://HOST:8786"
        )

    # Check the address and that something listens before building a Client: a Client whose
    # connection failed still closes itself in __del__, and that prints a traceback at exit.
    try:
        scheme, location = distributed.comm.parse_address(address)
        host_port = distributed.comm.parse_host_port(location) if scheme in ("tcp", "tls") else None
    except (ValueError, TypeError) as exc:
        raise refuse(f"not a scheduler address ({str(exc).splitlines()[0]})") from None
    try:
        if host_port is not None:
            socket.create_connection(host_port, timeout=timeout).close()
    except OSError as exc:
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise refuse(f"cannot connect within {timeout:g} s ({message})") from None
    try:
        return distributed.Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, ValueError, TypeError) as exc:
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise refuse(f"cannot connect within {timeout:g} s ({message})") from None


def cluster_workers(client) -> int:
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # only a sizing hint
        return 1


def run_tasks(tasks, engine: str, jobs: int = 1, scheduler: str | None = None, client=None):
    """Yield each task's rows as it finishes (see the module docstring)."""
    if engine not in ENGINES:
        raise UsageError(f"--engine {engine}: accepted are {', '.join(ENGINES)}")
    if not tasks:
        return
    calls = [(engine, task) for task in tasks]
    if scheduler is not None or client is not None:
        own = client is None
        if own:
            client = connect(scheduler)
        try:
            yield from map_unordered(run_chunk, calls, client=client, address=scheduler)
        finally:
            if own:
                try:
                    client.close(timeout=CONNECT_TIMEOUT_S)
                except Exception:
                    pass
    else:
        yield from map_unordered(run_chunk, calls, jobs)


def map_unordered(fn, calls, jobs: int = 1, client=None, address: str | None = None):
    """Yield fn(*args) for every args of CALLS, in completion order: in this process (jobs 1),
    on a local pool of `jobs` processes, or on the dask.distributed CLIENT (then `jobs` is
    ignored). FN and its arguments must be picklable for the pool and the cluster.

    On a cluster, a lost connection is a UsageError naming ADDRESS (what was yielded before
    stays yielded); an exception raised by FN itself is re-raised as it is."""
    calls = list(calls)
    if not calls:
        return
    if client is not None:
        yield from _run_dask(fn, calls, client, address)
    elif jobs > 1:
        yield from _run_pool(fn, calls, jobs)
    else:
        for args in calls:
            yield fn(*args)


def _run_pool(fn, calls, jobs):
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=min(jobs, len(calls)))
    try:
        futures = [pool.submit(fn, *args) for args in calls]
        for future in as_completed(futures):
            yield future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_dask(fn, calls, client, address):
    address = address or getattr(client, "scheduler_info", lambda: {})().get("address", "?")
    futures = []
    try:
        import distributed

        from ..errors import SiadSimError

        futures = [client.submit(fn, *args, pure=False) for args in calls]
        try:
            for future in distributed.as_completed(futures, loop=client.loop):
                yield future.result()
        except SiadSimError:
            raise
        except (OSError, distributed.client.FutureCancelledError, TimeoutError) as exc:
            raise UsageError(
                f"--scheduler {address}: lost the cluster during the run "
                f"({type(exc).__name__}: {exc}); the finished rows stay on disk, "
                "re-run to compute the rest"
            ) from None
    finally:
        if futures:
            try:
                client.cancel(futures)
            except Exception:  # best effort on the way out
                pass

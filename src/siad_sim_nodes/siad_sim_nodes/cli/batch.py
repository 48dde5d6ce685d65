"""`siad-sim sweep` and `siad-sim bench`: batch commands (the batch engine's command line).

    siad-sim sweep cmq-scale --values 0:2:0.01 --out scale.csv          # batch engine, local pool
    siad-sim sweep cmq-scale --values 0.5,1 --engine reference           # the solve_ivp oracle
    siad-sim sweep cmq-dmach --values 0:1.5:0.01 --scheduler tcp://HOST:8786 --out d.parquet
    siad-sim bench engine --cases 200 [--json]
    siad-sim sweep cmq-max --values 0.18,0.6,1,1.5,2.7 --rerun fig10.rrd   # Fig. 10 as Rerun views

--out streams every finished case to the file (CSV, or Parquet by extension);
re-running the same sweep with the same --out resumes it and computes only
the missing cases (siad_sim_nodes/batch/results.py).

--rerun OUT.rrd also writes the sweep as a Rerun recording (visualization/sweep_view.py): the
alpha histories of every case come from the batch engine with histories, in this process.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from ..errors import UsageError
from .args import OneLineParser, add_scheduler_options, fmt, positive_int, siad_list


def value_grid(text: str) -> list[float]:
    """argparse type: comma-separated numbers and START:STOP:STEP ranges (STOP included).

    An empty range (START > STOP) gives no values; the command then reports an empty grid."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            f"{text!r} is not accepted; accepted is a comma-separated list of numbers and "
            "START:STOP:STEP ranges, e.g. 0.5,1,1.5 or 0:2:0.1"
        )
    values: list[float] = []
    for item in (t.strip() for t in text.split(",")):
        parts = item.split(":")
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            numbers = None
        if (
            not item
            or numbers is None
            or len(numbers) not in (1, 3)
            or not all(math.isfinite(v) for v in numbers)
        ):
            raise argparse.ArgumentTypeError(
                f"{item!r} is not accepted; accepted are finite numbers and START:STOP:STEP "
                "ranges, e.g. 0.5,1,1.5 or 0:2:0.1"
            )
        if len(numbers) == 1:
            values.append(numbers[0])
            continue
        start, stop, step = numbers
        if step <= 0.0:
            raise argparse.ArgumentTypeError(
                f"{item!r}: STEP must be > 0; accepted is START:STOP:STEP with STEP > 0"
            )
        span = (stop - start) / step  # may overflow to inf: then far too many values
        count = math.floor(span + 1e-9) + 1 if math.isfinite(span) and span < 2e6 else 2_000_001
        if count > 1_000_000:
            raise argparse.ArgumentTypeError(f"{item!r}: {count} values; accepted is at most 10^6")
        values.extend(round(start + i * step, 12) for i in range(max(count, 0)))
    return values


def cmd_sweep(args) -> int:
    from ..batch.sweep import run_sweep, to_points
    from ..progress import ProgressBar

    if args.rerun is not None:
        from ..visualization.replay import check_rrd_output
        from .args import check_output_file

        check_output_file(args.rerun, "--rerun")
        check_rrd_output(args.rerun, "--rerun")
    if not args.values:
        raise UsageError(
            f"sweep {args.parameter}: the grid has no cases (--values gives no "
            "value); accepted is at least one value, e.g. 0.5,1 or 0:2:0.1 with "
            "START <= STOP"
        )
    total = len(args.values) * len(args.siad)
    progress = None
    if not args.no_progress:
        progress = ProgressBar(total, f"sweep {args.parameter}", unit="cases")
    run = run_sweep(
        args.parameter,
        args.values,
        args.siad,
        engine=args.engine,
        out=args.out,
        jobs=args.jobs,
        scheduler=args.scheduler,
        task_size=args.task_size,
        progress=progress,
        connect_timeout=args.connect_timeout,
    )
    note = (
        f"siad-sim sweep: {run.computed} case(s) computed, {run.resumed} resumed"
        f"{' from ' + args.out if args.out and run.resumed else ''} "
        f"[{run.engine} engine, {run.where}, {run.workers} worker(s), {run.wall_time_s:.2f} s]"
    )
    sys.stderr.write(note + "\n")
    if args.rerun is not None:
        from ..visualization.sweep_view import write_sweep_recording

        written = write_sweep_recording(args.parameter, args.values, args.siad, run.rows, args.rerun)
        sys.stderr.write(
            f"siad-sim sweep: Rerun recording {args.rerun}: {written.series} alpha series, "
            f"{written.size_bytes or 0} bytes in {written.write_time_s:.1f} s\n"
        )
    if args.json:
        print(json.dumps(to_points(run.rows)))
        return 0
    print(
        f"siad-sim sweep {args.parameter}: M_alpha=10 per value, instantaneous |alpha| / envelope "
        f"({run.engine} engine)"
    )
    siads = list(dict.fromkeys(r["siad"] for r in run.rows))
    table = {(r["siad"], r["value"]): r for r in run.rows}
    print(f"  {'value':>8} " + " ".join(f"{s:>17}" for s in siads))
    for value in dict.fromkeys(r["value"] for r in run.rows):
        cells = [table[(s, value)] for s in siads]
        print(
            f"  {value:8g} "
            + " ".join(f"{fmt(c['mach_alpha_10']):>8} {fmt(c['mach_alpha_10_envelope']):>8}" for c in cells)
        )
    if args.out:
        print(f"  wrote {args.out}")
    return 0


BATCH_REPEATS = 3


def cmd_bench_engine(args) -> int:
    """Reference and batch engine on the same random cases, in this process."""
    from ..batch.cases import random_cases
    from ..batch.engine import run_batch
    from ..batch.trajectory import clear_cache
    from ..core import run_case
    from ..progress import ProgressBar

    cases = random_cases(args.cases, args.seed)
    # warm-up outside the timings: imports, table loading
    run_case(cases[0])
    run_batch(cases[:1])
    bar = None if args.json or args.no_progress else ProgressBar(len(cases), "bench reference", unit="cases")
    started = time.perf_counter()
    reference = []
    for i, case in enumerate(cases, 1):
        reference.append(run_case(case).summary())
        if bar:
            bar(i)
    t_reference = time.perf_counter() - started
    # the batch run is short (~1 s) and so more exposed to other load on the machine than
    # the reference's minutes: its time is the median of three runs, each from scratch
    # (trajectory groups recomputed)
    times = []
    for _ in range(BATCH_REPEATS):
        clear_cache()
        started = time.perf_counter()
        batch = [r.summary() for r in run_batch(cases)]
        times.append(time.perf_counter() - started)
    t_batch = sorted(times)[len(times) // 2]
    deltas, disagreements = [], 0
    for ref, bat in zip(reference, batch):
        a, b = ref["mach_alpha_10"], bat["mach_alpha_10"]
        if (a is None) != (b is None):
            disagreements += 1
        elif a is not None:
            deltas.append(abs(a - b))
    result = {
        "cases": len(cases),
        "seed": args.seed,
        "reference_cases_per_s": len(cases) / t_reference,
        "batch_cases_per_s": len(cases) / t_batch,
        "ratio": t_reference / t_batch,
        "max_abs_delta_mach": max(deltas) if deltas else None,
        "exceeded_disagreements": disagreements,
        "reference_wall_s": t_reference,
        "batch_wall_s": t_batch,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"siad-sim bench engine: {len(cases)} random cases (seed {args.seed}; four "
        "parameterizations, both SIADs), one process"
    )
    print(f"  reference (solve_ivp)  {result['reference_cases_per_s']:10.2f} cases/s ({t_reference:.2f} s)")
    print(
        f"  batch                  {result['batch_cases_per_s']:10.2f} cases/s ({t_batch:.3f} s, "
        f"median of {BATCH_REPEATS} runs)"
    )
    print(f"  ratio                  {result['ratio']:10.1f}")
    print(
        f"  max |dM_alpha=10|      {fmt(result['max_abs_delta_mach'], '.2e', 'n/a'):>10} "
        f"({len(deltas)} cases exceeding 10 deg in both; {disagreements} disagreement(s) on "
        "whether 10 deg is exceeded)"
    )
    return 0


def cmd_bench_graph(args) -> int:
    from ..graph.bench import bench_graph

    return bench_graph(args)


def add_commands(sub) -> None:
    sweep = sub.add_parser("sweep", help="M_alpha=10 over one damping parameter (Figs. 10-13)")
    sweep.add_argument("parameter", choices=["cmq-max", "cmq-scale", "cmq-dmach", "cmq-dalpha"])
    sweep.add_argument(
        "--values",
        type=value_grid,
        required=True,
        metavar="A,B,C|START:STOP:STEP",
        help="values: numbers and START:STOP:STEP ranges, comma-separated",
    )
    sweep.add_argument(
        "--siad",
        type=siad_list,
        default=["isotensoid", "tension_cone"],
        metavar="iso,tc",
        help="SIADs to sweep (default both)",
    )
    sweep.add_argument(
        "--out",
        metavar="FILE.csv|FILE.parquet",
        help="stream the results to this file (CSV, or Parquet by extension); "
        "re-running into the same file resumes the sweep",
    )
    sweep.add_argument("--json", action="store_true", help="print a JSON list")
    sweep.add_argument(
        "--engine",
        choices=["batch", "reference"],
        default="batch",
        help="batch (default: many cases at once, fixed-step 5th-order RK) or "
        "reference (solve_ivp RK45, one case at a time: the oracle)",
    )
    add_scheduler_options(sweep, "the cases")
    sweep.add_argument(
        "--jobs",
        type=positive_int("a number of processes", allow_zero=True, high=1024),
        default=0,
        metavar="J",
        help="local worker processes (default 0: one per CPU, none for small "
        "sweeps; 1: in this process); ignored with --scheduler",
    )
    sweep.add_argument(
        "--task-size",
        type=positive_int("a number of cases", high=100_000),
        default=None,
        metavar="N",
        help="cases per task (default: automatic)",
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    sweep.add_argument(
        "--rerun",
        metavar="OUT.rrd",
        default=None,
        help="also write a Rerun recording: M_alpha=10 against the value and alpha against Mach, "
        "one series per value (the paper's Figs. 10-13)",
    )
    sweep.set_defaults(handler=cmd_sweep)

    bench = sub.add_parser("bench", help="benchmarks (they measure; they assert nothing)")
    bsub = bench.add_subparsers(dest="bench", metavar="WHAT", parser_class=OneLineParser)
    bsub.required = True
    graph = bsub.add_parser("graph", help="real-time factor of the nominal run in both process modes")
    graph.add_argument(
        "--runs",
        type=positive_int("a number of runs", high=100),
        default=3,
        metavar="N",
        help="runs per mode, interleaved; medians are reported (default 3)",
    )
    graph.add_argument("--json", action="store_true", help="print one JSON object")
    graph.set_defaults(handler=cmd_bench_graph)
    engine = bsub.add_parser(
        "engine",
        help="cases/s of the reference and the batch engine, their ratio and the largest |dM_alpha=10|",
    )
    engine.add_argument(
        "--cases",
        type=positive_int("a number of cases", high=100_000),
        default=200,
        metavar="N",
        help="random cases (default 200)",
    )
    engine.add_argument(
        "--seed",
        type=positive_int("a seed", allow_zero=True),
        default=20240611,
        metavar="S",
        help="seed of the random cases (default 20240611)",
    )
    engine.add_argument("--json", action="store_true", help="print one JSON object")
    engine.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    engine.set_defaults(handler=cmd_bench_engine)

"""`siad-sim uq [SPEC.yaml]`: M_alpha=10 as a distribution over declared input uncertainties.

    siad-sim uq                                   # the packaged default inputs, both SIADs
    siad-sim uq my_inputs.yaml --cases 500 --out uq_run --jobs 2
    siad-sim uq --scheduler tcp://HOST:8786 --out uq_run

Runs on the batch engine (siad_sim_nodes/uq, docs/uq.md): percentiles (5/50/95) of both
figures of merit per SIAD, one-at-a-time sensitivities (a tornado plot per SIAD), first-
order Sobol indices and the paper-versus-ours table. Bad input exits 2 with one line.
"""

from __future__ import annotations

import json

from .args import add_scheduler_options, positive_int, siad_list


def cmd_uq(args) -> int:
    from ..progress import ProgressBar
    from ..uq import load_spec, run_uq, summarize, write

    spec = load_spec(args.spec).with_overrides(args.cases, args.seed, args.siad)
    progress = None if args.no_progress or args.json else ProgressBar(0, "uq", unit="cases")
    run = run_uq(
        spec,
        jobs=args.jobs,
        scheduler=args.scheduler,
        connect_timeout=args.connect_timeout,
        progress=progress,
    )
    summary = summarize(run)
    paths = write(run, args.out) if args.out else []
    if args.json:
        print(json.dumps(summary, default=str))
        return 0
    print(
        f"siad-sim uq: {spec.cases_per_siad} cases per SIAD ({len(run.cases)} with the nominal and "
        f"one-at-a-time cases) in {run.wall_time_s:.1f} s [{run.workers} worker(s), {run.where}]"
    )
    head = ["paper", "nominal", "5 %", "50 %", "95 %"]
    print(f"  {'SIAD':<13} {'figure of merit':<22} " + " ".join(f"{h:>8}" for h in head) + "  inside")
    for row in summary["paper_vs_ours"]:
        figure = "instantaneous alpha" if row["figure_of_merit"] == "mach_alpha_10" else "envelope"
        cells = [_fmt(row[k]) for k in ("nominal", "p5", "p50", "p95")]
        print(
            f"  {row['siad']:<13} {figure:<22} {row['paper']:8.2f} "
            + " ".join(f"{c:>8}" for c in cells)
            + f"  {'yes' if row['paper_inside_5_95'] else 'no'}"
        )
    for siad, entry in summary["siads"].items():
        top = entry["mach_alpha_10_envelope"]["tornado"][:3]
        ranked = ", ".join(f"{r['input']} ({r['swing']:.3f})" for r in top)
        print(f"  {siad}: largest one-at-a-time swings of the envelope figure: {ranked}")
    for path in paths:
        print(f"  wrote {path}")
    return 0


def _fmt(value) -> str:
    return "< 0.8" if value is None else f"{value:.3f}"


def add_commands(sub) -> None:
    uq = sub.add_parser("uq", help="M_alpha=10 as a distribution over declared input uncertainties")
    uq.add_argument(
        "spec",
        nargs="?",
        default=None,
        metavar="SPEC.yaml",
        help="input uncertainties (default: the packaged default_uncertainties.yaml, docs/uq.md)",
    )
    uq.add_argument(
        "--cases",
        type=positive_int("a number of cases", high=1_000_000),
        default=None,
        metavar="N",
        help="Latin-hypercube cases per SIAD (default: the spec's cases_per_siad, 2000)",
    )
    uq.add_argument(
        "--siad", type=siad_list, default=None, metavar="iso,tc", help="SIADs (default: the spec's, both)"
    )
    uq.add_argument(
        "--seed",
        type=positive_int("a seed", allow_zero=True),
        default=None,
        metavar="S",
        help="sampling seed",
    )
    uq.add_argument(
        "--out", metavar="DIR", default=None, help="write cases.csv, summary.json, report.md, plots"
    )
    uq.add_argument(
        "--jobs",
        type=positive_int("a number of processes", high=1024),
        default=2,
        metavar="J",
        help="local worker processes (default 2; 1: in this process); ignored with --scheduler",
    )
    add_scheduler_options(uq, "the cases")
    uq.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    uq.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    uq.set_defaults(handler=cmd_uq)

"""`siad-sim campaign SCENARIO.yaml --runs N [--jobs J] [--graph] [--out DIR] [--rerun OUT.rrd]
[--require-pass-rate P] [--scheduler tcp://HOST:PORT] [--fresh]` (docs/campaigns.md).

Bad input (unknown keys, impossible ranges, a missing policy, unreadable files) exits with
status 2 and one line naming the key.

Exit status: 0 when the pass rate is at least --require-pass-rate P (default 1.0: every run
must pass), 1 when it is below; the summary line says which.

--out DIR is also the campaign's journal (campaign/journal.py): every finished run is on disk as
soon as it is judged, and re-running the same campaign into the same DIR computes only the runs
still missing (a different scenario, --runs, seed, engine or software there: exit 2; --fresh
starts over). Its runs.csv is then byte-identical to an uninterrupted campaign's.

--scheduler tcp://HOST:PORT: the runs go to that existing dask.distributed cluster (as `sweep`
does; batch.executor.connect), in-process runs or, with --graph, graph runs, each graph run in
a fresh process on its worker (campaign/isolated.py: the graph needs a main thread).

--graph: each run goes through the full ROS 2 graph (graph.runner.run_campaign_case, a
RunSpec -> campaign.RunObservation function imported only then, so the default in-process
engine never imports ROS). Each graph picks its own ROS domain, so --jobs > 1 works. A graph
starts once per job, not once per run: between runs every node, a team's external flight
software included (docs/fsw_interface.md, "Many runs in one graph"), is reset to the next run's
spec, and each run still gets its own bag (graph/orchestrator.py, GraphSession). After a faulted
run the job starts a fresh graph. --no-graph-reuse starts a fresh graph for every run (for a
team's node that cannot reset). On a --scheduler cluster, each worker thread keeps one helper
process with its graph (campaign/isolated.py, MainThread(persistent=True)).

--rerun OUT.rrd: also a Rerun recording of the campaign (every run's alpha against Mach, failed
runs apart, the pass/fail histograms; visualization/campaign_view.py). The in-process engine
then keeps each run's history (campaign.engine.simulate(history=True)); --graph runs bring theirs
in RunObservation.history (graph.runner.history_of).
"""

from __future__ import annotations

import functools
import sys

from ..errors import ConfigurationError
from .args import (
    add_run_settings,
    add_scenario_options,
    add_scheduler_options,
    finite_float,
    positive_int,
    run_settings,
    scenario_overrides,
)


def add_commands(subparsers) -> None:
    """Add `campaign` to siad-sim's sub-parsers (parser_class OneLineParser)."""
    campaign = subparsers.add_parser(
        "campaign", help="Monte Carlo campaign of a scenario over seeds and dispersions"
    )
    campaign.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file (scenarios/README.md)")
    campaign.add_argument(
        "--runs",
        type=positive_int("a number of runs"),
        default=100,
        metavar="N",
        help="number of runs (default 100)",
    )
    campaign.add_argument(
        "--jobs",
        type=positive_int("a number of processes", allow_zero=True),
        default=1,
        metavar="J",
        help="worker processes (default 1; 0 = one per CPU)",
    )
    campaign.add_argument(
        "--graph",
        action="store_true",
        help="run each case through the full ROS 2 graph instead of in-process",
    )
    campaign.add_argument(
        "--no-graph-reuse",
        action="store_true",
        help="with --graph: start a fresh graph for every run (default: one graph per job, reset "
        "between runs)",
    )
    campaign.add_argument(
        "--out", default=None, metavar="DIR", help="report folder (default campaigns/<scenario name>)"
    )
    campaign.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    campaign.add_argument(
        "--rerun",
        metavar="OUT.rrd",
        default=None,
        help="also write a Rerun recording: every run's alpha against Mach (failed runs in red), "
        "the pass/fail histograms and the summary",
    )
    campaign.add_argument(
        "--require-pass-rate",
        type=finite_float(0.0, 1.0, "a pass rate"),
        default=1.0,
        metavar="P",
        help="exit 1 when fewer than this fraction of the runs pass (default 1.0: all must pass)",
    )
    add_scheduler_options(campaign, "the campaign")
    campaign.add_argument(
        "--fresh",
        action="store_true",
        help="start over: forget the runs an interrupted campaign journaled in --out",
    )
    add_scenario_options(campaign)
    add_run_settings(campaign)
    campaign.set_defaults(handler=cmd_campaign)


def cmd_campaign(args) -> int:
    from ..campaign import load_scenario, run_campaign, write_report
    from ..campaign.engine import default_jobs, simulate
    from ..campaign.report import default_out_dir, write_rerun
    from ..progress import ProgressBar
    from ..visualization.replay import check_rrd_output

    if args.rerun is not None:
        check_rrd_output(args.rerun, "--rerun")
    overrides = scenario_overrides(args)
    scenario = load_scenario(args.scenario, overrides)
    if scenario.requirements is None:
        raise ConfigurationError(
            f"requirements: missing in {args.scenario}; a campaign needs a "
            "requirements section (inline or a file name)"
        )
    if args.graph:  # the graph needs rclpy, whose libraries must be on LD_LIBRARY_PATH at start
        from ..graph.rosenv import ensure_ros_environment

        ensure_ros_environment(sys.argv[1:])
    settings = run_settings(args)
    if args.graph:
        from ..graph.runner import run_campaign_case

        reuse = not args.no_graph_reuse
        runner, engine = (
            functools.partial(run_campaign_case, settings=settings, reuse_graph=reuse),
            "ros-graph",
        )
        if args.scheduler is not None:  # a dask worker's task thread may not install signal handlers
            from ..campaign.isolated import MainThread

            runner = MainThread(runner, ros=True, persistent=reuse)  # one graph per worker thread
    else:
        runner, engine = (
            functools.partial(simulate, settings=settings, history=bool(args.rerun)),
            "in-process",
        )
    jobs = default_jobs() if args.jobs == 0 else args.jobs
    out = args.out or default_out_dir(args.scenario)
    progress = None if args.no_progress else ProgressBar(args.runs, f"campaign {scenario.name}")
    try:
        result = run_campaign(
            scenario,
            args.runs,
            jobs,
            runner=runner,
            engine=engine,
            progress=progress,
            out=out,
            fresh=args.fresh,
            scheduler=args.scheduler,
            connect_timeout=args.connect_timeout,
            journal_histories=bool(args.rerun),
        )
    finally:
        if args.graph:  # the graph of a one-job campaign lives in this process
            from ..graph.runner import close_sessions

            close_sessions()
    result.overrides = overrides
    sys.stderr.write(
        f"siad-sim campaign: {result.computed_runs} run(s) computed, {result.resumed} resumed"
        f"{' from ' + out if result.resumed else ''} [{engine} engine, {result.where}, "
        f"{result.jobs} worker(s), {result.wall_time_s:.1f} s]\n"
    )
    write_report(result, out, args.require_pass_rate)
    print(f"{result.summary_line(args.require_pass_rate)}; report in {out}")
    if args.rerun is not None:
        written = write_rerun(result, args.rerun)
        print(
            f"  Rerun recording {args.rerun}: {written.drawn} of {written.runs} runs drawn "
            f"({written.failed} failed), {written.size_bytes or 0} bytes in {written.write_time_s:.1f} s"
        )
    return 0 if result.meets(args.require_pass_rate) else 1

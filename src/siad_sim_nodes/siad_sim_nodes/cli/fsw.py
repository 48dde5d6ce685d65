"""`siad-sim fsw check SPEC_OR_COMMAND [SCENARIO.yaml]`: the conformance battery (fsw/check.py)."""

from __future__ import annotations

import json
import sys

from ..errors import UsageError
from .args import add_run_settings, run_settings


def add_commands(sub) -> None:
    from .args import OneLineParser

    fsw = sub.add_parser(
        "fsw", help="the flight-software socket: check a team's software against the contract"
    )
    actions = fsw.add_subparsers(dest="fsw_command_name", metavar="ACTION", parser_class=OneLineParser)
    actions.required = True
    check = actions.add_parser(
        "check", help="fly a short battery and report, clause by clause of docs/fsw_interface.md, what held"
    )
    check.add_argument(
        "software",
        metavar="SPEC_OR_COMMAND",
        help="a plug-in (PATH.py:Class, module:Class, builtin) or the command of a ROS 2 node",
    )
    check.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO.yaml",
        help="the base scenario (default: scenarios/nominal_iso_noise.yaml's sensors on the nominal mission)",
    )
    check.add_argument("--node", default=None, metavar="NAME", help="the ROS node name of a command's node")
    check.add_argument(
        "--engine",
        choices=("graph", "in-process"),
        default="graph",
        help="the ROS graph (default; required for a node) or the in-process engine (plug-ins)",
    )
    check.add_argument(
        "--only",
        default=None,
        metavar="CASE,...",
        help="a subset of the battery: nominal, dropout, frozen_alpha, mach_bias_step, late_start",
    )
    check.add_argument("--json", action="store_true", help="print the verdict as one JSON object")
    check.add_argument("--out", default=None, metavar="DIR", help="keep the battery's runs in DIR (graph)")
    add_run_settings(check)
    check.set_defaults(handler=cmd_fsw_check)


def looks_like_plugin(text: str) -> bool:
    """`PATH.py:Class`, `module:Class` or `builtin` (no spaces); anything else is a command."""
    if text == "builtin":
        return True
    target, sep, name = text.rpartition(":")
    return bool(sep) and " " not in text and name.isidentifier() and bool(target)


def cmd_fsw_check(args) -> int:
    import os
    from pathlib import Path

    from ..config.scenario import load_run_spec
    from ..fsw.check import check
    from ..fsw.loader import fingerprint

    if looks_like_plugin(args.software):
        spec_text = args.software
        target, _, name = spec_text.rpartition(":")
        if target.endswith(".py") and not os.path.isabs(target):
            spec_text = f"{os.path.abspath(target)}:{name}"
        override = ("deploy_logic.plugin", spec_text)
    else:
        if args.engine != "graph":
            raise UsageError("--engine in-process: accepted only for a plug-in; a node runs in the graph")
        external = {"command": args.software, "cwd": os.getcwd()}
        if args.node:
            external["node"] = args.node
        override = ("deploy_logic.external", external)
    scenario = args.scenario or str(
        Path(__file__).resolve().parents[4] / "scenarios" / "nominal_iso_noise.yaml"
    )
    base = load_run_spec(scenario, [override])
    if args.engine == "graph":
        from ..graph.rosenv import ensure_ros_environment

        ensure_ros_environment(sys.argv[1:])
    only = [s.strip() for s in args.only.split(",")] if args.only else None
    verdict, _ = check(base, args.engine, only, run_settings(args), Path(args.out) if args.out else None)
    what = base.fsw.describe()
    digest = fingerprint(base.fsw.plugin, base.fsw.command)
    if args.json:
        print(
            json.dumps(
                {
                    "software": what,
                    "sha256": digest,
                    "engine": args.engine,
                    "held": verdict.held,
                    "failed": [{"case": c, "clause": k} for c, k in verdict.failed],
                    "rows": [dict(zip(("case", "clause", "result", "detail"), r)) for r in verdict.rows],
                }
            )
        )
    else:
        print(f"siad-sim fsw check: {what} (sha256 {digest[:12] or '-'}), {args.engine} engine")
        print_matrix(verdict)
    return 0 if verdict.held else 1


def print_matrix(verdict) -> None:
    """Clauses down, battery cases across; then each case's behaviour and each failure's detail."""
    cases = list(dict.fromkeys(case for case, *_ in verdict.rows))
    clauses = list(dict.fromkeys(clause for _, clause, result, _ in verdict.rows if result != "info"))
    cell = {(case, clause): result for case, clause, result, _ in verdict.rows}
    width = max(len(c) for c in clauses) + 2
    print("  " + " " * width + " ".join(f"{c[:14]:>14}" for c in cases))
    for clause in clauses:
        marks = [{"held": "ok", "FAILED": "FAILED"}.get(cell.get((case, clause), ""), "-") for case in cases]
        print(f"  {clause:<{width}}" + " ".join(f"{m:>14}" for m in marks))
    for case, _clause, result, detail in verdict.rows:
        if result == "info":
            print(f"  {case}: {detail}")
    shown = set()
    for case, _clause, result, detail in verdict.rows:
        if result == "FAILED" and (case, detail) not in shown:
            shown.add((case, detail))
            failed = [c for k, c, r, d in verdict.rows if k == case and r == "FAILED" and d == detail]
            print(f"  FAILED in {case} ({'; '.join(failed)}): {detail}")
    print(
        "  every clause of the contract held"
        if verdict.held
        else f"  verdict: {len(verdict.failed)} clause(s) failed"
    )

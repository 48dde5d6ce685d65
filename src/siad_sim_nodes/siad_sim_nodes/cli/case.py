"""`siad-sim case`, `validate cauchy-euler` and `paper`: the reference integrators' commands."""

from __future__ import annotations

import json
import sys
import time

from .args import SIAD_CHOICES, OneLineParser, add_damping_options, damping_from, finite_float, positive_float


def cmd_case(args) -> int:
    from ..core import CaseConfig, run_case

    config = CaseConfig(
        siad=SIAD_CHOICES[args.siad], damping=damping_from(args), static_model=args.static_model
    )
    started = time.perf_counter()
    result = run_case(config)
    wall = time.perf_counter() - started
    summary = result.summary()
    summary["wall_time_s"] = wall
    if args.json:
        print(json.dumps(summary))
        return 0
    limit = summary["alpha_limit_deg"]
    print(f"siad-sim case: SIAD {summary['siad']}, damping {describe_damping(config.damping)}")
    if summary["deploy_time_s"] is not None:
        print(
            f"  SIAD deployed      t = {summary['deploy_time_s']:.2f} s at Mach {summary['deploy_mach']:.3f}"
        )
    if summary["mach_alpha_10"] is None:
        print(f"  |alpha| > {limit:g} deg   never (max |alpha| = {summary['max_abs_alpha_deg']:.2f} deg)")
    else:
        print(
            f"  |alpha| > {limit:g} deg   first at Mach {summary['mach_alpha_10']:.3f} "
            f"(t = {summary['time_alpha_10_s']:.2f} s)  <- M_alpha=10"
        )
    if summary["mach_alpha_10_envelope"] is not None:
        print(
            f"  envelope > {limit:g} deg  first at Mach {summary['mach_alpha_10_envelope']:.3f} "
            f"(t = {summary['time_alpha_10_envelope_s']:.2f} s)  <- M_alpha=10 by the envelope"
        )
    for line in range_warnings(summary["model_ranges"]):
        print(line)
    print(
        f"  run ended          t = {summary['time_final_s']:.2f} s at Mach {summary['mach_final']:.3f} "
        f"({summary['end_reason']})"
    )
    print(f"  wall time          {wall:.3f} s")
    return 0


def range_warnings(ranges) -> list[str]:
    """One line per model range the run left (validity.py): what, when, how far."""
    lines = []
    for r in ranges:
        if r["exceeded"]:
            lines.append(
                f"  WARNING: |alpha| left the {r['name']} range (|alpha| <= {r['limit_deg']:g} deg) "
                f"first at t = {r['first_time_s']:.2f} s, Mach {r['first_mach']:.3f}; "
                f"max {r['max_abs_alpha_deg']:.1f} deg -- beyond it {r['beyond']}"
            )
    return lines


def describe_damping(d) -> str:
    if d.is_nominal:
        return "nominal MSL"
    parts = []
    if d.cmq_max is not None:
        parts.append(f"cap {d.cmq_max:g}")
    if d.scale != 1.0:
        parts.append(f"lambda {d.scale:g}")
    if d.delta_mach:
        parts.append(f"dMach {d.delta_mach:g}")
    if d.delta_alpha_deg:
        parts.append(f"dalpha {d.delta_alpha_deg:g} deg")
    return ", ".join(parts)


# --- validate ---------------------------------------------------------------------------------


def cmd_validate(args) -> int:
    from ..core.validation import BallisticRangeProblem, solve_numerically

    problem = BallisticRangeProblem(
        mass=args.mass,
        iyy=args.iyy,
        diameter=args.diameter,
        density=args.density,
        ca=args.ca,
        cm_alpha=args.cma,
        cmq=args.cmq,
        v0=args.v0,
        v1=args.v1,
        alpha0_deg=args.alpha0_deg,
    )
    result = solve_numerically(problem)
    summary = result.summary()
    passed = summary["max_abs_error_deg"] <= args.tolerance
    summary.update(
        {
            "mu": problem.mu,
            "nu": problem.nu,
            "nu_paper_eq14": problem.nu_paper,
            "tolerance_deg": args.tolerance,
            "passed": passed,
        }
    )
    if args.json:
        print(json.dumps(summary))
    else:
        print("siad-sim validate cauchy-euler: Euler trajectory + RK45 pitch vs Eq. (12)")
        print(
            f"  mu = {problem.mu:.6g}, nu = sqrt(b0 - mu^2) = {problem.nu:.6g} "
            f"(paper Eq. 14 without mu^2: {problem.nu_paper:.6g})"
        )
        print(f"  {summary['cycles']:.2f} cycles, {summary['samples']} samples, dt = {summary['dt_s']:.3g} s")
        print(f"  max |alpha_numeric - alpha_analytic| = {summary['max_abs_error_deg']:.3g} deg")
        verdict = "within" if passed else "EXCEEDS"
        print(f"  {verdict} the tolerance of {args.tolerance:g} deg")
    if not passed:
        sys.stderr.write(
            f"siad-sim validate cauchy-euler: max error {summary['max_abs_error_deg']:.3g} deg exceeds "
            f"--tolerance {args.tolerance:g} deg\n"
        )
        return 1
    return 0


# --- paper ----------------------------------------------------------------------------------------


def cmd_paper(args) -> int:
    from ..paper.figures import regenerate
    from ..progress import ProgressBar

    progress = ProgressBar(0, "paper", unit="cases") if sys.stderr.isatty() else None
    outputs = regenerate(args.out, progress=progress)
    for path in outputs:
        print(path)
    return 0


def add_commands(sub) -> None:
    """Add `case`, `validate` and `paper` to the sub-parsers of `siad-sim`."""
    case = sub.add_parser("case", help="run one case with the reference (core) integrators")
    case.add_argument(
        "--siad",
        choices=list(SIAD_CHOICES),
        default="iso",
        help="isotensoid (iso, default), tension cone (tc) or aeroshell only (none)",
    )
    add_damping_options(case)
    case.add_argument(
        "--static-model",
        choices=["linear", "newtonian"],
        default="linear",
        help="static moment: linear (the paper's Eq. 4, default) or newtonian (modified-Newtonian "
        "C_m(alpha) and C_L(alpha) to large angles)",
    )
    case.add_argument("--json", action="store_true", help="print one JSON object")
    case.set_defaults(handler=cmd_case)

    validate = sub.add_parser("validate", help="validate the integrators against analytic solutions")
    vsub = validate.add_subparsers(dest="problem", metavar="PROBLEM", parser_class=OneLineParser)
    vsub.required = True
    ce = vsub.add_parser("cauchy-euler", help="Schoenenberger's ballistic-range solution, Eqs. 10-14")
    ce.add_argument("--mass", type=positive_float("a mass in kg"), required=True, metavar="KG")
    ce.add_argument("--iyy", type=positive_float("an inertia in kg m^2"), required=True, metavar="KGM2")
    ce.add_argument("--diameter", type=positive_float("a diameter in m"), required=True, metavar="M")
    ce.add_argument("--density", type=positive_float("a density in kg/m^3"), required=True, metavar="KGM3")
    ce.add_argument("--ca", type=positive_float("an axial force coefficient"), required=True, metavar="X")
    ce.add_argument(
        "--cma",
        type=finite_float(-100.0, -1e-9, "a negative number (per rad)"),
        required=True,
        metavar="PER_RAD",
    )
    ce.add_argument("--cmq", type=finite_float(-100.0, 100.0), required=True, metavar="X")
    ce.add_argument("--v0", type=positive_float("a speed in m/s"), required=True, metavar="MPS")
    ce.add_argument("--v1", type=positive_float("a speed in m/s"), required=True, metavar="MPS")
    ce.add_argument(
        "--alpha0-deg", type=finite_float(-20.0, 20.0, "an angle in deg"), required=True, metavar="DEG"
    )
    ce.add_argument(
        "--tolerance",
        type=positive_float("an angle in deg"),
        default=0.01,
        metavar="DEG",
        help="largest accepted |alpha_numeric - alpha_analytic| (default 0.01 deg); exit 1 beyond it",
    )
    ce.add_argument("--json", action="store_true", help="print one JSON object")
    ce.set_defaults(handler=cmd_validate)

    paper = sub.add_parser("paper", help="regenerate the paper's figures and results table")
    paper.add_argument("--out", default="paper", metavar="DIR", help="output folder (default ./paper)")
    paper.set_defaults(handler=cmd_paper)

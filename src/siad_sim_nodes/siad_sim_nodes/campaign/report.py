"""Campaign report: per-run CSV, a Markdown summary, a JSON summary and PNG plots.

Every number in the Markdown and JSON summaries is computed from the rows
exactly as they are written to runs.csv (floats are written with repr, so a
reader of the CSV gets the same values back), which is what makes the
report checkable against the CSV.

Files in the output folder:
    runs.csv                 one row per run (engine.RESULT_COLUMNS + disp.<path> columns)
    summary.json             the summary's numbers
    report.md                the summary for humans, with the plots
    chute_mach_hist.png      histogram of the true Mach at the parachute command
    chute_alpha_hist.png     histogram of |alpha_true| at the parachute command
    chute_mach_vs_alpha.png  scatter of one against the other (pass / fail coloured)
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections import Counter
from pathlib import Path

from ..errors import ConfigurationError
from .engine import RESULT_COLUMNS, CampaignResult

PLOTS = {
    "mach_hist": "chute_mach_hist.png",
    "alpha_hist": "chute_alpha_hist.png",
    "scatter": "chute_mach_vs_alpha.png",
}
STAT_COLUMNS = (
    "chute_true_mach",
    "chute_true_alpha_deg",
    "chute_true_envelope_deg",
    "siad_true_mach",
    "chute_time_s",
    "siad_time_s",
)


def columns_of(rows) -> list[str]:
    extra = sorted({k for r in rows for k in r if k not in RESULT_COLUMNS})
    return RESULT_COLUMNS + extra


def cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def to_csv(rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    columns = columns_of(rows)
    writer.writerow(columns)
    for row in rows:
        writer.writerow([cell(row.get(c)) for c in columns])
    return buffer.getvalue()


def read_csv(path) -> list[dict]:
    """runs.csv back as rows with the types evaluate() produced (for checks and tests)."""
    text_columns = {
        "failures",
        "siad_trigger",
        "chute_trigger",
        "chute_reason",
        "final_state",
        "state_history",
        "faults",
        "end_reason",
    }
    rows = []
    with open(path, newline="") as handle:
        for raw in csv.DictReader(handle):
            row = {}
            for key, value in raw.items():
                if key in text_columns:
                    row[key] = value
                elif key == "passed":
                    row[key] = value == "true"
                elif key in ("run", "sensor_seed"):
                    row[key] = int(value)
                else:
                    row[key] = None if value == "" else float(value)
            rows.append(row)
    return rows


def stats(values) -> dict:
    values = sorted(v for v in values if v is not None and math.isfinite(v))
    if not values:
        return {"count": 0, "min": None, "p05": None, "mean": None, "p50": None, "p95": None, "max": None}

    def quantile(q):
        pos = q * (len(values) - 1)
        i = int(math.floor(pos))
        j = min(i + 1, len(values) - 1)
        return values[i] + (pos - i) * (values[j] - values[i])

    return {
        "count": len(values),
        "min": values[0],
        "p05": quantile(0.05),
        "mean": math.fsum(values) / len(values),
        "p50": quantile(0.5),
        "p95": quantile(0.95),
        "max": values[-1],
    }


def summarize(rows, scenario=None, engine: str = "", jobs: int = 1, wall_time_s: float = math.nan) -> dict:
    runs = len(rows)
    passed = sum(1 for r in rows if r["passed"])
    failures = Counter(f for r in rows for f in r["failures"].split() if f)
    summary = {
        "scenario": scenario.name if scenario is not None else "",
        "engine": engine,
        "jobs": jobs,
        "runs": runs,
        "passed": passed,
        "failed": runs - passed,
        "success_rate": passed / runs if runs else None,
        "wall_time_s": wall_time_s,
        "runs_per_second": runs / wall_time_s if runs and wall_time_s > 0 else None,
        "failures_by_requirement": dict(sorted(failures.items())),
        "chute_triggers": dict(sorted(Counter(r["chute_trigger"] or "none" for r in rows).items())),
        "siad_triggers": dict(sorted(Counter(r["siad_trigger"] or "none" for r in rows).items())),
        "final_states": dict(sorted(Counter(r["final_state"] for r in rows).items())),
        "end_reasons": dict(sorted(Counter(r["end_reason"] for r in rows).items())),
        "stats": {c: stats(r.get(c) for r in rows) for c in STAT_COLUMNS},
        "failed_runs": [r["run"] for r in rows if not r["passed"]],
    }
    if scenario is not None and scenario.requirements is not None:
        summary["requirements"] = scenario.requirements.describe()
    return summary


def fmt(value, spec=".3f") -> str:
    return "-" if value is None else format(value, spec)


def to_markdown(summary: dict, scenario=None) -> str:
    s = summary
    lines = [f"# Campaign report: {s['scenario']}", ""]
    if scenario is not None and scenario.description:
        lines += [scenario.description.strip(), ""]
    rate = "-" if s["success_rate"] is None else f"{100.0 * s['success_rate']:.1f} %"
    lines += [
        f"**{s['passed']}/{s['runs']} runs passed ({rate})**",
        "",
        "| item | value |",
        "|---|---|",
        f"| runs | {s['runs']} |",
        f"| passed | {s['passed']} |",
        f"| failed | {s['failed']} |",
        f"| success rate | {rate} |",
        f"| engine | {s['engine']} |",
        f"| jobs | {s['jobs']} |",
        f"| wall time | {fmt(s['wall_time_s'], '.1f')} s |",
        f"| throughput | {fmt(s['runs_per_second'], '.2f')} runs/s |",
        "",
    ]
    if s.get("requirements"):
        lines += ["## Requirements", ""] + [f"- {r}" for r in s["requirements"]] + [""]
    lines += ["## Failures by requirement", "", "| requirement | failed runs |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in s["failures_by_requirement"].items()] or ["| (none) | 0 |"]
    lines += [
        "",
        "## Deployment statistics",
        "",
        "| quantity | count | min | p05 | mean | p50 | p95 | max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, st in s["stats"].items():
        lines.append(
            f"| {name} | {st['count']} | {fmt(st['min'])} | {fmt(st['p05'])} | "
            f"{fmt(st['mean'])} | {fmt(st['p50'])} | {fmt(st['p95'])} | {fmt(st['max'])} |"
        )
    for title, key in (
        ("Parachute triggers", "chute_triggers"),
        ("SIAD triggers", "siad_triggers"),
        ("Final states", "final_states"),
        ("End reasons", "end_reasons"),
    ):
        lines += ["", f"## {title}", "", "| value | runs |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in s[key].items()]
    failed = s["failed_runs"]
    lines += ["", "## Failed runs", ""]
    lines.append(
        ", ".join(str(i) for i in failed[:50]) + (" ..." if len(failed) > 50 else "") if failed else "none"
    )
    lines += [
        "",
        "## Plots",
        "",
        f"![true Mach at the parachute command]({PLOTS['mach_hist']})",
        "",
        f"![|alpha_true| at the parachute command]({PLOTS['alpha_hist']})",
        "",
        f"![Mach against |alpha| at the parachute command]({PLOTS['scatter']})",
        "",
        "Per-run results: [runs.csv](runs.csv).",
        "",
    ]
    return "\n".join(lines)


def write_plots(rows, out: Path, scenario=None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reqs = scenario.requirements if scenario is not None else None
    chute = [r for r in rows if r["chute_true_mach"] is not None]
    mach = [r["chute_true_mach"] for r in chute]
    alpha = [r["chute_true_alpha_deg"] for r in chute]
    name = scenario.name if scenario is not None else ""
    paths = []

    def finish(fig, ax, filename, xlabel, ylabel):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{name}: {len(chute)} of {len(rows)} runs commanded the parachute", fontsize=9)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = out / filename
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(mach, bins=max(5, min(40, len(mach) // 4 or 1)), color="tab:blue", edgecolor="white")
    if reqs is not None and reqs.chute_mach_min is not None:
        for x in (reqs.chute_mach_min, reqs.chute_mach_max):
            ax.axvline(x, color="tab:red", ls="--", lw=1)
    finish(fig, ax, PLOTS["mach_hist"], "true Mach at the parachute command", "runs")

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(alpha, bins=max(5, min(40, len(alpha) // 4 or 1)), color="tab:orange", edgecolor="white")
    if reqs is not None and reqs.chute_alpha_max_deg is not None:
        ax.axvline(reqs.chute_alpha_max_deg, color="tab:red", ls="--", lw=1)
    finish(fig, ax, PLOTS["alpha_hist"], "|alpha_true| at the parachute command, deg", "runs")

    fig, ax = plt.subplots(figsize=(6, 4.5))
    ok = [r for r in chute if r["passed"]]
    bad = [r for r in chute if not r["passed"]]
    ax.scatter(
        [r["chute_true_mach"] for r in ok],
        [r["chute_true_alpha_deg"] for r in ok],
        s=12,
        color="tab:green",
        label=f"pass ({len(ok)})",
    )
    ax.scatter(
        [r["chute_true_mach"] for r in bad],
        [r["chute_true_alpha_deg"] for r in bad],
        s=14,
        color="tab:red",
        marker="x",
        label=f"fail ({len(bad)})",
    )
    if reqs is not None and reqs.chute_alpha_max_deg is not None:
        ax.axhline(reqs.chute_alpha_max_deg, color="tab:red", ls="--", lw=1)
    if reqs is not None and reqs.chute_mach_min is not None:
        for x in (reqs.chute_mach_min, reqs.chute_mach_max):
            ax.axvline(x, color="tab:red", ls=":", lw=1)
    ax.legend(fontsize=8)
    finish(
        fig,
        ax,
        PLOTS["scatter"],
        "true Mach at the parachute command",
        "|alpha_true| at the parachute command, deg",
    )
    return paths


def write_report(result: CampaignResult, out) -> dict:
    """Write every report file into folder `out`; returns the summary."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigurationError(
            f"--out {out}: cannot write ({exc.strerror}); accepted is a writable folder"
        ) from None
    rows = result.rows
    # the summary is computed from the rows as read back from the CSV text, so it cannot drift
    csv_text = to_csv(rows)
    (out / "runs.csv").write_text(csv_text)
    rows_back = read_csv(out / "runs.csv")
    summary = summarize(rows_back, result.scenario, result.engine, result.jobs, result.wall_time_s)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "report.md").write_text(to_markdown(summary, result.scenario))
    write_plots(rows_back, out, result.scenario)
    return summary


def write_rerun(result: CampaignResult, path):
    """The campaign as a Rerun recording at path (visualization.campaign_view)."""
    from ..visualization.campaign_view import write_campaign_recording

    return write_campaign_recording(result, path)


def default_out_dir(scenario_path) -> str:
    return os.path.join("campaigns", Path(scenario_path).stem)

"""Campaign report: per-run CSV, a Markdown summary, a JSON summary and PNG plots.

Every number in the Markdown and JSON summaries is computed from the rows
exactly as they are written to runs.csv (floats are written with repr, so a
reader of the CSV gets the same values back), which is what makes the
report checkable against the CSV.

Files in the output folder:
    runs.csv                 one row per run (engine.RESULT_COLUMNS + disp.<path> columns)
    summary.json             the summary's numbers, the verdict and the provenance
    report.md                the summary for humans, with the plots
    chute_mach_hist.png      histogram of the true Mach at the parachute command
    chute_alpha_hist.png     histogram of the alpha measure the requirement judges at the
                             parachute command (|alpha_true|, or the envelope)
    chute_mach_vs_alpha.png  scatter of one against the other (pass / fail coloured)
    failed/run-NNNNN.yaml    for every failed run, the scenario that reproduces it exactly
                             (RunSpec.to_scenario(), plus the campaign's requirements)
    .runs.jsonl              the journal a killed campaign resumes from (campaign/journal.py)

What a reviewer signs (summary.json keys, and sections of report.md):
    verdict, required_pass_rate   pass rate >= --require-pass-rate (`campaign` exits 1 if not)
    pass_rate                     the estimate, the two-sided 95 % Wilson score interval and the
                                  one-sided 95 % Clopper-Pearson lower bound (confidence.py)
    requirements                  [{id, key, text, failed_runs}]
    software_under_test           the flight software and its sha256 fingerprint
    siad_sim_version              git describe, or the package version, and the sha256 of the
                                  package's Python source (provenance.py)
    inputs, data_tables           sha256 of the scenario file, the files it names, the resolved
                                  scenario and every data table the runs read
    failed_run_files              the reproducing scenario of every failed run
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections import Counter
from pathlib import Path

import yaml

from ..errors import ConfigurationError
from ..fileio import write_atomic
from .engine import RESULT_COLUMNS, CampaignResult

FAILED_DIR = "failed"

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


def summarize(
    rows,
    scenario=None,
    engine: str = "",
    jobs: int = 1,
    wall_time_s: float = math.nan,
    computed: int | None = None,
    where: str = "",
    required_pass_rate: float | None = None,
) -> dict:
    from .confidence import pass_rate_bounds

    runs = len(rows)
    passed = sum(1 for r in rows if r["passed"])
    computed = runs if computed is None else computed
    failures = Counter(f for r in rows for f in r["failures"].split() if f)
    summary = {
        "scenario": scenario.name if scenario is not None else "",
        "engine": engine,
        "where": where,
        "jobs": jobs,
        "runs": runs,
        "passed": passed,
        "failed": runs - passed,
        "success_rate": passed / runs if runs else None,
        "pass_rate": pass_rate_bounds(passed, runs),
        "required_pass_rate": required_pass_rate,
        "verdict": (
            None
            if required_pass_rate is None or not runs
            else ("pass" if passed / runs >= required_pass_rate else "fail")
        ),
        "computed_runs": computed,
        "resumed_runs": runs - computed,
        "wall_time_s": wall_time_s,
        "runs_per_second": computed / wall_time_s if computed and wall_time_s > 0 else None,
        "failures_by_requirement": dict(sorted(failures.items())),
        "chute_triggers": dict(sorted(Counter(r["chute_trigger"] or "none" for r in rows).items())),
        "siad_triggers": dict(sorted(Counter(r["siad_trigger"] or "none" for r in rows).items())),
        "final_states": dict(sorted(Counter(r["final_state"] for r in rows).items())),
        "end_reasons": dict(sorted(Counter(r["end_reason"] for r in rows).items())),
        "stats": {c: stats(r.get(c) for r in rows) for c in STAT_COLUMNS},
        "failed_runs": [r["run"] for r in rows if not r["passed"]],
    }
    if scenario is not None and scenario.requirements is not None:
        summary["requirements"] = [
            {**item, "failed_runs": failures.get(item["key"], 0)} for item in scenario.requirements.items()
        ]
    return summary


def failed_run_file(index: int) -> str:
    """The reproducing scenario of failed run INDEX, relative to the report folder."""
    return f"{FAILED_DIR}/run-{index:05d}.yaml"


def _plain(value):
    """VALUE with tuples as lists, for yaml.safe_dump (floats stay floats: repr round-trips)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def reproducing_scenario(spec, row: dict, requirements, scenario_name: str, digest: str | None) -> str:
    """The YAML of failed-run file: RunSpec.to_scenario() plus the requirements, with a header."""
    data = _plain(spec.to_scenario())
    if requirements is not None:
        data["requirements"] = requirements.to_dict()
    ids = [
        requirements.id_of(f) if requirements is not None and f != "error" else f
        for f in row["failures"].split()
    ]
    header = [
        f"# Run {spec.index} of campaign {scenario_name}, which failed: {', '.join(ids) or '-'}",
        f"# ({row['failures']}; end: {row['end_reason']}; resolved scenario sha256 {digest or '-'}).",
        "# Everything resolved, no dispersions left; `seed` is the run's sensor seed.",
        "# Reproduce it: `siad-sim run THIS_FILE` (the ROS graph), or in-process",
        "#   simulate(load_scenario(THIS_FILE).nominal())  (siad_sim_nodes.campaign)",
    ]
    return "\n".join(header) + "\n" + yaml.safe_dump(data, sort_keys=False)


def write_failed_runs(result: CampaignResult, rows, out: Path, digest: str | None) -> list[str]:
    """failed/run-NNNNN.yaml for every failed run (stale files of the folder removed)."""
    folder = out / FAILED_DIR
    failed = [r for r in rows if not r["passed"]]
    wanted = {failed_run_file(r["run"]) for r in failed}
    if folder.is_dir():
        for stale in folder.glob("run-*.yaml"):
            if f"{FAILED_DIR}/{stale.name}" not in wanted:
                stale.unlink()
    if not failed:
        return []
    folder.mkdir(exist_ok=True)
    written = []
    for row in failed:
        spec = result.scenario.run(row["run"])
        name = failed_run_file(row["run"])
        text = reproducing_scenario(spec, row, result.scenario.requirements, result.scenario.name, digest)
        write_atomic(out / name, text)
        written.append(name)
    return written


def fmt(value, spec=".3f") -> str:
    return "-" if value is None else format(value, spec)


def cell_md(text: str) -> str:
    """TEXT for a Markdown table cell (a `|` would end the cell)."""
    return str(text).replace("|", "\\|")


def pct(value, spec=".1f") -> str:
    return "-" if value is None else f"{100.0 * value:{spec}} %"


def to_markdown(summary: dict, scenario=None) -> str:
    s = summary
    lines = [f"# Campaign report: {s['scenario']}", ""]
    if scenario is not None and scenario.description:
        lines += [scenario.description.strip(), ""]
    rate = "-" if s["success_rate"] is None else f"{100.0 * s['success_rate']:.1f} %"
    lines += [f"**{s['passed']}/{s['runs']} runs passed ({rate})**", ""]
    if s.get("verdict"):
        relation = ">=" if s["verdict"] == "pass" else "<"
        lines += [
            f"**Verdict: {s['verdict'].upper()}** -- pass rate {s['passed']}/{s['runs']} {relation} "
            f"the required {100.0 * s['required_pass_rate']:g} % (`--require-pass-rate "
            f"{s['required_pass_rate']:g}`; `siad-sim campaign` exits {0 if s['verdict'] == 'pass' else 1})",
            "",
        ]
    bounds = s.get("pass_rate") or {}
    wilson = bounds.get("wilson_95") or {}
    lower = bounds.get("clopper_pearson_95_lower") or {}
    lines += [
        "| item | value |",
        "|---|---|",
        f"| runs | {s['runs']} |",
        f"| passed | {s['passed']} |",
        f"| failed | {s['failed']} |",
        f"| success rate | {rate} |",
        f"| {wilson.get('method', 'Wilson score interval')} | "
        f"[{pct(wilson.get('low'), '.2f')}, {pct(wilson.get('high'), '.2f')}] |",
        f"| {lower.get('method', 'Clopper-Pearson lower bound')} | {pct(lower.get('low'), '.2f')} |",
        f"| engine | {s['engine']} |",
        f"| where | {s.get('where') or '-'} |",
        f"| jobs | {s['jobs']} |",
        f"| runs computed / resumed | {s.get('computed_runs', s['runs'])} / {s.get('resumed_runs', 0)} |",
        f"| wall time | {fmt(s['wall_time_s'], '.1f')} s |",
        f"| throughput | {fmt(s['runs_per_second'], '.2f')} runs/s |",
        "",
    ]
    software = s.get("software_under_test")
    if software:
        version = s["siad_sim_version"]
        lines += [
            "## Software under test",
            "",
            "| item | value |",
            "|---|---|",
            f"| flight software | {software['description']} |",
            f"| kind | {software['kind']} |",
        ]
        if software.get("plugin") and software["kind"] != "builtin":
            lines.append(f"| plug-in | `{software['plugin']}` |")
        if software.get("command"):
            lines.append(f"| command | `{' '.join(software['command'])}` |")
        if software.get("node"):
            lines.append(f"| node | {software['node']} |")
        lines += [
            f"| fingerprint (sha256) | `{software['fingerprint_sha256'] or '-'}` |",
            f"| siad-sim | {version['git_describe'] or version['version']} "
            f"({version['source']}; dirty: {str(version['dirty']).lower()}) |",
            f"| siad-sim source (sha256 of its .py files) | `{version.get('source_sha256') or '-'}` |",
            "",
            "## Inputs (sha256)",
            "",
            "| input | path | sha256 |",
            "|---|---|---|",
        ]
        inputs = s["inputs"]
        for item in inputs["files"]:
            lines.append(f"| {item['role']} file | `{item['path']}` | `{item['sha256'] or '-'}` |")
        for table in s["data_tables"]:
            lines.append(f"| data table {table['name']} | `{table['path']}` | `{table['sha256'] or '-'}` |")
        lines.append(
            "| resolved scenario | (values, dispersions, requirements) | "
            f"`{inputs['resolved_scenario_sha256']}` |"
        )
        if inputs["overrides"]:
            lines += ["", "Overrides: " + ", ".join(f"`{o}`" for o in inputs["overrides"])]
        lines.append("")
    if s.get("requirements"):
        lines += ["## Requirements", "", "| ID | requirement | failed runs |", "|---|---|---|"]
        lines += [f"| {r['id']} | {cell_md(r['text'])} | {r['failed_runs']} |" for r in s["requirements"]]
        lines.append("")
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
    if failed:
        files = s.get("failed_run_files") or []
        shown = [f"[{i}]({name})" for i, name in zip(failed, files)] if len(files) == len(failed) else failed
        lines.append(", ".join(str(x) for x in shown[:50]) + (" ..." if len(failed) > 50 else ""))
        if files:
            lines += [
                "",
                f"Each failed run's scenario is in `{FAILED_DIR}/run-NNNNN.yaml`: `siad-sim run` on it "
                "reproduces the run (the same commands at the same steps).",
            ]
    else:
        lines.append("none")
    alpha = alpha_measure(scenario)
    lines += [
        "",
        "## Plots",
        "",
        f"![true Mach at the parachute command]({PLOTS['mach_hist']})",
        "",
        f"![{alpha[1]} at the parachute command]({PLOTS['alpha_hist']})",
        "",
        f"![Mach against {alpha[1]} at the parachute command]({PLOTS['scatter']})",
        "",
        "Per-run results: [runs.csv](runs.csv).",
        "",
    ]
    return "\n".join(lines)


def alpha_measure(scenario) -> tuple[str, str]:
    """(runs.csv column, label) of the alpha the requirement judges (|alpha_true| by default)."""
    reqs = scenario.requirements if scenario is not None else None
    if reqs is not None and reqs.chute_alpha_measure == "envelope":
        return reqs.alpha_column, "the alpha envelope (true)"
    return "chute_true_alpha_deg", "|alpha_true|"


def write_plots(rows, out: Path, scenario=None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reqs = scenario.requirements if scenario is not None else None
    chute = [r for r in rows if r["chute_true_mach"] is not None]
    mach = [r["chute_true_mach"] for r in chute]
    column, label = alpha_measure(scenario)
    alpha = [r[column] for r in chute]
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
    finish(fig, ax, PLOTS["alpha_hist"], f"{label} at the parachute command, deg", "runs")

    fig, ax = plt.subplots(figsize=(6, 4.5))
    ok = [r for r in chute if r["passed"]]
    bad = [r for r in chute if not r["passed"]]
    ax.scatter(
        [r["chute_true_mach"] for r in ok],
        [r[column] for r in ok],
        s=12,
        color="tab:green",
        label=f"pass ({len(ok)})",
    )
    ax.scatter(
        [r["chute_true_mach"] for r in bad],
        [r[column] for r in bad],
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
        f"{label} at the parachute command, deg",
    )
    return paths


def write_report(result: CampaignResult, out, required_pass_rate: float | None = None) -> dict:
    """Write every report file into folder `out`; returns the summary.

    required_pass_rate: the pass rate `campaign --require-pass-rate` demands (the verdict)."""
    from .provenance import provenance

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
    write_atomic(out / "runs.csv", csv_text)
    rows_back = read_csv(out / "runs.csv")
    summary = summarize(
        rows_back,
        result.scenario,
        result.engine,
        result.jobs,
        result.wall_time_s,
        computed=result.computed_runs,
        where=result.where,
        required_pass_rate=required_pass_rate,
    )
    summary.update(provenance(result.scenario, result.overrides))
    digest = summary["inputs"]["resolved_scenario_sha256"]
    summary["failed_run_files"] = write_failed_runs(result, rows_back, out, digest)
    write_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    write_atomic(out / "report.md", to_markdown(summary, result.scenario))
    write_plots(rows_back, out, result.scenario)
    return summary


def write_rerun(result: CampaignResult, path):
    """The campaign as a Rerun recording at path (visualization.campaign_view)."""
    from ..visualization.campaign_view import write_campaign_recording

    return write_campaign_recording(result, path)


def default_out_dir(scenario_path) -> str:
    return os.path.join("campaigns", Path(scenario_path).stem)

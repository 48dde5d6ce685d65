"""The files of `siad-sim uq --out DIR`.

    cases.csv          every case: SIAD, kind, the input varied (oat), every input value,
                       both figures of merit, final Mach
    summary.json       percentiles (5/50/95, mean, std) of both figures of merit per SIAD,
                       nominal values, tornado rows, first-order Sobol indices, the
                       paper-versus-ours rows, timings, the spec (inputs with their bases)
    report.md          the same as tables
    tornado_<siad>.png the one-at-a-time swings of both figures of merit
    distribution.png   histograms of both figures of merit per SIAD, paper values marked

Outside the physics core (matplotlib, Agg backend).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from ..errors import UsageError
from . import analysis
from .run import UqRun
from .spec import INPUTS

PAPER = {"isotensoid": 2.37, "tension_cone": 2.15}
LABEL = {"isotensoid": "isotensoid", "tension_cone": "tension cone"}
FIGURE_LABEL = {"mach_alpha_10": "instantaneous alpha", "mach_alpha_10_envelope": "envelope"}


def summarize(run: UqRun) -> dict[str, Any]:
    spec = run.spec
    names = [u.name for u in spec.inputs]
    categorical = {u.name: u.categorical for u in spec.inputs}
    out: dict[str, Any] = {
        "cases_per_siad": spec.cases_per_siad,
        "seed": spec.seed,
        "table_variants": spec.table_variants,
        "spec": spec.source,
        "wall_time_s": run.wall_time_s,
        "workers": run.workers,
        "where": run.where,
        "inputs": [
            {"name": u.name, "distribution": u.distribution, **u.parameters, "basis": u.basis}
            for u in spec.inputs
        ],
        "siads": {},
        "paper_vs_ours": [],
    }
    for siad in spec.siads:
        samples = run.of(siad, "sample")
        nominal = run.of(siad, "nominal")[0]
        oat_cases = [c for c in run.of(siad) if c.kind.startswith("oat_")]
        entry: dict[str, Any] = {}
        for figure in analysis.FIGURES:
            stats = analysis.percentiles(samples, figure)
            entry[figure] = {
                "nominal": getattr(nominal, figure),
                "percentiles": stats,
                "tornado": analysis.oat(nominal, oat_cases, figure),
                "sobol_first_order": analysis.sobol_first_order(
                    samples, figure, names, categorical.__getitem__
                ),
            }
            out["paper_vs_ours"].append(
                {
                    "siad": siad,
                    "figure_of_merit": figure,
                    "paper": PAPER[siad],
                    "nominal": getattr(nominal, figure),
                    "p5": stats["p5"],
                    "p50": stats["p50"],
                    "p95": stats["p95"],
                    "paper_inside_5_95": analysis.inside(stats["p5"], stats["p95"], PAPER[siad]),
                }
            )
        out["siads"][siad] = entry
    return out


def write(run: UqRun, out_dir: str | Path) -> list[Path]:
    """Write the files of the module docstring; returns their paths."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(
            f"--out {out}: cannot create it ({exc.strerror}); accepted is a writable folder"
        ) from None
    summary = summarize(run)
    paths = [out / "cases.csv", out / "summary.json", out / "report.md"]
    names = [u.name for u in run.spec.inputs]
    with open(paths[0], "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["siad", "kind", "varied", *names, *analysis.FIGURES, "mach_final"])
        for c in run.cases:
            writer.writerow(
                [c.siad, c.kind, c.varied]
                + [c.values.get(n, INPUTS[n][0]) for n in names]
                + ["" if getattr(c, f) is None else repr(getattr(c, f)) for f in analysis.FIGURES]
                + [repr(c.mach_final)]
            )
    paths[1].write_text(json.dumps(summary, indent=2, default=str) + "\n")
    paths[2].write_text(markdown(summary))
    paths += plots(run, summary, out)
    return paths


def _fmt(value, spec: str = ".3f") -> str:
    return "< 0.8" if value is None else format(value, spec)


def markdown(summary: dict[str, Any]) -> str:
    lines = [
        "# siad-sim uq: M_alpha=10 as a distribution",
        "",
        f"{summary['cases_per_siad']} Latin-hypercube cases per SIAD (seed {summary['seed']}, "
        f"{summary['table_variants']} C_mq table variants), inputs from `{summary['spec']}`; "
        f"{summary['wall_time_s']:.1f} s on {summary['workers']} worker(s) ({summary['where']}).",
        "",
        "## Paper against ours",
        "",
        "| SIAD | figure of merit | paper | ours, nominal | 5 % | 50 % | 95 % | paper inside 5-95 % |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in summary["paper_vs_ours"]:
        lines.append(
            f"| {LABEL[row['siad']]} | {FIGURE_LABEL[row['figure_of_merit']]} | {row['paper']:.2f} | "
            f"{_fmt(row['nominal'])} | {_fmt(row['p5'])} | {_fmt(row['p50'])} | {_fmt(row['p95'])} | "
            f"{'yes' if row['paper_inside_5_95'] else 'no'} |"
        )
    for siad, entry in summary["siads"].items():
        lines += ["", f"## {LABEL[siad]}", ""]
        for figure, data in entry.items():
            p = data["percentiles"]
            lines += [
                f"### M_alpha=10 by the {FIGURE_LABEL[figure]}",
                "",
                f"nominal {_fmt(data['nominal'])}; 5/50/95 % {_fmt(p['p5'])} / {_fmt(p['p50'])} / "
                f"{_fmt(p['p95'])}; mean {p['mean']:.3f}, std {p['std']:.3f}; "
                f"{p['never']} of {p['cases']} never reach 10 deg before Mach 0.8",
                "",
                "| input | low end | M at low | high end | M at high | swing | first-order Sobol |",
                "|---|---|---|---|---|---|---|",
            ]
            for row in data["tornado"]:
                (lo, y_lo), (hi, y_hi) = row["low"], row["high"]
                lines.append(
                    f"| {row['input']} | {lo} | {_fmt(y_lo)} | {hi} | {_fmt(y_hi)} | {row['swing']:.3f} | "
                    f"{data['sobol_first_order'][row['input']]:.3f} |"
                )
            lines.append("")
    lines += ["## Inputs", "", "| input | distribution | parameters | basis |", "|---|---|---|---|"]
    for u in summary["inputs"]:
        params = ", ".join(f"{k} {v}" for k, v in u.items() if k not in ("name", "distribution", "basis"))
        lines.append(f"| {u['name']} | {u['distribution']} | {params} | {u['basis']} |")
    return "\n".join(lines) + "\n"


def plots(run: UqRun, summary: dict[str, Any], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for siad, entry in summary["siads"].items():
        fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
        for ax, figure in zip(axes, analysis.FIGURES):
            data = entry[figure]
            rows = data["tornado"][::-1]
            base = data["nominal"] if data["nominal"] is not None else analysis.FLOOR
            for k, row in enumerate(rows):
                ys = [analysis.FLOOR if y is None else y for _, y in row["ends"]]
                ax.barh(k, max(ys) - min(ys), left=min(ys), color="#1f77b4", alpha=0.8)
                for (value, _), yy in zip(row["ends"], ys):
                    ax.annotate(f"{value}", (yy, k), fontsize=7, ha="center", va="bottom")
            ax.axvline(base, color="k", lw=1)
            ax.axvline(PAPER[siad], color="#d62728", lw=1, ls="--", label=f"paper {PAPER[siad]}")
            ax.set_yticks(range(len(rows)), [r["input"] for r in rows], fontsize=8)
            ax.set_xlabel(f"M_alpha=10 by the {FIGURE_LABEL[figure]}")
            ax.legend(loc="lower right", fontsize=8)
        fig.suptitle(f"{LABEL[siad]}: one-at-a-time sensitivities (nominal line black)")
        fig.tight_layout()
        path = out / f"tornado_{siad}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    fig, axes = plt.subplots(1, len(summary["siads"]), figsize=(6 * len(summary["siads"]), 4), squeeze=False)
    for ax, siad in zip(axes[0], summary["siads"]):
        for figure, color in zip(analysis.FIGURES, ("#1f77b4", "#ff7f0e")):
            ys = analysis.values(run.of(siad, "sample"), figure)
            ax.hist(ys, bins=40, alpha=0.55, color=color, label=FIGURE_LABEL[figure])
        ax.axvline(PAPER[siad], color="#d62728", ls="--", label=f"paper {PAPER[siad]}")
        ax.set_title(LABEL[siad])
        ax.set_xlabel("M_alpha=10")
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "distribution.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return paths + [path]

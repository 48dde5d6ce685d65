"""A sweep as one Rerun recording (`siad-sim sweep PARAMETER --values ... --rerun OUT.rrd`):
the paper's Figs. 10-13 as Rerun views.

    /sweep/mach_alpha_10/...              M_alpha=10 against the swept value, one line per SIAD
                                          (the left panel of the paper's figure); runs that never
                                          exceed the limit as grey points at their final Mach
    /sweep/<siad>/alpha_mach/series/<i>   alpha against Mach, one series per swept value (i in
                                          sweep order, coloured from dark blue to yellow by value),
                                          drawn until it first leaves the +-ALPHA_RANGE_FACTOR x limit
                                          band; a labelled point at its M_alpha=10
    /sweep/summary                        TextDocument: the values, their colours, M_alpha=10 per SIAD

The alpha histories come from the batch engine (`run_batch(configs, histories=True)`, the same
equations as the reference); M_alpha=10 from the sweep's own rows (whatever --engine made them).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .blueprint import _panels, plot2d_view
from .campaign_view import decimate
from .machplot import MACH_TITLE
from .plot2d import Axis, Plot2D, nice_step
from .sinks import RecordingSinks
from .trace import first_crossing

SWEEP = "/sweep"
MACH_ALPHA_10 = f"{SWEEP}/mach_alpha_10"
SUMMARY = f"{SWEEP}/summary"
ALPHA_RANGE_FACTOR = 1.5
BLOCK = 64  # cases per batch-engine call (bounds the memory the histories take)
SIAD_RGB = {"isotensoid": (31, 119, 180), "tension_cone": (214, 39, 40)}
SIAD_TITLE = {"isotensoid": "isotensoid", "tension_cone": "tension cone"}
PARAMETER_TITLE = {
    "cmq-max": ("C_mq,max", "Fig. 10: SIAD pitch damping capped"),
    "cmq-scale": ("lambda", "Fig. 11: SIAD pitch damping scaled (Eq. 16)"),
    "cmq-dmach": ("Delta Mach", "Fig. 12: instability onset shifted in Mach"),
    "cmq-dalpha": ("Delta alpha (deg)", "Fig. 13: instability shifted in alpha"),
}
# viridis at five anchors (matplotlib's), interpolated linearly
_VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], dtype=float)
PLOT_HEIGHT = 460.0


@dataclass
class SweepRecording:
    path: Path | None
    series: int  # alpha histories drawn
    points: int
    write_time_s: float
    size_bytes: int | None


def value_color(fraction: float) -> tuple[int, int, int]:
    """viridis colour at fraction in [0, 1]."""
    f = float(np.clip(fraction, 0.0, 1.0)) * (len(_VIRIDIS) - 1)
    i = min(int(f), len(_VIRIDIS) - 2)
    rgb = _VIRIDIS[i] + (f - i) * (_VIRIDIS[i + 1] - _VIRIDIS[i])
    return int(round(rgb[0])), int(round(rgb[1])), int(round(rgb[2]))


def series_entity(siad: str, index: int) -> str:
    return f"{SWEEP}/{siad}/alpha_mach/series/{index:03d}"


def write_sweep_recording(
    parameter: str,
    values,
    siads,
    rows,
    rrd_path=None,
    *,
    sinks=(),
    base=None,
    decimate_bin_s: float | None = 0.05,
    progress=None,
) -> SweepRecording:
    """Run the sweep's cases with histories (batch engine) and write the recording."""
    import rerun as rr

    from ..batch.cases import sweep_cases
    from ..batch.engine import run_batch
    from .replay import new_recording

    started = time.perf_counter()
    values = [float(v) for v in values]
    cases = sweep_cases(parameter, values, siads, base)
    limit = float(cases[0][2].alpha_limit_deg)
    symbol, figure = PARAMETER_TITLE[parameter]
    table = {(r["siad"], float(r["value"])): r for r in rows}
    lo_v, hi_v = min(values), max(values)
    span = hi_v - lo_v

    rec = new_recording(_sweep_id(parameter, values, siads))
    outputs = RecordingSinks(rec, rrd_path, sinks, default_blueprint=sweep_blueprint(parameter, siads))
    rr.send_recording_name(f"sweep {parameter}: {len(values)} values x {len(siads)} SIAD(s)", recording=rec)

    # the histories, block by block; each series is drawn once its block is done
    half = ALPHA_RANGE_FACTOR * limit
    plots = {}
    points = series = 0
    finals = []
    for start in range(0, len(cases), BLOCK):
        block = cases[start : start + BLOCK]
        results = run_batch([c for _, _, c in block], histories=True)
        for (siad, value, _config), result in zip(block, results):
            if siad not in plots:
                mach_lo = 0.5 * math.floor(min(float(result.mach[-1]), 2.0) / 0.5)
                plots[siad] = Plot2D(
                    f"{SWEEP}/{siad}/alpha_mach",
                    Axis(mach_lo, 6.0, 0.5, MACH_TITLE, reversed=True, decimals=1),
                    Axis(-half, half, nice_step(2 * half, 6), "alpha (deg)"),
                    height=PLOT_HEIGHT,
                )
                _frame(rec, plots[siad], limit)
            plot = plots[siad]
            index = values.index(value)
            color = value_color((value - lo_v) / span if span > 0 else 0.0)
            t, mach, alpha = result.time, result.mach, result.alpha_deg
            keep = decimate(t, alpha, decimate_bin_s) if decimate_bin_s else slice(None)
            strips = plot.strips(mach[keep], alpha[keep], stop_at_exit=True)
            entity = series_entity(siad, index)
            rec.log(
                entity, rr.LineStrips2D(strips, colors=[color], radii=rr.Radius.ui_points(0.8)), static=True
            )
            points += sum(len(s) for s in strips)
            series += 1
            row = table.get((siad, value))
            m10 = row["mach_alpha_10"] if row is not None else result.mach_alpha_limit
            _, m_cross = first_crossing(t, mach, alpha, limit)
            label = f"{symbol} = {value:g}: " + ("never" if m10 is None else f"{m10:.3f}")
            if m_cross is not None:
                y = limit * math.copysign(1.0, float(np.interp(result.time_alpha_limit or 0.0, t, alpha)))
                xy = plot.xy([m10 if m10 is not None else m_cross], [y])
            else:
                xy = plot.xy([float(mach[-1])], [0.0])
            rec.log(
                f"{entity}/m_alpha_10",
                rr.Points2D(
                    xy, colors=[color], radii=rr.Radius.ui_points(3.0), labels=[label], show_labels=False
                ),
                static=True,
            )
            finals.append((siad, value, float(mach[-1])))
        if progress:
            progress(min(start + BLOCK, len(cases)), len(cases))
    _log_mach_alpha_10(rec, parameter, values, siads, table, finals)
    rec.log(
        SUMMARY,
        rr.TextDocument(_summary(parameter, values, siads, table), media_type="text/markdown"),
        static=True,
    )
    outputs.finish(timeout_sec=120.0)
    rec.disconnect()
    size = Path(rrd_path).stat().st_size if rrd_path is not None and Path(rrd_path).exists() else None
    return SweepRecording(
        Path(rrd_path) if rrd_path is not None else None, series, points, time.perf_counter() - started, size
    )


def _sweep_id(parameter, values, siads) -> str:
    import hashlib
    import uuid

    text = f"{parameter}|{','.join(map(repr, values))}|{','.join(siads)}"
    return str(uuid.UUID(bytes=hashlib.sha256(text.encode()).digest()[:16]))


def _frame(rec, plot: Plot2D, limit: float) -> None:
    from .machplot import log_limit

    plot.log_frame(rec)
    log_limit(rec, plot, limit)


def _log_mach_alpha_10(rec, parameter, values, siads, table, finals) -> None:
    import rerun as rr

    symbol, _ = PARAMETER_TITLE[parameter]
    m_values = [r["mach_alpha_10"] for r in table.values() if r["mach_alpha_10"] is not None]
    m_values += [f for _, _, f in finals]
    lo_m = 0.5 * math.floor(min(m_values + [1.0]) / 0.5)
    hi_m = 0.5 * math.ceil(max(m_values + [2.5]) / 0.5)
    lo_v, hi_v = min(values), max(values)
    if hi_v <= lo_v:
        lo_v, hi_v = lo_v - 0.5, hi_v + 0.5
    plot = Plot2D(
        MACH_ALPHA_10,
        Axis(lo_v, hi_v, nice_step(hi_v - lo_v, 8), symbol),
        Axis(lo_m, hi_m, 0.5, "M_alpha=10", decimals=1),
        height=PLOT_HEIGHT,
    )
    plot.log_frame(rec)
    final = {(s, v): f for s, v, f in finals}
    for siad in siads:
        rgb = SIAD_RGB.get(siad, (127, 127, 127))
        xs = [v for v in values if table.get((siad, v)) and table[(siad, v)]["mach_alpha_10"] is not None]
        ys = [table[(siad, v)]["mach_alpha_10"] for v in xs]
        if xs:
            rec.log(
                f"{MACH_ALPHA_10}/{siad}",
                rr.LineStrips2D(
                    plot.strips(xs, ys),
                    colors=[rgb],
                    radii=rr.Radius.ui_points(1.0),
                    labels=[SIAD_TITLE.get(siad, siad)],
                    show_labels=True,
                ),
                static=True,
            )
            rec.log(
                f"{MACH_ALPHA_10}/{siad}/points",
                rr.Points2D(plot.xy(xs, ys), colors=[rgb], radii=rr.Radius.ui_points(3.0)),
                static=True,
            )
        never = [v for v in values if table.get((siad, v)) and table[(siad, v)]["mach_alpha_10"] is None]
        if never:
            rec.log(
                f"{MACH_ALPHA_10}/{siad}/never",
                rr.Points2D(
                    plot.xy(never, [final.get((siad, v), lo_m) for v in never]),
                    colors=[rgb],
                    radii=rr.Radius.ui_points(4.0),
                    labels=[f"{SIAD_TITLE.get(siad, siad)}: never above the limit (run ends)"]
                    + [""] * (len(never) - 1),
                    show_labels=True,
                ),
                static=True,
            )


def _summary(parameter, values, siads, table) -> str:
    symbol, figure = PARAMETER_TITLE[parameter]
    lo, hi = min(values), max(values)
    lines = [
        f"## {figure}",
        "",
        f"M_alpha=10 against {symbol}; below, alpha against Mach with one series per value, "
        f"coloured from dark blue ({symbol} = {lo:g}) to yellow ({symbol} = {hi:g}).",
        "",
        "Per SIAD: by instantaneous |alpha|, then by its envelope (the robust figure of merit).",
        "",
        "| "
        + symbol
        + " | "
        + " | ".join(f"{SIAD_TITLE.get(s, s)} | {SIAD_TITLE.get(s, s)} envelope" for s in siads)
        + " |",
        "|---|" + "---|---|" * len(siads),
    ]
    for v in values:
        cells = []
        for s in siads:
            row = table.get((s, v)) or {}
            for key in ("mach_alpha_10", "mach_alpha_10_envelope"):
                m = row.get(key)
                cells.append("never" if m is None else f"{m:.3f}")
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def sweep_blueprint(parameter: str, siads, *, collapse_panels: bool = False):
    import rerun.blueprint as rrb

    symbol, figure = PARAMETER_TITLE[parameter]
    top = rrb.Horizontal(
        plot2d_view(f"{figure}: M_alpha=10 against {symbol}", MACH_ALPHA_10, PLOT_HEIGHT),
        rrb.TextDocumentView(name="sweep summary", origin=SUMMARY),
        column_shares=[2.2, 1],
    )
    bottom = rrb.Horizontal(
        *[
            plot2d_view(
                f"alpha against Mach, {SIAD_TITLE.get(s, s)}: one series per {symbol}",
                f"{SWEEP}/{s}/alpha_mach",
                PLOT_HEIGHT,
            )
            for s in siads
        ]
    )
    return rrb.Blueprint(
        rrb.Vertical(top, bottom, row_shares=[1, 1.1]), *_panels(collapse_panels), auto_views=False
    )

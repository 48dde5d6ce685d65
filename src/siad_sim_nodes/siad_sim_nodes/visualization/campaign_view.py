"""A Monte Carlo campaign as one Rerun recording (`siad-sim campaign ... --rerun OUT.rrd`).

Entities (static unless said otherwise):

    /campaign/alpha_mach/...                   alpha against Mach of every run with a history
        passed, failed                         LineStrips2D: a strip per run (labelled run_NNNN),
                                               up to its parachute command: passed translucent
                                               blue, failed red on top
        chute                                  every run's parachute command (Mach, alpha), pass/fail
        requirements                           the parachute Mach window and the |alpha| limit
    /campaign/alpha/passed_band, passed_median alpha (deg) against sim_time: min/max and median over
                                               the passed runs, step by step (one series each)
    /campaign/alpha/failed/run_NNNN            alpha (deg) against sim_time of every failed run
    /campaign/chute_mach/passed|failed         BarChart: true Mach at the parachute command
    /campaign/chute_alpha/passed|failed        BarChart: |alpha_true| at the parachute command
    /campaign/summary                          TextDocument: counts, failures by requirement,
                                               the failed runs

Histories come from CampaignResult.histories (RunObservation.history: the in-process engine's
opt-in capture, or the graph engine's); runs without one are counted everywhere but drawn
nowhere, and the summary says how many.

Size: a history has one sample per step (100 Hz); DECIMATE_BIN_S keeps, per bin of that much
sim time, the first sample and the minimum and maximum of alpha, so the oscillation's peaks
survive (README numbers: size and write time of a 200-run campaign with and without it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .blueprint import plot2d_view, time_plot
from .machplot import alpha_mach_plot, log_limit
from .plot2d import label_row_y
from .sinks import RecordingSinks
from .trace import Marker, RunTrace, alpha_range_deg, trace_from_arrays

CAMPAIGN = "/campaign"
ALPHA_MACH = f"{CAMPAIGN}/alpha_mach"
ALPHA_TIME = f"{CAMPAIGN}/alpha"
PASSED_BAND = f"{ALPHA_TIME}/passed_band"
PASSED_MEDIAN = f"{ALPHA_TIME}/passed_median"
CHUTE_MACH = f"{CAMPAIGN}/chute_mach"
CHUTE_ALPHA = f"{CAMPAIGN}/chute_alpha"
SUMMARY = f"{CAMPAIGN}/summary"
PASSED_RGBA = (31, 119, 180, 110)
FAILED_RGB = (214, 39, 40)
DECIMATE_BIN_S = 0.05
CAMPAIGN_PLOT_HEIGHT = 420.0
TIMELINE = "sim_time"


@dataclass
class CampaignRecording:
    """What was written: runs drawn, their points, the file and the time it took."""

    path: Path | None
    runs: int
    drawn: int  # runs with a history
    passed: int
    failed: int
    points: int  # alpha samples logged (alpha against Mach and against time)
    write_time_s: float
    size_bytes: int | None


def _dt(scenario) -> float:
    """The scenario's step (CaseConfig.dt), s; 0.01 if not given."""
    value = getattr(getattr(getattr(scenario, "base", None), "case", None), "dt", None)
    return float(value) if value else 0.01


def alpha_limit_of(scenario) -> float:
    """The alpha limit of the scenario's runs (CaseConfig.alpha_limit_deg), deg; 10 if not given."""
    base = getattr(scenario, "base", None)
    value = getattr(getattr(base, "case", None), "alpha_limit_deg", None)
    return float(value) if value is not None else 10.0


def run_entity(row) -> str:
    """A run's entity below /campaign/alpha: passed/run_NNNN or failed/run_NNNN."""
    return f"{'passed' if row['passed'] else 'failed'}/{run_label(row)}"


def run_label(row) -> str:
    return f"run_{int(row['run']):04d}"


def campaign_traces(result, alpha_limit_deg: float) -> dict[int, RunTrace]:
    """run index -> RunTrace of every run with a history (cut at its parachute command)."""
    traces = {}
    for row in result.rows:
        history = result.histories.get(row["run"])
        if history is None:
            continue
        markers = []
        for kind, t_key, m_key in (
            ("siad_deploy_command", "siad_time_s", "siad_true_mach"),
            ("parachute_deploy_command", "chute_time_s", "chute_true_mach"),
        ):
            if row.get(t_key) is not None:
                markers.append(Marker(kind, row[t_key], row[m_key], None))
        traces[row["run"]] = trace_from_arrays(
            f"run {row['run']}",
            history["time_s"],
            history["mach"],
            history["alpha_deg"],
            history.get("alpha_envelope_deg"),
            alpha_limit_deg=alpha_limit_deg,
            model_end_s=row.get("chute_time_s"),
            markers=markers,
            passed=bool(row["passed"]),
        )
    return traces


def decimate(time_s, values, bin_s: float):
    """Per bin of bin_s: first sample, minimum and maximum (in time order); indices kept."""
    t = np.asarray(time_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.size <= 3 or bin_s <= 0:
        return np.arange(t.size)
    bins = np.floor((t - t[0]) / bin_s).astype(np.int64)
    starts = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    ends = np.r_[starts[1:], t.size]
    keep = set(starts.tolist())
    keep.add(t.size - 1)
    finite = np.where(np.isfinite(v), v, 0.0)
    for s, e in zip(starts.tolist(), ends.tolist()):
        if e - s > 2:
            keep.add(s + int(np.argmin(finite[s:e])))
            keep.add(s + int(np.argmax(finite[s:e])))
    return np.asarray(sorted(keep), dtype=np.int64)


def histogram(values, passed, lo: float, hi: float, width: float):
    """(bin centres, passed counts, failed counts) of values over [lo, hi] in bins of width."""
    edges = lo + width * np.arange(max(1, round((hi - lo) / width)) + 1)
    v = np.asarray([x if x is not None else np.nan for x in values], dtype=np.float64)
    ok = np.asarray(passed, dtype=bool)
    finite = np.isfinite(v)
    clipped = np.clip(v, edges[0], edges[-1] - 1e-12)
    good, _ = np.histogram(clipped[finite & ok], edges)
    bad, _ = np.histogram(clipped[finite & ~ok], edges)
    return 0.5 * (edges[:-1] + edges[1:]), good, bad


def _range(values, pad: float, step: float, fixed=()):
    finite = [v for v in values if v is not None and math.isfinite(v)] + [f for f in fixed if f is not None]
    if not finite:
        return 0.0, step
    lo = step * math.floor((min(finite) - pad) / step)
    hi = step * math.ceil((max(finite) + pad) / step)
    return lo, max(hi, lo + step)


def write_campaign_recording(
    result,
    rrd_path=None,
    *,
    sinks=(),
    decimate_bin_s: float | None = DECIMATE_BIN_S,
    time_series: bool = True,
    recording_id: str | None = None,
) -> CampaignRecording:
    """Write the campaign's recording to rrd_path (and/or extra Rerun sinks); see the module doc.

    decimate_bin_s: None logs every sample. time_series: also alpha against sim_time (passed
    runs as a band, failed runs one by one).
    """
    import rerun as rr

    from .replay import new_recording

    started = time.perf_counter()
    scenario = result.scenario
    limit = alpha_limit_of(scenario)
    reqs = scenario.requirements
    traces = campaign_traces(result, limit)
    rows = result.rows
    rec = new_recording(recording_id or _campaign_id(result))
    outputs = RecordingSinks(rec, rrd_path, sinks, default_blueprint=campaign_blueprint(traces, limit, rows))
    rr.send_recording_name(f"campaign {scenario.name}: {len(rows)} runs", recording=rec)

    plot = alpha_mach_plot(
        list(traces.values()), limit, origin=ALPHA_MACH, include_run_end=False, height=CAMPAIGN_PLOT_HEIGHT
    )
    plot.log_frame(rec)
    log_limit(rec, plot, limit)
    points = 0
    chute_xy, chute_colors = [], []
    strips_of: dict = {"passed": ([], []), "failed": ([], [])}  # verdict -> (strips, their run labels)
    for row in rows:
        trace = traces.get(row["run"])
        if trace is None:
            continue
        keep = decimate(trace.time_s, trace.alpha_deg, decimate_bin_s) if decimate_bin_s else slice(None)
        mach, alpha = trace.mach[keep], trace.alpha_deg[keep]
        verdict = "passed" if row["passed"] else "failed"
        for strip in plot.strips(mach, alpha):
            strips_of[verdict][0].append(strip)
            strips_of[verdict][1].append(run_label(row))
        points += int(np.size(mach))
        if row.get("chute_true_mach") is not None and trace.alpha_deg.size:
            chute_xy.append(plot.xy([row["chute_true_mach"]], [trace.alpha_deg[-1]])[0])
            chute_colors.append(FAILED_RGB if verdict == "failed" else (44, 160, 44))
    # one entity per verdict, one strip (or a few, where a run leaves the axes) per run, labelled
    # with the run (shown on hover): hundreds of entities in one 2D view make the 0.41 viewer
    # offset their depths visibly (the frame, the grid and the runs drift apart on screen)
    for verdict, (strips, labels) in strips_of.items():
        if strips:
            failed = verdict == "failed"
            rec.log(
                plot.path(verdict),
                rr.LineStrips2D(
                    strips,
                    colors=[FAILED_RGB if failed else PASSED_RGBA],
                    radii=rr.Radius.ui_points(0.9 if failed else 0.5),
                    labels=labels,
                    show_labels=False,
                    draw_order=2.0 if failed else 1.0,
                ),
                static=True,
            )
    if chute_xy:
        rec.log(
            plot.path("chute"),
            rr.Points2D(chute_xy, colors=chute_colors, radii=rr.Radius.ui_points(2.5), draw_order=3.0),
            static=True,
        )
    _log_requirements(rec, plot, reqs)
    _log_histograms(rec, rows, reqs)
    rec.log(
        SUMMARY,
        rr.TextDocument(summary_markdown(result, traces, limit), media_type="text/markdown"),
        static=True,
    )
    rec.flush(timeout_sec=120.0)  # static first: the chunk order never depends on timing
    if time_series:
        points += _log_time_series(rec, rows, traces, limit, decimate_bin_s, _dt(scenario))
    outputs.finish(timeout_sec=120.0)
    rec.disconnect()
    wall = time.perf_counter() - started
    size = Path(rrd_path).stat().st_size if rrd_path is not None and Path(rrd_path).exists() else None
    passed = sum(1 for r in rows if r["passed"])
    return CampaignRecording(
        Path(rrd_path) if rrd_path is not None else None,
        len(rows),
        len(traces),
        passed,
        len(rows) - passed,
        points,
        wall,
        size,
    )


def _campaign_id(result) -> str:
    import hashlib
    import uuid

    text = f"{result.scenario.name}|{len(result.rows)}|" + "|".join(
        f"{r['run']}:{r.get('chute_time_s')}:{r.get('mach_alpha_10')}" for r in result.rows
    )
    return str(uuid.UUID(bytes=hashlib.sha256(text.encode()).digest()[:16]))


def _log_requirements(rec, plot, reqs) -> None:
    """The parachute Mach window's edges inside the plot, labelled above the frame."""
    import rerun as rr

    if reqs is None or reqs.chute_mach_min is None:
        return
    lines, anchors, labels = [], [], []
    for mach, text in ((reqs.chute_mach_max, "max"), (reqs.chute_mach_min, "min")):
        if plot.x.lo <= mach <= plot.x.hi:
            lines += plot.strips([mach, mach], [plot.y.lo, plot.y.hi])
            anchors.append([float(plot.xy([mach], [0.0])[0][0]), label_row_y(0)])
            labels.append(f"parachute window {text}: Mach {mach:g}")
    if lines:
        rgb = (227, 119, 194)
        rec.log(
            plot.path("requirements"),
            rr.LineStrips2D(lines, colors=[rgb], radii=rr.Radius.ui_points(0.8), draw_order=2.5),
            static=True,
        )
        rec.log(
            plot.path("requirements/labels"),
            rr.Points2D(
                anchors, labels=labels, colors=[rgb], radii=rr.Radius.ui_points(0.1), show_labels=True
            ),
            static=True,
        )


def _log_histograms(rec, rows, reqs) -> None:
    import rerun as rr

    passed = [bool(r["passed"]) for r in rows]
    fixed = (reqs.chute_mach_min, reqs.chute_mach_max) if reqs is not None and reqs.chute_mach_min else ()
    for entity, key, width, pad in (
        (CHUTE_MACH, "chute_true_mach", 0.05, 0.05),
        (CHUTE_ALPHA, "chute_true_alpha_deg", 0.5, 0.5),
    ):
        values = [r.get(key) for r in rows]
        lo, hi = _range(values, pad, width, fixed if key == "chute_true_mach" else (0.0,))
        centres, good, bad = histogram(values, passed, lo, hi, width)
        rec.log(
            f"{entity}/passed",
            rr.BarChart(
                good,
                abscissa=centres - 0.22 * width,
                widths=[0.42 * width] * len(centres),
                color=(44, 160, 44),
            ),
            static=True,
        )
        rec.log(
            f"{entity}/failed",
            rr.BarChart(
                bad, abscissa=centres + 0.22 * width, widths=[0.42 * width] * len(centres), color=FAILED_RGB
            ),
            static=True,
        )


def passed_band(traces, rows, dt: float):
    """(time s, min, median, max of alpha deg) over the passed runs, step by step: at each step
    over the runs still before their parachute command. Steps are t / dt rounded (every run of a
    campaign has the same dt)."""
    columns = [traces[r["run"]] for r in rows if r["passed"] and r["run"] in traces]
    columns = [tr for tr in columns if tr.time_s.size]
    if not columns:
        return None
    steps = max(int(round(tr.time_s[-1] / dt)) for tr in columns) + 1
    grid = np.full((len(columns), steps), np.nan)
    for i, tr in enumerate(columns):
        grid[i, np.round(tr.time_s / dt).astype(np.int64)] = tr.alpha_deg
    have = np.isfinite(grid).any(axis=0)
    with np.errstate(all="ignore"):
        lo, mid, hi = np.nanmin(grid, axis=0), np.nanmedian(grid, axis=0), np.nanmax(grid, axis=0)
    t = np.arange(steps) * dt
    return t[have], lo[have], mid[have], hi[have]


def _send(rec, entity, t, values, partition: int | None = None) -> None:
    import rerun as rr

    columns = rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64).ravel())
    if partition:
        columns = columns.partition([partition] * len(t))
    times = np.round(np.asarray(t) * 1e9).astype(np.int64).astype("timedelta64[ns]")
    rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=times)], columns=columns)


def _log_time_series(rec, rows, traces, limit, decimate_bin_s, dt: float) -> int:
    """Alpha against sim time: the passed runs as their min-max band and median (one series
    each, however many runs), every failed run on its own (send_columns, one call a series)."""
    import rerun as rr

    points = 0
    band = passed_band(traces, rows, dt)
    if band is not None:
        t, lo, mid, hi = band
        keep = (
            np.union1d(decimate(t, hi, decimate_bin_s), decimate(t, lo, decimate_bin_s))
            if decimate_bin_s
            else slice(None)
        )
        rec.log(
            PASSED_BAND,
            rr.SeriesLines(names=["passed runs: min / max"] * 2, colors=[PASSED_RGBA] * 2, widths=[1.0] * 2),
            static=True,
        )
        _send(rec, PASSED_BAND, t[keep], np.stack([hi[keep], lo[keep]], axis=1), partition=2)
        rec.log(
            PASSED_MEDIAN,
            rr.SeriesLines(names="passed runs: median", colors=[(31, 119, 180)], widths=2.0),
            static=True,
        )
        _send(rec, PASSED_MEDIAN, t[keep], mid[keep])
        points += 3 * int(np.size(t[keep]))
    for row in rows:
        trace = traces.get(row["run"])
        if row["passed"] or trace is None or trace.time_s.size == 0:
            continue
        entity = f"{ALPHA_TIME}/{run_entity(row)}"
        rec.log(
            entity,
            rr.SeriesLines(names=f"failed: run {row['run']}", colors=[FAILED_RGB], widths=1.5),
            static=True,
        )
        keep = decimate(trace.time_s, trace.alpha_deg, decimate_bin_s) if decimate_bin_s else slice(None)
        _send(rec, entity, trace.time_s[keep], trace.alpha_deg[keep])
        points += int(np.size(trace.time_s[keep]))
    ends = [tr.time_s[-1] for tr in traces.values() if tr.time_s.size]
    if ends:
        limit_entity = f"{ALPHA_TIME}/limit"
        rec.log(limit_entity, rr.SeriesLines(names=["\u00b1limit"] * 2, colors=[FAILED_RGB] * 2), static=True)
        _send(rec, limit_entity, [0.0, max(ends)], [limit, -limit, limit, -limit], partition=2)
    return points


def summary_markdown(result, traces, limit: float) -> str:
    rows = result.rows
    passed = sum(1 for r in rows if r["passed"])
    failed = [r for r in rows if not r["passed"]]
    lines = [
        f"# {passed}/{len(rows)} runs passed",
        "",
        f"Campaign **{result.scenario.name}**, {result.engine} engine. Failed runs are red (drawn "
        f"on top, under `{ALPHA_MACH}/failed`), passed ones translucent blue; alpha is drawn up to "
        "each run's parachute command.",
        "",
    ]
    if len(traces) < len(rows):
        lines += [f"{len(rows) - len(traces)} run(s) have no history: counted, not drawn.", ""]
    counts: dict = {}
    for r in failed:
        for f in r["failures"].split():
            counts[f] = counts.get(f, 0) + 1
    if counts:
        lines += ["| failed requirement | runs |", "|---|---|"] + [
            f"| {k} | {v} |" for k, v in sorted(counts.items())
        ]
        lines += [""]
    if failed:
        lines += ["| failed run | chute Mach | abs(alpha) at chute | M_alpha=10 |", "|---|---|---|---|"]
        for r in failed[:25]:
            mach, alpha = _fmt(r.get("chute_true_mach")), _fmt(r.get("chute_true_alpha_deg"), ".2f")
            lines.append(f"| {r['run']} | {mach} | {alpha} | {_fmt(r.get('mach_alpha_10'))} |")
        if len(failed) > 25:
            lines.append(f"| ... {len(failed) - 25} more | | | |")
    return "\n".join(lines) + "\n"


def _fmt(value, spec=".3f") -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


def campaign_blueprint(traces, limit, rows, *, collapse_panels: bool = False):
    import rerun.blueprint as rrb

    from .blueprint import _panels

    end = max((tr.time_s[-1] for tr in traces.values() if tr.time_s.size), default=1.0)
    half = alpha_range_deg(list(traces.values()), limit)
    alpha_time = time_plot(
        "alpha (deg) against sim time: passed runs' min / max and median, failed runs in red",
        [f"{ALPHA_TIME}/**"],
        end_time_s=end,
        y_range=(-half, half),
    )
    plots = rrb.Vertical(
        plot2d_view(
            f"alpha against Mach: {len(traces)} runs (failed in red)", ALPHA_MACH, CAMPAIGN_PLOT_HEIGHT
        ),
        alpha_time,
        row_shares=[3.3, 2],
    )
    side = rrb.Vertical(
        rrb.TextDocumentView(name="campaign summary", origin=SUMMARY),
        rrb.BarChartView(name="true Mach at the parachute command (green pass, red fail)", origin=CHUTE_MACH),
        rrb.BarChartView(name="abs(alpha_true) at the parachute command, deg", origin=CHUTE_ALPHA),
        row_shares=[1.4, 1.3, 1.3],
    )
    return rrb.Blueprint(
        rrb.Horizontal(plots, side, column_shares=[2.6, 1.2]), *_panels(collapse_panels), auto_views=False
    )

"""Alpha against Mach: RunTraces drawn into a Plot2D, and the run summary panel.

    plot = alpha_mach_plot([trace], alpha_limit_deg=10.0)
    plot.log_frame(rec); log_limit(rec, plot, 10.0); log_run(rec, plot, trace, "/alpha_mach/run")

Mach decreases from left to right (the flight reads left to right, as on the time axis). What
is drawn: the +-limit lines (labelled), true alpha, sensed alpha (a wide translucent band
under the true line: where it coincides with the truth it frames the line), the +-envelope,
the deploy commands, full inflation and the alpha-limit crossing as markers with one-line
labels (the crossing's is "M_alpha=10 = <Mach>") in fixed slots joined to them by leader lines,
and the part of the run after the parachute command hatched and labelled "outside the model":
no alpha is drawn there.
"""

from __future__ import annotations

import math

import numpy as np

from .plot2d import Axis, Plot2D, label_row_y, nice_step
from .trace import MARKER_ORDER, RunTrace, alpha_range_deg, mach_range

ALPHA_MACH = "/alpha_mach"
MACH_TITLE = "Mach number (decreasing)"
HATCH_RGB = (105, 108, 112)
RUN_PLOT_HEIGHT = 300.0
"""Height of the alpha-against-Mach rectangle (width plot2d.WIDTH): the aspect of its view."""

# kind -> (label, RGB, radius in ui points); colours as series.MARKERS
MARKER_STYLE = {
    "siad_deploy_command": ("SIAD deploy command", (214, 39, 40), 4.5),
    "siad_inflated": ("SIAD inflated", (44, 160, 44), 4.0),
    "parachute_deploy_command": ("parachute command", (148, 103, 189), 4.5),
    "alpha_limit_exceeded": ("M_alpha=10", (214, 39, 40), 5.5),
}


def limit_label(alpha_limit_deg: float) -> str:
    return f"{alpha_limit_deg:g} deg"


def alpha_mach_plot(
    traces,
    alpha_limit_deg: float,
    origin: str = ALPHA_MACH,
    *,
    include_run_end: bool = True,
    height: float = RUN_PLOT_HEIGHT,
) -> Plot2D:
    """The plot rectangle for these runs: Mach span (rounded to 0.5) and +-alpha from the model."""
    lo, hi = mach_range(traces, include_run_end=include_run_end)
    half = alpha_range_deg(traces, alpha_limit_deg)
    x = Axis(lo, hi, 0.5 if hi - lo <= 6.0 else 1.0, MACH_TITLE, reversed=True, decimals=1)
    y = Axis(-half, half, nice_step(2 * half, 6), "alpha (deg)")
    return Plot2D(origin, x, y, height=height)


def log_limit(rec, plot: Plot2D, alpha_limit_deg: float, color=(214, 39, 40)) -> None:
    """The +-limit lines, labelled at their left end just above (below) the line, where the
    flight is still far from the limit (the viewer draws lines over labels)."""
    import rerun as rr

    lo, hi = plot.x.lo, plot.x.hi
    strips = plot.strips([hi, lo], [alpha_limit_deg] * 2) + plot.strips([hi, lo], [-alpha_limit_deg] * 2)
    rec.log(
        plot.path("limit"),
        rr.LineStrips2D(strips, colors=[color], radii=rr.Radius.ui_points(1.0)),
        static=True,
    )
    text = limit_label(alpha_limit_deg)
    labels = [f"+{text} limit", f"-{text} limit"]
    half = 0.5 * CHAR_WIDTH * max(map(len, labels))
    (_, y_up), (_, y_down) = plot.xy([hi, hi], [alpha_limit_deg, -alpha_limit_deg])
    rec.log(
        plot.path("limit/labels"),
        rr.Points2D(
            [[half + 4.0, y_up - 17.0], [half + 4.0, y_down + 2.0]],
            labels=labels,
            colors=[color],
            radii=rr.Radius.ui_points(0.1),
            show_labels=True,
        ),
        static=True,
    )


def marker_text(trace: RunTrace, kind: str, mach: float | None, prefix: str = "") -> str:
    """One line: "<prefix>SIAD deploy command, Mach 4.982", "<prefix>M_alpha=10 = 2.340"."""
    name = MARKER_STYLE[kind][0]
    where = "" if mach is None or not math.isfinite(mach) else f"{mach:.3f}"
    if kind == "alpha_limit_exceeded":
        after = " (after the parachute command)" if trace.limit_after_model_end else ""
        return f"{prefix}M_alpha=10 = {where or '?'}{after}"
    return f"{prefix}{name}, Mach {where}" if where else f"{prefix}{name}"


# a marker's label sits in a row of the margin above the frame (plot2d.label_row_y), joined to
# the marker by a leader line: two rows per run (the commands, then full inflation and the
# crossing, so that labels of nearby events do not overlap), the n-th run of an overlay two
# rows higher
LABEL_ROW = {
    "siad_deploy_command": 0,
    "parachute_deploy_command": 0,
    "siad_inflated": 1,
    "alpha_limit_exceeded": 1,
}
ROWS_PER_RUN = 2
CHAR_WIDTH = 6.8  # view units per label character at the default zoom (measured on screenshots)


def label_rows(runs: int) -> int:
    """Rows of labels above the frame that `runs` runs need."""
    return ROWS_PER_RUN * max(runs, 1)


def label_anchor(plot: Plot2D, x: float, kind: str, text: str, run_index: int = 0) -> tuple[float, float]:
    """View position of a label's anchor: its row above the frame, x clamped so that the text
    stays over the plot."""
    half = 0.5 * CHAR_WIDTH * max(len(line) for line in text.splitlines())
    x = float(np.clip(x, half, max(half, plot.width - half)))
    return x, label_row_y(LABEL_ROW[kind] + ROWS_PER_RUN * run_index)


def log_run(
    rec,
    plot: Plot2D,
    trace: RunTrace,
    entity: str,
    *,
    color=(31, 119, 180),
    sensed_color=(255, 127, 14),
    width: float = 0.9,
    envelope: bool = True,
    markers: bool = True,
    label_prefix: str = "",
    run_index: int = 0,
    hatch: bool = True,
    draw_order: float = 0.0,
) -> int:
    """Draw one run under `entity` (static); returns the number of points logged."""
    import rerun as rr

    entity = entity.rstrip("/")
    points = 0
    if trace.sensed_alpha_deg is not None and trace.sensed_mach is not None:
        # as in the time plot: a wide translucent band under the narrow true line, so that
        # sensed values equal to the truth (ideal sensors) still show
        strips = plot.strips(trace.sensed_mach, trace.sensed_alpha_deg)
        rec.log(
            f"{entity}/alpha/sensed",
            rr.LineStrips2D(
                strips,
                colors=[(*sensed_color[:3], 140)],
                radii=rr.Radius.ui_points(2.4),
                draw_order=draw_order - 0.5,
            ),
            static=True,
        )
        points += sum(len(s) for s in strips)
    strips = plot.strips(trace.mach, trace.alpha_deg)
    rec.log(
        f"{entity}/alpha/true",
        rr.LineStrips2D(strips, colors=[color], radii=rr.Radius.ui_points(width), draw_order=draw_order),
        static=True,
    )
    points += sum(len(s) for s in strips)
    if envelope and trace.envelope_deg is not None:
        strips = plot.strips(trace.mach, trace.envelope_deg) + plot.strips(trace.mach, -trace.envelope_deg)
        rec.log(
            f"{entity}/envelope",
            rr.LineStrips2D(
                strips, colors=[(44, 160, 44)], radii=rr.Radius.ui_points(0.6), draw_order=draw_order - 1.0
            ),
            static=True,
        )
        points += sum(len(s) for s in strips)
    if markers:
        for kind in MARKER_ORDER:
            marker = trace.marker(kind)
            if marker is None or marker.mach is None or not math.isfinite(marker.mach):
                continue
            y = marker.alpha_deg if marker.alpha_deg is not None and math.isfinite(marker.alpha_deg) else 0.0
            y = float(np.clip(y, plot.y.lo, plot.y.hi))
            _, rgb, radius = MARKER_STYLE[kind]
            ((px, py),) = plot.xy([marker.mach], [y])
            text = marker_text(trace, kind, marker.mach, label_prefix)
            lx, ly = label_anchor(plot, px, kind, text, run_index)
            rec.log(
                f"{entity}/events/{kind}",
                rr.Points2D(
                    [[px, py]], colors=[rgb], radii=rr.Radius.ui_points(radius), draw_order=draw_order + 5.0
                ),
                static=True,
            )
            rec.log(
                f"{entity}/events/{kind}/label",
                rr.Points2D(
                    [[lx, ly]],
                    labels=[text],
                    colors=[rgb],
                    radii=rr.Radius.ui_points(0.1),
                    show_labels=True,
                    draw_order=draw_order + 6.0,
                ),
                static=True,
            )
            rec.log(
                f"{entity}/events/{kind}/leader",
                rr.LineStrips2D(
                    [[[px, py], [px, ly + 14.0]]],
                    colors=[(*rgb, 150)],
                    radii=rr.Radius.ui_points(0.5),
                    draw_order=draw_order + 4.0,
                ),
                static=True,
            )
    if hatch and trace.model_end_mach is not None:
        log_outside_model(rec, plot, f"{entity}/outside_model", trace.model_end_mach, trace.last_mach)
    return points


def log_outside_model(rec, plot: Plot2D, entity: str, from_mach: float, to_mach: float | None) -> None:
    """Hatch the Mach range after the parachute command (to the run's end, or the axis end)."""
    import rerun as rr

    end = plot.x.lo if to_mach is None or not math.isfinite(to_mach) else max(to_mach, plot.x.lo)
    (x0, _), (x1, _) = plot.xy([from_mach, end], [0.0, 0.0])
    x0, x1 = sorted((float(np.clip(x0, 0, plot.width)), float(np.clip(x1, 0, plot.width))))
    if x1 - x0 < 1.0:
        return
    h, spacing = plot.height, 22.0
    lines = []
    for a in np.arange(x0, x1 + h, spacing):
        s0, s1 = max(0.0, (a - x1) / h), min(1.0, (a - x0) / h)
        if s1 > s0:
            lines.append([[a - s0 * h, s0 * h], [a - s1 * h, s1 * h]])
    rec.log(
        entity,
        rr.LineStrips2D(lines, colors=[HATCH_RGB], radii=rr.Radius.ui_points(0.4), draw_order=-5.0),
        static=True,
    )
    text = "hatched: after the parachute command, outside the model"
    half = 0.5 * CHAR_WIDTH * len(text)
    rec.log(  # below the frame, right of the axis title: the band is narrow, data must not cover it
        f"{entity}/label",
        rr.Points2D(
            [[plot.width - half, plot.height + 34.0]],
            labels=[text],
            colors=[(120, 124, 130)],
            radii=rr.Radius.ui_points(0.1),
            show_labels=True,
        ),
        static=True,
    )


def summary_markdown(trace: RunTrace, alpha_limit_deg: float, *, title: str | None = None) -> str:
    """The run summary panel: M_alpha=10 first, in large type, then the events and the peaks."""
    limit = limit_label(alpha_limit_deg)
    lines = [f"### {title}", ""] if title else []
    if trace.mach_alpha_10 is not None and not trace.limit_after_model_end:
        when = f" at t = {trace.time_alpha_10_s:.3f} s" if trace.time_alpha_10_s is not None else ""
        lines += [f"# M_alpha=10 = {trace.mach_alpha_10:.3f}", "", f"|alpha| first reached {limit}{when}."]
    elif trace.limit_after_model_end:
        crossing = trace.marker("alpha_limit_exceeded")
        assert crossing is not None
        lines += [
            "# M_alpha=10: not before the parachute",
            "",
            f"The recording has |alpha| = {limit} at Mach {crossing.mach:.3f} (t = {crossing.time_s:.3f} s), "
            "after the parachute command, where the model no longer applies.",
        ]
    else:
        before = " before the parachute command" if trace.model_end_s is not None else ""
        lines += ["# M_alpha=10: never", "", f"|alpha| stayed below {limit}{before}."]
    lines += ["", "| event | sim time (s) | true Mach | alpha (deg) |", "|---|---|---|---|"]
    for kind in MARKER_ORDER:
        marker = trace.marker(kind)
        if marker is None:
            continue
        lines.append(
            f"| {MARKER_STYLE[kind][0]} | {_num(marker.time_s, '.3f')} | {_num(marker.mach, '.3f')} | "
            f"{_num(marker.alpha_deg, '.2f')} |"
        )
    upto = "the parachute command" if trace.model_end_s is not None else "the end of the run"
    lines += [
        "",
        f"Peak |alpha| up to {upto}: {float(np.max(np.abs(trace.alpha_deg), initial=0.0)):.2f} deg.",
    ]
    if trace.note:
        lines += ["", trace.note]
    return "\n".join(lines) + "\n"


def _num(value, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)

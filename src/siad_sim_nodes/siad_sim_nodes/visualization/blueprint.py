"""The Rerun blueprints of siad-sim recordings: one run, several runs, a campaign, a sweep.

One run (`default_blueprint`):

+-------------------------------------------+--------------+
| alpha against Mach (2D plot: limit,       | run summary  |
|   envelope, commands, M_alpha=10 marker)  | (M_alpha=10) |
+-------------------------------------------+--------------+
| alpha (deg) against sim time              |  event log   |
+--------------+-------------+--------------+  (TextLog)   |
| Mach: true,  | sensed-true | q, C_mq, ... |              |
| sensed       | alpha, Mach | (tabs)       |              |
+--------------+-------------+--------------+--------------+

Reading at a glance: the legends sit in a strip to the right of the data (the time axis runs
RANGE_MARGIN past the last sample), the alpha axes span the model's peak |alpha| up to the
parachute command (not the data past it), and sensed alpha is a wide translucent band under
the true line plus its own sensed - true series, so ideal sensors do not hide it.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import series as S
from .plot2d import HEIGHT, WIDTH, top_margin

RANGE_MARGIN = 0.45
"""The time axes extend this fraction of the run past its end: the legend's strip."""
LIVE_LOOKAHEAD_S = 6.0
"""During a live run the time axes end this far past the time cursor (the newest data)."""


@dataclass(frozen=True)
class RunLayout:
    """Ranges of a run's views from its data: +-alpha (deg) and the last sample's sim time (s)."""

    alpha_half_deg: float
    end_time_s: float


def _time_axis(end_time_s: float | None):
    import rerun.blueprint as rrb

    start = rrb.TimeRangeBoundary.absolute(seconds=0.0)
    if end_time_s is None:  # live: follow the newest data, with room for the legend
        end = rrb.TimeRangeBoundary.cursor_relative(seconds=LIVE_LOOKAHEAD_S)
    else:
        end = rrb.TimeRangeBoundary.absolute(seconds=max(end_time_s, 1e-3) * (1.0 + RANGE_MARGIN))
    return rrb.TimeAxis(view_range=rrb.TimeRange(start=start, end=end))


def time_plot(name, contents, *, end_time_s: float | None = None, y_range=None, legend: bool = True):
    """A TimeSeriesView over the run with its legend in the margin right of the data."""
    import rerun.blueprint as rrb

    return rrb.TimeSeriesView(
        name=name,
        origin="/",
        contents=contents,
        axis_x=_time_axis(end_time_s),
        axis_y=rrb.ScalarAxis(range=y_range, zoom_lock=False) if y_range is not None else None,
        plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=legend),
    )


def plot2d_view(name: str, origin: str, height: float = HEIGHT, label_rows: int = 1, width: float = WIDTH):
    """A Spatial2DView showing a plot2d.Plot2D rectangle (width x height) under `origin`, with
    room for its tick labels, titles and label_rows rows of labels above the frame."""
    import rerun.blueprint as rrb

    return rrb.Spatial2DView(
        name=name,
        origin=origin,
        visual_bounds=rrb.VisualBounds2D(
            x_range=[-66.0, width + 20.0], y_range=[-top_margin(label_rows), height + 62.0]
        ),
    )


def event_log(name: str = "events", origin: str = S.EVENT_LOG):
    import rerun.blueprint as rrb

    return rrb.TextLogView(
        name=name,
        origin=origin,
        columns=rrb.TextLogColumns(
            text_log_columns=[
                rrb.encodings.TextLogColumn("LogLevel"),
                rrb.encodings.TextLogColumn("EntityPath", visible=False),
                rrb.encodings.TextLogColumn("Body"),
            ]
        ),
    )


def _panels(collapse_panels: bool):
    import rerun.blueprint as rrb

    # side panels folded away (the plots get the room; each opens with one click), the time
    # panel reduced to its play/scrub bar
    return [
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="hidden" if collapse_panels else "collapsed", timeline=S.TIMELINE),
    ]


def default_blueprint(*, collapse_panels: bool = False, layout: RunLayout | None = None):
    """One run (module docstring). layout: ranges from the recorded data; None for a live run
    (alpha axes from the limit, time axes following the newest data).

    collapse_panels also hides the time panel's play bar.
    """
    import rerun.blueprint as rrb

    from .machplot import ALPHA_MACH, RUN_PLOT_HEIGHT, label_rows

    end = layout.end_time_s if layout is not None else None
    half = layout.alpha_half_deg if layout is not None else 1.5 * S.DEFAULT_ALPHA_LIMIT_DEG
    alpha_mach = plot2d_view("alpha against Mach", ALPHA_MACH, RUN_PLOT_HEIGHT, label_rows(1))
    alpha = time_plot("alpha (deg) against sim time", ["/alpha/**"], end_time_s=end, y_range=(-half, half))
    mach = time_plot("Mach", [S.MACH_TRUE, S.MACH_SENSED], end_time_s=end)
    errors = rrb.Tabs(
        time_plot("sensed - true alpha (deg)", [S.SENSED_ERROR_ALPHA], end_time_s=end),
        time_plot("sensed - true Mach", [S.SENSED_ERROR_MACH], end_time_s=end),
    )
    coefficients = rrb.Tabs(
        time_plot("q (Pa)", [S.DYNAMIC_PRESSURE], end_time_s=end),
        time_plot("C_mq", [S.CMQ], end_time_s=end),
        time_plot("C_m_alpha (1/rad)", [S.CM_ALPHA], end_time_s=end),
        time_plot("inflation fraction", [S.INFLATION], end_time_s=end),
        time_plot("air data valid", [S.MACH_VALID, S.ALPHA_VALID], end_time_s=end),
        time_plot("altitude (km)", [S.ALTITUDE], end_time_s=end),
    )
    plots = rrb.Vertical(
        alpha_mach, alpha, rrb.Horizontal(mach, errors, coefficients), row_shares=[3.2, 2.2, 1.7]
    )
    side = rrb.Vertical(
        rrb.TextDocumentView(name="run summary", origin=S.SUMMARY), event_log(), row_shares=[1.3, 2]
    )
    layout_root = rrb.Horizontal(plots, side, column_shares=[3, 1.15])
    return rrb.Blueprint(layout_root, *_panels(collapse_panels), auto_views=False)


def overlay_blueprint(prefixes: list[str], layout: RunLayout, *, collapse_panels: bool = False):
    """Several runs (overlay.py): alpha against Mach and against time for all, the differences
    panel, Mach and sensed - true alpha of all, every run's events."""
    import rerun.blueprint as rrb

    from .machplot import RUN_PLOT_HEIGHT, label_rows
    from .overlay import ALPHA_MACH_ALL, DIFFERENCES

    end, half = layout.end_time_s, layout.alpha_half_deg
    alpha = time_plot(
        "alpha (deg) against sim time, all runs",
        [f"{p}{S.ALPHA_TRUE}" for p in prefixes] + [f"{prefixes[0]}{S.ALPHA_LIMIT}"],
        end_time_s=end,
        y_range=(-half, half),
    )
    mach = time_plot("Mach, all runs", [f"{p}{S.MACH_TRUE}" for p in prefixes], end_time_s=end)
    errors = time_plot(
        "sensed - true alpha (deg), all runs",
        [f"{p}{S.SENSED_ERROR_ALPHA}" for p in prefixes],
        end_time_s=end,
    )
    plots = rrb.Vertical(
        plot2d_view(
            "alpha against Mach, all runs", ALPHA_MACH_ALL, RUN_PLOT_HEIGHT, label_rows(len(prefixes))
        ),
        alpha,
        rrb.Horizontal(mach, errors),
        row_shares=[3.2, 2.2, 1.7],
    )
    side = rrb.Vertical(
        rrb.TextDocumentView(name="differences", origin=DIFFERENCES),
        event_log("events, all runs", "/runs"),
        row_shares=[1.6, 1.7],
    )
    return rrb.Blueprint(
        rrb.Horizontal(plots, side, column_shares=[3, 1.25]), *_panels(collapse_panels), auto_views=False
    )

"""The default Rerun blueprint of a siad-sim recording.

+-------------------------------------------+--------------+
| alpha (deg): true, sensed, envelope,       |  event log   |
|   +-10 deg limit, event markers            |  (TextLog)   |
+---------------------+---------------------+              |
| Mach: true, sensed  | dynamic pressure q  |              |
+----------+----------+----------+----------+              |
| C_mq     | C_m_alpha| inflation| air-data |              |
|          |          | fraction | validity |              |
+----------+----------+----------+----------+--------------+
"""

from __future__ import annotations

from . import series as S


def default_blueprint(*, collapse_panels: bool = False):
    """Alpha on top, Mach and q below it, the aero coefficients below those, the event log beside.

    collapse_panels also hides the time panel's play bar.
    """
    import rerun.blueprint as rrb

    def plot(name, contents, **kwargs):
        # the whole run on the x axis (not a window that follows the time cursor)
        whole_run = rrb.TimeRange(
            start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()
        )
        return rrb.TimeSeriesView(
            name=name, origin="/", contents=contents, axis_x=rrb.TimeAxis(view_range=whole_run), **kwargs
        )

    alpha = plot(
        "alpha (deg)", ["/alpha/**"], plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftBottom, visible=True)
    )
    mach = plot("Mach", [S.MACH_TRUE, S.MACH_SENSED])
    q = plot("dynamic pressure q (Pa)", [S.DYNAMIC_PRESSURE])
    cmq = plot("C_mq", [S.CMQ])
    cma = plot("C_m_alpha (1/rad)", [S.CM_ALPHA])
    inflation = plot("inflation fraction", [S.INFLATION])
    validity = plot("air data valid", [S.MACH_VALID, S.ALPHA_VALID])
    log = rrb.TextLogView(
        name="events",
        origin=S.EVENT_LOG,
        columns=rrb.TextLogColumns(
            text_log_columns=[
                rrb.encodings.TextLogColumn("LogLevel"),
                rrb.encodings.TextLogColumn("Body"),
                rrb.encodings.TextLogColumn("EntityPath", visible=False),
            ]
        ),
    )

    plots = rrb.Vertical(
        alpha,
        rrb.Horizontal(mach, q),
        rrb.Horizontal(cmq, cma, inflation, validity),
        row_shares=[3.4, 2, 1.5],
    )
    layout = rrb.Horizontal(plots, log, column_shares=[3, 1.3])
    parts = [layout]
    # side panels folded away (the plots get the room; each opens with one click), the time
    # panel reduced to its play/scrub bar
    parts += [
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="hidden" if collapse_panels else "collapsed", timeline=S.TIMELINE),
    ]
    return rrb.Blueprint(*parts, auto_views=False)

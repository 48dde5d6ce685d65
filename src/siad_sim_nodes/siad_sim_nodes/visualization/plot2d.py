"""An x-y plot with labelled axes, drawn as Rerun 2D entities (for a Spatial2DView).

Rerun 0.41's TimeSeriesView only plots against a timeline, and a timeline is an integer
sequence, a duration or a timestamp: a "mach" timeline would label its ticks "#2 340" and,
since every time-series view follows the one timeline selected in the time panel, would take
the time axis away from the other plots. An x-y plot therefore draws its own frame, grid,
tick labels and axis titles as LineStrips2D and labelled Points2D in a plot rectangle of
WIDTH x HEIGHT view units, and maps data into it (`Plot2D.xy`). Series are clipped to the
rectangle, so nothing outside the axes' ranges is drawn over the labels.

Label placement (measured on screenshots of the 0.41 web viewer): a point's label is drawn
centred horizontally on the point, just below it, in the point's colour on a light grey box
(light theme); a line strip's label sits at the middle of the strip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WIDTH = 1000.0
HEIGHT = 520.0
# mid greys: they read on the viewer's light theme (white views, light label boxes) and on its
# dark one alike
GRID_RGB = (175, 179, 184)
FRAME_RGB = (120, 124, 130)
TICK_RGB = (95, 99, 105)
LABEL_ROW_HEIGHT = 19.0  # view units between rows of labels above the frame


@dataclass(frozen=True)
class Axis:
    """One axis: data range [lo, hi], tick spacing, title; reversed draws hi on the left/bottom."""

    lo: float
    hi: float
    step: float
    title: str
    reversed: bool = False
    decimals: int | None = None  # tick label decimals (default: from the step)

    def __post_init__(self):
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and self.hi > self.lo):
            raise ValueError(f"axis {self.title!r}: range [{self.lo}, {self.hi}] is empty")
        if not (math.isfinite(self.step) and self.step > 0):
            raise ValueError(f"axis {self.title!r}: tick step {self.step} is not > 0")

    def unit(self, values) -> np.ndarray:
        """Position in [0, 1] along the axis (0: left or bottom)."""
        u = (np.asarray(values, dtype=np.float64) - self.lo) / (self.hi - self.lo)
        return 1.0 - u if self.reversed else u

    def ticks(self) -> np.ndarray:
        first = math.ceil(self.lo / self.step - 1e-9)
        last = math.floor(self.hi / self.step + 1e-9)
        return np.arange(first, last + 1) * self.step

    def label(self, value: float) -> str:
        decimals = self.decimals
        if decimals is None:
            decimals = max(0, -math.floor(math.log10(self.step) + 1e-9)) if self.step < 1 else 0
            if decimals == 0 and abs(self.step - round(self.step)) > 1e-9:
                decimals = 1
        text = f"{value:.{decimals}f}"
        return "0" if text.strip("-0.") == "" else text


def nice_step(span: float, target_ticks: int = 8) -> float:
    """A 1-2-2.5-5 x 10^k tick spacing giving about target_ticks ticks over span."""
    raw = span / max(target_ticks, 1)
    power = 10.0 ** math.floor(math.log10(raw))
    for factor in (1.0, 2.0, 2.5, 5.0, 10.0):
        if factor * power >= raw:
            return factor * power
    return 10.0 * power


class Plot2D:
    """A plot rectangle under entity `origin` (see the module docstring)."""

    def __init__(self, origin: str, x: Axis, y: Axis, *, width: float = WIDTH, height: float = HEIGHT):
        self.origin = origin.rstrip("/")
        self.x, self.y = x, y
        self.width, self.height = float(width), float(height)

    def path(self, name: str) -> str:
        return f"{self.origin}/{name.strip('/')}"

    def xy(self, x, y) -> np.ndarray:
        """View coordinates (N, 2) of data points (y grows downwards in a 2D view)."""
        px = self.x.unit(x) * self.width
        py = (1.0 - self.y.unit(y)) * self.height
        return np.stack([np.atleast_1d(px), np.atleast_1d(py)], axis=-1)

    def strips(self, x, y, *, stop_at_exit: bool = False) -> list[np.ndarray]:
        """The polyline (x, y) clipped to the plot rectangle, as view-coordinate strips.

        NaN ends a strip (a gap); a segment leaving or entering the rectangle is cut at its edge.
        stop_at_exit: nothing after the line first leaves the rectangle (a history that diverges).
        """
        points = self.xy(x, y)
        n = len(points)
        finite = np.all(np.isfinite(points), axis=1)
        ok = finite & _inside(points, self.width, self.height)
        if n == 0 or not ok.any():
            return []
        # runs of consecutive points inside: [start, stop)
        edges = np.diff(np.r_[0, ok.astype(np.int8), 0])
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        out: list[np.ndarray] = []
        for start, stop in zip(starts.tolist(), stops.tolist()):
            strip = [points[start:stop]]
            if start > 0 and finite[start - 1]:  # entering: from the edge
                strip.insert(0, _edge_point(points[start - 1], points[start], self.width, self.height)[None])
            left = stop < n and finite[stop]
            if left:  # leaving: to the edge
                strip.append(_edge_point(points[stop - 1], points[stop], self.width, self.height)[None])
            strip_points = np.concatenate(strip)
            if len(strip_points) > 1:
                out.append(strip_points)
            if stop_at_exit and left:
                break
        return out

    # --- the frame ------------------------------------------------------------------------------

    def log_frame(self, rec) -> None:
        """Frame, grid, tick labels and axis titles (static)."""
        import rerun as rr

        w, h = self.width, self.height
        rec.log(
            self.path("axes/frame"),
            rr.LineStrips2D([[[0, 0], [w, 0], [w, h], [0, h], [0, 0]]], colors=[FRAME_RGB], radii=_px(0.75)),
            static=True,
        )
        grid = [[[px, 0.0], [px, h]] for px in self.x.unit(self.x.ticks()) * w]
        grid += [[[0.0, py], [w, py]] for py in (1.0 - self.y.unit(self.y.ticks())) * h]
        rec.log(
            self.path("axes/grid"),
            rr.LineStrips2D(grid, colors=[GRID_RGB], radii=_px(0.5), draw_order=-10.0),
            static=True,
        )
        xt = self.x.ticks()
        rec.log(
            self.path("axes/x_ticks"),
            rr.Points2D(
                np.stack([self.x.unit(xt) * w, np.full(xt.shape, h + 4.0)], axis=1),
                labels=[self.x.label(v) for v in xt],
                colors=[TICK_RGB],
                radii=_px(0.1),
                show_labels=True,
            ),
            static=True,
        )
        yt = self.y.ticks()
        rec.log(
            self.path("axes/y_ticks"),
            rr.Points2D(
                np.stack([np.full(yt.shape, -34.0), (1.0 - self.y.unit(yt)) * h - 9.0], axis=1),
                labels=[self.y.label(v) for v in yt],
                colors=[TICK_RGB],
                radii=_px(0.1),
                show_labels=True,
            ),
            static=True,
        )
        rec.log(
            self.path("axes/titles"),
            rr.Points2D(
                [[w / 2, h + 34.0], [-20.0, label_row_y(1)]],
                labels=[self.x.title, self.y.title],
                colors=[TICK_RGB],
                radii=_px(0.1),
                show_labels=True,
            ),
            static=True,
        )


def label_row_y(row: int) -> float:
    """View y of a label anchor in row `row` of the margin above the frame (row 0 lowest).

    Labels go there, not inside the frame, because the 0.41 viewer draws lines over label
    boxes: data crossing a label would make it unreadable."""
    return -(20.0 + LABEL_ROW_HEIGHT * row)


def top_margin(rows: int) -> float:
    """The margin above the frame that holds `rows` rows of labels (view units)."""
    return 30.0 + LABEL_ROW_HEIGHT * max(rows, 1)


def _px(points: float):
    import rerun as rr

    return rr.Radius.ui_points(points)


def _inside(points: np.ndarray, w: float, h: float) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    with np.errstate(invalid="ignore"):
        return (x >= 0) & (x <= w) & (y >= 0) & (y <= h)


def _edge_point(a: np.ndarray, b: np.ndarray, w: float, h: float) -> np.ndarray:
    """Where segment a-b (one end inside the rectangle, one outside) crosses the rectangle's edge."""
    inner, outer = (a, b) if _inside(a[None], w, h)[0] else (b, a)
    d = outer - inner
    t = 1.0
    for k, limit in ((0, 0.0), (0, w), (1, 0.0), (1, h)):
        if d[k] != 0.0:
            s = (limit - inner[k]) / d[k]
            if 0.0 <= s < t:
                t = s
    return inner + t * d

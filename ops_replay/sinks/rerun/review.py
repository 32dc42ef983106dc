"""Blueprint pieces for review (issue #11 item 2), shared by the study recordings (ESSCAN,
launch window, Monte Carlo): time axes that show a whole pass or phase, legends placed where
the data are not, and static 2-D charts and heat-map axes for what has no time axis of the
active timeline.

Why static charts: the viewer draws a time series only on the active timeline, and a blueprint
selects one. A study with two time axes (ESSCAN: seconds since injection for the profiles,
the calendar for the year) would land a reviewer on empty views in one tab or the other; its
second axis is drawn here as geometry (line strips, tick labels as labelled points) in a
Spatial2DView, which shows static data on every timeline.

Chart coordinates are "chart units" (the 2-D view's own): the plot area is
``[0, PLOT_W] × [0, PLOT_H]``, y pointing down as in every 2-D view, so a value is drawn at
``PLOT_H − (v − lo)/(hi − lo)·PLOT_H``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .style import BOUND_GREY, Rgb

__all__ = [
    "CORNERS",
    "PLOT_H",
    "PLOT_W",
    "ChartSeries",
    "chart_bounds",
    "colour_bar",
    "duration_axis",
    "image_axes",
    "legend",
    "log_chart",
    "month_ticks",
    "nice_ticks",
    "quiet_corner",
    "sequence_axis",
]

B = rrb.TimeRangeBoundary
CORNERS = ("LeftTop", "RightTop", "LeftBottom", "RightBottom")
PLOT_W = 1000.0
PLOT_H = 420.0
_TICK_LEN = 8.0
_X_LABEL_DY = 16.0  # tick labels this far below the plot area
_Y_LABEL_DX = 48.0  # … and this far left of it
_LEGEND_DY = 26.0
_LEGEND_X = 250.0  # the legend's labels are centred this far right of the plot area
_AXIS_COLOR: Rgb = (150, 150, 150)
_GRID_COLOR: Rgb = (60, 60, 60)
_TEXT_COLOR: Rgb = BOUND_GREY


def _log_text(rec: rr.RecordingStream, path: str, xy, labels) -> None:
    """Static text at 2-D positions (points of radius 0 that show only their labels)."""
    rec.log(
        path,
        rr.Points2D(xy, labels=labels, radii=[0.0], colors=[_TEXT_COLOR], show_labels=True),
        static=True,
    )


_LINE_RADIUS_UI = 1.5
_CORNER_W, _CORNER_H = 0.3, 0.3  # a legend's box, as a fraction of the plot
_FREE_POINTS = 3  # a corner is free if the lines cross it for at most ~1 % of the plot width


# --- time axes and legends of time-series views --------------------------------------------


def duration_axis(start_s: float, end_s: float) -> rrb.TimeAxis:
    """The x axis of a time-series view on a duration timeline showing [start, end] s."""
    return rrb.TimeAxis(
        view_range=rrb.TimeRange(start=B.absolute(seconds=start_s), end=B.absolute(seconds=end_s))
    )


def sequence_axis(first: int, last: int) -> rrb.TimeAxis:
    """The x axis of a time-series view on a sequence timeline showing [first, last]."""
    return rrb.TimeAxis(
        view_range=rrb.TimeRange(start=B.absolute(seq=first), end=B.absolute(seq=last))
    )


def _trace(x: np.ndarray, y: np.ndarray, step: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """Points along the polyline (x, y) in the unit square, at most ``step`` apart: a steep
    line weighs by its length on screen, not by its samples."""
    ok = np.isfinite(x) & np.isfinite(y)
    seg = ok[:-1] & ok[1:]
    if not seg.any():
        return x[ok], y[ok]
    xa, ya, dx, dy = x[:-1][seg], y[:-1][seg], np.diff(x)[seg], np.diff(y)[seg]
    n = np.maximum(1, (np.hypot(dx, dy) / step).astype(int))
    k = np.repeat(np.arange(n.size), n)
    f = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / n[k]
    return xa[k] + dx[k] * f, ya[k] + dy[k] * f


def quiet_corner(
    x: Sequence[np.ndarray],
    y: Sequence[np.ndarray],
    x_range: tuple[float, float],
    y_range: tuple[float, float] | None = None,
) -> str | None:
    """The plot corner (:data:`CORNERS`) the lines ``(x[k], y[k])`` do not cross inside
    ``x_range`` (y spanning ``y_range``, by default the data as the viewer fits them): where
    a legend covers no data; the first such in :data:`CORNERS` order, ``None`` if the lines
    cross every corner (then hide the legend and name the series in the title)."""
    x0, x1 = x_range
    us, vs = [], []
    for xk, yk in zip(x, y, strict=True):
        xk, yk = np.asarray(xk, float), np.asarray(yk, float)
        keep = (xk >= x0) & (xk <= x1)
        us.append(xk[keep])
        vs.append(yk[keep])
    finite = [v[np.isfinite(v)] for v in vs]
    if not sum(v.size for v in finite):
        return CORNERS[0]  # nothing drawn: any corner is free
    if y_range is None:
        y_range = (min(float(v.min()) for v in finite if v.size),
                   max(float(v.max()) for v in finite if v.size))  # fmt: skip
    lo, hi = y_range
    pts_u, pts_v = [], []
    for uk, vk in zip(us, vs, strict=True):
        u = (uk - x0) / max(x1 - x0, 1e-12)
        v = (vk - lo) / (hi - lo) if hi > lo else np.full_like(vk, 0.5)  # flat: mid-height
        tu, tv = _trace(u, v)
        pts_u.append(tu)
        pts_v.append(tv)
    u, v = np.concatenate(pts_u), np.concatenate(pts_v)
    counts = []
    for corner in CORNERS:
        in_x = u <= _CORNER_W if corner.startswith("Left") else u >= 1 - _CORNER_W
        in_y = v >= 1 - _CORNER_H if corner.endswith("Top") else v <= _CORNER_H
        counts.append(int(np.sum(in_x & in_y)))
    best = int(np.argmin(counts))
    return CORNERS[best] if counts[best] <= _FREE_POINTS else None


def legend(corner: str | None) -> rrb.PlotLegend:
    """A legend in ``corner``, or hidden (``None``: one series, named in the view's title)."""
    if corner is None:
        return rrb.PlotLegend(visible=False)
    return rrb.PlotLegend(corner=corner, visible=True)


# --- static charts -------------------------------------------------------------------------


@dataclass(frozen=True)
class ChartSeries:
    """One line of a static chart: x and y (NaN: a gap), its legend name and colour."""

    name: str
    x: np.ndarray
    y: np.ndarray
    color: Rgb


def nice_ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    """Round tick values (1, 2, 5 × 10^k steps) covering [lo, hi] with about ``n`` ticks
    (Heckbert, "Nice numbers for graph labels", Graphics Gems, 1990)."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return np.zeros(0)
    if hi <= lo:
        hi = lo + (abs(lo) if lo else 1.0) * 1e-3 + 1e-12
    raw = (hi - lo) / max(n - 1, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw)
    first = math.floor(lo / step) * step
    last = math.ceil(hi / step) * step
    return np.round(np.arange(first, last + 0.5 * step, step), 10)


def _fmt(v: float, step: float) -> str:
    digits = max(0, -math.floor(math.log10(step))) if step > 0 else 0
    return f"{v:.{digits}f}"


def month_ticks(day_utc_ns: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Positions (day index, 0 = the first date) and labels ("Jan", …) of the first day of
    each month (the year belongs in the title)."""
    days = np.asarray(day_utc_ns).astype("datetime64[ns]").astype("datetime64[D]")
    months = days.astype("datetime64[M]")
    first = np.flatnonzero(np.concatenate([[True], months[1:] != months[:-1]]))
    labels = []
    for i in first:
        text = months[i].item().strftime("%b")
        labels.append(text)
    return first.astype(float), labels


def chart_bounds() -> rrb.VisualBounds2D:
    """The 2-D view's bounds around a chart: the plot area, its tick labels and a margin."""
    return rrb.VisualBounds2D(
        x_range=[-_Y_LABEL_DX - 45.0, PLOT_W + 2 * _LEGEND_X],
        y_range=[-20.0, PLOT_H + _X_LABEL_DY + 45.0],
    )


def _strips(px: np.ndarray, py: np.ndarray) -> list[np.ndarray]:
    """Line strips of the finite runs of (px, py); a lone finite sample becomes a short dash."""
    ok = np.isfinite(px) & np.isfinite(py)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        pts = np.column_stack([px[a:b], py[a:b]])
        if len(pts) == 1:
            pts = np.array([pts[0] - [2.0, 0.0], pts[0] + [2.0, 0.0]])
        out.append(pts)
    return out


def log_chart(
    rec: rr.RecordingStream,
    root: str,
    series: Sequence[ChartSeries],
    *,
    x_range: tuple[float, float],
    x_ticks: tuple[np.ndarray, list[str]],
    y_unit: str,
) -> None:
    """A static line chart under ``root``: ``frame`` (axes, grid), ``x_ticks`` and ``y_ticks``
    (labelled points), ``series/{k}`` (one line strip per series, gaps at NaN) and ``legend``
    (one label per series in its colour, right of the plot area: it never covers the data)."""
    x0, x1 = x_range
    if not x1 > x0:  # one point (a year scan of one day): centred in a span of 1
        x0, x1 = x0 - 0.5, x0 + 0.5
    ys = np.concatenate([np.asarray(s.y, float) for s in series]) if series else np.zeros(0)
    ys = ys[np.isfinite(ys)]
    lo, hi = (float(ys.min()), float(ys.max())) if ys.size else (0.0, 1.0)
    pad = 0.02 * (hi - lo)  # a line at the data's extreme never sits on the frame
    ticks = nice_ticks(lo - pad, hi + pad)
    lo, hi = float(ticks[0]), float(ticks[-1])
    step = float(ticks[1] - ticks[0]) if ticks.size > 1 else 1.0

    def px(x):
        return (np.asarray(x, float) - x0) / (x1 - x0) * PLOT_W

    def py(y):
        return PLOT_H - (np.asarray(y, float) - lo) / (hi - lo) * PLOT_H

    box = np.array([[0, 0], [PLOT_W, 0], [PLOT_W, PLOT_H], [0, PLOT_H], [0, 0]], float)
    grid = [np.array([[0, y], [PLOT_W, y]]) for y in py(ticks)]
    xt, xl = x_ticks
    grid += [np.array([[x, 0], [x, PLOT_H + _TICK_LEN]]) for x in px(xt)]
    rec.log(
        f"{root}/frame",
        rr.LineStrips2D(
            [box, *grid],
            colors=[_AXIS_COLOR] + [_GRID_COLOR] * len(grid),
            radii=[rr.components.Radius.ui_points(1.0)],
            draw_order=0.0,
        ),
        static=True,
    )
    _log_text(
        rec,
        f"{root}/x_ticks",
        np.column_stack([px(xt), np.full(len(xt), PLOT_H + _X_LABEL_DY)]),
        xl,
    )
    _log_text(
        rec,
        f"{root}/y_ticks",
        np.column_stack([np.full(ticks.size, -_Y_LABEL_DX), py(ticks)]),
        [_fmt(t, step) for t in ticks[:-1]] + [f"{_fmt(ticks[-1], step)} {y_unit}"],
    )
    for k, s in enumerate(series):
        strips = _strips(px(s.x), py(s.y))
        if strips:
            rec.log(
                f"{root}/series/{k}",
                rr.LineStrips2D(
                    strips,
                    colors=[s.color],
                    radii=[rr.components.Radius.ui_points(_LINE_RADIUS_UI)],
                    draw_order=10.0 + k,
                ),
                static=True,
            )
    rec.log(
        f"{root}/legend",
        rr.Points2D(
            [[PLOT_W + _LEGEND_X, _LEGEND_DY * (k + 0.5)] for k in range(len(series))],
            labels=[s.name for s in series],
            colors=[s.color for s in series],
            radii=[0.0],
            show_labels=True,
        ),
        static=True,
    )


# --- heat-map axes and colour key ----------------------------------------------------------


def image_axes(
    rec: rr.RecordingStream,
    root: str,
    *,
    width_px: int,
    height_px: int,
    x_ticks: tuple[np.ndarray, list[str]],
    y_ticks: tuple[np.ndarray, list[str]],
    x_title: str,
    y_title: str,
) -> None:
    """Axes beside an image drawn at pixel coordinates [0, width] × [0, height]: a frame,
    tick marks with labelled points below (x) and left of (y) it, and the axis titles. Tick
    positions are in image pixels (x: column, y: row from the top)."""
    w, h = float(width_px), float(height_px)
    d = max(w, h) / 60.0  # tick length and label offsets, in pixels of the image
    box = np.array([[0, 0], [w, 0], [w, h], [0, h], [0, 0]], float)
    xt, xl = x_ticks
    yt, yl = y_ticks
    ticks = [np.array([[x, h], [x, h + d]]) for x in xt]
    ticks += [np.array([[0.0, y], [-d, y]]) for y in yt]
    rec.log(
        f"{root}/frame",
        rr.LineStrips2D(
            [box, *ticks],
            colors=[_AXIS_COLOR],
            radii=[rr.components.Radius.ui_points(1.0)],
            draw_order=20.0,
        ),
        static=True,
    )
    # label offsets: tick labels clear of the frame and of each other at the corner, the x
    # title a line below the tick labels (the labels are drawn at a fixed size on screen)
    _log_text(rec, f"{root}/x_ticks", np.column_stack([xt, np.full(len(xt), h + 2.6 * d)]), xl)
    _log_text(rec, f"{root}/y_ticks", np.column_stack([np.full(len(yt), -4.5 * d), yt]), yl)
    _log_text(
        rec, f"{root}/titles", [[w / 2, h + 6.5 * d], [-4.5 * d, -4.0 * d]], [x_title, y_title]
    )


def colour_bar(
    rec: rr.RecordingStream,
    root: str,
    ramp: np.ndarray,
    *,
    lo: float,
    hi: float,
    unit: str,
    x_px: float,
    height_px: float,
    extra: Sequence[str] = (),
) -> None:
    """A vertical colour key at ``x_px`` (image pixels), ``height_px`` tall: ``ramp`` (N, 3)
    uint8 from ``lo`` (bottom) to ``hi`` (top) as an image, with labelled values, the unit on
    top, and ``extra`` lines of text under the image (e.g. what black means)."""
    n = len(ramp)
    width = max(height_px / 12.0, 1.0)
    img = np.repeat(ramp[::-1][:, None, :], 1, axis=1).astype(np.uint8)  # (N, 1, 3), hi on top
    rec.log(f"{root}/ramp", rr.Image(img, color_model="RGB"), static=True)
    rec.log(
        f"{root}/ramp",
        rr.Transform3D(translation=[x_px, 0.0, 0.0], scale=[width, height_px / n, 1.0]),
        static=True,
    )
    ticks = nice_ticks(lo, hi)
    ticks = ticks[(ticks >= lo - 1e-9) & (ticks <= hi + 1e-9)]
    step = float(ticks[1] - ticks[0]) if ticks.size > 1 else 1.0
    y = height_px - (ticks - lo) / max(hi - lo, 1e-12) * height_px
    _log_text(
        rec,
        f"{root}/labels",
        np.column_stack([np.full(ticks.size, x_px + width * 3.2), y]),
        [_fmt(t, step) for t in ticks],
    )
    # the notes under the image, below the x axis's title of :func:`image_axes` (at
    # h + 6.5 d with d = max(w, h)/60; x_px ≈ the image's width w)
    d = max(x_px, height_px) / 60.0
    below = max(height_px * 1.45, height_px + 10.0 * d)
    pos = [[x_px + width / 2, -height_px / 7.0]] + [
        [x_px / 2, below + k * max(0.12 * height_px, 3.0 * d)] for k in range(len(extra))
    ]
    rec.log(
        f"{root}/key",
        rr.Points2D(
            pos, labels=[unit, *extra], colors=[_TEXT_COLOR], radii=[0.0], show_labels=True
        ),
        static=True,
    )

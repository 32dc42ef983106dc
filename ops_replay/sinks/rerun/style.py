"""Colours and labels of the recordings: legends, palettes, the colour ramp of the images, the
Earth as drawn, and where a plot's legend goes.

One colour per radar filter (:data:`FILTER_COLORS`), one per extrapolation chain
(:data:`CHAIN_COLORS`) and one per pointing chain (:data:`POINTING_CHAIN_COLORS`), the same in
every view of every recording; the hues are the Okabe–Ito colour-blind-safe set (Okabe & Ito,
*Color Universal Design*, 2008) plus a grey and a lavender, all pairwise distinct
(``docs/viewer.md`` has the table). Two-body and J2 extrapolations are told apart by the view
they are in (separate plots), in 3-D by the J2 track being lighter.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

__all__ = [
    "BOUND_LABELS",
    "CHAIN_COLORS",
    "CORNERS",
    "FILTER_COLORS",
    "POINTING_CHAIN_COLORS",
    "Rgb",
    "colormap",
    "earth_km",
    "filter_label",
    "label",
    "legend_corner",
    "lighter",
    "nice_step",
    "plot_legend",
    "source_color",
    "station_color",
    "station_color_of",
    "station_names",
    "time_axis",
    "time_series_view",
    "time_span",
]

Rgb = tuple[int, int, int]

EARTH_COLOR: Rgb = (70, 110, 90)
EARTH_HALF_SIZES_KM = (6378.137, 6378.137, 6356.752)
"""WGS-84 semi-axes in km (b to the metre), for the recordings drawn in km."""

TRUTH_COLOR: Rgb = (250, 250, 250)
"""The truth: its 3-D track and ground track, the vehicle, altitude and speed."""
VEHICLE_COLOR: Rgb = TRUTH_COLOR
BOUND_GREY: Rgb = (200, 200, 200)
IN_VIEW_COLOR = 0x2ECC71FF  # state lanes: visible / in the field of view
OUT_OF_VIEW_COLOR = 0x7F8C8DFF

CHAIN_LABELS = {"ins": "INS", "gains": "GAINS", "truth_start": "truth start"}
MODEL_LABELS = {"two_body": "two-body", "j2": "J2"}
CHAIN_COLORS: dict[str, Rgb] = {
    "ins": (230, 159, 0),  # Okabe–Ito orange
    "gains": (204, 121, 167),  # Okabe–Ito reddish purple
    "truth_start": (180, 180, 180),  # grey: the extrapolation of the true initial state
}
"""Extrapolation chains (the navigation chains' states extrapolated by TRAJEX)."""
POINTING_CHAIN_COLORS: dict[str, Rgb] = {
    "chain1": (240, 228, 66),  # Okabe–Ito yellow
    "chain2": (160, 130, 255),  # lavender
}
"""The stations' antenna pointing chains (prioritised sources)."""
J2_MIX = 0.5  # 3-D only: a J2 track is its chain's colour this far towards white
FALLBACK_COLORS: list[Rgb] = [(241, 196, 15), (46, 204, 113), (236, 112, 99), (93, 173, 226)]
STATION_PALETTE: list[Rgb] = [
    (231, 76, 60),
    (46, 204, 113),
    (52, 152, 219),
    (241, 196, 15),
    (155, 89, 182),
    (26, 188, 156),
    (230, 126, 34),
    (236, 240, 241),
    (149, 165, 166),
]
STATION_COLORS: list[Rgb] = [*STATION_PALETTE[:7], (240, 130, 190), STATION_PALETTE[8]]
"""The coast's stations: the palette with pink for its near-white (white is the truth)."""
CASE_PALETTE: list[Rgb] = [
    STATION_PALETTE[0],
    STATION_PALETTE[2],
    STATION_PALETTE[1],
    *STATION_PALETTE[3:],
]
"""The ESSCAN cases' colours: the station palette with blue before green."""

FILTER_LABELS = {"lkf_ca": "LKF CA", "lkf_polar": "LKF polar", "ekf": "EKF"}
FILTER_COLORS: dict[str, Rgb] = {
    "lkf_ca": (86, 180, 233),  # Okabe–Ito sky blue
    "lkf_polar": (235, 70, 40),  # vermillion, redder than Okabe–Ito's (apart from INS orange)
    "ekf": (0, 158, 115),  # Okabe–Ito bluish green
}
BOUND_MIX = 0.55  # ±3σ and χ² companions: the value's colour this far towards white
BOUND_LABELS = {
    "_plus3sigma": "+3σ",
    "_minus3sigma": "−3σ",
    "_3sigma": "3σ",
    "_lower95": "χ² 2.5 %",
    "_upper95": "χ² 97.5 %",
}
"""Legend of a companion series, by its path suffix (:mod:`.paths`: PLUS_3SIGMA, …)."""

NO_SOURCE_COLOR: Rgb = (127, 140, 141)
SOURCE_PALETTE: list[Rgb] = [
    (52, 152, 219),
    (230, 126, 34),
    (46, 204, 113),
    (155, 89, 182),
    (241, 196, 15),
    (231, 76, 60),
    (26, 188, 156),
    (236, 112, 99),
]

_VIRIDIS_ANCHORS = np.array(
    [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], float
)


def earth_km() -> rr.Ellipsoids3D:
    """The WGS-84 Earth of the recordings drawn in km: a wireframe ellipsoid at the origin."""
    return rr.Ellipsoids3D(
        half_sizes=[EARTH_HALF_SIZES_KM],
        colors=[EARTH_COLOR],
        fill_mode=rr.components.FillMode.MajorWireframe,
    )


def source_color(source: str) -> Rgb | None:
    """The colour of a pointing source: its filter's for ``"radar:{S}:{filter}"``, its chain's
    for ``"{chain}_{model}"`` (e.g. ``"gains_j2"``); None for any other."""
    if source.startswith("radar:"):
        return FILTER_COLORS.get(source.split(":")[-1])
    for chain in sorted(CHAIN_COLORS, key=len, reverse=True):
        if source.startswith(chain + "_"):
            return CHAIN_COLORS[chain]
    return None


CORNERS = ("RightTop", "LeftTop", "RightBottom", "LeftBottom")
"""Legend corners, in the order of preference when two are equally empty."""


def legend_corner(
    series: Iterable[tuple[np.ndarray, np.ndarray]],
    t_range_s: tuple[float, float],
    box: float = 0.3,
    n_grid: int = 400,
) -> str:
    """The corner of a plot whose box (``box`` of the width by ``box`` of the height) the lines
    cross least: each series ``(t_s, y)`` is sampled at ``n_grid`` even times of ``t_range_s``
    (linear between its samples, nothing outside its span), the y extent being that of the
    finite values in the range (as the viewer's automatic y axis). Ties: :data:`CORNERS`."""
    t0, t1 = float(t_range_s[0]), float(t_range_s[1])
    grid = np.linspace(t0, t1, n_grid)
    xs, ys = [], []
    for t_s, y in series:
        t_s, y = np.asarray(t_s, dtype=np.float64), np.asarray(y, dtype=np.float64)
        ok = np.isfinite(y) & np.isfinite(t_s)
        if ok.sum() == 0:
            continue
        t_s, y = t_s[ok], y[ok]
        inside = (grid >= t_s[0]) & (grid <= t_s[-1])
        if ok.sum() == 1:
            inside = np.abs(grid - t_s[0]) <= (t1 - t0) / n_grid
        xs.append(grid[inside])
        ys.append(np.interp(grid[inside], t_s, y))
    if not xs:
        return CORNERS[0]
    x, y = np.concatenate(xs), np.concatenate(ys)
    span = max(t1 - t0, 1e-12)
    lo, hi = float(np.min(y)), float(np.max(y))
    u = (x - t0) / span
    v = (y - lo) / (hi - lo) if hi > lo else np.full_like(y, 0.5)
    left, right, bottom, top = u <= box, u >= 1 - box, v <= box, v >= 1 - box
    counts = {
        "RightTop": int(np.sum(right & top)),
        "LeftTop": int(np.sum(left & top)),
        "RightBottom": int(np.sum(right & bottom)),
        "LeftBottom": int(np.sum(left & bottom)),
    }
    return min(CORNERS, key=lambda c: (counts[c], CORNERS.index(c)))


def nice_step(length: float) -> float:
    """The largest 1, 2 or 5 × 10ⁿ not above ``length`` (> 0): a round scale-bar length."""
    exp = np.floor(np.log10(length))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**exp <= length:
            return float(m * 10.0**exp)
    return float(10.0**exp)


def lighter(color: Rgb, mix: float = BOUND_MIX) -> Rgb:
    """``color`` moved ``mix`` of the way towards white."""
    return tuple(round(c + (255 - c) * mix) for c in color)  # type: ignore[return-value]


def label(chain: str, model: str) -> str:
    """Legend name of an extrapolation, e.g. ``"INS / two-body"``."""
    return f"{CHAIN_LABELS.get(chain, chain)} / {MODEL_LABELS.get(model, model)}"


def filter_label(name: str) -> str:
    return FILTER_LABELS.get(name, name)


def station_color(index: int) -> Rgb:
    return STATION_COLORS[index % len(STATION_COLORS)]


def station_color_of(station_ids: list[str], station: str) -> Rgb:
    """A station's colour by its place among ``station_ids``; one past the end if absent."""
    order = {sid: i for i, sid in enumerate(station_ids)}
    return station_color(order.get(station, len(order)))


def station_names(stations: Iterable) -> dict[str, str]:
    """``{id: name}`` of station tracks."""
    return {s.id: s.name for s in stations}


def colormap(x: np.ndarray) -> np.ndarray:
    """A perceptual ramp (viridis anchors, linear between them) for x in [0, 1]; NaN → black.
    (H, W, 3) uint8."""
    anchors = _VIRIDIS_ANCHORS
    ok = np.isfinite(x)
    u = np.clip(np.where(ok, x, 0.0), 0.0, 1.0) * (len(anchors) - 1)
    k = np.minimum(u.astype(int), len(anchors) - 2)
    f = (u - k)[..., None]
    rgb = anchors[k] * (1 - f) + anchors[k + 1] * f
    rgb[~ok] = 0.0
    return rgb.astype(np.uint8)


# --------------------------------------------------------------------------------------------
# Time-series views: the whole pass or phase on the x axis, the legend where the lines are not
# --------------------------------------------------------------------------------------------

Series = tuple[np.ndarray, np.ndarray]
"""``(t_s, values)`` of one plotted line, as logged."""


def time_span(*t_arrays: np.ndarray) -> tuple[float, float]:
    """First and last finite time of any of ``t_arrays`` (s); ValueError when none has one."""
    finite = [np.asarray(t, dtype=np.float64) for t in t_arrays]
    finite = [t[np.isfinite(t)] for t in finite]
    finite = [t for t in finite if t.size]
    if not finite:
        raise ValueError("no finite time")
    return float(min(t.min() for t in finite)), float(max(t.max() for t in finite))


def _clipped(series: list[Series], span_s: tuple[float, float]) -> list[Series]:
    out = []
    for t, v in series:
        t = np.asarray(t, dtype=np.float64)
        keep = (t >= span_s[0]) & (t <= span_s[1])
        out.append((t[keep], np.asarray(v)[keep]))
    return out


def time_axis(span_s: tuple[float, float]) -> rrb.TimeAxis:
    """An x axis showing exactly ``span_s`` of a duration timeline (absolute seconds), whatever
    the cursor (Rerun 0.41's default shows about a minute around it)."""
    b = rrb.TimeRangeBoundary
    return rrb.TimeAxis(
        view_range=rrb.TimeRange(
            start=b.absolute(seconds=span_s[0]), end=b.absolute(seconds=span_s[1])
        )
    )


def plot_legend(
    series: list[Series], span_s: tuple[float, float], legend: bool = True
) -> rrb.PlotLegend:
    """Hidden for a single line or without ``legend`` (the view's title names what is drawn),
    else in :func:`legend_corner`."""
    if len(series) <= 1 or not legend:
        return rrb.PlotLegend(visible=False)
    return rrb.PlotLegend(corner=legend_corner(series, span_s))


def time_series_view(
    origin: str,
    name: str,
    series: list[Series],
    span_s: tuple[float, float] | None = None,
    contents: list[str] | None = None,
    legend: bool = True,
    only_on: str | None = None,
) -> rrb.TimeSeriesView:
    """A time-series view over ``span_s`` (default: the span of ``series``) with its legend
    placed by :func:`plot_legend` (``legend=False``: hidden); ``series`` are the lines it draws,
    as logged. ``only_on`` (a timeline): the data outside ``span_s`` are not drawn at all, so
    the y axis fits what is inside (e.g. the coast part of a flight to separation)."""
    span = span_s if span_s is not None else time_span(*(t for t, _ in series))
    extra: dict = {} if contents is None else {"contents": contents}
    if only_on is not None:  # draw (and fit the y axis to) the data inside span_s only
        b = rrb.TimeRangeBoundary
        extra["time_ranges"] = rrb.VisibleTimeRange(
            only_on, start=b.absolute(seconds=span[0]), end=b.absolute(seconds=span[1])
        )
        series = [(t, v) for t, v in _clipped(series, span)]
    return rrb.TimeSeriesView(
        origin=origin,
        name=name,
        axis_x=time_axis(span),
        plot_legend=plot_legend(series, span, legend),
        **extra,
    )

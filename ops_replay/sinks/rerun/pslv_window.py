"""The PSLV-C25 launch-window study's recording (``pslv_window``):
:class:`~ops_replay.products.pslv_window.WindowProducts` to a ``.rrd`` with its default
blueprint.

Stream and identity as every recording (:mod:`.stream`); only the recording name is sent as a
property. Timelines:

- ``launch_day``: sequence, 1 = the window's first day;
- ``flight_time``: duration, seconds since lift-off (the reference day's burn in 3-D).

Entity paths (:mod:`.paths`)::

    /map/ground_track/{date}           static GeoLineStrings, burn-out → end of the day's arc
    /map/ignition_points               static GeoPoints, one per day (and on launch_day)
    /map/separation_points             static GeoPoints, one per day (and on launch_day)
    /map/ships/{ship}                  static GeoPoints, the chosen position
    /map/ships/{ship}/track            static GeoLineStrings: per-day positions (reposition)
    /map/ships/{ship}/coverage_{event} static GeoLineStrings: the circle where the event's
                                       altitude is seen at the mask elevation
    /heatmap/{event}                   static Image: worst-day elevation over the ship's box
                                       (rows: latitude, north at the top; columns: longitude)
    /heatmap/{event}/worst_el_deg      static DepthImage of the values (deg, NaN = none)
    /heatmap/{event}/axes/…            static 2-D axes: longitude, latitude ticks (deg)
    /heatmap/{event}/key/…             static colour key: elevation (deg), what dimmed means
    /days/{quantity}                   Scalars on launch_day (times, elements, perigee, AOP)
    /days/ships/{ship}/{event}/{q}     Scalars on launch_day: el_deg, margin_before_s, …
    /world/earth                       static Ellipsoids3D (km, ECEF)
    /world/burns/{date}                static LineStrips3D, each day's powered arc (ECEF km)
    /world/vehicle                     Points3D on flight_time (reference day, ECEF km)
    /world/thrust                      Arrows3D on flight_time: the thrust direction (burn)
    /notes                             static TextDocument: assumptions and the shortfall, if any
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...core.ground_track import split_at_antimeridian
from ...core.ship_placement import coverage_circle
from ...products.pslv_window import EVENTS, ShipPlacement, WindowProducts
from . import coastlines, paths, review, style
from .stream import (
    FLIGHT_TIME,
    duration_column,
    log_series,
    recording_writer,
    send_recording_name,
    sequence_column,
)
from .style import Rgb

__all__ = ["LAUNCH_DAY", "LAUNCH_UTC", "blueprint", "heatmap_rgb", "write_recording"]

LAUNCH_DAY = "launch_day"
"""A sequence: the launch day's number in the window, 1…N."""
LAUNCH_UTC = "launch_utc"
"""A timestamp: the launch day's lift-off (UTC); the per-day plots read in dates on it, and the
recording opens on it."""
_DAY_PAD_S = 43200.0  # half a day either side of the first and last lift-off
_DEG = math.degrees(1.0)
_KM = 1e-3
_THRUST_ARROW_KM = 800.0
_VEHICLE_RADIUS_KM = 60.0
_VEHICLE_COLOR: Rgb = (255, 255, 255)
_THRUST_COLOR: Rgb = (255, 120, 0)
_SHOW_BURN_FROM_S = 60.0  # the reference day in 3-D from this long before ignition
_EVENT_COLORS: dict[str, Rgb] = {"ignition": (231, 76, 60), "separation": (52, 152, 219)}
_SHIP_COLORS: list[Rgb] = [(241, 196, 15), (46, 204, 113)]


def _day_color(k: int, n: int) -> Rgb:
    f = k / max(n - 1, 1)
    return (int(70 + 185 * f), int(130 - 60 * f), int(230 - 180 * f))


def _ship_color(i: int) -> Rgb:
    return _SHIP_COLORS[i % len(_SHIP_COLORS)]


def _grid_values(s: ShipPlacement, event: str) -> np.ndarray:
    """Worst-day elevation (deg) as (n_lat, n_lon), north at the top."""
    return (s.worst_el_rad[event] * _DEG).reshape(s.n_lat, s.n_lon)[::-1]


def heatmap_rgb(s: ShipPlacement, event: str) -> np.ndarray:
    """The coverage heat map: worst-day elevation from 0° to its maximum, dimmed where below
    the mask, the chosen candidate marked white."""
    el = _grid_values(s, event)
    top = max(float(np.nanmax(el)), 1e-6)
    rgb = style.colormap(np.clip(el, 0.0, None) / top).astype(float)
    rgb[el <= s.min_elevation_rad * _DEG] *= 0.35
    i, j = divmod(s.chosen, s.n_lon)
    rgb[s.n_lat - 1 - i, j] = 255.0
    return rgb.astype(np.uint8)


def _days_index(n: int) -> np.ndarray:
    return np.arange(1, n + 1)


def _day_columns(p: WindowProducts, ok: np.ndarray | None = None) -> list[rr.TimeColumn]:
    """``launch_day`` and ``launch_utc`` of every day (or of the days ``ok``)."""
    n = len(p.days)
    ok = np.ones(n, bool) if ok is None else ok
    utc = np.array([d.liftoff_utc_ns for d in p.days], dtype=np.int64)[ok]
    return [
        sequence_column(LAUNCH_DAY, _days_index(n)[ok]),
        rr.TimeColumn(LAUNCH_UTC, timestamp=utc.astype("datetime64[ns]")),
    ]


def _series(rec, p: WindowProducts, entity: str, values, name: str, color: Rgb) -> None:
    """Scalars on launch_day and launch_utc, one per day; NaN days are not logged."""
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(v)
    log_series(rec, entity, _day_columns(p, ok), v[ok], name=name, color=color)


def _event_points(p: WindowProducts, ev: str) -> np.ndarray:
    return np.array([[getattr(d, f"{ev}_lat_deg"), getattr(d, f"{ev}_lon_deg")] for d in p.days])


def _log_map(rec: rr.RecordingStream, p: WindowProducts) -> None:
    n = len(p.days)
    for k, d in enumerate(p.days):
        rec.log(
            paths.day_ground_track(d.date),
            rr.GeoLineStrings(
                lat_lon=split_at_antimeridian(d.lat_deg, d.lon_deg),
                radii=[rr.components.Radius.ui_points(1.5)],
                colors=[_day_color(k, n)],
            ),
            static=True,
        )
    for ev in EVENTS:
        rec.log(
            paths.event_points(ev),
            rr.GeoPoints(
                lat_lon=_event_points(p, ev),
                radii=[rr.components.Radius.ui_points(5.0)],
                colors=[_EVENT_COLORS[ev]],
            ),
            static=True,
        )
    for i, s in enumerate(p.ships):
        color = _ship_color(i)
        rec.log(
            paths.ship(s.ship),
            rr.GeoPoints(
                lat_lon=[[s.chosen_lat_deg, s.chosen_lon_deg]],
                radii=[rr.components.Radius.ui_points(9.0)],
                colors=[color],
            ),
            static=True,
        )
        if s.track is not None:
            rec.log(
                paths.ship_track(s.ship),
                rr.GeoLineStrings(
                    lat_lon=[np.column_stack([s.lat_deg[s.track], s.lon_deg[s.track]])],
                    radii=[rr.components.Radius.ui_points(1.0)],
                    colors=[color],
                ),
                static=True,
            )
        for ev in s.events:
            alt = float(np.mean([getattr(d, f"{ev}_alt_m") for d in p.days]))
            circle = coverage_circle(s.chosen_lat_deg, s.chosen_lon_deg, alt, s.min_elevation_rad)
            rec.log(
                paths.ship_coverage(s.ship, ev),
                rr.GeoLineStrings(
                    lat_lon=split_at_antimeridian(circle[:, 0], circle[:, 1]),
                    radii=[rr.components.Radius.ui_points(1.5)],
                    colors=[color],
                ),
                static=True,
            )


def _log_heatmaps(rec: rr.RecordingStream, p: WindowProducts) -> None:
    for ev in EVENTS:
        ship = next((s for s in p.ships if ev in s.events), None)
        if ship is None:
            continue
        rec.log(paths.heatmap(ev), rr.Image(heatmap_rgb(ship, ev), color_model="RGB"), static=True)
        _log_heatmap_axes(rec, ship, ev)
        rec.log(
            paths.heatmap_values(ev),
            rr.DepthImage(
                _grid_values(ship, ev).astype(np.float32),
                meter=1.0,
                colormap=rr.components.Colormap.Viridis,
            ),
            static=True,
        )


def _log_heatmap_axes(rec: rr.RecordingStream, s: ShipPlacement, event: str) -> None:
    """Longitude and latitude ticks beside the heat map, its colour key (worst-day elevation,
    0° to the maximum as :func:`heatmap_rgb` scales it) and what dimmed and white mean."""
    lats = s.lat_deg.reshape(s.n_lat, s.n_lon)[:, 0]
    lons = s.lon_deg.reshape(s.n_lat, s.n_lon)[0, :]

    def ticks(values: np.ndarray) -> np.ndarray:
        t = review.nice_ticks(float(values.min()), float(values.max()), 5)
        return t[(t >= values.min()) & (t <= values.max())]

    lon_t, lat_t = ticks(lons), ticks(lats)
    cols = np.interp(lon_t, lons, np.arange(s.n_lon, dtype=float)) + 0.5
    rows = s.n_lat - 1 - np.interp(lat_t, lats, np.arange(s.n_lat, dtype=float)) + 0.5
    review.image_axes(
        rec,
        paths.heatmap_axes(event),
        width_px=s.n_lon,
        height_px=s.n_lat,
        x_ticks=(cols, [f"{v:g}°" for v in lon_t]),
        y_ticks=(rows, [f"{v:g}°" for v in lat_t]),
        x_title="longitude (deg E)",
        y_title="latitude (deg N)",
    )
    top = max(float(np.nanmax(_grid_values(s, event))), 1e-6)
    review.colour_bar(
        rec,
        paths.heatmap_key(event),
        style.colormap(np.linspace(0.0, 1.0, 256)),
        lo=0.0,
        hi=top,
        unit=f"worst-day {event} elevation (deg)",
        x_px=s.n_lon * 1.04,
        height_px=float(s.n_lat),
        extra=[
            f"dimmed: at or below the {s.min_elevation_rad * _DEG:g}° mask",
            f"white: the chosen position of {s.ship}",
        ],
    )


def _day_rows(p: WindowProducts) -> list[tuple[str, list[float], str, Rgb]]:
    """The per-day series: (leaf under /days, values per day, legend, colour)."""
    ds = p.days
    grey, red, blue = style.BOUND_GREY, _EVENT_COLORS["ignition"], _EVENT_COLORS["separation"]
    return [
        (
            paths.REQUIRED_AOP_DEG,
            [d.required_aop_rad * _DEG for d in ds],
            "required AOP (deg)",
            grey,
        ),
        (paths.CUTOFF_ARGP_DEG, [d.cutoff.argp_rad * _DEG for d in ds], "cut-off AOP (deg)", red),
        (paths.T_IGNITION_S, [d.t_ignition_s for d in ds], "PS4 ignition (s)", red),
        (paths.T_CUTOFF_S, [d.t_cutoff_s for d in ds], "cut-off (s)", grey),
        (paths.T_SEPARATION_S, [d.t_separation_s for d in ds], "separation (s)", blue),
        (paths.COAST_S, [d.t_ignition_s - d.t_burnout_s for d in ds], "coast (s)", red),
        (
            paths.CUTOFF_PERIGEE_HEIGHT_KM,
            [d.cutoff.perigee_height_m / 1e3 for d in ds],
            "cut-off perigee height (km)",
            red,
        ),
        (
            paths.CUTOFF_INCLINATION_DEG,
            [d.cutoff.i_rad * _DEG for d in ds],
            "cut-off inclination (deg)",
            red,
        ),
        (
            paths.CUTOFF_RAAN_DEG,
            [d.cutoff.raan_rad * _DEG for d in ds],
            "cut-off RAAN (deg)",
            red,
        ),
    ]


def _ship_rows(p: WindowProducts, s: ShipPlacement, ev: str) -> list[tuple[str, list, str]]:
    """A ship's per-day series of an event: (leaf, values per day, what)."""
    rows_c = sorted(
        (c for c in p.coverage if c.ship == s.ship and c.event == ev), key=lambda c: c.day_index
    )
    return [
        (paths.EL_DEG, [c.el_rad * _DEG for c in rows_c], "el (deg)"),
        (paths.RANGE_KM, [c.range_m / 1e3 for c in rows_c], "range (km)"),
        (paths.MARGIN_BEFORE_S, [c.margin_before_s for c in rows_c], "margin before (s)"),
        (paths.MARGIN_AFTER_S, [c.margin_after_s for c in rows_c], "margin after (s)"),
    ]


def _log_days(rec: rr.RecordingStream, p: WindowProducts) -> None:
    rows = _day_rows(p)
    for leaf, values, label, color in rows:
        _series(rec, p, paths.day_series(leaf), values, label, color)
    # Ignition / separation points on the day timeline too (a moving marker on the map).
    for ev in EVENTS:
        rec.send_columns(
            paths.event_point_today(ev),
            indexes=_day_columns(p),
            columns=rr.GeoPoints.columns(positions=_event_points(p, ev)),
        )
    for i, s in enumerate(p.ships):
        color = _ship_color(i)
        for ev in s.events:
            for leaf, values, what in _ship_rows(p, s, ev):
                c = style.lighter(color) if leaf == paths.MARGIN_AFTER_S else color
                _series(
                    rec, p, paths.ship_day(s.ship, ev, leaf), values, f"{s.ship} {ev} {what}", c
                )


def _log_world(rec: rr.RecordingStream, p: WindowProducts) -> None:
    rec.log(paths.EARTH, style.earth_km(), static=True)
    n = len(p.days)
    for k, d in enumerate(p.days):
        sel = (d.t_s >= d.t_ignition_s) & (d.t_s <= d.t_cutoff_s)
        rec.log(
            paths.burn(d.date),
            rr.LineStrips3D([d.r_ecef_m[sel] * _KM], colors=[_day_color(k, n)]),
            static=True,
        )
    if p.reference_day < 0:
        return
    d = p.days[p.reference_day]
    sel = d.t_s >= d.t_ignition_s - _SHOW_BURN_FROM_S
    idx = [duration_column(FLIGHT_TIME, d.t_s[sel])]
    r_km = d.r_ecef_m[sel] * _KM
    rec.log(
        paths.WINDOW_VEHICLE,
        rr.Points3D.from_fields(radii=[_VEHICLE_RADIUS_KM], colors=[_VEHICLE_COLOR]),
        static=True,
    )
    rec.send_columns(paths.WINDOW_VEHICLE, indexes=idx, columns=rr.Points3D.columns(positions=r_km))
    rec.log(paths.THRUST, rr.Arrows3D.from_fields(colors=[_THRUST_COLOR]), static=True)
    rec.send_columns(
        paths.THRUST,
        indexes=idx,
        columns=rr.Arrows3D.columns(
            origins=r_km, vectors=d.thrust_dir_ecef[sel] * _THRUST_ARROW_KM
        ),
    )


def _log_notes(rec: rr.RecordingStream, p: WindowProducts) -> None:
    s = p.summary.model_dump()
    lines = list(s.get("assumptions", []))
    for pos in s.get("ships", {}).get("positions", []):
        if "shortfall" in pos:
            lines.append(f"SHORTFALL {pos['ship']}: {pos['shortfall']['reason']}")
    pe = s.get("perigee")
    if pe:
        lines.append(f"perigee {pe['min_km']}–{pe['max_km']} km: {pe['note']}")
    # a document, not a log: a text log view lists no static rows (Rerun 0.41)
    text = "\n".join(f"- {line}" for line in lines) or "- (no notes)"
    rec.log(paths.NOTES, rr.TextDocument(text, media_type="text/markdown"), static=True)


def send_all(rec: rr.RecordingStream, p: WindowProducts) -> None:
    send_recording_name(rec, p.info)
    _log_map(rec, p)
    coastlines.log_window_map(rec, p, _ship_color)
    _log_heatmaps(rec, p)
    _log_days(rec, p)
    _log_world(rec, p)
    _log_notes(rec, p)


# --- blueprint -----------------------------------------------------------------------------


def map_view() -> rrb.View:
    """Every day's ground track, ignition and separation points, ships and coverage circles."""
    return rrb.MapView(origin=paths.MAP, name="Launch window map", zoom=coastlines.MAP_ZOOM)


def heatmap_views(p: WindowProducts) -> rrb.Container:
    """One coverage heat map per event (worst-day elevation over the ship's box)."""
    views = [
        rrb.Spatial2DView(
            origin=paths.heatmap(ev),
            contents=[
                paths.include(paths.heatmap(ev)),
                paths.include_subtree(paths.heatmap_axes(ev)),
                paths.include_subtree(paths.heatmap_key(ev)),
            ],
            name=f"{ev}: worst-day elevation over the ship's box (deg)",
        )
        for ev in EVENTS
        if any(ev in s.events for s in p.ships)
    ]
    return rrb.Horizontal(*views, name="Coverage heat maps")


def _day_view(p: WindowProducts, origin: str, name: str, ys: list, contents=None) -> rrb.View:
    """A per-day view over every launch day, its legend where the data are not (hidden for
    one series, or when the lines cross every corner: the title names them)."""
    n = len(p.days)
    x = _days_index(n).astype(float)
    ys = [np.asarray(y, float) for y in ys]
    corner = review.quiet_corner([x[: y.size] for y in ys], ys, (1.0, float(n)))
    corner = corner if len(ys) > 1 else None
    kw = {} if contents is None else {"contents": contents}
    return rrb.TimeSeriesView(
        origin=origin,
        name=name,
        axis_x=style.time_axis(
            (
                p.days[0].liftoff_utc_ns / 1e9 - _DAY_PAD_S,
                p.days[-1].liftoff_utc_ns / 1e9 + _DAY_PAD_S,
            )
        ),
        plot_legend=review.legend(corner),
        **kw,
    )


def day_views(p: WindowProducts) -> rrb.Container:
    """The per-day table as time series on the launch_day timeline, every day shown."""
    rows = {leaf: values for leaf, values, _, _ in _day_rows(p)}

    def day(*leaves: str) -> list[str]:
        return [paths.relative(paths.DAYS, paths.day_series(leaf)) for leaf in leaves]

    def vals(*leaves: str) -> list:
        return [rows[leaf] for leaf in leaves]

    aop = (paths.REQUIRED_AOP_DEG, paths.CUTOFF_ARGP_DEG)
    times = (paths.T_IGNITION_S, paths.T_CUTOFF_S, paths.T_SEPARATION_S)
    views = [
        _day_view(p, paths.DAYS, "AOP: required (grey), cut-off (red), deg", vals(*aop), day(*aop)),
        _day_view(
            p,
            paths.DAYS,
            "Event times from lift-off: PS4 ignition (red), cut-off (grey), separation (blue), s",
            vals(*times),
            day(*times),
        ),
        _day_view(
            p,
            paths.day_series(paths.CUTOFF_PERIGEE_HEIGHT_KM),
            "Cut-off perigee height (km)",
            vals(paths.CUTOFF_PERIGEE_HEIGHT_KM),
        ),
    ]
    for s in p.ships:
        for ev in s.events:
            base = paths.ship_day(s.ship, ev)
            ship_rows = {leaf: values for leaf, values, _ in _ship_rows(p, s, ev)}
            views.append(
                _day_view(
                    p,
                    paths.ship_day(s.ship, ev, paths.EL_DEG),
                    f"{s.ship} elevation at {ev} (deg)",
                    [ship_rows[paths.EL_DEG]],
                )
            )
            margins = (paths.MARGIN_BEFORE_S, paths.MARGIN_AFTER_S)
            views.append(
                _day_view(
                    p,
                    base,
                    f"{s.ship} {ev}: margin before (dark), after (light), s",
                    [ship_rows[leaf] for leaf in margins],
                    [paths.relative(base, paths.ship_day(s.ship, ev, leaf)) for leaf in margins],
                )
            )
    return rrb.Grid(*views, grid_columns=3, name="Per launch day")


def world_view() -> rrb.View:
    """The burns in 3-D (ECEF, static: shown on every timeline), the reference day's vehicle
    and thrust direction (on flight_time)."""
    return rrb.Spatial3DView(
        origin=paths.WORLD,
        name="PS4 burns, every day (ECEF km); the reference day's vehicle moves on flight_time",
    )


def blueprint(p: WindowProducts) -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Tabs(
            map_view(),
            heatmap_views(p),
            day_views(p),
            world_view(),
            rrb.TextDocumentView(origin=paths.NOTES, name="Notes"),
            active_tab=0,
        ),
        rrb.TimePanel(timeline=LAUNCH_UTC, state="collapsed", play_state="paused"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(send_all, blueprint)
"""Write the products to ``rrd_path`` (blueprint embedded); ``viewer`` "spawn"/"serve" as the
coast recording (loopback only), after the file is complete."""

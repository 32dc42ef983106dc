"""The coast study's recording (``pslv_coast``): :class:`~ops_replay.products.CoastProducts` to a
``.rrd`` with its default blueprint; radar tracking through :mod:`.tracking`.

Whole arrays go through ``send_columns``; what does not change is logged ``static=True``.
Timelines on every temporal column: ``flight_time`` and ``utc`` (:mod:`.stream`). Entity
paths (:mod:`.paths`; the 3-D world is ECEF in metres):

- ``/world``: the WGS-84 Earth (static ellipsoid), the stations (Points3D, label = name;
  static unless the station moves, then on the truth grid), the truth's track (static line
  strip) and the vehicle (one row per truth sample), each extrapolation's track;
- ``/map``: the ground track (static, split at ±180°), the stations, the vehicle;
- ``/series``: altitude (km) and inertial speed; each extrapolation's error (m); per station
  the elevation and range rate at every sample (below 0 is informative), the azimuth and range
  at the visible samples only; the pointing error (deg) if pointed from each extrapolation, at
  the PointingError's samples;
- ``/visibility/{ID}``: StateChange "in view"/"out of view" at the first sample and at each
  refined AOS/LOS, static StateConfiguration; ``/events``: TextLog;
- the ``scenario`` recording property (name, hash, seed, study, description, lift-off).

Series entities carry a static ``SeriesLines`` (name and colour) for a readable legend.

Default blueprint (:func:`blueprint`): without tracking, the overview alone (3-D and map on the
left; plot tabs, visibility lanes and events on the right). With tracking, top-level tabs:
"Overview" (active), one "Radar {S}" tab per radar station and "Pointing" (:mod:`.tracking`).

:func:`write_recording` writes the file, then optionally streams to a viewer
(:func:`ops_replay.sinks.rerun.stream.write_streams`).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...core.constants import WGS84
from ...core.ground_track import split_at_antimeridian
from ...products import CoastProducts, RunInfo, StationTrack, Window
from . import coastlines, paths, style, tracking
from .stream import (
    FLIGHT_TIME,
    flight_series,
    recording_writer,
    send_properties,
    time_columns,
)
from .style import Rgb

__all__ = ["NOT_VISIBLE", "VISIBLE", "blueprint", "visibility_changes", "write_recording"]

VISIBLE = "in view"
NOT_VISIBLE = "out of view"

_EARTH_HALF_SIZES_M = (WGS84.a_m, WGS84.a_m, WGS84.b_m)
_VEHICLE_RADIUS_M = 50e3  # visible at Earth scale
_STATION_RADIUS_M = 40e3
_LINE_RADIUS = rr.components.Radius.ui_points(1.5)
_GROUND_TRACK_RADIUS = rr.components.Radius.ui_points(2.0)
_MAP_POINT_RADIUS = rr.components.Radius.ui_points(6.0)


def extrapolation_color(products: CoastProducts, chain: str, model: str) -> Rgb:
    """A chain's hue (a fallback by its place among the chains); its later models lighter."""
    chains = sorted({e.chain for e in products.extrapolations})
    models = sorted({e.model for e in products.extrapolations})
    base = style.CHAIN_COLORS.get(chain) or style.FALLBACK_COLORS[chains.index(chain) % 4]
    k = models.index(model) if model in models else 0
    return style.lighter(base, min(0.45 * k, 0.8))


# --------------------------------------------------------------------------------------------
# Logging: one small function per entity family
# --------------------------------------------------------------------------------------------


def _log_earth(rec: rr.RecordingStream) -> None:
    rec.log(
        paths.EARTH,
        rr.Ellipsoids3D(
            half_sizes=[_EARTH_HALF_SIZES_M],
            centers=[(0.0, 0.0, 0.0)],
            colors=[style.EARTH_COLOR],
            fill_mode=rr.components.FillMode.MajorWireframe,
            labels=["Earth (WGS-84)"],
            show_labels=False,
        ),
        static=True,
    )


def _log_truth(rec: rr.RecordingStream, products: CoastProducts) -> None:
    truth, info = products.truth, products.info
    rec.log(
        paths.TRUTH_TRACK,
        rr.LineStrips3D([truth.r_ecef_m], radii=[_LINE_RADIUS], colors=[style.TRUTH_COLOR]),
        static=True,
    )
    rec.log(
        paths.TRUTH_VEHICLE,
        rr.Points3D.from_fields(
            radii=[_VEHICLE_RADIUS_M], colors=[style.VEHICLE_COLOR], labels=["vehicle"]
        ),
        static=True,
    )
    rec.send_columns(
        paths.TRUTH_VEHICLE,
        indexes=time_columns(info, truth.t_s),
        columns=rr.Points3D.columns(positions=truth.r_ecef_m),
    )


def _log_extrapolation_tracks(rec: rr.RecordingStream, products: CoastProducts) -> None:
    for ex in products.extrapolations:
        rec.log(
            paths.extrapolation_track(ex.chain, ex.model),
            rr.LineStrips3D(
                [ex.r_ecef_m],
                radii=[_LINE_RADIUS],
                colors=[extrapolation_color(products, ex.chain, ex.model)],
                labels=[style.label(ex.chain, ex.model)],
                show_labels=False,
            ),
            static=True,
        )


def _log_stations(rec: rr.RecordingStream, products: CoastProducts) -> None:
    """Stations in 3-D and on the map; a moving one (ship) follows the truth grid."""
    info, t_s = products.info, products.truth.t_s
    for i, st in enumerate(products.stations):
        _log_station(rec, info, st, t_s, style.station_color(i))


def _log_station(
    rec: rr.RecordingStream, info: RunInfo, st: StationTrack, t_s: np.ndarray, color: Rgb
) -> None:
    world, geo = paths.world_station(st.id), paths.map_station(st.id)
    lat_lon = np.column_stack([st.lat_deg, st.lon_deg])
    look = {"radii": [_STATION_RADIUS_M], "colors": [color], "labels": [st.name]}
    if not st.moving:
        rec.log(world, rr.Points3D(st.r_ecef_m[:1], show_labels=True, **look), static=True)
        rec.log(
            geo,
            rr.GeoPoints(lat_lon=lat_lon[:1], radii=[_MAP_POINT_RADIUS], colors=[color]),
            static=True,
        )
        return
    times = time_columns(info, t_s)
    rec.log(world, rr.Points3D.from_fields(show_labels=True, **look), static=True)
    rec.send_columns(world, indexes=times, columns=rr.Points3D.columns(positions=st.r_ecef_m))
    rec.log(geo, rr.GeoPoints.from_fields(radii=[_MAP_POINT_RADIUS], colors=[color]), static=True)
    rec.send_columns(geo, indexes=times, columns=rr.GeoPoints.columns(positions=lat_lon))


def _log_map(rec: rr.RecordingStream, products: CoastProducts) -> None:
    truth, info = products.truth, products.info
    rec.log(
        paths.GROUND_TRACK,
        rr.GeoLineStrings(
            lat_lon=split_at_antimeridian(truth.lat_deg, truth.lon_deg),
            radii=[_GROUND_TRACK_RADIUS],
            colors=[style.VEHICLE_COLOR],
        ),
        static=True,
    )
    rec.log(
        paths.MAP_VEHICLE,
        rr.GeoPoints.from_fields(radii=[_MAP_POINT_RADIUS], colors=[style.VEHICLE_COLOR]),
        static=True,
    )
    rec.send_columns(
        paths.MAP_VEHICLE,
        indexes=time_columns(info, truth.t_s),
        columns=rr.GeoPoints.columns(positions=np.column_stack([truth.lat_deg, truth.lon_deg])),
    )


def _log_flight_series(rec: rr.RecordingStream, products: CoastProducts) -> None:
    truth, info = products.truth, products.info
    flight_series(
        rec,
        info,
        paths.ALTITUDE,
        truth.t_s,
        truth.alt_m / 1000.0,
        name="altitude (km)",
        color=style.VEHICLE_COLOR,
    )
    flight_series(
        rec,
        info,
        paths.INERTIAL_SPEED,
        truth.t_s,
        truth.speed_inertial_m_s,
        name="inertial speed (m/s)",
        color=style.SERIES_COLOR,
    )


def _log_extrapolation_errors(rec: rr.RecordingStream, products: CoastProducts) -> None:
    for ex in products.extrapolations:
        flight_series(
            rec,
            products.info,
            paths.extrapolation_error(ex.chain, ex.model),
            ex.t_s,
            ex.err_m,
            name=style.label(ex.chain, ex.model),
            color=extrapolation_color(products, ex.chain, ex.model),
        )


def _log_look_angles(rec: rr.RecordingStream, products: CoastProducts) -> None:
    names = style.station_names(products.stations)
    ids = [s.id for s in products.stations]
    info = products.info
    for la in products.look_angles:
        name = names.get(la.station, la.station)
        color = style.station_color_of(ids, la.station)
        vis = np.asarray(la.visible, dtype=bool)
        for leaf, t_s, values, what in (
            (paths.EL_DEG, la.t_s, np.degrees(la.el_rad), "elevation (deg)"),
            (paths.RANGE_RATE_M_S, la.t_s, la.range_rate_m_s, "range rate (m/s)"),
            (paths.AZ_DEG, la.t_s[vis], np.degrees(la.az_rad[vis]), "azimuth (deg)"),
            (paths.RANGE_KM, la.t_s[vis], la.range_m[vis] / 1000.0, "range (km)"),
        ):
            flight_series(
                rec,
                info,
                paths.look_angle(la.station, leaf),
                t_s,
                values,
                name=f"{name} {what}",
                color=color,
            )


def _log_pointing_errors(rec: rr.RecordingStream, products: CoastProducts) -> None:
    names = style.station_names(products.stations)
    for pe in products.pointing:
        flight_series(
            rec,
            products.info,
            paths.pointing_error(pe.station, pe.chain, pe.model),
            pe.t_s,
            np.degrees(pe.angle_rad),
            name=f"{names.get(pe.station, pe.station)}: {style.label(pe.chain, pe.model)}",
            color=extrapolation_color(products, pe.chain, pe.model),
        )


def visibility_changes(t0_s: float, windows: Iterable[Window]) -> tuple[np.ndarray, list[str]]:
    """State changes of one station: its state at ``t0_s``, then each refined AOS and LOS.

    A window already open at ``t0_s`` makes the initial state "in view"; a LOS that is only the
    end of the span (``los_truncated``) is not a state change.
    """
    ws = sorted(windows, key=lambda w: w.aos_s)
    in_view = any(w.aos_s <= t0_s < w.los_s or (w.aos_truncated and w.aos_s <= t0_s) for w in ws)
    changes: list[tuple[float, str]] = [(float(t0_s), VISIBLE if in_view else NOT_VISIBLE)]
    for w in ws:
        if w.aos_s > t0_s:
            changes.append((float(w.aos_s), VISIBLE))
        if not w.los_truncated and w.los_s > t0_s:
            changes.append((float(w.los_s), NOT_VISIBLE))
    changes.sort(key=lambda c: c[0])
    return np.array([c[0] for c in changes]), [c[1] for c in changes]


def _log_visibility(rec: rr.RecordingStream, products: CoastProducts) -> None:
    t0_s = float(products.truth.t_s[0])
    ids = [s.id for s in products.stations]
    ids += sorted({la.station for la in products.look_angles} - set(ids))
    for sid in ids:
        entity = paths.visibility(sid)
        rec.log(
            entity,
            rr.StateConfiguration(
                values=[VISIBLE, NOT_VISIBLE],
                labels=["In view", "Out of view"],
                colors=[style.IN_VIEW_COLOR, style.OUT_OF_VIEW_COLOR],
            ),
            static=True,
        )
        t_s, states = visibility_changes(t0_s, (w for w in products.windows if w.station == sid))
        rec.send_columns(
            entity,
            indexes=time_columns(products.info, t_s),
            columns=rr.StateChange.columns(state=states),
        )


def _log_events(rec: rr.RecordingStream, products: CoastProducts) -> None:
    if not products.events:
        return
    rec.send_columns(
        paths.EVENTS,
        indexes=time_columns(products.info, np.array([e.t_s for e in products.events])),
        columns=rr.TextLog.columns(
            text=[e.text for e in products.events],
            level=[e.level for e in products.events],
        ),
    )


def send_all(rec: rr.RecordingStream, products: CoastProducts) -> None:
    """Everything, in a fixed order (row ids aside, the output depends only on the products)."""
    send_properties(rec, products.info)
    _log_earth(rec)
    _log_stations(rec, products)
    _log_truth(rec, products)
    _log_extrapolation_tracks(rec, products)
    _log_map(rec, products)
    coastlines.log_coastlines(rec)
    _log_flight_series(rec, products)
    _log_extrapolation_errors(rec, products)
    _log_look_angles(rec, products)
    _log_pointing_errors(rec, products)
    _log_visibility(rec, products)
    _log_events(rec, products)
    tracking.log_tracking(rec, products)


# --------------------------------------------------------------------------------------------
# Blueprint: one small function per view or panel
# --------------------------------------------------------------------------------------------


def world_view() -> rrb.View:
    """The 3-D ECEF scene: Earth, stations, truth and extrapolated tracks, the vehicle."""
    return rrb.Spatial3DView(origin=paths.WORLD, name="3-D (ECEF)")


def map_view() -> rrb.View:
    """Ground track, stations and the vehicle on a map (tiles need the network)."""
    return rrb.MapView(origin=paths.MAP, name="Ground track", zoom=coastlines.MAP_ZOOM)


def altitude_speed_views() -> rrb.Container:
    """Altitude and inertial speed, one plot each (different units)."""
    return rrb.Vertical(
        rrb.TimeSeriesView(origin=paths.ALTITUDE, name="Altitude (km)"),
        rrb.TimeSeriesView(origin=paths.INERTIAL_SPEED, name="Inertial speed (m/s)"),
        name="Altitude & speed",
    )


def extrapolation_error_view() -> rrb.View:
    """|r_extrapolated − r_truth| of every chain and model."""
    return rrb.TimeSeriesView(origin=paths.EXTRAPOLATION_ERRORS, name="Extrapolation error (m)")


def elevation_view(products: CoastProducts) -> rrb.View:
    """Elevation of the truth seen from every station (all samples).

    Contents are listed one path per station: entity filters support only a trailing ``/**``.
    """
    origin = paths.LOOK_ANGLES
    return rrb.TimeSeriesView(
        origin=origin,
        contents=[
            paths.relative(origin, paths.look_angle(la.station, paths.EL_DEG))
            for la in products.look_angles
        ],
        name="Elevation (deg)",
    )


def station_look_angle_views(station_id: str, name: str) -> rrb.Container:
    """One station: elevation, azimuth, range and range rate, one plot each (units differ)."""

    def plot(leaf: str, title: str) -> rrb.View:
        return rrb.TimeSeriesView(origin=paths.look_angle(station_id, leaf), name=title)

    return rrb.Grid(
        plot(paths.EL_DEG, "Elevation (deg)"),
        plot(paths.AZ_DEG, "Azimuth (deg)"),
        plot(paths.RANGE_KM, "Range (km)"),
        plot(paths.RANGE_RATE_M_S, "Range rate (m/s)"),
        grid_columns=2,
        name=name,
    )


def look_angle_views(products: CoastProducts) -> rrb.Container:
    """A tab per station with its look angles."""
    names = style.station_names(products.stations)
    return rrb.Tabs(
        *(
            station_look_angle_views(la.station, names.get(la.station, la.station))
            for la in products.look_angles
        ),
        name="Look angles per station",
    )


def pointing_error_view() -> rrb.View:
    """Antenna pointing error if pointed from each extrapolation."""
    return rrb.TimeSeriesView(origin=paths.POINTING_ERRORS, name="Pointing error (deg)")


def visibility_view() -> rrb.View:
    """One lane per station: in view / out of view."""
    return rrb.StateTimelineView(origin=paths.VISIBILITY, name="Visibility")


def events_view() -> rrb.View:
    return rrb.TextLogView(origin=paths.EVENTS, name="Events")


def plots_tabs(products: CoastProducts) -> rrb.Container:
    tabs: list[rrb.Container | rrb.View] = [
        altitude_speed_views(),
        extrapolation_error_view(),
        elevation_view(products),
    ]
    if products.look_angles:
        tabs.append(look_angle_views(products))
    tabs.append(pointing_error_view())
    return rrb.Tabs(*tabs, active_tab=0)


def overview(products: CoastProducts) -> rrb.Container:
    """3-D and map on the left; plots, visibility lanes and events on the right."""
    return rrb.Horizontal(
        rrb.Vertical(world_view(), map_view(), row_shares=[3, 2]),
        rrb.Vertical(
            plots_tabs(products),
            visibility_view(),
            events_view(),
            row_shares=[5, 2, 2],
        ),
        column_shares=[1, 1],
        name="Overview",
    )


def blueprint(products: CoastProducts) -> rrb.Blueprint:
    """Default layout: the overview (3-D, map, plots, visibility lanes, events); with radar
    tracking, top-level tabs: the overview, one tab per radar station, and "Pointing"."""
    root: rrb.Container = overview(products)
    if tracking.has_tracking(products):
        root = rrb.Tabs(root, *tracking.tracking_tabs(products), active_tab=0)
    return rrb.Blueprint(
        root,
        rrb.TimePanel(timeline=FLIGHT_TIME, state="expanded"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(send_all, blueprint)
"""Write coast products to ``rrd_path`` (default blueprint embedded) and return the path;
``viewer`` ``"spawn"``/``"serve"`` then streams them to a viewer on 127.0.0.1."""

"""The coast study's recording (``pslv_coast``): :class:`~ops_replay.products.CoastProducts` to a
``.rrd`` with its default blueprint; radar tracking through :mod:`.tracking`.

Whole arrays go through ``send_columns``; what does not change is logged ``static=True``.
Timelines on every temporal column: ``flight_time`` and ``utc`` (:mod:`.stream`). Entity
paths (:mod:`.paths`; the 3-D world is ECEF in metres):

- ``/world``: the WGS-84 Earth (static ellipsoid), the stations (Points3D, label = id, drawn
  only for a station that sees the vehicle; static unless the station moves, then on the truth
  grid), the truth's track (static line
  strip) and the vehicle (one row per truth sample), each extrapolation's track;
- ``/map``: the ground track (static, split at ±180°), the stations, the vehicle;
- ``/series``: altitude (km) and inertial speed; each extrapolation's error (m); per station
  the elevation and range rate at every sample (below 0 is informative), the azimuth and range
  at the visible samples only; the pointing error (deg) if pointed from each extrapolation, at
  the PointingError's samples;
- ``/visibility/{ID}``: StateChange "in view"/"out of view" at the first sample and at each
  refined AOS/LOS, static StateConfiguration; ``/events``: TextLog;
- the ``scenario`` recording property (name, hash, seed, study, description, lift-off).

Series entities carry a static ``SeriesLines`` (name and colour: one per chain, filter and
pointing chain, :mod:`.style`) for a readable legend.

Default blueprint (:func:`blueprint`, ``docs/viewer.md``): top-level tabs "Overview" (active:
3-D and map; altitude, speed, visibility lanes, events), "Extrapolation" (two-body and J2
apart), "Stations", and with tracking one "Radar {S}" tab per radar station and "Pointing"
(:mod:`.tracking`). It opens paused at the timeline's first time; every time-series and
lane view shows its whole pass or phase, and views exist only for logged entities.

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


def chain_color(products: CoastProducts, chain: str) -> Rgb:
    """An extrapolation chain's colour (:data:`style.CHAIN_COLORS`; a fallback by its place
    among the chains), the same in every view: two-body and J2 are plotted apart."""
    if chain in style.CHAIN_COLORS:
        return style.CHAIN_COLORS[chain]
    chains = sorted({e.chain for e in products.extrapolations})
    return style.FALLBACK_COLORS[chains.index(chain) % len(style.FALLBACK_COLORS)]


def extrapolation_color(products: CoastProducts, chain: str, model: str) -> Rgb:
    """The colour of an extrapolation: its chain's; in 3-D (where both models share the view)
    a J2 track is lighter (:data:`style.J2_MIX`)."""
    base = chain_color(products, chain)
    return style.lighter(base, style.J2_MIX) if model == "j2" else base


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
            radii=[_VEHICLE_RADIUS_M],
            colors=[style.VEHICLE_COLOR],
            labels=["vehicle"],
            show_labels=False,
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
    passing = stations_with_pass(products)
    for i, st in enumerate(products.stations):
        _log_station(rec, info, st, t_s, style.station_color(i), st.id in passing)


def stations_with_pass(products: CoastProducts) -> set[str]:
    """Stations with at least one visibility window in the span."""
    return {w.station for w in products.windows}


def _log_station(
    rec: rr.RecordingStream,
    info: RunInfo,
    st: StationTrack,
    t_s: np.ndarray,
    color: Rgb,
    labelled: bool,
) -> None:
    """A station labelled with its id (names overlap at Earth scale); the label is drawn only
    for a station that sees the vehicle (the others' show on hover)."""
    world, geo = paths.world_station(st.id), paths.map_station(st.id)
    lat_lon = np.column_stack([st.lat_deg, st.lon_deg])
    look = {
        "radii": [_STATION_RADIUS_M],
        "colors": [color],
        "labels": [st.id],
        "show_labels": labelled,
    }
    if not st.moving:
        rec.log(world, rr.Points3D(st.r_ecef_m[:1], **look), static=True)
        rec.log(
            geo,
            rr.GeoPoints(lat_lon=lat_lon[:1], radii=[_MAP_POINT_RADIUS], colors=[color]),
            static=True,
        )
        return
    times = time_columns(info, t_s)
    rec.log(world, rr.Points3D.from_fields(**look), static=True)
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
        color=style.TRUTH_COLOR,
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
            color=chain_color(products, ex.chain),
        )


def _log_look_angles(rec: rr.RecordingStream, products: CoastProducts) -> None:
    ids = [s.id for s in products.stations]
    info = products.info
    for la in products.look_angles:
        color = style.station_color_of(ids, la.station)
        vis = np.asarray(la.visible, dtype=bool)
        for leaf, t_s, values in (
            (paths.EL_DEG, la.t_s, np.degrees(la.el_rad)),
            (paths.RANGE_RATE_M_S, la.t_s, la.range_rate_m_s),
            (paths.AZ_DEG, la.t_s[vis], np.degrees(la.az_rad[vis])),
            (paths.RANGE_KM, la.t_s[vis], la.range_m[vis] / 1000.0),
        ):
            flight_series(
                rec,
                info,
                paths.look_angle(la.station, leaf),
                t_s,
                values,
                name=la.station,  # the view's title says what and in which unit
                color=color,
            )


def _log_pointing_errors(rec: rr.RecordingStream, products: CoastProducts) -> None:
    for pe in products.pointing:
        flight_series(
            rec,
            products.info,
            paths.pointing_error(pe.station, pe.chain, pe.model),
            pe.t_s,
            np.degrees(pe.angle_rad),
            name=style.label(pe.chain, pe.model),  # the view's title names the station
            color=chain_color(products, pe.chain),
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
# Blueprint: one small function per view or tab
#
# Every view holds data at the landing time (the timeline's first time, paused): time-series
# and state-lane views show their whole pass or phase (absolute x range from the products);
# the 3-D and map views hold static content; the event log lists every entry. A view is
# declared only for entities that are logged.
# --------------------------------------------------------------------------------------------


def coast_span(products: CoastProducts) -> tuple[float, float]:
    """The whole recording on ``flight_time``: first to last truth sample (s)."""
    return style.time_span(products.truth.t_s)


def world_view() -> rrb.View:
    """The 3-D ECEF scene: Earth, stations, truth and extrapolated tracks, the vehicle (static
    content: never empty)."""
    return rrb.Spatial3DView(origin=paths.WORLD, name="3-D (ECEF): truth white, J2 tracks lighter")


def map_view() -> rrb.View:
    """Ground track, stations and the vehicle on the offline coastlines (tiles where a
    network is); everything under ``/map``."""
    return rrb.MapView(origin=paths.MAP, name="Ground track", zoom=coastlines.MAP_ZOOM)


def altitude_speed_views(products: CoastProducts) -> rrb.Container:
    """Altitude and inertial speed over the whole coast, one plot each (different units)."""
    truth, span = products.truth, coast_span(products)
    return rrb.Horizontal(
        style.time_series_view(
            paths.ALTITUDE, "Altitude (km)", [(truth.t_s, truth.alt_m / 1000.0)], span
        ),
        style.time_series_view(
            paths.INERTIAL_SPEED,
            "Inertial speed (m/s)",
            [(truth.t_s, truth.speed_inertial_m_s)],
            span,
        ),
        name="Altitude & speed",
    )


def visibility_view(products: CoastProducts) -> rrb.View:
    """One lane per station (in view / out of view) over the whole coast."""
    return rrb.StateTimelineView(
        origin=paths.VISIBILITY,
        name="Visibility per station",
        time_view=style.time_axis(coast_span(products)),
    )


def events_view() -> rrb.View:
    """The event log (every entry is listed whatever the cursor)."""
    return rrb.TextLogView(origin=paths.EVENTS, name="Events")


def overview(products: CoastProducts) -> rrb.Container:
    """3-D and map on the left; altitude and speed, the visibility lanes (room for every
    station) and the events on the right."""
    right: list[rrb.Container | rrb.View] = [
        altitude_speed_views(products),
        visibility_view(products),
    ]
    shares = [3, 5]
    if products.events:
        right.append(events_view())
        shares.append(3)
    return rrb.Horizontal(
        rrb.Vertical(world_view(), map_view(), row_shares=[3, 2]),
        rrb.Vertical(*right, row_shares=shares),
        column_shares=[1, 1],
        name="Overview",
    )


def models(products: CoastProducts) -> list[str]:
    """Extrapolation models in product order (two-body, J2)."""
    return list(dict.fromkeys(e.model for e in products.extrapolations))


def extrapolation_error_view(products: CoastProducts, model: str) -> rrb.View:
    """|r_extrapolated − r_truth| of every chain for one model: two-body (km level) and J2
    (tens to hundreds of metres) need their own axes."""
    exs = [e for e in products.extrapolations if e.model == model]
    origin = paths.EXTRAPOLATION_ERRORS
    series = [(e.t_s, e.err_m) for e in exs]
    ignition_s = _ps4_ignition_s(products)
    if ignition_s is None:
        return style.time_series_view(
            origin,
            f"{style.MODEL_LABELS.get(model, model)} extrapolation error (m)",
            series,
            contents=[
                paths.relative(origin, paths.extrapolation_error(e.chain, model)) for e in exs
            ],
        )
    # With a PS4 burn, TRAJEX's coast ends at ignition: after it the coasting extrapolation
    # is hundreds of km from the powered truth, which would flatten the coast.
    return style.time_series_view(
        origin,
        f"{style.MODEL_LABELS.get(model, model)} extrapolation error over the coast, to PS4 "
        "ignition (m)",
        series,
        (products.summary.coast.start_s, ignition_s),
        contents=[paths.relative(origin, paths.extrapolation_error(e.chain, model)) for e in exs],
        only_on=FLIGHT_TIME,
    )


def _ps4_ignition_s(products: CoastProducts) -> float | None:
    burn = products.summary.burn
    return None if burn is None else float(burn.t_ignition_s)


def extrapolation_pointing_view(products: CoastProducts, station: str, model: str) -> rrb.View:
    """A station's antenna pointing error (deg) if pointed from each chain's extrapolation of
    one model, over the pointing samples."""
    pes = [p for p in products.pointing if p.station == station and p.model == model]
    origin = paths.POINTING_ERRORS
    return style.time_series_view(
        origin,
        f"{station}: pointing error from {style.MODEL_LABELS.get(model, model)} (deg)",
        [(p.t_s, np.degrees(p.angle_rad)) for p in pes],
        contents=[
            paths.relative(origin, paths.pointing_error(station, p.chain, model)) for p in pes
        ],
    )


def extrapolation_tab(products: CoastProducts) -> rrb.Container | None:
    """Per model (columns): the extrapolation error, then each station's pointing error.
    Errors are taken against the truth: without one (a real capture, a TDM without
    ``--reference``) there is nothing to plot, and the tab is left out rather than shown empty."""
    ms = [
        m
        for m in models(products)
        if any(np.isfinite(e.err_m).any() for e in products.extrapolations if e.model == m)
    ]
    views = [extrapolation_error_view(products, m) for m in ms]
    for st in dict.fromkeys(p.station for p in products.pointing):
        views += [
            extrapolation_pointing_view(products, st, m)
            for m in ms
            if any(p.station == st and p.model == m for p in products.pointing)
        ]
    if not views:
        return None
    return rrb.Grid(*views, grid_columns=max(len(ms), 1), name="Extrapolation")


def _every_station_view(
    products: CoastProducts, leaf: str, title: str, value, *, visible_only: bool
) -> rrb.View:
    """One look-angle quantity of every station (``value(la)`` as logged at ``leaf``) over the
    whole coast, a line per station in its colour; ``visible_only``: the stations that see the
    vehicle, at their visible samples (azimuth and range exist there only).

    Contents are listed one path per station: entity filters support only a trailing ``/**``.
    """
    origin = paths.LOOK_ANGLES
    passing = stations_with_pass(products)
    shown = [
        la
        for la in products.look_angles
        if not visible_only or (la.station in passing and np.asarray(la.visible, dtype=bool).any())
    ]
    series = []
    for la in shown:
        keep = np.asarray(la.visible, dtype=bool) if visible_only else slice(None)
        series.append((la.t_s[keep], value(la)[keep]))
    return style.time_series_view(
        origin,
        title,
        series,
        coast_span(products),
        contents=[paths.relative(origin, paths.look_angle(la.station, leaf)) for la in shown],
    )


def elevation_view(products: CoastProducts) -> rrb.View:
    """Elevation of the truth seen from every station (all samples; below 0 is below the
    horizon), over the whole coast."""
    return _every_station_view(
        products,
        paths.EL_DEG,
        "Elevation, every station (deg)",
        lambda la: np.degrees(la.el_rad),
        visible_only=False,
    )


def stations_tab(products: CoastProducts) -> rrb.Container | None:
    """Every station's elevation, and the azimuth, range and range rate of those that see the
    vehicle, over the whole coast on one page (a line per station in its colour; the
    visibility lanes of the Overview say when each is in view)."""
    if not products.look_angles:
        return None
    return rrb.Grid(
        elevation_view(products),
        _every_station_view(
            products,
            paths.AZ_DEG,
            "Azimuth, stations in view (deg)",
            lambda la: np.degrees(la.az_rad),
            visible_only=True,
        ),
        _every_station_view(
            products,
            paths.RANGE_KM,
            "Range, stations in view (km)",
            lambda la: la.range_m / 1000.0,
            visible_only=True,
        ),
        _every_station_view(
            products,
            paths.RANGE_RATE_M_S,
            "Range rate, stations in view (m/s)",
            lambda la: la.range_rate_m_s,
            visible_only=True,
        ),
        grid_columns=2,
        name="Stations",
    )


def blueprint(products: CoastProducts, play_state: str = "paused") -> rrb.Blueprint:
    """Default layout, top-level tabs: "Overview" (active), "Extrapolation", "Stations", then
    with radar tracking one "Radar {S}" tab per radar station and "Pointing"
    (:mod:`.tracking`). The time panel selects ``flight_time``, collapsed to its bar, and the
    recording opens paused (``play_state``; a live stream would pass ``"following"``) at the
    timeline's first time, where every view holds data."""
    tabs: list[rrb.Container | rrb.View] = [overview(products)]
    tabs += [t for t in (extrapolation_tab(products), stations_tab(products)) if t is not None]
    if tracking.has_tracking(products):
        tabs += tracking.tracking_tabs(products)
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=0),
        rrb.TimePanel(timeline=FLIGHT_TIME, state="collapsed", play_state=play_state),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(send_all, blueprint)
"""Write coast products to ``rrd_path`` (default blueprint embedded) and return the path;
``viewer`` ``"spawn"``/``"serve"`` then streams them to a viewer on 127.0.0.1."""

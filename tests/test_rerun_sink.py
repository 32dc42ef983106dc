"""The Rerun sink, tested by reading its ``.rrd`` back (never by comparing bytes).

No viewer is spawned and no server is started here: ``viewer="spawn"``/``"serve"`` are only
checked through the loopback-only sink and command they would use.
"""

from __future__ import annotations

import functools
import itertools
import re
import shutil
import uuid
from dataclasses import replace
from itertools import pairwise
from pathlib import Path

import numpy as np
import polars as pl
import pytest
import rerun as rr
from scipy.spatial.transform import Rotation

from ops_replay.core.kalman import chi2_bounds
from ops_replay.products import CoastProducts, Window
from ops_replay.sinks.rerun import coast, stream, style, tracking, viewer
from ops_replay.sinks.rerun import read as rrd_read
from ops_replay.sinks.rerun.read import column_values
from tests.factories import make_coast_products


@functools.cache
def _entities(path: Path) -> dict:
    """Every entity of a recording, read in one pass (each path here is written once)."""
    return rrd_read.read_all(path)


def read_entity(path: Path, entity: str, *, static: bool = False):
    """:func:`rrd_read.read_entity`'s frame, taken from one :func:`rrd_read.read_all` pass per
    file instead of a pass per entity (the two agree: see
    ``test_one_pass_reader_equals_read_entity``)."""
    return _entities(Path(path)).get((entity, static), pl.DataFrame())


@pytest.fixture(scope="module")
def strict_rerun():
    """Malformed data raises instead of being dropped with a warning."""
    previous = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(previous)


@pytest.fixture(scope="module")
def products() -> CoastProducts:
    return make_coast_products()


@pytest.fixture(scope="module")
def rrd(products, strict_rerun, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rrd") / "coast.rrd"
    assert coast.write_recording(products, path) == path
    return path


def test_one_pass_reader_equals_read_entity(rrd, products) -> None:
    """The helper above gives rrd_read.read_entity's frames, temporal and static."""
    for entity, static in (
        ("/series/altitude_km", False),
        ("/world/truth/vehicle", False),
        (f"/visibility/{products.stations[0].id}", False),
        ("/world/earth", True),
        ("/no/such/entity", False),
    ):
        want = rrd_read.read_entity(rrd, entity, static=static)
        assert read_entity(rrd, entity, static=static).equals(want), entity


def scalars(df) -> np.ndarray:
    return column_values(df, "Scalars:scalars")


def flight_time_s(df) -> np.ndarray:
    return df["flight_time"].dt.total_nanoseconds().to_numpy() / 1e9


def expected_paths(p: CoastProducts) -> set[str]:
    paths = {
        "/world/earth",
        "/world/truth/track",
        "/world/truth/vehicle",
        "/map/ground_track",
        "/map/coastlines",
        "/map/vehicle",
        "/series/altitude_km",
        "/series/inertial_speed_m_s",
        "/events",
    }
    for st in p.stations:
        paths |= {f"/world/stations/{st.id}", f"/map/stations/{st.id}", f"/visibility/{st.id}"}
        for leaf in ("az_deg", "el_deg", "range_km", "range_rate_m_s"):
            paths.add(f"/series/look_angles/{st.id}/{leaf}")
    for ex in p.extrapolations:
        paths.add(f"/world/extrapolation/{ex.chain}/{ex.model}/track")
        paths.add(f"/series/extrapolation_error_m/{ex.chain}/{ex.model}")
    for pe in p.pointing:
        paths.add(f"/series/pointing_error_deg/{pe.station}/{pe.chain}/{pe.model}")
    return paths


# --- the file ---------------------------------------------------------------------------------


def test_store_loads_with_footer(rrd):
    store = rrd_read.read_store(rrd)
    assert "/series/altitude_km" in store.summary()


def test_truncated_file_is_rejected(rrd, tmp_path):
    cut = tmp_path / "cut.rrd"
    data = rrd.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(Exception):  # noqa: B017 - rerun raises its own error types
        rrd_read.read_store(cut)


def test_entity_paths_complete(rrd, products):
    paths = rrd_read.entity_paths(rrd)
    missing = expected_paths(products) - paths
    assert not missing
    # Nothing unexpected outside the recording properties.
    extra = {p for p in paths - expected_paths(products) if not p.startswith("/__properties")}
    assert not extra


def test_no_wall_clock_timeline(rrd):
    for (entity, static), df in rrd_read.read_all(rrd).items():
        assert "log_time" not in df.columns, entity
        assert "log_tick" not in df.columns, entity
        if not static:
            assert {"flight_time", "utc"} <= set(df.columns), entity


def test_recording_identity(rrd, products):
    info = rrd_read.recording_info(rrd)
    assert info["application_id"] == f"ops-replay-{products.info.scenario_name}"
    assert info["blueprints"][0]["application_id"] == info["application_id"]
    assert info["recording_id"] == stream.recording_id(products.info)
    assert info["scenario"]["scenario_hash"] == products.info.scenario_hash
    assert info["scenario"]["seed"] == products.info.seed


# --- values and timelines -----------------------------------------------------------------------


def test_altitude_values_and_timelines(rrd, products):
    truth = products.truth
    df = read_entity(rrd, "/series/altitude_km")
    assert df.height == truth.t_s.size == 201
    np.testing.assert_allclose(scalars(df), truth.alt_m / 1000.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(flight_time_s(df), truth.t_s, rtol=0, atol=1e-6)
    utc_ns = df["utc"].cast(int).to_numpy()
    expected = products.info.liftoff_utc_ns + np.round(truth.t_s * 1e9).astype(np.int64)
    np.testing.assert_array_equal(utc_ns, expected)
    assert df["utc"][0].isoformat() == "2013-11-05T09:14:45"  # lift-off 09:08:00 + 405 s


def test_speed_values(rrd, products):
    df = read_entity(rrd, "/series/inertial_speed_m_s")
    np.testing.assert_allclose(scalars(df), products.truth.speed_inertial_m_s, atol=1e-9)


def test_vehicle_positions_float32_within_a_metre(rrd, products):
    df = read_entity(rrd, "/world/truth/vehicle")
    assert df.height == products.truth.t_s.size
    pos = column_values(df, "Points3D:positions")
    assert pos.shape == (df.height, 3)
    assert np.abs(pos - products.truth.r_ecef_m).max() < 1.0
    legend = read_entity(rrd, "/world/truth/vehicle", static=True)
    assert column_values(legend, "Points3D:radii")[0] == pytest.approx(50e3)


def test_map_vehicle_lat_lon(rrd, products):
    df = read_entity(rrd, "/map/vehicle")
    lat_lon = column_values(df, "GeoPoints:positions")
    np.testing.assert_allclose(lat_lon[:, 0], products.truth.lat_deg, atol=1e-12)
    np.testing.assert_allclose(lat_lon[:, 1], products.truth.lon_deg, atol=1e-12)


def test_static_geometry(rrd, products):
    earth = read_entity(rrd, "/world/earth", static=True)
    half = np.asarray(earth["Ellipsoids3D:half_sizes"][0].to_list())[0]
    np.testing.assert_allclose(half, [6378137.0, 6378137.0, 6356752.314245], atol=0.5)
    track = read_entity(rrd, "/world/truth/track", static=True)
    strip = np.asarray(track["LineStrips3D:strips"][0].to_list()[0])
    assert strip.shape == products.truth.r_ecef_m.shape
    assert read_entity(rrd, "/world/truth/track").is_empty()  # static only
    ground = read_entity(rrd, "/map/ground_track", static=True)
    assert ground["GeoLineStrings:line_strings"][0].len() >= 1
    for ex in products.extrapolations:
        df = read_entity(rrd, f"/world/extrapolation/{ex.chain}/{ex.model}/track", static=True)
        assert df.height == 1


def test_extrapolation_errors(rrd, products):
    for ex in products.extrapolations:
        df = read_entity(rrd, f"/series/extrapolation_error_m/{ex.chain}/{ex.model}")
        np.testing.assert_allclose(scalars(df), ex.err_m, rtol=0, atol=1e-9)
        np.testing.assert_allclose(flight_time_s(df), ex.t_s, atol=1e-6)
        entity = f"/series/extrapolation_error_m/{ex.chain}/{ex.model}"
        legend = read_entity(rrd, entity, static=True)
        assert legend["SeriesLines:names"][0].to_list() == [style.label(ex.chain, ex.model)]
    assert style.label("ins", "two_body") == "INS / two-body"


def test_look_angles(rrd, products):
    for la in products.look_angles:
        base = f"/series/look_angles/{la.station}"
        el = read_entity(rrd, f"{base}/el_deg")
        np.testing.assert_allclose(scalars(el), np.degrees(la.el_rad), atol=1e-9)
        rr_ = read_entity(rrd, f"{base}/range_rate_m_s")
        assert rr_.height == la.t_s.size
        az = read_entity(rrd, f"{base}/az_deg")
        rng = read_entity(rrd, f"{base}/range_km")
        vis = la.visible
        assert az.height == rng.height == int(vis.sum()) < la.t_s.size
        np.testing.assert_allclose(flight_time_s(az), la.t_s[vis], atol=1e-6)
        np.testing.assert_allclose(scalars(rng), la.range_m[vis] / 1000.0, atol=1e-9)


def test_pointing_errors(rrd, products):
    for pe in products.pointing:
        df = read_entity(rrd, f"/series/pointing_error_deg/{pe.station}/{pe.chain}/{pe.model}")
        np.testing.assert_allclose(scalars(df), np.degrees(pe.angle_rad), atol=1e-12)
        np.testing.assert_allclose(flight_time_s(df), pe.t_s, atol=1e-6)


def test_stations_static_or_moving(rrd, products):
    passing = {w.station for w in products.windows}
    for st in products.stations:
        world_static = read_entity(rrd, f"/world/stations/{st.id}", static=True)
        # Short labels (names collide at Earth scale), drawn only where the station sees it.
        assert world_static["Points3D:labels"][0].to_list() == [st.id]
        assert world_static["Points3D:show_labels"][0].to_list() == [st.id in passing]
        world = read_entity(rrd, f"/world/stations/{st.id}")
        geo = read_entity(rrd, f"/map/stations/{st.id}")
        if st.moving:
            assert world.height == geo.height == products.truth.t_s.size
            pos = column_values(world, "Points3D:positions")
            assert np.abs(pos - st.r_ecef_m).max() < 1.0
            np.testing.assert_allclose(column_values(geo, "GeoPoints:positions")[:, 1], st.lon_deg)
        else:
            assert world.is_empty() and geo.is_empty()
            pos = np.asarray(world_static["Points3D:positions"][0].to_list())
            assert np.abs(pos[0] - st.r_ecef_m[0]).max() < 1.0
    assert any(st.moving for st in products.stations)  # the factory has a ship


def test_visibility_lanes(rrd, products):
    t0 = products.truth.t_s[0]
    for st, la in zip(products.stations, products.look_angles, strict=True):
        df = read_entity(rrd, f"/visibility/{st.id}")
        states = list(column_values(df, "StateChange:state"))
        times = flight_time_s(df)
        assert times[0] == pytest.approx(t0, abs=1e-6)
        assert states[0] == (coast.VISIBLE if la.visible[0] else coast.NOT_VISIBLE)
        assert all(a != b for a, b in pairwise(states))  # changes only
        windows = [w for w in products.windows if w.station == st.id]
        aos = [w.aos_s for w in windows if not w.aos_truncated]
        los = [w.los_s for w in windows if not w.los_truncated]
        got_aos = times[1:][np.array(states[1:]) == coast.VISIBLE]
        got_los = times[1:][np.array(states[1:]) == coast.NOT_VISIBLE]
        np.testing.assert_allclose(got_aos, aos, atol=1e-6)
        np.testing.assert_allclose(got_los, los, atol=1e-6)
        config = read_entity(rrd, f"/visibility/{st.id}", static=True)
        assert config["StateConfiguration:values"][0].to_list() == ["in view", "out of view"]
    assert {la.visible[0] for la in products.look_angles} == {True, False}


def test_visibility_changes_edge_cases():
    def w(aos, los, at=False, lt=False):
        return Window("S", aos, los, at, lt, 10.0, aos, 1e6, aos)

    t, s = coast.visibility_changes(0.0, [])
    assert t.tolist() == [0.0] and s == ["out of view"]
    t, s = coast.visibility_changes(0.0, [w(0.0, 5.0, at=True), w(8.0, 10.0, lt=True)])
    assert t.tolist() == [0.0, 5.0, 8.0]
    assert s == ["in view", "out of view", "in view"]


def test_events(rrd, products):
    df = read_entity(rrd, "/events")
    assert df.height == len(products.events)
    assert list(column_values(df, "TextLog:text")) == [e.text for e in products.events]
    assert list(column_values(df, "TextLog:level")) == [e.level for e in products.events]
    np.testing.assert_allclose(flight_time_s(df), [e.t_s for e in products.events], atol=1e-6)


# --- determinism and identity -------------------------------------------------------------------


def test_two_writes_read_back_identically(rrd, products, strict_rerun, tmp_path):
    again = coast.write_recording(products, tmp_path / "again.rrd")
    first, second = rrd_read.read_all(rrd), rrd_read.read_all(again)
    assert first.keys() == second.keys()
    for key, df in first.items():
        assert df.equals(second[key]), key
    assert (
        rrd_read.recording_info(rrd)["recording_id"]
        == (rrd_read.recording_info(again)["recording_id"])
    )


def test_recording_id_is_derived_from_scenario_and_seed(products):
    info = products.info
    rid = stream.recording_id(info)
    assert uuid.UUID(rid).version == 5
    assert stream.recording_id(replace(info, scenario_name="renamed")) == rid
    assert stream.recording_id(replace(info, seed=info.seed + 1)) != rid
    assert stream.recording_id(replace(info, scenario_hash="0" * 64)) != rid


# --- blueprint ----------------------------------------------------------------------------------


def test_blueprint_embedded(rrd, products):
    info = rrd_read.recording_info(rrd)
    assert [b["application_id"] for b in info["blueprints"]] == ["ops-replay-factory_coast"]
    views = {(v["class"], v["origin"]) for v in rrd_read.blueprint_views(rrd)}
    assert {
        ("3D", "/world"),
        ("Map", "/map"),
        ("TimeSeries", "/series/altitude_km"),
        ("TimeSeries", "/series/extrapolation_error_m"),
        ("TimeSeries", "/series/look_angles"),
        ("TimeSeries", "/series/pointing_error_deg"),
        ("StateTimeline", "/visibility"),
        ("TextLog", "/events"),
    } <= views
    assert rrd_read.blueprint_timeline(rrd) == "flight_time"
    (elevation,) = [
        v
        for v in rrd_read.blueprint_views(rrd)
        if v["origin"] == "/series/look_angles" and v["name"].startswith("Elevation")
    ]
    assert elevation["contents"].splitlines() == [
        f"+ $origin/{st.id}/el_deg" for st in products.stations
    ]
    # The map includes all of /map (other layers, e.g. coastlines, join it).
    (geo,) = [v for v in rrd_read.blueprint_views(rrd) if v["class"] == "Map"]
    assert geo["contents"] == "$origin/**"


def test_two_body_and_j2_errors_apart(rrd, products):
    """Two-body (km) and J2 (m) errors on one linear axis flatten J2: one view per model, each
    holding every chain of that model only."""
    views = [
        v
        for v in rrd_read.blueprint_views(rrd)
        if v["origin"] in ("/series/extrapolation_error_m", "/series/pointing_error_deg")
    ]
    for model in ("two_body", "j2"):
        (err,) = [
            v
            for v in views
            if v["origin"] == "/series/extrapolation_error_m" and model in v["contents"]
        ]
        assert err["contents"].splitlines() == [
            f"+ $origin/{e.chain}/{model}" for e in products.extrapolations if e.model == model
        ]
    for v in views:
        models = {line.rsplit("/", 1)[-1] for line in v["contents"].splitlines()}
        assert len(models) == 1, v


def test_recording_opens_paused_on_flight_time(products, tracked):
    """The viewer lands at the timeline's first time (a blueprint cannot set the cursor): it
    must not play away from there."""
    for p in (products, tracked):
        panel = coast.blueprint(p).time_panel
        assert (panel.timeline, panel.play_state) == ("flight_time", "paused")
    assert coast.blueprint(products, play_state="following").time_panel.play_state == "following"


def _matches(query: str, origin: str, entity: str) -> bool:
    """An entity matched by one line of a view's contents ("+ $origin/x", "$origin/**", …)."""
    q = query.lstrip("+ ").replace("$origin", origin)
    if q.endswith("/**"):
        base = q[:-3]
        return entity == base or entity.startswith(base + "/")
    return entity == q


def _shown(view: dict, logged: set[str]) -> set[str]:
    lines = view.get("contents", "$origin/**").splitlines()
    assert not any(line.startswith("-") for line in lines)
    return {e for e in logged if any(_matches(q, view["origin"], e) for q in lines)}


def _check_views_hold_logged_data(path: Path) -> list[dict]:
    """Every view shows at least one logged entity, and every entity a view names (not a
    ``/**`` subtree) is logged."""
    logged = {e for e in rrd_read.entity_paths(path) if not e.startswith("/__properties")}
    views = rrd_read.blueprint_views(path)
    assert views
    for v in views:
        assert _shown(v, logged), f"{v['name']}: no logged entity under {v['origin']}"
        for q in v.get("contents", "").splitlines():
            if not q.endswith("/**"):
                target = q.lstrip("+ ").replace("$origin", v["origin"])
                assert target in logged, f"{v['name']}: {target} is not logged"
    return views


def _flight_times(path: Path, entity: str) -> np.ndarray:
    df = read_entity(path, entity)
    if df.is_empty() or "flight_time" not in df.columns:
        return np.empty(0)
    return df["flight_time"].dt.total_nanoseconds().to_numpy() / 1e9


def _check_time_axes(path: Path, span: tuple[float, float]) -> None:
    """Every time-series and state-lane view has an absolute x range inside the recording's
    span, and holds logged samples inside it (nothing empty at any cursor)."""
    logged = {e for e in rrd_read.entity_paths(path) if not e.startswith("/__properties")}
    for v in rrd_read.blueprint_views(path):
        if v["class"] not in ("TimeSeries", "StateTimeline"):
            continue
        lo, hi = v["view_range"]
        assert span[0] - 1e-6 <= lo < hi <= span[1] + 1.0, v  # a lane may end one step late
        t = np.concatenate([_flight_times(path, e) for e in _shown(v, logged)])
        assert ((t >= lo - 1e-6) & (t <= hi + 1e-6)).any(), v["name"]
        if v["class"] == "TimeSeries":
            assert "legend" in v, v["name"]


def test_every_view_holds_logged_data(rrd, products):
    _check_views_hold_logged_data(rrd)
    _check_time_axes(rrd, (products.truth.t_s[0], products.truth.t_s[-1]))


def test_overview_spans_the_whole_coast(rrd, products):
    span = (products.truth.t_s[0], products.truth.t_s[-1])
    views = {v["origin"]: v for v in rrd_read.blueprint_views(rrd)}
    for origin in (
        "/series/altitude_km",
        "/series/inertial_speed_m_s",
        "/visibility",
        "/series/look_angles",
    ):
        np.testing.assert_allclose(views[origin]["view_range"], span, atol=1e-6)


def test_stations_page_shows_only_seeing_stations_over_the_coast(products, strict_rerun, tmp_path):
    """One Stations page: every station's elevation, and the azimuth, range and range rate of
    each station that sees the vehicle (a station that never does has no azimuth or range
    logged), all over the whole coast."""
    blind = products.stations[0].id
    p = replace(
        products,
        windows=[w for w in products.windows if w.station != blind],
        look_angles=[
            la if la.station != blind else replace(la, visible=np.zeros_like(la.visible))
            for la in products.look_angles
        ],
    )
    path = coast.write_recording(p, tmp_path / "blind.rrd")
    views = _check_views_hold_logged_data(path)
    static = read_entity(path, f"/world/stations/{blind}", static=True)
    assert static["Points3D:show_labels"][0].to_list() == [False]
    page = [v for v in views if v["origin"] == "/series/look_angles"]
    assert len(page) == 4, page
    seeing = {w.station for w in p.windows}
    span = coast.coast_span(p)
    for v in page:
        stations = {line.split("/")[1] for line in v["contents"].splitlines()}
        expected = {la.station for la in p.look_angles} if "Elevation" in v["name"] else seeing
        assert stations == expected, v
        np.testing.assert_allclose(v["view_range"], span, atol=1e-6)


def test_colours_one_per_filter_and_chain():
    groups = [style.FILTER_COLORS, style.CHAIN_COLORS, style.POINTING_CHAIN_COLORS]
    every = [c for g in groups for c in g.values()] + [style.TRUTH_COLOR]
    assert len(set(every)) == len(every)
    for a, b in itertools.combinations(every, 2):
        assert np.linalg.norm(np.subtract(a, b)) >= 60.0, (a, b)
    # A pointing source wears its filter's or its chain's colour.
    assert style.source_color("radar:OP1:ekf") == style.FILTER_COLORS["ekf"]
    assert style.source_color("truth_start_j2") == style.CHAIN_COLORS["truth_start"]
    assert style.source_color("gains_two_body") == style.CHAIN_COLORS["gains"]
    assert style.source_color("elsewhere") is None


def test_series_wear_their_chain_colour(rrd, products):
    for ex in products.extrapolations:
        df = read_entity(rrd, f"/series/extrapolation_error_m/{ex.chain}/{ex.model}", static=True)
        colour = rr.components.Color(style.CHAIN_COLORS[ex.chain]).rgba
        assert df["SeriesLines:colors"][0].to_list() == [colour]


def test_legend_goes_where_the_lines_are_not():
    t = np.linspace(0.0, 100.0, 101)
    rising, falling = (t, t), (t, 100.0 - t)
    assert style.legend_corner([rising], (0.0, 100.0)) == "LeftTop"
    assert style.legend_corner([falling], (0.0, 100.0)) == "RightTop"
    assert (
        style.legend_corner([rising, falling], (0.0, 100.0)) == "RightTop"
    )  # every corner crossed: the first
    top = (t, np.where(t < 50, 1.0, 0.0))  # high left, low right
    assert style.legend_corner([top, (t, 0.5 + 0 * t)], (0.0, 100.0)) == "RightTop"
    high = (t, np.full_like(t, 1.0))
    low = (t[:30], np.zeros(30))  # only on the left
    assert style.legend_corner([high, low], (0.0, 100.0)) == "RightBottom"
    one = style.plot_legend([rising], (0.0, 100.0))
    assert one.visible.pa_array.to_pylist() == [False]


def test_nice_step():
    assert [style.nice_step(x) for x in (0.7, 1.0, 3.9, 5.0, 19.0, 430.0)] == [
        0.5,
        1.0,
        2.0,
        5.0,
        10.0,
        200.0,
    ]


def test_blueprint_builds(products):
    assert isinstance(coast.blueprint(products), rr.blueprint.Blueprint)


# --- viewer modes (nothing is started) ------------------------------------------------------------


def test_serve_sink_binds_loopback():
    sink = viewer.serve_sink(47321)  # constructing binds nothing
    assert 'bind_ip="127.0.0.1"' in repr(sink)
    assert "0.0.0.0" not in repr(sink)
    assert sink.uri == "rerun+http://127.0.0.1:47321/proxy"


def test_spawned_viewer_binds_loopback():
    """The native executable of the installed rerun-sdk (``python -m rerun`` fails to import on
    0.41.0; the ``rerun`` on PATH is a Python wrapper), bound to loopback."""
    cmd = viewer.viewer_command(47322)
    assert Path(cmd[0]).name == "rerun"
    assert Path(cmd[0]).parent.name == "rerun_cli"
    assert Path(cmd[0]).read_bytes()[:4] == b"\x7fELF"  # the native binary, not a script
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"
    assert cmd[cmd.index("--port") + 1] == "47322"
    assert "--headless" not in cmd
    assert "--headless" in viewer.viewer_command(47322, headless=True)


def test_printed_connect_command_binds_loopback():
    uri = viewer.serve_sink(47323).uri
    assert viewer.connect_command(uri) == f"rerun --bind 127.0.0.1 --connect {uri}"


def test_every_rerun_command_of_the_readme_binds_loopback():
    """Each ``rerun …`` command in a code span of the README carries ``--bind 127.0.0.1``
    (a bare ``rerun FILE.rrd`` or ``rerun --connect`` opens a gRPC server on 0.0.0.0)."""
    readme = (Path(__file__).parent.parent / "README.md").read_text()
    commands = re.findall(r"`(rerun\s[^`\n]*)`", readme)
    assert commands, "the README names no rerun command"
    unbound = [c for c in commands if "--bind 127.0.0.1" not in c]
    assert unbound == [], unbound


def test_unknown_viewer_mode_rejected(products, tmp_path):
    with pytest.raises(ValueError, match="viewer"):
        coast.write_recording(products, tmp_path / "x.rrd", viewer="web")
    assert not (tmp_path / "x.rrd").exists()


def test_write_creates_parent_directories(products, strict_rerun, tmp_path):
    path = coast.write_recording(products, tmp_path / "a" / "b" / "c.rrd")
    assert path.is_file()
    rrd_read.read_store(path)
    shutil.rmtree(tmp_path / "a")


# --- radar tracking (issue #3) ------------------------------------------------------------------


@pytest.fixture(scope="module")
def tracked() -> CoastProducts:
    return make_coast_products(tracking=True)


@pytest.fixture(scope="module")
def tracked_rrd(tracked, strict_rerun, tmp_path_factory) -> Path:
    return coast.write_recording(tracked, tmp_path_factory.mktemp("trk") / "tracked.rrd")


def rows(df, column: str = "Scalars:scalars") -> np.ndarray:
    """A multi-instance component column as a 2-D array (rows × instances)."""
    return np.asarray(df[column].to_list(), dtype=np.float64)


def estimate_leaves(est) -> set[str]:
    leaves = {"range_m", "az_mrad", "el_mrad"}
    errors = {f"error/{x}{s}" for x in leaves for s in ("", "_plus3sigma", "_minus3sigma")}
    errors |= {f"error/{x}" for x in ("pos_m", "pos_m_3sigma", "vel_m_s", "vel_m_s_3sigma")}
    errors |= {"error/los_m", "error/cross_m"}
    stats = ["nis", "nees_pos"] + (["nees"] if np.isfinite(est.nees).any() else [])
    errors |= {f"consistency/{x}{s}" for x in stats for s in ("", "_lower95", "_upper95")}
    if est.filter == "lkf_ca":
        errors |= {f"residual/{c}" for c in ("east_m", "north_m", "up_m")}
    else:
        errors |= {f"residual/{c}" for c in ("range_m", "az_mrad", "el_mrad")}
    return errors


def tracking_paths(p: CoastProducts) -> set[str]:
    tp = p.tracking
    paths = set()
    for m in tp.measurements:
        base = f"/tracking/{m.station}/measurements"
        paths |= {f"{base}/{x}" for x in ("range_km", "az_deg", "el_deg", "rejected")}
        paths.add(f"{base}/single_look_cross_m")
    for est in tp.estimates:
        paths |= {f"/tracking/{est.station}/{est.filter}/{x}" for x in estimate_leaves(est)}
        paths.add(f"/world/tracking/{est.station}/{est.filter}/track")
        paths.add(f"/world/tracking/{est.station}/frame")
        paths.add(f"/world/tracking/{est.station}/frame/{est.filter}/ellipsoid")
        cov = f"/covariance/{est.station}"
        paths |= {cov, f"{cov}/{est.filter}/ellipsoid_3sigma", f"{cov}/{est.filter}/estimate"}
        paths |= {
            f"{cov}/{est.filter}/at_cpa/ellipsoid_3sigma",
            f"{cov}/{est.filter}/at_cpa/estimate",
        }
    for pt in tp.pointing:
        paths.add(f"/pointing_source/{pt.station}/{pt.chain}")
        paths.add(f"/series/pointing_err_mrad/{pt.station}/{pt.chain}")
    return paths


def test_factory_tracking_is_optional(products, tracked):
    assert products.tracking is None and not tracking.has_tracking(products)
    assert tracking.has_tracking(tracked)
    tp = tracked.tracking
    assert {m.station for m in tp.measurements} == {"BIAK", "SHIP_FIJI"}
    assert {e.filter for e in tp.estimates} == {"lkf_ca", "lkf_polar", "ekf"}
    assert any(s.moving for s in tracked.stations if s.id == "SHIP_FIJI")


def test_tracking_entity_paths(tracked_rrd, tracked):
    paths = rrd_read.entity_paths(tracked_rrd)
    want = expected_paths(tracked) | tracking_paths(tracked)
    assert not want - paths, sorted(want - paths)
    extra = {p for p in paths - want if not p.startswith("/__properties")}
    assert not extra, sorted(extra)
    # lkf_polar has no full-state NEES: its entity is absent rather than all NaN.
    assert "/tracking/BIAK/lkf_polar/consistency/nees" not in paths


def test_tracking_timelines(tracked_rrd):
    for (entity, static), df in rrd_read.read_all(tracked_rrd).items():
        if not static:
            assert {"flight_time", "utc"} <= set(df.columns), entity
            assert "log_time" not in df.columns, entity


def test_measurements(tracked_rrd, tracked):
    for m in tracked.tracking.measurements:
        base = f"/tracking/{m.station}/measurements"
        for leaf, want in (
            ("range_km", m.range_m / 1000.0),
            ("az_deg", np.degrees(m.az_rad)),
            ("el_deg", np.degrees(m.el_rad)),
        ):
            df = read_entity(tracked_rrd, f"{base}/{leaf}")
            assert df.height == m.t_s.size
            np.testing.assert_allclose(scalars(df), want, rtol=0, atol=1e-12)
            np.testing.assert_allclose(flight_time_s(df), m.t_s, atol=1e-6)
        cross = scalars(read_entity(tracked_rrd, f"{base}/single_look_cross_m"))
        want = m.range_m * np.hypot(m.sigma_el_rad, np.cos(m.el_rad) * m.sigma_az_rad)
        np.testing.assert_allclose(cross, want, rtol=1e-12)


def test_rejected_flags_one_instance_per_filter(tracked_rrd, tracked):
    for m in tracked.tracking.measurements:
        entity = f"/tracking/{m.station}/measurements/rejected"
        df = read_entity(tracked_rrd, entity)
        assert df.height == m.t_s.size
        flags = rows(df)
        names = ["lkf_ca", "lkf_polar", "ekf"]  # the estimates' (scenario) order
        want = np.column_stack([m.rejected[f] for f in names]).astype(float)
        np.testing.assert_array_equal(flags, want)
        assert flags.sum() > 0
        legend = read_entity(tracked_rrd, entity, static=True)
        assert legend["SeriesLines:names"][0].to_list() == [
            f"{style.filter_label(f)} rejected" for f in names
        ]


def test_errors_with_3sigma_bounds(tracked_rrd, tracked):
    for est in tracked.tracking.estimates:
        base = f"/tracking/{est.station}/{est.filter}/error"
        for col, leaf, scale in ((0, "range_m", 1.0), (1, "az_mrad", 1e3), (2, "el_mrad", 1e3)):
            err = read_entity(tracked_rrd, f"{base}/{leaf}")
            assert err.height == est.t_s.size
            np.testing.assert_allclose(flight_time_s(err), est.t_s, atol=1e-6)
            np.testing.assert_allclose(scalars(err), est.aer_err[:, col] * scale, atol=1e-12)
            plus = scalars(read_entity(tracked_rrd, f"{base}/{leaf}_plus3sigma"))
            minus = scalars(read_entity(tracked_rrd, f"{base}/{leaf}_minus3sigma"))
            np.testing.assert_allclose(plus, 3.0 * est.aer_sigma[:, col] * scale, rtol=1e-12)
            np.testing.assert_allclose(minus, -plus, rtol=0)
        for leaf, value, sigma in (
            ("pos_m", est.pos_err_m, est.pos_sigma_m),
            ("vel_m_s", est.vel_err_m_s, est.vel_sigma_m_s),
        ):
            np.testing.assert_allclose(scalars(read_entity(tracked_rrd, f"{base}/{leaf}")), value)
            bound = scalars(read_entity(tracked_rrd, f"{base}/{leaf}_3sigma"))
            np.testing.assert_allclose(bound, 3.0 * sigma, rtol=1e-12)
        los = scalars(read_entity(tracked_rrd, f"{base}/los_m"))
        cross = scalars(read_entity(tracked_rrd, f"{base}/cross_m"))
        np.testing.assert_allclose(los, est.los_err_m, atol=1e-12)
        np.testing.assert_allclose(cross, est.cross_err_m, atol=1e-12)


def test_bounds_drawn_in_a_lighter_matching_colour(tracked_rrd, tracked):
    est = tracked.tracking.estimates[0]
    base = f"/tracking/{est.station}/{est.filter}/error/range_m"
    color = read_entity(tracked_rrd, base, static=True)["SeriesLines:colors"][0][0]
    bound = read_entity(tracked_rrd, f"{base}_plus3sigma", static=True)
    assert bound["SeriesLines:names"][0].to_list() == ["+3σ"]
    r, g, b = (color >> 24) & 255, (color >> 16) & 255, (color >> 8) & 255
    lr, lg, lb = style.lighter((r, g, b))
    assert bound["SeriesLines:colors"][0][0] == (lr << 24) | (lg << 16) | (lb << 8) | 255
    assert (r, g, b) == style.FILTER_COLORS[est.filter]


def test_consistency_series_and_chi2_bounds(tracked_rrd, tracked):
    for est in tracked.tracking.estimates:
        base = f"/tracking/{est.station}/{est.filter}/consistency"
        for leaf, values, dof in (
            ("nis", est.nis, 3),
            ("nees_pos", est.nees_pos, 3),
            ("nees", est.nees, est.dof_state),
        ):
            df = read_entity(tracked_rrd, f"{base}/{leaf}")
            ok = np.isfinite(values)
            if not ok.any():  # lkf_polar's full-state NEES
                assert df.is_empty() and est.filter == "lkf_polar" and leaf == "nees"
                continue
            assert df.height == ok.sum()  # NIS: every step but the initial one
            np.testing.assert_allclose(scalars(df), values[ok], rtol=1e-12)
            np.testing.assert_allclose(flight_time_s(df), est.t_s[ok], atol=1e-6)
            lo, hi = chi2_bounds(dof)
            for suffix, bound in (("_lower95", lo), ("_upper95", hi)):
                b = read_entity(tracked_rrd, f"{base}/{leaf}{suffix}")
                # constant: the first and last logged sample draw the line
                np.testing.assert_allclose(scalars(b), [bound, bound], rtol=1e-12)
                np.testing.assert_allclose(flight_time_s(b), est.t_s[ok][[0, -1]], atol=1e-6)
        assert np.isnan(est.nis[0])


def test_residuals_in_each_filters_measurement_space(tracked_rrd, tracked):
    for est in tracked.tracking.estimates:
        base = f"/tracking/{est.station}/{est.filter}/residual"
        if est.filter == "lkf_ca":
            comps = (("east_m", 1.0), ("north_m", 1.0), ("up_m", 1.0))
        else:
            comps = (("range_m", 1.0), ("az_mrad", 1e3), ("el_mrad", 1e3))
        for col, (leaf, scale) in enumerate(comps):
            df = read_entity(tracked_rrd, f"{base}/{leaf}")
            assert df.height == est.t_s.size - 1  # NaN at the initial step
            np.testing.assert_allclose(scalars(df), est.residual[1:, col] * scale, rtol=1e-12)


def test_covariance_ellipsoid_half_sizes_and_rotation(tracked_rrd, tracked):
    for est in tracked.tracking.estimates:
        entity = f"/world/tracking/{est.station}/frame/{est.filter}/ellipsoid"
        df = read_entity(tracked_rrd, entity)
        assert df.height == est.t_s.size  # every estimate (10 Hz), no subsampling
        np.testing.assert_allclose(flight_time_s(df), est.t_s, atol=1e-6)
        half = column_values(df, "Ellipsoids3D:half_sizes").astype(np.float64)
        eig = np.linalg.eigvalsh(est.pos_cov_enu_m2)
        np.testing.assert_allclose(half, 3.0 * np.sqrt(eig), rtol=1e-6)
        rot = Rotation.from_quat(column_values(df, "Ellipsoids3D:quaternions")).as_matrix()
        cov = np.einsum("nij,nj,nkj->nik", rot, (half / 3.0) ** 2, rot)
        scale = np.abs(est.pos_cov_enu_m2).max(axis=(1, 2), keepdims=True)
        assert np.abs(cov - est.pos_cov_enu_m2).max() / scale.min() < 1e-5


def station_frame(rrd: Path, station: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """Translation (N, 3) and rotation ECEF←ENU (N, 3, 3) of a station frame; static or not."""
    entity = f"/world/tracking/{station}/frame"
    df = read_entity(rrd, entity)
    if df.is_empty():
        df = read_entity(rrd, entity, static=True)
        static = True
    else:
        static = False
    df = df.filter(df["Transform3D:translation"].is_not_null())
    t = column_values(df, "Transform3D:translation").astype(np.float64)
    flat = column_values(df, "Transform3D:mat3x3").astype(np.float64)
    return t, flat.reshape(-1, 3, 3).transpose(0, 2, 1), static  # stored column-major


def test_ellipsoid_centres_in_the_station_enu_frame(tracked_rrd, tracked):
    """frame · centre reproduces the estimate in ECEF (float32 at Earth scale: < 1 m), and the
    frame is the station at the estimate times: static for a fixed station, time-varying for
    the sailing ship."""
    by_id = {s.id: s for s in tracked.stations}
    for est in tracked.tracking.estimates:
        st = by_id[est.station]
        trans, rot, static = station_frame(tracked_rrd, est.station)
        assert static is not st.moving
        idx = np.searchsorted(tracked.truth.t_s, est.t_s)
        np.testing.assert_allclose(
            trans, st.r_ecef_m[idx[:1]] if static else st.r_ecef_m[idx], atol=1.0
        )
        np.testing.assert_allclose(
            np.einsum("nij,nkj->nik", rot, rot), np.broadcast_to(np.eye(3), rot.shape), atol=1e-6
        )
        up = st.r_ecef_m[idx[0]] / np.linalg.norm(st.r_ecef_m[idx[0]])
        assert rot[0][:, 2] @ up > 0.99  # third column: local up
        df = read_entity(tracked_rrd, f"/world/tracking/{est.station}/frame/{est.filter}/ellipsoid")
        centres = column_values(df, "Ellipsoids3D:centers").astype(np.float64)
        ecef = np.einsum("nij,nj->ni", np.broadcast_to(rot, (centres.shape[0], 3, 3)), centres)
        assert np.abs(ecef + trans - est.r_ecef_m).max() < 1.0


def test_estimated_tracks(tracked_rrd, tracked):
    for est in tracked.tracking.estimates:
        df = read_entity(
            tracked_rrd, f"/world/tracking/{est.station}/{est.filter}/track", static=True
        )
        strip = np.asarray(df["LineStrips3D:strips"][0].to_list()[0])
        assert strip.shape == est.r_ecef_m.shape
        assert np.abs(strip - est.r_ecef_m).max() < 1.0


def test_pointing_changes():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.8, 0.9])
    src = np.array(["a", "a", "b", "b", "b", "b", "a"])
    times, states = tracking.pointing_changes(t, src)
    np.testing.assert_allclose(times, [0.0, 0.2, 0.5, 0.8, 0.9, 1.0])
    assert states == ["a", "b", "none", "b", "a", "none"]
    times, states = tracking.pointing_changes(np.array([5.0]), np.array(["x"]))
    assert times.tolist() == [5.0] and states == ["x"]
    assert tracking.pointing_changes(np.empty(0), np.empty(0, str))[1] == []


def test_pointing_lanes_change_exactly_at_source_switches(tracked_rrd, tracked):
    for pt in tracked.tracking.pointing:
        df = read_entity(tracked_rrd, f"/pointing_source/{pt.station}/{pt.chain}")
        states = np.array(column_values(df, "StateChange:state"))
        times = flight_time_s(df)
        real = states != tracking.NO_SOURCE
        switch = np.flatnonzero(pt.source[1:] != pt.source[:-1]) + 1
        gap = np.flatnonzero(np.diff(pt.t_s) > 0.15) + 1
        starts = np.union1d(np.r_[0, switch], gap)
        np.testing.assert_allclose(times[real], pt.t_s[starts], atol=1e-6)
        assert states[real].tolist() == pt.source[starts].tolist()
        # "none" after each gap's last sample and after the end
        np.testing.assert_allclose(
            times[~real], np.r_[pt.t_s[gap - 1], pt.t_s[-1]] + 0.1, atol=1e-6
        )
        config = read_entity(tracked_rrd, f"/pointing_source/{pt.station}/{pt.chain}", static=True)
        values = config["StateConfiguration:values"][0].to_list()
        assert values == [*dict.fromkeys(pt.source.tolist()), tracking.NO_SOURCE]
        colors = config["StateConfiguration:colors"][0].to_list()
        assert len(set(colors)) == len(colors)
        err = read_entity(tracked_rrd, f"/series/pointing_err_mrad/{pt.station}/{pt.chain}")
        np.testing.assert_allclose(scalars(err), pt.err_rad * 1e3, rtol=1e-12)
        np.testing.assert_allclose(flight_time_s(err), pt.t_s, atol=1e-6)
    lanes = {(p.station, p.chain) for p in tracked.tracking.pointing}
    assert ("BIAK", "chain1") in lanes  # the one with a gap
    assert tracking.source_label("radar:OP1:ekf") == "OP1 radar (EKF)"
    assert tracking.source_label("gains_j2") == "GAINS / J2"
    assert tracking.source_label("ins_two_body") == "INS / two-body"


def test_tracking_without_truth_has_no_errors(tracked, strict_rerun, tmp_path):
    nan = np.nan
    blind = [
        replace(
            e,
            aer_err=np.full_like(e.aer_err, nan),
            pos_err_m=np.full_like(e.pos_err_m, nan),
            vel_err_m_s=np.full_like(e.vel_err_m_s, nan),
            los_err_m=np.full_like(e.los_err_m, nan),
            cross_err_m=np.full_like(e.cross_err_m, nan),
            nees_pos=np.full_like(e.nees_pos, nan),
            nees=np.full_like(e.nees, nan),
        )
        for e in tracked.tracking.estimates
    ]
    p = replace(tracked, tracking=replace(tracked.tracking, estimates=blind, has_truth=False))
    path = coast.write_recording(p, tmp_path / "blind.rrd")
    paths = rrd_read.entity_paths(path)
    assert "/tracking/BIAK/ekf/error/range_m" not in paths
    assert "/tracking/BIAK/ekf/error/range_m_plus3sigma" not in paths
    assert "/tracking/BIAK/ekf/consistency/nees_pos" not in paths
    assert "/tracking/BIAK/ekf/consistency/nis" in paths
    assert "/world/tracking/BIAK/frame/ekf/ellipsoid" in paths
    # Its views: residuals and NIS instead of the error figures, each of logged data; the
    # covariance view centres the ellipsoids (no truth to be relative to) and has no estimate.
    assert "/covariance/BIAK/ekf/ellipsoid_3sigma" in paths
    assert "/covariance/BIAK/ekf/estimate" not in paths
    views = _check_views_hold_logged_data(path)
    assert not any("/error" in v["origin"] for v in views)
    _check_time_axes(path, (p.truth.t_s[0], p.truth.t_s[-1]))


def test_tracked_writes_read_back_identically(tracked_rrd, tracked, strict_rerun, tmp_path):
    again = coast.write_recording(tracked, tmp_path / "again.rrd")
    first, second = rrd_read.read_all(tracked_rrd), rrd_read.read_all(again)
    assert first.keys() == second.keys()
    for key, df in first.items():
        assert df.equals(second[key]), key


def test_untracked_blueprint_tabs(products):
    root = coast.blueprint(products).root_container
    assert isinstance(root, rr.blueprint.Tabs) and root.active_tab == 0
    assert [c.name for c in root.contents] == ["Overview", "Extrapolation", "Stations"]


def test_tracking_blueprint_structure(tracked):
    root = coast.blueprint(tracked).root_container
    assert isinstance(root, rr.blueprint.Tabs) and root.active_tab == 0
    names = [c.name for c in root.contents]
    assert names == [
        "Overview",
        "Extrapolation",
        "Stations",
        "Radar BIAK · Biak",
        "Radar SHIP_FIJI · SCI Nalanda (ship)",
        "Pointing",
    ]
    biak = root.contents[3]
    assert [c.name for c in biak.contents][:6] == [
        "EKF (primary)",  # summary["primary_filter"] first
        "LKF CA",
        "LKF polar",
        "Filters compared",
        "Measurements",
        "Innovations",
    ]
    assert biak.contents[6].name.startswith("BIAK 3σ ellipsoids, ENU, grid ")
    assert biak.active_tab == 0
    primary = biak.contents[0]
    assert isinstance(primary, rr.blueprint.Grid) and len(primary.contents) == 9
    assert len(biak.contents[2].contents) == 8  # lkf_polar: no full-state NEES plot
    assert len(biak.contents[5].contents) == 9  # 3 filters × 3 innovation components
    no_primary = replace(tracked, summary=tracked.summary.replaced(primary_filter=None))
    first = coast.blueprint(no_primary).root_container.contents[3].contents[0]
    assert first.name == "LKF CA (primary)"  # the first filter when the summary names none


def test_tracking_blueprint_views(tracked_rrd, tracked):
    views = rrd_read.blueprint_views(tracked_rrd)
    by_key = {(v["class"], v["origin"], v.get("contents", "")) for v in views}
    for est in tracked.tracking.estimates:
        err = f"/tracking/{est.station}/{est.filter}/error"
        cons = f"/tracking/{est.station}/{est.filter}/consistency"
        for leaf in ("range_m", "az_mrad", "el_mrad"):
            contents = "\n".join(
                f"+ $origin/{leaf}{s}" for s in ("", "_plus3sigma", "_minus3sigma")
            )
            assert ("TimeSeries", err, contents) in by_key, (err, leaf)
        assert ("TimeSeries", err, "+ $origin/pos_m\n+ $origin/pos_m_3sigma") in by_key
        assert ("TimeSeries", err, "+ $origin/vel_m_s\n+ $origin/vel_m_s_3sigma") in by_key
        los = [v for v in views if v["origin"] == err and "los_m" in v.get("contents", "")]
        assert len(los) == 1 and "+ $origin/cross_m" in los[0]["contents"]
        nis = "+ $origin/nis\n+ $origin/nis_lower95\n+ $origin/nis_upper95"
        assert ("TimeSeries", cons, nis) in by_key
        assert any(v["origin"] == cons and "nees_pos" in v.get("contents", "") for v in views)
    classes = {(v["class"], v["origin"]) for v in views}
    assert ("StateTimeline", "/pointing_source") in classes
    assert ("TimeSeries", "/series/pointing_err_mrad") in classes
    for st in ("BIAK", "SHIP_FIJI"):
        assert ("3D", f"/covariance/{st}") in classes
    # The existing views are all still there.
    assert {("3D", "/world"), ("Map", "/map"), ("StateTimeline", "/visibility")} <= classes
    assert rrd_read.blueprint_timeline(tracked_rrd) == "flight_time"


def test_tracked_views_hold_logged_data(tracked_rrd, tracked):
    _check_views_hold_logged_data(tracked_rrd)
    _check_time_axes(tracked_rrd, (tracked.truth.t_s[0], tracked.truth.t_s[-1]))


def test_radar_views_span_the_pass(tracked_rrd, tracked):
    """Every view of a radar station's tab shows its first to last measurement."""
    for m in tracked.tracking.measurements:
        pass_s = (m.t_s[0], m.t_s[-1])
        mine = [
            v
            for v in rrd_read.blueprint_views(tracked_rrd)
            if v["origin"].startswith(f"/tracking/{m.station}/")
            or v["origin"] == f"/tracking/{m.station}"
        ]
        assert len(mine) >= 30
        for v in mine:
            np.testing.assert_allclose(v["view_range"], pass_s, atol=1e-6, err_msg=v["name"])


def test_covariance_about_the_truth(tracked_rrd, tracked):
    """The ellipsoid's centre is the estimate minus the truth in the station's ENU frame; the
    static one is the sample nearest the smallest measured range."""
    est = next(e for e in tracked.tracking.estimates if e.station == "BIAK" and e.filter == "ekf")
    df = read_entity(tracked_rrd, "/covariance/BIAK/ekf/ellipsoid_3sigma")
    centres = column_values(df, "Ellipsoids3D:centers")
    t = df["flight_time"].dt.total_nanoseconds().to_numpy() / 1e9
    idx = np.searchsorted(est.t_s, t)
    r_truth = tracked.truth.r_ecef_m[np.searchsorted(tracked.truth.t_s, t)]
    st = next(s for s in tracked.stations if s.id == "BIAK")
    lat, lon = np.radians(st.lat_deg[0]), np.radians(st.lon_deg[0])
    east = np.array([-np.sin(lon), np.cos(lon), 0.0])
    north = np.array([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)])
    up = np.cross(east, north)
    rel = est.r_ecef_m[idx] - r_truth
    want = np.column_stack([rel @ east, rel @ north, rel @ up])
    np.testing.assert_allclose(centres, want, atol=0.05)  # float32 of ≤ km offsets
    np.testing.assert_allclose(np.linalg.norm(want, axis=1), est.pos_err_m[idx], rtol=1e-9)
    m = next(m for m in tracked.tracking.measurements if m.station == "BIAK")
    k = int(np.argmin(np.abs(t - m.t_s[np.argmin(m.range_m)])))
    cpa = read_entity(tracked_rrd, "/covariance/BIAK/ekf/at_cpa/ellipsoid_3sigma", static=True)
    np.testing.assert_allclose(column_values(cpa, "Ellipsoids3D:centers")[0], centres[k], atol=1e-3)


def test_without_truth_the_extrapolation_tab_is_left_out(tracked):
    """A real capture or a bare TDM replay (issue #13): no truth, no extrapolation error to
    plot — the tab is left out rather than shown empty (the viewer check fails empty views)."""
    blind = [replace(e, err_m=np.full_like(e.err_m, np.nan)) for e in tracked.extrapolations]
    p = replace(tracked, extrapolations=blind, pointing=[])
    names = [c.name for c in coast.blueprint(p).root_container.contents]
    assert "Extrapolation" not in names
    assert names[:2] == ["Overview", "Stations"]
    # one model with errors keeps the tab, with that model's view only
    half = [
        e if e.model == "j2" else replace(e, err_m=np.full_like(e.err_m, np.nan))
        for e in tracked.extrapolations
    ]
    tab = coast.extrapolation_tab(replace(tracked, extrapolations=half, pointing=[]))
    assert [v.name for v in tab.contents] == ["J2 extrapolation error (m)"]

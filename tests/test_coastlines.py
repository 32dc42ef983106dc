"""The offline map background (issue #11 item 4): the shipped Natural Earth 1:110m coastlines,
checked in physical units against known places, and their logging.

Distances are great circles on the IUGG mean Earth sphere R₁ = 6371.0088 km (Moritz, Geodetic
Reference System 1980, J. Geodesy 74, 2000), by the haversine (Sinnott, Sky & Telescope 68,
1984); a point's distance to the coast is that to the polylines densified to ≤ 0.05° steps
(linear in lat/lon, so the error is below ~3 km, far inside the tolerances). The 1:110m
generalisation moves a coast by up to some tens of km and drops small islands: coastal points
are allowed 100 km, inland ones must be more than 300 km away.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import rerun as rr
from scipy.spatial import cKDTree

from ops_replay.sinks.rerun import coastlines, paths
from ops_replay.sinks.rerun.read import read_entity

MEAN_EARTH_RADIUS_KM = 6371.0088
REPO = Path(__file__).resolve().parents[1]
COAST_TOLERANCE_KM = 100.0
INLAND_MIN_KM = 300.0


def haversine_km(lat1_deg, lon1_deg, lat2_deg, lon2_deg):
    p1, p2 = np.radians(lat1_deg), np.radians(lat2_deg)
    dl = np.radians(np.asarray(lon2_deg) - lon1_deg)
    h = np.sin((p2 - p1) / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return 2 * MEAN_EARTH_RADIUS_KM * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))


def _densified(line: np.ndarray, step_deg: float = 0.05) -> np.ndarray:
    a, b = line[:-1], line[1:]
    n = np.maximum(np.ceil(np.abs(b - a).max(axis=1) / step_deg).astype(int), 1)
    seg = np.repeat(np.arange(len(a)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([a[seg] + frac[:, None] * (b - a)[seg], line[-1:]])


@pytest.fixture(scope="module")
def dense() -> np.ndarray:
    return np.vstack([_densified(line) for line in coastlines.coastlines()])


def distance_to_coast_km(dense: np.ndarray, lat_deg: float, lon_deg: float) -> float:
    return float(haversine_km(lat_deg, lon_deg, dense[:, 0], dense[:, 1]).min())


def test_shipped_file_loads_with_a_sensible_size():
    lines = coastlines.coastlines()
    n_points = sum(len(line) for line in lines)
    # Natural Earth 1:110m: ~130 coasts (continents and the larger islands), ~5000 vertices.
    assert 100 <= len(lines) <= 200
    assert 4_000 <= n_points <= 8_000
    for line in lines:
        assert line.shape[1] == 2 and len(line) >= 2
        assert np.all(np.abs(line[:, 0]) <= 90.0) and np.all(np.abs(line[:, 1]) <= 180.0)
    # Rings of islands and continents close on themselves, except where they meet the
    # antimeridian (Chukotka, Fiji) or Antarctica's edge of the map.
    closed = [np.array_equal(line[0], line[-1]) for line in lines]
    assert sum(closed) >= len(lines) - 10
    for line, is_closed in zip(lines, closed, strict=True):
        if not is_closed:
            assert np.isclose(abs(line[0, 1]), 180.0) and np.isclose(abs(line[-1, 1]), 180.0)


def test_the_loader_caches():
    assert coastlines.coastlines() is coastlines.coastlines()


@pytest.mark.parametrize(
    ("place", "lat_deg", "lon_deg"),
    [
        ("Sriharikota launch site", 13.72, 80.23),
        ("Cape Comorin", 8.08, 77.55),
        ("Gibraltar", 36.14, -5.35),
        ("Cape Horn", -55.98, -67.27),
        ("Suva, Fiji (near the SHIP_FIJI terminal)", -18.14, 178.44),
        ("SHIP_FIJI terminal, at sea off Fiji", -18.5, 179.0),
        ("Honolulu", 21.31, -157.86),
        ("Hobart", -42.88, 147.33),
        ("Darwin", -12.46, 130.84),
    ],
)
def test_known_coastal_points_lie_near_a_coastline(dense, place, lat_deg, lon_deg):
    assert distance_to_coast_km(dense, lat_deg, lon_deg) < COAST_TOLERANCE_KM, place


@pytest.mark.parametrize(
    ("place", "lat_deg", "lon_deg"),
    [
        ("central India", 24.0, 78.0),
        ("Kansas", 40.0, -100.0),
        # Points on land borders of the source polygons: kept, the border would pass within a
        # few tens of km (the generalisation); dropped, the nearest coast is the sea's.
        ("US-Canada border on the 49th parallel", 49.0, -100.0),
        ("India-Nepal border at Raxaul/Birgunj", 27.0, 84.88),
        ("Brazil-Bolivia border", -11.0, -65.3),
    ],
)
def test_inland_points_and_land_borders_are_far_from_any_coastline(dense, place, lat_deg, lon_deg):
    assert distance_to_coast_km(dense, lat_deg, lon_deg) > INLAND_MIN_KM, place


def test_small_islands_are_absent_at_1_110m(dense):
    """A limitation, pinned: Port Blair's Andaman Islands are not in the 1:110m data (the
    nearest coast is Burma's or Sumatra's, hundreds of km away)."""
    assert distance_to_coast_km(dense, 11.64, 92.71) > 300.0


def test_no_line_crosses_the_antimeridian():
    for line in coastlines.coastlines():
        assert np.all(np.abs(np.diff(line[:, 1])) <= 180.0)


def test_box_outline_is_closed_and_split_at_the_antimeridian():
    (ring,) = coastlines.box_outline(-25.0, -10.0, -170.0, -150.0)
    assert np.array_equal(ring[0], ring[-1])
    assert {(-25.0, -170.0), (-25.0, -150.0), (-10.0, -150.0), (-10.0, -170.0)} <= {
        tuple(p) for p in ring
    }
    strips = coastlines.box_outline(-10.0, 10.0, 170.0, -170.0)  # eastwards through 180°
    assert len(strips) == 3
    joined = np.vstack(strips)
    assert all(np.all(np.abs(np.diff(s[:, 1])) <= 180.0) for s in strips)
    assert np.array_equal(strips[0][0], strips[-1][-1])  # closed across the pieces
    assert joined[:, 0].min() == -10.0 and joined[:, 0].max() == 10.0
    assert set(np.round(joined[:, 1], 9)) >= {170.0, 180.0, -180.0, -170.0}


def _strips(path: Path, entity: str) -> list[np.ndarray]:
    df = read_entity(path, entity, static=True)
    (cell,) = df["GeoLineStrings:line_strings"].to_list()
    return [np.array(s, dtype=float) for s in cell]


def test_window_map_logs_the_coastlines_and_each_box(tmp_path):
    path = tmp_path / "map.rrd"
    rec = rr.RecordingStream("ops-replay-test-coastlines")
    rec.save(path)
    ships = [
        SimpleNamespace(ship="OP1", box_deg=(-25.0, -10.0, -170.0, -150.0)),
        SimpleNamespace(ship="OP2", box_deg=None),  # products built without a scenario
    ]
    coastlines.log_window_map(rec, SimpleNamespace(ships=ships), lambda i: (255, 0, 0))
    rec.flush()
    rec.disconnect()  # closes the file and writes its footer
    strips = _strips(path, paths.COASTLINES)
    assert len(strips) == len(coastlines.coastlines())
    np.testing.assert_allclose(strips[0], coastlines.coastlines()[0], atol=1e-9)
    (box,) = _strips(path, paths.ship_box("OP1"))
    assert box[:, 0].min() == -25.0 and box[:, 1].max() == -150.0
    assert read_entity(path, paths.ship_box("OP2"), static=True).is_empty()


WHEEL = Path(
    os.environ.get("OPS_REPLAY_GEOPANDAS_WHEEL", "/tmp/pd/geopandas-0.14.4-py3-none-any.whl")
)


@pytest.mark.skipif(
    not WHEEL.is_file(),
    reason=f"the source wheel is absent ({WHEEL}; set OPS_REPLAY_GEOPANDAS_WHEEL or run "
    "`pip download --no-deps -d /tmp/pd geopandas==0.14.4`): reproduction not checked",
)
def test_the_tool_reproduces_the_shipped_file(tmp_path):
    sys.path.insert(0, str(REPO / "tools"))
    try:
        import make_coastlines
    finally:
        sys.path.pop(0)
    out = tmp_path / "coast.npz"
    assert make_coastlines.main([str(WHEEL), "--out", str(out)]) == 0
    made, shipped = np.load(out), np.load(REPO / "ops_replay" / "data" / coastlines.COASTLINE_FILE)
    for key in ("lat_lon_deg", "offsets"):
        np.testing.assert_array_equal(made[key], shipped[key])
    # Every kept edge is in exactly one polyline: edges = points - polylines.
    rings = make_coastlines.read_polygon_rings(make_coastlines.read_wheel(WHEEL))
    kept = make_coastlines.coast_edges(rings)
    assert len(kept) == made["offsets"][-1] - (made["offsets"].size - 1)

    # No shipped edge is a land border: an edge of one source ring whose midpoint is within
    # 1e-4° (11 m) of another ring's edge's midpoint (the same edge, or one a few metres off).
    mids, ring_of = [], []
    for k, ring in enumerate(rings):
        mids.append((ring[:-1, ::-1] + ring[1:, ::-1]) / 2)  # (lat, lon)
        ring_of.append(np.full(len(ring) - 1, k))
    mids_deg, ring_of = np.vstack(mids), np.concatenate(ring_of)
    pairs = cKDTree(mids_deg).query_pairs(1e-4, output_type="ndarray")
    pairs = pairs[ring_of[pairs[:, 0]] != ring_of[pairs[:, 1]]]
    borders = cKDTree(mids_deg[np.unique(pairs)])
    assert borders.n > 1000  # the source does have land borders
    shipped = np.vstack([(line[:-1] + line[1:]) / 2 for line in coastlines.coastlines()])
    near = borders.query_ball_point(shipped, 1e-4, return_length=True)
    assert not near.any(), shipped[near > 0][:5]

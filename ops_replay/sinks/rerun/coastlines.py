"""The offline map background: coastlines (and the ships' ocean boxes) as geo lines.

The MapView draws its tiles from the network; offline it is black. The coastlines give the
ground track its context without tiles (which still show, underneath, when a network is there).

Data: ``ops_replay/data/ne_110m_coastline.npz``, shipped with the package and never downloaded:
the coasts of Natural Earth 1:110m Admin 0 - Countries (public domain,
https://www.naturalearthdata.com/), land borders removed, made by ``tools/make_coastlines.py``
(provenance and licence: ``ops_replay/data/NATURAL_EARTH.md``). Arrays: ``lat_lon_deg``
(n, 2) float32 and ``offsets`` (m + 1,) int64; polyline k is
``lat_lon_deg[offsets[k]:offsets[k + 1]]``. The 1:110m generalisation puts the coast within
~10-100 km of the true one.

Entities (:mod:`.paths`): ``/map/coastlines`` (static GeoLineStrings, thin and muted so that
the tracks stay prominent) and ``/map/ships/{ship}/box`` (static closed GeoLineStrings).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable
from importlib import resources

import numpy as np
import rerun as rr

from ...core.ground_track import split_at_antimeridian
from ...products.pslv_window import WindowProducts
from . import paths
from .style import Rgb

__all__ = [
    "COASTLINE_FILE",
    "MAP_ZOOM",
    "box_outline",
    "coastlines",
    "log_coastlines",
    "log_window_map",
]

COASTLINE_FILE = "ne_110m_coastline.npz"
"""In ``ops_replay/data`` (package data)."""

MAP_ZOOM = 2.0
"""A MapView zoom that shows the oceans around the tracks (tile zoom level: 2**z tiles across
the world). Without one, rerun 0.41's MapView opens at tile zoom 16 on one point once any geo
entity is temporal (the vehicle, the day's points): a black view offline, a street online."""

COASTLINE_COLOR: Rgb = (120, 135, 150)
_COASTLINE_RADIUS = rr.components.Radius.ui_points(0.75)
_BOX_RADIUS = rr.components.Radius.ui_points(1.0)
_BOX_STEP_DEG = 1.0  # the box's parallels are densified so that any projection draws them right


@functools.cache
def coastlines() -> tuple[np.ndarray, ...]:
    """The shipped coastlines as (k, 2) float64 [lat_deg, lon_deg] polylines (read once), none
    crossing the antimeridian (split there as the ground tracks are)."""
    with resources.files("ops_replay").joinpath("data", COASTLINE_FILE).open("rb") as f:
        data = np.load(f)
        lat_lon, offsets = data["lat_lon_deg"].astype(np.float64), data["offsets"]
    lines: list[np.ndarray] = []
    for start, stop in itertools.pairwise(offsets):
        line = lat_lon[start:stop]
        lines += split_at_antimeridian(line[:, 0], line[:, 1])
    for line in lines:
        line.flags.writeable = False
    return tuple(lines)


def log_coastlines(rec: rr.RecordingStream) -> None:
    """``/map/coastlines``, static."""
    rec.log(
        paths.COASTLINES,
        rr.GeoLineStrings(
            lat_lon=list(coastlines()), radii=[_COASTLINE_RADIUS], colors=[COASTLINE_COLOR]
        ),
        static=True,
    )


def box_outline(
    lat_min_deg: float, lat_max_deg: float, lon_min_deg: float, lon_max_deg: float
) -> list[np.ndarray]:
    """The closed outline of a lat/lon box as [lat_deg, lon_deg] strips, counter-clockwise from
    its south-west corner; lon_max < lon_min: eastwards through 180° (split there)."""
    span = (lon_max_deg - lon_min_deg) % 360.0
    n = max(int(np.ceil(span / _BOX_STEP_DEG)), 1)
    lon = lon_min_deg + np.linspace(0.0, span, n + 1)
    south = np.column_stack([np.full(lon.size, lat_min_deg), lon])
    north = np.column_stack([np.full(lon.size, lat_max_deg), lon[::-1]])
    ring = np.vstack([south, north, south[:1]])
    ring[:, 1] = (ring[:, 1] + 180.0) % 360.0 - 180.0
    return split_at_antimeridian(ring[:, 0], ring[:, 1])


def log_window_map(
    rec: rr.RecordingStream, p: WindowProducts, ship_color: Callable[[int], Rgb]
) -> None:
    """The launch-window map's background: the coastlines and each ship's ocean box, in
    ``ship_color(i)`` (the i-th ship's colour of the recording)."""
    log_coastlines(rec)
    for i, s in enumerate(p.ships):
        if s.box_deg is None:
            continue
        rec.log(
            paths.ship_box(s.ship),
            rr.GeoLineStrings(
                lat_lon=box_outline(*s.box_deg),
                radii=[_BOX_RADIUS],
                colors=[ship_color(i)],
            ),
            static=True,
        )

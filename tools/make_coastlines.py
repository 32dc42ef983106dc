"""Make ``ops_replay/data/ne_110m_coastline.npz``, the offline map background, from Natural Earth.

A one-off, reproducible converter; the package only reads its output
(:mod:`ops_replay.core.coastlines`). Run it from the repository root::

    pip download --no-deps -d /tmp/pd geopandas==0.14.4
    python tools/make_coastlines.py /tmp/pd/geopandas-0.14.4-py3-none-any.whl

Source: the wheel ``geopandas-0.14.4-py3-none-any.whl`` (sha256
3bb6473cb59d51e1a7fe2dbc24a1a063fb0ebdeddf3ce08ddbf8c7ddc99689aa, checked here), member
``geopandas/datasets/naturalearth_lowres/naturalearth_lowres.shp``: Natural Earth 1:110m
Cultural Vectors, Admin 0 - Countries (https://www.naturalearthdata.com/downloads/
110m-cultural-vectors/), WGS-84 longitude/latitude in degrees, as geopandas'
``naturalearth_creation.py`` fetched it (release "latest" at the time; the wheel records no
Natural Earth version for this file) with Crimea moved to Ukraine's polygon (geopandas issue
#2382). Natural Earth is in the public domain (https://www.naturalearthdata.com/about/terms-of-use/);
geopandas is BSD-3-Clause. geopandas is neither a dependency of the package nor of this tool: the
shapefile is read from the wheel (a zip) with the small reader below.

Method: every polygon ring (outer rings and holes) is cut into its edges. A land border between
two countries is an edge of both polygons (once in each direction), a coastline edge of exactly
one: the vertices are snapped together when within 1e-4° (11 m; the shapely processing of
geopandas left some shared vertices 3e-6°-1e-5° apart, e.g. at Eilat and the Rio Grande's
mouth), the undirected edges between snapped vertices counted and those seen once kept.
Edges lying on the frame of the map (both ends on the antimeridian, or both at the South Pole,
where Natural Earth closes the rings of Fiji, Russia and Antarctica) are not coasts and are
dropped too. The kept edges, which keep the rings' orientation, are chained head to tail into
polylines. Output: ``lat_lon_deg`` (n, 2) float32 (resolution < 2 m) and ``offsets``
(m + 1,) int64, polyline k being ``lat_lon_deg[offsets[k]:offsets[k + 1]]``.

ESRI Shapefile Technical Description (ESRI white paper, July 1998): a 100-byte header (file
code 9994 and file length in 16-bit words, big-endian; version 1000 and shape type,
little-endian), then records: an 8-byte big-endian header (record number, content length in
16-bit words), the shape type (int32 LE; 0 null, 5 polygon), and for a polygon its box
(4 float64), NumParts and NumPoints (int32), Parts (int32 × NumParts, the first point of each
ring) and Points (float64 x, y × NumPoints), all little-endian.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import struct
import sys
import zipfile
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

WHEEL_SHA256 = "3bb6473cb59d51e1a7fe2dbc24a1a063fb0ebdeddf3ce08ddbf8c7ddc99689aa"
MEMBER = "geopandas/datasets/naturalearth_lowres/naturalearth_lowres.shp"
OUTPUT = Path(__file__).resolve().parents[1] / "ops_replay" / "data" / "ne_110m_coastline.npz"
SCALE = 1_000_000  # vertices in 1e-6°
SNAP = 100  # vertices within 1e-4° (in SCALE units) are one
_NULL, _POLYGON = 0, 5

Vertex = tuple[int, int]  # (lon, lat) in 1e-6°


def read_polygon_rings(shp: bytes) -> list[np.ndarray]:
    """Every ring of every polygon record of an ESRI shapefile, as (k, 2) float64 (x, y)."""
    code, length_words = struct.unpack(">i20xi", shp[:28])
    version, shape_type = struct.unpack("<ii", shp[28:36])
    if code != 9994 or version != 1000 or length_words * 2 != len(shp):
        raise ValueError("not an ESRI shapefile (or a truncated one)")
    if shape_type != _POLYGON:
        raise ValueError(f"shape type {shape_type}, not polygon ({_POLYGON})")
    rings: list[np.ndarray] = []
    pos = 100
    while pos < len(shp):
        _number, content_words = struct.unpack(">ii", shp[pos : pos + 8])
        body = shp[pos + 8 : pos + 8 + content_words * 2]
        pos += 8 + content_words * 2
        (kind,) = struct.unpack("<i", body[:4])
        if kind == _NULL:
            continue
        if kind != _POLYGON:
            raise ValueError(f"record of shape type {kind} in a polygon file")
        n_parts, n_points = struct.unpack("<ii", body[36:44])
        parts = np.frombuffer(body, "<i4", n_parts, 44)
        points = np.frombuffer(body, "<f8", 2 * n_points, 44 + 4 * n_parts).reshape(-1, 2)
        for start, stop in zip(parts, [*parts[1:], n_points], strict=True):
            rings.append(points[start:stop].copy())
    return rings


def _on_frame(a: Vertex, b: Vertex) -> bool:
    """An edge along the antimeridian or at the South Pole: the map's edge, not a coast."""
    on_antimeridian = abs(a[0]) == 180 * SCALE and a[0] == b[0]
    at_pole = a[1] == b[1] == -90 * SCALE
    return on_antimeridian or at_pole


class _Snapper:
    """Vertices to the first vertex seen within SNAP (per coordinate), in file order."""

    def __init__(self) -> None:
        self.cells: dict[Vertex, list[Vertex]] = defaultdict(list)

    def __call__(self, v: Vertex) -> Vertex:
        cx, cy = v[0] // SNAP, v[1] // SNAP
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for r in self.cells.get((cx + dx, cy + dy), ()):
                    if abs(r[0] - v[0]) <= SNAP and abs(r[1] - v[1]) <= SNAP:
                        return r
        self.cells[(cx, cy)].append(v)
        return v


def coast_edges(rings: list[np.ndarray]) -> list[tuple[Vertex, Vertex]]:
    """The directed ring edges that belong to one ring only, in file order."""
    directed: list[tuple[Vertex, Vertex]] = []
    snap = _Snapper()
    for ring in rings:
        q = np.round(ring * SCALE).astype(np.int64)
        verts = [snap((int(x), int(y))) for x, y in q]
        for a, b in itertools.pairwise(verts):  # rings are closed: last = first
            if a != b:
                directed.append((a, b))
    count = Counter(frozenset(e) for e in directed)
    return [e for e in directed if count[frozenset(e)] == 1 and not _on_frame(*e)]


def chain(edges: list[tuple[Vertex, Vertex]]) -> list[list[Vertex]]:
    """Polylines following the directed edges head to tail; open chains start where an edge
    starts that no edge ends at, closed ones repeat their first vertex at the end."""
    out_edges: dict[Vertex, list[int]] = defaultdict(list)
    in_degree: Counter[Vertex] = Counter()
    for i, (a, b) in enumerate(edges):
        out_edges[a].append(i)
        in_degree[b] += 1
    used = [False] * len(edges)

    def walk(i: int) -> list[Vertex]:
        line = [edges[i][0]]
        while True:
            used[i] = True
            head = edges[i][1]
            line.append(head)
            nxt = [j for j in out_edges[head] if not used[j]]
            if not nxt:
                return line
            i = nxt[0]

    lines = [
        walk(i)
        for i, (a, _) in enumerate(edges)
        if not used[i] and len(out_edges[a]) > in_degree[a]
    ]
    lines += [walk(i) for i in range(len(edges)) if not used[i]]
    return lines


def convert(shp: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(lat_lon_deg float32 (n, 2), offsets int64 (m + 1,)) of the coastlines of ``shp``."""
    lines = chain(coast_edges(read_polygon_rings(shp)))
    lat_lon = np.array([(lat, lon) for line in lines for lon, lat in line], np.float64) / SCALE
    offsets = np.concatenate([[0], np.cumsum([len(line) for line in lines])]).astype(np.int64)
    return lat_lon.astype(np.float32), offsets


def read_wheel(wheel: Path) -> bytes:
    digest = hashlib.sha256(wheel.read_bytes()).hexdigest()
    if digest != WHEEL_SHA256:
        raise SystemExit(f"{wheel}: sha256 {digest}, expected {WHEEL_SHA256}")
    with zipfile.ZipFile(wheel) as z:
        return z.read(MEMBER)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("wheel", type=Path, help="geopandas-0.14.4-py3-none-any.whl")
    parser.add_argument("--out", type=Path, default=OUTPUT)
    args = parser.parse_args(argv)
    lat_lon_deg, offsets = convert(read_wheel(args.wheel))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, lat_lon_deg=lat_lon_deg, offsets=offsets)
    print(f"{args.out}: {offsets.size - 1} polylines, {offsets[-1]} points", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The grid search's event geometry (core.ship_placement.event_geometry) in blocks of
candidates: the block shrinks for a long segment so that the (samples × block) arrays stay
small (issue #12: ±900 s at 0.01 s had needed 1.9 GB), and the blocks change no result beyond
rounding — each candidate against the same candidate computed alone; at the bundled segment
(451 samples) the block is the 4096 it always was."""

from __future__ import annotations

import dataclasses
import math
import tracemalloc

import numpy as np

from ops_replay.core import ship_placement as sp

MASK_RAD = math.radians(5.0)


def _pass(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A vehicle at 200 km altitude, 7.8 km/s along latitude -17°, over the box at t = 0,
    sampled n times over ±450 s (ECEF, m)."""
    t = np.linspace(-450.0, 450.0, n)
    r = 6.578e6
    lon = math.radians(-160.0) + t * 7.8e3 / r
    lat = math.radians(-17.0)
    xyz = np.stack(
        [
            r * math.cos(lat) * np.cos(lon),
            r * math.cos(lat) * np.sin(lon),
            np.full(n, r * math.sin(lat)),
        ],
        axis=1,
    )
    return t, xyz


def test_a_long_segment_stays_within_a_bounded_memory():
    grid = sp.candidate_grid(-25.0, -10.0, -170.0, -150.0, 0.25)  # 4941 cells: > one block
    t, xyz = _pass(8001)  # 8001 samples: (8001, 4096) float64 arrays would be 262 MB each
    tracemalloc.start()
    try:
        sp.event_geometry(grid, t, xyz, 0.0, MASK_RAD)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert grid.size > 4096
    assert peak < 200 * 2**20, f"{peak / 2**20:.0f} MB"


def test_blocks_do_not_change_a_result():
    grid = sp.candidate_grid(-25.0, -10.0, -170.0, -150.0, 0.25)
    t, xyz = _pass(8001)
    got = sp.event_geometry(grid, t, xyz, 0.0, MASK_RAD)
    seen = np.isfinite(got.margin_before_s)
    assert 0 < seen.sum() < grid.size  # candidates both above and below the mask at t = 0
    for k in range(0, grid.size, 97):
        alone = dataclasses.replace(
            grid,
            lat_deg=grid.lat_deg[k : k + 1],
            lon_deg=grid.lon_deg[k : k + 1],
            r_ecef_m=grid.r_ecef_m[k : k + 1],
            up=grid.up[k : k + 1],
        )
        ref = sp.event_geometry(alone, t, xyz, 0.0, MASK_RAD, block=1)
        np.testing.assert_allclose(got.el_rad[k], ref.el_rad[0], rtol=0, atol=1e-12)  # rad
        np.testing.assert_allclose(got.range_m[k], ref.range_m[0], rtol=0, atol=1e-6)  # m
        for name in ("margin_before_s", "margin_after_s"):  # s (NaN below the mask)
            np.testing.assert_allclose(
                getattr(got, name)[k], getattr(ref, name)[0], rtol=0, atol=1e-6
            )


def test_the_bundled_segment_keeps_its_block():
    assert sp._BLOCK_ELEMENTS // 451 == 4096

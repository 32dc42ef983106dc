"""Where to put the ship terminals: event geometry over a candidate grid and the launch days.

For every candidate position (geodetic φ, λ, h on a grid over an ocean box) and every launch
day, the vehicle's Earth-fixed position around each critical event (PS4 ignition, spacecraft
separation) gives:

- the elevation and slant range of the event itself (geometric, from the ellipsoid normal:
  sin el = û·ρ / |ρ|, û the geodetic up of :func:`ops_replay.core.frames.enu_from_ecef_matrix`,
  ρ = r_vehicle − r_candidate, Vallado 4th ed. Alg. 27);
- the visibility margins: how long before the event the vehicle rose above the mask (the start
  of the pass that contains the event) and how long after it it stays above.

The whole grid is evaluated at once as matrix products, (K samples) × (N candidates):
û·ρ = S ûᵀ − (c·û) and |ρ|² = |S|² + |c|² − 2 S cᵀ, in blocks of candidates to bound memory.
Crossings are located by linear interpolation of g = û·ρ − |ρ| sin(mask) between samples
(error ≈ Δt² |g''| / (8 |g'|), < 0.1 s at a 4 s step on these passes; the chosen positions are
re-evaluated exactly with :func:`ops_replay.core.events.find_windows` by the caller). A margin
that reaches the edge of the sampled segment is a lower bound and is flagged (``saturated``).

The worst day of each figure is the minimum over days (maximum for the slant range). Distances
between ships are great circles on the mean Earth sphere R₁ = 6371.0088 km (IUGG, Moritz 2000;
haversine, Sinnott 1984): within 0.5 % of the ellipsoidal geodesic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import WGS84, EarthModel
from .frames import geodetic_to_ecef

__all__ = [
    "CRITERIA",
    "CandidateGrid",
    "EventGeometry",
    "candidate_grid",
    "coverage_circle",
    "event_geometry",
    "great_circle_m",
    "worst_day",
]

MEAN_RADIUS_M = 6371008.8
"""IUGG mean Earth radius R₁ (Moritz, Geodetic Reference System 1980, J. Geodesy 74, 2000)."""

CRITERIA = ("elevation", "slant_range", "margin_before", "margin_after", "margin")
"""What a ship maximises on its worst day: event elevation; (minus) slant range; the
visibility margin before the event, after it, or the smaller of the two."""


@dataclass(frozen=True)
class CandidateGrid:
    """Candidate positions on a regular (φ, λ) grid, flattened: index = i_lat * n_lon + i_lon."""

    lat_deg: np.ndarray  # (N,)
    lon_deg: np.ndarray  # (N,)
    height_m: float
    n_lat: int
    n_lon: int
    r_ecef_m: np.ndarray  # (N, 3)
    up: np.ndarray  # (N, 3) geodetic up unit vectors

    @property
    def size(self) -> int:
        return int(self.lat_deg.size)


def candidate_grid(
    lat_min_deg: float,
    lat_max_deg: float,
    lon_min_deg: float,
    lon_max_deg: float,
    step_deg: float,
    height_m: float = 0.0,
    earth: EarthModel = WGS84,
) -> CandidateGrid:
    """Grid points φ = φ_min + k Δ (inclusive of the bounds when they fall on the step); longitude
    bounds may cross ±180° (lon_max < lon_min means "eastwards through 180°")."""
    n_lat = math.floor((lat_max_deg - lat_min_deg) / step_deg + 1e-9) + 1
    span = (lon_max_deg - lon_min_deg) % 360.0 or (360.0 if lon_max_deg != lon_min_deg else 0.0)
    n_lon = math.floor(span / step_deg + 1e-9) + 1
    lat1 = lat_min_deg + step_deg * np.arange(n_lat)
    lon1 = lon_min_deg + step_deg * np.arange(n_lon)
    lon1 = (lon1 + 180.0) % 360.0 - 180.0
    lat, lon = (a.ravel() for a in np.meshgrid(lat1, lon1, indexing="ij"))
    lat_r, lon_r = np.radians(lat), np.radians(lon)
    up = np.stack(
        [np.cos(lat_r) * np.cos(lon_r), np.cos(lat_r) * np.sin(lon_r), np.sin(lat_r)], axis=-1
    )
    r = geodetic_to_ecef(lat_r, lon_r, np.full(lat.shape, float(height_m)), earth)
    return CandidateGrid(lat, lon, float(height_m), n_lat, n_lon, r, up)


@dataclass(frozen=True)
class EventGeometry:
    """One event on one day seen from every candidate (N,): SI units."""

    el_rad: np.ndarray
    range_m: np.ndarray
    margin_before_s: np.ndarray  # NaN where the event is below the mask
    margin_after_s: np.ndarray
    before_saturated: np.ndarray  # bool: the pass starts before the sampled segment
    after_saturated: np.ndarray


def _crossing(t_lo, t_hi, g_lo, g_hi):
    """Linear zero of g between two samples."""
    frac = g_lo / np.where(g_lo == g_hi, 1.0, g_lo - g_hi)
    return t_lo + frac * (t_hi - t_lo)


_BLOCK_ELEMENTS = 4096 * 451  # the default block at the bundled segment (±900 s at 4 s)


def event_geometry(
    grid: CandidateGrid,
    t_s: np.ndarray,
    r_ecef_m: np.ndarray,
    t_event_s: float,
    mask_rad: float,
    block: int = 4096,
) -> EventGeometry:
    """Elevation and range at ``t_event_s`` (which must be one of the samples ``t_s``) and the
    visibility margins, for every candidate; ``r_ecef_m`` (K, 3) is the vehicle on ``t_s``."""
    t = np.asarray(t_s, float)
    s = np.asarray(r_ecef_m, float)
    # (K, block) arrays: the block shrinks with a segment longer than the bundled one (451
    # samples) so that each stays under _BLOCK_ELEMENTS (≈ 15 MB). The columns are
    # independent: only the matrix products' rounding may differ (≈ 1e-15 relative).
    block = max(1, min(block, _BLOCK_ELEMENTS // max(len(t), 1)))
    k0 = int(np.argmin(np.abs(t - t_event_s)))
    if abs(t[k0] - t_event_s) > 1e-9:
        raise ValueError("the event time must be one of the segment's samples")
    n = grid.size
    out = {k: np.empty(n) for k in ("el", "rng", "mb", "ma")}
    sat_b = np.zeros(n, bool)
    sat_a = np.zeros(n, bool)
    s2 = np.einsum("ij,ij->i", s, s)[:, None]  # (K, 1)
    smask = math.sin(mask_rad)
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        c, u = grid.r_ecef_m[lo:hi], grid.up[lo:hi]
        c2 = np.einsum("ij,ij->i", c, c)[None, :]
        up_rho = s @ u.T - np.einsum("ij,ij->i", c, u)[None, :]  # (K, B) û·ρ
        rho = np.sqrt(np.maximum(s2 + c2 - 2.0 * (s @ c.T), 0.0))  # (K, B) |ρ|
        g = up_rho - rho * smask  # > 0: above the mask
        out["el"][lo:hi] = np.arcsin(np.clip(up_rho[k0] / rho[k0], -1.0, 1.0))
        out["rng"][lo:hi] = rho[k0]
        vis = g > 0.0
        seen = vis[k0]
        # Before: the last sample at or before k0 that is below the mask.
        back = ~vis[k0::-1]  # index j ↔ sample k0 - j
        has_b = back.any(axis=0)
        jb = np.argmax(back, axis=0)
        kb = k0 - jb  # below-mask sample
        cols = np.arange(hi - lo)
        kb1 = np.minimum(kb + 1, len(t) - 1)
        tb = _crossing(t[kb], t[kb1], g[kb, cols], g[kb1, cols])
        mb = np.where(has_b, t_event_s - tb, t_event_s - t[0])
        fwd = ~vis[k0:]
        has_a = fwd.any(axis=0)
        ka = k0 + np.argmax(fwd, axis=0)
        ka0 = np.maximum(ka - 1, 0)
        ta = _crossing(t[ka0], t[ka], g[ka0, cols], g[ka, cols])
        ma = np.where(has_a, ta - t_event_s, t[-1] - t_event_s)
        out["mb"][lo:hi] = np.where(seen, mb, np.nan)
        out["ma"][lo:hi] = np.where(seen, ma, np.nan)
        sat_b[lo:hi] = seen & ~has_b
        sat_a[lo:hi] = seen & ~has_a
    return EventGeometry(out["el"], out["rng"], out["mb"], out["ma"], sat_b, sat_a)


def figure(geoms: list[EventGeometry], criterion: str) -> np.ndarray:
    """The per-day figure (D, N) of a criterion, oriented so that larger is better (the slant
    range enters negated); below-mask events are -inf for the margin criteria."""
    if criterion == "elevation":
        return np.stack([g.el_rad for g in geoms])
    if criterion == "slant_range":
        return -np.stack([g.range_m for g in geoms])
    before = np.stack([np.nan_to_num(g.margin_before_s, nan=-np.inf) for g in geoms])
    after = np.stack([np.nan_to_num(g.margin_after_s, nan=-np.inf) for g in geoms])
    if criterion == "margin_before":
        return before
    if criterion == "margin_after":
        return after
    if criterion == "margin":
        return np.minimum(before, after)
    raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")


def worst_day(per_day: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(worst value, index of the worst day) over axis 0 of a larger-is-better (D, N) figure."""
    idx = np.argmin(per_day, axis=0)
    return np.take_along_axis(per_day, idx[None, :], axis=0)[0], idx


def great_circle_m(lat1_deg, lon1_deg, lat2_deg, lon2_deg) -> np.ndarray:
    """Haversine distance on the mean sphere (Sinnott, Sky & Telescope 68, 1984):
    d = 2 R asin √(sin²(Δφ/2) + cos φ₁ cos φ₂ sin²(Δλ/2))."""
    p1, p2 = np.radians(lat1_deg), np.radians(lat2_deg)
    dp = p2 - p1
    dl = np.radians(np.asarray(lon2_deg, float) - np.asarray(lon1_deg, float))
    a = np.sin(dp / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dl / 2) ** 2
    return 2.0 * MEAN_RADIUS_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def _unit_xyz(lat_deg, lon_deg) -> np.ndarray:
    la, lo = np.radians(lat_deg), np.radians(lon_deg)
    return np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)


def best_pair(
    score_a: np.ndarray,
    ok_a: np.ndarray,
    score_b: np.ndarray,
    ok_b: np.ndarray,
    lat_a: np.ndarray,
    lon_a: np.ndarray,
    lat_b: np.ndarray,
    lon_b: np.ndarray,
    max_separation_m: float | None,
) -> tuple[int, int, bool]:
    """Indices (i_a, i_b) of two ships' positions maximising min(score_a, score_b) over
    feasible candidates at most ``max_separation_m`` apart (great circle); among the pairs at
    the optimum, ship A takes its best score and ship B its best partner. Returns
    (i_a, i_b, found); when no pair satisfies every constraint, each ship's best candidate
    regardless of the others (feasible if it has one) and ``found = False``.

    Exact, not sampled: a bisection on the threshold τ over the sorted scores, each step asking
    whether some A with score ≥ τ has some B with score ≥ τ within the distance — a k-d tree
    query on unit vectors with the chord 2 sin(d / 2R) (monotonic in d) as the radius.
    """
    from scipy.spatial import cKDTree

    sa = np.where(ok_a, score_a, -np.inf)
    sb = np.where(ok_b, score_b, -np.inf)
    ia = int(np.argmax(sa)) if ok_a.any() else int(np.argmax(score_a))
    ib = int(np.argmax(sb)) if ok_b.any() else int(np.argmax(score_b))
    if not (ok_a.any() and ok_b.any()):
        return ia, ib, False
    if max_separation_m is None:
        return ia, ib, True
    if great_circle_m(lat_a[ia], lon_a[ia], lat_b[ib], lon_b[ib]) <= max_separation_m:
        return ia, ib, True
    chord = 2.0 * math.sin(min(max_separation_m / (2.0 * MEAN_RADIUS_M), math.pi / 2))
    xa, xb = _unit_xyz(lat_a, lon_a), _unit_xyz(lat_b, lon_b)

    def pairs(tau: float):
        a = np.flatnonzero(sa >= tau)
        b = np.flatnonzero(sb >= tau)
        if a.size == 0 or b.size == 0:
            return None
        dist, j = cKDTree(xb[b]).query(xa[a], distance_upper_bound=chord * (1 + 1e-12))
        hit = np.isfinite(dist)
        return (a, b, j, hit) if hit.any() else None

    levels = np.unique(np.concatenate([sa[ok_a], sb[ok_b]]))  # ascending
    if pairs(levels[0]) is None:
        return ia, ib, False
    lo, hi = 0, len(levels) - 1  # pairs(levels[lo]) exists; find the largest such level
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if pairs(levels[mid]) is not None:
            lo = mid
        else:
            hi = mid - 1
    tau = levels[lo]
    a, b, _, hit = pairs(tau)
    cand_a = a[hit]
    best_a = int(cand_a[np.argmax(sa[cand_a])])
    near = np.flatnonzero(
        great_circle_m(lat_a[best_a], lon_a[best_a], lat_b[b], lon_b[b]) <= max_separation_m
    )
    best_b = int(b[near][np.argmax(sb[b][near])])
    return best_a, best_b, True


def best_track(
    per_day: np.ndarray,
    ok: np.ndarray,
    lat_deg: np.ndarray,
    lon_deg: np.ndarray,
    max_move_m: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """A ship that may move between launch days: candidate indices (D,) maximising the worst
    day's figure min_k per_day[k, n_k] with every move between consecutive days at most
    ``max_move_m[k]`` (great circle; transit speed × time between the launches), using only
    candidates with ``ok[k, n]`` (the event above the mask that day).

    Exact bottleneck path: a bisection on the threshold τ over the sorted figures; for each τ
    the reachable sets R₀ = {n: f₀ ≥ τ}, R_{k+1} = {n: f_{k+1} ≥ τ, dist(n, R_k) ≤ L_k} (k-d
    tree on unit vectors, chord radius); then back from the best final candidate, each day the
    best reachable predecessor. Returns (indices, found); ``found`` False when no track keeps
    every day feasible (then each day's own best candidate, moves unchecked)."""
    from scipy.spatial import cKDTree

    f = np.where(ok, per_day, -np.inf)
    n_days = f.shape[0]
    own_best = np.argmax(np.where(ok.any(axis=1)[:, None], f, per_day), axis=1)
    if not ok.any(axis=1).all():
        return own_best, False
    xyz = _unit_xyz(lat_deg, lon_deg)
    chords = 2.0 * np.sin(
        np.minimum(np.asarray(max_move_m, float) / (2 * MEAN_RADIUS_M), np.pi / 2)
    )

    def reachable(tau: float):
        sets = [np.flatnonzero(f[0] >= tau)]
        for k in range(1, n_days):
            cand = np.flatnonzero(f[k] >= tau)
            if sets[-1].size == 0 or cand.size == 0:
                return None
            dist, _ = cKDTree(xyz[sets[-1]]).query(
                xyz[cand], distance_upper_bound=chords[k - 1] * (1 + 1e-12)
            )
            sets.append(cand[np.isfinite(dist)])
        return sets if sets[-1].size else None

    levels = np.unique(f[np.isfinite(f)])
    if reachable(levels[0]) is None:
        return own_best, False
    lo, hi = 0, len(levels) - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if reachable(levels[mid]) is not None:
            lo = mid
        else:
            hi = mid - 1
    sets = reachable(levels[lo])
    track = np.empty(n_days, dtype=np.int64)
    last = sets[-1]
    track[-1] = last[np.argmax(f[-1, last])]
    for k in range(n_days - 2, -1, -1):
        prev = sets[k]
        d = great_circle_m(
            lat_deg[prev], lon_deg[prev], lat_deg[track[k + 1]], lon_deg[track[k + 1]]
        )
        prev = prev[d <= max_move_m[k] * (1 + 1e-9)]
        track[k] = prev[np.argmax(f[k, prev])]
    return track, True


def coverage_circle(
    lat_deg: float, lon_deg: float, alt_m: float, mask_rad: float, n: int = 181
) -> np.ndarray:
    """(n, 2) lat/lon (deg) of the ground circle inside which a vehicle at ``alt_m`` is above
    the elevation mask from a station at (``lat_deg``, ``lon_deg``).

    Spherical Earth of radius R = :data:`MEAN_RADIUS_M` (Wertz & Larson, *SMAD* 3rd ed.
    Eq. 5-26/5-27): Earth central angle λ = arccos(R cos ε / (R + h)) − ε; the circle by the
    spherical destination formula (Sinnott 1984) at bearings 0..2π, longitudes wrapped to
    [−180°, 180°).
    """
    r_e = MEAN_RADIUS_M
    lam = math.acos(r_e * math.cos(mask_rad) / (r_e + alt_m)) - mask_rad
    p1, l1 = math.radians(lat_deg), math.radians(lon_deg)
    brg = np.linspace(0.0, 2.0 * math.pi, n)
    p2 = np.arcsin(math.sin(p1) * math.cos(lam) + math.cos(p1) * math.sin(lam) * np.cos(brg))
    l2 = l1 + np.arctan2(
        np.sin(brg) * math.sin(lam) * math.cos(p1), math.cos(lam) - math.sin(p1) * np.sin(p2)
    )
    lon = (np.degrees(l2) + 180.0) % 360.0 - 180.0
    return np.column_stack([np.degrees(p2), lon])

"""Synthetic but physically plausible products for sink tests.

``make_coast_products()`` builds a :class:`~ops_replay.products.CoastProducts` from closed-form
geometry only (numpy and ``ops_replay.products``, nothing else of the package), so the sinks can
be tested without the numeric core or the pipeline:

- truth: a circular orbit at ~200 km altitude (inclination 19.2°, like the PSLV-C25 parking
  orbit), the ECI frame being aligned with ECEF at lift-off and ECEF rotating at ω_E about z;
  geodetic latitude/longitude/height from the ECEF position by Bowring's iteration (WGS-84);
- stations: placed beside the ground track, at fractions of the span (before, inside and after
  it), so the elevation rises and falls; the last one of every three is a ship sailing east at
  ~8 m/s; each station's elevation mask is a quantile of its own elevation series, so that the
  visibility windows open and close inside the span;
- extrapolations: the truth plus an along-track/radial offset that grows quadratically with
  time (different per chain and model), ``err_m`` its norm;
- look angles (ENU az/el/range, range-rate with the station's velocity), windows (edges refined
  by linear interpolation of el − mask), pointing errors, and AOS/LOS/mission events;
- with ``tracking=True``, radar tracking products (issue #3, ``make_tracking_products``): the
  radars ``BIAK`` and ``SHIP_FIJI`` (the moving ship) measure true R/Az/El plus seeded noise at
  their visible samples; filters ``lkf_ca``, ``lkf_polar`` (no full-state NEES: all NaN) and
  ``ekf`` carry seeded errors, sigmas, χ²-distributed NIS/NEES (NaN NIS and residual at the
  initial step), a few gate rejections, and random SPD ENU position covariances; every
  station with visible samples has pointing tracks for ``chain1`` (GAINS → own radar or
  SHIP_FIJI's → INS; the first station's track has a gap) and ``chain2`` (GAINS only).
  ``summary["primary_filter"] = "ekf"``.

Defaults: N=201 samples at 10 Hz from t=405 s, 3 stations (one ship), 2 chains × 2 models,
no tracking.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from ops_replay.products import (
    CoastProducts,
    Event,
    Extrapolation,
    LookAngles,
    PointingError,
    RunInfo,
    StationTrack,
    Trajectory,
    Window,
)
from ops_replay.products.tracking import Estimate, Measurements, PointingTrack, TrackingProducts

__all__ = ["make_coast_products", "make_tracking_products"]

# WGS-84 (NIMA TR8350.2, table 3.1) and Earth rotation rate (IERS conventions 2010).
A_M = 6378137.0
F = 1.0 / 298.257223563
E2 = F * (2.0 - F)
GM_M3_S2 = 3.986004418e14
OMEGA_E_RAD_S = 7.292115e-5

LIFTOFF_UTC_NS = int(np.datetime64("2013-11-05T09:08:00", "ns").astype(np.int64))  # PSLV-C25

_STATION_SITES = [
    # id, name, fraction of the span along the track, cross-track offset (deg of latitude),
    # quantile of the elevation series used as mask
    ("BIAK", "Biak", 0.5, 3.0, 0.5),
    ("BRUNEI", "Brunei", 1.5, 3.0, 0.6),
    ("SHIP_FIJI", "SCI Nalanda (ship)", -0.5, -5.0, 0.4),
    ("PORT_BLAIR", "Port Blair", 0.2, -6.0, 0.5),
    ("BANGALORE", "Bangalore", 0.8, 7.0, 0.7),
    ("SHIP_YAMAL", "SCI Yamuna (ship)", 1.1, -3.0, 0.3),
    ("MAURITIUS", "Mauritius", 0.4, 8.0, 0.5),
    ("SRIHARIKOTA", "Sriharikota", -0.1, -5.0, 0.6),
    ("SHIP_ANDAMAN", "SCI Andaman (ship)", 0.65, 4.0, 0.5),
]

_CHAIN_BIAS = {"ins": (40.0, 0.02), "gains": (15.0, 0.05), "truth_start": (0.0, 0.001)}
_MODEL_FACTOR = {"two_body": 1.0, "j2": 0.3}


def _rot_z(theta: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations ECEF_from_ECI for an Earth angle θ(t) (R3(θ) in Vallado's notation)."""
    c, s = np.cos(theta), np.sin(theta)
    rot = np.zeros((theta.size, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1] = c, s
    rot[:, 1, 0], rot[:, 1, 1] = -s, c
    rot[:, 2, 2] = 1.0
    return rot


def _geodetic_to_ecef(lat_deg: np.ndarray, lon_deg: np.ndarray, h_m: np.ndarray) -> np.ndarray:
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    n = A_M / np.sqrt(1.0 - E2 * np.sin(lat) ** 2)
    return np.column_stack(
        [
            (n + h_m) * np.cos(lat) * np.cos(lon),
            (n + h_m) * np.cos(lat) * np.sin(lon),
            (n * (1.0 - E2) + h_m) * np.sin(lat),
        ]
    )


def _ecef_to_geodetic(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bowring-style fixed-point iteration; converges to < 1e-9 rad in a few steps at LEO."""
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - E2))
    for _ in range(6):
        n = A_M / np.sqrt(1.0 - E2 * np.sin(lat) ** 2)
        h = p / np.cos(lat) - n
        lat = np.arctan2(z, p * (1.0 - E2 * n / (n + h)))
    n = A_M / np.sqrt(1.0 - E2 * np.sin(lat) ** 2)
    h = p / np.cos(lat) - n
    return np.degrees(lat), np.degrees(np.arctan2(y, x)), h


def _orbit_eci(t_s: np.ndarray, alt_m: float = 200e3) -> tuple[np.ndarray, np.ndarray]:
    """Circular orbit: r = a (cos u P + sin u Q), u = u0 + n t."""
    a = A_M + alt_m
    n = np.sqrt(GM_M3_S2 / a**3)
    inc, raan, u0 = np.radians(19.2), np.radians(60.0), np.radians(-30.0)
    p_hat = np.array([np.cos(raan), np.sin(raan), 0.0])
    q_hat = np.array([-np.sin(raan) * np.cos(inc), np.cos(raan) * np.cos(inc), np.sin(inc)])
    u = u0 + n * (t_s - 400.0)
    r = a * (np.cos(u)[:, None] * p_hat + np.sin(u)[:, None] * q_hat)
    v = a * n * (-np.sin(u)[:, None] * p_hat + np.cos(u)[:, None] * q_hat)
    return r, v


def _eci_to_ecef(t_s: np.ndarray, r: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ECEF = R3(ω_E t) ECI; v_ecef = R3 (v_eci − ω × r_eci)."""
    rot = _rot_z(OMEGA_E_RAD_S * t_s)
    omega = np.array([0.0, 0.0, OMEGA_E_RAD_S])
    r_ecef = np.einsum("nij,nj->ni", rot, r)
    v_ecef = np.einsum("nij,nj->ni", rot, v - np.cross(omega, r))
    return r_ecef, v_ecef


def _enu_basis(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """(N, 3, 3): rows east, north, up in ECEF."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    east = np.column_stack([-so, co, np.zeros_like(so)])
    north = np.column_stack([-sl * co, -sl * so, cl])
    up = np.column_stack([cl * co, cl * so, sl])
    return np.stack([east, north, up], axis=1)


def _aer(
    r_target: np.ndarray, station: StationTrack
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Azimuth (0..2π from north through east), elevation, range and unit line of sight."""
    rho = r_target - station.r_ecef_m
    enu = np.einsum("nij,nj->ni", _enu_basis(station.lat_deg, station.lon_deg), rho)
    az = np.mod(np.arctan2(enu[:, 0], enu[:, 1]), 2.0 * np.pi)
    el = np.arctan2(enu[:, 2], np.hypot(enu[:, 0], enu[:, 1]))
    rng = np.linalg.norm(rho, axis=1)
    return az, el, rng, rho / rng[:, None]


def _station(
    sid: str, name: str, t_s: np.ndarray, frac: float, dlat_deg: float, ship: bool
) -> StationTrack:
    t_site = np.array([t_s[0] + frac * (t_s[-1] - t_s[0])])
    r_eci, v_eci = _orbit_eci(t_site)
    r_ecef, _ = _eci_to_ecef(t_site, r_eci, v_eci)
    lat0, lon0, _ = _ecef_to_geodetic(r_ecef)
    lat = np.full(t_s.size, lat0[0] + dlat_deg)
    lon = np.full(t_s.size, lon0[0])
    if ship:  # sailing east at 8 m/s
        lon = lon + np.degrees(8.0 * (t_s - t_s[0]) / (A_M * np.cos(np.radians(lat))))
        lon = (lon + 180.0) % 360.0 - 180.0
        height = np.full(t_s.size, 20.0)
    else:
        height = np.full(t_s.size, 50.0)
    return StationTrack(
        id=sid,
        name=name,
        kind="ship" if ship else "ground",
        lat_deg=lat,
        lon_deg=lon,
        height_m=height,
        r_ecef_m=_geodetic_to_ecef(lat, lon, height),
    )


def _look_angles(truth: Trajectory, station: StationTrack) -> LookAngles:
    az, el, rng, los = _aer(truth.r_ecef_m, station)
    v_station = np.gradient(station.r_ecef_m, truth.t_s, axis=0)
    range_rate = np.einsum("ni,ni->n", los, truth.v_ecef_m_s - v_station)
    return LookAngles(
        station=station.id,
        t_s=truth.t_s,
        az_rad=az,
        el_rad=el,
        range_m=rng,
        az_rate_rad_s=np.gradient(np.unwrap(az), truth.t_s),
        el_rate_rad_s=np.gradient(el, truth.t_s),
        range_rate_m_s=range_rate,
        visible=el > np.radians(station.mask_deg),
    )


def _crossing(t_s: np.ndarray, f: np.ndarray, i: int) -> float:
    """Time where f crosses 0 between samples i-1 and i (linear interpolation)."""
    return float(t_s[i - 1] + (t_s[i] - t_s[i - 1]) * f[i - 1] / (f[i - 1] - f[i]))


def _windows(la: LookAngles, mask_deg: float) -> list[Window]:
    vis = la.visible.astype(np.int8)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], vis, [0]])))
    f = la.el_rad - np.radians(mask_deg)
    out = []
    for start, stop in zip(edges[0::2], edges[1::2], strict=True):  # one loop per window
        sl = slice(start, stop)
        i_max, i_min = start + np.argmax(la.el_rad[sl]), start + np.argmin(la.range_m[sl])
        out.append(
            Window(
                station=la.station,
                aos_s=float(la.t_s[0]) if start == 0 else _crossing(la.t_s, f, start),
                los_s=float(la.t_s[-1]) if stop == vis.size else _crossing(la.t_s, f, stop),
                aos_truncated=bool(start == 0),
                los_truncated=bool(stop == vis.size),
                max_el_deg=float(np.degrees(la.el_rad[i_max])),
                t_max_el_s=float(la.t_s[i_max]),
                min_range_m=float(la.range_m[i_min]),
                t_min_range_s=float(la.t_s[i_min]),
            )
        )
    return out


def _extrapolation(truth: Trajectory, chain: str, model: str) -> Extrapolation:
    bias_m, growth = _CHAIN_BIAS.get(chain, (25.0, 0.03))
    k = _MODEL_FACTOR.get(model, 0.5)
    dt = truth.t_s - truth.t_s[0]
    v_hat = truth.v_ecef_m_s / np.linalg.norm(truth.v_ecef_m_s, axis=1)[:, None]
    r_hat = truth.r_ecef_m / np.linalg.norm(truth.r_ecef_m, axis=1)[:, None]
    along = k * (bias_m + growth * dt**2)
    radial = 0.2 * k * (bias_m + 0.5 * growth * dt**2)
    offset = along[:, None] * v_hat + radial[:, None] * r_hat
    d_offset = np.gradient(offset, truth.t_s, axis=0)
    return Extrapolation(
        chain=chain,
        model=model,
        t_s=truth.t_s,
        r_ecef_m=truth.r_ecef_m + offset,
        v_ecef_m_s=truth.v_ecef_m_s + d_offset,
        err_m=np.linalg.norm(offset, axis=1),
    )


def _pointing(
    truth: Trajectory, station: StationTrack, la: LookAngles, ex: Extrapolation
) -> PointingError:
    az_t, el_t, _, los_t = _aer(truth.r_ecef_m, station)
    az_x, el_x, _, los_x = _aer(ex.r_ecef_m, station)
    vis = la.visible
    cross = np.linalg.norm(np.cross(los_t[vis], los_x[vis]), axis=1)
    dot = np.einsum("ni,ni->n", los_t[vis], los_x[vis])
    return PointingError(
        station=station.id,
        chain=ex.chain,
        model=ex.model,
        t_s=truth.t_s[vis],
        az_err_rad=np.angle(np.exp(1j * (az_x[vis] - az_t[vis]))),
        el_err_rad=el_x[vis] - el_t[vis],
        angle_rad=np.arctan2(cross, dot),
    )


def _events(t_s: np.ndarray, windows: list[Window], names: dict[str, str]) -> list[Event]:
    events = [
        Event(t_s=float(t_s[0]), name="COAST", text="Coast phase: replay span starts"),
        Event(
            t_s=float(t_s[t_s.size // 2]),
            name="GAINS_GAP",
            text="GAINS telemetry gap (synthetic)",
            level="WARN",
        ),
    ]
    for w in windows:
        if not w.aos_truncated:
            events.append(Event(w.aos_s, "AOS", f"AOS {names[w.station]}", station=w.station))
        if not w.los_truncated:
            events.append(Event(w.los_s, "LOS", f"LOS {names[w.station]}", station=w.station))
    return sorted(events, key=lambda e: e.t_s)


# --- radar tracking (issue #3) ------------------------------------------------------------------

TRACKING_RADARS = ("BIAK", "SHIP_FIJI")
TRACKING_FILTERS = ("lkf_ca", "lkf_polar", "ekf")
_FILTER_DOF = {"lkf_ca": 9, "lkf_polar": 9, "ekf": 6}
_SIGMAS = (10.0, 1e-3, 1e-3)  # range m, az rad, el rad


def _random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3, 3) proper rotations from the QR decomposition of Gaussian matrices."""
    q, r = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    q = q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    q[np.linalg.det(q) < 0, :, 0] *= -1.0
    return q


def _estimate(
    rng: np.random.Generator, k: int, name: str, truth: Trajectory, st: StationTrack, idx
) -> Estimate:
    m = idx.size
    t = truth.t_s[idx]
    enu = _enu_basis(st.lat_deg[idx], st.lon_deg[idx])  # rows E, N, U in ECEF
    axes = (
        np.array([40.0, 25.0, 8.0]) * (1.0 + 0.2 * k) * (1.0 + 0.5 * np.linspace(0, 1, m))[:, None]
    )
    rot = _random_rotations(rng, m)
    cov = np.einsum("nij,nj,nkj->nik", rot, axes**2, rot)
    e_enu = np.einsum("nij,nj->ni", rot, axes * rng.normal(size=(m, 3)))
    e_ecef = np.einsum("nji,nj->ni", enu, e_enu)
    r_est = truth.r_ecef_m[idx] + e_ecef
    e_vel = rng.normal(scale=2.0 + k, size=(m, 3))
    at_idx = replace(
        st, lat_deg=st.lat_deg[idx], lon_deg=st.lon_deg[idx], r_ecef_m=st.r_ecef_m[idx]
    )
    az_t, el_t, rng_t, los = _aer(truth.r_ecef_m[idx], at_idx)
    aer_sigma = np.array([5.0, 5e-4, 4e-4]) * (1.0 + 0.3 * k) + np.zeros((m, 3))
    aer_err = aer_sigma * rng.normal(size=(m, 3))
    aer = np.column_stack([rng_t, np.mod(az_t, 2 * np.pi), el_t]) + aer_err
    along = np.einsum("ni,ni->n", e_ecef, los)
    cross = np.linalg.norm(e_ecef - along[:, None] * los, axis=1)
    accepted = np.ones(m, bool)
    accepted[0] = False  # initial step: no update
    accepted[[5 + k, 17 + 2 * k]] = False  # gated out
    nis = rng.chisquare(3, size=m)
    nis[0] = np.nan
    dof = _FILTER_DOF[name]
    nees = np.full(m, np.nan) if name == "lkf_polar" else rng.chisquare(dof, size=m)
    scale = (50.0, 50.0, 50.0) if name == "lkf_ca" else (10.0, 1e-3, 1e-3)
    residual = rng.normal(size=(m, 3)) * np.array(scale)
    residual[0] = np.nan
    # the (r_ecef, v_ecef) covariance: the ENU position block in ECEF, a velocity block and
    # small correlations (symmetric positive definite by construction: G Gᵀ + diag)
    pos_ecef = np.einsum("nji,njk,nkl->nil", enu, cov, enu)
    g = rng.normal(size=(m, 6, 6)) * 0.1
    cov6 = np.einsum("nij,nkj->nik", g, g)
    cov6[:, :3, :3] += pos_ecef
    cov6[:, 3:, 3:] += np.eye(3) * (2.0 + k) ** 2
    return Estimate(
        station=st.id,
        filter=name,
        t_s=t,
        r_ecef_m=r_est,
        v_ecef_m_s=truth.v_ecef_m_s[idx] + e_vel,
        aer=aer,
        aer_sigma=aer_sigma,
        aer_err=aer_err,
        pos_err_m=np.linalg.norm(e_ecef, axis=1),
        pos_sigma_m=np.sqrt(np.trace(cov, axis1=1, axis2=2)),
        vel_err_m_s=np.linalg.norm(e_vel, axis=1),
        vel_sigma_m_s=np.full(m, np.sqrt(3.0) * (2.0 + k)),
        los_err_m=along,
        cross_err_m=cross,
        nis=nis,
        nees_pos=rng.chisquare(3, size=m),
        nees=nees,
        accepted=accepted,
        residual=residual,
        pos_cov_enu_m2=cov,
        dof_state=dof,
        cov_ecef=cov6,
    )


def _pointing_track(
    rng: np.random.Generator, st: StationTrack, la: LookAngles, chain: str, gap: bool
) -> PointingTrack:
    idx = np.flatnonzero(la.visible)
    if gap:  # drop a block in the middle: the lane must show "none" there
        idx = np.delete(idx, np.arange(idx.size * 2 // 5, idx.size // 2))
    k = idx.size
    if chain == "chain1":
        radar = st.id if st.id in TRACKING_RADARS else "SHIP_FIJI"
        source = np.where(
            np.arange(k) < k // 3,
            "gains_j2",
            np.where(np.arange(k) < 3 * k // 4, f"radar:{radar}:ekf", "ins_two_body"),
        )
    else:
        source = np.full(k, "gains_j2")
    return PointingTrack(
        station=st.id,
        chain=chain,
        t_s=la.t_s[idx],
        source=source.astype(str),
        az_rad=la.az_rad[idx],
        el_rad=la.el_rad[idx],
        range_m=la.range_m[idx],
        az_rate_rad_s=la.az_rate_rad_s[idx],
        el_rate_rad_s=la.el_rate_rad_s[idx],
        range_rate_m_s=la.range_rate_m_s[idx],
        err_rad=np.abs(rng.normal(scale=2e-4, size=k)) + 1e-5,
    )


def make_tracking_products(
    truth: Trajectory,
    stations: Sequence[StationTrack],
    look_angles: Sequence[LookAngles],
    *,
    seed: int = 3,
) -> TrackingProducts:
    """Synthetic radar tracking products (see the module docstring); deterministic."""
    rng = np.random.default_rng(seed)
    measurements, estimates = [], []
    by_id = {st.id: (st, la) for st, la in zip(stations, look_angles, strict=True)}
    for sid in TRACKING_RADARS:
        if sid not in by_id:
            continue
        st, la = by_id[sid]
        idx = np.flatnonzero(la.visible)
        if idx.size < 30:
            continue
        ests = [_estimate(rng, k, f, truth, st, idx) for k, f in enumerate(TRACKING_FILTERS)]
        noise = rng.normal(size=(idx.size, 3)) * np.array(_SIGMAS)
        measurements.append(
            Measurements(
                station=sid,
                t_s=truth.t_s[idx],
                range_m=la.range_m[idx] + noise[:, 0],
                az_rad=np.mod(la.az_rad[idx] + noise[:, 1], 2 * np.pi),
                el_rad=la.el_rad[idx] + noise[:, 2],
                sigma_range_m=_SIGMAS[0],
                sigma_az_rad=_SIGMAS[1],
                sigma_el_rad=_SIGMAS[2],
                rejected={e.filter: ~e.accepted & (np.arange(idx.size) > 0) for e in ests},
            )
        )
        estimates += ests
    pointing = [
        _pointing_track(rng, st, la, chain, gap=(i == 0 and chain == "chain1"))
        for i, (st, la) in enumerate(
            (st, la) for st, la in zip(stations, look_angles, strict=True) if la.visible.sum() > 10
        )
        for chain in ("chain1", "chain2")
    ]
    return TrackingProducts(measurements, estimates, pointing)


def make_coast_products(
    n: int = 201,
    *,
    rate_hz: float = 10.0,
    t0_s: float = 405.0,
    n_stations: int = 3,
    chains: Sequence[str] = ("ins", "gains"),
    models: Sequence[str] = ("two_body", "j2"),
    seed: int = 25,
    scenario_name: str = "factory_coast",
    tracking: bool = False,
) -> CoastProducts:
    """A small synthetic coast: see the module docstring. Deterministic for given arguments.

    ``tracking=True`` attaches :func:`make_tracking_products` (and sets the primary filter)."""
    if not 1 <= n_stations <= len(_STATION_SITES):
        raise ValueError(f"n_stations must be 1..{len(_STATION_SITES)}")
    t_s = t0_s + np.arange(n) / rate_hz
    r_eci, v_eci = _orbit_eci(t_s)
    r_ecef, v_ecef = _eci_to_ecef(t_s, r_eci, v_eci)
    lat, lon, alt = _ecef_to_geodetic(r_ecef)
    truth = Trajectory(
        t_s=t_s,
        r_ecef_m=r_ecef,
        v_ecef_m_s=v_ecef,
        r_eci_m=r_eci,
        v_eci_m_s=v_eci,
        lat_deg=lat,
        lon_deg=lon,
        alt_m=alt,
        model="two_body",
    )

    stations, look, windows = [], [], []
    for sid, name, frac, dlat, q in _STATION_SITES[:n_stations]:
        st = _station(sid, name, t_s, frac, dlat, ship=sid.startswith("SHIP_"))
        el_deg = np.degrees(_aer(truth.r_ecef_m, st)[1])
        mask = float(max(0.0, np.quantile(el_deg, q)))
        st = replace(st, mask_deg=mask)
        la = _look_angles(truth, st)
        stations.append(st)
        look.append(la)
        windows.extend(_windows(la, mask))

    extrapolations = [_extrapolation(truth, c, m) for c in chains for m in models]
    pointing = [
        _pointing(truth, st, la, ex)
        for st, la in zip(stations, look, strict=True)
        for ex in extrapolations
    ]
    scenario_bytes = f"{scenario_name}:{n}:{rate_hz}:{t0_s}".encode()
    info = RunInfo(
        scenario_name=scenario_name,
        scenario_hash=hashlib.sha256(scenario_bytes).hexdigest(),
        seed=seed,
        liftoff_utc_ns=LIFTOFF_UTC_NS,
        study="pslv_coast",
        description="synthetic coast products for sink tests",
        # the factory's ECI frame is ECEF at lift-off (θ₀ = 0), rotating at ω_E
        sidereal_angle="gmst",
        theta0_rad=0.0,
        earth_rate_rad_s=OMEGA_E_RAD_S,
        mu_m3_s2=GM_M3_S2,
    )
    # a typed summary as the coast pipeline makes one (its figures are a sample's, not these
    # products': the sinks under test read only ``primary_filter`` and write the rest)
    from ops_replay.products.summary import CoastSummary

    from .products.samples import coast_summary

    summary = CoastSummary.model_validate(coast_summary(tracking=tracking, outputs=False))
    return CoastProducts(
        info=info,
        truth=truth,
        extrapolations=extrapolations,
        stations=stations,
        look_angles=look,
        windows=sorted(windows, key=lambda w: (w.aos_s, w.station)),
        pointing=pointing,
        events=_events(t_s, windows, {s.id: s.name for s in stations}),
        summary=summary,
        tracking=make_tracking_products(truth, stations, look) if tracking else None,
    )

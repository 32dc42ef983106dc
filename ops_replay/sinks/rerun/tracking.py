"""Radar tracking in the coast recording (issue #3): measurements, filter errors against 3σ,
consistency, residuals, the estimated track and its covariance ellipsoid, pointing from the
prioritised source; and their blueprint tabs.

Logged only when ``products.tracking`` holds measurements, estimates or pointing tracks; entity
paths in :mod:`.paths` (``/tracking/{S}/…``, ``/world/tracking/{S}/…``, ``/pointing_source/…``,
``/series/pointing_err_mrad/…``):

- measurements: the raw range (km), azimuth and elevation (deg); ``rejected``, one instance per
  filter (legend names the filters): 1 where that filter's gate rejected the sample, else 0
  (step lines); ``single_look_cross_m``, R·√(σ_el² + cos²el·σ_az²), the RMS cross-range error
  of one look (issue #3 §4);
- per filter, ``error/``: filtered − true range (m), azimuth and elevation (mrad) with
  ``±3·aer_sigma`` companions in a lighter colour (Figs 3–5), |r̂ − r| and |v̂ − v| with
  ``3·sigma`` (Fig. 6), the error along (signed) and across the line of sight;
  ``consistency/``: NIS, position NEES and state NEES with constant companions
  ``_lower95``/``_upper95``, the two-sided 95 % χ² bounds (3 dof for NIS and position NEES,
  ``dof_state`` for NEES); ``residual/``: the innovation, lkf_ca in ENU metres, the other
  filters in (R m, Az mrad, El mrad);
- 3-D: each filter's estimated positions (static ECEF line strip); the station's ENU frame
  (Transform3D ENU→ECEF at the station, static, or at the estimate times for a moving one, and
  a static TransformAxes3D) holding each filter's 3σ position ellipsoid at every estimate,
  centred in ENU metres;
- covariance (``/covariance/{S}``): each filter's 3σ position ellipsoid centred at its estimate
  relative to the truth, in the station's ENU axes (metres), with the estimate as a point (with
  truth only; centred at zero without), at every estimate and static at closest approach (the
  smallest measured range); a static TransformAxes3D, one grid step long, at the truth;
- pointing: the selected source per station × chain (StateChange at the first sample and each
  switch, ``"none"`` where the track has a gap or ends; static StateConfiguration) and the
  angle to the true line of sight (mrad).

Only finite samples are logged (the initial step's NIS and residual are NaN; without truth the
errors and NEES are NaN and their entities are absent; a filter without a full-state NEES —
``lkf_polar`` — has no ``consistency/nees``). NIS and NEES are drawn at every step, gated-out
ones included (they show the gate at work); the summary's means pool accepted updates only.
The ellipsoid is logged at every estimate (10 Hz: a few ten thousand rows, cheap) in the
station's ENU frame, so its float32 centre (≤ 3000 km) resolves ≈ 0.25 m and its shape and
orientation are exact; ECEF-scale float32 would be 0.5 m everywhere.

Blueprint: one "Radar {S}" tab per radar station, every plot over the station's first to last
measurement — one tab per filter, the primary filter (``summary["primary_filter"]``, else the
first) first and marked "(primary)": a 3-column grid of Figs 3–5, Fig. 6, along vs across the
line of sight (with the single-look cross-range), NIS, position NEES and state NEES with their
χ² bounds; then "Filters compared", "Measurements", "Innovations" and the covariance view
(grid spacing in its title, looking at the truth) — and a "Pointing" tab: the source lanes
(coloured by the source's filter or chain) above each station's pointing error. Only logged
series get a view.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...core.attitude import quaternions_xyzw
from ...core.covariance import covariance_ellipsoids
from ...core.frames import enu_from_ecef_matrix
from ...core.kalman import chi2_bounds
from ...core.radar import single_look_cross_range_m
from ...products import CoastProducts
from ...products.tracking import Estimate, Measurements
from . import paths, style
from .stream import flight_series, time_columns
from .style import Rgb

__all__ = [
    "NO_SOURCE",
    "has_tracking",
    "log_tracking",
    "pointing_changes",
    "pointing_tab",
    "primary_filter",
    "radar_stations",
    "source_label",
    "station_at",
    "station_tracking_tab",
]

NO_SOURCE = "none"  # pointing lane state where the track has a gap or has ended
CHI2_CONFIDENCE = 0.95  # two-sided bounds of the consistency plots

_DATA_WIDTH = 1.5
_BOUND_WIDTH = 1.0
_TRACK_RADIUS = rr.components.Radius.ui_points(1.0)
_ELLIPSOID_LINE_RADIUS = rr.components.Radius.ui_points(1.0)
_FRAME_AXIS_LENGTH_M = 50e3
_N_SIGMA = 3.0
_SINGLE_LOOK_COLOR: Rgb = (149, 165, 166)
_ESTIMATE_RADIUS = rr.components.Radius.ui_points(4.0)
_EYE_DIRECTION = np.array([-0.6, -1.0, 0.7])  # the covariance view's eye, ENU from the truth
_EYE_REACH = 4.0
_CPA_MIX = 0.6  # the static closest-approach ellipsoid: the filter's colour this far to white

# Innovation components per filter (ops_replay.core.filters.FilterPass): (leaf, scale, legend).
_RESIDUALS_ENU = tuple(
    zip(paths.RESIDUALS_ENU, (1.0, 1.0, 1.0), ("east (m)", "north (m)", "up (m)"), strict=True)
)
_RESIDUALS_AER = tuple(
    zip(
        paths.RESIDUALS_AER,
        (1.0, 1e3, 1e3),
        ("range (m)", "azimuth (mrad)", "elevation (mrad)"),
        strict=True,
    )
)
_RESIDUAL_COMPONENTS = {"lkf_ca": _RESIDUALS_ENU}

# Filtered R, Az, El errors (Figs 3–5): (aer column, leaf, scale, legend unit, figure title).
_AER_ERRORS = (
    (0, paths.RANGE_M, 1.0, "m", "Fig. 3 · range error ±3σ (m)"),
    (1, paths.AZ_MRAD, 1e3, "mrad", "Fig. 4 · azimuth error ±3σ (mrad)"),
    (2, paths.EL_MRAD, 1e3, "mrad", "Fig. 5 · elevation error ±3σ (mrad)"),
)
_PM_3SIGMA = (paths.PLUS_3SIGMA, paths.MINUS_3SIGMA)
_CHI2_95 = (paths.LOWER_95, paths.UPPER_95)


# --------------------------------------------------------------------------------------------
# What the products hold
# --------------------------------------------------------------------------------------------


def has_tracking(products: CoastProducts) -> bool:
    """True when the products carry radar measurements, estimates or pointing tracks."""
    tp = products.tracking
    return tp is not None and bool(tp.measurements or tp.estimates or tp.pointing)


def filter_names(products: CoastProducts) -> list[str]:
    """Filters in the order of the estimates (the scenario's order)."""
    return list(dict.fromkeys(e.filter for e in products.tracking.estimates))


def filter_color(products: CoastProducts, name: str) -> Rgb:
    if name in style.FILTER_COLORS:
        return style.FILTER_COLORS[name]
    fallback = style.FALLBACK_COLORS
    return fallback[filter_names(products).index(name) % len(fallback)]


def pointing_chain_color(chains: list[str], chain: str) -> Rgb:
    """A pointing chain's colour (:data:`style.POINTING_CHAIN_COLORS`; a fallback by its place
    among ``chains``), the same in every view."""
    if chain in style.POINTING_CHAIN_COLORS:
        return style.POINTING_CHAIN_COLORS[chain]
    fallback = style.FALLBACK_COLORS
    return fallback[chains.index(chain) % len(fallback)]


def radar_stations(products: CoastProducts) -> list[str]:
    """Radar stations in product order (measurements first, then estimates)."""
    tp = products.tracking
    if tp is None:
        return []
    return list(
        dict.fromkeys([m.station for m in tp.measurements] + [e.station for e in tp.estimates])
    )


def primary_filter(products: CoastProducts) -> str | None:
    """``summary["primary_filter"]`` when the run has that filter, else the first filter."""
    names = filter_names(products) if products.tracking is not None else []
    want = products.summary.primary_filter
    if want in names:
        return want
    return names[0] if names else None


def station_at(products: CoastProducts, station: str, t_s: np.ndarray) -> tuple[np.ndarray, ...]:
    """ECEF position (N, 3), latitude and longitude (deg) of a station at flight times ``t_s``
    (exact samples of its track when on the truth grid, else linear interpolation)."""
    st = next(s for s in products.stations if s.id == station)
    grid = products.truth.t_s
    idx = np.clip(np.searchsorted(grid, t_s), 0, grid.size - 1)
    if np.array_equal(grid[idx], t_s):
        return st.r_ecef_m[idx], st.lat_deg[idx], st.lon_deg[idx]
    r = np.column_stack([np.interp(t_s, grid, st.r_ecef_m[:, k]) for k in range(3)])
    return r, np.interp(t_s, grid, st.lat_deg), np.interp(t_s, grid, st.lon_deg)


def _station_ids(products: CoastProducts) -> list[str]:
    return [s.id for s in products.stations]


# --------------------------------------------------------------------------------------------
# Series with companions
# --------------------------------------------------------------------------------------------


def _finite_series(
    rec: rr.RecordingStream,
    products: CoastProducts,
    entity: str,
    t_s: np.ndarray,
    values: np.ndarray,
    *,
    name: str,
    color: Rgb,
    width: float = _DATA_WIDTH,
) -> np.ndarray:
    """A flight-time series of the finite samples only; nothing at all when none is finite.
    Returns the mask of logged samples."""
    values = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(values)
    if ok.any():
        flight_series(
            rec, products.info, entity, t_s[ok], values[ok], name=name, color=color, width=width
        )
    return ok


def _bounded_series(
    rec: rr.RecordingStream,
    products: CoastProducts,
    base: str,
    t_s: np.ndarray,
    values: np.ndarray,
    bounds: dict[str, np.ndarray | float],
    *,
    name: str,
    color: Rgb,
) -> None:
    """A value and its companion bound series ``{base}{suffix}`` in the lighter colour, at the
    value's finite samples. A constant bound (a χ² quantile) is logged at the first and last
    of them only: two points draw the same horizontal line."""
    ok = _finite_series(rec, products, base, t_s, values, name=name, color=color)
    if not ok.any():
        return
    light = style.lighter(color)
    t_ok = t_s[ok]
    for suffix, bound in bounds.items():
        if np.ndim(bound) == 0:
            t_b = t_ok[[0, -1]] if t_ok.size > 1 else t_ok
            b = np.full(t_b.shape, float(bound))
        else:
            t_b, b = t_ok, np.asarray(bound, dtype=np.float64)[ok]
        _finite_series(
            rec,
            products,
            f"{base}{suffix}",
            t_b,
            b,
            name=style.BOUND_LABELS.get(suffix, suffix),
            color=light,
            width=_BOUND_WIDTH,
        )


# --------------------------------------------------------------------------------------------
# Logging
# --------------------------------------------------------------------------------------------


def _log_measurements(rec: rr.RecordingStream, products: CoastProducts) -> None:
    ids = _station_ids(products)
    for m in products.tracking.measurements:
        color = style.station_color_of(ids, m.station)
        t = m.t_s
        for leaf, values, label in (
            (paths.RANGE_KM, m.range_m / 1000.0, "range (km)"),
            (paths.AZ_DEG, np.degrees(m.az_rad), "azimuth (deg)"),
            (paths.EL_DEG, np.degrees(m.el_rad), "elevation (deg)"),
        ):
            _finite_series(
                rec,
                products,
                paths.measurements(m.station, leaf),
                t,
                values,
                name=f"{m.station} {label}",
                color=color,
            )
        cross = single_look_cross_range_m(m.range_m, m.el_rad, m.sigma_az_rad, m.sigma_el_rad)
        _finite_series(
            rec,
            products,
            paths.measurements(m.station, paths.SINGLE_LOOK_CROSS_M),
            t,
            cross,
            name="single look R·σ_angle (RMS)",
            color=_SINGLE_LOOK_COLOR,
            width=_BOUND_WIDTH,
        )
        _log_rejected(rec, products, m)


def _log_rejected(rec: rr.RecordingStream, products: CoastProducts, m: Measurements) -> None:
    """One instance per filter: 1 where the filter's gate rejected the sample, else 0."""
    names = [f for f in filter_names(products) if f in m.rejected]
    names += [f for f in m.rejected if f not in names]
    if not names or m.t_s.size == 0:
        return
    entity = paths.measurements(m.station, paths.REJECTED)
    rec.log(
        entity,
        rr.SeriesLines(
            names=[f"{style.filter_label(f)} rejected" for f in names],
            colors=[filter_color(products, f) for f in names],
            interpolation_mode=rr.components.InterpolationMode.StepAfter,
        ),
        static=True,
    )
    flags = np.column_stack([np.asarray(m.rejected[f], dtype=np.float64) for f in names])
    rec.send_columns(
        entity,
        indexes=time_columns(products.info, m.t_s),
        columns=rr.Scalars.columns(scalars=flags),
    )


def _log_estimate_series(rec: rr.RecordingStream, products: CoastProducts, est: Estimate) -> None:
    t = est.t_s
    color, label = filter_color(products, est.filter), style.filter_label(est.filter)
    s, f = est.station, est.filter
    for col, leaf, scale, unit, _ in _AER_ERRORS:
        three = _N_SIGMA * est.aer_sigma[:, col] * scale
        _bounded_series(
            rec,
            products,
            paths.filter_error(s, f, leaf),
            t,
            est.aer_err[:, col] * scale,
            {paths.PLUS_3SIGMA: three, paths.MINUS_3SIGMA: -three},
            name=f"{label} {leaf.split('_')[0]} error ({unit})",
            color=color,
        )
    for leaf, value, sigma, what in (
        (paths.POS_M, est.pos_err_m, est.pos_sigma_m, "|position error| (m)"),
        (paths.VEL_M_S, est.vel_err_m_s, est.vel_sigma_m_s, "|velocity error| (m/s)"),
    ):
        _bounded_series(
            rec,
            products,
            paths.filter_error(s, f, leaf),
            t,
            value,
            {paths.THREE_SIGMA: _N_SIGMA * sigma},
            name=f"{label} {what}",
            color=color,
        )
    for leaf, value, what, tint in (
        (paths.LOS_M, est.los_err_m, "along LOS (m)", color),
        (paths.CROSS_M, est.cross_err_m, "across LOS (m)", style.lighter(color, 0.35)),
    ):
        _finite_series(
            rec,
            products,
            paths.filter_error(s, f, leaf),
            t,
            value,
            name=f"{label} {what}",
            color=tint,
        )
    lo3, hi3 = chi2_bounds(3, prob=CHI2_CONFIDENCE)
    for leaf, values, dof in (
        (paths.NIS, est.nis, 3),
        (paths.NEES_POS, est.nees_pos, 3),
        (paths.NEES, est.nees, int(est.dof_state)),
    ):
        lo, hi = (lo3, hi3) if dof == 3 else chi2_bounds(dof, prob=CHI2_CONFIDENCE)
        _bounded_series(
            rec,
            products,
            paths.consistency(s, f, leaf),
            t,
            values,
            {paths.LOWER_95: lo, paths.UPPER_95: hi},
            name=f"{label} {leaf.upper()} (χ², {dof} dof)",
            color=color,
        )
    for col, (leaf, scale, unit) in enumerate(_RESIDUAL_COMPONENTS.get(f, _RESIDUALS_AER)):
        _finite_series(
            rec,
            products,
            paths.residual(s, f, leaf),
            t,
            est.residual[:, col] * scale,
            name=f"{label} innovation {unit}",
            color=color,
        )


def _log_station_frame(rec: rr.RecordingStream, products: CoastProducts, station: str, t_s) -> None:
    """The station's ENU frame in the ECEF world: translation = station, rotation ENU→ECEF (the
    columns are east, north, up in ECEF: the ENU←ECEF matrix transposed)."""
    entity = paths.station_frame(station)
    axes = rr.TransformAxes3D(axis_length=_FRAME_AXIS_LENGTH_M)
    r, lat, lon = station_at(products, station, t_s)
    ecef_from_enu = np.swapaxes(enu_from_ecef_matrix(np.radians(lat), np.radians(lon)), -1, -2)
    moving = bool(np.ptp(r, axis=0).max() > 0.0) if len(r) else False
    if not moving:
        rec.log(
            entity, rr.Transform3D(translation=r[0], mat3x3=ecef_from_enu[0]), axes, static=True
        )
        return
    rec.log(entity, axes, static=True)
    rec.send_columns(
        entity,
        indexes=time_columns(products.info, t_s),
        columns=rr.Transform3D.columns(translation=r, mat3x3=ecef_from_enu),
    )


def _log_estimate_3d(rec: rr.RecordingStream, products: CoastProducts, est: Estimate) -> None:
    """Estimated track (ECEF) and the 3σ position ellipsoid at every estimate (station ENU)."""
    color = filter_color(products, est.filter)
    label = style.filter_label(est.filter)
    ok = np.isfinite(est.r_ecef_m).all(axis=1)
    if ok.sum() >= 2:
        rec.log(
            paths.estimated_track(est.station, est.filter),
            rr.LineStrips3D(
                [est.r_ecef_m[ok]],
                radii=[_TRACK_RADIUS],
                colors=[color],
                labels=[f"{est.station} {label}"],
                show_labels=False,
            ),
            static=True,
        )
    ok &= np.isfinite(est.pos_cov_enu_m2).all(axis=(1, 2))
    if not ok.any():
        return
    t = est.t_s[ok]
    r_st, lat, lon = station_at(products, est.station, t)
    enu = enu_from_ecef_matrix(np.radians(lat), np.radians(lon))
    centres = np.einsum("nij,nj->ni", enu, est.r_ecef_m[ok] - r_st)
    half, rot = covariance_ellipsoids(est.pos_cov_enu_m2[ok], _N_SIGMA)
    entity = paths.ellipsoid(est.station, est.filter)
    rec.log(
        entity,
        rr.Ellipsoids3D.from_fields(
            colors=[color],
            fill_mode=rr.components.FillMode.MajorWireframe,
            line_radii=[_ELLIPSOID_LINE_RADIUS],
            labels=[f"{label} 3σ"],
            show_labels=False,
        ),
        static=True,
    )
    rec.send_columns(
        entity,
        indexes=time_columns(products.info, t),
        columns=rr.Ellipsoids3D.columns(
            centers=centres, half_sizes=half, quaternions=quaternions_xyzw(rot)
        ),
    )


def closest_approach_s(products: CoastProducts, station: str) -> float | None:
    """Time of a radar station's smallest measured range (else its filters' smallest filtered
    range), None without either."""
    for m in products.tracking.measurements:
        ok = np.isfinite(m.range_m)
        if m.station == station and ok.any():
            return float(m.t_s[ok][np.argmin(m.range_m[ok])])
    best: tuple[float, float] | None = None
    for e in products.tracking.estimates:
        ok = np.isfinite(e.aer[:, 0])
        if e.station == station and ok.any():
            k = int(np.argmin(np.where(ok, e.aer[:, 0], np.inf)))
            if best is None or e.aer[k, 0] < best[0]:
                best = (float(e.aer[k, 0]), float(e.t_s[k]))
    return None if best is None else best[1]


def truth_at(products: CoastProducts, t_s: np.ndarray) -> np.ndarray:
    """The truth's ECEF position (N, 3) at flight times ``t_s``: exact samples when on the
    truth grid, else linear interpolation (10-Hz grids: ≈ 1 cm at 7.8 km/s, v²Δt²/8r)."""
    truth = products.truth
    grid = truth.t_s
    idx = np.clip(np.searchsorted(grid, t_s), 0, grid.size - 1)
    if np.array_equal(grid[idx], t_s):
        return truth.r_ecef_m[idx]
    return np.column_stack([np.interp(t_s, grid, truth.r_ecef_m[:, k]) for k in range(3)])


def covariance_samples(products: CoastProducts, est: Estimate) -> dict[str, np.ndarray]:
    """What the ENU covariance view draws of one estimate, at its samples with a finite
    covariance: ``t_s``, the estimate relative to the truth in the station's ENU frame
    (``centre_m``, zero where the truth is unknown), ``half_m`` and ``rot`` of the 3σ
    ellipsoid, ``has_truth`` per sample."""
    ok = np.isfinite(est.r_ecef_m).all(axis=1) & np.isfinite(est.pos_cov_enu_m2).all(axis=(1, 2))
    t = est.t_s[ok]
    _, lat, lon = station_at(products, est.station, t)
    enu = enu_from_ecef_matrix(np.radians(lat), np.radians(lon))
    truth_known = np.isfinite(est.pos_err_m[ok])
    centre = np.zeros((t.size, 3))
    if truth_known.any() and products.truth.t_s.size:
        rel = est.r_ecef_m[ok] - truth_at(products, t)
        centre = np.where(truth_known[:, None], np.einsum("nij,nj->ni", enu, rel), 0.0)
    half, rot = covariance_ellipsoids(est.pos_cov_enu_m2[ok], _N_SIGMA)
    return {"t_s": t, "centre_m": centre, "half_m": half, "rot": rot, "has_truth": truth_known}


def _log_covariance(rec: rr.RecordingStream, products: CoastProducts, est: Estimate) -> None:
    """The 3σ ellipsoid about the estimate, relative to the truth (the station's ENU axes at
    the truth): the truth lies inside it ≈ 97 % of the time (3 dof) when the filter is
    consistent. At every estimate, and static at closest approach (lighter)."""
    cs = covariance_samples(products, est)
    if not cs["t_s"].size:
        return
    color, label = filter_color(products, est.filter), style.filter_label(est.filter)
    s, f = est.station, est.filter
    ell = rr.Ellipsoids3D.from_fields(
        colors=[color],
        fill_mode=rr.components.FillMode.MajorWireframe,
        line_radii=[_ELLIPSOID_LINE_RADIUS],
        labels=[f"{label} 3σ"],
        show_labels=False,
    )
    rec.log(paths.covariance(s, f, paths.ELLIPSOID_3SIGMA), ell, static=True)
    times = time_columns(products.info, cs["t_s"])
    rec.send_columns(
        paths.covariance(s, f, paths.ELLIPSOID_3SIGMA),
        indexes=times,
        columns=rr.Ellipsoids3D.columns(
            centers=cs["centre_m"], half_sizes=cs["half_m"], quaternions=quaternions_xyzw(cs["rot"])
        ),
    )
    known = cs["has_truth"]
    if known.any():
        rec.log(
            paths.covariance(s, f, paths.ESTIMATE),
            rr.Points3D.from_fields(
                colors=[color], radii=[_ESTIMATE_RADIUS], labels=[label], show_labels=False
            ),
            static=True,
        )
        rec.send_columns(
            paths.covariance(s, f, paths.ESTIMATE),
            indexes=time_columns(products.info, cs["t_s"][known]),
            columns=rr.Points3D.columns(positions=cs["centre_m"][known]),
        )
    t_cpa = closest_approach_s(products, s)
    if t_cpa is None:
        return
    k = int(np.argmin(np.abs(cs["t_s"] - t_cpa)))
    light = style.lighter(color, _CPA_MIX)
    rec.log(
        paths.covariance(s, f, f"{paths.AT_CPA}/{paths.ELLIPSOID_3SIGMA}"),
        rr.Ellipsoids3D(
            centers=cs["centre_m"][k : k + 1],
            half_sizes=cs["half_m"][k : k + 1],
            quaternions=quaternions_xyzw(cs["rot"][k : k + 1]),
            colors=[light],
            fill_mode=rr.components.FillMode.MajorWireframe,
            line_radii=[_ELLIPSOID_LINE_RADIUS],
            labels=[f"{label} 3σ at closest approach ({cs['t_s'][k]:.1f} s)"],
            show_labels=False,
        ),
        static=True,
    )
    if known[k]:
        rec.log(
            paths.covariance(s, f, f"{paths.AT_CPA}/{paths.ESTIMATE}"),
            rr.Points3D(
                cs["centre_m"][k : k + 1],
                colors=[light],
                radii=[_ESTIMATE_RADIUS],
                labels=[f"{label} at closest approach"],
                show_labels=False,
            ),
            static=True,
        )


def covariance_at_cpa(products: CoastProducts, station: str, filter_name: str) -> dict | None:
    """One filter's :func:`covariance_samples` at the sample nearest closest approach
    (``t_s``, ``centre_m`` (3,), ``half_m`` (3,)), None without one."""
    t_cpa = closest_approach_s(products, station)
    est = next(
        (
            e
            for e in products.tracking.estimates
            if e.station == station and e.filter == filter_name
        ),
        None,
    )
    if t_cpa is None or est is None:
        return None
    cs = covariance_samples(products, est)
    if not cs["t_s"].size:
        return None
    k = int(np.argmin(np.abs(cs["t_s"] - t_cpa)))
    return {"t_s": float(cs["t_s"][k]), "centre_m": cs["centre_m"][k], "half_m": cs["half_m"][k]}


def covariance_grid_m(products: CoastProducts, station: str) -> float | None:
    """The grid spacing (and axis length) of a station's covariance view: a round length
    (1, 2, 5 × 10ⁿ m) of about half the primary filter's 3σ semi-major axis at closest
    approach (the first filter's when the primary is not tracked there)."""
    at = _framing_cpa(products, station)
    if at is None or not np.isfinite(at["half_m"]).all() or at["half_m"].max() <= 0:
        return None
    return style.nice_step(float(at["half_m"].max()) / 2.0)


def _framing_cpa(products: CoastProducts, station: str) -> dict | None:
    filters = [e.filter for e in products.tracking.estimates if e.station == station]
    if not filters:
        return None
    primary = primary_filter(products)
    return covariance_at_cpa(products, station, primary if primary in filters else filters[0])


def _log_covariance_axes(rec: rr.RecordingStream, products: CoastProducts, station: str) -> None:
    """The truth at the origin: the station's E, N, U axes, one grid step long."""
    step = covariance_grid_m(products, station)
    if step is None:
        return
    rec.log(paths.covariance(station), rr.TransformAxes3D(axis_length=step), static=True)


def pointing_changes(t_s: np.ndarray, source: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """State changes of one pointing lane: the source at the first sample and at each switch;
    ``NO_SOURCE`` one sample interval after the last sample before a gap (> 1.5 intervals) and
    after the very last sample."""
    t = np.asarray(t_s, dtype=np.float64)
    src = np.asarray(source).astype(str)
    if t.size == 0:
        return np.empty(0), []
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    switch = np.flatnonzero(src[1:] != src[:-1]) + 1
    gap = np.flatnonzero(np.diff(t) > 1.5 * dt) + 1 if dt > 0 else np.empty(0, int)
    changes: list[tuple[float, int, str]] = [(float(t[0]), 0, str(src[0]))]
    changes += [(float(t[i]), 0, str(src[i])) for i in np.union1d(switch, gap)]
    if dt > 0:
        changes += [(float(t[i - 1] + dt), -1, NO_SOURCE) for i in gap]
        changes.append((float(t[-1] + dt), -1, NO_SOURCE))
    changes.sort(key=lambda c: (c[0], c[1]))
    return np.array([c[0] for c in changes]), [c[2] for c in changes]


def source_label(source: str) -> str:
    """Lane label of a pointing source: ``"radar:OP1:ekf"`` → ``"OP1 radar (EKF)"``,
    ``"gains_j2"`` → ``"GAINS / J2"``."""
    if source.startswith("radar:"):
        parts = source.split(":")
        return f"{parts[1]} radar ({style.filter_label(parts[2])})" if len(parts) == 3 else source
    for chain in sorted(style.CHAIN_LABELS, key=len, reverse=True):
        if source.startswith(chain + "_"):
            return style.label(chain, source[len(chain) + 1 :])
    return source


def _log_pointing_sources(rec: rr.RecordingStream, products: CoastProducts) -> None:
    tracks = products.tracking.pointing
    every = sorted({str(s) for p in tracks for s in np.unique(p.source)})
    others = [s for s in every if style.source_color(s) is None]
    palette = {
        s: style.source_color(s)
        or style.SOURCE_PALETTE[others.index(s) % len(style.SOURCE_PALETTE)]
        for s in every
    }
    chains = list(dict.fromkeys(p.chain for p in tracks))
    for p in tracks:
        if p.t_s.size == 0:
            continue
        entity = paths.pointing_source(p.station, p.chain)
        seen = list(dict.fromkeys(str(s) for s in p.source))
        rec.log(
            entity,
            rr.StateConfiguration(
                values=[*seen, NO_SOURCE],
                labels=[*(source_label(s) for s in seen), "no source (out of view)"],
                colors=[*(palette[s] for s in seen), style.NO_SOURCE_COLOR],
            ),
            static=True,
        )
        t_s, states = pointing_changes(p.t_s, p.source)
        rec.send_columns(
            entity,
            indexes=time_columns(products.info, t_s),
            columns=rr.StateChange.columns(state=states),
        )
        _finite_series(
            rec,
            products,
            paths.radar_pointing_error(p.station, p.chain),
            p.t_s,
            np.asarray(p.err_rad, dtype=np.float64) * 1e3,
            name=p.chain,  # the view's title names the station and the unit
            color=pointing_chain_color(chains, p.chain),
        )


def log_tracking(rec: rr.RecordingStream, products: CoastProducts) -> None:
    """Everything of the tracking products, in a fixed order; nothing without tracking."""
    if not has_tracking(products):
        return
    tp = products.tracking
    _log_measurements(rec, products)
    known = set(_station_ids(products))
    framed: set[str] = set()
    for est in tp.estimates:
        _log_estimate_series(rec, products, est)
        if est.station not in known:  # no station track: no frame for the 3-D scene
            continue
        if est.station not in framed:
            _log_station_frame(rec, products, est.station, est.t_s)
            _log_covariance_axes(rec, products, est.station)
            framed.add(est.station)
        _log_estimate_3d(rec, products, est)
        _log_covariance(rec, products, est)
    _log_pointing_sources(rec, products)


# --------------------------------------------------------------------------------------------
# Blueprint: every view over its station's pass (first to last measurement), declared only for
# what is logged; legends where the lines are not (:func:`style.plot_legend`)
# --------------------------------------------------------------------------------------------


def station_pass(products: CoastProducts, station: str) -> tuple[float, float]:
    """A radar station's pass: its first to last measurement (else estimate) time (s)."""
    tp = products.tracking
    ts = [m.t_s for m in tp.measurements if m.station == station and m.t_s.size]
    ts = ts or [e.t_s for e in tp.estimates if e.station == station and e.t_s.size]
    return style.time_span(*ts)


def _estimate(products: CoastProducts, station: str, filter_name: str) -> Estimate:
    return next(
        e for e in products.tracking.estimates if e.station == station and e.filter == filter_name
    )


def _measurements(products: CoastProducts, station: str) -> Measurements | None:
    return next((m for m in products.tracking.measurements if m.station == station), None)


def _finite(t_s: np.ndarray, values: np.ndarray) -> style.Series:
    values = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(values)
    return t_s[ok], values[ok]


def _bounded_view(
    origin: str,
    value: str,
    title: str,
    series: dict[str, style.Series],
    span: tuple[float, float],
) -> rrb.View | None:
    """One value series with its companion bounds (``series``: suffix → what is logged, ``""``
    the value), under ``origin``; None when the value is not logged (no finite sample). No
    legend: the title names the value and its bounds (drawn lighter)."""
    logged = {k: v for k, v in series.items() if v[0].size}
    if "" not in logged:
        return None
    return style.time_series_view(
        origin,
        title,
        list(logged.values()),
        span,
        contents=[paths.relative(origin, f"{value}{k}") for k in logged],
        legend=False,
    )


def _chi2_series(t_s: np.ndarray, values: np.ndarray, dof: int) -> dict[str, style.Series]:
    t, v = _finite(t_s, values)
    lo, hi = chi2_bounds(dof, prob=CHI2_CONFIDENCE)
    ends = t[[0, -1]] if t.size else t
    return {
        "": (t, v),
        paths.LOWER_95: (ends, np.full(ends.shape, lo)),
        paths.UPPER_95: (ends, np.full(ends.shape, hi)),
    }


def filter_figure_views(products: CoastProducts, station: str, filter_name: str) -> list[rrb.View]:
    """The paper's figures for one station × filter: range/az/el error ±3σ (Figs 3–5), position
    and velocity error with 3σ (Fig. 6), LOS vs cross-range, NIS and NEES with χ² bounds (the
    full-state NEES only when finite). Without truth (a recorded capture) the error figures are
    replaced by the residuals (innovations) and NIS, which need no truth. Only logged series."""
    est = _estimate(products, station, filter_name)
    span = station_pass(products, station)
    t = est.t_s
    err = paths.filter_error(station, filter_name)
    cons = paths.consistency(station, filter_name)
    label = style.filter_label(filter_name)
    has_truth = bool(np.isfinite(est.pos_err_m).any())
    nis = _bounded_view(
        cons,
        paths.consistency(station, filter_name, paths.NIS),
        "NIS, χ²(3) 95 %",
        _chi2_series(t, est.nis, 3),
        span,
    )
    views: list[rrb.View | None] = []
    if not has_truth:
        # One view per component (range in m, angles in mrad — or ENU m for lkf_ca): each on
        # its own scale, where one view of all three would put metres and milliradians on one
        # axis in one colour.
        components = _RESIDUAL_COMPONENTS.get(filter_name, _RESIDUALS_AER)
        for k, (leaf, sc, unit) in enumerate(components):
            series = _finite(t, est.residual[:, k] * sc)
            if not series[0].size:
                continue
            path = paths.residual(station, filter_name, leaf)
            views.append(
                style.time_series_view(
                    path,
                    f"{label} innovation {unit}, no truth in capture",
                    [series],
                    span,
                    contents=[paths.include(path)],
                )
            )
        return [v for v in (*views, nis) if v is not None]
    for col, leaf, scale, _, title in _AER_ERRORS:
        three = _N_SIGMA * est.aer_sigma[:, col] * scale
        value = est.aer_err[:, col] * scale
        ok = np.isfinite(value)
        views.append(
            _bounded_view(
                err,
                paths.filter_error(station, filter_name, leaf),
                title,
                {
                    "": (t[ok], value[ok]),
                    paths.PLUS_3SIGMA: _finite(t[ok], three[ok]),
                    paths.MINUS_3SIGMA: _finite(t[ok], -three[ok]),
                },
                span,
            )
        )
    for leaf, value, sigma, title in (
        (paths.POS_M, est.pos_err_m, est.pos_sigma_m, "Fig. 6 · position error & 3σ (m)"),
        (paths.VEL_M_S, est.vel_err_m_s, est.vel_sigma_m_s, "Fig. 6 · velocity error & 3σ (m/s)"),
    ):
        ok = np.isfinite(value)
        views.append(
            _bounded_view(
                err,
                paths.filter_error(station, filter_name, leaf),
                title,
                {"": (t[ok], value[ok]), paths.THREE_SIGMA: _finite(t[ok], _N_SIGMA * sigma[ok])},
                span,
            )
        )
    los = [
        (paths.relative(err, paths.filter_error(station, filter_name, leaf)), _finite(t, v))
        for leaf, v in ((paths.LOS_M, est.los_err_m), (paths.CROSS_M, est.cross_err_m))
    ]
    m = _measurements(products, station)
    if m is not None:
        cross = single_look_cross_range_m(m.range_m, m.el_rad, m.sigma_az_rad, m.sigma_el_rad)
        los.append(
            (
                paths.include(paths.measurements(station, paths.SINGLE_LOOK_CROSS_M)),
                _finite(m.t_s, cross),
            )
        )
    los = [(c, s) for c, s in los if s[0].size]
    if los:
        views.append(
            style.time_series_view(
                err,
                "Along vs across the line of sight (m)",
                [s for _, s in los],
                span,
                contents=[c for c, _ in los],
            )
        )
    views.append(nis)
    views.append(
        _bounded_view(
            cons,
            paths.consistency(station, filter_name, paths.NEES_POS),
            "Position NEES, χ²(3) 95 %",
            _chi2_series(t, est.nees_pos, 3),
            span,
        )
    )
    dof = int(est.dof_state)
    views.append(
        _bounded_view(
            cons,
            paths.consistency(station, filter_name, paths.NEES),
            f"State NEES, χ²({dof}) 95 %",
            _chi2_series(t, est.nees, dof),
            span,
        )
    )
    return [v for v in views if v is not None]


def filter_tab(products: CoastProducts, station: str, filter_name: str) -> rrb.Container:
    primary = filter_name == primary_filter(products)
    views = filter_figure_views(products, station, filter_name)
    return rrb.Grid(
        *views,
        grid_columns=2 if len(views) == 4 else 3,  # no truth: 3 innovations + NIS, a 2 × 2
        name=f"{style.filter_label(filter_name)}{' (primary)' if primary else ''}",
    )


def filters_compared_tab(
    products: CoastProducts, station: str, filters: list[str]
) -> rrb.Container | None:
    """Every filter of a station on one plot per quantity (lkf_polar's degradation at closest
    approach shows against lkf_ca and ekf), each filter in its own colour."""
    origin = paths.tracking(station)
    span = station_pass(products, station)

    def across(path_of, leaf: str, title: str, values_of) -> rrb.View | None:
        drawn = []
        for f in filters:
            e = _estimate(products, station, f)
            series = _finite(e.t_s, values_of(e))
            if series[0].size:
                drawn.append((paths.relative(origin, path_of(station, f, leaf)), series))
        if not drawn:
            return None
        return style.time_series_view(
            origin, title, [s for _, s in drawn], span, contents=[c for c, _ in drawn]
        )

    views = [
        across(paths.filter_error, paths.POS_M, "Position error (m)", lambda e: e.pos_err_m),
        across(paths.filter_error, paths.VEL_M_S, "Velocity error (m/s)", lambda e: e.vel_err_m_s),
        across(
            paths.filter_error,
            paths.LOS_M,
            "Error along the line of sight (m)",
            lambda e: e.los_err_m,
        ),
        across(
            paths.filter_error,
            paths.CROSS_M,
            "Error across the line of sight (m)",
            lambda e: e.cross_err_m,
        ),
        across(paths.filter_error, paths.RANGE_M, "Range error (m)", lambda e: e.aer_err[:, 0]),
        across(paths.consistency, paths.NIS, "NIS", lambda e: e.nis),
    ]
    views = [v for v in views if v is not None]
    if not views:
        return None
    return rrb.Grid(*views, grid_columns=3, name="Filters compared")


def measurements_tab(products: CoastProducts, station: str) -> rrb.Container | None:
    """Raw range, azimuth and elevation, and the gate rejections of each filter (0/1)."""
    m = _measurements(products, station)
    if m is None or not m.t_s.size:
        return None
    span = station_pass(products, station)
    views: list[rrb.View] = []
    for leaf, values, title in (
        (paths.RANGE_KM, m.range_m / 1000.0, "Measured range (km)"),
        (paths.AZ_DEG, np.degrees(m.az_rad), "Measured azimuth (deg)"),
        (paths.EL_DEG, np.degrees(m.el_rad), "Measured elevation (deg)"),
    ):
        series = _finite(m.t_s, values)
        if series[0].size:
            views.append(
                style.time_series_view(paths.measurements(station, leaf), title, [series], span)
            )
    names = [f for f in filter_names(products) if f in m.rejected]
    names += [f for f in m.rejected if f not in names]
    if names:
        views.append(
            style.time_series_view(
                paths.measurements(station, paths.REJECTED),
                "Rejected by each filter's gate (0/1)",
                [(m.t_s, np.asarray(m.rejected[f], dtype=np.float64)) for f in names],
                span,
            )
        )
    return rrb.Grid(*views, grid_columns=2, name="Measurements") if views else None


def innovations_tab(
    products: CoastProducts, station: str, filters: list[str]
) -> rrb.Container | None:
    """Each filter's innovation components: a row per filter (lkf_ca in ENU m, the others in
    R m, Az mrad, El mrad)."""
    span = station_pass(products, station)
    views: list[rrb.View] = []
    for f in filters:
        e = _estimate(products, station, f)
        for k, (leaf, scale, unit) in enumerate(_RESIDUAL_COMPONENTS.get(f, _RESIDUALS_AER)):
            series = _finite(e.t_s, e.residual[:, k] * scale)
            if series[0].size:
                views.append(
                    style.time_series_view(
                        paths.residual(station, f, leaf),
                        f"{style.filter_label(f)} innovation {unit}",
                        [series],
                        span,
                    )
                )
    return rrb.Grid(*views, grid_columns=3, name="Innovations") if views else None


def covariance_view(products: CoastProducts, station: str, filters: list[str]) -> rrb.View | None:
    """Each filter's 3σ position ellipsoid about its estimate, relative to the truth (at the
    axes' origin) in the station's ENU frame, up is up, on an East–North grid of a stated
    spacing: the live ellipsoids at the cursor and, always shown, static lighter ones at
    closest approach."""
    step = covariance_grid_m(products, station)
    at = _framing_cpa(products, station)
    if step is None or at is None:
        return None
    # Looking at the truth from the south-west, above, far enough to hold the framing filter's
    # ellipsoid at closest approach and its offset from the truth (about 4 of their sizes).
    reach = float(at["half_m"].max() + np.linalg.norm(at["centre_m"]))
    eye = _EYE_DIRECTION / np.linalg.norm(_EYE_DIRECTION) * _EYE_REACH * reach
    return rrb.Spatial3DView(
        origin=paths.covariance(station),
        name=f"{station} 3σ ellipsoids, ENU, grid {step:g} m",
        line_grid=rrb.LineGrid3D(visible=True, spacing=step),
        eye_controls=rrb.EyeControls3D(
            position=tuple(eye), look_target=(0.0, 0.0, 0.0), eye_up=(0.0, 0.0, 1.0)
        ),
    )


def station_tracking_tab(products: CoastProducts, station: str) -> rrb.Container:
    """One radar station: a tab per filter (primary first) with the paper's figures, then the
    filters compared, the measurements, the innovations and the ENU covariance view."""
    filters = [
        f
        for f in filter_names(products)
        if any(e.station == station and e.filter == f for e in products.tracking.estimates)
    ]
    primary = primary_filter(products)
    if primary in filters:
        filters = [primary, *(f for f in filters if f != primary)]
    tabs: list[rrb.Container | rrb.View | None] = [
        filter_tab(products, station, f) for f in filters
    ]
    if len(filters) > 1:
        tabs.append(filters_compared_tab(products, station, filters))
    tabs.append(measurements_tab(products, station))
    tabs.append(innovations_tab(products, station, filters))
    if filters and station in set(_station_ids(products)):
        tabs.append(covariance_view(products, station, filters))
    name = style.station_names(products.stations).get(station, station)
    title = f"Radar {station}" if name == station else f"Radar {station} · {name}"
    return rrb.Tabs(*(t for t in tabs if t is not None), active_tab=0, name=title)


def pointing_error_view(products: CoastProducts, station: str) -> rrb.View | None:
    """One station's antenna pointing error (mrad) per chain, over its pointing samples."""
    origin = paths.RADAR_POINTING_ERRORS
    drawn = [
        (
            paths.relative(origin, paths.radar_pointing_error(p.station, p.chain)),
            _finite(p.t_s, np.asarray(p.err_rad, dtype=np.float64) * 1e3),
        )
        for p in products.tracking.pointing
        if p.station == station and p.t_s.size
    ]
    drawn = [(c, s) for c, s in drawn if s[0].size]
    if not drawn:
        return None
    return style.time_series_view(
        origin,
        f"{station}: pointing error vs true line of sight (mrad)",
        [s for _, s in drawn],
        contents=[c for c, _ in drawn],
    )


def pointing_tab(products: CoastProducts) -> rrb.Container:
    """Pointing from the prioritised source: one lane per station × chain over the whole coast
    (source colours: the filter's for a radar, the chain's for an extrapolation), above each
    station's pointing error."""
    tracks = [p for p in products.tracking.pointing if p.t_s.size]
    lanes = rrb.StateTimelineView(
        origin=paths.POINTING_SOURCES,
        name="Pointing source per station × chain",
        time_view=style.time_axis(style.time_span(products.truth.t_s, *(p.t_s for p in tracks))),
    )
    errors = [pointing_error_view(products, s) for s in dict.fromkeys(p.station for p in tracks)]
    errors = [v for v in errors if v is not None]
    if not errors:
        return rrb.Vertical(lanes, name="Pointing")
    n_lanes = len({(p.station, p.chain) for p in tracks})
    return rrb.Vertical(
        lanes,
        rrb.Grid(*errors, grid_columns=min(3, len(errors))),
        # a lane is ~36 px (its path and its bar); the plots keep at least a third
        row_shares=[max(1.0, n_lanes / 5.0), 1.0],
        name="Pointing",
    )


def tracking_tabs(products: CoastProducts) -> list[rrb.Container]:
    """The top-level tabs after the coast's own: one per radar station, then "Pointing"."""
    tracks = [p for p in products.tracking.pointing if p.t_s.size]
    return [
        *(station_tracking_tab(products, s) for s in radar_stations(products)),
        *([pointing_tab(products)] if tracks else []),
    ]

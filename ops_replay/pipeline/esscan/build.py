"""Building the ESSCAN study's products: steps 1–6 of :mod:`ops_replay.pipeline.esscan`, then
:func:`build_products` (which adds the summary of :mod:`.summary`) and :func:`n_progress_steps`.

Reference: Kiran et al., "Launch window analysis for KALPANA-1", IAC-05-C1.7.01, and issue #4.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from typing import Any

import numpy as np

from ...core import earth_sensor as es
from ...core import launch_window as lw
from ...core.eclipse import shadow_function
from ...core.events import find_windows
from ...core.inclination import (
    G0_M_S2,
    INCLINATION_MODELS,
    amf_dv_m_s,
    crossing_true_anomaly_rad,
    cyclic_runs,
    node_rotation_rad,
    propellant_kg,
    propellant_penalty_kg,
)
from ...core.kepler import elements_from_state
from ...core.sun import SunGrid, sun_xyz_direct
from ...core.timescales import gast_rad, utc_ns
from ...errors import UserError
from ...products.esscan import (
    AmfReadings,
    CaseProfile,
    EsscanProducts,
    InclinationPenalty,
    WindowTable,
    YearGrid,
)
from ...products.summary import EsscanSummary
from ...scenario.kalpana import METRIC_UNITS, KalpanaScenario
from .. import run_info
from .summary import summarise

DEG = math.pi / 180.0
NS = 1_000_000_000
DAY_NS = 86_400 * NS
_DAYS_PER_PROGRESS_STEP = 30


# --- 1. orbit and configuration -------------------------------------------------------------


def transfer_orbit(sc: KalpanaScenario) -> lw.TransferOrbit:
    """The injection as an Earth-fixed transfer orbit.

    Six elements or a state vector at an epoch define ΔΩ = Ω − GAST(epoch), so that any other
    injection time rotates the orbit with the Earth (the launch trajectory is fixed in the
    Earth frame, issue #4). The mean anomaly from the true anomaly: tan(E/2) =
    √((1−e)/(1+e)) tan(ν/2), M = E − e sin E (Vallado 4th ed. Alg. 5 and Eq. 2-4).
    """
    mu = sc.constants.mu_m3_s2
    inj = sc.injection
    if inj.earth_fixed is not None:
        f = inj.earth_fixed
        rp = sc.constants.equatorial_radius_m + f.perigee_height_km * 1e3
        ra = f.apogee_radius_km * 1e3
        if not ra >= rp:
            raise UserError(
                f"{sc.path}: injection.earth_fixed.apogee_radius_km: expected a radius at or "
                f"above the perigee radius {rp / 1e3:.3f} km (got {f.apogee_radius_km!r})"
            )
        return lw.TransferOrbit(
            a_m=0.5 * (rp + ra),
            e=(ra - rp) / (ra + rp),
            i_rad=f.inclination_deg * DEG,
            argp_rad=f.arg_perigee_deg * DEG,
            m0_rad=f.mean_anomaly_deg * DEG,
            raan_minus_gast_rad=f.raan_minus_gast_deg * DEG,
            mu_m3_s2=mu,
        )
    if inj.elements is not None:
        el = inj.elements
        theta = gast_rad(utc_ns(el.epoch_utc))
        return lw.TransferOrbit(
            a_m=el.semi_major_axis_km * 1e3,
            e=el.eccentricity,
            i_rad=el.inclination_deg * DEG,
            argp_rad=el.arg_perigee_deg * DEG,
            m0_rad=el.mean_anomaly_deg * DEG,
            raan_minus_gast_rad=el.raan_deg * DEG - theta,
            mu_m3_s2=mu,
        )
    st = inj.state
    assert st is not None
    r = np.array(st.r_eci_km) * 1e3
    v = np.array(st.v_eci_km_s) * 1e3
    el = elements_from_state(r, v, mu)
    if not (0.0 <= el.e < 1.0) or not np.isfinite(el.a_m) or el.a_m <= 0:
        raise UserError(
            f"{sc.path}: injection.state: expected a state vector of an elliptic orbit "
            f"(got e = {el.e:.4f})"
        )
    ea = 2.0 * math.atan(math.sqrt((1 - el.e) / (1 + el.e)) * math.tan(el.nu_rad / 2.0))
    m0 = (ea - el.e * math.sin(ea)) % (2 * math.pi)
    return lw.TransferOrbit(
        a_m=el.a_m,
        e=el.e,
        i_rad=el.i_rad,
        argp_rad=el.argp_rad,
        m0_rad=m0,
        raan_minus_gast_rad=el.raan_rad - gast_rad(utc_ns(st.epoch_utc)),
        mu_m3_s2=mu,
    )


def sensor_config(sc: KalpanaScenario) -> lw.SensorConfig:
    s = sc.sensor
    return lw.SensorConfig(
        re_m=sc.constants.equatorial_radius_m,
        gamma_rad=s.mounting_angle_deg * DEG,
        half_fov_rad=s.scan_half_fov_deg * (1.0 - s.fov_margin_fraction) * DEG,
        step_s=s.step_s,
        calibration_margin_s=s.gyro_calibration_margin_before_apogee_min * 60.0,
        shadow_model=sc.eclipse.shadow_model,
        tol_s=s.crossing_tolerance_s,
        eclipse_half_span_s=sc.eclipse.search_half_span_min * 60.0,
    )


def core_constraints(sc: KalpanaScenario) -> dict[str, lw.Constraint]:
    """The scenario's constraints in SI, by name."""
    out = {}
    for c in sc.constraints:
        metric, factor = METRIC_UNITS[c.metric]
        out[c.name] = lw.Constraint(
            name=c.name,
            metric=metric,
            lower=None if c.lower is None else c.lower * factor,
            upper=None if c.upper is None else c.upper * factor,
        )
    return out


# --- 3. the year scan -----------------------------------------------------------------------


@dataclass(frozen=True)
class Scan:
    """A day × candidate scan and the windows found in it."""

    day_ns: np.ndarray  # (D,)
    cand_ns: np.ndarray  # (D, C)
    metrics: lw.CandidateMetrics  # flattened (D·C,)
    window: WindowTable
    alternatives: list[WindowTable]


def midnights_utc_ns(start: Any, days: int) -> np.ndarray:
    """UTC midnight (ns since 1970) of ``days`` consecutive days from the date ``start``."""
    first = utc_ns(datetime(start.year, start.month, start.day, tzinfo=UTC))
    return first + DAY_NS * np.arange(days, dtype=np.int64)


def sun_source(
    sc: KalpanaScenario, orbit: lw.TransferOrbit, day_ns: np.ndarray
) -> Callable[[np.ndarray], np.ndarray]:
    """A tabulated Sun for the scan: exact when every sample of every candidate falls on the
    table's grid; else (steps without a common grid, or one too fine) a table at 60 s
    interpolated linearly, which errs by at most 1.8e-11 rad in direction (:class:`SunGrid`)
    against the formula's own 0.01° — the direct formula per sample had made an unaligned
    step cost four times as much (issue #12)."""
    ys = sc.year_scan
    steps = [
        round(sc.sensor.step_s * NS),
        round(ys.candidate_step_min * 60 * NS),
        round(ys.search_start_min_of_day * 60 * NS),
    ]
    exact = all(
        abs(s - x) < 1
        for s, x in zip(
            steps,
            [
                sc.sensor.step_s * NS,
                ys.candidate_step_min * 60 * NS,
                ys.search_start_min_of_day * 60 * NS,
            ],
            strict=True,
        )
    )
    step = math.gcd(*[int(s) for s in steps if s]) if exact else 0
    horizon_s = (
        ys.search_end_min_of_day * 60 + orbit.period_s + 2 * sc.eclipse.search_half_span_min * 60
    )
    count = int((len(day_ns) * DAY_NS + horizon_s * NS) // step) + 2 if step else 0
    if not step or count > 5_000_000:
        step = _INTERPOLATED_SUN_STEP_NS
        count = int((len(day_ns) * DAY_NS + horizon_s * NS) // step) + 2
    return SunGrid(int(day_ns[0]), step, count).xyz_m


_INTERPOLATED_SUN_STEP_NS = 60 * NS


def _window_table(
    name: str,
    text: str,
    names: list[str],
    day_ns: np.ndarray,
    w: lw.DayWindows,
) -> WindowTable:
    d_n = len(day_ns)

    def at(metrics: lw.CandidateMetrics | None, field: str) -> np.ndarray:
        out = np.full(d_n, np.nan)
        if metrics is not None:
            out[w.has_window] = getattr(metrics, field)
        return out

    return WindowTable(
        name=name,
        text=text,
        constraints=names,
        day_utc_ns=day_ns,
        has_window=w.has_window,
        open_utc_ns=w.open_utc_ns,
        close_utc_ns=w.close_utc_ns,
        open_truncated=w.open_truncated,
        close_truncated=w.close_truncated,
        binding_open=w.binding_open,
        binding_close=w.binding_close,
        n_intervals=w.n_intervals,
        es_start_open_s=at(w.open_metrics, "es_start_s"),
        es_start_close_s=at(w.close_metrics, "es_start_s"),
        sun_angle_open_rad=at(w.open_metrics, "sun_angle_rad"),
        sun_angle_close_rad=at(w.close_metrics, "sun_angle_rad"),
        eclipse_open_s=at(w.open_metrics, "eclipse_s"),
        eclipse_close_s=at(w.close_metrics, "eclipse_s"),
        es_data_open_s=at(w.open_metrics, "es_data_s"),
        es_data_close_s=at(w.close_metrics, "es_data_s"),
        chord_start_open_rad=at(w.open_metrics, "chord_start_rad"),
        chord_start_close_rad=at(w.close_metrics, "chord_start_rad"),
    )


def year_scan(
    sc: KalpanaScenario,
    orbit: lw.TransferOrbit,
    cfg: lw.SensorConfig,
    day_ns: np.ndarray,
    progress: Callable[[str], None] = lambda _label: None,
    alternatives: bool = True,
) -> Scan:
    """Evaluate every candidate of every day (vectorised, in blocks of days), then bisect the
    window edges under the active constraints and each alternative window."""
    ys = sc.year_scan
    offsets_s = np.arange(
        ys.search_start_min_of_day * 60.0,
        ys.search_end_min_of_day * 60.0 + 1e-6,
        ys.candidate_step_min * 60.0,
    )
    offsets_ns = np.round(offsets_s * NS).astype(np.int64)
    cand = day_ns[:, None] + offsets_ns[None, :]
    sun = sun_source(sc, orbit, day_ns)
    span_s = lw.calibration_deadline_grid_s(orbit, cfg) + cfg.step_s
    parts = []
    for k in range(0, len(day_ns), _DAYS_PER_PROGRESS_STEP):
        block = cand[k : k + _DAYS_PER_PROGRESS_STEP].ravel()
        parts.append(lw.evaluate_candidates(orbit, cfg, sun, block, span_s=span_s))
        progress(f"days {k + 1}–{min(k + _DAYS_PER_PROGRESS_STEP, len(day_ns))}")
    metrics = lw.CandidateMetrics(
        **{
            f: np.concatenate([getattr(p, f) for p in parts])
            for f in lw.CandidateMetrics.__dataclass_fields__
        }
    )
    by_name = core_constraints(sc)
    tol_s = ys.edge_tolerance_min * 60.0

    def window(name: str, text: str, names: list[str]) -> WindowTable:
        cons = [by_name[n] for n in names]
        ok = lw.feasible(cons, metrics).reshape(cand.shape)
        w = lw.window_edges(orbit, cfg, sun, cons, cand, ok, tol_s, span_s=span_s)
        return _window_table(name, text, names, day_ns, w)

    active = [c.name for c in sc.constraints if c.active]
    main = window("active", "the scenario's active constraints", active)
    progress("window edges")
    alts = []
    if alternatives:
        for alt in sc.alternative_windows:
            alts.append(window(alt.name, alt.text, list(alt.constraints)))
        progress("alternative windows")
    return Scan(day_ns, cand, metrics, main, alts)


def year_grid(scan: Scan, sc: KalpanaScenario) -> YearGrid:
    shape = scan.cand_ns.shape
    by_name = core_constraints(sc)
    active = [by_name[c.name] for c in sc.constraints if c.active]
    return YearGrid(
        day_utc_ns=scan.day_ns,
        offset_s=(scan.cand_ns[0] - scan.day_ns[0]) / NS,
        es_start_s=scan.metrics.es_start_s.reshape(shape),
        es_data_s=scan.metrics.es_data_s.reshape(shape),
        eclipse_s=scan.metrics.eclipse_s.reshape(shape),
        feasible=lw.feasible(active, scan.metrics).reshape(shape),
    )


# --- 4. cases -------------------------------------------------------------------------------


def resolve_cases(
    sc: KalpanaScenario, orbit: lw.TransferOrbit, cfg: lw.SensorConfig, scan: Scan
) -> list[tuple[str, str, int]]:
    """(label, kind, injection ns) of every case; a computed edge of a date outside the scan
    runs a one-day scan of its own."""
    out = []
    for case in sc.cases:
        if case.injection_utc is not None:
            out.append((case.label, "explicit", utc_ns(case.injection_utc)))
            continue
        day = midnights_utc_ns(case.launch_date, 1)
        hit = np.flatnonzero(scan.day_ns == day[0])
        table = scan.window
        if hit.size:
            d = int(hit[0])
        else:
            table = year_scan(sc, orbit, cfg, day, alternatives=False).window
            d = 0
        if not table.has_window[d]:
            raise UserError(
                f"{sc.path}: cases: no launch window on {case.launch_date} under the active "
                f"constraints (case {case.label!r})"
            )
        t = table.open_utc_ns[d] if case.edge == "open" else table.close_utc_ns[d]
        out.append((case.label, str(case.edge), int(t)))
    return out


# --- 5. profiles and AMF --------------------------------------------------------------------


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _sun_at(t_inj_ns: int, t_s: np.ndarray) -> np.ndarray:
    """ECI Sun positions (K, 3) at injection + t."""
    return np.moveaxis(sun_xyz_direct(t_inj_ns + np.round(t_s * NS).astype(np.int64)), 0, -1)


def case_profile(
    sc: KalpanaScenario,
    orbit: lw.TransferOrbit,
    cfg: lw.SensorConfig,
    label: str,
    kind: str,
    t_inj_ns: int,
) -> CaseProfile:
    """The ESSCAN profile of one injection through the first orbit (paper, Figs 5–9)."""
    t_s = lw.sample_grid_s(orbit.period_s, cfg.step_s)
    r, _ = orbit.eci_state(t_inj_ns, t_s)
    sun = _sun_at(t_inj_ns, t_s)
    s_hat = _unit(sun - r)
    r_hat = _unit(r)
    rn = np.linalg.norm(r, axis=-1)
    roll, pitch, yaw, singular = es.roll_sun_frame(s_hat, r_hat)
    alpha = es.earth_half_angle_rad(rn, cfg.re_m)
    xi = es.half_chord_rad(alpha, cfg.gamma_rad)
    beta = es.beta_from_frame(roll, yaw, r_hat, cfg.gamma_rad)
    margin = es.fov_margin_rad(beta, xi, cfg.half_fov_rad)
    shadow = shadow_function(r, sun, cfg.re_m, cfg.shadow_model) > 0.0
    m = lw.evaluate_candidates(orbit, cfg, sun_xyz_direct, np.array([t_inj_ns]))
    return CaseProfile(
        label=label,
        kind=kind,
        injection_utc_ns=int(t_inj_ns),
        raan_rad=float(m.raan_rad[0]),
        sun_angle_rad=float(m.sun_angle_rad[0]),
        t_s=t_s,
        r_eci_m=r,
        sun_hat=s_hat,
        roll_axis=roll,
        pitch_axis=pitch,
        yaw_axis=yaw,
        singular=singular,
        alt_m=rn - cfg.re_m,
        chord_rad=2.0 * xi,
        beta_rad=beta,
        beta_plus_xi_rad=beta + xi,
        visible=margin > 0.0,
        in_shadow=shadow,
        es_start_s=float(m.es_start_s[0]),
        es_end_s=float(m.es_end_s[0]),
        chord_start_rad=float(m.chord_start_rad[0]),
        chord_end_rad=float(m.chord_end_rad[0]),
        alt_start_m=float(m.alt_start_m[0]),
        es_data_s=float(m.es_data_s[0]),
        es_data_continuous_s=float(m.es_data_continuous_s[0]),
        calibration_deadline_s=lw.calibration_deadline_grid_s(orbit, cfg),
        first_apogee_s=orbit.first_apogee_s,
        eclipse_s=float(m.eclipse_s[0]),
        eclipse_entry_s=float(m.eclipse_entry_s[0]),
        eclipse_exit_s=float(m.eclipse_exit_s[0]),
        period_s=orbit.period_s,
        amf=amf_readings(sc, orbit, t_inj_ns),
    )


def amf_readings(sc: KalpanaScenario, orbit: lw.TransferOrbit, t_inj_ns: int) -> AmfReadings:
    """AMF#1 at the 2nd apogee (paper, Expected sensor outputs in AMF orientation; issue #4).

    û: the single impulsive ΔV from the transfer velocity to the circular equatorial velocity
    at t_ref = first apogee + one period; R = û, P = û×r̂/|û×r̂|, Y = R×P built once at t_ref
    and held inertially. ES roll/pitch and DSS yaw/pitch along the orbit from t_ref − before
    to t_ref + after. The time each ES reading enters its linear range (and stays there to
    t_ref) is refined below the profile step. The finite burn (assumed thrust and Isp, AMF#1
    ΔV share) is centred on t_ref: it starts t_b/2 earlier, so each "before burn start" figure
    is the "before t_ref" figure less t_b/2.
    """
    amf, craft = sc.amf, sc.spacecraft
    t_ref = orbit.first_apogee_s + orbit.period_s
    r0, v0 = orbit.eci_state(t_inj_ns, np.array([t_ref]))
    u_hat, dv = es.impulsive_gso_direction(r0[0], v0[0], orbit.mu_m3_s2)
    r_ax, p_ax, y_ax, _ = es.pointing_frame(u_hat, _unit(r0[0]))

    def readings(t: np.ndarray):
        r, _ = orbit.eci_state(t_inj_ns, t)
        s_hat = _unit(_sun_at(t_inj_ns, t) - r)
        roll, pitch = es.es_roll_pitch_rad(r_ax, p_ax, _unit(r))
        yaw_d, pitch_d = es.dss_yaw_pitch_rad(s_hat, r_ax, p_ax, y_ax)
        front = np.sum(s_hat * r_ax, -1) > 0.0
        return roll, pitch, yaw_d, pitch_d, front

    t = t_ref + np.arange(
        -amf.profile_before_min * 60, amf.profile_after_min * 60 + 1e-6, amf.step_s
    )
    roll, pitch, yaw_d, pitch_d, front = readings(t)
    _, _, yaw0, pitch0, front0 = readings(np.array([t_ref]))
    fov = amf.dss_half_fov_deg * DEG

    def entry(limit: float, which: int) -> float:
        def g(tt: float) -> float:
            return limit - abs(float(readings(np.array([tt]))[which][0]))

        values = limit - np.abs([roll, pitch][which])
        for w in find_windows(t, values, g, tol_s=0.5):
            if w.start_s <= t_ref <= w.end_s:
                return float("nan") if w.start_truncated else w.start_s
        return float("nan")

    dss_ok = (np.abs(yaw_d) <= fov) & (np.abs(pitch_d) <= fov) & front
    dss_enter = float("nan")
    ref_idx = int(np.argmin(np.abs(t - t_ref)))
    if dss_ok[ref_idx]:
        bad = np.flatnonzero(~dss_ok[: ref_idx + 1])
        dss_enter = float(t[bad[-1] + 1]) if bad.size else float("nan")
    c = craft.lam_isp_s * G0_M_S2
    m_p = float(propellant_kg(craft.amf1_dv_fraction * dv, craft.mass_kg, craft.lam_isp_s))
    t_b = m_p * c / craft.lam_thrust_n  # constant thrust: mass flow F / c
    return AmfReadings(
        t_ref_s=t_ref,
        dv_total_m_s=float(dv),
        dss_yaw_rad=float(yaw0[0]),
        dss_pitch_rad=float(pitch0[0]),
        dss_in_fov=bool(front0[0] and abs(yaw0[0]) <= fov and abs(pitch0[0]) <= fov),
        burn_duration_s=t_b,
        burn_start_s=t_ref - 0.5 * t_b,
        t_s=t,
        es_roll_rad=roll,
        es_pitch_rad=pitch,
        dss_yaw_series_rad=yaw_d,
        dss_pitch_series_rad=pitch_d,
        es_pitch_enters_s=entry(amf.es_pitch_linear_deg * DEG, 1),
        es_roll_enters_s=entry(amf.es_roll_linear_deg * DEG, 0),
        dss_enters_s=dss_enter,
        r_axis=r_ax,
        p_axis=p_ax,
        y_axis=y_ax,
    )


# --- 6. inclination targeting ---------------------------------------------------------------


def inclination_penalties(
    sc: KalpanaScenario, orbit: lw.TransferOrbit, window: WindowTable
) -> InclinationPenalty:
    """Per launch date at the window mid-time (paper, Higher inclination targeting in GSO), for
    the scenario's model and, for comparison, every other model of ``core.inclination``."""
    inc = sc.inclination
    has = window.has_window
    mid = np.where(has, (window.open_utc_ns + window.close_utc_ns) // 2, -1)
    raan = np.full(len(mid), np.nan)
    if has.any():
        raan[has] = orbit.raan_rad(mid[has])
    targets = np.array(inc.target_inclinations_deg)
    craft = sc.spacecraft

    def dv(i_deg: float, model: str) -> np.ndarray:
        out = np.full(len(mid), np.nan)
        out[has] = amf_dv_m_s(
            orbit.a_m,
            orbit.e,
            orbit.argp_rad,
            orbit.i_rad,
            raan[has],
            i_deg * DEG,
            inc.target_node_deg * DEG,
            orbit.mu_m3_s2,
            model,
        )
        return out

    refs, pens, props = {}, {}, {}
    for model in INCLINATION_MODELS:
        ref = dv(inc.reference_inclination_deg, model)
        pen = np.array([dv(i, model) - ref for i in targets])
        refs[model], pens[model] = ref, pen
        props[model] = np.array(
            [propellant_penalty_kg(ref, p, craft.mass_kg, craft.lam_isp_s) for p in pen]
        )
    pen, prop = pens[inc.model], props[inc.model]
    crossing = np.full((len(targets), len(mid)), np.nan)
    if has.any():
        for k, i_deg in enumerate(targets):
            nu = crossing_true_anomaly_rad(
                orbit.argp_rad, orbit.i_rad, raan[has], i_deg * DEG, inc.target_node_deg * DEG
            )
            crossing[k, has] = np.abs(nu - np.pi)
    favourable = [cyclic_runs(np.nan_to_num(p, nan=1.0) < 0.0) for p in pen]
    ext = np.array(inc.life_extension_months)
    net = ext - np.nanmax(prop, axis=1) / inc.station_keeping_kg_per_month
    return InclinationPenalty(
        model=inc.model,
        day_utc_ns=window.day_utc_ns,
        t_mid_utc_ns=mid,
        raan_rad=raan,
        reference_inclination_rad=inc.reference_inclination_deg * DEG,
        target_node_rad=inc.target_node_deg * DEG,
        target_inclinations_rad=targets * DEG,
        dv_reference_m_s=refs[inc.model],
        dv_penalty_m_s=pen,
        prop_penalty_kg=prop,
        favourable=favourable,
        life_extension_months=ext,
        net_life_extension_months=net,
        node_rotation_rad=node_rotation_rad(raan, inc.target_node_deg * DEG),
        crossing_from_apogee_rad=crossing,
        model_dv_penalty_m_s=pens,
        model_prop_penalty_kg=props,
    )


# --- building -------------------------------------------------------------------------------


def build_products(
    sc: KalpanaScenario, progress: Callable[[str], None] = lambda _label: None
) -> EsscanProducts:
    orbit = transfer_orbit(sc)
    cfg = sensor_config(sc)
    if not lw.calibration_deadline_grid_s(orbit, cfg) > 0.0:  # nothing to scan before it
        raise UserError(
            f"{sc.path}: sensor: gyro_calibration_margin_before_apogee_min: expected less than "
            f"the time from injection to the first apogee, {orbit.first_apogee_s / 60.0:.1f} "
            f"min (got {sc.sensor.gyro_calibration_margin_before_apogee_min!r})"
        )
    day_ns = midnights_utc_ns(sc.year_scan.start_date, sc.year_scan.days)
    scan = year_scan(sc, orbit, cfg, day_ns, progress=progress)
    cases = [
        case_profile(sc, orbit, cfg, label, kind, t)
        for label, kind, t in resolve_cases(sc, orbit, cfg, scan)
    ]
    progress("profiles")
    inclination = inclination_penalties(sc, orbit, scan.window)
    first = cases[0].injection_utc_ns if cases else int(day_ns[0])
    info = run_info(sc, int(first))
    products = EsscanProducts(
        info=info,
        shadow_model=cfg.shadow_model,
        half_fov_rad=cfg.half_fov_rad,
        cases=cases,
        window=scan.window,
        alternatives=scan.alternatives,
        grid=year_grid(scan, sc),
        inclination=inclination,
    )
    summary = EsscanSummary.model_validate(summarise(products, orbit, sc))
    progress("summary")
    return replace(products, summary=summary)


def n_progress_steps(sc: KalpanaScenario) -> int:
    """The progress-bar length of :func:`build_products`: one step per block of
    ``_DAYS_PER_PROGRESS_STEP`` days of the scan, plus five (its other progress calls are four:
    window edges, alternative windows, profiles, summary)."""
    blocks = math.ceil(sc.year_scan.days / _DAYS_PER_PROGRESS_STEP)
    return blocks + 5

"""Radar tracking of the PSLV-C25 coast (issue #3): measurements, the three filters, their errors
against 3σ and their consistency, and antenna pointing from the prioritised source (paper §2,
§4, §5).

Small named steps on top of the coast pipeline's products:

1. ``nominal_enu``            the ideal (nominal) trajectory seen from a radar — the scenario's
                              dynamics propagated from its nominal burn-out state; in a simulated
                              run it coincides with the truth, but it is computed from the
                              scenario alone (a capture has no truth);
2. ``simulate_measurements``  R/Az/El at 10 Hz while the *true* elevation exceeds the radar mask;
3. ``run_filters``            lkf_ca (filterpy), lkf_polar and ekf on the same measurements,
                              initialised from the first measurement and the pointing source;
4. ``estimate_errors``        filtered R/Az/El vs truth with J P Jᵀ sigmas, position/velocity
                              errors and sigmas, LOS/cross-range split, NIS/NEES;
5. ``select_pointing``        each chain's priority list, sample by sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core import filters, frames, kalman, radar
from ..core.dynamics import acceleration
from ..core.navigation import chain_generator
from ..products import Extrapolation, LookAngles, StationTrack, Trajectory, Window
from ..products.tracking import Estimate, Measurements, PointingTrack, TrackingProducts
from ..scenario import Scenario
from .flight import force_model

CPA_HALF_WIDTH_S = 10.0  # ±10 s around closest approach (issue #3 §3)
LAST_S = 10.0


@dataclass(frozen=True)
class RadarPass:
    """What a filter needs of one radar's pass (from the scenario, the geometry and the data)."""

    station: str
    idx: np.ndarray  # indices into the tracking grid
    t_s: np.ndarray
    z: np.ndarray  # (R, M, 3) measured range, az, el
    true_aer: np.ndarray | None  # (M, 3) or None without truth
    sigmas: tuple[float, float, float]
    r_station_ecef_m: np.ndarray  # (M, 3)
    lat_rad: np.ndarray  # (M,)
    lon_rad: np.ndarray


def enu_matrices(trk: StationTrack, idx: np.ndarray) -> np.ndarray:
    return frames.enu_from_ecef_matrix(np.radians(trk.lat_deg[idx]), np.radians(trk.lon_deg[idx]))


def to_enu(m: np.ndarray, vec: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", m, vec)


def from_enu(m: np.ndarray, vec: np.ndarray) -> np.ndarray:
    return np.einsum("...ji,...j->...i", m, vec)


def ecef_acceleration(fr, t_s, r_eci, v_eci, model) -> np.ndarray:
    """Apparent acceleration in ECEF, d²r_ecef/dt² = R a_eci − 2ω×v_ecef − ω×(ω×r_ecef)
    (Vallado 4th ed. Eq. 3-29, the rotating-frame transport theorem twice)."""
    a_eci = acceleration(r_eci, v_eci, model)
    r_e, v_e = fr.to_ecef(t_s, r_eci, v_eci)
    a_rot = frames.ecef_from_eci_position(a_eci, t_s, fr.theta0_rad, fr.earth.omega_rad_s)
    w = fr.earth.omega_rad_s
    cor = 2.0 * w * np.stack([-v_e[..., 1], v_e[..., 0], np.zeros_like(v_e[..., 0])], -1)
    cen = -w * w * np.stack([r_e[..., 0], r_e[..., 1], np.zeros_like(r_e[..., 0])], -1)
    return a_rot - cor - cen


def radar_passes(
    sc: Scenario,
    tracks: list[StationTrack],
    looks: list[LookAngles],
    n_runs: int = 1,
    seeds: list[int] | None = None,
) -> list[RadarPass]:
    """Measurement times and noisy R/Az/El of every radar (issue #3 §1): a sample wherever the
    true elevation exceeds the radar's mask, white Gaussian noise plus the station's bias, each
    run drawn from its own seeded Generator (``seeds``: one per run, default the scenario's)."""
    by_id = {t.id: (t, lk) for t, lk in zip(tracks, looks, strict=True)}
    seeds = seeds if seeds is not None else [sc.seed]
    out = []
    for sid in sc.tracking.radars:
        trk, lk = by_id[sid]
        rp = sc.tracking.radar(sid)
        idx = np.flatnonzero(lk.el_rad > math.radians(rp["mask_deg"]))
        if idx.size < 2:
            continue
        true = np.stack([lk.range_m[idx], lk.az_rad[idx], lk.el_rad[idx]], -1)
        sig = (rp["sigma_range_m"], rp["sigma_az_rad"], rp["sigma_el_rad"])
        bias = (rp["bias_range_m"], rp["bias_az_rad"], rp["bias_el_rad"])
        z = np.stack(
            [
                radar.simulate(
                    true[:, 0],
                    true[:, 1],
                    true[:, 2],
                    sig,
                    chain_generator(s, f"radar:{sid}"),
                    bias=bias,
                    outliers=rp["outliers"],
                )
                for s in seeds[:n_runs]
            ]
        )
        out.append(
            RadarPass(
                sid,
                idx,
                lk.t_s[idx],
                z,
                true,
                sig,
                trk.r_ecef_m[idx],
                np.radians(trk.lat_deg[idx]),
                np.radians(trk.lon_deg[idx]),
            )
        )
    return out


def passes_from_capture(
    sc: Scenario, capture, tracks: list[StationTrack], looks: list[LookAngles], has_truth: bool
) -> list[RadarPass]:
    """Radar passes from a capture's streams: samples flagged invalid (quality 2: a dropout)
    are left out; each sample must sit on the scenario's tracking grid. The reference R/Az/El
    for the error plots comes from the look angles along the truth, when the capture has one."""
    by_id = {t.id: (t, lk) for t, lk in zip(tracks, looks, strict=True)}
    out = []
    for rs in capture.radars:
        if rs.station not in sc.tracking.radars or rs.station not in by_id:
            continue
        trk, lk = by_id[rs.station]
        ok = rs.quality < 2
        t = rs.t_s[ok]
        idx = np.searchsorted(lk.t_s, t - 1e-6)
        idx = np.clip(idx, 0, len(lk.t_s) - 1)
        on_grid = np.abs(lk.t_s[idx] - t) < 1e-6
        if not on_grid.all():
            raise ValueError(
                f"{rs.station}: {int((~on_grid).sum())} radar samples are off the "
                "scenario's tracking grid"
            )
        if idx.size < 2:
            continue
        z = np.stack([rs.range_m[ok], rs.az_rad[ok], rs.el_rad[ok]], -1)[None]
        true = (
            np.stack([lk.range_m[idx], lk.az_rad[idx], lk.el_rad[idx]], -1) if has_truth else None
        )
        sig = (
            float(rs.sigma_range_m[ok][0]),
            float(rs.sigma_az_rad[ok][0]),
            float(rs.sigma_el_rad[ok][0]),
        )
        out.append(
            RadarPass(
                rs.station,
                idx,
                lk.t_s[idx],
                z,
                true,
                sig,
                trk.r_ecef_m[idx],
                np.radians(trk.lat_deg[idx]),
                np.radians(trk.lon_deg[idx]),
            )
        )
    return out


def source_state_ecef(x: Extrapolation, fr, idx: int, model) -> tuple[np.ndarray, ...]:
    """Position, Earth-relative velocity and apparent acceleration (ECEF) of an extrapolation at
    grid index ``idx``."""
    t = x.t_s[idx]
    r_eci, v_eci = frames.eci_from_ecef_state(
        x.r_ecef_m[idx], x.v_ecef_m_s[idx], t, fr.theta0_rad, fr.earth.omega_rad_s
    )
    return x.r_ecef_m[idx], x.v_ecef_m_s[idx], ecef_acceleration(fr, t, r_eci, v_eci, model)


def run_filters(
    sc: Scenario,
    fr,
    rp: RadarPass,
    nominal: Trajectory,
    src,
    which: list[str],
    use_filterpy: bool = True,
    thrust=None,
):
    """The selected filters on one radar pass, batched over the runs axis of ``rp.z``.

    ``src`` = (r, v, a) in ECEF at the first measurement time: the pointing source's state at
    acquisition ((3,) or (R, 3) each), which initialises velocity and acceleration (issue #3 §2).
    """
    tr = sc.tracking
    n_runs = rp.z.shape[0]
    m = frames.enu_from_ecef_matrix(rp.lat_rad, rp.lon_rad)  # (M, 3, 3)
    gate = tr.gate_chi2
    r_src, v_src, a_src = src
    m0 = m[0]
    p_enu_src = to_enu(m0, r_src - rp.r_station_ecef_m[0])
    v_enu_src, a_enu_src = to_enu(m0, v_src), to_enu(m0, a_src)
    out = {}
    if "lkf_ca" in which:
        # Model compensation (paper §3a, "ideal state estimation"): Q from the nominal
        # trajectory's jerk in this radar's ENU frame, q = τ_c j² per axis.
        nom_enu = to_enu(m, nominal.r_ecef_m[rp.idx] - rp.r_station_ecef_m)
        jerk = kalman.third_derivative(rp.t_s, nom_enu)
        q_axis = kalman.model_compensation_q(jerk, tr.lkf_ca_tau_c_s)
        z_enu = radar.enu_from_aer(rp.z[..., 0], rp.z[..., 1], rp.z[..., 2])
        r_enu = radar.measurement_covariance_enu(
            rp.z[..., 0], rp.z[..., 1], rp.z[..., 2], *rp.sigmas
        )
        x0, p0 = filters.init_ca(
            rp.z[:, 0],
            rp.sigmas,
            v_enu_src,
            a_enu_src,
            tr.init_velocity_sigma_m_s,
            tr.init_acceleration_sigma_m_s2,
        )
        if use_filterpy and n_runs == 1:
            out["lkf_ca"] = filters.run_lkf_ca_filterpy(rp.t_s, z_enu, r_enu, x0, p0, q_axis, gate)
        else:
            out["lkf_ca"] = filters.run_lkf_ca(rp.t_s, z_enu, r_enu, x0, p0, q_axis, gate)
    if "lkf_polar" in which:
        nom_aer = np.stack(
            frames.aer_from_enu(to_enu(m, nominal.r_ecef_m[rp.idx] - rp.r_station_ecef_m)), -1
        )[:, [2, 0, 1]]
        q_ch = filters.polar_q_channel(rp.t_s, nom_aer, tr.lkf_polar_tau_c_s)
        x0, p0 = filters.init_polar(
            rp.z[:, 0],
            rp.sigmas,
            p_enu_src,
            v_enu_src,
            a_enu_src,
            tr.init_velocity_sigma_m_s,
            tr.init_acceleration_sigma_m_s2,
        )
        polar_gate = gate if tr.lkf_polar_gated else None
        out["lkf_polar"] = filters.run_lkf_polar(rp.t_s, rp.z, rp.sigmas, x0, p0, q_ch, polar_gate)
    if "ekf" in which:
        geom = filters.TrackingGeometry(
            rp.r_station_ecef_m, rp.lat_rad, rp.lon_rad, fr.theta0_rad, fr.earth.omega_rad_s
        )
        _, v_src_eci = frames.eci_from_ecef_state(
            r_src, v_src, rp.t_s[0], fr.theta0_rad, fr.earth.omega_rad_s
        )
        geom0 = filters.TrackingGeometry(
            rp.r_station_ecef_m[0],
            rp.lat_rad[0],
            rp.lon_rad[0],
            fr.theta0_rad,
            fr.earth.omega_rad_s,
        )
        x0, p0 = filters.init_eci(
            rp.z[:, 0], rp.sigmas, rp.t_s[0], geom0, v_src_eci, tr.init_velocity_sigma_m_s
        )
        out["ekf"] = filters.run_ekf(
            rp.t_s,
            rp.z,
            rp.sigmas,
            geom,
            x0,
            p0,
            tr.ekf_q_accel_m2_s3,
            gate,
            thrust=thrust,
            mu=fr.earth.mu_m3_s2,
            j2=fr.earth.j2,
            re_m=fr.earth.a_m,
        )
        out["ekf_geometry"] = geom
    return out


def _ecef_state_and_cov(fp, rp: RadarPass, fr, geom=None):
    """Posterior position/velocity in ECEF (R, M, 3) and the position/velocity covariances in the
    radar's ENU frame (R, M, 3, 3), whatever the filter's frame."""
    m = frames.enu_from_ecef_matrix(rp.lat_rad, rp.lon_rad)
    x, P = fp.x_post, fp.P_post
    if fp.frame == "enu":
        pos_enu, vel_enu = x[..., :3], x[..., 3:6]
        p_pos, p_vel = P[..., :3, :3], P[..., 3:6, 3:6]
    elif fp.frame == "polar":
        pos_enu, p_pos = filters.enu_from_polar(x, P)
        # velocity from the channel rates: d/dt enu(R, Az, El) = J · (Ṙ, Ȧz, Ėl)
        j = radar.jacobian_enu_wrt_aer(x[..., 0], x[..., 3], x[..., 6])
        rates = x[..., [1, 4, 7]]
        vel_enu = np.einsum("...ij,...j->...i", j, rates)
        idx = np.array([1, 4, 7])
        p_vel = j @ P[..., idx[:, None], idx[None, :]] @ np.swapaxes(j, -1, -2)
    else:  # eci
        r_ecef, v_ecef = fr.to_ecef(rp.t_s, x[..., :3], x[..., 3:6])
        # ENU covariances through A = M R3(θ); for the Earth-relative velocity this neglects
        # ω × δr (≈ 7e-5 s⁻¹ × position error: mm/s), below anything plotted.
        a, _ = geom.enu_from_eci(rp.t_s)
        p_pos = a @ P[..., :3, :3] @ np.swapaxes(a, -1, -2)
        p_vel = a @ P[..., 3:, 3:] @ np.swapaxes(a, -1, -2)  # inertial-velocity covariance
        return r_ecef, v_ecef, p_pos, p_vel
    r_ecef = rp.r_station_ecef_m + from_enu(m, pos_enu)
    v_ecef = from_enu(m, vel_enu)
    return r_ecef, v_ecef, p_pos, p_vel


def _polar_state_jacobian(x: np.ndarray) -> np.ndarray:
    """∂(ρ_enu, v_enu)/∂(R, Az, El, Ṙ, Ȧz, Ėl) (..., 6, 6) of the polar filter's map
    ρ = enu(R, Az, El), v = J(R, Az, El) (Ṙ, Ȧz, Ėl) (J: radar.jacobian_enu_wrt_aer): J twice on
    the diagonal and, below it, ∂(J ṡ)/∂s — the derivatives of J's columns, weighted by the
    rates (what the position-only ``p_vel = J P Jᵀ`` of :func:`_ecef_state_and_cov` leaves out)."""
    r, az, el = x[..., 0], x[..., 3], x[..., 6]
    dr, daz, d_el = x[..., 1], x[..., 4], x[..., 7]
    sa, ca, se, ce = np.sin(az), np.cos(az), np.sin(el), np.cos(el)
    z = np.zeros_like(r)

    def vec(a, b, c):
        return np.stack([a, b, c], axis=-1)

    dv_dr = daz[..., None] * vec(ce * ca, -ce * sa, z) + d_el[..., None] * vec(
        -se * sa, -se * ca, ce
    )
    dv_daz = (
        dr[..., None] * vec(ce * ca, -ce * sa, z)
        + daz[..., None] * vec(-r * ce * sa, -r * ce * ca, z)
        + d_el[..., None] * vec(-r * se * ca, r * se * sa, z)
    )
    dv_del = (
        dr[..., None] * vec(-se * sa, -se * ca, ce)
        + daz[..., None] * vec(-r * se * ca, r * se * sa, z)
        + d_el[..., None] * vec(-r * ce * sa, -r * ce * ca, -r * se)
    )
    j = radar.jacobian_enu_wrt_aer(r, az, el)
    out = np.zeros((*r.shape, 6, 6))
    out[..., :3, :3] = j
    out[..., 3:, 3:] = j
    out[..., 3:, :3] = np.stack([dv_dr, dv_daz, dv_del], axis=-1)
    return out


def ecef_state_covariance(fp, rp: RadarPass, fr) -> np.ndarray:
    """The 6×6 covariance (R, M, 6, 6) of (r_ecef, v_ecef) — ECEF position and Earth-relative
    velocity, the estimate's own state — from the filter's posterior, P = T P_filter Tᵀ with T
    the Jacobian of the filter's state → ECEF map:

    - lkf_ca (ENU position/velocity about the radar): T = diag(Mᵀ, Mᵀ), M = ENU←ECEF;
    - lkf_polar (R, Az, El and rates): T = diag(Mᵀ, Mᵀ) · :func:`_polar_state_jacobian`;
    - ekf (lift-off ECI position, inertial velocity): r = R r_eci, v = R v_eci − ω × R r_eci
      (frames.ecef_from_eci_state), T = [[R, 0], [−[ω×] R, R]], R = R3(θ₀ + ω t).

    The ENU filters' velocity is taken as Earth-relative in ECEF, as ``v_ecef_m_s`` is (a
    ship's own velocity and the ENU frame's motion with it are not removed)."""
    m = frames.enu_from_ecef_matrix(rp.lat_rad, rp.lon_rad)  # (M, 3, 3)
    x, p = fp.x_post, fp.P_post
    if fp.frame == "eci":
        rot = frames.rot3(fr.theta0_rad + fr.earth.omega_rad_s * np.asarray(rp.t_s, float))
        w = fr.earth.omega_rad_s
        wx = np.array([[0.0, -w, 0.0], [w, 0.0, 0.0], [0.0, 0.0, 0.0]])
        t = np.zeros((len(rp.t_s), 6, 6))
        t[:, :3, :3] = rot
        t[:, 3:, 3:] = rot
        t[:, 3:, :3] = -wx @ rot
        p6 = p[..., :6, :6]
    else:
        mt = np.swapaxes(m, -1, -2)
        rot = np.zeros((len(rp.t_s), 6, 6))
        rot[:, :3, :3] = mt
        rot[:, 3:, 3:] = mt
        if fp.frame == "enu":
            t, p6 = rot, p[..., :6, :6]
        else:  # polar
            idx = np.array([0, 3, 6, 1, 4, 7])
            t = rot @ _polar_state_jacobian(x)
            p6 = p[..., idx[:, None], idx[None, :]]
    cov = t @ p6 @ np.swapaxes(t, -1, -2)
    return 0.5 * (cov + np.swapaxes(cov, -1, -2))


def estimate_errors(
    name: str, fp, rp: RadarPass, fr, truth: Trajectory | None, geom=None
) -> dict[str, np.ndarray]:
    """Errors and statistics of one filter pass (all runs): what Figs 3–6 plot."""
    aer, aer_sig = filters.filtered_aer_and_sigma(fp, geom)
    r_ecef, v_ecef, p_pos, p_vel = _ecef_state_and_cov(fp, rp, fr, geom)
    m = frames.enu_from_ecef_matrix(rp.lat_rad, rp.lon_rad)
    out = {
        "aer": aer,
        "aer_sigma": aer_sig,
        "r_ecef": r_ecef,
        "v_ecef": v_ecef,
        "pos_sigma": np.sqrt(np.trace(p_pos, axis1=-2, axis2=-1)),
        "vel_sigma": np.sqrt(np.trace(p_vel, axis1=-2, axis2=-1)),
        "p_pos_enu": p_pos,
    }
    nan = np.full(aer.shape[:2], np.nan)
    if truth is None:
        out.update(
            aer_err=np.full(aer.shape, np.nan),
            pos_err=nan,
            vel_err=nan,
            los=nan,
            cross=nan,
            nees_pos=nan,
            nees=nan,
        )
        return out
    true_r = truth.r_ecef_m[rp.idx]
    true_v = truth.v_ecef_m_s[rp.idx]
    err = aer - rp.true_aer
    err[..., 1] = frames.wrap_pi(err[..., 1])
    e_pos_ecef = r_ecef - true_r
    e_pos_enu = to_enu(m, e_pos_ecef)
    if fp.frame == "eci":
        r_eci_t, v_eci_t = frames.eci_from_ecef_state(
            true_r, true_v, rp.t_s, fr.theta0_rad, fr.earth.omega_rad_s
        )
        e_state = fp.x_post - np.concatenate([r_eci_t, v_eci_t], -1)
        e_vel = np.linalg.norm(v_ecef - true_v, axis=-1)
        nees_pos = kalman.nees(e_pos_enu, p_pos)
        nees_full = kalman.nees(e_state, fp.P_post)
    else:
        e_vel_enu = to_enu(m, v_ecef - true_v)
        e_vel = np.linalg.norm(e_vel_enu, axis=-1)
        nees_pos = kalman.nees(e_pos_enu, p_pos)
        if fp.frame == "enu":
            true_a = to_enu(m, ecef_acceleration_from_truth(fr, truth, rp.idx))
            e_state = np.concatenate([e_pos_enu, e_vel_enu, fp.x_post[..., 6:] - true_a], -1)
            nees_full = kalman.nees(e_state, fp.P_post)
        else:  # polar: its own states are the channels and their rates and accelerations
            nees_full = np.full(nees_pos.shape, np.nan)
    los_vec = true_r - rp.r_station_ecef_m
    along, across = filters.los_cross_errors(e_pos_ecef, los_vec)
    out.update(
        aer_err=err,
        pos_err=np.linalg.norm(e_pos_ecef, axis=-1),
        vel_err=e_vel,
        los=along,
        cross=across,
        nees_pos=nees_pos,
        nees=nees_full,
    )
    return out


def ecef_acceleration_from_truth(fr, truth: Trajectory, idx: np.ndarray) -> np.ndarray:
    """The truth's apparent ECEF acceleration at grid indices (from its ECI state and the
    gravity field: the dense dynamics, not finite differences)."""
    model = force_model(fr.earth)
    return ecef_acceleration(fr, truth.t_s[idx], truth.r_eci_m[idx], truth.v_eci_m_s[idx], model)


def pooled_statistics(sc: Scenario, rp: RadarPass, fp, err: dict, cpa_t_s: float | None) -> dict:
    """The summary figures of one station × filter, pooled over samples from ``pool_after_s``
    after the first update (and over runs), issue #3 §3."""
    t = rp.t_s
    sel = (t >= t[1] + sc.tracking.pool_after_s) & fp.updated
    acc = fp.accepted & sel[None, :]
    s3 = 3.0 * err["aer_sigma"]
    inside = np.abs(err["aer_err"]) <= s3

    # Errors against the truth are undefined for a capture without truth: those figures are
    # null; NIS (and the rejections) need no truth and are always given.
    has_truth = bool(np.isfinite(err["pos_err"]).any())

    def frac(mask_2d):
        n = mask_2d[:, sel].size
        return float(mask_2d[:, sel].sum() / n) if n and has_truth else None

    def rms(x, mask):
        vals = x[:, mask]
        return float(np.sqrt(np.mean(vals**2))) if vals.size and has_truth else None

    cpa = None
    if cpa_t_s is not None:
        win = sel & (np.abs(t - cpa_t_s) <= CPA_HALF_WIDTH_S)
        cpa = (
            rms(err["pos_err"], win)
            if cpa_t_s - CPA_HALF_WIDTH_S >= t[0] and (cpa_t_s + CPA_HALF_WIDTH_S <= t[-1])
            else None
        )
    last = sel & (t >= t[-1] - LAST_S)
    nis = fp.nis[acc]
    return {
        "samples": int(rp.t_s.size),
        "t_first_s": float(t[0]),
        "t_last_s": float(t[-1]),
        "inside_3sigma": {
            "range": frac(inside[..., 0]),
            "az": frac(inside[..., 1]),
            "el": frac(inside[..., 2]),
        },
        "pos_rms_m": rms(err["pos_err"], sel),
        "pos_rms_cpa_m": cpa,
        "pos_rms_last10_m": rms(err["pos_err"], last),
        "vel_rms_m_s": rms(err["vel_err"], sel),
        "frac_vel_under_10": frac(err["vel_err"] < 10.0),
        "los_rms_m": rms(err["los"], sel),
        "cross_rms_m": rms(err["cross"], sel),
        "nis_mean": float(np.mean(nis)) if nis.size else None,
        "nees_pos_mean": (
            float(np.nanmean(err["nees_pos"][acc])) if acc.any() and has_truth else None
        ),
        "nees_mean": (
            float(np.nanmean(err["nees"][acc]))
            if acc.any() and np.isfinite(err["nees"][acc]).any()
            else None
        ),
        "nees_dof": int(fp.x_post.shape[-1]) if fp.frame != "polar" else None,
        "rejected": int(fp.rejected.sum()),
        "rejected_per_run": float(fp.rejected.sum() / fp.rejected.shape[0]),
        **(
            {"after_ignition": _phase_statistics(sc, rp, fp, err, sel, inside, has_truth)}
            if sc.burn is not None
            else {}
        ),
    }


def _phase_statistics(sc, rp, fp, err, sel, inside, has_truth) -> dict | None:
    """How a filter fares from PS4 ignition on (through the burn and after cut-off): the same
    figures pooled over those samples only (issue #6 §1)."""
    phase = sel & (rp.t_s >= sc.burn.ignition_s)
    if not phase.any():
        return None
    acc = fp.accepted & phase[None, :]

    def frac(mask_2d):
        return float(mask_2d[:, phase].mean()) if has_truth else None

    def rms(x):
        return float(np.sqrt(np.mean(x[:, phase] ** 2))) if has_truth else None

    return {
        "samples": int(phase.sum()),
        "inside_3sigma": {c: frac(inside[..., i]) for i, c in enumerate(("range", "az", "el"))},
        "pos_rms_m": rms(err["pos_err"]),
        "vel_rms_m_s": rms(err["vel_err"]),
        "nis_mean": float(np.mean(fp.nis[acc])) if acc.any() else None,
        "nees_pos_mean": (
            float(np.nanmean(err["nees_pos"][acc])) if acc.any() and has_truth else None
        ),
        "rejected": int((fp.rejected & phase[None, :]).sum()),
    }


def closest_approach_s(windows: list[Window], station: str) -> float | None:
    ws = [w for w in windows if w.station == station]
    if not ws:
        return None
    return min(ws, key=lambda w: w.min_range_m).t_min_range_s


def select_pointing(
    sc: Scenario,
    fr,
    truth: Trajectory,
    tracks: list[StationTrack],
    looks: list[LookAngles],
    extrapolations: list[Extrapolation],
    radar_est: dict[str, Estimate],
    nav=None,
) -> list[PointingTrack]:
    """Paper §2: every station's antenna is pointed from a single source chosen by priority.
    For each chain's list, at every sample the first available source wins: ``radar:own`` (this
    station's radar filter while it tracks), ``radar:<ID>`` / ``radar:any`` (another radar's
    filter while tracking), ``<chain>_telemetry`` (that navigation chain's telemetered state
    while frames arrive), else an extrapolation ``<chain>_<model>`` (always available)."""
    pr = sc.priority
    ext = {f"{x.chain}_{x.model}": x for x in extrapolations}
    grid = looks[0].t_s
    n = len(grid)
    ext |= telemetry_sources(nav or [], grid)
    radar_pos = {}
    for sid, est in radar_est.items():
        pos = np.full((n, 3), np.nan)
        vel = np.full((n, 3), np.nan)
        idx = np.searchsorted(grid, est.t_s - 1e-6)
        pos[idx], vel[idx] = est.r_ecef_m, est.v_ecef_m_s
        radar_pos[sid] = (pos, vel)
    radars = list(sc.tracking.radars) if sc.tracking else []
    out = []
    for trk, lk in zip(tracks, looks, strict=True):
        vis = lk.visible
        if not vis.any():
            continue
        for chain, items in pr.chains.items():
            src = np.full(n, "", dtype=object)
            pos = np.full((n, 3), np.nan)
            vel = np.full((n, 3), np.nan)
            for item in items:
                free = src == ""
                if not free.any():
                    break
                if item.startswith("radar:"):
                    which = item[6:]
                    cands = [trk.id] if which == "own" else radars if which == "any" else [which]
                    for sid in cands:
                        if sid not in radar_pos:
                            continue
                        p, v = radar_pos[sid]
                        ok = free & np.isfinite(p[:, 0])
                        src[ok] = f"radar:{sid}:{pr.radar_filter}"
                        pos[ok], vel[ok] = p[ok], v[ok]
                        free = src == ""
                elif item in ext:  # a failed chain has no extrapolation: the next source wins
                    x = ext[item]
                    ok = free & np.isfinite(x.r_ecef_m[:, 0])  # telemetry: only with frames
                    src[ok] = item
                    pos[ok], vel[ok] = x.r_ecef_m[ok], x.v_ecef_m_s[ok]
            sel = vis & (src != "")
            v_st = np.gradient(trk.r_ecef_m, grid, axis=0) if trk.moving else None
            az, el, rng, daz, d_el, drng = frames.look_angles(
                trk.r_ecef_m[sel],
                np.radians(trk.lat_deg[sel]),
                np.radians(trk.lon_deg[sel]),
                pos[sel],
                vel[sel],
                None if v_st is None else v_st[sel],
            )
            err = (
                frames.angle_between(
                    pos[sel] - trk.r_ecef_m[sel], truth.r_ecef_m[sel] - trk.r_ecef_m[sel]
                )
                if truth is not None
                else np.full(int(sel.sum()), np.nan)
            )
            out.append(
                PointingTrack(
                    trk.id,
                    chain,
                    grid[sel],
                    src[sel].astype(str),
                    az,
                    el,
                    rng,
                    daz,
                    d_el,
                    drng,
                    err,
                )
            )
    return out


def build_tracking(
    sc: Scenario,
    fr,
    truth: Trajectory,
    nominal: Trajectory,
    tracks: list[StationTrack],
    looks: list[LookAngles],
    windows: list[Window],
    extrapolations: list[Extrapolation],
    capture=None,
    flight=None,
) -> tuple[TrackingProducts, dict]:
    """One run's tracking products and the ``filters`` part of the summary: the filters run on
    the capture's radar streams (simulated or recorded), never on anything else."""
    if sc.tracking is None:
        return TrackingProducts([], [], []), {}
    ext = {f"{x.chain}_{x.model}": x for x in extrapolations}
    init = ext.get(sc.tracking.init_source) or next(
        (x for x in extrapolations if x.model == "j2"), extrapolations[0]
    )
    measurements, estimates, stats = [], [], {}
    primary = {}
    passes = (
        passes_from_capture(sc, capture, tracks, looks, truth is not None)
        if capture is not None
        else radar_passes(sc, tracks, looks)
    )
    thrust = ekf_thrust(sc, flight)
    tasks = [
        (
            sc,
            fr,
            rp,
            nominal,
            source_state_ecef(init, fr, int(rp.idx[0]), force_model(fr.earth)),
            name,
            truth,
            closest_approach_s(windows, rp.station),
            thrust,
        )
        for rp in passes
        for name in sc.tracking.filters
    ]
    if "lkf_ca" in sc.tracking.filters:
        # Imported once here, before any fork, so that no worker pays it again (≈0.8 s).
        import filterpy.kalman  # noqa: F401
    results = iter(parallel_map(_filter_task, tasks, cost=_cost))
    for rp in passes:
        rejected = {}
        stats[rp.station] = {}
        for name in sc.tracking.filters:
            est, stat, rej = next(results)
            stats[rp.station][name] = stat
            rejected[name] = rej
            estimates.append(est)
            if sc.priority is not None and name == sc.priority.radar_filter:
                primary[rp.station] = est
        measurements.append(
            Measurements(
                rp.station,
                rp.t_s,
                rp.z[0, :, 0],
                rp.z[0, :, 1],
                rp.z[0, :, 2],
                *rp.sigmas,
                rejected,
            )
        )
    pointing = (
        select_pointing(
            sc,
            fr,
            truth,
            tracks,
            looks,
            extrapolations,
            primary,
            capture.nav if capture is not None else None,
        )
        if sc.priority is not None and extrapolations
        else []
    )
    return TrackingProducts(measurements, estimates, pointing), stats


TELEMETRY_HOLD_S = 0.5  # a telemetry frame points the antennas until the next is due (2 Hz)


def telemetry_sources(nav, grid: np.ndarray) -> dict:
    """``<chain>_telemetry``: each chain's telemetered state on the tracking grid, carried
    forward from the latest frame by its own velocity and acceleration-free flight (at most one
    frame interval, TELEMETRY_HOLD_S; NaN in telemetry gaps, so the next source wins there)."""
    out = {}
    for ns in nav:
        if ns.t_s.size == 0:
            continue
        k = np.searchsorted(ns.t_s, grid + 1e-9, side="right") - 1
        ok = (k >= 0) & (grid - ns.t_s[np.clip(k, 0, None)] <= TELEMETRY_HOLD_S + 1e-9)
        r = np.full((len(grid), 3), np.nan)
        v = np.full((len(grid), 3), np.nan)
        kk = k[ok]
        dt = (grid[ok] - ns.t_s[kk])[:, None]
        r[ok] = ns.r_ecef_m[kk] + ns.v_ecef_m_s[kk] * dt
        v[ok] = ns.v_ecef_m_s[kk]
        out[f"{ns.chain}_telemetry"] = Extrapolation(
            chain=ns.chain,
            model="telemetry",
            t_s=grid,
            r_ecef_m=r,
            v_ecef_m_s=v,
            err_m=np.full(len(grid), np.nan),
        )
    return out


def ekf_thrust(sc: Scenario, flight):
    """The nominal PS4 burn as the EKF models it (None without a burn)."""
    if sc.burn is None or flight is None:
        return None
    b = sc.burn
    return filters.Thrust(
        t_ignition_s=b.ignition_s,
        t_cutoff_s=flight.t_cutoff_s,
        thrust_n=b.thrust_n,
        isp_s=b.isp_s,
        mass_kg=b.mass_kg,
        q_accel_m2_s3=sc.tracking.ekf_q_accel_burn_m2_s3,
    )


def _filter_task(task):
    """One filter on one radar pass, with its errors and pooled figures (a picklable unit of
    work for :func:`parallel_map`)."""
    sc, fr, rp, nominal, src, name, truth, cpa, thrust = task
    res = run_filters(sc, fr, rp, nominal, src, [name], thrust=thrust)
    fp = res[name]
    geom = res.get("ekf_geometry")
    err = estimate_errors(name, fp, rp, fr, truth, geom if name == "ekf" else None)
    est = Estimate(
        station=rp.station,
        filter=name,
        t_s=rp.t_s,
        r_ecef_m=err["r_ecef"][0],
        v_ecef_m_s=err["v_ecef"][0],
        aer=err["aer"][0],
        aer_sigma=err["aer_sigma"][0],
        aer_err=err["aer_err"][0],
        pos_err_m=err["pos_err"][0],
        pos_sigma_m=err["pos_sigma"][0],
        vel_err_m_s=err["vel_err"][0],
        vel_sigma_m_s=err["vel_sigma"][0],
        los_err_m=err["los"][0],
        cross_err_m=err["cross"][0],
        nis=fp.nis[0],
        nees_pos=err["nees_pos"][0],
        nees=err["nees"][0],
        accepted=fp.accepted[0],
        residual=fp.y[0],
        pos_cov_enu_m2=err["p_pos_enu"][0],
        dof_state=int(fp.x_post.shape[-1]),
        cov_ecef=ecef_state_covariance(fp, rp, fr)[0],
    )
    return est, pooled_statistics(sc, rp, fp, err, cpa), fp.rejected[0]


def parallel_map(func, tasks: list, cost=None) -> list:
    """``[func(t) for t in tasks]``, spread over the machine's cores by forked worker
    processes when there is more than one task and more than one core (the filters are
    sequential loops of small numpy operations: threads would serialise on the GIL). The
    results are the same as the serial map's, in order; ``OPS_REPLAY_WORKERS=1`` forces the
    serial map. Where fork is unavailable the map is serial."""
    import multiprocessing as mp
    import os

    workers = int(os.environ.get("OPS_REPLAY_WORKERS", "0")) or min(os.cpu_count() or 1, 4)
    if mp.current_process().daemon:  # a campaign engine's worker (issue #15): it is the pool
        workers = 1
    if len(tasks) < 2 or workers < 2 or "fork" not in mp.get_all_start_methods():
        return [func(t) for t in tasks]
    # Longest first (the EKF on the longest pass), so the workers finish together. The tasks
    # reach the forked workers through the parent's memory (copy-on-write), not pickled: only
    # an index goes out and only the result comes back.
    weigh = cost or _cost
    order = sorted(range(len(tasks)), key=lambda i: -weigh(tasks[i]))
    global _FORK_JOB
    _FORK_JOB = (func, tasks)
    try:
        with mp.get_context("fork").Pool(min(workers, len(tasks))) as pool:
            done = pool.map(_run_forked, order, chunksize=1)
    finally:
        _FORK_JOB = None
    out = [None] * len(tasks)
    for i, r in zip(order, done, strict=True):
        out[i] = r
    return out


_FORK_JOB = None


def _run_forked(i: int):
    func, tasks = _FORK_JOB
    return func(tasks[i])


_COST = {"ekf": 3.0, "lkf_polar": 1.2, "lkf_ca": 1.0}


def _cost(task) -> float:
    return len(task[2].t_s) * _COST.get(task[5], 1.0)


def tracking_events(tp: TrackingProducts) -> list:
    """Events an operator sees: track start/end per radar, every pointing-source switch."""
    from ..products import Event

    out = []
    for m in tp.measurements:
        out.append(
            Event(
                float(m.t_s[0]),
                "TRACK_START",
                f"{m.station}: radar track starts ({len(m.t_s)} samples to {m.t_s[-1]:.1f} s)",
                station=m.station,
            )
        )
        out.append(
            Event(
                float(m.t_s[-1]), "TRACK_END", f"{m.station}: radar track ends", station=m.station
            )
        )
    for p in tp.pointing:
        if p.source.size == 0:
            continue
        change = np.flatnonzero(p.source[1:] != p.source[:-1]) + 1
        for i in [0, *change.tolist()]:
            out.append(
                Event(
                    float(p.t_s[i]),
                    "POINTING_SOURCE",
                    f"{p.station} {p.chain}: pointing from {p.source[i]}",
                    station=p.station,
                )
            )
    return out


def pointing_selection_summary(tp: TrackingProducts) -> dict:
    """Per station and chain: the sources used (seconds each), switches, and the pointing error
    (max and RMS, mrad) against the true line of sight."""
    out: dict = {}
    for p in tp.pointing:
        if p.t_s.size == 0:
            continue
        dt = float(np.median(np.diff(p.t_s))) if p.t_s.size > 1 else 0.0
        used = {s: float(np.count_nonzero(p.source == s) * dt) for s in dict.fromkeys(p.source)}
        out.setdefault(p.station, {})[p.chain] = {
            "sources_s": used,
            "switches": int(np.count_nonzero(p.source[1:] != p.source[:-1])),
            **_pointing_error_stats(p.err_rad),
        }
    return out


def _pointing_error_stats(err_rad: np.ndarray) -> dict:
    """Max and RMS pointing error (mrad) over the samples that have a truth to compare with;
    ``None`` when none has (a capture without truth, or that lost it): not NaN."""
    ok = err_rad[np.isfinite(err_rad)]
    if ok.size == 0:
        return {"err_max_mrad": None, "err_rms_mrad": None}
    return {
        "err_max_mrad": float(ok.max() * 1e3),
        "err_rms_mrad": float(np.sqrt(np.mean(ok**2)) * 1e3),
    }


def within_10m_note(sc: Scenario, tp: TrackingProducts, stats: dict) -> dict:
    """What the paper's "position error within 10 m" can mean (issue #3 §4): one look at σ_θ
    rad fixes the cross-range position only to R σ_θ, so a 3-D error of 10 m is out of reach at
    1 mrad; 10 m holds along the line of sight (range σ 10 m, filtered), or needs angles of
    ≈ 10 m / R."""
    out = {}
    for m in tp.measurements:
        r = m.range_m
        sig = max(m.sigma_az_rad, m.sigma_el_rad)
        per = stats.get(m.station, {})
        out[m.station] = {
            "angle_sigma_mrad": sig * 1e3,
            "min_range_m": float(r.min()),
            "max_range_m": float(max(r[0], r[-1])),
            "single_look_cross_range_sigma_at_cpa_m": float(r.min() * sig),
            "single_look_cross_range_sigma_at_pass_end_m": float(max(r[0], r[-1]) * sig),
            "angle_sigma_for_10m_at_cpa_mrad": float(10.0 / r.min() * 1e3),
            "los_rms_m": {f: v.get("los_rms_m") for f, v in per.items()},
            "cross_rms_m": {f: v.get("cross_rms_m") for f, v in per.items()},
            "verdict": (
                f"at {sig * 1e3:g} mrad one look fixes cross-range to "
                f"{r.min() * sig:.0f} m at closest approach and {max(r[0], r[-1]) * sig:.0f} m "
                "at the pass ends: 3-D position within 10 m is not reachable; along the line "
                "of sight it is"
                if r.min() * sig > 10.0
                else f"at {sig * 1e3:g} mrad one look fixes cross-range to "
                f"{r.min() * sig:.0f} m at closest approach"
            ),
        }
    return out

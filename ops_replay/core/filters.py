"""The three trajectory filters of the PSLV-C25 coast (issue #3), each a whole pass, batched.

- ``lkf_ca``    — the paper's linear KF (§4, §5): constant-acceleration (CA) model, 9 states,
  in the radar's local ENU frame treated as inertial; R/Az/El converted to ENU with covariance
  J R Jᵀ; process noise by model compensation from the nominal trajectory's jerk.
  :func:`run_lkf_ca` is batched over Monte Carlo runs (own Joseph-form equations of
  :mod:`.kalman`); :func:`run_lkf_ca_filterpy` runs one pass through filterpy's
  ``KalmanFilter`` (the product's single run), the same equations.
- ``lkf_polar`` — three decoupled 3-state CA filters on range, azimuth and elevation with a
  constant Q: its error grows at closest approach, where the angle channels' rates change
  fastest (the behaviour the paper reports).
- ``ekf``       — an extended KF in ECI, state [r, v], two-body + J2 dynamics, direct R/Az/El
  updates: the reference estimator.

Every run function takes state and measurements with a leading runs axis R ≥ 1 and returns a
:class:`FilterPass`. Index 0 of a pass is the initialisation at the first measurement time (the
first measurement fixes the initial position, so it is not used again as an update): there
``nis`` is NaN and ``updated`` is False. Later steps are predict + update (or predict only where
the gate rejected the measurement: ``accepted`` False).

References: Bar-Shalom, Li & Kirubarajan (2001) [BLK] §5.2, §5.4, §6.2, §10.3 (EKF); Gelb
(1974) §6.1 (EKF); Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed. (2013)
Eq. 8-30 (J2 acceleration); Montenbruck & Gill, *Satellite Orbits* (2000) §7.2.1 (gravity
gradient as the variational-equation Jacobian).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import kalman
from .constants import WGS84
from .extrapolation import taylor_step
from .frames import aer_from_enu, enu_from_ecef_matrix, rot3, wrap_pi
from .radar import (
    aer_measurement_from_enu,
    enu_from_aer,
    jacobian_aer_wrt_enu,
    jacobian_enu_wrt_aer,
    measurement_covariance_enu,
)

CA_STATE_NAMES = ("e", "n", "u", "ve", "vn", "vu", "ae", "an", "au")
POLAR_STATE_NAMES = ("r", "r_dot", "r_ddot", "az", "az_dot", "az_ddot", "el", "el_dot", "el_ddot")
ECI_STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz")
H_POS_CA = np.hstack([np.eye(3), np.zeros((3, 6))])  # z_enu = [I 0 0] x


@dataclass(frozen=True)
class FilterPass:
    """One filter over one pass, for R runs and N measurement times.

    ``x_post`` (R, N, n) and ``P_post`` (R, N, n, n) in ``frame`` with ``state_names``:
    "enu" (lkf_ca, [pos, vel, acc] ENU, m, m/s, m/s²), "polar" (lkf_polar, channel-major
    [R, Ṙ, R̈, Az, Ȧz, Äz, El, Ėl, Ël], m and rad, azimuth unwrapped), "eci" (ekf, [r, v]).
    ``y`` (R, N, 3) and ``S`` (R, N, 3, 3) are the innovation and its covariance in the
    filter's measurement space (ENU metres for lkf_ca, (R, Az, El) otherwise), ``nis`` (R, N)
    its NIS (NaN at the initial step), ``accepted`` (R, N) True where an update was applied.
    The arrays are views of time-major buffers (strided, not C-contiguous); memory is
    R·N·n²·8 bytes for ``P_post`` (233 MB for 100 runs of lkf_ca over the SHIP_FIJI pass).
    """

    name: str
    frame: str
    state_names: tuple[str, ...]
    t_s: np.ndarray
    x_post: np.ndarray
    P_post: np.ndarray
    y: np.ndarray
    S: np.ndarray
    nis: np.ndarray
    accepted: np.ndarray
    updated: np.ndarray = field(repr=False)  # (N,) False at the initialisation step

    @property
    def rejected(self) -> np.ndarray:
        """(R, N): gated out (an update was due and was not applied)."""
        return self.updated[None, :] & ~self.accepted

    @property
    def n_rejected(self) -> np.ndarray:
        """(R,): number of rejected measurements per run."""
        return self.rejected.sum(axis=-1)


def _alloc(n_runs, n_t, n, m=3):
    """Per-step outputs, time-major (N, R, ...) so that each step writes one contiguous block;
    :func:`_pass` returns them run-major."""
    return (
        np.empty((n_t, n_runs, n)),
        np.empty((n_t, n_runs, n, n)),
        np.full((n_t, n_runs, m), np.nan),
        np.full((n_t, n_runs, m, m), np.nan),
        np.full((n_t, n_runs), np.nan),
        np.zeros((n_t, n_runs), bool),
    )


def _pass(name, frame, state_names, t, X, P, Y, S, NIS, ACC) -> FilterPass:
    """Assemble a :class:`FilterPass`: the time-major buffers seen as (R, N, ...) through
    axis-swapped views (no copy: a 100-run lkf_ca pass holds 230 MB of covariances)."""
    run_major = [np.swapaxes(a, 0, 1) for a in (X, P, Y, S, NIS, ACC)]
    return FilterPass(name, frame, tuple(state_names), t, *run_major, _updated_mask(len(t)))


def _updated_mask(n_t):
    u = np.ones(n_t, bool)
    u[0] = False
    return u


# --- lkf_ca ----------------------------------------------------------------------------------


def run_lkf_ca(t_s, z_enu, R_enu, x0, P0, q_axis, gate=None) -> FilterPass:
    """Linear CA Kalman filter in the radar's ENU frame, batched over runs.

    t_s (N,) measurement times; z_enu (R, N, 3) measurements converted to ENU
    (:func:`radar.enu_from_aer`) and R_enu (R, N, 3, 3) their covariance J R Jᵀ
    (:func:`radar.measurement_covariance_enu` at the measured values); x0 (R, 9), P0 (R, 9, 9)
    at t_s[0]; q_axis (N, 3) the white-jerk PSD per ENU axis (m²/s⁵), q_axis[k] used on the
    step t_{k-1} → t_k (from :func:`kalman.model_compensation_q`); gate the χ² threshold or
    None. Model: F = :func:`kalman.ca_transition`, Q = :func:`kalman.ca_process_noise`,
    H = [I 0 0]. The ENU frame turns with the Earth, so the velocity and acceleration states
    are Earth-relative (d/dt of the ENU position; the filter ignores the frame's rotation, as
    the paper's linear filter does, and Q absorbs the resulting apparent jerk through the
    nominal jerk computed in the same frame). Recommended τ_c = 100 s
    (:func:`kalman.model_compensation_q`).
    """
    t = np.asarray(t_s, float)
    n_runs, n_t = np.shape(z_enu)[:2]
    # time-major copies, so that each step reads one contiguous block
    z = np.ascontiguousarray(np.swapaxes(np.asarray(z_enu, float), 0, 1))
    Rm = np.ascontiguousarray(np.swapaxes(np.asarray(R_enu, float), 0, 1))
    X, P_out, Y, S_out, NIS, ACC = _alloc(n_runs, n_t, 9)
    x = np.array(x0, float).reshape(n_runs, 9)
    P = kalman.symmetrise(np.array(P0, float).reshape(n_runs, 9, 9))
    X[0], P_out[0] = x, P
    dt = np.diff(t)
    Q_all = kalman.ca_process_noise(dt, np.asarray(q_axis, float)[1:])  # (N-1, 9, 9)
    F_cache: dict[float, np.ndarray] = {}
    for k in range(1, n_t):
        d = float(dt[k - 1])
        F = F_cache.get(d)
        if F is None:
            F = F_cache[d] = kalman.ca_transition(d)
        x, P = kalman.predict(x, P, F, Q_all[k - 1])
        u = kalman.joseph_update(x, P, z[k], Rm[k], H_POS_CA, gate)
        x, P = u.x, u.P
        X[k], P_out[k], Y[k], S_out[k], NIS[k], ACC[k] = u
    return _pass("lkf_ca", "enu", CA_STATE_NAMES, t, X, P_out, Y, S_out, NIS, ACC)


def run_lkf_ca_filterpy(t_s, z_enu, R_enu, x0, P0, q_axis, gate=None) -> FilterPass:
    """The same filter as :func:`run_lkf_ca` for one run, through ``filterpy.kalman.
    KalmanFilter`` (predict(F, Q), update(z, R)); shapes as there with R = 1 (a leading runs
    axis of 1 is accepted, or none).

    filterpy 2.0.0's ``update`` already uses the Joseph form
    ``P = (I-KH)P(I-KH)' + KRK'`` (kalman_filter.py, KalmanFilter.update) with K from an
    explicit inverse of S; this wrapper adds what it lacks: symmetrisation after predict and
    update (as :func:`kalman.predict`/:func:`kalman.joseph_update` do) and the χ² gate — the
    update is made, then undone (x, P ← prior) where NIS = yᵀ S⁻¹ y exceeds the gate.
    """
    from filterpy.kalman import KalmanFilter  # lazy: pulls in scipy.stats (~0.8 s)

    t = np.asarray(t_s, float)
    z = np.asarray(z_enu, float).reshape(-1, 3)
    Rm = np.asarray(R_enu, float).reshape(-1, 3, 3)
    n_t = len(t)
    X, P_out, Y, S_out, NIS, ACC = _alloc(1, n_t, 9)
    kf = KalmanFilter(dim_x=9, dim_z=3)
    kf.x = np.asarray(x0, float).reshape(9, 1).copy()
    kf.P = kalman.symmetrise(np.asarray(P0, float).reshape(9, 9))
    kf.H = H_POS_CA.copy()
    X[0, 0], P_out[0, 0] = kf.x[:, 0], kf.P
    dt = np.diff(t)
    Q_all = kalman.ca_process_noise(dt, np.asarray(q_axis, float)[1:])
    F_cache: dict[float, np.ndarray] = {}
    for k in range(1, n_t):
        d = float(dt[k - 1])
        F = F_cache.get(d)
        if F is None:
            F = F_cache[d] = kalman.ca_transition(d)
        kf.predict(F=F, Q=Q_all[k - 1])
        kf.P = 0.5 * (kf.P + kf.P.T)
        kf.update(z[k].reshape(3, 1), R=Rm[k])
        y = kf.y[:, 0]
        nis_k = float(y @ kf.SI @ y)
        ok = gate is None or nis_k <= gate
        if ok:
            kf.P = 0.5 * (kf.P + kf.P.T)
        else:
            kf.x = kf.x_prior.copy()
            kf.P = kf.P_prior.copy()
        X[k, 0], P_out[k, 0], Y[k, 0], S_out[k, 0] = kf.x[:, 0], kf.P, y, kf.S
        NIS[k, 0], ACC[k, 0] = nis_k, ok
    return _pass("lkf_ca", "enu", CA_STATE_NAMES, t, X, P_out, Y, S_out, NIS, ACC)


def init_ca(z_aer0, sigmas, v_enu, a_enu, sigma_v_m_s=10.0, sigma_a_m_s2=0.02):
    """Initial CA state and covariance, never from the truth (issue #3).

    Position from the first measurement, ENU = :func:`radar.enu_from_aer`, covariance J R Jᵀ;
    velocity and acceleration from a source state (the GAINS J2 extrapolation at acquisition,
    in ENU) with σ ``sigma_v_m_s`` and ``sigma_a_m_s2`` per axis, uncorrelated.
    z_aer0 (R, 3) or (3,) as (range, az, el); v_enu, a_enu broadcast to (R, 3).
    Returns x0 (R, 9), P0 (R, 9, 9).
    """
    z0 = np.atleast_2d(np.asarray(z_aer0, float))
    n_runs = z0.shape[0]
    pos = enu_from_aer(z0[:, 0], z0[:, 1], z0[:, 2])
    Rpos = measurement_covariance_enu(z0[:, 0], z0[:, 1], z0[:, 2], *sigmas)
    x0 = np.concatenate(
        [pos, np.broadcast_to(v_enu, (n_runs, 3)), np.broadcast_to(a_enu, (n_runs, 3))], -1
    )
    P0 = np.zeros((n_runs, 9, 9))
    P0[:, :3, :3] = Rpos
    P0[:, 3:6, 3:6] = np.eye(3) * sigma_v_m_s**2
    P0[:, 6:, 6:] = np.eye(3) * sigma_a_m_s2**2
    return x0, P0


# --- lkf_polar -------------------------------------------------------------------------------


def polar_q_channel(t_s, aer_nominal, tau_c_s=10.0, stride=10) -> np.ndarray:
    """Constant Q of the polar filter: per channel (R, Az, El) the time-median of
    τ_c · (third derivative)² along the nominal trajectory (issue #3: τ_c = 10 s).

    aer_nominal (N, 3) in the channel order (range, az, el) on a uniform grid t_s; the
    azimuth is unwrapped before differencing (:func:`kalman.third_derivative`).
    Returns q (3,) in m²/s⁵, rad²/s⁵, rad²/s⁵.
    """
    a = np.array(aer_nominal, float)
    a[:, 1] = np.unwrap(a[:, 1])
    d3 = kalman.third_derivative(t_s, a, stride)
    return np.median(kalman.model_compensation_q(d3, tau_c_s), axis=0)


def run_lkf_polar(t_s, z_aer, sigmas, x0, P0, q_channel, gate=None) -> FilterPass:
    """Three decoupled CA filters on range, azimuth and elevation, batched over runs.

    Each channel c has the state [value, rate, accel], F = :func:`kalman.ca_transition`
    (dt, 1), Q = :func:`kalman.ca_process_noise`(dt, q_channel[c]) constant in time, H = [1 0 0],
    R = σ_c². The azimuth measurement is unwrapped relative to the prediction
    (z_az ← Az⁻ + wrap_π(z_az − Az⁻)) so a pass through north is continuous; the azimuth state
    is unwrapped. Gating is joint: NIS = Σ_c y_c²/S_c ~ χ²(3); a rejected step skips all three
    updates. x0 (R, 9) and P0 (R, 9, 9) channel-major (only P0's diagonal 3×3 blocks are
    used); z_aer (R, N, 3); sigmas (σ_R, σ_Az, σ_El).

    Caution on gating: with the constant, median Q this filter is inconsistent near closest
    approach (its NIS there runs to hundreds — the degradation it exists to show); a χ² gate
    then rejects every later measurement and the filter coasts away (lock-out: on the
    SHIP_FIJI pass all measurements after closest approach are rejected). Run it ungated to
    show the paper's behaviour, or gate it knowing this.
    """
    t = np.asarray(t_s, float)
    n_runs, n_t = np.shape(z_aer)[:2]
    z = np.ascontiguousarray(np.swapaxes(np.asarray(z_aer, float), 0, 1))  # time-major
    X, P_out, Y, S_out, NIS, ACC = _alloc(n_runs, n_t, 9)
    x = np.array(x0, float).reshape(n_runs, 3, 3)
    P0 = np.asarray(P0, float).reshape(n_runs, 9, 9)
    P = kalman.symmetrise(
        np.stack([P0[:, 3 * c : 3 * c + 3, 3 * c : 3 * c + 3] for c in range(3)], 1)
    )
    Rc = (np.asarray(sigmas, float) ** 2).reshape(3, 1, 1)
    H = np.array([[1.0, 0.0, 0.0]])
    q = np.asarray(q_channel, float).reshape(3, 1)

    P_out[:] = 0.0  # block diagonal: the channels are uncoupled
    S_out[:] = 0.0
    S_out[0] = np.nan
    diag = np.arange(3)

    def store(k, x, P):
        X[k] = x.reshape(n_runs, 9)
        for c in range(3):
            P_out[k, :, 3 * c : 3 * c + 3, 3 * c : 3 * c + 3] = P[:, c]

    store(0, x, P)
    dt = np.diff(t)
    FQ_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    for k in range(1, n_t):
        d = float(dt[k - 1])
        FQ = FQ_cache.get(d)
        if FQ is None:
            FQ = FQ_cache[d] = (kalman.ca_transition(d, 1), kalman.ca_process_noise(d, q))
        x, P = kalman.predict(x, P, *FQ)
        y = z[k] - x[..., 0]
        y[:, 1] = wrap_pi(y[:, 1])
        u = kalman.joseph_update(x, P, None, Rc, H, None, y=y[..., None])
        nis_k = u.nis.sum(axis=-1)
        ok = nis_k <= gate if gate is not None else np.ones(n_runs, bool)
        x = np.where(ok[:, None, None], u.x, x)
        P = np.where(ok[:, None, None, None], u.P, P)
        store(k, x, P)
        Y[k] = y
        S_out[k][:, diag, diag] = u.S[..., 0, 0]
        NIS[k], ACC[k] = nis_k, ok
    return _pass("lkf_polar", "polar", POLAR_STATE_NAMES, t, X, P_out, Y, S_out, NIS, ACC)


def _aer_second_derivative(pos, vel, acc, h=0.5):
    """(R̈, Äz, Ël) at a state by a central difference of the analytic rates over ±h seconds
    along p + v t + a t²/2 (error O(h²) · fourth derivative)."""
    rp = aer_from_enu(pos + vel * h + 0.5 * acc * h * h, vel + acc * h)
    rm = aer_from_enu(pos - vel * h + 0.5 * acc * h * h, vel - acc * h)
    # aer_from_enu returns (az, el, rng, az_rate, el_rate, rng_rate)
    plus = np.stack([rp[5], rp[3], rp[4]], -1)
    minus = np.stack([rm[5], rm[3], rm[4]], -1)
    return (plus - minus) / (2.0 * h)


def init_polar(z_aer0, sigmas, pos_enu_src, v_enu, a_enu, sigma_v_m_s=10.0, sigma_a_m_s2=0.02):
    """Initial polar-channel states [value, rate, accel] (R, 9) and covariances (R, 9, 9).

    Values from the first measurement (variance σ_c²). Rates and accelerations of the channels
    from the source state (pos_enu_src, v_enu, a_enu) mapped through the analytic rates of
    ``frames.aer_from_enu`` (accelerations by :func:`_aer_second_derivative`); their variances
    from the source's σ_v, σ_a per ENU axis mapped to first order by Jacobians (by forward
    differences), channel by channel (the decoupled filters keep no cross-channel terms).
    """
    z0 = np.atleast_2d(np.asarray(z_aer0, float))
    n_runs = z0.shape[0]
    p = np.broadcast_to(np.asarray(pos_enu_src, float), (n_runs, 3))
    v = np.broadcast_to(np.asarray(v_enu, float), (n_runs, 3))
    a = np.broadcast_to(np.asarray(a_enu, float), (n_runs, 3))

    def rates(vv):
        o = aer_from_enu(p, vv)
        return np.stack([o[5], o[3], o[4]], -1)

    r1 = rates(v)
    r2 = _aer_second_derivative(p, v, a)
    var_r1 = np.zeros((n_runs, 3))
    var_r2 = np.zeros((n_runs, 3))
    dv, da = 1e-3, 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1.0
        var_r1 += ((rates(v + dv * e) - r1) / dv * sigma_v_m_s) ** 2
        var_r2 += ((_aer_second_derivative(p, v + dv * e, a) - r2) / dv * sigma_v_m_s) ** 2
        var_r2 += ((_aer_second_derivative(p, v, a + da * e) - r2) / da * sigma_a_m_s2) ** 2
    x0 = np.stack([z0, r1, r2], -1).reshape(n_runs, 9)  # channel-major
    var0 = np.broadcast_to(np.asarray(sigmas, float) ** 2, (n_runs, 3))
    diag = np.stack([var0, var_r1, var_r2], -1).reshape(n_runs, 9)
    P0 = np.zeros((n_runs, 9, 9))
    P0[:, np.arange(9), np.arange(9)] = diag
    return x0, P0


def enu_from_polar(x_polar, P_polar):
    """ENU position (..., 3) and its covariance (..., 3, 3) from polar-filter states, by the
    first-order map ρ = enu(R, Az, El), Σ = J P_{RAzEl} Jᵀ (J = ∂ρ/∂(R, Az, El))."""
    x = np.asarray(x_polar, float)
    idx = np.array([0, 3, 6])
    v = x[..., idx]
    P = np.asarray(P_polar, float)[..., idx[:, None], idx[None, :]]
    j = jacobian_enu_wrt_aer(v[..., 0], v[..., 1], v[..., 2])
    return enu_from_aer(v[..., 0], v[..., 1], v[..., 2]), j @ P @ np.swapaxes(j, -1, -2)


# --- ekf -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Thrust:
    """A nominal finite burn for the EKF's dynamics: thrust ``thrust_n`` along the inertial
    velocity from ``t_ignition_s`` to ``t_cutoff_s``, mass m(t) = mass_kg − ṁ (t − t_ign),
    ṁ = F / (Isp g0) (g0 = 9.80665 m/s², the standard gravity of the Isp definition)."""

    t_ignition_s: float
    t_cutoff_s: float
    thrust_n: float
    isp_s: float
    mass_kg: float
    q_accel_m2_s3: float = 0.0

    def during(self, t0: float, h: float):
        """(tb0, tb1, t_end) of the burning part of the step [t0, t0 + h], or None."""
        tb0, tb1 = max(t0, self.t_ignition_s), min(t0 + h, self.t_cutoff_s)
        return (tb0, tb1, t0 + h) if tb1 > tb0 else None

    def effect(self, v, tb0: float, tb1: float, t_end: float):
        """Burn time in the step, the lever t_end − t_mid, the acceleration (..., 3) along v and
        its Jacobian ∂a/∂v (..., 3, 3)."""
        dt_b = tb1 - tb0
        t_mid = 0.5 * (tb0 + tb1)
        mdot = self.thrust_n / (self.isp_s * 9.80665)
        a_mag = self.thrust_n / (self.mass_kg - mdot * (t_mid - self.t_ignition_s))
        vn = np.linalg.norm(v, axis=-1, keepdims=True)
        u = v / vn
        a_v = (a_mag / vn)[..., None] * (np.eye(3) - u[..., :, None] * u[..., None, :])
        return dt_b, t_end - t_mid, a_mag * u, a_v


@dataclass(frozen=True)
class TrackingGeometry:
    """Where the radar is and how the Earth turns: the EKF's h(x) and its Jacobian.

    r_station_ecef_m (3,) or (N, 3) (a ship: per measurement time), lat_rad/lon_rad scalars or
    (N,) (the ENU frame's geodetic origin), θ(t) = theta0_rad + omega_rad_s·t (frames.py).
    """

    r_station_ecef_m: np.ndarray
    lat_rad: np.ndarray | float
    lon_rad: np.ndarray | float
    theta0_rad: float
    omega_rad_s: float = WGS84.omega_rad_s

    def enu_from_eci(self, t_s):
        """A(t) = M_enu←ecef · R3(θ(t)) (N, 3, 3) and the station's ENU offset
        b(t) = M r_station (N, 3), so that ρ_enu = A r_eci − b."""
        t = np.atleast_1d(np.asarray(t_s, float))
        m = enu_from_ecef_matrix(self.lat_rad, self.lon_rad)
        m = np.broadcast_to(m, (len(t), 3, 3))
        a = m @ rot3(self.theta0_rad + self.omega_rad_s * t)
        rs = np.broadcast_to(np.asarray(self.r_station_ecef_m, float), (len(t), 3))
        return a, np.einsum("nij,nj->ni", m, rs)


def gravity_gradient(r, mu=WGS84.mu_m3_s2, j2=WGS84.j2, re_m=WGS84.a_m) -> np.ndarray:
    """G = ∂a/∂r (..., 3, 3) of two-body + J2 gravity (the variational equations' Jacobian,
    Montenbruck & Gill §7.2.1).

    Two-body: G = -μ/r³ I + 3μ/r⁵ r rᵀ.
    J2 (Vallado Eq. 8-30): a_i = k s x_i c_i, k = -3/2 J2 μ Re², s = r⁻⁵, w = z²/r²,
    c = (1-5w, 1-5w, 3-5w):
      ∂a_i/∂x_j = k [-5 r⁻⁷ x_j x_i c_i + s δ_ij c_i + s x_i ∂c/∂x_j],
      ∂c/∂x_j = -5 (2 z δ_jz / r² - 2 z² x_j / r⁴).
    """
    r = np.asarray(r, float)
    if r.size == 3:
        return _gravity_gradient_one(r, mu, j2, re_m)
    r2 = np.einsum("...i,...i->...", r, r)
    inv_r3 = 1.0 / (r2 * np.sqrt(r2))
    # collected form: G = α r rᵀ + β I + (J2 terms along e_z)
    alpha = 3.0 * mu * inv_r3 / r2
    beta = -mu * inv_r3
    if j2:
        # with r∘c = (1-5w) r + 2z e_z and ∂w = -2w r/r² + 2z e_z/r², the J2 part is
        # k s [(35w - 5)/r² r rᵀ + (1-5w) I + 2 e_z e_zᵀ - 10z/r² (e_z rᵀ + r e_zᵀ)]
        ks = -1.5 * j2 * mu * re_m * re_m * inv_r3 / r2
        z = r[..., 2]
        w = z * z / r2
        alpha = alpha + ks * (35.0 * w - 5.0) / r2
        beta = beta + ks * (1.0 - 5.0 * w)
    G = alpha[..., None, None] * (r[..., :, None] * r[..., None, :])
    d = np.arange(3)
    G[..., d, d] += beta[..., None]
    if j2:
        g = (10.0 * ks * z / r2)[..., None] * r
        G[..., 2, :] -= g
        G[..., :, 2] -= g
        G[..., 2, 2] += 2.0 * ks
    return G


def _gravity_gradient_one(r: np.ndarray, mu: float, j2: float, re_m: float) -> np.ndarray:
    """:func:`gravity_gradient` of one position, on plain floats (the same operations; numpy's
    per-call overhead would cost ~10× the arithmetic on one 3×3)."""
    x, y, z = r.reshape(3).tolist()
    r2 = x * x + y * y + z * z
    inv_r3 = 1.0 / (r2 * math.sqrt(r2))
    alpha = 3.0 * mu * inv_r3 / r2
    beta = -mu * inv_r3
    gx = gy = gz = 0.0
    ks = 0.0
    if j2:
        ks = -1.5 * j2 * mu * re_m * re_m * inv_r3 / r2
        w = z * z / r2
        alpha = alpha + ks * (35.0 * w - 5.0) / r2
        beta = beta + ks * (1.0 - 5.0 * w)
        c = 10.0 * ks * z / r2
        gx, gy, gz = c * x, c * y, c * z
    axx, axy, axz = alpha * (x * x) + beta, alpha * (x * y), alpha * (x * z) - gx
    ayy, ayz = alpha * (y * y) + beta, alpha * (y * z) - gy
    azz = alpha * (z * z) + beta - gz - gz + 2.0 * ks
    g = np.array([axx, axy, axz, axy, ayy, ayz, axz, ayz, azz])
    return g.reshape(*r.shape, 3)


def taylor4_step(r, v, h, mu, k):
    """One 4th-order Taylor (f-and-g) step of length h for states (..., 3): the paper's TRAJEX
    step (§4.1, with J2 when k = -3/2 J2 μ Re² ≠ 0), the same code as
    :func:`ops_replay.core.extrapolation.trajex` uses:

        r₁ = r + v h + r⁽²⁾h²/2 + r⁽³⁾h³/6 + r⁽⁴⁾h⁴/24,  v₁ = v + r⁽²⁾h + r⁽³⁾h²/2 + r⁽⁴⁾h³/6.
    """
    return taylor_step(r, v, h, mu, k)


_PHI_BASE: dict[float, np.ndarray] = {}


def ekf_transition(r, h, mu, j2, re_m) -> np.ndarray:
    """Φ(h) ≈ I + F h + F² h²/2 for F = [[0, I], [G(r), 0]] (F² = diag(G, G)):

        Φ = [[I + G h²/2, I h], [G h, I + G h²/2]].

    The first omitted term F³h³/6 = [[0, G], [G², 0]] h³/6 is |G| h³/6 ≈ 2.5e-6 s⁻² ·
    1e-3 s³ / 6 ≈ 4e-10 s at h = 0.1 s against the h = 0.1 s it corrects (4e-9 relative), and
    G's change over a step (|Ġ| h ≈ 1e-5 relative) enters at the same order: Φ is exact to far
    below what the covariance can resolve. Φ maps covariance only; the state itself is moved by
    :func:`taylor4_step`.
    """
    G = gravity_gradient(r, mu, j2, re_m)
    if G.size == 9:  # one state: the same entries, from a cached [[I, hI], [0, I]]
        base = _PHI_BASE.get(h)
        if base is None:
            base = _PHI_BASE[h] = np.block(
                [[np.eye(3), h * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]]
            )
        g3 = G.reshape(3, 3)
        d = (0.5 * h * h) * g3
        phi = base.copy()
        phi[:3, :3] += d
        phi[3:, 3:] += d
        phi[3:, :3] = h * g3
        return phi.reshape(*G.shape[:-2], 6, 6)
    phi = np.zeros((*G.shape[:-2], 6, 6))
    diag = 0.5 * h * h * G
    d = np.arange(3)
    diag[..., d, d] += 1.0
    phi[..., :3, :3] = diag
    phi[..., 3:, 3:] = diag
    phi[..., 3:, :3] = h * G
    phi[..., d, d + 3] = h
    return phi


def white_accel_q(h, q_accel) -> np.ndarray:
    """Discrete Q of continuous white acceleration noise of PSD q (m²/s³) per axis over h
    [BLK §6.2.2, continuous white-noise acceleration]: [[h³/3 I, h²/2 I], [h²/2 I, h I]] q."""
    i3 = np.eye(3)
    return q_accel * np.block([[h**3 / 3.0 * i3, h * h / 2.0 * i3], [h * h / 2.0 * i3, h * i3]])


def h_aer_eci(r_eci, A, b):
    """h(x) = (R, Az, El) of ρ = A r_eci − b, and H_r = ∂h/∂r = (∂aer/∂enu) A, both batched."""
    enu = np.einsum("...ij,...j->...i", A, r_eci) - b
    return aer_measurement_from_enu(enu), jacobian_aer_wrt_enu(enu) @ A


def run_ekf(
    t_s,
    z_aer,
    sigmas,
    geometry: TrackingGeometry,
    x0_eci,
    P0_eci,
    q_accel_m2_s3: float,
    gate=None,
    mu=WGS84.mu_m3_s2,
    j2=WGS84.j2,
    re_m=WGS84.a_m,
    max_step_s: float = 0.1,
    thrust: Thrust | None = None,
) -> FilterPass:
    """Extended Kalman filter in ECI, state [r, v] (m, m/s), batched over runs [BLK §10.3].

    With ``thrust`` (issue #6: PS4) the EKF *models* the nominal thrust — F/m(t) along the
    estimated inertial velocity between ignition and the nominal cut-off, m(t) = m0 − ṁ t —
    in the state prediction and in Φ (∂a/∂v = (F/m)(I − v̂v̂ᵀ)/|v|), and adds the white
    acceleration noise ``thrust.q_accel_m2_s3`` while burning for what the nominal profile
    misses (thrust and mass flow dispersions).

    Prediction over each interval, in substeps of ≤ ``max_step_s``:
      x⁻ = one :func:`taylor4_step` (two-body + J2; error < 1e-5 m over the whole coast at
           0.1 s steps),
      P⁻ = Φ P Φᵀ + Q, Φ = :func:`ekf_transition` at the substep's start, Q =
           :func:`white_accel_q` with PSD ``q_accel_m2_s3`` (what the model leaves out: drag
           and higher harmonics).
    Update with the radar's (R, Az, El) directly:
      h(x) = aer(M_enu←ecef (R3(θ₀ + ωt) r − r_station)),  H = [∂aer/∂enu · M · R3, 0],
      y = z − h(x⁻) with the azimuth component wrapped to [−π, π), R = diag(σ²), Joseph form
      (:func:`kalman.joseph_update`), χ²(3) gate.

    Choosing ``q_accel_m2_s3`` (recommended 1e-7 m²/s³ for the PSLV-C25 coast): the model
    omits drag, ≈ 1.6e-5 m/s² and nearly constant at the coast's 200 km (computed from
    dynamics.acceleration along the pass); the Taylor step's own error is < 1e-5 m. A constant
    bias a over a pass of T ≈ 360 s leaves a velocity error a·T ≈ 6e-3 m/s; white noise of PSD
    q gives a velocity σ of √(q T), equal for q = a² T ≈ 1e-7. On the SHIP_FIJI pass
    (30 runs) q = 1e-7 gives position NEES ≈ 2.8 and full-state NEES ≈ 5.4 (χ²(6): 6); 1e-8
    gives ≈ 2.7 / 6.0, 1e-6 ≈ 2.6 / 4.5: the position figures are insensitive to q here.
    ``geometry`` holds the station (fixed, or per measurement time for a ship) and θ(t).
    """
    Rm = np.diag(np.asarray(sigmas, float) ** 2)
    A_all, b_all = geometry.enu_from_eci(t_s)
    k_j2 = -1.5 * j2 * mu * re_m * re_m
    Q_cache: dict[float, np.ndarray] = {}

    clock = [float(np.asarray(t_s, float)[0])]

    def propagate(x, P, d):
        n_sub = max(1, math.ceil(d / max_step_s - 1e-9))
        hstep = d / n_sub
        Q = Q_cache.get(hstep)
        if Q is None:
            Q = Q_cache[hstep] = white_accel_q(hstep, q_accel_m2_s3)
        r, v = x[:, :3], x[:, 3:]
        for _ in range(n_sub):
            t0 = clock[0]
            Phi = ekf_transition(r, hstep, mu, j2, re_m)
            burn = thrust.during(t0, hstep) if thrust is not None else None
            if burn is not None:
                Phi = Phi.copy()
                dt_b, lever, accel, a_v = thrust.effect(v, *burn)
                Phi[..., 3:, 3:] += a_v * dt_b
                Phi[..., :3, 3:] += a_v * dt_b * lever
            P = Phi @ P @ np.swapaxes(Phi, -1, -2) + Q
            r, v = taylor4_step(r, v, hstep, mu, k_j2)
            if burn is not None:
                # constant thrust acceleration over the burning part [tb0, tb1] of the step:
                # Δv = a Δt_b, Δr = a Δt_b (t_end − t_mid) (exact for constant a)
                r = r + accel * dt_b * lever
                v = v + accel * dt_b
                P = P + white_accel_q(dt_b, thrust.q_accel_m2_s3)
            clock[0] = t0 + hstep
        return np.concatenate([r, v], -1), P

    H_buf = np.zeros((np.shape(z_aer)[0], 3, 6))  # [∂h/∂r, 0]: h does not depend on v

    def measure(x, k):
        hx, H_buf[:, :, :3] = h_aer_eci(x[:, :3], A_all[k], b_all[k])
        return hx, H_buf

    return run_extended(
        "ekf",
        "eci",
        ECI_STATE_NAMES,
        t_s,
        z_aer,
        Rm,
        x0_eci,
        P0_eci,
        propagate,
        measure,
        gate,
        wrap_index=1,
    )


def run_extended(
    name, frame, state_names, t_s, z, R, x0, P0, propagate, measure, gate=None, wrap_index=None
) -> FilterPass:
    """The extended-KF loop [BLK §10.3; Gelb §6.1], batched over runs:

    x⁻, P⁻ = propagate(x, P, dt)          time update (state by the nonlinear model, P by Φ)
    h, H   = measure(x⁻, k)               predicted measurement and its Jacobian at x⁻
    y      = z_k − h (component ``wrap_index`` wrapped to [−π, π): an angle)
    x⁺, P⁺ = Joseph update with y, H, R    (:func:`kalman.joseph_update`), χ² gate.

    With a linear ``propagate`` (x ← Φx, P ← ΦPΦᵀ + Q) and a linear ``measure`` (Hx, H) it
    is the linear KF, which tests check against filterpy's ``KalmanFilter``.
    x0 (R, n), P0 (R, n, n), z (R, N, m), R (m, m) or (R, m, m).
    """
    t = np.asarray(t_s, float)
    n_runs, n_t, m = np.shape(z)
    z = np.ascontiguousarray(np.swapaxes(np.asarray(z, float), 0, 1))  # time-major
    x = np.array(x0, float).reshape(n_runs, -1)
    n = x.shape[-1]
    X, P_out, Y, S_out, NIS, ACC = _alloc(n_runs, n_t, n, m)
    P = kalman.symmetrise(np.array(P0, float).reshape(n_runs, n, n))
    X[0], P_out[0] = x, P
    for k in range(1, n_t):
        x, P = propagate(x, P, float(t[k] - t[k - 1]))
        P = kalman.symmetrise(P)
        hx, H = measure(x, k)
        y = z[k] - hx
        if wrap_index is not None:
            y[:, wrap_index] = wrap_pi(y[:, wrap_index])
        u = kalman.joseph_update(x, P, None, R, H, gate, y=y)
        x, P = u.x, u.P
        X[k], P_out[k], Y[k], S_out[k], NIS[k], ACC[k] = u
    return _pass(name, frame, state_names, t, X, P_out, Y, S_out, NIS, ACC)


def init_eci(z_aer0, sigmas, t0_s, geometry: TrackingGeometry, v_eci, sigma_v_m_s=10.0):
    """Initial EKF state (R, 6) and covariance (R, 6, 6), never from the truth.

    Position from the first measurement: ρ = enu(z₀), r = A(t₀)ᵀ (ρ + b(t₀)) (A orthonormal),
    covariance Aᵀ (J R Jᵀ) A; velocity (ECI) from the source state with σ per axis.
    """
    z0 = np.atleast_2d(np.asarray(z_aer0, float))
    n_runs = z0.shape[0]
    A, b = geometry.enu_from_eci(t0_s)
    A, b = A[0], b[0]
    rho = enu_from_aer(z0[:, 0], z0[:, 1], z0[:, 2])
    r = (rho + b) @ A  # row-vector form of Aᵀ (ρ + b)
    Renu = measurement_covariance_enu(z0[:, 0], z0[:, 1], z0[:, 2], *sigmas)
    x0 = np.concatenate([r, np.broadcast_to(v_eci, (n_runs, 3))], -1)
    P0 = np.zeros((n_runs, 6, 6))
    P0[:, :3, :3] = A.T @ Renu @ A
    P0[:, 3:, 3:] = np.eye(3) * sigma_v_m_s**2
    return x0, P0


# --- error mapping ---------------------------------------------------------------------------


def _sigma_from_cov(C):
    return np.sqrt(np.diagonal(C, axis1=-2, axis2=-1))


def filtered_aer_and_sigma(fp: FilterPass, geometry: TrackingGeometry | None = None):
    """Filtered (R, Az, El) (R, N, 3) and their 1σ (R, N, 3) from a pass: the posterior mapped
    through h() at the estimate, σ from J P Jᵀ (first order). Azimuth in [0, 2π).

    - "enu" (lkf_ca): h = aer(pos), J = ∂aer/∂enu.
    - "eci" (ekf): h = aer(A r − b), J = ∂aer/∂enu · A (needs ``geometry``).
    - "polar" (lkf_polar): the channels are the state itself, σ² its diagonal.
    """
    x, P = fp.x_post, fp.P_post
    if fp.frame == "polar":
        idx = np.array([0, 3, 6])
        aer = x[..., idx].copy()
        aer[..., 1] = np.mod(aer[..., 1], 2.0 * np.pi)
        return aer, np.sqrt(P[..., idx, idx])
    if fp.frame == "enu":
        pos = x[..., :3]
        J = jacobian_aer_wrt_enu(pos)
        return aer_measurement_from_enu(pos), _sigma_from_cov(
            J @ P[..., :3, :3] @ np.swapaxes(J, -1, -2)
        )
    if fp.frame == "eci":
        if geometry is None:
            raise ValueError("the EKF's R/Az/El need the tracking geometry")
        A, b = geometry.enu_from_eci(fp.t_s)
        aer, J = h_aer_eci(x[..., :3], A, b)
        return aer, _sigma_from_cov(J @ P[..., :3, :3] @ np.swapaxes(J, -1, -2))
    raise ValueError(f"unknown frame {fp.frame!r}")


def enu_from_eci_state(x_eci, P_eci, t_s, geometry: TrackingGeometry):
    """ECI states [r, v] (..., N, 6) and covariances (..., N, 6, 6) → the radar's ENU frame
    with Earth-relative velocity, the frame of lkf_ca (for errors in one frame):

        ρ = A r − b,   v_enu = M (R3 v − ω × R3 r) = A v − M [ω×] R3 r,   A = M R3(θ(t)),

    (frames.ecef_from_eci_state), a linear map T = [[A, 0], [−M[ω×]R3, A]], so P_enu =
    T P Tᵀ exactly. The station is taken as fixed over the pass (a ship's own ≲ 15 m/s
    velocity is not removed here).
    """
    t = np.atleast_1d(np.asarray(t_s, float))
    A, b = geometry.enu_from_eci(t)
    m = enu_from_ecef_matrix(geometry.lat_rad, geometry.lon_rad)
    w = geometry.omega_rad_s
    wx = np.array([[0.0, -w, 0.0], [w, 0.0, 0.0], [0.0, 0.0, 0.0]])
    C = -np.broadcast_to(m, A.shape) @ wx @ rot3(geometry.theta0_rad + w * t)
    T = np.zeros((len(t), 6, 6))
    T[:, :3, :3] = A
    T[:, 3:, 3:] = A
    T[:, 3:, :3] = C
    x = np.einsum("nij,...nj->...ni", T, np.asarray(x_eci, float))
    x[..., :3] -= b
    P = T @ np.asarray(P_eci, float) @ np.swapaxes(T, -1, -2)
    return x, kalman.symmetrise(P)


def los_cross_errors(err_pos, los_vec):
    """Split position errors (..., 3) into the component along the unit line of sight of
    ``los_vec`` (..., 3) (same frame) and the norm across it: (along (...), across (...))."""
    u = np.asarray(los_vec, float)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    along = np.einsum("...i,...i->...", err_pos, u)
    across = np.linalg.norm(err_pos - along[..., None] * u, axis=-1)
    return along, across

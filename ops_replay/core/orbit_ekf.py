"""The orbit-tracking EKF: orbit, empirical acceleration and per-station biases estimated from
two-way ranges and az/el pairs of several stations (Joseph-form update of :mod:`.kalman`).

State (n = 12 + 3 S for S stations):

    x = (r, v, a_e, j_e,  b_ρ,1, b_az,1, b_el,1, …, b_ρ,S, b_az,S, b_el,S)

r, v in EME2000 (m, m/s), a_e the empirical acceleration (m/s²) and j_e its drift (m/s³,
:mod:`.orbit_dynamics`),
b the station biases (m, rad, rad), constants (no process noise: a bias of an instrument does
not wander over a day). The measurement model is :mod:`.orbit_measurements`; a range is
ρ + b_ρ,s + b_onboard, an az/el pair (az + b_az,s, el + τ₀ + b_el,s).

**Time update**, over sub-steps of at most ``max_step_s`` (so that a perigee between two
measurements is sampled): x⁻ from the numerical integration, P⁻ = Φ P Φᵀ + Q, Φ the
integrated transition matrix, biases carried unchanged.

**Process noise, derived** (not tuned): the accelerations the model leaves out, treated as a
random acceleration of standard deviation σ_u per axis and correlation time τ_u = r/|v| (the
time over which the geometry the force depends on turns by a radian), whose white-noise
equivalent has the spectral density q = 2 σ_u² τ_u (the low-frequency PSD of a first-order
Gauss–Markov process; Tapley, Schutz & Born §4.9). σ_u² is the sum of the squares of:

- the gravity field beyond J2 up to ``kaula_degree`` (Orekit: 20), Kaula's rule
  (Kaula 1966, *Theory of Satellite Geodesy*, Eq. 5.12; normalised coefficients ≈ 1e-5/n²):
  a_n ≈ (n + 1) (μ/r²) (R/r)ⁿ √(2n+1) · 1e-5/n², summed in quadrature over the degrees
  the dynamics do not carry: n = 3…N without the field, n = d + 1…N with it to degree d (with
  the default EGM2008 20×20 and N = 20, none);
- solar radiation pressure, P_⊙ C_R A/m with P_⊙ = 4.56e-6 N/m² (M&G Eq. 3.75);
- drag, ½ ρ(h) v² C_D A/m with ρ of :mod:`.atmosphere` (Vallado Table 8-4);

split equally over the three axes (σ_axis² = σ_u²/3), evaluated at the start of each
sub-step. The discrete Q of one sub-step h for (r, v) per axis is that of white acceleration
noise of density q (Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking
and Navigation*, 2001, Eq. 6.2.2-12): Q = q [[h³/3, h²/2], [h²/2, h]]. The empirical
acceleration and its drift are deterministic states (no process noise: what they absorb is
the constant and linear part of the leak, as Orekit's polynomial model).

**Divergence**: ``diverge_nis`` × the 99.9 % χ² point exceeded by ``diverge_count`` consecutive
measurements is a diverging filter: :class:`FilterDiverged` names where.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .atmosphere import density_kg_m3
from .constants import WGS84
from .kalman import chi2_gate, joseph_update
from .orbit_dynamics import N_ORBIT, acceleration, propagate
from .orbit_measurements import Frames, MeasurementTerms, Station, predict_azel, predict_range

__all__ = [
    "FilterDiverged",
    "FilterResult",
    "FilterSetup",
    "Observations",
    "process_noise_psd",
    "run_filter",
    "white_acceleration_q",
]

RANGE, AZEL = 0, 1
P_SUN_N_M2 = 4.56e-6  # solar radiation pressure at 1 au (M&G Eq. 3.75)


class FilterDiverged(RuntimeError):
    """The filter's NIS stayed far outside its bounds (bad input or a broken model)."""


@dataclass(frozen=True)
class Observations:
    """Measurements in time order: reception time (UTC ns), station index, kind (RANGE/AZEL),
    values (range in column 0; az, el in columns 0, 1; SI)."""

    t_ns: np.ndarray
    station: np.ndarray
    kind: np.ndarray
    z: np.ndarray


@dataclass(frozen=True)
class FilterSetup:
    epoch_ns: int  # the epoch of x0 (UTC)
    x0: np.ndarray  # full state (n)
    p0: np.ndarray  # full covariance (n × n)
    stations: tuple[Station, ...]
    sigma_range_m: np.ndarray  # per station
    sigma_az_rad: np.ndarray
    sigma_el_rad: np.ndarray
    onboard_bias_m: float
    forces: object  # OrbitForces
    terms: MeasurementTerms
    frames: Frames
    area_m2: float
    mass_kg: float
    cr: float
    cd: float
    kaula_degree: int
    max_step_s: float = 300.0
    diverge_nis: float = 10.0
    diverge_count: int = 20


@dataclass(frozen=True)
class FilterResult:
    """Per measurement k (rows in time order) and the final estimate."""

    prefit: np.ndarray  # (N, 2) z − h(x⁻) (column 1 NaN for a range)
    postfit: np.ndarray  # (N, 2) z − h(x⁺)
    prefit_sigma: np.ndarray  # (N, 2) √diag S
    postfit_sigma: np.ndarray  # (N, 2) √diag(H P⁺ Hᵀ)
    # (N, 2) σ of the post-update residual z − h(x⁺) ≈ (I − H K) ν = R S⁻¹ ν: √diag(R S⁻¹ R)
    # (= √diag(R − H P⁺ Hᵀ) for the optimal gain)
    postfit_residual_sigma: np.ndarray
    nis: np.ndarray  # (N,)
    dof: np.ndarray  # (N,) 1 or 2
    elevation_rad: np.ndarray  # (N,) geometric elevation
    x: np.ndarray  # (N, n) posterior state
    sigma: np.ndarray  # (N, n) posterior √diag P
    x_final: np.ndarray
    p_final: np.ndarray
    t_final_ns: int


def process_noise_psd(r: np.ndarray, v: np.ndarray, s: FilterSetup) -> float:
    """q (m²/s³ per axis) of the accelerations the model leaves out (module docstring)."""
    f = s.forces
    rn = float(np.linalg.norm(r))
    vn = float(np.linalg.norm(v))
    g = f.mu_m3_s2 / rn**2
    var = 0.0
    first = 3 if f.field is None else f.field.degree + 1
    for n in range(first, s.kaula_degree + 1):
        var += ((n + 1) * g * (f.re_m / rn) ** n * math.sqrt(2 * n + 1) * 1e-5 / n**2) ** 2
    var += (P_SUN_N_M2 * s.cr * s.area_m2 / s.mass_kg) ** 2
    h = rn - WGS84.a_m
    var += (0.5 * density_kg_m3(h) * vn * vn * s.cd * s.area_m2 / s.mass_kg) ** 2
    tau_u = rn / vn
    return 2.0 * (var / 3.0) * tau_u


def white_acceleration_q(h: float, q: float) -> np.ndarray:
    """Q (12×12 orbit block) of white acceleration noise of density q over h seconds:
    q [[h³/3, h²/2], [h²/2, h]] per axis on (r, v) (module docstring)."""
    out = np.zeros((N_ORBIT, N_ORBIT))
    i3 = np.eye(3)
    out[0:3, 0:3] = q * h**3 / 3.0 * i3
    out[0:3, 3:6] = out[3:6, 0:3] = q * h**2 / 2.0 * i3
    out[3:6, 3:6] = q * h * i3
    return out


def _predict(x, k_station, kind, t_ns, s: FilterSetup):
    """h(x) and H (m × n) for one measurement."""
    n = x.size
    r, v = x[0:3], x[3:6]
    acc, _ = acceleration((t_ns - s.epoch_ns) * 1e-9, r, s.forces, gradient=False)
    st = s.stations[k_station]
    b0 = N_ORBIT + 3 * k_station
    if kind == RANGE:
        p = predict_range(r, v, acc, t_ns, st, s.frames, s.terms)
        hx = p.value + x[b0] + s.onboard_bias_m
        big_h = np.zeros((1, n))
        big_h[0, 0:3] = p.d_r[0]
        big_h[0, b0] = 1.0
    else:
        p = predict_azel(r, v, acc, t_ns, st, s.frames, s.terms)
        hx = p.value + x[b0 + 1 : b0 + 3]
        big_h = np.zeros((2, n))
        big_h[:, 0:3] = p.d_r
        big_h[0, b0 + 1] = 1.0
        big_h[1, b0 + 2] = 1.0
    return hx, big_h, p.el_rad


def _residual(z, hx, kind):
    y = z - hx
    if kind == AZEL:
        y[0] = (y[0] + math.pi) % (2.0 * math.pi) - math.pi
    return y


def run_filter(obs: Observations, s: FilterSetup) -> FilterResult:
    """Process every measurement once, in time order (no rejection: all are used)."""
    n_meas = obs.t_ns.size
    n = s.x0.size
    x = s.x0.astype(np.float64).copy()
    p = s.p0.astype(np.float64).copy()
    t_prev = s.epoch_ns
    pre = np.full((n_meas, 2), np.nan)
    post = np.full((n_meas, 2), np.nan)
    pre_s = np.full((n_meas, 2), np.nan)
    post_s = np.full((n_meas, 2), np.nan)
    post_res_s = np.full((n_meas, 2), np.nan)
    nis = np.empty(n_meas)
    dof = np.empty(n_meas, dtype=np.int64)
    elev = np.empty(n_meas)
    xs = np.empty((n_meas, n))
    sig = np.empty((n_meas, n))
    gates = {1: chi2_gate(1), 2: chi2_gate(2)}
    run = 0
    for k in range(n_meas):
        t_k = int(obs.t_ns[k])
        # time update in sub-steps
        t0 = (t_prev - s.epoch_ns) * 1e-9
        t1 = (t_k - s.epoch_ns) * 1e-9
        steps = max(1, math.ceil(abs(t1 - t0) / s.max_step_s))
        for j in range(steps):
            ta = t0 + (t1 - t0) * j / steps
            tb = t0 + (t1 - t0) * (j + 1) / steps
            x_orb, phi = propagate(x[:N_ORBIT], ta, tb, s.forces)
            f_full = np.eye(n)
            f_full[:N_ORBIT, :N_ORBIT] = phi
            q = np.zeros((n, n))
            q[:N_ORBIT, :N_ORBIT] = white_acceleration_q(
                abs(tb - ta), process_noise_psd(x[0:3], x[3:6], s)
            )
            x = x.copy()
            x[:N_ORBIT] = x_orb
            p = f_full @ p @ f_full.T + q
            p = 0.5 * (p + p.T)
        t_prev = t_k
        kind = int(obs.kind[k])
        ks = int(obs.station[k])
        m = 1 if kind == RANGE else 2
        z = obs.z[k, :m]
        r_diag = (
            [s.sigma_range_m[ks] ** 2]
            if kind == RANGE
            else [s.sigma_az_rad[ks] ** 2, s.sigma_el_rad[ks] ** 2]
        )
        hx, big_h, el = _predict(x, ks, kind, t_k, s)
        y = _residual(z, hx, kind)
        big_r = np.diag(r_diag)
        up = joseph_update(x, p, z, big_r, big_h, y=y)
        x, p = up.x, up.P
        hx2, big_h2, _ = _predict(x, ks, kind, t_k, s)
        pre[k, :m] = y
        pre_s[k, :m] = np.sqrt(np.diag(up.S))
        post[k, :m] = _residual(z, hx2, kind)
        post_s[k, :m] = np.sqrt(np.maximum(np.diag(big_h2 @ p @ big_h2.T), 0.0))
        post_res_s[k, :m] = np.sqrt(np.diag(big_r @ np.linalg.solve(up.S, big_r)))
        nis[k] = float(up.nis)
        dof[k] = m
        elev[k] = el
        xs[k] = x
        sig[k] = np.sqrt(np.maximum(np.diag(p), 0.0))
        run = run + 1 if nis[k] > s.diverge_nis * gates[m] else 0
        if run >= s.diverge_count:
            first = k - run + 1
            raise FilterDiverged(
                f"the filter diverged: NIS above {s.diverge_nis:g} × its 99.9 % χ² point for "
                f"{run} consecutive measurements (measurements {first}–{k}, station "
                f"{s.stations[ks].name})"
            )
    return FilterResult(pre, post, pre_s, post_s, post_res_s, nis, dof, elev, xs, sig, x, p, t_prev)

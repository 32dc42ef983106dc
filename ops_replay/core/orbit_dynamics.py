"""Orbit dynamics of the orbit-tracking study in EME2000, with the state transition matrix.

State x = (r, v, a_e, j_e): position and velocity (EME2000, m, m/s), an empirical acceleration
a_e (EME2000, m/s²) and its drift j_e = ȧ_e (m/s³, constant) — Orekit's "leak" accelerations
along X, Y, Z (``PolynomialAccelerationModel`` of degree 1 in inertial directions, as its W3B
input file states). With ``empirical_degree = 0`` the drift is held at zero (a constant
empirical acceleration).

    r̈ = −μ r/r³ + a_J2 + a_field + a_⊙ + a_☾ + a_e,     ȧ_e = j_e,     j̇_e = 0

- two-body: Vallado 4th ed. Eq. 1-14;
- J2 about the celestial intermediate pole p (the z axis of the true equator of date, P N e_z
  at mid-arc, :mod:`.precession`) — not about EME2000's z, which precession has moved by
  ≈ 2.6e-3 rad by 2010 (3.7e-5 m/s² at a 210 km perigee): with s = p·r,
  a_J2 = −(3/2) J2 μ R²/r⁵ [(1 − 5 s²/r²) r + 2 s p] (Vallado Eq. 8-30 in vector form);
- the rest of the gravity field, EGM2008 (or EGM96) to degree and order ``field.degree``
  (≤ 20; ≤ 12) without its C20 (:mod:`.geopotential`, Cunningham's recursions, M&G
  §3.2.4–3.2.5), evaluated in the Earth-fixed frame: r_ITRF = W R3(θ₀ + ω t) (P N)ᵀ r
  (:class:`EarthRotation`) — the GAST at the forces' epoch advanced at the Earth's sidereal rate
  (its rate changes by < 1e-12 rad/s over a day), precession–nutation and polar motion held
  at mid-arc (they move < 1e-9 rad in a day);
- Sun and Moon point masses, a = GM_b [(s_b − r)/|s_b − r|³ − s_b/|s_b|³] (Montenbruck &
  Gill Eq. 3.37, the indirect term included), s_b from :mod:`.ephemeris` (M&G §3.3.2)
  tabulated every 600 s over the arc and interpolated linearly (the Moon's position then errs
  by < 130 m, its acceleration on the satellite by < 1e-11 m/s²);
- the variational equations Φ̇ = A Φ, A = [[0, I, 0, 0], [G, 0, I, 0], [0, 0, 0, I], 0],
  G = ∂a/∂r of the two-body and J2 terms (analytic). The third-body gradients (≤ 2 GM/d³ ≈
  2e-13 s⁻², against μ/r³ ≥ 5e-9 s⁻² on this orbit) and the field's beyond J2 (≤ 4e-3 of
  J2's: |C̄nm| ≤ 2.4e-6 against C̄20's 4.8e-4, times (n + 1)(n + 2)/6) are left out of Φ only.

Integrated with scipy's DOP853 (Hairer's 8th-order Dormand–Prince), rtol 1e-11 on the state
and 1e-8 on Φ (which only maps the covariance and the corrections).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .ephemeris import GM_MOON_M3_S2, GM_SUN_M3_S2, moon_eme2000_m, sun_eme2000_m
from .frames import rot3
from .geopotential import Field, acceleration_itrf

__all__ = [
    "N_ORBIT",
    "BodyTable",
    "EarthRotation",
    "OrbitForces",
    "PropagationError",
    "acceleration",
    "body_table",
    "propagate",
]

N_ORBIT = 12  # r, v, a_e, j_e
_S_PER_CENTURY = 36525.0 * 86400.0
_TABLE_STEP_S = 600.0


class PropagationError(RuntimeError):
    """The integrator gave up (bad input reaching the numerics: reported in one line)."""


@dataclass(frozen=True)
class BodyTable:
    """Sun and Moon positions (EME2000, m) every ``step_s`` from ``t0_s`` (seconds since the
    forces' epoch), for linear interpolation."""

    t0_s: float
    step_s: float
    sun: np.ndarray = field(repr=False)  # (K, 3)
    moon: np.ndarray = field(repr=False)

    def at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        u = (t_s - self.t0_s) / self.step_s
        i = min(max(math.floor(u), 0), self.sun.shape[0] - 2)
        w = u - i
        return (
            self.sun[i] + w * (self.sun[i + 1] - self.sun[i]),
            self.moon[i] + w * (self.moon[i + 1] - self.moon[i]),
        )


def body_table(tt0_centuries: float, t_from_s: float, t_to_s: float) -> BodyTable:
    """The Sun and Moon tabulated over [t_from, t_to] (± one step)."""
    t0 = math.floor(min(t_from_s, t_to_s) / _TABLE_STEP_S - 1.0) * _TABLE_STEP_S
    k = math.ceil((max(t_from_s, t_to_s) - t0) / _TABLE_STEP_S) + 2
    ts = t0 + _TABLE_STEP_S * np.arange(k)
    tt = tt0_centuries + ts / _S_PER_CENTURY
    sun = np.array([sun_eme2000_m(float(x)) for x in tt])
    moon = np.array([moon_eme2000_m(float(x)) for x in tt])
    return BodyTable(float(t0), _TABLE_STEP_S, sun, moon)


@dataclass(frozen=True)
class EarthRotation:
    """r_ITRF = W · R3(ω t) · A · r_EME2000 with A = R3(θ₀) (P N)ᵀ: θ₀ the GAST at the forces'
    epoch (t = 0), ω its rate (rad/s), W the polar motion, P N at mid-arc."""

    a: np.ndarray = field(repr=False, compare=False)
    w: np.ndarray = field(repr=False, compare=False)
    omega_rad_s: float = 7.292115855e-5

    def itrf_from_eme(self, t_s: float) -> np.ndarray:
        return self.w @ rot3(self.omega_rad_s * t_s) @ self.a


@dataclass(frozen=True)
class OrbitForces:
    """What acts on the satellite, and what is switched off (the per-term table)."""

    mu_m3_s2: float
    re_m: float
    j2: float
    pole: tuple[float, float, float]  # the CIP in EME2000 (unit vector)
    bodies: BodyTable
    use_j2: bool = True
    use_sun: bool = True
    use_moon: bool = True
    use_empirical: bool = True
    field: Field | None = None  # beyond J2 (its C20 left out); None: J2 only
    rotation: EarthRotation | None = None  # needed with ``field``


def acceleration(t_s: float, r: np.ndarray, f: OrbitForces, gradient: bool = True):
    """Gravitational acceleration (m/s²) at r (EME2000) and, if asked, the two-body + J2
    gradient ∂a/∂r (3×3)."""
    x, y, z = float(r[0]), float(r[1]), float(r[2])
    r2 = x * x + y * y + z * z
    rn = math.sqrt(r2)
    mu = f.mu_m3_s2
    k0 = -mu / (rn * r2)
    ax, ay, az = k0 * x, k0 * y, k0 * z
    if gradient:
        rv = np.array([x, y, z])
        grad = mu * (3.0 * np.outer(rv, rv) / (r2 * r2 * rn) - np.eye(3) / (r2 * rn))
    else:
        grad = None
    if f.use_j2:
        px, py, pz = f.pole
        s = px * x + py * y + pz * z
        k = -1.5 * f.j2 * mu * f.re_m**2
        r5 = r2 * r2 * rn
        c = 1.0 - 5.0 * s * s / r2
        vx, vy, vz = c * x + 2.0 * s * px, c * y + 2.0 * s * py, c * z + 2.0 * s * pz
        ax += k * vx / r5
        ay += k * vy / r5
        az += k * vz / r5
        if gradient:
            p = np.array(f.pole)
            vec = np.array([vx, vy, vz])
            dvec = c * np.eye(3) + np.outer(rv, -10.0 * s * p / r2 + 10.0 * s * s * rv / (r2 * r2))
            dvec += 2.0 * np.outer(p, p)
            grad = grad + k * (dvec / r5 - 5.0 * np.outer(vec, rv) / (r5 * r2))
    if f.field is not None:
        m = f.rotation.itrf_from_eme(t_s)
        deg = f.field.degree_at(rn)
        ax, ay, az = np.array([ax, ay, az]) + m.T @ acceleration_itrf(
            m @ np.asarray(r), f.field, degree=deg
        )
    if f.use_sun or f.use_moon:
        sun, moon = f.bodies.at(t_s)
        for on, sb, gm in ((f.use_sun, sun, GM_SUN_M3_S2), (f.use_moon, moon, GM_MOON_M3_S2)):
            if not on:
                continue
            sx, sy, sz = float(sb[0]), float(sb[1]), float(sb[2])
            dx, dy, dz = sx - x, sy - y, sz - z
            d3 = (dx * dx + dy * dy + dz * dz) ** 1.5
            s3 = (sx * sx + sy * sy + sz * sz) ** 1.5
            ax += gm * (dx / d3 - sx / s3)
            ay += gm * (dy / d3 - sy / s3)
            az += gm * (dz / d3 - sz / s3)
    return np.array([ax, ay, az]), grad


def _rhs(t, y, f: OrbitForces, with_stm: bool):
    acc, grad = acceleration(t, y[0:3], f, gradient=with_stm)
    out = np.empty_like(y)
    out[0:3] = y[3:6]
    out[3:6] = acc + y[6:9] if f.use_empirical else acc
    out[6:9] = y[9:12] if f.use_empirical else 0.0
    out[9:12] = 0.0
    if with_stm:
        phi = y[12:].reshape(N_ORBIT, N_ORBIT)
        dphi = np.zeros_like(phi)
        dphi[0:3] = phi[3:6]
        dphi[3:6] = grad @ phi[0:3]
        if f.use_empirical:
            dphi[3:6] += phi[6:9]
            dphi[6:9] = phi[9:12]
        out[12:] = dphi.ravel()
    return out


def propagate(
    x0: np.ndarray, t0_s: float, t1_s: float, f: OrbitForces, with_stm: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """The orbit state at t1 from x0 at t0 (seconds since the forces' epoch; t1 < t0 goes
    back), and the 12×12 transition matrix Φ(t1, t0) if ``with_stm``."""
    x0 = np.asarray(x0, dtype=np.float64)
    if t1_s == t0_s:
        return x0.copy(), np.eye(N_ORBIT) if with_stm else None
    y0 = np.concatenate([x0, np.eye(N_ORBIT).ravel()]) if with_stm else x0
    atol = np.full(y0.shape, 1e-8)
    atol[0:3] = 1e-4
    atol[3:6] = 1e-7
    atol[6:12] = 1e-20
    rtol = np.full(y0.shape, 1e-8)
    rtol[:N_ORBIT] = 1e-11
    res = solve_ivp(
        _rhs, (t0_s, t1_s), y0, method="DOP853", rtol=rtol, atol=atol, args=(f, with_stm)
    )
    if not res.success or not np.all(np.isfinite(res.y[:, -1])):
        raise PropagationError(f"propagation failed: {res.message}")
    y1 = res.y[:, -1]
    if (r := float(np.linalg.norm(y1[0:3]))) < 6.0e6:
        raise PropagationError(f"the orbit enters the Earth (|r| = {r:.0f} m)")
    phi = y1[N_ORBIT:].reshape(N_ORBIT, N_ORBIT) if with_stm else None
    return y1[:N_ORBIT].copy(), phi

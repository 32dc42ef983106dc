"""Orbit dynamics of the orbit-tracking study in EME2000, with the state transition matrix.

State x = (r, v, a_e): position and velocity (EME2000, m, m/s) and an empirical acceleration
a_e (EME2000, m/s²) — Orekit's constant "leak" accelerations along X, Y, Z (its
``PolynomialAccelerationModel`` of degree 0, inertial directions) — as first-order Gauss–Markov
states, ȧ_e = −a_e/τ (Tapley, Schutz & Born, *Statistical Orbit Determination*, §4.9.1;
τ = ∞ makes it a constant).

    r̈ = −μ r/r³ + a_J2 + a_⊙ + a_☾ + a_e

- two-body: Vallado 4th ed. Eq. 1-14;
- J2 about the celestial intermediate pole p (the z axis of the true equator of date, P N e_z
  at the epoch, :mod:`.precession`) — not about EME2000's z, which precession has moved by
  ≈ 2.6e-3 rad by 2010 (3.7e-5 m/s² at a 210 km perigee): with s = p·r,
  a_J2 = −(3/2) J2 μ R²/r⁵ [(1 − 5 s²/r²) r + 2 s p] (Vallado Eq. 8-30 in vector form);
- Sun and Moon point masses, a = GM_b [(s_b − r)/|s_b − r|³ − s_b/|s_b|³] (Montenbruck &
  Gill Eq. 3.37, the indirect term included), s_b from :mod:`.ephemeris` (M&G §3.3.2);
- the variational equations Φ̇ = A Φ, A = [[0, I, 0], [G, 0, I], [0, 0, −I/τ]], G = ∂a/∂r
  (two-body, J2 and third-body gradients analytic: M&G §7.2.1, Eq. 7.24 for the point
  masses).

Integrated with scipy's DOP853 (Hairer's 8th-order Dormand–Prince) at rtol 1e-11.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .ephemeris import GM_MOON_M3_S2, GM_SUN_M3_S2, moon_eme2000_m, sun_eme2000_m

__all__ = ["N_ORBIT", "OrbitForces", "PropagationError", "acceleration", "propagate"]

N_ORBIT = 9  # r, v, a_e
_S_PER_CENTURY = 36525.0 * 86400.0


class PropagationError(RuntimeError):
    """The integrator gave up (bad input reaching the numerics: reported in one line)."""


@dataclass(frozen=True)
class OrbitForces:
    """What acts on the satellite, and what is switched off (the per-term table)."""

    mu_m3_s2: float
    re_m: float
    j2: float
    pole: tuple[float, float, float]  # the CIP in EME2000 (unit vector)
    tt0_centuries: float  # TT at t = 0, Julian centuries from J2000
    use_j2: bool = True
    use_sun: bool = True
    use_moon: bool = True
    use_empirical: bool = True
    empirical_tau_s: float = math.inf


def _third_body(r, s, gm):
    d = s - r
    dn = math.sqrt(d @ d)
    sn = math.sqrt(s @ s)
    acc = gm * (d / dn**3 - s / sn**3)
    grad = gm * (3.0 * np.outer(d, d) / dn**5 - np.eye(3) / dn**3)
    return acc, grad


def acceleration(t_s: float, r: np.ndarray, f: OrbitForces, gradient: bool = True):
    """Gravitational acceleration (m/s²) at r (EME2000) and, if asked, its gradient ∂a/∂r."""
    r2 = float(r @ r)
    rn = math.sqrt(r2)
    mu = f.mu_m3_s2
    acc = -mu * r / (rn * r2)
    grad = mu * (3.0 * np.outer(r, r) / (r2 * r2 * rn) - np.eye(3) / (r2 * rn)) if gradient else None
    if f.use_j2:
        p = np.asarray(f.pole)
        s = float(p @ r)
        k = -1.5 * f.j2 * mu * f.re_m**2
        r5 = r2 * r2 * rn
        c = 1.0 - 5.0 * s * s / r2
        vec = c * r + 2.0 * s * p
        acc = acc + k * vec / r5
        if gradient:
            dvec = c * np.eye(3) + np.outer(r, -10.0 * s * p / r2 + 10.0 * s * s * r / (r2 * r2))
            dvec += 2.0 * np.outer(p, p)
            grad = grad + k * (dvec / r5 - 5.0 * np.outer(vec, r) / (r5 * r2))
    if f.use_sun or f.use_moon:
        tt = f.tt0_centuries + t_s / _S_PER_CENTURY
        for on, body, gm in (
            (f.use_sun, sun_eme2000_m, GM_SUN_M3_S2),
            (f.use_moon, moon_eme2000_m, GM_MOON_M3_S2),
        ):
            if on:
                a_b, g_b = _third_body(r, np.array(body(tt)), gm)
                acc = acc + a_b
                if gradient:
                    grad = grad + g_b
    return acc, grad


def _rhs(t, y, f: OrbitForces, with_stm: bool):
    r, v, ae = y[0:3], y[3:6], y[6:9]
    acc, grad = acceleration(t, r, f, gradient=with_stm)
    inv_tau = 0.0 if math.isinf(f.empirical_tau_s) else 1.0 / f.empirical_tau_s
    out = np.empty_like(y)
    out[0:3] = v
    out[3:6] = acc + (ae if f.use_empirical else 0.0)
    out[6:9] = -ae * inv_tau
    if with_stm:
        phi = y[9:].reshape(N_ORBIT, N_ORBIT)
        dphi = np.empty_like(phi)
        dphi[0:3] = phi[3:6]
        dphi[3:6] = grad @ phi[0:3] + (phi[6:9] if f.use_empirical else 0.0)
        dphi[6:9] = -inv_tau * phi[6:9]
        out[9:] = dphi.ravel()
    return out


def propagate(
    x0: np.ndarray, t0_s: float, t1_s: float, f: OrbitForces, with_stm: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """The orbit state at t1 from x0 at t0 (seconds since the forces' epoch; t1 < t0 goes
    back), and the 9×9 transition matrix Φ(t1, t0) if ``with_stm``."""
    x0 = np.asarray(x0, dtype=np.float64)
    if t1_s == t0_s:
        return x0.copy(), np.eye(N_ORBIT) if with_stm else None
    y0 = np.concatenate([x0, np.eye(N_ORBIT).ravel()]) if with_stm else x0
    atol = np.full(y0.shape, 1e-9)
    atol[0:3] = 1e-4
    atol[3:6] = 1e-7
    atol[6:9] = 1e-15
    res = solve_ivp(
        _rhs,
        (t0_s, t1_s),
        y0,
        method="DOP853",
        rtol=1e-11,
        atol=atol,
        args=(f, with_stm),
    )
    if not res.success or not np.all(np.isfinite(res.y[:, -1])):
        raise PropagationError(f"propagation failed: {res.message}")
    y1 = res.y[:, -1]
    if (r := float(np.linalg.norm(y1[0:3]))) < 6.0e6:
        raise PropagationError(f"the orbit enters the Earth (|r| = {r:.0f} m)")
    phi = y1[9:].reshape(N_ORBIT, N_ORBIT) if with_stm else None
    return y1[:N_ORBIT].copy(), phi

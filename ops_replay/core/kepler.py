"""Two-body orbits: classical elements ↔ state, Kepler's equation, universal-variable f and g.

References: Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed. (2013):
Alg. 9 RV2COE, Alg. 10 COE2RV, Alg. 8 KEPLER (universal variables, c2/c3 functions Eq. 2-52),
Alg. 2 KepEqtnE. Angles in radians, SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import MU_EARTH_M3_S2

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class Elements:
    """Classical orbital elements (Vallado Alg. 9). Angles in radians."""

    a_m: float  # semi-major axis (negative for hyperbolas; inf for parabolas)
    e: float
    i_rad: float
    raan_rad: float
    argp_rad: float
    nu_rad: float  # true anomaly

    def perigee_radius_m(self) -> float:
        return self.a_m * (1.0 - self.e)

    def apogee_radius_m(self) -> float:
        return self.a_m * (1.0 + self.e)


def elements_from_state(r_m, v_m_s, mu: float = MU_EARTH_M3_S2) -> Elements:
    """RV2COE (Vallado 4th ed. Alg. 9). Circular or equatorial orbits take the conventions of
    Alg. 9: RAAN = 0 when equatorial, argument of perigee = 0 when circular (ν measured from the
    node, or from x when both)."""
    r = np.asarray(r_m, float)
    v = np.asarray(v_m_s, float)
    rn = np.linalg.norm(r)
    vn2 = float(v @ v)
    h = np.cross(r, v)
    hn = np.linalg.norm(h)
    node = np.array([-h[1], h[0], 0.0])  # k × h
    nn = np.linalg.norm(node)
    ev = ((vn2 - mu / rn) * r - float(r @ v) * v) / mu  # Eq. 2-78
    e = float(np.linalg.norm(ev))
    energy = vn2 / 2.0 - mu / rn
    a = -mu / (2.0 * energy) if abs(e - 1.0) > 1e-12 else np.inf
    # Angles by atan2 of (sine, cosine) pairs, not Alg. 9's arccos with quadrant checks: the
    # same angles, but accurate to round-off near 0 and π, where arccos loses half the digits.
    small = 1e-11
    h_hat = h / hn
    inc = float(np.arctan2(math.hypot(h[0], h[1]), h[2]))
    equatorial = nn <= small * hn
    raan = 0.0 if equatorial else float(np.arctan2(node[1], node[0]) % TWO_PI)
    ref = np.array([1.0, 0.0, 0.0]) if equatorial else node / nn

    def angle_from_ref(u: np.ndarray) -> float:
        """The angle from ``ref`` to ``u`` in the orbit plane, in the sense of motion."""
        return float(np.arctan2(np.cross(ref, u) @ h_hat, ref @ u) % TWO_PI)

    if e > small:
        argp = angle_from_ref(ev)
        nu = float(np.arctan2(np.cross(ev, r) @ h_hat, ev @ r) % TWO_PI)
    else:
        argp = 0.0
        nu = angle_from_ref(r)
    return Elements(float(a), e, inc, raan, argp, nu)


def state_from_elements(el: Elements, mu: float = MU_EARTH_M3_S2) -> tuple[np.ndarray, np.ndarray]:
    """COE2RV (Vallado 4th ed. Alg. 10): perifocal state rotated by R3(-Ω) R1(-i) R3(-ω)."""
    p = el.a_m * (1.0 - el.e**2)
    cn, sn = np.cos(el.nu_rad), np.sin(el.nu_rad)
    r_pqw = np.array([p * cn, p * sn, 0.0]) / (1.0 + el.e * cn)
    v_pqw = np.array([-sn, el.e + cn, 0.0]) * np.sqrt(mu / p)
    co, so = np.cos(el.raan_rad), np.sin(el.raan_rad)
    cw, sw = np.cos(el.argp_rad), np.sin(el.argp_rad)
    ci, si = np.cos(el.i_rad), np.sin(el.i_rad)
    m = np.array(
        [
            [co * cw - so * sw * ci, -co * sw - so * cw * ci, so * si],
            [so * cw + co * sw * ci, -so * sw + co * cw * ci, -co * si],
            [sw * si, cw * si, ci],
        ]
    )
    return m @ r_pqw, m @ v_pqw


def eccentric_anomaly(mean_anomaly_rad, e, tol: float = 1e-14, max_iter: int = 50):
    """Solve Kepler's equation M = E - e sin E by Newton (Vallado 4th ed. Alg. 2), vectorised."""
    m = np.mod(np.asarray(mean_anomaly_rad, float), TWO_PI)
    big = m > np.pi
    m = np.where(big, m - TWO_PI, m)
    ecc = np.asarray(e, float)
    ea = np.where(ecc < 0.8, m, np.pi * np.sign(m) + (m == 0))
    for _ in range(max_iter):
        d = (ea - ecc * np.sin(ea) - m) / (1.0 - ecc * np.cos(ea))
        ea = ea - d
        if np.all(np.abs(d) < tol):
            break
    return np.mod(ea, TWO_PI)


def stumpff_c2_c3(psi):
    """c2(ψ), c3(ψ) (Vallado 4th ed. Eq. 2-52, Alg. 1), vectorised, with series near ψ = 0."""
    psi = np.asarray(psi, float)
    c2 = np.empty_like(psi)
    c3 = np.empty_like(psi)
    pos = psi > 1e-6
    neg = psi < -1e-6
    mid = ~(pos | neg)
    sp = np.sqrt(psi[pos])
    c2[pos] = (1.0 - np.cos(sp)) / psi[pos]
    c3[pos] = (sp - np.sin(sp)) / (sp**3)
    sn = np.sqrt(-psi[neg])
    c2[neg] = (1.0 - np.cosh(sn)) / psi[neg]
    c3[neg] = (np.sinh(sn) - sn) / (sn**3)
    pm = psi[mid]
    c2[mid] = 1.0 / 2 - pm / 24 + pm**2 / 720 - pm**3 / 40320
    c3[mid] = 1.0 / 6 - pm / 120 + pm**2 / 5040 - pm**3 / 362880
    return c2, c3


def kepler_universal(
    r0_m, v0_m_s, dt_s, mu: float = MU_EARTH_M3_S2, tol: float = 1e-13, max_iter: int = 60
):
    """Propagate a two-body state by Δt with universal variables (Vallado 4th ed. Alg. 8 KEPLER).

    Vectorised over Δt (shape (N,)) for one initial state; returns r (N, 3), v (N, 3). The
    Newton iteration on χ uses the Lagrange coefficients
    f = 1 - χ²c2/r0, g = Δt - χ³c3/√μ, ġ = 1 - χ²c2/r, ḟ = √μ χ (ψ c3 - 1)/(r r0).
    """
    r0 = np.asarray(r0_m, float)
    v0 = np.asarray(v0_m_s, float)
    dt = np.atleast_1d(np.asarray(dt_s, float))
    sqmu = np.sqrt(mu)
    r0n = np.linalg.norm(r0)
    v0n2 = float(v0 @ v0)
    rdotv = float(r0 @ v0)
    alpha = -v0n2 / mu + 2.0 / r0n  # 1/a
    if alpha > 1e-12:  # ellipse
        chi = sqmu * dt * alpha
    elif abs(alpha) <= 1e-12:  # parabola
        h = np.cross(r0, v0)
        p = float(h @ h) / mu
        s = 0.5 * np.arctan(1.0 / (3.0 * np.sqrt(mu / p**3) * dt))
        w = np.arctan(np.tan(s) ** (1.0 / 3.0))
        chi = np.sqrt(p) * 2.0 / np.tan(2.0 * w)
    else:  # hyperbola
        a = 1.0 / alpha
        # Δt = 0 would give log(0)·0 = NaN: χ = 0 there (Vallado's KEPLER returns r0, v0).
        nz = dt != 0.0
        dtn = np.where(nz, dt, 1.0)
        sgn = np.sign(dtn)
        chi = (
            sgn
            * np.sqrt(-a)
            * np.log(
                (-2.0 * mu * alpha * dtn) / (rdotv + sgn * np.sqrt(-mu * a) * (1.0 - r0n * alpha))
            )
        )
        chi = np.where(nz, chi, 0.0)
    return _newton_f_g(chi, alpha, r0, v0, r0n, rdotv, dt, sqmu, tol, max_iter)


def kepler_universal_many(
    r0_m, v0_m_s, dt_s, mu: float = MU_EARTH_M3_S2, tol: float = 1e-13, max_iter: int = 60
):
    """:func:`kepler_universal` for N initial states at once: r0 (N, 3), v0 (N, 3), Δt (N,);
    returns r (N, 3), v (N, 3). The same algorithm element by element — each its own conic
    (ellipse, parabola, hyperbola) for the first guess of χ, the same Newton iteration — until
    every element has converged; one call instead of one per state (resampling an
    extrapolation at another rate called it per node: ≈ 0.5 ms each)."""
    r0 = np.asarray(r0_m, float).reshape(-1, 3)
    v0 = np.asarray(v0_m_s, float).reshape(-1, 3)
    dt = np.asarray(dt_s, float).reshape(-1)
    sqmu = np.sqrt(mu)
    r0n = np.sqrt(np.einsum("ij,ij->i", r0, r0))
    v0n2 = np.einsum("ij,ij->i", v0, v0)
    rdotv = np.einsum("ij,ij->i", r0, v0)
    alpha = -v0n2 / mu + 2.0 / r0n  # 1/a
    chi = np.zeros_like(dt)
    ell = alpha > 1e-12
    par = np.abs(alpha) <= 1e-12
    hyp = ~(ell | par)
    chi[ell] = sqmu * dt[ell] * alpha[ell]
    if par.any():
        h = np.cross(r0[par], v0[par])
        p = np.einsum("ij,ij->i", h, h) / mu
        s = 0.5 * np.arctan(1.0 / (3.0 * np.sqrt(mu / p**3) * dt[par]))
        w = np.arctan(np.tan(s) ** (1.0 / 3.0))
        chi[par] = np.sqrt(p) * 2.0 / np.tan(2.0 * w)
    if hyp.any():
        a = 1.0 / alpha[hyp]
        d = dt[hyp]
        # Δt = 0 would give log(0)·0 = NaN: χ = 0 there (Vallado's KEPLER returns r0, v0).
        nz = d != 0.0
        dtn = np.where(nz, d, 1.0)
        sgn = np.sign(dtn)
        guess = (
            sgn
            * np.sqrt(-a)
            * np.log(
                (-2.0 * mu * alpha[hyp] * dtn)
                / (rdotv[hyp] + sgn * np.sqrt(-mu * a) * (1.0 - r0n[hyp] * alpha[hyp]))
            )
        )
        chi[hyp] = np.where(nz, guess, 0.0)
    return _newton_f_g(chi, alpha, r0, v0, r0n, rdotv, dt, sqmu, tol, max_iter)


def _newton_f_g(chi, alpha, r0, v0, r0n, rdotv, dt, sqmu, tol, max_iter):
    """The universal-variable Newton iteration on χ from its first guess, then the f and g
    functions (Vallado 4th ed. Alg. 8): shared by :func:`kepler_universal` and
    :func:`kepler_universal_many`."""
    for _ in range(max_iter):
        psi = chi * chi * alpha
        c2, c3 = stumpff_c2_c3(psi)
        r = chi * chi * c2 + rdotv / sqmu * chi * (1.0 - psi * c3) + r0n * (1.0 - psi * c2)
        dchi = (
            sqmu * dt - chi**3 * c3 - rdotv / sqmu * chi * chi * c2 - r0n * chi * (1.0 - psi * c3)
        ) / r
        chi = chi + dchi
        if np.all(np.abs(dchi) < tol * np.maximum(1.0, np.abs(chi))):
            break
    psi = chi * chi * alpha
    c2, c3 = stumpff_c2_c3(psi)
    r = chi * chi * c2 + rdotv / sqmu * chi * (1.0 - psi * c3) + r0n * (1.0 - psi * c2)
    f = 1.0 - chi * chi / r0n * c2
    g = dt - chi**3 / sqmu * c3
    gdot = 1.0 - chi * chi / r * c2
    fdot = sqmu / (r * r0n) * chi * (psi * c3 - 1.0)
    rv = f[:, None] * r0 + g[:, None] * v0
    vv = fdot[:, None] * r0 + gdot[:, None] * v0
    return rv, vv

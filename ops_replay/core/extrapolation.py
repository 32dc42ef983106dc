"""TRAJEX: trajectory extrapolation by the f-and-g (Taylor) series, PSLV-C25 paper §4.1.

Paper §4.1, Eq. 10: r₁ = f(T) r₀ + g(T) ṙ₀. "If the position and the velocity components at t₀
are known then the 2nd, 3rd and 4th derivatives of the position components at t₀ are computed.
Substituting [them] the position and velocity components at time t₁ is obtained. This
computation is continued till the end of coasting phase" — at 10 Hz. One step of length T is

    r₁ = r + ṙ T + r⁽²⁾ T²/2 + r⁽³⁾ T³/6 + r⁽⁴⁾ T⁴/24
    v₁ = ṙ + r⁽²⁾ T + r⁽³⁾ T²/2 + r⁽⁴⁾ T³/6.

For two-body motion the derivatives are the classical f-and-g series terms (Bate, Mueller &
White, *Fundamentals of Astrodynamics* §4.6; Escobal, *Methods of Orbit Determination* §3.2),
with u = μ/r³, p = r·ṙ/r², q = ṙ·ṙ/r² - u:

    r⁽²⁾ = -u r
    r⁽³⁾ = 3up r - u ṙ
    r⁽⁴⁾ = u(u - 15p² + 3q) r + 6up ṙ

i.e. f = 1 - uT²/2 + upT³/2 + u(u - 15p² + 3q)T⁴/24, g = T - uT³/6 + upT⁴/4.

The J2-aware model ("j2") puts J2 into the acceleration terms: r⁽²⁾ = a₂ + a_J2 with the
derivatives of both along the motion taken analytically by the product rule (below, in
:func:`derivatives`); with J2 = 0 it reduces exactly to the classical series above.
"""

from __future__ import annotations

import math

import numpy as np

from .constants import WGS84

MODELS = ("two_body", "j2")


def derivatives(r, v, mu: float = WGS84.mu_m3_s2, j2: float = 0.0, re_m: float = WGS84.a_m):
    """2nd, 3rd and 4th time derivatives of position at a state (r, v), each a 3-tuple of floats.

    Two-body part (general form, valid when other accelerations act too):
      u̇ = -3up,  ṗ = (ṙ·ṙ + r·r⁽²⁾)/r² - 2p²
      d/dt(-u r)  = 3up r - u ṙ
      d²/dt²(-u r) = 3u(ṗ - 3p²) r + 6up ṙ - u r⁽²⁾
    J2 part: A_i = k s x_i c_i with k = -3/2 J2 μ R², s = r⁻⁵, w = z²/r², c_xy = 1 - 5w,
    c_z = 3 - 5w (Vallado 4th ed. Eq. 8-30). With m = r⁻²:
      ṡ = -5ps,  s̈ = -5(ṗ s + p ṡ),  ṁ = -2pm,  m̈ = -2(ṗ m + p ṁ)
      ẇ = 2 z ż m + z² ṁ,  ẅ = 2(ż² + z z̈) m + 4 z ż ṁ + z² m̈,  ċ = -5ẇ,  c̈ = -5ẅ
      Ȧ_i = k (ṡ x_i c_i + s ẋ_i c_i + s x_i ċ)
      Ä_i = k (s̈ x_i c_i + s ẍ_i c_i + s x_i c̈ + 2 ṡ ẋ_i c_i + 2 ṡ x_i ċ + 2 s ẋ_i ċ)
    """
    x, y, z = float(r[0]), float(r[1]), float(r[2])
    vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
    return _derivs(x, y, z, vx, vy, vz, mu, -1.5 * j2 * mu * re_m * re_m)


def _derivs(x, y, z, vx, vy, vz, mu, k, sqrt=math.sqrt):
    """Kernel of :func:`derivatives`; k = -3/2 J2 μ R² (0 for two-body).

    Written on components so that it serves plain floats (the TRAJEX loop, ``math.sqrt``) and
    numpy arrays of many states alike (``sqrt=np.sqrt``: the batched EKF and Monte Carlo).
    """
    r2 = x * x + y * y + z * z
    m = 1.0 / r2
    rr = sqrt(r2)
    u = mu * m / rr
    p = (x * vx + y * vy + z * vz) * m
    v2 = vx * vx + vy * vy + vz * vz
    # 2nd derivative: two-body (+ J2)
    ax, ay, az = -u * x, -u * y, -u * z
    if k:
        s = m * m / rr
        w = z * z * m
        cxy = 1.0 - 5.0 * w
        cz = 3.0 - 5.0 * w
        ax += k * s * x * cxy
        ay += k * s * y * cxy
        az += k * s * z * cz
    pdot = (v2 + x * ax + y * ay + z * az) * m - 2.0 * p * p
    # 3rd and 4th derivatives of the two-body term
    c1 = 3.0 * u * p
    jx, jy, jz = c1 * x - u * vx, c1 * y - u * vy, c1 * z - u * vz
    c2 = 3.0 * u * (pdot - 3.0 * p * p)
    c3 = 6.0 * u * p
    sx = c2 * x + c3 * vx - u * ax
    sy = c2 * y + c3 * vy - u * ay
    sz = c2 * z + c3 * vz - u * az
    if k:
        sd = -5.0 * p * s
        sdd = -5.0 * (pdot * s + p * sd)
        md = -2.0 * p * m
        mdd = -2.0 * (pdot * m + p * md)
        wd = 2.0 * z * vz * m + z * z * md
        wdd = 2.0 * (vz * vz + z * az) * m + 4.0 * z * vz * md + z * z * mdd
        cd = -5.0 * wd
        cdd = -5.0 * wdd
        # Ȧ_i = k (c_i P_i + s x_i ċ) and Ä_i = k (c_i (s̈ x_i + s ẍ_i + 2 ṡ ẋ_i) + 2 ċ P_i
        # + s x_i c̈), with P_i = ṡ x_i + s ẋ_i, for i = x, y (c = cxy) and z (c = cz).
        px, py, pz = sd * x + s * vx, sd * y + s * vy, sd * z + s * vz
        jx += k * (cxy * px + s * x * cd)
        jy += k * (cxy * py + s * y * cd)
        jz += k * (cz * pz + s * z * cd)
        sd2 = 2.0 * sd
        cd2 = 2.0 * cd
        scdd = s * cdd
        sx += k * (cxy * (sdd * x + s * ax + sd2 * vx) + cd2 * px + scdd * x)
        sy += k * (cxy * (sdd * y + s * ay + sd2 * vy) + cd2 * py + scdd * y)
        sz += k * (cz * (sdd * z + s * az + sd2 * vz) + cd2 * pz + scdd * z)
    return (ax, ay, az), (jx, jy, jz), (sx, sy, sz)


def taylor_step(r, v, h: float, mu: float, k: float):
    """One step of the 4th-order series for state(s) r, v of shape (..., 3) (the array form of
    the :func:`trajex` loop body). One state of shape (1, 3) or (3,) takes the plain-float path:
    numpy's per-call overhead would cost ~30× the arithmetic on a single 3-vector."""
    r = np.asarray(r, float)
    v = np.asarray(v, float)
    t1, t2, t3, t4 = h, h * h / 2.0, h**3 / 6.0, h**4 / 24.0
    if r.size == 3:
        (x, y, z), (vx, vy, vz) = r.reshape(3).tolist(), v.reshape(3).tolist()
        a, j, s = _derivs(x, y, z, vx, vy, vz, mu, k)
        p0, v0 = (x, y, z), (vx, vy, vz)
        # the same sums as the array form below, term by term, on plain floats
        r1 = [p0[i] + v0[i] * t1 + a[i] * t2 + j[i] * t3 + s[i] * t4 for i in range(3)]
        v1 = [v0[i] + a[i] * t1 + j[i] * t2 + s[i] * t3 for i in range(3)]
        return np.array(r1).reshape(r.shape), np.array(v1).reshape(r.shape)
    a3, j3, s3 = _derivs(
        r[..., 0], r[..., 1], r[..., 2], v[..., 0], v[..., 1], v[..., 2], mu, k, sqrt=np.sqrt
    )
    a, j, s = np.stack(a3, -1), np.stack(j3, -1), np.stack(s3, -1)
    r1 = r + v * t1 + a * t2 + j * t3 + s * t4
    v1 = v + a * t1 + j * t2 + s * t3
    return r1, v1


def trajex(
    r0_eci_m,
    v0_eci_m_s,
    step_s: float,
    n_steps: int,
    model: str = "two_body",
    mu: float = WGS84.mu_m3_s2,
    j2: float = WGS84.j2,
    re_m: float = WGS84.a_m,
):
    """Step the 4th-order f-and-g series ``n_steps`` times by ``step_s`` from (r0, v0).

    ``model`` is "two_body" (the paper's TRAJEX) or "j2" (J2 in the series' acceleration terms).
    Returns r (n_steps + 1, 3) and v (n_steps + 1, 3), the first row being the start state.
    Plain floats in the loop: the recurrence is sequential and a 3-vector is too small for numpy
    to pay off (see benchmarks/).
    """
    if model not in MODELS:
        raise ValueError(f"TRAJEX model must be one of {MODELS}, got {model!r}")
    k = -1.5 * j2 * mu * re_m * re_m if model == "j2" else 0.0
    t1, t2, t3, t4 = step_s, step_s**2 / 2.0, step_s**3 / 6.0, step_s**4 / 24.0
    out = np.empty((n_steps + 1, 6))
    x, y, z = (float(c) for c in r0_eci_m)
    vx, vy, vz = (float(c) for c in v0_eci_m_s)
    out[0] = (x, y, z, vx, vy, vz)
    derivs = _derivs
    for i in range(1, n_steps + 1):
        (ax, ay, az), (jx, jy, jz), (sx, sy, sz) = derivs(x, y, z, vx, vy, vz, mu, k)
        x, y, z, vx, vy, vz = (
            x + vx * t1 + ax * t2 + jx * t3 + sx * t4,
            y + vy * t1 + ay * t2 + jy * t3 + sy * t4,
            z + vz * t1 + az * t2 + jz * t3 + sz * t4,
            vx + ax * t1 + jx * t2 + sx * t3,
            vy + ay * t1 + jy * t2 + sy * t3,
            vz + az * t1 + jz * t2 + sz * t3,
        )
        out[i] = (x, y, z, vx, vy, vz)
    return out[:, :3], out[:, 3:]

"""Low-precision analytic ephemerides of the Sun and the Moon, geocentric, in EME2000.

Montenbruck & Gill, *Satellite Orbits* (Springer 2000), §3.3.2 "Low precision solar and lunar
coordinates", Eqs. (3.43)–(3.49): mean elements as linear functions of T, the Julian centuries
of TT from J2000.0, a few periodic terms, and the ecliptic coordinates rotated to the equator by
the J2000 obliquity ε = 23.43929111°:

Sun (accuracy ≈ 0.1–0.2 % in distance, ≈ 1′ in direction):

    M = 357.5256° + 35999.049° T                         mean anomaly
    λ = Ω + ω + M + 6892″ sin M + 72″ sin 2M,  Ω + ω = 282.9400°
    r = (149.619 − 2.499 cos M − 0.021 cos 2M) · 10⁶ km
    r_⊙ = R_x(−ε) (r cos λ, r sin λ, 0)

Moon (accuracy "several arcminutes" and ≈ 500 km in distance):

    L0 = 218.31617° + 481267.88088° T − 1.3972° T        mean longitude (J2000 equinox)
    l  = 134.96292° + 477198.86753° T,   l′ = 357.52543° + 35999.04944° T
    F  =  93.27283° + 483202.01873° T,   D  = 297.85027° + 445267.11135° T
    λ  = L0 + 22640″ sin l + 769″ sin 2l − 4586″ sin(l − 2D) + 2370″ sin 2D − 668″ sin l′
         − 412″ sin 2F − 212″ sin(2l − 2D) − 206″ sin(l + l′ − 2D) + 192″ sin(l + 2D)
         − 165″ sin(l′ − 2D) + 148″ sin(l − l′) − 125″ sin D − 110″ sin(l + l′)
         − 55″ sin(2F − 2D)
    β  = 18520″ sin(F + λ − L0 + 412″ sin 2F + 541″ sin l′) − 526″ sin(F − 2D)
         + 44″ sin(l + F − 2D) − 31″ sin(−l + F − 2D) − 25″ sin(−2l + F)
         − 23″ sin(l′ + F − 2D) + 21″ sin(−l + F) + 11″ sin(−l′ + F − 2D)
    r  = (385000 − 20905 cos l − 3699 cos(2D − l) − 2956 cos 2D − 570 cos 2l
          + 246 cos(2l − 2D) − 205 cos(l′ − 2D) − 171 cos(l + 2D) − 152 cos(l + l′ − 2D)) km

For a satellite at 40,000 km these errors move the third-body accelerations by ≈ 1e-9 m/s²
(Sun) and ≈ 1e-8 m/s² (Moon): far below the empirical accelerations estimated beside them.
Tested against astropy/ERFA (``tests/core/test_ephemeris.py``).

Scalar (``math``) arithmetic: these are evaluated inside the integrator's right-hand side.
"""

from __future__ import annotations

import math

__all__ = ["EPS_J2000_RAD", "GM_MOON_M3_S2", "GM_SUN_M3_S2", "moon_eme2000_m", "sun_eme2000_m"]

ARCSEC = math.pi / (180.0 * 3600.0)
DEG = math.pi / 180.0
EPS_J2000_RAD = 23.43929111 * DEG  # M&G Eq. (3.44)
# DE430 (Folkner et al. 2014, IPN PR 42-196, Table 8): GM_sun = 132712440041.9394 km³/s²,
# GM_moon = 4902.800066 km³/s².
GM_SUN_M3_S2 = 1.327124400419394e20
GM_MOON_M3_S2 = 4.902800066e12

_CE, _SE = math.cos(EPS_J2000_RAD), math.sin(EPS_J2000_RAD)


def _equatorial(r: float, lam: float, beta: float) -> tuple[float, float, float]:
    """R_x(−ε) applied to the ecliptic point (r, λ, β)."""
    cb = math.cos(beta)
    x, y, z = r * math.cos(lam) * cb, r * math.sin(lam) * cb, r * math.sin(beta)
    return x, _CE * y - _SE * z, _SE * y + _CE * z


def sun_eme2000_m(tt_centuries: float) -> tuple[float, float, float]:
    """Geocentric position of the Sun (m), EME2000, M&G Eqs. (3.43)–(3.46)."""
    m = (357.5256 + 35999.049 * tt_centuries) * DEG
    lam = 282.9400 * DEG + m + (6892.0 * math.sin(m) + 72.0 * math.sin(2.0 * m)) * ARCSEC
    r = (149.619 - 2.499 * math.cos(m) - 0.021 * math.cos(2.0 * m)) * 1e9
    return _equatorial(r, lam, 0.0)


def moon_eme2000_m(tt_centuries: float) -> tuple[float, float, float]:
    """Geocentric position of the Moon (m), EME2000, M&G Eqs. (3.47)–(3.49)."""
    t = tt_centuries
    l0 = (218.31617 + 481267.88088 * t - 1.3972 * t) * DEG
    l = (134.96292 + 477198.86753 * t) * DEG  # noqa: E741 (the textbook's symbol)
    lp = (357.52543 + 35999.04944 * t) * DEG
    f = (93.27283 + 483202.01873 * t) * DEG
    d = (297.85027 + 445267.11135 * t) * DEG
    s = math.sin
    c = math.cos
    lam = l0 + ARCSEC * (
        22640 * s(l)
        + 769 * s(2 * l)
        - 4586 * s(l - 2 * d)
        + 2370 * s(2 * d)
        - 668 * s(lp)
        - 412 * s(2 * f)
        - 212 * s(2 * l - 2 * d)
        - 206 * s(l + lp - 2 * d)
        + 192 * s(l + 2 * d)
        - 165 * s(lp - 2 * d)
        + 148 * s(l - lp)
        - 125 * s(d)
        - 110 * s(l + lp)
        - 55 * s(2 * f - 2 * d)
    )
    beta = ARCSEC * (
        18520 * s(f + lam - l0 + ARCSEC * (412 * s(2 * f) + 541 * s(lp)))
        - 526 * s(f - 2 * d)
        + 44 * s(l + f - 2 * d)
        - 31 * s(-l + f - 2 * d)
        - 25 * s(-2 * l + f)
        - 23 * s(lp + f - 2 * d)
        + 21 * s(-l + f)
        + 11 * s(-lp + f - 2 * d)
    )
    r = 1e3 * (
        385000
        - 20905 * c(l)
        - 3699 * c(2 * d - l)
        - 2956 * c(2 * d)
        - 570 * c(2 * l)
        + 246 * c(2 * l - 2 * d)
        - 205 * c(lp - 2 * d)
        - 171 * c(l + 2 * d)
        - 152 * c(l + lp - 2 * d)
    )
    return _equatorial(r, lam, beta)

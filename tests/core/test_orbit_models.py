"""The orbit-tracking models (issue #14) against independent references: the Sun and Moon
against astropy/ERFA, the J2 gradient and the transition matrix against finite differences,
the media corrections against published values, the process-noise integral by quadrature."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import numpy as np
import pytest

from ops_replay.core.earth_orientation import itrf_from_eme2000, tt_centuries
from ops_replay.core.ephemeris import moon_eme2000_m, sun_eme2000_m
from ops_replay.core.media import refraction_rad, saastamoinen_delay_m
from ops_replay.core.orbit_dynamics import OrbitForces, acceleration, body_table, propagate
from ops_replay.core.orbit_ekf import white_acceleration_q
from ops_replay.core.timescales import utc_ns

T0 = utc_ns(datetime(2010, 11, 2, 2, 56, 15, 690000, tzinfo=UTC))


def _astropy_gcrs(body: str, t_ns: int) -> np.ndarray:
    from astropy import units as u
    from astropy.coordinates import GCRS, get_body, solar_system_ephemeris
    from astropy.time import Time

    t = Time(t_ns / 1e9, format="unix", scale="utc")
    with solar_system_ephemeris.set("builtin"):
        c = get_body(body, t).transform_to(GCRS(obstime=t))
    return np.array(c.cartesian.xyz.to(u.m).value)


@pytest.mark.parametrize("hours", [0.0, 8.0, 16.0, 24.0 * 20])
def test_sun_and_moon_against_erfa(hours):
    t = T0 + int(hours * 3600e9)
    tt = tt_centuries(t)
    for body, fn, ang_deg, dist_rel in (
        # M&G: ≈1′ and 0.1–0.2 %; astropy's GCRS Sun is apparent (aberration ≈ 20″ more):
        # measured 1.7′ at the W3B epoch. 2.4′ moves the Sun's pull on W3B by < 2e-9 m/s².
        ("sun", sun_eme2000_m, 0.04, 2e-3),
        ("moon", moon_eme2000_m, 0.2, 3e-3),  # M&G: several ′, ≈500 km
    ):
        mine = np.array(fn(tt))
        ref = _astropy_gcrs(body, t)
        ang = math.degrees(math.acos(mine @ ref / np.linalg.norm(mine) / np.linalg.norm(ref)))
        assert ang < ang_deg, (body, ang)
        assert abs(np.linalg.norm(mine) / np.linalg.norm(ref) - 1) < dist_rel, body


def _forces(**kw) -> OrbitForces:
    pole = (2.5e-3, -1.0e-3, math.sqrt(1 - 2.5e-3**2 - 1e-6))
    return OrbitForces(3.986004415e14, 6378136.3, 1.08262668e-3, pole,
                       body_table(tt_centuries(T0), 0.0, 7200.0), **kw)  # fmt: skip


def test_gravity_gradient_is_the_derivative():
    f = _forces(use_sun=False, use_moon=False)
    r = np.array([5.1e6, -3.9e6, 2.2e6])
    _, grad = acceleration(0.0, r, f)
    h = 1.0

    def a(x):
        return acceleration(0.0, x, f, False)[0]

    num = np.column_stack([(a(r + h * e) - a(r - h * e)) / (2 * h) for e in np.eye(3)])
    assert np.allclose(grad, num, rtol=1e-6, atol=1e-13)


def test_transition_matrix_against_finite_differences():
    f = _forces()
    x0 = np.array([6.9e6, 1.0e5, 2.0e5, 100.0, 9800.0, 500.0, 1e-6, -2e-6, 3e-6, 0, 0, 0.0])
    _, phi = propagate(x0, 0.0, 1800.0, f)
    for j, step in ((0, 10.0), (4, 0.01), (7, 1e-6)):
        dx = np.zeros(12)
        dx[j] = step
        xp, _ = propagate(x0 + dx, 0.0, 1800.0, f, with_stm=False)
        xm, _ = propagate(x0 - dx, 0.0, 1800.0, f, with_stm=False)
        col = (xp - xm) / (2 * step)
        assert np.allclose(phi[:6, j], col[:6], rtol=2e-4, atol=1e-6 * abs(col[:6]).max()), j


def test_back_and_forth_propagation_returns():
    f = _forces()
    x0 = np.array([-4.05e7, -1.0e7, 1.7e5, 762.6, -1474.5, 55.4, 5e-6, 0, 0, 1e-10, 0, 0])
    x1, _ = propagate(x0, 0.0, 7000.0, f, with_stm=False)
    x2, _ = propagate(x1, 7000.0, 0.0, f, with_stm=False)
    assert np.linalg.norm(x2[:3] - x0[:3]) < 1e-3


def test_refraction_itu_p834():
    # ITU-R P.834-7 Eq. 14 at sea level: 1/1.728 ° at the horizon, and ≈ 0.032° at 20°
    assert math.degrees(refraction_rad(0.0, 0.0)) == pytest.approx(1 / 1.728, rel=1e-12)
    r20 = math.degrees(refraction_rad(math.radians(20.0), 0.0))
    assert r20 == pytest.approx(1 / (1.728 + 0.5411 * 20 + 0.03723 * 400), rel=1e-12)
    assert 0.025 < r20 < 0.04
    # falls with elevation and with the station's height
    assert refraction_rad(math.radians(60), 0.0) < refraction_rad(math.radians(20), 0.0)
    assert refraction_rad(math.radians(20), 2000.0) < refraction_rad(math.radians(20), 0.0)


def test_saastamoinen_zenith_and_mapping():
    z0 = saastamoinen_delay_m(math.pi / 2, 0.0)
    # zenith hydrostatic 2.277e-3 × 1013.25 = 2.307 m, plus ≈ 0.07 m wet at 18 °C, 50 %
    assert 2.3 < z0 < 2.45
    # at 30° elevation close to the 1/sin(el) mapping (within 2 %)
    assert saastamoinen_delay_m(math.radians(30), 0.0) == pytest.approx(z0 / 0.5, rel=0.02)
    # less above 2 km (less air above the station)
    assert saastamoinen_delay_m(math.pi / 2, 2000.0) < 0.85 * z0


def test_white_acceleration_q_is_the_integral():
    h, q = 250.0, 3e-9
    s = np.linspace(0.0, h, 20001)
    # Q = ∫ Φ(h−s) G q Gᵀ Φᵀ ds with Φ(τ) = [[1, τ], [0, 1]], G = [0, 1]ᵀ
    tau = h - s
    num = (
        np.array([[np.trapezoid(tau * tau, s), np.trapezoid(tau, s)], [np.trapezoid(tau, s), h]])
        * q
    )
    Q = white_acceleration_q(h, q)
    assert np.allclose(Q[[0, 3]][:, [0, 3]], num, rtol=1e-6)


def test_itrf_rotation_is_orthonormal_and_turns_with_the_earth():
    m0 = itrf_from_eme2000(T0, -0.0927, 1.07e-6, 1.44e-6)
    m1 = itrf_from_eme2000(T0 + 3600 * 10**9, -0.0927, 1.07e-6, 1.44e-6)
    assert np.allclose(m0 @ m0.T, np.eye(3), atol=1e-14)
    turn = m1 @ m0.T  # ≈ R3(ω·3600 s)
    assert math.atan2(turn[0, 1], turn[0, 0]) == pytest.approx(7.2921158e-5 * 3600, rel=1e-6)

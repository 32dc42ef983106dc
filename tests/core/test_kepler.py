"""Two-body orbits against Vallado's worked examples and against each other by independent routes.

Vallado, Fundamentals of Astrodynamics and Applications, 4th ed.: Example 2-4 (KEPLER), 2-5
(RV2COE), 2-6 (COE2RV), all with μ = 398600.4418 km³/s².
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ops_replay.core import kepler
from ops_replay.core.constants import MU_EARTH_M3_S2

KM = 1e3  # m
MU_VALLADO = 398600.4418e9  # m³/s²
ONE_MM = 1e-3  # m
TWO_PI = 2.0 * math.pi


def wrap(x):
    return (np.asarray(x) + math.pi) % TWO_PI - math.pi


# --------------------------------------------------------------------------- Vallado examples


def test_vallado_example_2_4_kepler():
    """r0, v0 propagated 40 min -> r, v printed to 0.1 m and 1 µm/s; the book's own rounding
    of its canonical-unit computation leaves 3.8 cm / 0.22 mm/s (measured)."""
    r0 = np.array([1131.340, -2282.343, 6672.423]) * KM
    v0 = np.array([-5.64305, 4.30333, 2.42879]) * KM
    r, v = kepler.kepler_universal(r0, v0, [40 * 60.0], mu=MU_VALLADO)
    r_book = np.array([-4219.7527, 4363.0292, -3958.7666]) * KM
    v_book = np.array([3.689866, -1.916735, -6.112511]) * KM
    assert np.abs(r[0] - r_book).max() <= 0.1  # m
    assert np.abs(v[0] - v_book).max() <= 0.5e-3  # m/s


R_2_5 = np.array([6524.834, 6862.875, 6448.296]) * KM
V_2_5 = np.array([4.901327, 5.533756, -1.976341]) * KM


def test_vallado_example_2_5_rv2coe():
    """Printed answer: p = 11067.790 km, a = 36127.343 km, e = 0.832853, i = 87.870°,
    Ω = 227.898°, ω = 53.38°, ν = 92.335°.

    e, Ω, ω and ν agree to the printed digits. p, a and i do not, by 8 m, 5 m and 0.0009°, for
    any μ near 398600.44: the printed values evidently carry the rounding of the book's
    intermediate results. The full-precision reference is Vallado's own Python port (valladopy,
    github.com/CelesTrak/fundamentals-of-astrodynamics, test_frame_conversions.py::test_rv2coe,
    which uses μ = 398600.4415 km³/s²):
    p = 11067.798350991814 km, a = 36127.337763974785 km, e = 0.8328533990836885,
    i = 1.5336055626394494, Ω = 3.9775750028016947, ω = 0.9317428111437854,
    ν = 1.6115524999414736 rad. With that μ we must reproduce it to rounding."""
    el = kepler.elements_from_state(R_2_5, V_2_5, MU_VALLADO)
    p = el.a_m * (1.0 - el.e**2)
    # to the printed digits of the book (half a unit in the last place)
    assert el.e == pytest.approx(0.832853, abs=0.5e-6)
    assert math.degrees(el.raan_rad) == pytest.approx(227.898, abs=0.5e-3)
    assert math.degrees(el.argp_rad) == pytest.approx(53.38, abs=0.5e-2)
    assert math.degrees(el.nu_rad) == pytest.approx(92.335, abs=0.5e-3)
    # the book's p, a, i, within the rounding of its intermediates (see docstring)
    assert p == pytest.approx(11067.790 * KM, abs=10.0)  # m
    assert el.a_m == pytest.approx(36127.343 * KM, abs=10.0)  # m
    assert math.degrees(el.i_rad) == pytest.approx(87.870, abs=1.5e-3)  # deg
    # and the independent textbook identities p = h²/μ, i = acos(h_z / h)
    h = np.cross(R_2_5, V_2_5)
    assert p == pytest.approx(float(h @ h) / MU_VALLADO, rel=1e-13)
    assert el.i_rad == pytest.approx(math.acos(h[2] / np.linalg.norm(h)), abs=1e-14)


def test_rv2coe_matches_valladopy_full_precision():
    """Vallado's own implementation (see above), same input, μ = 398600.4415 km³/s²."""
    el = kepler.elements_from_state(R_2_5, V_2_5, 398600.4415e9)
    p = el.a_m * (1.0 - el.e**2)
    assert p == pytest.approx(11067.798350991814 * KM, abs=1e-6)  # m
    assert el.a_m == pytest.approx(36127.337763974785 * KM, abs=1e-6)  # m
    assert el.e == pytest.approx(0.8328533990836885, abs=1e-14)
    for got, want in (
        (el.i_rad, 1.5336055626394494),
        (el.raan_rad, 3.9775750028016947),
        (el.argp_rad, 0.9317428111437854),
        (el.nu_rad, 1.6115524999414736),
    ):
        assert got == pytest.approx(want, abs=1e-13)  # rad


def test_vallado_example_2_6_coe2rv():
    """COE2RV of the book's rounded elements gives the book's state as corrected in the 4th
    edition's errata (celestrak.org/software/vallado/ErrataVer4.pdf; some printings show
    6525.344, 6861.535, 6449.125 km) to its last digit (1 m and 1 mm/s), and valladopy's
    full-precision coe2rv (μ = 398600.4415) to rounding. COE2RV of the full-precision RV2COE
    elements gives back the Example 2-5 state to ≤ 1 mm."""
    p = 11067.790 * KM
    e = 0.83285
    el = kepler.Elements(
        p / (1 - e * e),
        e,
        math.radians(87.87),
        math.radians(227.89),
        math.radians(53.38),
        math.radians(92.335),
    )
    r, v = kepler.state_from_elements(el, MU_VALLADO)
    r_book = np.array([6525.368, 6861.532, 6449.119]) * KM
    v_book = np.array([4.902279, 5.533140, -1.975710]) * KM
    assert np.abs(r - r_book).max() <= 0.5  # m (printed to 1 m)
    assert np.abs(v - v_book).max() <= 0.5e-3  # m/s (printed to 1 mm/s)
    r, v = kepler.state_from_elements(el, 398600.4415e9)
    r_full = np.array([6525.368120986091, 6861.531834896055, 6449.118614160162]) * KM
    v_full = np.array([4.902278644574153, 5.533139566279278, -1.9757100987916154]) * KM
    assert np.abs(r - r_full).max() <= 1e-8  # m
    assert np.abs(v - v_full).max() <= 1e-11  # m/s
    el_full = kepler.elements_from_state(R_2_5, V_2_5, MU_VALLADO)
    r2, v2 = kepler.state_from_elements(el_full, MU_VALLADO)
    assert np.linalg.norm(r2 - R_2_5) <= ONE_MM
    assert np.linalg.norm(v2 - V_2_5) <= 1e-6  # m/s


# --------------------------------------------------------------------------- round trips

ANGLE_MARGIN = 1e-3  # rad
# Angles kept ≥ 1 mrad away from 0 and π in the general round trip: RV2COE (Vallado Alg. 9)
# takes Ω, ω and ν from arccos, whose precision degrades to sqrt(2 eps) = 2.1e-8 rad at 0 and π
# (covered separately below).
regular_angle = st.one_of(
    st.floats(ANGLE_MARGIN, math.pi - ANGLE_MARGIN),
    st.floats(math.pi + ANGLE_MARGIN, TWO_PI - ANGLE_MARGIN),
)
eccentricity = st.floats(0.001, 0.95)
inclination = st.floats(math.radians(1.0), math.radians(179.0))
perigee_radius = st.floats(6578e3, 42164e3)


@settings(max_examples=300, deadline=None)
@given(perigee_radius, eccentricity, inclination, regular_angle, regular_angle, regular_angle)
def test_elements_state_elements_round_trip(rp, e, i, raan, argp, nu):
    a = rp / (1.0 - e)
    el = kepler.Elements(a, e, i, raan, argp, nu)
    r, v = kepler.state_from_elements(el)
    back = kepler.elements_from_state(r, v)
    assert back.a_m == pytest.approx(a, rel=1e-12)
    assert back.e == pytest.approx(e, abs=1e-12)
    assert back.i_rad == pytest.approx(i, abs=1e-12)
    # ~eps/sin(angle from 0 or π) ≤ 2.2e-13 rad, and the perigee direction to eps/e ≤ 2e-13 rad
    for got, want in ((back.raan_rad, raan), (back.argp_rad, argp), (back.nu_rad, nu)):
        assert abs(wrap(got - want)) <= 1e-11
        assert 0.0 <= got < TWO_PI
    r2, _ = kepler.state_from_elements(back)
    assert np.linalg.norm(r2 - r) <= ONE_MM


@pytest.mark.parametrize("which", ["raan", "argp", "nu"])
@pytest.mark.parametrize("value", [0.0, 1e-9, math.pi, math.pi - 1e-9, TWO_PI - 1e-9])
def test_round_trip_at_arccos_singular_angles(which, value):
    """RV2COE's angles at 0 and π to round-off: the atan2 forms give ≤ 1e-13 rad, where Alg. 9's
    arccos kept only √(2ε) ≈ 2.1e-8 rad (1 m at the apogee of a GTO-like orbit)."""
    kw = {"raan": 0.7, "argp": 2.1, "nu": 4.0, which: value}
    el = kepler.Elements(24_371e3, 0.73, math.radians(19.2), kw["raan"], kw["argp"], kw["nu"])
    r, v = kepler.state_from_elements(el)
    back = kepler.elements_from_state(r, v)
    got = {"raan": back.raan_rad, "argp": back.argp_rad, "nu": back.nu_rad}
    for k, want in kw.items():
        assert abs(wrap(got[k] - want)) <= 1e-13  # rad


def test_circular_and_equatorial_conventions():
    """Alg. 9: Ω = 0 when equatorial, ω = 0 when circular; ν then from the node or from x."""
    a = 7000e3
    # circular inclined: ν measured from the ascending node
    r, v = kepler.state_from_elements(kepler.Elements(a, 0.0, 0.5, 1.0, 0.0, 0.8))
    el = kepler.elements_from_state(r, v)
    assert el.e < 1e-12 and el.argp_rad == 0.0
    assert el.raan_rad == pytest.approx(1.0, abs=1e-12)
    assert el.nu_rad == pytest.approx(0.8, abs=1e-9)
    # equatorial elliptic: Ω = 0, ω from x
    r, v = kepler.state_from_elements(kepler.Elements(a, 0.1, 0.0, 0.0, 1.2, 0.4))
    el = kepler.elements_from_state(r, v)
    assert el.raan_rad == 0.0
    assert el.argp_rad == pytest.approx(1.2, abs=1e-12)
    assert el.nu_rad == pytest.approx(0.4, abs=1e-12)
    # circular equatorial: ν is the true longitude from x
    r, v = kepler.state_from_elements(kepler.Elements(a, 0.0, 0.0, 0.0, 0.0, 2.5))
    el = kepler.elements_from_state(r, v)
    assert (el.raan_rad, el.argp_rad) == (0.0, 0.0)
    assert el.nu_rad == pytest.approx(2.5, abs=1e-9)


# --------------------------------------------------------------------------- Kepler's equation


@settings(max_examples=200, deadline=None)
@given(st.floats(-100.0, 100.0), st.floats(0.0, 0.99))
def test_eccentric_anomaly_solves_keplers_equation(m, e):
    big_e = float(kepler.eccentric_anomaly(m, e))
    # np.mod of a tiny negative E (Newton from E = 1 at M = 0, e ≥ 0.8) rounds up to 2π itself:
    # the same angle, so the closed interval is what the function delivers.
    assert 0.0 <= big_e <= TWO_PI
    assert abs(wrap(big_e - e * math.sin(big_e) - m)) <= 1e-12  # rad


def test_eccentric_anomaly_vectorised_and_hard_cases():
    """Dense M grid at high e (the Newton start E = π for e ≥ 0.8), M = 0 exactly, M near 0."""
    m = np.concatenate([np.linspace(-20.0, 20.0, 40001), [0.0, 1e-12, -1e-12, math.pi]])
    for e in (0.0, 0.3, 0.79, 0.8, 0.95, 0.99):
        big_e = kepler.eccentric_anomaly(m, e)
        assert np.abs(wrap(big_e - e * np.sin(big_e) - m)).max() <= 1e-12  # rad
    # Vallado Example 2-1: M = 235.4°, e = 0.4 -> E = 220.512074767522°.
    assert math.degrees(float(kepler.eccentric_anomaly(math.radians(235.4), 0.4))) == (
        pytest.approx(220.512074767522, abs=1e-9)
    )


# --------------------------------------------------------------------------- universal variables


def stumpff_series(psi, terms=40):
    """c2 = Σ (-ψ)^k/(2k+2)!, c3 = Σ (-ψ)^k/(2k+3)! (Vallado Eq. 2-52's definition)."""
    c2 = sum((-psi) ** k / math.factorial(2 * k + 2) for k in range(terms))
    c3 = sum((-psi) ** k / math.factorial(2 * k + 3) for k in range(terms))
    return c2, c3


def test_stumpff_functions_against_their_series():
    """Series branch (|ψ| ≤ 1e-6) to 1e-15; closed forms for 0.01 ≤ |ψ| ≤ 30 to 1e-12. Just
    above the switch the closed forms lose digits to cancellation (1 - cos √ψ at √ψ = 1e-3 keeps
    ~9 of them: 1e-9 relative in c3); harmless in KEPLER, where c2 and c3 multiply χ² and χ³,
    themselves tiny there (a 1e-16 s effect on g), so that band is bounded at 1e-8."""
    tiny = [0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-7, -1e-7, 9.9e-7, -9.9e-7]
    near = [1.01e-6, -1.01e-6, 1e-5, -1e-5, 1e-4, -1e-4]
    large = [0.01, -0.01, 0.5, -0.5, 4.0, -4.0, 30.0, -30.0]
    for group, tol in ((tiny, 1e-15), (near, 1e-8), (large, 1e-12)):
        c2, c3 = kepler.stumpff_c2_c3(np.array(group))
        for psi, got2, got3 in zip(group, c2, c3, strict=True):
            want2, want3 = stumpff_series(psi)
            assert got2 == pytest.approx(want2, rel=tol), psi
            assert got3 == pytest.approx(want3, rel=tol), psi


def true_from_eccentric(big_e, e):
    return 2.0 * np.arctan2(np.sqrt(1 + e) * np.sin(big_e / 2), np.sqrt(1 - e) * np.cos(big_e / 2))


def eccentric_from_true(nu, e):
    return 2.0 * np.arctan2(np.sqrt(1 - e) * np.sin(nu / 2), np.sqrt(1 + e) * np.cos(nu / 2))


@settings(max_examples=150, deadline=None)
@given(
    perigee_radius,
    st.floats(0.0, 1.0),  # where the apogee sits between the perigee and 60,000 km
    st.floats(0.02, 3.12),
    st.floats(0.0, TWO_PI),
    st.floats(0.0, TWO_PI),
    st.floats(0.0, TWO_PI),
    st.integers(0, 2**31),
)
def test_kepler_universal_matches_keplers_equation_route(rp, frac, i, raan, argp, nu0, seed):
    """kepler_universal (Alg. 8: χ, c2/c3, f and g) vs M -> E (Alg. 2) -> ν -> COE2RV, over
    Δt up to ±20 revolutions, both directions. Measured ≤ 0.06 mm for LEO..60,000 km orbits."""
    ra = rp + frac * (60_000e3 - rp)
    a, e = (rp + ra) / 2, (ra - rp) / (ra + rp)
    n = math.sqrt(MU_EARTH_M3_S2 / a**3)
    period = TWO_PI / n
    rng = np.random.default_rng(seed)
    dt = np.concatenate(
        [
            rng.uniform(-20 * period, 20 * period, 20),
            [0.0, 1e-3, -1e-3, period, -period, 3.5 * period, -7.25 * period],
        ]
    )
    r0, v0 = kepler.state_from_elements(kepler.Elements(a, e, i, raan, argp, nu0))
    e0 = eccentric_from_true(nu0, e)
    m = e0 - e * math.sin(e0) + n * dt
    big_e = kepler.eccentric_anomaly(m, e)
    ref = [
        kepler.state_from_elements(
            kepler.Elements(a, e, i, raan, argp, float(true_from_eccentric(ek, e)))
        )
        for ek in big_e
    ]
    r_ref = np.array([x[0] for x in ref])
    v_ref = np.array([x[1] for x in ref])
    r, v = kepler.kepler_universal(r0, v0, dt)
    assert np.linalg.norm(r - r_ref, axis=1).max() <= ONE_MM
    assert np.linalg.norm(v - v_ref, axis=1).max() <= 1e-6  # m/s


def test_kepler_universal_zero_step_is_identity_and_scalar_input():
    r0 = np.array([7000e3, 100e3, -50e3])
    v0 = np.array([10.0, 7400.0, 1000.0])
    r, v = kepler.kepler_universal(r0, v0, 0.0)
    assert r.shape == (1, 3) and v.shape == (1, 3)
    np.testing.assert_allclose(r[0], r0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v[0], v0, rtol=0, atol=1e-12)


def hyperbola_at_perigee():
    """A departure hyperbola: v∞ = 3 km/s from a 300 km perigee, perigee on the x axis."""
    rp = 6678e3
    vp = math.sqrt(3000.0**2 + 2 * MU_EARTH_M3_S2 / rp)
    return np.array([rp, 0.0, 0.0]), np.array([0.0, vp * math.cos(0.3), vp * math.sin(0.3)])


def test_kepler_universal_hyperbola_zero_step():
    """Regression: Δt = 0 on a hyperbola gave NaN (χ guess 0·log 0) and RuntimeWarnings
    (an error under this suite's filterwarnings). Vallado's KEPLER returns (r0, v0) there."""
    r0, v0 = hyperbola_at_perigee()
    r, v = kepler.kepler_universal(r0, v0, [0.0, 60.0, 0.0, -60.0])
    np.testing.assert_array_equal(r[[0, 2]], [r0, r0])
    np.testing.assert_array_equal(v[[0, 2]], [v0, v0])
    # ±60 s from perigee are mirror images about the x axis
    np.testing.assert_allclose(r[1] * [1, -1, -1], r[3], rtol=1e-13)


def specific_energy(r, v, mu=MU_EARTH_M3_S2):
    return 0.5 * np.sum(v * v, axis=-1) - mu / np.linalg.norm(r, axis=-1)


def test_kepler_universal_hyperbola_conserves_energy_and_momentum():
    """The departure hyperbola, ±2 days either way from perigee, and back from inbound."""
    r0, v0 = hyperbola_at_perigee()
    dt = np.concatenate([np.linspace(-2 * 86400, 2 * 86400, 401), [1.0, -1.0]])
    r, v = kepler.kepler_universal(r0, v0, dt)
    en0 = specific_energy(r0, v0)
    assert en0 > 0
    assert np.abs(specific_energy(r, v) / en0 - 1.0).max() <= 1e-10
    h0 = np.cross(r0, v0)
    assert (np.linalg.norm(np.cross(r, v) - h0, axis=1) / np.linalg.norm(h0)).max() <= 1e-12
    # symmetric about perigee: r(-t) is the mirror image of r(t) in the x axis
    np.testing.assert_allclose(r[200::-1, 0], r[200:401, 0], rtol=1e-11)
    # and it really leaves: 2 days at ≈ v∞ is ≥ 500,000 km
    assert np.linalg.norm(r[-3]) > 5e8
    # against an independent route: Kepler's hyperbolic equation M = e sinh H - H, Newton-solved
    el = kepler.elements_from_state(r0, v0)
    a, e = el.a_m, el.e
    assert a < 0 and e > 1
    nh = math.sqrt(MU_EARTH_M3_S2 / (-a) ** 3)
    for t_k, r_k in zip(dt[::40], r[::40], strict=True):
        mh = nh * t_k
        hh = math.asinh(mh / e)
        for _ in range(50):
            hh -= (e * math.sinh(hh) - hh - mh) / (e * math.cosh(hh) - 1)
        rn = a * (1 - e * math.cosh(hh))
        assert np.linalg.norm(r_k) == pytest.approx(rn, rel=1e-11)
    # From the inbound state a day before perigee (r·v < 0), forward to perigee and beyond.
    r_in, v_in = r[100], v[100]  # t = -1 day
    r_fw, _ = kepler.kepler_universal(r_in, v_in, [86400.0, 2 * 86400.0])
    assert np.linalg.norm(r_fw[0] - r0) <= ONE_MM  # measured 1.6e-6 m
    assert np.linalg.norm(r_fw[1] - r[300]) <= ONE_MM


@pytest.mark.parametrize(
    ("i_rad", "argp_rad", "nu_rad"),
    [(1e-7, 0.3, 1e-7), (math.pi - 1e-7, 1e-7, 2.0), (0.4, math.pi - 1e-8, math.pi + 1e-8)],
)
def test_elements_near_0_and_pi_to_round_off(i_rad, argp_rad, nu_rad):
    """Angles near 0 and π come back to ~1e-15 rad (arccos of a cosine there would keep only
    ~1e-8 rad: cos θ ≈ 1 − θ²/2 cannot resolve θ below √ε)."""
    el = kepler.Elements(7.0e6, 0.1, i_rad, 1.0, argp_rad, nu_rad)
    back = kepler.elements_from_state(*kepler.state_from_elements(el))
    for got, want in ((back.i_rad, i_rad), (back.argp_rad, argp_rad), (back.nu_rad, nu_rad)):
        assert abs(got - want) < 1e-13


def test_kepler_universal_many_is_the_scalar_algorithm_per_state() -> None:
    """Ellipses, hyperbolas and a near-parabola, Δt of both signs and 0, in one call: each row
    as the one-state function gives it, to rounding (1e-12 relative); and energy and
    angular momentum kept (an independent check)."""
    rng = np.random.default_rng(7)
    mu = 3.986004418e14
    rows = []
    for speed in [6500.0, 7800.0, 9000.0, 11_000.0, 14_000.0]:  # below and above escape
        r0 = rng.normal(size=3)
        r0 *= 7.0e6 / np.linalg.norm(r0)
        v0 = np.cross(r0, rng.normal(size=3))
        v0 *= speed / np.linalg.norm(v0)
        for dt in (-900.0, 0.0, 0.05, 37.5, 5400.0):
            rows.append((r0, v0, dt))
    r0 = np.array([7.0e6, 0.0, 0.0])
    rows.append((r0, np.array([0.0, math.sqrt(2 * mu / 7.0e6), 0.0]), 600.0))  # parabola
    r0s, v0s, dts = (np.array(x) for x in zip(*rows, strict=True))
    r, v = kepler.kepler_universal_many(r0s, v0s, dts, mu)
    for k, (a, b, dt) in enumerate(rows):
        rk, vk = kepler.kepler_universal(a, b, [dt], mu)
        # rounding only: 1e-12 of the distance (1e-5 m at 1e7 m) and of the speed
        np.testing.assert_allclose(r[k], rk[0], rtol=0, atol=1e-12 * np.linalg.norm(rk[0]))
        np.testing.assert_allclose(v[k], vk[0], rtol=0, atol=1e-12 * np.linalg.norm(vk[0]))
    energy0 = 0.5 * np.sum(v0s**2, axis=1) - mu / np.linalg.norm(r0s, axis=1)
    energy = 0.5 * np.sum(v**2, axis=1) - mu / np.linalg.norm(r, axis=1)
    np.testing.assert_allclose(energy, energy0, rtol=1e-10)
    np.testing.assert_allclose(np.cross(r, v), np.cross(r0s, v0s), rtol=1e-10)

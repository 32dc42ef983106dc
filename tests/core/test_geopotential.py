"""The gravity field (ops_replay.core.geopotential: EGM2008 to 20, EGM96 to 12) against
independent methods and models:

- the potential summed directly from scipy's associated Legendre functions (``lpmv``, with its
  Condon–Shortley phase removed), differentiated numerically: the recursions' acceleration must
  be its gradient;
- the C20 term alone against the closed-form J2 acceleration (Vallado 4th ed. Eq. 8-30);
- EGM2008's coefficients against an independent model: GGM05S (GRACE alone; Ries et al. 2016,
  CSR-16-02; ``tests/data/ggm05s_n20.txt``) for degrees 3–20, and the package's EGM96 (Lemoine
  et al. 1998) for degrees 3–12 — as accelerations, in m/s², where the W3B orbit flies.
"""

import math

import numpy as np
import pytest
from scipy.special import lpmv

from ops_replay.core.geopotential import (
    EGM96_R_M,
    acceleration_itrf,
    egm96,
    field_of,
    load,
    normalisation,
    read_coefficients,
)
from tests.conftest import REPO_ROOT

PERIGEE_M = EGM96_R_M + 210e3  # W3B's perigee radius


def _potential(r: np.ndarray, f, with_c20: bool) -> float:
    """U − GM/r from the spherical-harmonic series, Legendre functions from scipy."""
    x, y, z = r
    rn = math.sqrt(x * x + y * y + z * z)
    sphi = z / rn
    lam = math.atan2(y, x)
    u = 0.0
    for n, m, c, s in f.terms(with_c20):
        p = (-1) ** m * lpmv(m, n, sphi)
        u += (f.r_m / rn) ** n * p * (c * math.cos(m * lam) + s * math.sin(m * lam))
    return f.gm_m3_s2 / rn * u


@pytest.mark.parametrize(
    "r",
    [
        (PERIGEE_M, 0.0, 0.0),  # W3B's perigee height, on the equator
        (3.1e6, -4.2e6, 3.9e6),  # mid-latitudes, 300 km up
        (1.0e6, 2.0e6, 6.5e6),  # high latitude
        (-2.0e7, 1.5e7, 4.0e6),  # near GTO apogee
    ],
)
@pytest.mark.parametrize("model, degree", [("egm96", 12), ("egm2008", 20)])
def test_the_recursions_are_the_gradient_of_the_legendre_series(r, model, degree):
    f = load(model, degree)
    r = np.array(r, float)
    a = acceleration_itrf(r, f, with_c20=True)
    h = 1.0  # m: central differences, truncation ~ h² U''' ≪ 1e-12 m/s²
    grad = np.array(
        [
            (_potential(r + h * e, f, True) - _potential(r - h * e, f, True)) / (2 * h)
            for e in np.eye(3)
        ]
    )
    # Rounding of the differenced potential (|U| ≈ 6e4 m²/s² here, 1e-16 relative, over 2 m)
    # bounds the comparison at ~1e-11 m/s²; the terms summed are up to 3e-2 m/s².
    np.testing.assert_allclose(a, grad, rtol=0, atol=5e-10)
    assert np.linalg.norm(a) > 1e5 * 5e-10  # not vacuous: the field is far above the tolerance


def test_c20_alone_is_the_closed_form_j2():
    f = egm96(2)
    j2 = -f.c[2, 0]  # un-normalised: J2 = −C20
    assert j2 == pytest.approx(0.484165371736e-3 * math.sqrt(5), rel=1e-15)  # −C̄20 √5
    assert j2 == pytest.approx(1.0826267e-3, abs=1e-10)  # EGM96's J2
    r = np.array([3.1e6, -4.2e6, 3.9e6])
    x, y, z = r
    rn = np.linalg.norm(r)
    k = -1.5 * j2 * f.gm_m3_s2 * f.r_m**2 / rn**5
    q = 5 * z * z / rn**2
    expected = k * np.array([x * (1 - q), y * (1 - q), z * (3 - q)])
    only_c20 = acceleration_itrf(r, f, with_c20=True) - acceleration_itrf(r, f, with_c20=False)
    np.testing.assert_allclose(only_c20, expected, rtol=1e-12, atol=0)
    # degree 2 without C20: only C21, S21 (≈ 1e-9) and C22, S22 (≈ 1.6e-6 against J2's 1.1e-3)
    assert np.linalg.norm(acceleration_itrf(r, f)) < 1e-2 * np.linalg.norm(expected)


def test_normalisation_and_the_published_sectoral():
    # N_22 = √(2·5·0!/4!) = √(10/24); EGM96's C̄22 = 2.43914352398e-6 → C22 = 1.5745e-6
    assert normalisation(2, 2) == pytest.approx(math.sqrt(10 / 24), rel=1e-15)
    assert egm96(12).c[2, 2] == pytest.approx(2.43914352398e-6 * math.sqrt(10 / 24), rel=1e-12)
    assert egm96(12).c.shape == (13, 13)
    with pytest.raises(ValueError, match="degree"):
        egm96(13)
    with pytest.raises(ValueError, match="degree"):
        load("egm2008", 21)
    # EGM2008's C̄20 (Pavlis et al. 2012, tide-free) and its last row as published
    f = load("egm2008", 20)
    assert f.c[2, 0] == pytest.approx(-0.484165143790815e-3 * math.sqrt(5), rel=1e-14)
    assert f.s[20, 20] == pytest.approx(-0.126949126479726e-7 * normalisation(20, 20), rel=1e-14)


def _directions(k: int, seed: int) -> np.ndarray:
    u = np.random.default_rng(seed).normal(size=(k, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _max_normalised_difference(e, g) -> float:
    """max |ΔC̄|, |ΔS̄| of degrees ≥ 3 between two fields of the same degree."""
    d = e.degree
    k = np.array([[normalisation(n, m) if m <= n else 1.0 for m in range(d + 1)]
                  for n in range(d + 1)])  # fmt: skip
    return max(float(np.max(np.abs(a - b)[3:] / k[3:])) for a, b in ((e.c, g.c), (e.s, g.s)))


def _worst_and_biggest(e, g, seed: int, below: int | None = None) -> tuple[float, float]:
    """Over 200 directions at the W3B perigee: the largest |a_e − a_g| and |a_e| (m/s²), of
    the degrees above ``below`` if given, else of the whole field less C20."""
    worst = biggest = 0.0
    for u in _directions(200, seed):
        r = PERIGEE_M * u
        a_e, a_g = acceleration_itrf(r, e), acceleration_itrf(r, g)
        if below is not None:
            a_e = a_e - acceleration_itrf(r, e, degree=below)
            a_g = a_g - acceleration_itrf(r, g, degree=below)
        worst = max(worst, float(np.linalg.norm(a_e - a_g)))
        biggest = max(biggest, float(np.linalg.norm(a_e)))
    return worst, biggest


def _ggm05s():
    text = (REPO_ROOT / "tests" / "data" / "ggm05s_n20.txt").read_text(encoding="ascii")
    return field_of("ggm05s", *read_coefficients(text, 20))


def test_egm2008_degrees_13_to_20_agree_with_ggm05s_at_perigee():
    """Two independent solutions (EGM2008: GRACE + surface gravity + altimetry; GGM05S: GRACE
    alone) agree on every normalised coefficient of degrees 3–20 to 1e-10 (measured 4.9e-11;
    the coefficients' RMS per degree is 2e-8 to 1.5e-6), and give the same acceleration of
    degrees 13–20 at the W3B perigee to 5e-8 m/s² (measured 1.8e-8; one coefficient wrong by
    1e-9 would move it by ≈ 6e-7 m/s² there), while those degrees reach ≈ 1e-4 m/s²: the terms
    a 12×12 field leaves out."""
    e, g = load("egm2008", 20), _ggm05s()
    assert e != g  # different fields: no cached term table shared between them
    assert _max_normalised_difference(e, g) < 1e-10
    worst, biggest = _worst_and_biggest(e, g, 11, below=12)
    assert worst < 5e-8
    assert biggest > 5e-5


def test_egm2008_to_12_agrees_with_egm96_at_perigee():
    """EGM2008 and EGM96 (both tide-free), degrees 3–12: coefficients within 2e-9 of each other
    (measured 1.5e-9: EGM96 predates GRACE), the acceleration at the W3B perigee (C20 left out
    as in the dynamics) within 2e-6 m/s² (measured 1.05e-6), against ≈ 5e-4 m/s² of the
    terms."""
    e, g = load("egm2008", 12), egm96(12)
    assert _max_normalised_difference(e, g) < 2e-9
    worst, biggest = _worst_and_biggest(e, g, 12)
    assert worst < 2e-6
    assert biggest > 3e-4


@pytest.mark.parametrize("r_m", [7.0e6, 1.5e7, 2.5e7, 4.2e7, 1.0e8])
@pytest.mark.parametrize("model, degree", [("egm96", 12), ("egm2008", 20)])
def test_the_truncation_by_radius_leaves_out_only_negligible_degrees(r_m, model, degree):
    """What :meth:`Field.degree_at` leaves out at r is below a few times NEGLIGIBLE_M_S2."""
    from ops_replay.core.geopotential import NEGLIGIBLE_M_S2

    f = load(model, degree)
    worst = 0.0
    for u in np.random.default_rng(7).normal(size=(20, 3)):
        r = r_m * u / np.linalg.norm(u)
        d = f.degree_at(r_m)
        omitted = acceleration_itrf(r, f) - acceleration_itrf(r, f, degree=d)
        worst = max(worst, float(np.linalg.norm(omitted)))
    assert worst <= 10 * NEGLIGIBLE_M_S2
    assert f.degree_at(7.0e6) == degree and f.degree_at(1.0e8) < 5

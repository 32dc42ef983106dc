"""The Earth's gravity field beyond J2: spherical harmonics of EGM2008 to degree and order 20
(the default) or EGM96 to 12.

Coefficients (fully normalised, tide-free; both GM = 3.986004415e14 m³/s², R = 6378136.3 m):

- ``ops_replay/data/egm2008_n20.txt``: EGM2008 (Pavlis et al. 2012, *J. Geophys. Res.* 117,
  B04406), degrees 2–20, made by ``tools/make_field.py`` and checked there and in the tests
  against the independent GRACE-only model GGM05S (``tests/data/ggm05s_n20.txt``);
- ``ops_replay/data/egm96_n12.txt``: EGM96 (Lemoine et al. 1998, NASA/TP-1998-206861),
  degrees 2–12;

de-normalised with
N_nm = √((2 − δ_0m)(2n + 1)(n − m)!/(n + m)!) (Montenbruck & Gill, *Satellite Orbits*, 2000,
Eq. 3.13). The acceleration in the Earth-fixed frame comes from Cunningham's recursions of
V_nm and W_nm (M&G Eqs. 3.29–3.31):

    V_00 = R/r,  W_00 = 0
    V_mm = (2m − 1)(x R/r² V_{m−1,m−1} − y R/r² W_{m−1,m−1})
    W_mm = (2m − 1)(x R/r² W_{m−1,m−1} + y R/r² V_{m−1,m−1})
    V_nm = (2n − 1)/(n − m) · z R/r² V_{n−1,m} − (n + m − 1)/(n − m) · R²/r² V_{n−2,m}

and the partial accelerations of each (n, m) term (M&G Eq. 3.33), summed and scaled by GM/R².
Written here with V + iW as one complex number (the two recursions are the real and imaginary
parts of the same complex one).

Far from the Earth the high degrees vanish as (R/r)ⁿ: :meth:`Field.degree_at` truncates the
sum at the highest degree n whose bound a_n(r) = 2 (n + 1) (GM/r²) (R/r)ⁿ √(2n + 1) σ̄_n (σ̄_n the
RMS of the degree's normalised C̄_nm, S̄_nm; the normalised Legendre functions are below
√(2n + 1) · 2 in size) is at least :data:`NEGLIGIBLE_M_S2` — at the W3B orbit's apogee
(42,200 km) that is degree 7, at its perigee all twenty.

The C20 term is left out of :func:`acceleration_itrf` when ``with_c20`` is false: the orbit
dynamics carry J2 in closed form about the true pole (:mod:`.orbit_dynamics`), so that the
per-term table can switch J2 and the rest of the field off separately.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from importlib import resources

import numpy as np

__all__ = [
    "EGM96_GM_M3_S2",
    "EGM96_R_M",
    "MAX_DEGREE",
    "MODELS",
    "Field",
    "acceleration_itrf",
    "egm96",
    "field_of",
    "load",
    "read_coefficients",
]

EGM96_GM_M3_S2 = 3.986004415e14  # EGM96 and EGM2008 alike
EGM96_R_M = 6378136.3
MODELS = {"egm2008": ("egm2008_n20.txt", 20), "egm96": ("egm96_n12.txt", 12)}
"""Model name → (coefficient file in ``ops_replay.data``, its highest degree)."""
MAX_DEGREE = MODELS["egm96"][1]
NEGLIGIBLE_M_S2 = 1e-12
"""A degree whose bound is below this (m/s²; ½ a t² < 2 m over 16 h) is not summed."""


@dataclass(frozen=True)
class Field:
    """A truncated field: un-normalised C_nm, S_nm as (degree + 1)² tables (row n, column m).
    Two fields are equal (and share cached term tables) when name and degree are."""

    name: str
    degree: int
    gm_m3_s2: float
    r_m: float
    c: np.ndarray = field(repr=False, compare=False)
    s: np.ndarray = field(repr=False, compare=False)
    # r_n (m): beyond it degree n is negligible (module docstring); r_2 = inf
    reach_m: tuple[float, ...] = field(default=(), repr=False, compare=False)

    def degree_at(self, r_m: float) -> int:
        """The highest degree worth summing at radius r (2 ≤ · ≤ ``degree``)."""
        d = 2
        for n in range(3, self.degree + 1):
            if r_m < self.reach_m[n]:
                d = n
        return d

    def terms(self, with_c20: bool) -> tuple[tuple[int, int, float, float], ...]:
        return tuple(
            (n, m, float(self.c[n, m]), float(self.s[n, m]))
            for n in range(2, self.degree + 1)
            for m in range(n + 1)
            if with_c20 or (n, m) != (2, 0)
        )


def normalisation(n: int, m: int) -> float:
    """N_nm of M&G Eq. 3.13: C_nm = N_nm C̄_nm."""
    return math.sqrt((2 - (m == 0)) * (2 * n + 1) * math.factorial(n - m) / math.factorial(n + m))


def read_coefficients(text: str, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Un-normalised C_nm, S_nm to ``degree`` from ``n m C̄ S̄`` rows ('#' lines are notes)."""
    c = np.zeros((degree + 1, degree + 1))
    s = np.zeros((degree + 1, degree + 1))
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        n_s, m_s, c_s, s_s = line.split()
        n, m = int(n_s), int(m_s)
        if n <= degree:
            k = normalisation(n, m)
            c[n, m], s[n, m] = float(c_s) * k, float(s_s) * k
    return c, s


@cache
def load(model: str, degree: int) -> Field:
    """``model`` (a key of :data:`MODELS`) truncated at ``degree``, un-normalised."""
    name, top = MODELS[model]
    if not 2 <= degree <= top:
        raise ValueError(f"{model.upper()} degree: expected 2 to {top} (got {degree})")
    text = resources.files("ops_replay.data").joinpath(name).read_text(encoding="ascii")
    return field_of(model, *read_coefficients(text, degree))


def egm96(degree: int = MAX_DEGREE) -> Field:
    """EGM96 truncated at ``degree`` (2–12), un-normalised."""
    return load("egm96", degree)


def field_of(name: str, c: np.ndarray, s: np.ndarray) -> Field:
    """The :class:`Field` ``name`` of un-normalised tables (GM, R of EGM96/EGM2008), with its
    reach."""
    degree = c.shape[0] - 1
    reach = [math.inf] * (degree + 1)
    for n in range(3, degree + 1):
        sigma = math.sqrt(
            sum((c[n, m] ** 2 + s[n, m] ** 2) / normalisation(n, m) ** 2 for m in range(n + 1))
            / (n + 1)
        )
        k = 2.0 * (n + 1) * EGM96_GM_M3_S2 / EGM96_R_M**2 * math.sqrt(2 * n + 1) * sigma
        # k (R/r)^(n+2) = NEGLIGIBLE  ⇒  r = R (k/NEGLIGIBLE)^(1/(n+2))
        reach[n] = EGM96_R_M * (k / NEGLIGIBLE_M_S2) ** (1.0 / (n + 2))
    return Field(name, degree, EGM96_GM_M3_S2, EGM96_R_M, c, s, tuple(reach))


@cache
def _term_table(f: Field, with_c20: bool):
    return f.terms(with_c20)


def acceleration_itrf(
    r_itrf_m: np.ndarray, f: Field, with_c20: bool = False, degree: int | None = None
) -> np.ndarray:
    """The field's acceleration (m/s², Earth-fixed) at r (Earth-fixed, m), the central term
    (and, unless ``with_c20``, C20) left out, summed to ``degree`` (default: the field's;
    the caller may choose it by :meth:`Field.degree_at`)."""
    x, y, z = float(r_itrf_m[0]), float(r_itrf_m[1]), float(r_itrf_m[2])
    r2 = x * x + y * y + z * z
    top = f.degree if degree is None else min(degree, f.degree)
    R = f.r_m
    rho = R * R / r2
    xy0 = complex(x * R / r2, y * R / r2)
    z0 = z * R / r2
    nmax = top + 1
    # vw[n][m] = V_nm + i W_nm for 0 ≤ m ≤ n ≤ degree + 1
    vw = [[0j] * (nmax + 2) for _ in range(nmax + 2)]
    vw[0][0] = complex(R / math.sqrt(r2), 0.0)
    for m in range(nmax + 1):
        if m > 0:
            vw[m][m] = (2 * m - 1) * xy0 * vw[m - 1][m - 1]
        if m + 1 <= nmax:
            vw[m + 1][m] = (2 * m + 1) * z0 * vw[m][m]
        for n in range(m + 2, nmax + 1):
            vw[n][m] = ((2 * n - 1) * z0 * vw[n - 1][m] - (n + m - 1) * rho * vw[n - 2][m]) / (
                n - m
            )
    ax = ay = az = 0.0
    for n, m, c, s in _term_table(f, with_c20):
        if n > top:
            break
        up = vw[n + 1]
        if m == 0:
            ax -= c * up[1].real
            ay -= c * up[1].imag
            az -= (n + 1) * c * up[0].real
        else:
            fac = (n - m + 1) * (n - m + 2)
            p, q, o = up[m + 1], up[m - 1], up[m]
            ax += 0.5 * ((-c * p.real - s * p.imag) + fac * (c * q.real + s * q.imag))
            ay += 0.5 * ((-c * p.imag + s * p.real) + fac * (-c * q.imag + s * q.real))
            az += (n - m + 1) * (-c * o.real - s * o.imag)
    k = f.gm_m3_s2 / (R * R)
    return np.array([ax * k, ay * k, az * k])

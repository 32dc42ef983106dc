"""Propagation media at a ground station: tropospheric refraction of the elevation and the
tropospheric delay of a range — the two models Orekit applies in its W3B orbit determination
(``AbstractOrbitDetermination``: ``AngularRadioRefractionModifier`` with
``EarthITU453AtmosphereRefraction``, and ``RangeTroposphericDelayModifier`` with
``SaastamoinenModel.getStandardModel()``).

**Refraction** (ITU-R P.834-7, 2015, Eq. 14): the apparent elevation θ = θ₀ + τ₀ with θ₀ the
free-space (geometric) elevation in degrees and h the station height in km,

    τ₀(h, θ₀) = 1 / (1.728 + 0.5411 θ₀ + 0.03723 θ₀² + h (0.1815 + 0.06272 θ₀ + 0.01138 θ₀²)
                     + h² (0.01727 + 0.008288 θ₀))   degrees;

≈ 0.04° at 20° elevation, 0.01° at 60°. Below the elevation where θ₀ + τ₀ is least (the
formula's domain ends there) the value at that point is held, as Orekit does.

**Tropospheric delay** (Saastamoinen 1972, in the form of Hofmann-Wellenhof, Lichtenegger &
Collins, *GPS Theory and Practice*, 5th ed., §6.3.3, Eq. 6.49 and Table 6.1):

    Δ = 0.002277 / cos z · (P + (1255 / T + 0.05) e − B tan² z) + δR    metres,

z the zenith angle, P the pressure (hPa), T the temperature (K), e the partial pressure of water
vapour (hPa), B(h) and δR(h, z) interpolated in Table 6.1. The standard atmosphere of Orekit's
``getStandardModel``: 18 °C, 1013.25 hPa, 50 % relative humidity at sea level, brought to the
station height h (clamped to [0, 5] km) with T = T₀ − 6.5 K/km h, P = P₀ (1 − 2.26e-5 h/m)^5.225,
RH = RH₀ exp(−6.396e-4 h/m), and e = RH · exp(−37.2465 + 0.213166 T − 2.56908e-4 T²)
(the same as Orekit's ``SaastamoinenModel``). ≈ 2.3 m at the zenith, 6.7 m at 20° elevation.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["refraction_rad", "saastamoinen_delay_m"]

_DEG = math.pi / 180.0


def _tau0_deg(el_deg: float, h_km: float) -> float:
    t = el_deg
    return 1.0 / (
        1.728
        + 0.5411 * t
        + 0.03723 * t * t
        + h_km * (0.1815 + 0.06272 * t + 0.01138 * t * t)
        + h_km * h_km * (0.01727 + 0.008288 * t)
    )


def _floor_elevation_deg(h_km: float) -> float:
    """Where θ₀ + τ₀(θ₀) is least (golden-section search on [−6°, 45°])."""
    a, b = -6.0, 45.0
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        c, d = b - g * (b - a), a + g * (b - a)
        if c + _tau0_deg(c, h_km) < d + _tau0_deg(d, h_km):
            b = d
        else:
            a = c
    return 0.5 * (a + b)


_FLOOR: dict[float, float] = {}


def refraction_rad(el_rad: float, h_m: float) -> float:
    """The refraction τ₀ (rad) to add to a geometric elevation (ITU-R P.834-7 Eq. 14)."""
    h_km = h_m / 1000.0
    floor = _FLOOR.get(h_km)
    if floor is None:
        floor = _FLOOR[h_km] = _floor_elevation_deg(h_km)
    el_deg = max(el_rad / _DEG, floor)
    return _tau0_deg(el_deg, h_km) * _DEG


# Hofmann-Wellenhof et al. (2001) Table 6.1: B (hPa) against height (km), and δR (m) against
# zenith angle (deg, rows) and height (km, columns).
_B_H_KM = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0])
_B_HPA = np.array([1.156, 1.079, 1.006, 0.938, 0.874, 0.813, 0.757, 0.654, 0.563])
_DR_Z_DEG = np.array(
    [60.0, 66.0, 70.0, 73.0, 75.0, 76.0, 77.0, 78.0, 78.5, 79.0, 79.5, 79.75, 80.0]
)
_DR_H_KM = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0])
_DR_M = np.array(
    [
        [0.003, 0.003, 0.002, 0.002, 0.002, 0.002, 0.001, 0.001],
        [0.006, 0.006, 0.005, 0.005, 0.004, 0.003, 0.003, 0.002],
        [0.012, 0.011, 0.010, 0.009, 0.008, 0.006, 0.005, 0.004],
        [0.020, 0.018, 0.017, 0.015, 0.013, 0.011, 0.009, 0.007],
        [0.031, 0.028, 0.025, 0.023, 0.021, 0.017, 0.014, 0.011],
        [0.039, 0.035, 0.032, 0.029, 0.026, 0.021, 0.017, 0.014],
        [0.050, 0.045, 0.041, 0.037, 0.033, 0.027, 0.022, 0.018],
        [0.065, 0.059, 0.054, 0.049, 0.044, 0.036, 0.030, 0.024],
        [0.075, 0.068, 0.062, 0.056, 0.051, 0.042, 0.034, 0.028],
        [0.087, 0.079, 0.072, 0.065, 0.059, 0.049, 0.040, 0.033],
        [0.102, 0.093, 0.085, 0.077, 0.070, 0.058, 0.047, 0.039],
        [0.111, 0.101, 0.092, 0.083, 0.076, 0.063, 0.052, 0.043],
        [0.121, 0.110, 0.100, 0.091, 0.083, 0.068, 0.056, 0.047],
    ]
)


def _delta_r_m(z_deg: float, h_km: float) -> float:
    """δR by bilinear interpolation in Table 6.1 (0 below 60°, held beyond 80°)."""
    if z_deg < _DR_Z_DEG[0]:
        return 0.0
    col = np.array([np.interp(h_km, _DR_H_KM, row) for row in _DR_M])
    return float(np.interp(z_deg, _DR_Z_DEG, col))


def saastamoinen_delay_m(
    el_rad: float,
    h_m: float,
    t0_k: float = 291.15,
    p0_hpa: float = 1013.25,
    rh0: float = 0.5,
) -> float:
    """One-way tropospheric delay (m) at elevation ``el_rad`` from a station at height ``h_m``,
    Saastamoinen's model in a standard atmosphere (module docstring)."""
    h = min(max(h_m, 0.0), 5000.0)
    t = t0_k - 6.5e-3 * h
    p = p0_hpa * (1.0 - 2.26e-5 * h) ** 5.225
    rh = rh0 * math.exp(-6.396e-4 * h)
    e = rh * math.exp(-37.2465 + 0.213166 * t - 2.56908e-4 * t * t)
    b = float(np.interp(h / 1000.0, _B_H_KM, _B_HPA))
    z = abs(0.5 * math.pi - el_rad)
    z = min(z, 89.0 * _DEG)  # the formula's 1/cos z: held below 1° elevation
    tz = math.tan(z)
    return 0.002277 / math.cos(z) * (p + (1255.0 / t + 0.05) * e - b * tz * tz) + _delta_r_m(
        z / _DEG, h / 1000.0
    )

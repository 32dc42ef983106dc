"""Ground-station measurements of a satellite: two-way range and azimuth/elevation, as Orekit
models them in its W3B orbit determination (``Range`` two-way, ``AngularAzEl``, with the
``Bias``, ``AngularRadioRefractionModifier`` and ``RangeTroposphericDelayModifier`` modifiers).

Time tags are reception times t_r at the station (UTC). With light time on:

- downlink: the emission time t_e = t_r − τ_d, τ_d = |r_sat(t_e) − r_sta(t_r)| / c, solved by
  fixed-point iteration (three passes converge to < 1 ps at these distances), r_sat(t_e) from
  the state at t_r by r − v τ + ½ a τ² (the omitted third-order term is < 1 mm for τ < 0.15 s);
- uplink (range only): τ_u = |r_sat(t_e) − r_sta(t_e − τ_u)| / c, the station moved with the
  Earth's rotation (:func:`.earth_orientation.itrf_from_eme2000` at that instant);
- range ρ = c (τ_d + τ_u) / 2 (Orekit's two-way ``Range``: half the round trip; Montenbruck &
  Gill §6.2.2, Eq. 6.34), + the station's range bias + the on-board (transponder) bias + the
  tropospheric delay Δ(el) of :func:`.media.saastamoinen_delay_m`;
- az/el: of the vector from the station at t_r to the satellite at t_e, in the station's
  topocentric east-north-up frame (the WGS-84 ellipsoid normal; azimuth from north through
  east), + the station's az and el biases; the elevation + the refraction τ₀(el) of
  :func:`.media.refraction_rad` (ITU-R P.834-7).

With light time off every vector is instantaneous at t_r and ρ = |r_sat − r_sta|.
Partials: ∂ρ/∂r = (û_d + û_u)/2, ∂(az, el)/∂r through the ENU rotation (M&G §7.3.1); the
slow dependence of the light time and of the media corrections on the state is neglected in
the Jacobian (< 1e-6 relative), never in the predicted values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import C_M_S
from .earth_orientation import itrf_from_eme2000
from .media import refraction_rad, saastamoinen_delay_m

__all__ = ["MeasurementTerms", "Prediction", "Station", "predict_azel", "predict_range"]


@dataclass(frozen=True)
class Station:
    """A ground station: its ITRF position and the ENU ← ITRF rotation of its geodetic point."""

    name: str
    r_itrf_m: np.ndarray
    enu_from_itrf: np.ndarray
    h_m: float


@dataclass(frozen=True)
class MeasurementTerms:
    """Which measurement-model terms are on (the per-term table switches them off in turn)."""

    light_time: bool = True
    refraction: bool = True
    troposphere: bool = True


@dataclass(frozen=True)
class Prediction:
    value: np.ndarray  # predicted measurement (1: range m; 2: az, el rad)
    d_r: np.ndarray  # ∂value/∂r_EME2000 (m × 3)
    el_rad: float  # geometric elevation (for the summaries)


class Frames:
    """The EME2000 → ITRF rotation at any instant near a reference one (EOP fixed per call)."""

    def __init__(self, pn: np.ndarray, ut1_utc_s: float, xp_rad: float, yp_rad: float):
        self.pn, self.ut1_utc_s, self.xp, self.yp = pn, ut1_utc_s, xp_rad, yp_rad

    def itrf_from_eme(self, utc_ns: int) -> np.ndarray:
        return itrf_from_eme2000(utc_ns, self.ut1_utc_s, self.xp, self.yp, pn=self.pn)


def _emission(r, v, acc, s_r, light_time: bool):
    if not light_time:
        return r, 0.0
    tau = 0.0
    for _ in range(3):
        r_e = r - v * tau + 0.5 * acc * tau * tau
        d = r_e - s_r
        tau = math.sqrt(d @ d) / C_M_S
    return r - v * tau + 0.5 * acc * tau * tau, tau


def predict_range(
    r, v, acc, t_r_ns: int, st: Station, frames: Frames, terms: MeasurementTerms
) -> Prediction:
    """Two-way range without biases (m) and its partials (module docstring)."""
    m_r = frames.itrf_from_eme(t_r_ns)
    s_r = m_r.T @ st.r_itrf_m
    r_e, tau_d = _emission(r, v, acc, s_r, terms.light_time)
    d_dn = r_e - s_r
    rho_d = math.sqrt(d_dn @ d_dn)
    u_d = d_dn / rho_d
    if terms.light_time:
        tau_u = tau_d
        for _ in range(3):
            t_u = t_r_ns - round((tau_d + tau_u) * 1e9)
            s_u = frames.itrf_from_eme(t_u).T @ st.r_itrf_m
            d_up = r_e - s_u
            tau_u = math.sqrt(d_up @ d_up) / C_M_S
        u_u = d_up / math.sqrt(d_up @ d_up)
        rho = 0.5 * C_M_S * (tau_d + tau_u)
        d_r = 0.5 * (u_d + u_u)
    else:
        rho, d_r = rho_d, u_d
    enu = st.enu_from_itrf @ (m_r @ d_dn)
    el = math.atan2(enu[2], math.hypot(enu[0], enu[1]))
    if terms.troposphere:
        rho += saastamoinen_delay_m(el, st.h_m)
    return Prediction(np.array([rho]), d_r[None, :], el)


def predict_azel(
    r, v, acc, t_r_ns: int, st: Station, frames: Frames, terms: MeasurementTerms
) -> Prediction:
    """Azimuth and elevation without biases (rad), refraction included, and their partials."""
    m_r = frames.itrf_from_eme(t_r_ns)
    s_r = m_r.T @ st.r_itrf_m
    r_e, _ = _emission(r, v, acc, s_r, terms.light_time)
    rot = st.enu_from_itrf @ m_r  # ENU ← EME2000
    e, n, u = rot @ (r_e - s_r)
    h2 = e * e + n * n
    h = math.sqrt(h2)
    rho2 = h2 + u * u
    az = math.atan2(e, n) % (2.0 * math.pi)
    el = math.atan2(u, h)
    d_az = np.array([n, -e, 0.0]) / h2
    d_el = np.array([-e * u, -n * u, h2]) / (rho2 * h)
    el_app = el + (refraction_rad(el, st.h_m) if terms.refraction else 0.0)
    return Prediction(np.array([az, el_app]), np.stack([d_az, d_el]) @ rot, el)

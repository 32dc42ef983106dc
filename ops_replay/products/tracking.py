"""Products of radar tracking (issue #3): measurements, filter estimates with their errors and
consistency statistics, and antenna pointing from the prioritised source.

Arrays are per sample of one station's pass; SI units (m, m/s, rad). Error fields are NaN when
the run has no truth (a recorded capture), and the summary says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Measurements:
    """One radar's slant range, azimuth and elevation at its tracking times."""

    station: str
    t_s: np.ndarray  # (M,) on the 10-Hz grid of flight_time
    range_m: np.ndarray
    az_rad: np.ndarray  # [0, 2π)
    el_rad: np.ndarray
    sigma_range_m: float
    sigma_az_rad: float
    sigma_el_rad: float
    rejected: dict[str, np.ndarray]  # filter name → (M,) bool, gated out by that filter


@dataclass(frozen=True)
class Estimate:
    """One filter's posterior over one station's pass, with errors against the truth."""

    station: str
    filter: str
    t_s: np.ndarray  # (M,)
    r_ecef_m: np.ndarray  # (M, 3)
    v_ecef_m_s: np.ndarray  # (M, 3) Earth-relative
    aer: np.ndarray  # (M, 3) filtered range, az, el (posterior through h())
    aer_sigma: np.ndarray  # (M, 3) 1σ from J P Jᵀ
    aer_err: np.ndarray  # (M, 3) filtered − true (az wrapped)
    pos_err_m: np.ndarray  # (M,) |r̂ − r|
    pos_sigma_m: np.ndarray  # (M,) sqrt(trace P_pos): 1σ of the position error norm
    vel_err_m_s: np.ndarray
    vel_sigma_m_s: np.ndarray
    los_err_m: np.ndarray  # (M,) position error along the line of sight (signed)
    cross_err_m: np.ndarray  # (M,) position error across it (norm)
    nis: np.ndarray  # (M,) NaN at the initial step
    nees_pos: np.ndarray  # (M,)
    nees: np.ndarray  # (M,) full state (the filter's own states)
    accepted: np.ndarray  # (M,) bool
    residual: np.ndarray  # (M, 3) innovation in the filter's measurement space
    pos_cov_enu_m2: np.ndarray  # (M, 3, 3) position covariance in the radar's ENU frame
    dof_state: int  # number of states entering ``nees``
    # (M, 6, 6) covariance of (r_ecef_m, v_ecef_m_s) — ECEF position and Earth-relative
    # velocity — from the filter's own posterior through the Jacobian of its state → ECEF
    # transform (pipeline.tracking.ecef_state_covariance); None where not computed.
    cov_ecef: np.ndarray | None = None


@dataclass(frozen=True)
class PointingTrack:
    """Antenna pointing of one station by one real-time chain's priority logic (paper §2)."""

    station: str
    chain: str  # e.g. "chain1"
    t_s: np.ndarray  # (K,) samples while the vehicle is above the station's mask
    source: np.ndarray  # (K,) str: the selected source, e.g. "radar:SHIP_FIJI:ekf", "gains_j2"
    az_rad: np.ndarray
    el_rad: np.ndarray
    range_m: np.ndarray
    az_rate_rad_s: np.ndarray
    el_rate_rad_s: np.ndarray
    range_rate_m_s: np.ndarray
    err_rad: np.ndarray  # (K,) angle to the true line of sight


@dataclass(frozen=True)
class TrackingProducts:
    measurements: list[Measurements]
    estimates: list[Estimate]
    pointing: list[PointingTrack]
    has_truth: bool = True

"""Products: the one contract between the pipeline and the sinks.

The pipeline fills these frozen dataclasses from the numeric core; the sinks (Rerun, Parquet
tables, summary.json) read them and nothing else. A sink never imports the pipeline or the
scenario layer.

Conventions: SI units inside (m, m/s, rad, s); ``t_s`` is flight time in seconds since
lift-off; absolute instants are integer nanoseconds since the Unix epoch (UTC, ``*_utc_ns``).
Arrays of vectors are shaped (N, 3). ECEF is the Earth-fixed frame, ECI the quasi-inertial
true-of-date frame fixed at lift-off (see ``ops_replay.core.frames``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .summary import CoastSummary

__all__ = [
    "CoastProducts",
    "Event",
    "Extrapolation",
    "LookAngles",
    "PointingError",
    "RunInfo",
    "StationGeometry",
    "StationTrack",
    "Trajectory",
    "Window",
]


@dataclass(frozen=True)
class RunInfo:
    """Identity of one run: which scenario, which seed, which epoch."""

    scenario_name: str
    scenario_hash: str  # sha256 hex of the scenario file's bytes
    seed: int
    liftoff_utc_ns: int  # lift-off instant, ns since 1970-01-01T00:00:00Z (UTC)
    study: str  # the scenario's study (a name in ops_replay.studies)
    description: str = ""
    # The lift-off ECI frame (pslv_coast; see ops_replay.core.frames): ECEF = R3(θ₀ + ω t) ECI,
    # θ₀ the sidereal angle ``sidereal_angle`` ("gmst" | "gast") at lift-off. None: not known
    # (a study without that frame); the orbit products (sinks.ccsds_orbits) need them.
    sidereal_angle: str = "gmst"
    theta0_rad: float | None = None
    earth_rate_rad_s: float | None = None
    mu_m3_s2: float | None = None  # the scenario's GM (OPM Keplerian elements)


@dataclass(frozen=True)
class Trajectory:
    """A sampled vehicle trajectory (the simulation's truth)."""

    t_s: np.ndarray  # (N,) flight time since lift-off
    r_ecef_m: np.ndarray  # (N, 3)
    v_ecef_m_s: np.ndarray  # (N, 3) velocity relative to the rotating Earth
    r_eci_m: np.ndarray  # (N, 3)
    v_eci_m_s: np.ndarray  # (N, 3) inertial velocity
    lat_deg: np.ndarray  # (N,) geodetic latitude, WGS-84
    lon_deg: np.ndarray  # (N,) longitude, -180..180
    alt_m: np.ndarray  # (N,) height above the WGS-84 ellipsoid
    model: str = "j2_drag"  # dynamics model that produced it

    @property
    def speed_inertial_m_s(self) -> np.ndarray:
        return np.linalg.norm(self.v_eci_m_s, axis=1)


@dataclass(frozen=True)
class Extrapolation:
    """One TRAJEX run: a navigation chain's start state stepped by one series model."""

    chain: str  # "ins" | "gains" | "truth_start"
    model: str  # "two_body" | "j2"
    t_s: np.ndarray  # (N,) same grid as the truth
    r_ecef_m: np.ndarray  # (N, 3)
    v_ecef_m_s: np.ndarray  # (N, 3)
    err_m: np.ndarray  # (N,) |r_extrapolated - r_truth|


@dataclass(frozen=True)
class StationTrack:
    """A station or ship terminal, with its (possibly moving) position on the truth grid."""

    id: str  # fixed identifier, e.g. "SHIP_FIJI"
    name: str  # display name
    kind: str  # "ground" | "ship"
    lat_deg: np.ndarray  # (N,) geodetic latitude at each truth sample
    lon_deg: np.ndarray  # (N,)
    height_m: np.ndarray  # (N,) antenna height above the ellipsoid
    r_ecef_m: np.ndarray  # (N, 3)
    mask_deg: float = 0.0  # elevation mask used for visibility

    @property
    def moving(self) -> bool:
        return bool(np.ptp(self.r_ecef_m, axis=0).max() > 0.0)


@dataclass(frozen=True)
class LookAngles:
    """Geometric look angles from one station to the truth (no refraction)."""

    station: str
    t_s: np.ndarray  # (N,)
    az_rad: np.ndarray  # (N,) 0..2π, from north through east
    el_rad: np.ndarray  # (N,) geometric, from the ellipsoid normal
    range_m: np.ndarray  # (N,)
    az_rate_rad_s: np.ndarray  # (N,)
    el_rate_rad_s: np.ndarray  # (N,)
    range_rate_m_s: np.ndarray  # (N,)
    visible: np.ndarray  # (N,) bool, elevation above the station's mask


@dataclass(frozen=True)
class Window:
    """One visibility window (AOS..LOS) of a station, edges refined below the sample."""

    station: str
    aos_s: float
    los_s: float
    aos_truncated: bool  # the window was already open at the start of the span
    los_truncated: bool  # the window was still open at the end of the span
    max_el_deg: float
    t_max_el_s: float
    min_range_m: float
    t_min_range_s: float


@dataclass(frozen=True)
class StationGeometry:
    """The stations along one trajectory: their tracks, look angles and visibility windows."""

    tracks: list[StationTrack]
    looks: list[LookAngles]
    windows: list[Window]


@dataclass(frozen=True)
class PointingError:
    """Antenna pointing error of one station if pointed from one extrapolation."""

    station: str
    chain: str
    model: str
    t_s: np.ndarray  # (M,) samples where the truth is visible from the station
    az_err_rad: np.ndarray  # (M,) wrapped to -π..π
    el_err_rad: np.ndarray  # (M,)
    angle_rad: np.ndarray  # (M,) angle between the true and the extrapolated line of sight


@dataclass(frozen=True)
class Event:
    """A mission or station event for the text log."""

    t_s: float
    name: str  # short code, e.g. "PS4_IGNITION", "AOS", "LOS"
    text: str  # human-readable line
    level: str = "INFO"  # Rerun TextLog level: "INFO", "WARN", ...
    station: str | None = None


@dataclass(frozen=True)
class CoastProducts:
    """Everything one PSLV-C25 coast run produces."""

    info: RunInfo
    truth: Trajectory
    extrapolations: list[Extrapolation]
    stations: list[StationTrack]
    look_angles: list[LookAngles]
    windows: list[Window]
    pointing: list[PointingError]
    events: list[Event]
    summary: CoastSummary
    tracking: Any = None  # products.tracking.TrackingProducts when the scenario tracks (#3)

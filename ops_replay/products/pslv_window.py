"""Products of the PSLV-C25 launch-window study (issue #6): the contract between its pipeline
and its sinks.

SI inside (s, m, rad, kg); ``t_s`` is flight time since each day's lift-off; absolute instants
are integer nanoseconds since the Unix epoch (UTC, ``*_utc_ns``). Vectors are (N, 3): ECI is
the true-of-date frame fixed at that day's lift-off, ECEF the Earth-fixed frame (see
:mod:`ops_replay.core.frames`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .summary import WindowSummary

from . import RunInfo

__all__ = [
    "DayFlight",
    "EventCoverage",
    "OrbitElements",
    "ShipPlacement",
    "StationPass",
    "WindowProducts",
]

EVENTS = ("ignition", "separation")


@dataclass(frozen=True)
class OrbitElements:
    """Osculating elements of one state, in the named frame ("tod": true-of-date at lift-off)."""

    frame: str
    perigee_height_m: float
    apogee_height_m: float
    a_m: float
    e: float
    i_rad: float
    raan_rad: float
    argp_rad: float
    nu_rad: float


@dataclass(frozen=True)
class DayFlight:
    """One launch day: the solved ignition, the burn, cut-off and separation, the trajectory."""

    date: str  # ISO date
    liftoff_utc_ns: int
    theta0_rad: float
    required_aop_rad: float
    t_burnout_s: float
    t_ignition_s: float
    t_cutoff_s: float
    t_separation_s: float
    mass_cutoff_kg: float
    ideal_dv_m_s: float
    cutoff: OrbitElements
    separation: OrbitElements
    cutoff_other_frame: OrbitElements  # the cut-off in the other frame (gcrs ↔ tod)
    perigee_in_tolerance: bool
    root_evaluations: int
    # Sub-vehicle points (geodetic, degrees) and height of the events.
    ignition_lat_deg: float
    ignition_lon_deg: float
    ignition_alt_m: float
    separation_lat_deg: float
    separation_lon_deg: float
    separation_alt_m: float
    # The trajectory from burn-out to separation + post_separation_s.
    t_s: np.ndarray
    r_eci_m: np.ndarray
    v_eci_m_s: np.ndarray
    r_ecef_m: np.ndarray
    v_ecef_m_s: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    alt_m: np.ndarray
    mass_kg: np.ndarray
    thrust_dir_eci: np.ndarray  # unit vectors while burning, zero otherwise
    thrust_dir_ecef: np.ndarray  # the same inertial direction on ECEF axes (rotation only)

    def event_time_s(self, event: str) -> float:
        return self.t_ignition_s if event == "ignition" else self.t_separation_s


@dataclass(frozen=True)
class ShipPlacement:
    """One ship's candidate grid, its per-event worst-day figures and the chosen position."""

    ship: str
    events: tuple[str, ...]
    criterion: str
    min_elevation_rad: float
    n_lat: int
    n_lon: int
    lat_deg: np.ndarray  # (N,)
    lon_deg: np.ndarray  # (N,)
    height_m: float
    # Per event (keys of ``events``): worst-day figures over the window, (N,) each.
    worst_el_rad: dict[str, np.ndarray]
    worst_el_day: dict[str, np.ndarray]  # index of the worst day
    worst_range_m: dict[str, np.ndarray]
    worst_margin_before_s: dict[str, np.ndarray]  # NaN: below the mask on some day
    worst_margin_after_s: dict[str, np.ndarray]
    feasible: np.ndarray  # (N,) every event above the mask on every day
    score: np.ndarray  # (N,) the criterion's worst-day figure (larger is better)
    chosen: int
    sees_every_day: bool  # the chosen candidate sees all its events above the mask every day
    meets_constraints: bool  # that, and the ships' max separation (when given)
    track: np.ndarray | None = None  # (D,) candidate per day when the ship repositions
    # The scenario's ocean box (lat_min, lat_max, lon_min, lon_max) in degrees; lon_max < lon_min:
    # eastwards through 180°. None when not known (products built without a scenario).
    box_deg: tuple[float, float, float, float] | None = None

    def index_on_day(self, day_index: int) -> int:
        """The candidate the ship sits on during that launch day."""
        return int(self.track[day_index]) if self.track is not None else self.chosen

    @property
    def chosen_lat_deg(self) -> float:
        return float(self.lat_deg[self.chosen])

    @property
    def chosen_lon_deg(self) -> float:
        return float(self.lon_deg[self.chosen])


@dataclass(frozen=True)
class EventCoverage:
    """One day × ship × event, at the chosen position, refined on the dense trajectory."""

    date: str
    day_index: int
    ship: str
    event: str
    ship_lat_deg: float  # where the ship sits that day
    ship_lon_deg: float
    t_event_s: float
    el_rad: float
    range_m: float
    az_rad: float
    visible: bool  # above the ships' mask
    margin_before_s: float  # NaN when not visible
    margin_after_s: float
    before_saturated: bool  # the pass began before the searched segment (margin is a bound)
    after_saturated: bool


@dataclass(frozen=True)
class StationPass:
    """A reference station's pass on the reference day (visibility mask of the scenario)."""

    station: str
    aos_s: float
    los_s: float
    aos_truncated: bool
    los_truncated: bool
    max_el_deg: float
    t_max_el_s: float
    el_at_ignition_deg: float
    el_at_separation_deg: float


@dataclass(frozen=True)
class WindowProducts:
    info: RunInfo
    days: list[DayFlight]
    reference_day: int  # index into days (-1: none)
    ships: list[ShipPlacement]
    coverage: list[EventCoverage]
    passes: list[StationPass]
    summary: WindowSummary

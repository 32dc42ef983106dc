"""The PSLV-C25 launch-window study (issue #6): ``study = "pslv_window"``.

PS4 burn to injection and separation, one solved trajectory per launch day (the day's required
argument of perigee), and the placement of the two ship terminals. Validated once by
:func:`ops_replay.scenario.load_scenario` (registered in :data:`.loading.STUDIES`), with the
rules of the other studies: frozen models, unknown keys rejected, strict numbers, units in the
field names, one-line errors naming file, field and what was expected.

The file carries its own copy of the coast data it needs (constants, burn-out state, lift-off,
stations), by value: the study does not depend on the coast scenario changing under it.
"""

from __future__ import annotations

from datetime import UTC, date, datetime, time, timedelta
from typing import Annotated, Any, Literal, Self

from pydantic import Field, field_validator, model_validator

from ..core.timescales import utc_ns
from .fields import (
    Angle360,
    Latitude,
    Longitude,
    MaskDeg,
    Number,
    Positive,
    ScenarioFile,
    ScenarioTable,
    StationId,
    at_most,
    check_count,
    parse_date,
    reject_duplicates,
    wrap_lon_deg,
)
from .messages import expected
from .pslv_coast import (
    MAX_STATIONS,
    Burnout,
    Constants,
    Epoch,
    FlightTime,
    Height,
    StationSpec,
    Visibility,
)

MAX_DAYS = 30
"""The most launch days of a window study (a [window] span or a [[days]] list); the bundled
window has 23. Each day costs about 0.2 s of run time (its ignition solved and flown): a run
of 366 days had taken over 4 minutes (the fuzz suite runs a scenario at each bound, issue
#12)."""
MAX_CELLS = 40_000
"""The most grid cells of one ship box ((lat span / grid_step_deg + 1) × (lon span / … + 1));
the bundled boxes have 13,534 and 19,096. About 0.1 ms each besides the days' search."""
MAX_CELL_DAYS = 1_000_000
"""The most (cell, day) pairs of the grid search over every box (the bundled: 750,490). Timed
(README, "Scenario bounds"): a run at the bound takes about 1.3 × the bundled window's time,
2 × with the most samples around each event (MAX_EVENT_SAMPLES); validate, under 1 s."""
MAX_TRAJECTORY_SAMPLES = 1_000_000
"""The most trajectory samples of all days together (days × (separation or the end of the
ignition search, whichever is later, + post_separation_s − the burn-out time) / sample_step_s);
the bundled window has 71,760. About 5 µs and 0.5 kB each."""
MAX_EVENT_SAMPLES = 901
"""The most samples of the grid search's window around each event (2 × margin_window_s /
ships.sample_step_s + 1); the bundled window has 451 (±900 s at 4 s)."""

__all__ = [
    "BurnSpec",
    "DaySpec",
    "PslvWindowScenario",
    "ShipBox",
    "ShipsSpec",
    "WindowDynamics",
    "WindowSpan",
]

EventName = Literal["ignition", "separation"]


def _parse_date(value: Any) -> date:
    return parse_date(value, "2013-11-05")


def _parse_time(value: Any) -> time:
    form = "a UTC time of day like 09:08:00"
    if isinstance(value, time):
        return value
    if isinstance(value, str):
        try:
            return time.fromisoformat(value)
        except ValueError:
            raise expected(form) from None
    raise expected(form)


class WindowDynamics(ScenarioTable):
    j2: Annotated[bool, Field(strict=True)]
    drag: Annotated[bool, Field(strict=True)]
    ballistic_coefficient_m2_kg: Annotated[Number, Field(ge=0), at_most(1.0, "m²/kg")]
    rtol: Annotated[Number, Field(gt=0, lt=1e-3)]
    atol_m: Annotated[Positive, at_most(1000, "m")]


class WindowBurnout(Burnout):
    """The PS3 burn-out state, held fixed in the Earth frame on every day."""

    t_s: FlightTime


class BurnSpec(ScenarioTable):
    """PS4 as a finite burn (reconstructions, not published values: see the scenario file)."""

    thrust_n: Annotated[Positive, at_most(1e8, "N")]
    isp_s: Annotated[Positive, at_most(1000, "s")]
    mass_kg: Annotated[Positive, at_most(1e7, "kg")]
    target_apogee_height_km: Annotated[Positive, at_most(1e6, "km")]
    target_perigee_height_km: Annotated[Positive, at_most(1e6, "km")]  # checked, not imposed
    perigee_tolerance_km: Annotated[Positive, at_most(1e4, "km")]
    separation_s: FlightTime
    separation_mode: Literal["fixed_delay", "fixed_time"]
    ignition_search_min_s: FlightTime
    ignition_search_max_s: FlightTime
    aop_tolerance_deg: Annotated[Number, Field(gt=0, le=0.01)]
    sample_step_s: Annotated[Number, Field(gt=0, le=10)]
    post_separation_s: Annotated[Number, Field(ge=0, le=3600)]

    @model_validator(mode="after")
    def _order(self) -> Self:
        if not self.ignition_search_max_s > self.ignition_search_min_s:
            raise expected(
                f"a time after ignition_search_min_s = {self.ignition_search_min_s!r} s",
                "ignition_search_max_s",
                got=self.ignition_search_max_s,
            )
        if not self.separation_s > self.ignition_search_min_s:
            raise expected(
                f"a time after ignition_search_min_s = {self.ignition_search_min_s!r} s",
                "separation_s",
                got=self.separation_s,
            )
        if self.aop_tolerance_deg < 1e-10:
            raise expected(
                "a tolerance >= 1e-10 deg", "aop_tolerance_deg", got=self.aop_tolerance_deg
            )
        return self

    def samples_per_day(self, burnout_s: float) -> float:
        """The trajectory samples of one day: from burn-out to separation (or the end of the
        ignition search, whichever is later) + post_separation_s, at sample_step_s."""
        end = max(self.separation_s, self.ignition_search_max_s) + self.post_separation_s
        return (end - burnout_s) / self.sample_step_s


class ElementsSpec(ScenarioTable):
    """The frame of the elements (and of the required AOP): "tod", true-of-date at lift-off
    (the lift-off ECI frame), or "gcrs" (IAU-76/80 reduction, :mod:`ops_replay.core.precession`)."""

    frame: Literal["tod", "gcrs"]
    tt_minus_utc_s: Annotated[Number, Field(ge=32.184, le=120)]


class DaySpec(ScenarioTable):
    """One launch day: its date, the required AOP and (optionally) its lift-off time."""

    date: date
    aop_deg: Angle360
    liftoff_time_utc: time | None = None

    @field_validator("date", mode="before")
    @classmethod
    def _day(cls, value: Any) -> date:
        return _parse_date(value)

    @field_validator("liftoff_time_utc", mode="before")
    @classmethod
    def _tod(cls, value: Any) -> time | None:
        return None if value is None else _parse_time(value)


class WindowSpan(ScenarioTable):
    """Every day from first_date to last_date; the required AOP piecewise linear in the date
    through (first, aop_first), (reference, aop_reference), (last, aop_last) — an assumption."""

    first_date: date
    last_date: date
    reference_date: date
    aop_first_deg: Angle360
    aop_reference_deg: Angle360
    aop_last_deg: Angle360

    @field_validator("first_date", "last_date", "reference_date", mode="before")
    @classmethod
    def _day(cls, value: Any) -> date:
        return _parse_date(value)

    @model_validator(mode="after")
    def _order(self) -> Self:
        if not self.first_date < self.reference_date < self.last_date:
            raise expected(
                f"a date after first_date = {self.first_date} with reference_date strictly "
                "between them",
                "last_date",
                got=str(self.last_date),
            )
        check_count(
            (self.last_date - self.first_date).days + 1,
            MAX_DAYS,
            "launch days (first_date to last_date)",
            "last_date",
            got=str(self.last_date),
        )
        return self

    def days(self) -> list[tuple[date, float]]:
        out = []
        n = (self.last_date - self.first_date).days
        for k in range(n + 1):
            d = self.first_date + timedelta(days=k)
            if d <= self.reference_date:
                span = (self.reference_date - self.first_date).days
                f = (d - self.first_date).days / span
                aop = self.aop_first_deg + f * (self.aop_reference_deg - self.aop_first_deg)
            else:
                span = (self.last_date - self.reference_date).days
                f = (d - self.reference_date).days / span
                aop = self.aop_reference_deg + f * (self.aop_last_deg - self.aop_reference_deg)
            out.append((d, aop))
        return out


class ShipBox(ScenarioTable):
    """One ship terminal: the events it must see and the ocean box it may sit in."""

    id: StationId
    events: Annotated[
        list[EventName],
        Field(min_length=1, description="a non-empty list from 'ignition', 'separation'"),
    ]
    lat_min_deg: Latitude
    lat_max_deg: Latitude
    lon_min_deg: Longitude
    lon_max_deg: Longitude
    height_m: Height

    @field_validator("lon_min_deg", "lon_max_deg")
    @classmethod
    def _lon(cls, lon: float) -> float:
        return wrap_lon_deg(lon)

    @field_validator("events")
    @classmethod
    def _distinct(cls, items: list[str]) -> list[str]:
        reject_duplicates(items, "an event")
        return items

    @model_validator(mode="after")
    def _box(self) -> Self:
        if not self.lat_max_deg > self.lat_min_deg:
            raise expected(
                f"a latitude above lat_min_deg = {self.lat_min_deg!r}",
                "lat_max_deg",
                got=self.lat_max_deg,
            )
        return self

    def lon_span_deg(self) -> float:
        """The box's width in longitude, east from lon_min_deg to lon_max_deg (across 180°
        when lon_max_deg < lon_min_deg)."""
        return (self.lon_max_deg - self.lon_min_deg) % 360.0


class ShipsSpec(ScenarioTable):
    grid_step_deg: Annotated[Number, Field(gt=0, le=5)]
    min_elevation_deg: MaskDeg
    max_separation_km: Positive | None = None
    criterion: Literal["elevation", "slant_range", "margin_before", "margin_after", "margin"]
    margin_window_s: Annotated[Number, Field(gt=0, le=3600)]
    reposition: Annotated[bool, Field(strict=True)]
    transit_speed_kn: Positive | None = None
    sample_step_s: Annotated[Number, Field(gt=0, le=30)]
    terminals: Annotated[
        list[ShipBox],
        Field(min_length=1, max_length=2, description="one or two [[ships.terminals]] tables"),
    ]

    @field_validator("terminals")
    @classmethod
    def _unique(cls, items: list[ShipBox]) -> list[ShipBox]:
        reject_duplicates([t.id for t in items], "a ship id")
        return items

    @model_validator(mode="after")
    def _speed(self) -> Self:
        if self.reposition and self.transit_speed_kn is None:
            raise expected("a transit speed when reposition = true", "transit_speed_kn", got=None)
        if self.sample_step_s < 0.01:
            raise expected("a step >= 0.01 s", "sample_step_s", got=self.sample_step_s)
        check_count(
            2 * (self.margin_window_s // self.sample_step_s) + 1,
            MAX_EVENT_SAMPLES,
            "samples around each event of the grid search (2 x margin_window_s / "
            "sample_step_s + 1)",
            "sample_step_s",
            got=self.sample_step_s,
        )
        for i, box in enumerate(self.terminals):
            check_count(
                self.cells(box),
                MAX_CELLS,
                "grid cells per box ((lat span / grid_step_deg + 1) x (lon span / "
                "grid_step_deg + 1))",
                "terminals",
                i,
                "lon_max_deg",
                got=box.lon_max_deg,
            )
        return self

    def cells(self, box: ShipBox) -> float:
        """The number of grid cells of ``box`` at this grid step (an estimate, ±1 a side)."""
        step = self.grid_step_deg
        lat = (box.lat_max_deg - box.lat_min_deg) / step + 1
        lon = box.lon_span_deg() / step + 1
        return lat * lon


class PslvWindowScenario(ScenarioFile):
    epoch: Epoch
    constants: Constants
    dynamics: WindowDynamics
    burnout_state: WindowBurnout
    burn: BurnSpec
    elements: ElementsSpec
    window: WindowSpan | None = None
    days: (
        Annotated[
            list[DaySpec],
            Field(max_length=MAX_DAYS, description="a list of at most 30 [[days]] tables"),
        ]
        | None
    ) = None
    ships: ShipsSpec
    stations: Annotated[
        list[StationSpec],
        Field(
            default_factory=list,
            max_length=MAX_STATIONS,
            description="a list of at most 100 [[stations]]",
        ),
    ]
    visibility: Visibility
    reference_stations: Annotated[
        list[StationId], Field(default_factory=list, max_length=MAX_STATIONS)
    ]

    @field_validator("days")
    @classmethod
    def _distinct_days(cls, days: list[DaySpec] | None) -> list[DaySpec] | None:
        if days is not None:
            if not days:
                raise expected("at least one [[days]] table")
            reject_duplicates([d.date for d in days], "a date")
        return days

    @model_validator(mode="after")
    def _checks(self) -> Self:
        if (self.window is None) == (self.days is None):
            given = [k for k in ("window", "days") if getattr(self, k) is not None]
            raise expected("exactly one of [window] and [[days]]", "window", got=given)
        if not self.burnout_state.t_s < self.burn.ignition_search_min_s:
            raise expected(
                f"a burn-out time before burn.ignition_search_min_s = "
                f"{self.burn.ignition_search_min_s!r} s",
                "burnout_state",
                "t_s",
                got=self.burnout_state.t_s,
            )
        n_days = len(self.days) if self.days is not None else len(self.window.days())  # type: ignore[union-attr]
        check_count(
            self.burn.samples_per_day(self.burnout_state.t_s) * n_days,
            MAX_TRAJECTORY_SAMPLES,
            "trajectory samples of all launch days (days x (separation_s + "
            "post_separation_s - burnout_state.t_s) / sample_step_s)",
            "burn",
            "sample_step_s",
            got=self.burn.sample_step_s,
        )
        check_count(
            sum(self.ships.cells(b) for b in self.ships.terminals) * n_days,
            MAX_CELL_DAYS,
            "grid cells x launch days of the ship search",
            "ships",
            "grid_step_deg",
            got=self.ships.grid_step_deg,
        )
        dates = [d for d, _, _ in self.launch_days()]
        if (
            self.burn.separation_mode == "fixed_delay"
            and self.epoch.liftoff_utc.date() not in dates
        ):
            raise expected(
                "a launch day on the epoch's date (fixed_delay times separation from that day)",
                "burn",
                "separation_mode",
                got=self.burn.separation_mode,
            )
        ids = [s.id for s in self.stations]
        _check_ids(ids)
        for i, sid in enumerate(self.reference_stations):
            if sid not in ids:
                raise expected(
                    f"one of the scenario's station ids {', '.join(ids) or '(none)'}",
                    "reference_stations",
                    i,
                    got=sid,
                )
        return self

    def launch_days(self) -> list[tuple[date, float, int]]:
        """(date, required AOP in degrees, lift-off UTC ns) for every launch day, in order.
        A day without its own lift-off time takes the reference epoch's time of day."""
        tod = self.epoch.liftoff_utc.timetz().replace(tzinfo=None)
        rows = (
            [(d.date, d.aop_deg, d.liftoff_time_utc) for d in self.days]
            if self.days is not None
            else [(d, a, None) for d, a in self.window.days()]  # type: ignore[union-attr]
        )
        out = []
        for d, aop, t in rows:
            when = datetime.combine(d, t or tod, tzinfo=UTC)
            out.append((d, float(aop), utc_ns(when)))
        return sorted(out)


def _check_ids(ids: list[str]) -> None:
    seen: dict[str, int] = {}
    for i, sid in enumerate(ids):
        if sid in seen:
            raise expected(
                f"a station id not already used by stations[{seen[sid]}]",
                "stations",
                i,
                "id",
                got=sid,
            )
        seen[sid] = i

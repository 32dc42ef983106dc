"""The KALPANA-1 launch-window (ESSCAN) scenario: ``study = "kalpana1_window"``.

Validated once by :func:`ops_replay.scenario.load_scenario` (registered in
:data:`.loading.STUDIES`); the same rules as the PSLV scenario: frozen models, unknown keys
rejected, strict numbers, units in the field names, one-line errors naming file, field and
what was expected.

Reference for the values: Kiran et al., "Launch window analysis for KALPANA-1",
IAC-05-C1.7.01, and issue #4 (what the paper leaves open, fitted to its numbers).
"""

from __future__ import annotations

import math
from datetime import date, datetime
from typing import Annotated, Any, Literal, Self

from pydantic import Field, field_validator, model_validator

from .fields import (
    EARTH_MU_RANGE,
    EARTH_RADIUS_RANGE_M,
    POLAR_RADIUS_M,
    Angle360,
    Flag,
    Integer,
    Number,
    Positive,
    ScenarioFile,
    ScenarioTable,
    Text,
    Vector3,
    at_most,
    check_count,
    check_norm,
    parse_date,
    parse_utc,
    unique_by,
)
from .messages import expected

__all__ = [
    "AmfSpec",
    "CaseSpec",
    "ConstraintSpec",
    "EarthFixedInjection",
    "EclipseSpec",
    "ElementsInjection",
    "InclinationSpec",
    "InjectionSpec",
    "KalpanaScenario",
    "SensorSpec",
    "SpacecraftSpec",
    "StateInjection",
    "YearScanSpec",
]


MAX_CANDIDATES = 100_000
"""The most candidate launch times of the year scan (days × search span / candidate_step_min);
the bundled scans have 33,215."""
MAX_SENSOR_SAMPLES = 40_000_000
"""The most Earth-sensor samples of the year scan: candidates × (the orbital period + the
eclipse search, 2 × search_half_span_min) / sensor.step_s — each candidate is sampled from
injection to its first apogee and around its next perigee. The bundled scan has 28 million
(about 5 s of run time); 200,000 candidates or a 1 s step had taken minutes (issue #12)."""
MAX_LIST = 100
MAX_RADIUS_KM = 1e5
"""No orbit reaches beyond 100,000 km (2.4 × the geostationary radius): a transfer orbit's
period, hence the year scan's samples and memory, grows with it (1,000,000 km had needed
1.5 GB)."""
MIN_RADIUS_KM = POLAR_RADIUS_M / 1000.0


def _parse_utc(value: Any) -> datetime:
    return parse_utc(value, "2002-03-21T10:38:00Z")


def _parse_date(value: Any) -> date:
    return parse_date(value, "2002-03-21")


AngleSigned = Annotated[
    Number, Field(ge=-360, le=360, description="an angle in [-360, 360] degrees")
]
Inclination = Annotated[Number, Field(ge=0, le=180, description="an inclination in [0, 180] deg")]
Name = Annotated[
    Text,
    Field(pattern=r"^[a-z0-9_]+$", description="a name of lower-case letters, digits and _"),
]


# --- injection: three ways to state it -----------------------------------------------------


class EarthFixedInjection(ScenarioTable):
    """The paper's injection: perigee height, apogee radius, inclination; the launch trajectory
    fixed in the Earth frame, so RAAN = GAST(t_inj) + raan_minus_gast_deg (issue #4; GAST, the
    apparent sidereal angle, puts the node in the frame of the apparent Sun)."""

    perigee_height_km: Annotated[Positive, at_most(1e5, "km")]
    apogee_radius_km: Annotated[Positive, at_most(MAX_RADIUS_KM, "km")]
    inclination_deg: Inclination
    arg_perigee_deg: Angle360
    mean_anomaly_deg: Angle360
    raan_minus_gast_deg: AngleSigned

    @model_validator(mode="after")
    def _above_perigee(self) -> Self:
        perigee_km = MIN_RADIUS_KM + self.perigee_height_km
        if not self.apogee_radius_km >= perigee_km:
            raise expected(
                f"an apogee radius >= the perigee's, about {perigee_km:.0f} km "
                "(polar radius + perigee_height_km)",
                "apogee_radius_km",
                got=self.apogee_radius_km,
            )
        return self


class ElementsInjection(ScenarioTable):
    """Six classical elements at an epoch; later launches keep RAAN − GAST(epoch)."""

    epoch_utc: datetime
    semi_major_axis_km: Annotated[Positive, at_most(MAX_RADIUS_KM, "km")]
    eccentricity: Annotated[Number, Field(ge=0, lt=1, description="an eccentricity in [0, 1)")]
    inclination_deg: Inclination
    raan_deg: Angle360
    arg_perigee_deg: Angle360
    mean_anomaly_deg: Angle360

    @field_validator("epoch_utc", mode="before")
    @classmethod
    def _utc(cls, value: Any) -> datetime:
        return _parse_utc(value)

    @model_validator(mode="after")
    def _above_surface(self) -> Self:
        perigee_km = self.semi_major_axis_km * (1.0 - self.eccentricity)
        if not perigee_km >= MIN_RADIUS_KM:
            raise expected(
                f"a perigee radius a (1 - e) >= {MIN_RADIUS_KM:.0f} km (the Earth's polar "
                f"radius; this gives {perigee_km:.6g} km)",
                "semi_major_axis_km",
                got=self.semi_major_axis_km,
            )
        return self


class StateInjection(ScenarioTable):
    """An ECI (true equator and equinox of date) state vector at an epoch."""

    epoch_utc: datetime
    r_eci_km: Vector3
    v_eci_km_s: Vector3

    @field_validator("epoch_utc", mode="before")
    @classmethod
    def _utc(cls, value: Any) -> datetime:
        return _parse_utc(value)

    @model_validator(mode="after")
    def _plausible(self) -> Self:
        check_norm(
            self.r_eci_km,
            MIN_RADIUS_KM,
            MAX_RADIUS_KM,
            f"a position from {MIN_RADIUS_KM:.0f} km (the Earth's polar radius) to "
            f"{MAX_RADIUS_KM:g} km from the centre",
            "r_eci_km",
        )
        check_norm(self.v_eci_km_s, 0.1, 20.0, "a speed from 0.1 to 20 km/s", "v_eci_km_s")
        return self


class InjectionSpec(ScenarioTable):
    """Exactly one of the three tables."""

    earth_fixed: EarthFixedInjection | None = None
    elements: ElementsInjection | None = None
    state: StateInjection | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> Self:
        given = [k for k in ("earth_fixed", "elements", "state") if getattr(self, k) is not None]
        if len(given) != 1:
            raise expected(
                "exactly one of [injection.earth_fixed], [injection.elements], [injection.state]",
                got=given,
            )
        return self


# --- the rest -------------------------------------------------------------------------------


class ConstantsSpec(ScenarioTable):
    mu_m3_s2: Annotated[Number, Field(ge=EARTH_MU_RANGE[0], le=EARTH_MU_RANGE[1])]
    equatorial_radius_m: Annotated[
        Number, Field(ge=EARTH_RADIUS_RANGE_M[0], le=EARTH_RADIUS_RANGE_M[1])
    ]


class SensorSpec(ScenarioTable):
    mounting_angle_deg: Annotated[Number, Field(ge=0, lt=90)]
    scan_half_fov_deg: Annotated[Number, Field(gt=0, lt=90)]
    fov_margin_fraction: Annotated[Number, Field(ge=0, lt=1)]
    step_s: Annotated[Number, Field(ge=1, le=600)]
    gyro_calibration_margin_before_apogee_min: Annotated[Number, Field(ge=0, le=1440)]
    crossing_tolerance_s: Annotated[Number, Field(ge=1e-3, le=6)]


class EclipseSpec(ScenarioTable):
    shadow_model: Literal["cylindrical", "conical_umbra", "conical_penumbra"]
    search_half_span_min: Annotated[Number, Field(gt=0, le=300)]


class SpacecraftSpec(ScenarioTable):
    mass_kg: Annotated[Positive, at_most(1e6, "kg")]
    lam_isp_s: Annotated[Positive, at_most(1000, "s")]  # assumption (not in the paper)
    lam_thrust_n: Annotated[Positive, at_most(1e7, "N")]  # assumption (not in the paper)
    amf1_dv_fraction: Annotated[Number, Field(gt=0, le=1)]  # assumption: the burn plan


class YearScanSpec(ScenarioTable):
    start_date: date
    days: Annotated[Integer, Field(ge=1, le=400)]
    search_start_min_of_day: Annotated[Number, Field(ge=0, lt=1440)]
    search_end_min_of_day: Annotated[Number, Field(gt=0, le=1440)]
    candidate_step_min: Annotated[Number, Field(gt=0, le=60)]
    edge_tolerance_min: Annotated[Number, Field(ge=1e-4, le=0.1)]

    @field_validator("start_date", mode="before")
    @classmethod
    def _day(cls, value: Any) -> date:
        return _parse_date(value)

    @model_validator(mode="after")
    def _order(self) -> Self:
        if not self.search_end_min_of_day > self.search_start_min_of_day:
            raise expected(
                f"a minute of day after search_start_min_of_day = {self.search_start_min_of_day!r}",
                "search_end_min_of_day",
                got=self.search_end_min_of_day,
            )
        span = self.search_end_min_of_day - self.search_start_min_of_day
        check_count(
            self.days * (span / self.candidate_step_min + 1),
            MAX_CANDIDATES,
            "candidate launch times (days x search span / candidate_step_min)",
            "candidate_step_min",
            got=self.candidate_step_min,
        )
        return self


METRIC_UNITS = {
    "es_start_min": ("es_start_s", 60.0),
    "es_data_min": ("es_data_s", 60.0),
    "es_data_continuous_min": ("es_data_continuous_s", 60.0),
    "eclipse_min": ("eclipse_s", 60.0),
    "alt_at_es_start_km": ("alt_start_m", 1000.0),
    "chord_at_es_start_deg": ("chord_start_rad", 0.017453292519943295),
}
"""Scenario metric → (core metric, factor to SI)."""


class ConstraintSpec(ScenarioTable):
    """lower ≤ metric ≤ upper, in the metric's unit (its name's suffix)."""

    name: Name
    metric: Literal[
        "es_start_min",
        "es_data_min",
        "es_data_continuous_min",
        "eclipse_min",
        "alt_at_es_start_km",
        "chord_at_es_start_deg",
    ]
    lower: Number | None = None
    upper: Number | None = None
    active: Flag
    text: Text = ""

    @model_validator(mode="after")
    def _bounds(self) -> Self:
        if self.lower is None and self.upper is None:
            raise expected("a lower or an upper bound (or both)", "upper", got=None)
        if self.lower is not None and self.upper is not None and not self.upper >= self.lower:
            raise expected(f"a bound >= lower = {self.lower!r}", "upper", got=self.upper)
        return self


class AlternativeWindowSpec(ScenarioTable):
    """A report-only window under another set of the scenario's constraints."""

    name: Name
    constraints: Annotated[list[Name], Field(min_length=1)]
    text: Text = ""


class CaseSpec(ScenarioTable):
    """A study case: an explicit injection time, or the window open/close of a date."""

    label: Name
    injection_utc: datetime | None = None
    launch_date: date | None = None
    edge: Literal["open", "close"] | None = None

    @field_validator("injection_utc", mode="before")
    @classmethod
    def _utc(cls, value: Any) -> datetime | None:
        return None if value is None else _parse_utc(value)

    @field_validator("launch_date", mode="before")
    @classmethod
    def _day(cls, value: Any) -> date | None:
        return None if value is None else _parse_date(value)

    @model_validator(mode="after")
    def _one_form(self) -> Self:
        explicit = self.injection_utc is not None
        computed = self.launch_date is not None or self.edge is not None
        if explicit == computed:
            raise expected(
                "either injection_utc, or launch_date and edge", "injection_utc", got=None
            )
        if computed and (self.launch_date is None or self.edge is None):
            missing = "launch_date" if self.launch_date is None else "edge"
            raise expected(f"{missing} with the other of launch_date/edge", missing, got=None)
        return self


class AmfSpec(ScenarioTable):
    profile_before_min: Annotated[Number, Field(gt=0, le=300)]
    profile_after_min: Annotated[Number, Field(ge=0, le=300)]
    step_s: Annotated[Number, Field(ge=1, le=600)]
    dss_half_fov_deg: Annotated[Positive, at_most(180, "deg")]
    es_pitch_linear_deg: Annotated[Positive, at_most(180, "deg")]
    es_roll_linear_deg: Annotated[Positive, at_most(180, "deg")]


MonthDay = Annotated[
    str,
    Field(
        strict=True,
        pattern=r"^(0[1-9]|1[0-2])-(0[1-9]|[12]\d|3[01])$",
        description='a month and day like "04-15"',
    ),
]


class PublishedPenaltySpec(ScenarioTable):
    """The paper's inclination-targeting figures, one entry per target inclination, for the
    paper-versus-computed comparison in summary.json (reference data, not model inputs)."""

    source: str
    max_dv_penalty_m_s: Annotated[list[Positive], Field(min_length=1)]
    max_prop_penalty_kg: Annotated[list[Positive], Field(min_length=1)]
    peak_months: Annotated[list[Annotated[int, Field(ge=1, le=12)]], Field(min_length=1)]
    favourable_periods: Annotated[
        list[Annotated[list[MonthDay], Field(min_length=2, max_length=2)]],
        Field(min_length=1, description='a list of ["MM-DD", "MM-DD"] pairs'),
    ]
    net_life_extension_target_deg: Annotated[Number, Field(ge=0, le=5)]
    net_life_extension_months: Number
    # the tolerances the comparison applies (issue #4's acceptance)
    dv_tolerance_fraction: Annotated[Number, Field(gt=0, lt=1)]
    prop_tolerance_kg: Positive
    favourable_tolerance_days: Positive
    net_life_tolerance_months: Positive


class InclinationSpec(ScenarioTable):
    reference_inclination_deg: Annotated[Number, Field(ge=0, le=5)]
    target_inclinations_deg: Annotated[
        list[Annotated[Number, Field(ge=0, le=5)]], Field(min_length=1, max_length=MAX_LIST)
    ]
    target_node_deg: Angle360
    life_extension_months: Annotated[list[Annotated[Number, Field(ge=0)]], Field(min_length=1)]
    station_keeping_kg_per_month: Positive
    model: Literal[
        "crossing_then_circularise",
        "crossing_rotation_then_circularise",
        "apogee_then_gso_correction",
        "single_apogee_burn",
    ]
    published: PublishedPenaltySpec | None = None

    @model_validator(mode="after")
    def _same_length(self) -> Self:
        n = len(self.target_inclinations_deg)
        lists: dict[tuple[str, ...], list] = {
            ("life_extension_months",): self.life_extension_months
        }
        if self.published is not None:
            pub = self.published
            lists |= {
                ("published", "max_dv_penalty_m_s"): pub.max_dv_penalty_m_s,
                ("published", "max_prop_penalty_kg"): pub.max_prop_penalty_kg,
                ("published", "favourable_periods"): pub.favourable_periods,
            }
        for at, values in lists.items():
            if len(values) != n:
                raise expected(f"{n} values, one per target inclination", *at, got=values)
        if self.published is not None and not any(
            abs(t - self.published.net_life_extension_target_deg) < 1e-9
            for t in self.target_inclinations_deg
        ):
            raise expected(
                "one of target_inclinations_deg",
                "published",
                "net_life_extension_target_deg",
                got=self.published.net_life_extension_target_deg,
            )
        return self


class KalpanaScenario(ScenarioFile):
    constants: ConstantsSpec
    injection: InjectionSpec
    sensor: SensorSpec
    eclipse: EclipseSpec
    spacecraft: SpacecraftSpec
    year_scan: YearScanSpec
    constraints: Annotated[
        list[ConstraintSpec],
        Field(
            min_length=1,
            max_length=MAX_LIST,
            description="a list of 1 to 100 [[constraints]] tables",
        ),
    ]
    alternative_windows: Annotated[
        list[AlternativeWindowSpec],
        Field(
            default_factory=list,
            max_length=MAX_LIST,
            description="a list of at most 100 [[alternative_windows]] tables",
        ),
    ]
    cases: Annotated[
        list[CaseSpec],
        Field(max_length=MAX_LIST, description="a list of at most 100 [[cases]] tables"),
    ]
    amf: AmfSpec
    inclination: InclinationSpec

    @field_validator("constraints")
    @classmethod
    def _unique_constraints(cls, items: list[ConstraintSpec]) -> list[ConstraintSpec]:
        return _unique(items, "constraint")

    @field_validator("cases")
    @classmethod
    def _unique_cases(cls, items: list[CaseSpec]) -> list[CaseSpec]:
        return unique_by(items, "label", "a label", "cases")

    @model_validator(mode="after")
    def _sizes(self) -> Self:
        period_s = self.period_s()
        if period_s is not None:  # (a state vector of an open orbit is refused by the pipeline)
            ys = self.year_scan
            span = ys.search_end_min_of_day - ys.search_start_min_of_day
            candidates = ys.days * (span / ys.candidate_step_min + 1)
            per_candidate = (period_s + 2 * 60.0 * self.eclipse.search_half_span_min) / (
                self.sensor.step_s
            )
            check_count(
                candidates * per_candidate,
                MAX_SENSOR_SAMPLES,
                "Earth-sensor samples of the year scan (candidates x (orbital period "
                f"{period_s / 3600:.1f} h + 2 x eclipse.search_half_span_min) / step_s)",
                "sensor",
                "step_s",
                got=self.sensor.step_s,
            )
        return self

    def period_s(self) -> float | None:
        """The transfer orbit's period (Kepler's third law on its semi-major axis), None for a
        state vector of an open orbit."""
        mu = self.constants.mu_m3_s2
        inj = self.injection
        if inj.earth_fixed is not None:
            f = inj.earth_fixed
            a = 0.5 * (self.constants.equatorial_radius_m + 1e3 * f.perigee_height_km)
            a += 0.5e3 * f.apogee_radius_km
        elif inj.elements is not None:
            a = 1e3 * inj.elements.semi_major_axis_km
        else:
            st = inj.state
            assert st is not None
            r = 1e3 * math.sqrt(sum(x * x for x in st.r_eci_km))
            v2 = 1e6 * sum(x * x for x in st.v_eci_km_s)
            inverse = 2.0 / r - v2 / mu  # vis-viva: 1/a
            if not inverse > 0.0:
                return None
            a = 1.0 / inverse
        return 2.0 * math.pi * math.sqrt(a**3 / mu)

    @model_validator(mode="after")
    def _references(self) -> Self:
        names = [c.name for c in self.constraints]
        for i, alt in enumerate(self.alternative_windows):
            for k, ref in enumerate(alt.constraints):
                if ref not in names:
                    raise expected(
                        f"one of the scenario's constraints {', '.join(names)}",
                        "alternative_windows",
                        i,
                        "constraints",
                        k,
                        got=ref,
                    )
        return self


def _unique(items: list[Any], what: str) -> list[Any]:
    seen: dict[str, int] = {}
    for i, item in enumerate(items):
        if item.name in seen:
            raise expected(
                f"a {what} name not already used by [{seen[item.name]}]", i, "name", got=item.name
            )
        seen[item.name] = i
    return items

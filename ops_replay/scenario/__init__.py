"""The validated scenario: one TOML file, checked once by :func:`load_scenario`.

Every table is a frozen pydantic model that forbids unknown keys; numbers are strict (a string
where a number is expected is an error, an integer where a float is expected is fine). Any
problem becomes a :class:`~ops_replay.errors.ScenarioError` with one line naming the file, the
field and what was expected::

    scenarios/bad/negative_sigma.toml: navigation.ins.position_sigma_m: expected a number >= 0
    (got -200.0)
"""

from __future__ import annotations

import hashlib
import re
import tomllib
import types
import typing
from datetime import UTC, date, datetime, timedelta
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from ops_replay.errors import ScenarioError

__all__ = [
    "DEFAULT_SCENARIO_PATH",
    "Burn",
    "Burnout",
    "Coast",
    "Constants",
    "Dynamics",
    "Epoch",
    "EventSpec",
    "Extrapolation",
    "NavChain",
    "Pointing",
    "Scenario",
    "StationSpec",
    "TrackPoint",
    "Visibility",
    "load_scenario",
]

SUPPORTED_SCHEMA_VERSION = 1
TRUTH_START = "truth_start"
"""The extrapolation chain that starts from the true burn-out state (no navigation error)."""

_DEFAULT_NAME = "pslv_c25_coast.toml"


def _default_scenario_path() -> Path:
    here = Path(__file__).resolve()
    source_tree = here.parents[2] / "scenarios" / _DEFAULT_NAME  # editable install / checkout
    if source_tree.exists():
        return source_tree
    bundled = here.parents[1] / "_scenarios" / _DEFAULT_NAME  # wheel: force-included by hatchling
    return bundled if bundled.exists() else source_tree


DEFAULT_SCENARIO_PATH: Path = _default_scenario_path()
"""The bundled PSLV-C25 long-coast scenario."""


# --- building blocks --------------------------------------------------------------------------

_ERROR_TYPE = "ops_expected"


def _expected(expected: str, *at: str | int, got: Any = ...) -> PydanticCustomError:
    """An error whose message is ``expected <expected>``.

    ``at`` extends the error's location (for checks that see a whole table but blame one entry);
    ``got`` replaces the reported input (by default, the value being validated).
    """
    ctx: dict[str, Any] = {"expected": expected, "at": at}
    if got is not ...:
        ctx["got"] = got
    return PydanticCustomError(_ERROR_TYPE, "expected {expected}", ctx)


Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Integer = Annotated[int, Field(strict=True)]
Flag = Annotated[bool, Field(strict=True)]
Text = Annotated[str, Field(strict=True)]


def _vector3(value: Any) -> Any:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise _expected("a vector of exactly 3 numbers [x, y, z]")
    return tuple(value)


Vector3 = Annotated[tuple[Number, Number, Number], BeforeValidator(_vector3)]
Latitude = Annotated[Number, Field(ge=-90, le=90, description="a latitude in [-90, 90] degrees")]
Longitude = Annotated[
    Number, Field(ge=-180, le=360, description="a longitude in [-180, 360] degrees")
]
MaskDeg = Annotated[
    Number, Field(ge=-10, le=90, description="an elevation mask in [-10, 90] degrees")
]
StationId = Annotated[
    Text,
    Field(
        pattern=r"^[A-Z][A-Z0-9_]*$",
        description="a station id of capitals, digits and _ starting with a letter, like SHAR",
    ),
]


def _wrap_lon(lon: float) -> float:
    return lon - 360.0 if lon > 180.0 else lon


def _duplicates(items: list[Any], what: str) -> None:
    seen: dict[Any, int] = {}
    for i, item in enumerate(items):
        if item in seen:
            raise _expected(f"{what} not already listed at [{seen[item]}]", i, got=item)
        seen[item] = i


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def parse_utc(value: Any, example: str = "2013-11-05T09:08:00Z") -> datetime:
    """A UTC instant from an ISO 8601 string (or a TOML datetime) with Z or +00:00; anything
    else is a one-line "expected ..." error naming an ``example``."""
    form = f"an ISO 8601 UTC time like {example}"
    if isinstance(value, str):
        try:
            parsed = datetime.fromisoformat(value)
        except ValueError:
            raise _expected(form) from None
    elif isinstance(value, datetime):
        parsed = value
    else:
        raise _expected(form)
    if parsed.tzinfo is None or parsed.utcoffset() != timedelta(0):
        raise _expected(f"an ISO 8601 UTC time with Z or +00:00, like {example}")
    return parsed.astimezone(UTC)


def parse_date(value: Any, example: str = "2013-11-05") -> date:
    """A calendar date from ``YYYY-MM-DD`` (or a TOML date, not a datetime)."""
    form = f"a date like {example}"
    if isinstance(value, datetime):
        raise _expected(form)
    if isinstance(value, date):
        return value
    if isinstance(value, str):
        try:
            return date.fromisoformat(value)
        except ValueError:
            raise _expected(form) from None
    raise _expected(form)


class ScenarioFile(_Model):
    """What every study's scenario shares: its file, the file's hash, the schema version and a
    seed that can be overridden. Subclasses add ``study`` (a Literal) and their tables."""

    schema_version: Integer
    name: Annotated[
        Text,
        Field(pattern=r"^[a-z0-9_]+$", description="a name of lower-case letters, digits and _"),
    ]
    description: Text
    seed: Annotated[Integer, Field(ge=0)]

    _path: Path = PrivateAttr(default=Path())
    _sha256: str = PrivateAttr(default="")

    @field_validator("schema_version")
    @classmethod
    def _supported(cls, version: int) -> int:
        if version != SUPPORTED_SCHEMA_VERSION:
            raise _expected(
                f"{SUPPORTED_SCHEMA_VERSION}, the only schema version this ops-replay supports"
            )
        return version

    @property
    def path(self) -> Path:
        """The scenario file this was loaded from."""
        return self._path

    @property
    def sha256(self) -> str:
        """Hex SHA-256 of the file's bytes (with ``extends``: of the whole chain)."""
        return self._sha256

    def with_seed(self, seed: int) -> Self:
        """A copy with another random seed (``seed`` an integer >= 0)."""
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ScenarioError(f"{self._path}: seed: expected an integer >= 0 (got {_show(seed)})")
        copy = self.model_copy(update={"seed": seed})
        copy._path, copy._sha256 = self._path, self._sha256
        return copy


def _unique_by(items: list[Any], attr: str, what: str, listname: str) -> list[Any]:
    """Reject a repeated ``attr`` in a list of tables, naming the earlier entry."""
    seen: dict[Any, int] = {}
    for i, item in enumerate(items):
        key = getattr(item, attr)
        if key in seen:
            raise _expected(f"{what} not already used by {listname}[{seen[key]}]", i, attr, got=key)
        seen[key] = i
    return items


# --- tables ------------------------------------------------------------------------------------


class Epoch(_Model):
    liftoff_utc: datetime
    sidereal_angle: Literal["gmst", "gast"]

    @field_validator("liftoff_utc", mode="before")
    @classmethod
    def _utc(cls, value: Any) -> datetime:
        return parse_utc(value)

    @property
    def liftoff_utc_ns(self) -> int:
        """Lift-off as integer nanoseconds since the Unix epoch (exact)."""
        delta = self.liftoff_utc - datetime(1970, 1, 1, tzinfo=UTC)
        return (delta // timedelta(microseconds=1)) * 1000


class Constants(_Model):
    mu_m3_s2: Annotated[Number, Field(gt=0)]
    equatorial_radius_m: Annotated[Number, Field(gt=0)]
    inverse_flattening: Annotated[Number, Field(gt=0)]
    j2: Annotated[Number, Field(gt=0)]
    earth_rate_rad_s: Annotated[Number, Field(gt=0)]


class Coast(_Model):
    start_s: Number
    end_s: Number
    sample_rate_hz: Annotated[Number, Field(gt=0)]

    @field_validator("end_s")
    @classmethod
    def _after_start(cls, end_s: float, info: ValidationInfo) -> float:
        start_s = info.data.get("start_s")
        if start_s is not None and not end_s > start_s:
            raise _expected(f"a flight time after coast.start_s = {start_s!r} s")
        return end_s


class Burnout(_Model):
    frame: Literal["ecef", "eci"]
    r_m: Vector3
    v_m_s: Vector3


class Burn(_Model):
    """PS4 as a finite burn from ignition to separation (issue #6). The values are
    reconstructions (public: ignition ≈ 2005 s, cut-off ≈ 43 min, separation under a minute
    later, target 250 × 23,500 km): scenario inputs, labelled as such. Thrust along the
    inertial velocity; cut-off when the osculating apogee height reaches the target."""

    ignition_s: Number
    thrust_n: Annotated[Number, Field(gt=0)]
    isp_s: Annotated[Number, Field(gt=0)]
    mass_kg: Annotated[Number, Field(gt=0)]
    target_apogee_height_km: Annotated[Number, Field(gt=0)]
    separation_s: Number
    # A dispersion only the simulated truth flies (training, what-if): its thrust is
    # thrust_n × (1 + truth_thrust_error_fraction) and its Isp isp_s × (1 + …). The nominal
    # trajectory, the EKF's thrust model and the reported (nominal) cut-off keep the nominal
    # values, as a real range's would; the truth's own cut-off follows from its guidance.
    truth_thrust_error_fraction: Annotated[Number, Field(ge=-0.2, le=0.2)] = 0.0
    truth_isp_error_fraction: Annotated[Number, Field(ge=-0.2, le=0.2)] = 0.0

    @field_validator("separation_s")
    @classmethod
    def _after_ignition(cls, sep: float, info: ValidationInfo) -> float:
        ign = info.data.get("ignition_s")
        if ign is not None and not sep > ign:
            raise _expected(f"a flight time after burn.ignition_s = {ign!r} s")
        return sep


class Dynamics(_Model):
    j2: Flag
    drag: Flag
    atmosphere: Literal["vallado_exponential"]
    ballistic_coefficient_m2_kg: Annotated[Number, Field(ge=0)]
    rtol: Annotated[Number, Field(gt=0, lt=1e-3)]
    atol_m: Annotated[Number, Field(gt=0)]


class NavChain(_Model):
    position_sigma_m: Annotated[Number, Field(ge=0)]
    velocity_sigma_m_s: Annotated[Number, Field(ge=0)]


class Extrapolation(_Model):
    step_s: Annotated[Number, Field(gt=0)]
    chains: Annotated[
        list[Text],
        Field(
            min_length=1,
            description="a non-empty list of navigation chain names (or 'truth_start')",
        ),
    ]
    models: Annotated[
        list[Literal["two_body", "j2"]],
        Field(min_length=1, description="a non-empty list of models from 'two_body', 'j2'"),
    ]

    @field_validator("chains", "models")
    @classmethod
    def _distinct(cls, items: list[str]) -> list[str]:
        _duplicates(items, "a name")
        return items


class Visibility(_Model):
    mask_deg: MaskDeg
    refraction: Literal["none"]
    edge_tolerance_s: Annotated[Number, Field(gt=0, le=0.1)]


class Pointing(_Model):
    stations: Annotated[list[Text], Field(description="a list of station ids")]
    dish_diameter_m: Annotated[Number, Field(gt=0)]
    frequency_mhz: Annotated[Number, Field(gt=0)]

    @field_validator("stations")
    @classmethod
    def _distinct(cls, items: list[str]) -> list[str]:
        _duplicates(items, "a station id")
        return items


class FaultSpec(_Model):
    """A training fault that the simulation and the capture both honour (issue #5 §5).

    kind:
      ``radar_dropout``      a station's radar delivers invalid samples (quality 2) in the span;
      ``outlier_burst``      a ``fraction`` of its samples in the span are off by ±size_sigma σ;
      ``radar_bias``         its measurements are biased by range_m / az_mrad / el_mrad;
      ``station_lost``       a station receives nothing (no radar, no telemetry) in the span;
      ``telemetry_gap``      no navigation frames (of ``chains``, default all) in the span;
      ``nav_chain_failure``  a navigation ``chain`` sends nothing from ``start_s`` on.
    ``end_s`` omitted: to the end of the flight.
    """

    kind: Literal[
        "radar_dropout",
        "outlier_burst",
        "radar_bias",
        "station_lost",
        "telemetry_gap",
        "nav_chain_failure",
    ]
    start_s: Number
    end_s: Number | None = None
    station: Text | None = None
    chain: Text | None = None
    chains: list[Text] | None = None
    fraction: Annotated[Number, Field(gt=0, le=1)] | None = None
    size_sigma: Annotated[Number, Field(gt=0)] | None = None
    range_m: Number = 0.0
    az_mrad: Number = 0.0
    el_mrad: Number = 0.0

    @model_validator(mode="after")
    def _complete(self) -> Self:
        if self.end_s is not None and not self.end_s > self.start_s:
            raise _expected(f"a time after start_s = {self.start_s!r} s", "end_s", got=self.end_s)
        needs_station = self.kind in (
            "radar_dropout",
            "outlier_burst",
            "radar_bias",
            "station_lost",
        )
        if needs_station and self.station is None:
            raise _expected(f"a station for a {self.kind} fault", "station", got=None)
        if self.kind == "nav_chain_failure" and self.chain is None:
            raise _expected("a navigation chain for a nav_chain_failure fault", "chain", got=None)
        if self.kind == "outlier_burst" and (self.fraction is None or self.size_sigma is None):
            raise _expected(
                "fraction and size_sigma for an outlier_burst", "fraction", got=self.fraction
            )
        return self

    def active(self, t_s):
        """Mask (or bool) of the times inside the fault's span."""
        import numpy as np

        t = np.asarray(t_s, float)
        end = np.inf if self.end_s is None else self.end_s
        return (t >= self.start_s) & (t < end)


class EventSpec(_Model):
    code: Annotated[
        Text,
        Field(pattern=r"^[A-Z0-9_]+$", description="an event code of capitals, digits and _"),
    ]
    t_s: Number
    text: Text
    critical: Flag = False


class TrackPoint(_Model):
    """A ship waypoint; ``height_m = None`` means the station's ``height_m``."""

    t_s: Number
    lat_deg: Latitude
    lon_deg: Longitude
    height_m: Number | None = None

    @field_validator("lon_deg")
    @classmethod
    def _normalise_lon(cls, lon: float) -> float:
        return _wrap_lon(lon)


class StationSpec(_Model):
    id: StationId
    name: Text
    kind: Literal["ground", "ship"]
    lat_deg: Latitude
    lon_deg: Longitude
    height_m: Number
    mask_deg: MaskDeg | None = None
    """Per-station override of ``visibility.mask_deg``."""
    track: (
        Annotated[
            list[TrackPoint],
            Field(
                min_length=2,
                description="a list of at least 2 [[stations.track]] waypoints",
            ),
        ]
        | None
    ) = None
    """Waypoints of a moving ship, in strictly increasing ``t_s``."""

    @field_validator("lon_deg")
    @classmethod
    def _normalise_lon(cls, lon: float) -> float:
        return _wrap_lon(lon)

    @field_validator("track")
    @classmethod
    def _increasing(cls, track: list[TrackPoint] | None) -> list[TrackPoint] | None:
        points = track or []
        for i in range(1, len(points)):
            before, point = points[i - 1], points[i]
            if not point.t_s > before.t_s:
                raise _expected(
                    f"a time after track[{i - 1}].t_s = {before.t_s!r} s", i, "t_s", got=point.t_s
                )
        return track

    @model_validator(mode="after")
    def _only_ships_move(self) -> Self:
        if self.track is not None and self.kind != "ship":
            raise _expected("'ship' for a station with a track", "kind", got=self.kind)
        return self


FILTERS = ("lkf_ca", "lkf_polar", "ekf")
"""The estimators of issue #3: the paper's linear KF (constant acceleration, ENU), the decoupled
polar filter, and the reference EKF in ECI."""


class RadarOverride(_Model):
    """Per-station radar values that differ from the [tracking] defaults."""

    mask_deg: MaskDeg | None = None
    sigma_range_m: Annotated[Number, Field(gt=0)] | None = None
    sigma_az_mrad: Annotated[Number, Field(gt=0)] | None = None
    sigma_el_mrad: Annotated[Number, Field(gt=0)] | None = None
    bias_range_m: Number = 0.0
    bias_az_mrad: Number = 0.0
    bias_el_mrad: Number = 0.0
    outlier_fraction: Annotated[
        Number, Field(ge=0, lt=1, description="a fraction of samples in [0, 1)")
    ] = 0.0
    outlier_size_sigma: Annotated[Number, Field(gt=0)] = 20.0


class Tracking(_Model):
    """Ship-borne radar tracking and the filters that process it (paper §4, §5)."""

    radars: Annotated[list[Text], Field(description="a list of radar-equipped station ids")]
    mask_deg: MaskDeg
    sigma_range_m: Annotated[Number, Field(gt=0)]
    sigma_az_mrad: Annotated[Number, Field(gt=0)]
    sigma_el_mrad: Annotated[Number, Field(gt=0)]
    filters: Annotated[
        list[Literal["lkf_ca", "lkf_polar", "ekf"]],
        Field(min_length=1, description="a non-empty list from 'lkf_ca', 'lkf_polar', 'ekf'"),
    ]
    gate_chi2: Annotated[Number, Field(gt=0, description="a chi-square gate > 0 (3 dof)")]
    pool_after_s: Annotated[Number, Field(ge=0)]
    init_source: Text
    init_velocity_sigma_m_s: Annotated[Number, Field(gt=0)]
    init_acceleration_sigma_m_s2: Annotated[Number, Field(gt=0)]
    lkf_ca_tau_c_s: Annotated[Number, Field(gt=0)]
    lkf_polar_tau_c_s: Annotated[Number, Field(gt=0)]
    lkf_polar_gated: Flag = False
    """The polar filter's constant Q cannot follow the angles at closest approach: gated, its
    NIS runs into the hundreds there, the gate rejects every later measurement and the track is
    lost. Ungated (the default) it shows the degradation the paper reports and recovers."""
    ekf_q_accel_m2_s3: Annotated[Number, Field(ge=0)]
    ekf_q_accel_burn_m2_s3: Annotated[Number, Field(ge=0)] = 3e-2
    """White acceleration PSD the EKF adds while it models the burn, for what the nominal
    thrust profile misses. 3e-2 m²/s³ covers a thrust-level error of ±1 % (a 3σ dispersion of a
    liquid upper stage): the unmodelled acceleration is 0.01 F/m, 0.031 m/s² at ignition to
    0.063 m/s² at cut-off, and a bias δa is matched by white noise of PSD q ≈ δa² τ over the
    filter's memory τ of a few seconds (0.063² × 8 s ≈ 3e-2). Measured on OP1 through the burn
    (``tests/test_flight.py``): with the truth's thrust ±1 % off, inside ±3σ ≥ 0.99 in every
    channel and position NEES 2.0–2.7; with the nominal thrust, NEES 2.1 (slightly
    conservative). The first choice, 1e-4, left a ±1 % error at 0.45–0.49 inside in range and
    NEES 12–16."""
    """While a [burn] fires, the EKF models the nominal thrust and adds this white acceleration
    noise for what the nominal profile misses (thrust and mass-flow dispersions)."""
    overrides: dict[str, RadarOverride] = {}

    @field_validator("radars", "filters")
    @classmethod
    def _distinct(cls, items: list[str]) -> list[str]:
        _duplicates(items, "a name")
        return items

    def radar(self, station_id: str) -> dict[str, float]:
        """The effective radar values of one station (SI: m, rad)."""
        o = self.overrides.get(station_id, RadarOverride())
        return {
            "mask_deg": self.mask_deg if o.mask_deg is None else o.mask_deg,
            "sigma_range_m": self.sigma_range_m if o.sigma_range_m is None else o.sigma_range_m,
            "sigma_az_rad": 1e-3
            * (self.sigma_az_mrad if o.sigma_az_mrad is None else o.sigma_az_mrad),
            "sigma_el_rad": 1e-3
            * (self.sigma_el_mrad if o.sigma_el_mrad is None else o.sigma_el_mrad),
            "bias_range_m": o.bias_range_m,
            "bias_az_rad": 1e-3 * o.bias_az_mrad,
            "bias_el_rad": 1e-3 * o.bias_el_mrad,
            "outliers": (o.outlier_fraction, o.outlier_size_sigma) if o.outlier_fraction else None,
        }


SOURCE_PATTERN = r"^(radar:(own|any|[A-Z][A-Z0-9_]*)|[a-z0-9_]+_(two_body|j2|telemetry))$"


class PointingPriority(_Model):
    """Antenna-pointing source priority per real-time chain (paper §2: dual chains)."""

    radar_filter: Literal["lkf_ca", "lkf_polar", "ekf"]
    chains: Annotated[
        dict[str, list[Annotated[Text, Field(pattern=SOURCE_PATTERN)]]],
        Field(
            description="a table of chain = [sources...] with sources like 'radar:own', "
            "'radar:any', 'radar:SHIP_FIJI', 'gains_j2', 'ins_two_body', 'gains_telemetry'"
        ),
    ]


class Bound(_Model):
    """An expectation on one summary figure: min and/or max, inclusive."""

    min: Number | None = None
    max: Number | None = None

    @model_validator(mode="after")
    def _some(self) -> Self:
        if self.min is None and self.max is None:
            raise _expected("a bound with min, max or both", "min", got=None)
        if self.min is not None and self.max is not None and self.min > self.max:
            raise _expected(f"a max >= min = {self.min!r}", "max", got=self.max)
        return self


ExpectKey = Annotated[Text, Field(pattern=r"^[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*$")]


class Scenario(ScenarioFile):
    study: Literal["pslv_coast"]
    epoch: Epoch
    constants: Constants
    coast: Coast
    burnout_state: Burnout
    dynamics: Dynamics
    navigation: Annotated[
        dict[str, NavChain], Field(description="a table of [navigation.<chain>] tables")
    ]
    extrapolation: Extrapolation
    visibility: Visibility
    pointing: Pointing
    events: Annotated[list[EventSpec], Field(description="a list of [[events]] tables")]
    faults: Annotated[list[FaultSpec], Field(description="a list of [[faults]] tables")] = []
    stations: Annotated[list[StationSpec], Field(description="a list of [[stations]] tables")]
    burn: Burn | None = None
    tracking: Tracking | None = None
    priority: PointingPriority | None = None
    expect: Annotated[
        dict[ExpectKey, Bound],
        Field(description='a table of "summary.dotted.key" = {min = .., max = ..}'),
    ] = {}
    expect_montecarlo: Annotated[
        dict[ExpectKey, Bound],
        Field(description='a table of "montecarlo.dotted.key" = {min = .., max = ..}'),
    ] = {}

    @field_validator("navigation")
    @classmethod
    def _not_reserved(cls, navigation: dict[str, NavChain]) -> dict[str, NavChain]:
        if TRUTH_START in navigation:
            raise _expected(
                f"a chain name other than {TRUTH_START!r} (it is reserved)",
                TRUTH_START,
                got=TRUTH_START,
            )
        return navigation

    @field_validator("stations")
    @classmethod
    def _unique_ids(cls, stations: list[StationSpec]) -> list[StationSpec]:
        return _unique_by(stations, "id", "a station id", "stations")

    @model_validator(mode="after")
    def _references(self) -> Self:
        ids = [s.id for s in self.stations]
        for i, sid in enumerate(self.pointing.stations):
            if sid not in ids:
                raise _expected(
                    f"one of the scenario's station ids {', '.join(ids) or '(none)'}",
                    "pointing",
                    "stations",
                    i,
                    got=sid,
                )
        if self.tracking is not None:
            for i, sid in enumerate(self.tracking.radars):
                if sid not in ids:
                    raise _expected(
                        f"one of the scenario's station ids {', '.join(ids)}",
                        "tracking",
                        "radars",
                        i,
                        got=sid,
                    )
            for sid in self.tracking.overrides:
                if sid not in self.tracking.radars:
                    raise _expected(
                        "a station listed in tracking.radars",
                        "tracking",
                        "overrides",
                        sid,
                        got=sid,
                    )
            sources = {
                f"{c}_{m}" for c in self.extrapolation.chains for m in self.extrapolation.models
            }
            if self.tracking.init_source not in sources:
                raise _expected(
                    f"one of the extrapolations {', '.join(sorted(sources))}",
                    "tracking",
                    "init_source",
                    got=self.tracking.init_source,
                )
        if self.burn is not None and self.burn.ignition_s != self.coast.end_s:
            raise _expected(
                f"the coast's end, coast.end_s = {self.coast.end_s!r} s (the coast ends at "
                "PS4 ignition)",
                "burn",
                "ignition_s",
                got=self.burn.ignition_s,
            )
        for i, f in enumerate(self.faults):
            if f.station is not None and f.station not in ids:
                raise _expected(
                    f"one of the scenario's station ids {', '.join(ids)}",
                    "faults",
                    i,
                    "station",
                    got=f.station,
                )
            for chain in [*([f.chain] if f.chain else []), *(f.chains or [])]:
                if chain not in self.navigation:
                    raise _expected(
                        f"one of the navigation chains {', '.join(self.navigation)}",
                        "faults",
                        i,
                        "chain",
                        got=chain,
                    )
        if self.priority is not None:
            sources = {
                f"{c}_{m}" for c in self.extrapolation.chains for m in self.extrapolation.models
            }
            sources |= {f"{c}_telemetry" for c in self.navigation}
            radars = self.tracking.radars if self.tracking is not None else []
            for chain, items in self.priority.chains.items():
                for i, src in enumerate(items):
                    ok = (
                        src in sources
                        or src in ("radar:own", "radar:any")
                        or (src.startswith("radar:") and src[6:] in radars)
                    )
                    if not ok:
                        raise _expected(
                            "an extrapolation or telemetry source ("
                            + ", ".join(sorted(sources))
                            + "), radar:own, "
                            "radar:any or radar:<a station in tracking.radars>",
                            "priority",
                            "chains",
                            chain,
                            i,
                            got=src,
                        )
            if self.tracking is None or self.priority.radar_filter not in self.tracking.filters:
                raise _expected(
                    "a filter listed in tracking.filters",
                    "priority",
                    "radar_filter",
                    got=self.priority.radar_filter,
                )
        chains = [*self.navigation, TRUTH_START]
        for i, chain in enumerate(self.extrapolation.chains):
            if chain not in chains:
                raise _expected(
                    f"one of the scenario's navigation chains {', '.join(chains)}",
                    "extrapolation",
                    "chains",
                    i,
                    got=chain,
                )
        return self

    def station(self, station_id: str) -> StationSpec:
        """The station with this id; a :class:`ScenarioError` if there is none."""
        for station in self.stations:
            if station.id == station_id:
                return station
        ids = ", ".join(s.id for s in self.stations)
        raise ScenarioError(f"{self._path}: no station {station_id!r}; expected one of {ids}")


# --- loading -----------------------------------------------------------------------------------


# Studies other than the PSLV coast register their scenario model here, "module:Class", imported
# only when a file declares that study (so validating one study never imports another's code).
STUDIES: dict[str, str] = {
    "pslv_coast": "ops_replay.scenario:Scenario",
    "kalpana1_window": "ops_replay.scenario.kalpana:KalpanaScenario",
    "pslv_window": "ops_replay.scenario.pslv_window:PslvWindowScenario",
}


def _study_model(study: Any) -> type[_Model]:
    """The scenario model of the file's ``study``; unknown studies fall back to the PSLV model,
    whose ``study`` Literal then reports what was expected."""
    target = STUDIES.get(study) if isinstance(study, str) else None
    if target is None or target == STUDIES["pslv_coast"]:
        return Scenario
    import importlib

    module, _, cls = target.partition(":")
    return getattr(importlib.import_module(module), cls)


def _read_toml(path: str | Path) -> tuple[dict[str, Any], bytes]:
    shown = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as err:
        raise ScenarioError(f"{shown}: cannot read scenario: {err.strerror or err}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ScenarioError(
            f"{shown}: cannot read scenario: not UTF-8 text "
            f"(byte 0x{raw[err.start]:02x} at offset {err.start})"
        ) from None
    try:
        return tomllib.loads(text), raw
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{shown}: not valid TOML: {err}") from None


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Tables merge key by key, recursively; anything else (numbers, strings, arrays — arrays of
    tables included) in ``over`` replaces the base's value."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


MAX_EXTENDS_DEPTH = 4


def _resolve_extends(
    path: Path, data: dict[str, Any], raw: bytes, depth: int = 0
) -> tuple[dict[str, Any], bytes]:
    """A variant scenario names its base with ``extends = "base.toml"`` (relative to the
    variant's folder) and states only what differs; tables merge key by key, except those it
    lists in ``replace = ["expect", ...]``, which it states whole. The bytes hashed are the
    whole chain's."""
    base_name = data.pop("extends", None)
    replace = data.pop("replace", [])
    if base_name is None:
        if replace:
            raise ScenarioError(f"{path}: replace: expected only with extends")
        return data, raw
    if not (isinstance(replace, list) and all(isinstance(k, str) for k in replace)):
        raise ScenarioError(f"{path}: replace: expected a list of table names (got {replace!r})")
    if not isinstance(base_name, str):
        raise ScenarioError(f"{path}: extends: expected a scenario file name (got {base_name!r})")
    if depth >= MAX_EXTENDS_DEPTH:
        raise ScenarioError(
            f"{path}: extends: expected at most {MAX_EXTENDS_DEPTH} levels of "
            "extends (is there a cycle?)"
        )
    base_path = path.parent / base_name
    base, base_raw = _read_toml(base_path)
    base, base_raw = _resolve_extends(base_path, base, base_raw, depth + 1)
    for key in replace:
        base.pop(key, None)
    return _merge(base, data), base_raw + b"\0" + raw


def load_scenario(path: str | Path) -> Scenario:
    """Read, parse and validate a scenario file; any problem is a one-line ScenarioError."""
    shown = str(path)
    data, raw = _read_toml(path)
    data, raw = _resolve_extends(Path(path), data, raw)
    model = _study_model(data.get("study") if isinstance(data, dict) else None)
    try:
        scenario = model.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(f"{shown}: {_describe_errors(err, model)}") from None
    scenario._path = Path(path)
    scenario._sha256 = hashlib.sha256(raw).hexdigest()
    return scenario


# --- error messages ----------------------------------------------------------------------------

Loc = tuple[str | int, ...]


def _describe_errors(err: ValidationError, root: type[_Model] | None = None) -> str:
    errors = err.errors(include_url=False)
    first = _describe_error(errors[0], root or Scenario)
    more = len(errors) - 1
    if more:
        first += f" (+{more} more error{'s' if more > 1 else ''})"
    return first


def _format_loc(loc: Loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _show(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _describe_error(error: Any, root: type[_Model]) -> str:
    loc: Loc = tuple(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx") or {}
    got: Any = error.get("input")
    if kind == _ERROR_TYPE:
        loc += tuple(ctx.get("at", ()))
        got = ctx.get("got", got)
        expected = ctx["expected"]
    elif kind == "extra_forbidden":
        parent = _resolve(loc[:-1], root)
        names = list(parent[0].model_fields) if parent and _is_model(parent[0]) else []
        hint = f"; expected one of {', '.join(names)}" if names else ""
        return f"{_format_loc(loc)}: unknown key{hint}"
    else:
        expected = _expected_for(loc, kind, ctx, root) or _lower_first(error["msg"])
    prefix = f"{_format_loc(loc)}: " if loc else ""
    if kind == "missing":
        return f"{prefix}expected {expected} (the key is missing)"
    return f"{prefix}expected {expected} (got {_show(got)})"


def _lower_first(msg: str) -> str:
    msg = re.sub(r"^Input should be ", "", msg)
    return msg[:1].lower() + msg[1:]


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _unwrap(tp: Any) -> tuple[Any, list[Any], str | None]:
    """Strip Annotated and Optional: (bare type, constraint metadata, description)."""
    metadata: list[Any] = []
    description: str | None = None
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp, *extra = typing.get_args(tp)
            for item in extra:
                if isinstance(item, FieldInfo):
                    metadata.extend(item.metadata)
                    description = description or item.description
                else:
                    metadata.append(item)
        elif origin in (typing.Union, types.UnionType):
            members = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(members) != 1:
                return tp, metadata, description
            tp = members[0]
        else:
            return tp, metadata, description


def _resolve(loc: Loc, root: type[_Model]) -> tuple[Any, list[Any], str | None] | None:
    """The declared type at a pydantic error location, or None if it cannot be followed."""
    current: tuple[Any, list[Any], str | None] = (root, [], None)
    for part in loc:
        tp = current[0]
        origin = typing.get_origin(tp)
        if _is_model(tp) and isinstance(part, str) and part in tp.model_fields:
            field = tp.model_fields[part]
            bare, metadata, description = _unwrap(field.annotation)
            current = (bare, [*field.metadata, *metadata], field.description or description)
        elif origin is list and isinstance(part, int):
            current = _unwrap(typing.get_args(tp)[0])
        elif origin is tuple and isinstance(part, int) and part < len(typing.get_args(tp)):
            current = _unwrap(typing.get_args(tp)[part])
        elif origin is dict and isinstance(part, str):
            current = _unwrap(typing.get_args(tp)[1])
        else:
            return None
    return current


def _num(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return repr(value)


def _expected_for(loc: Loc, kind: str, ctx: dict[str, Any], root: type[_Model]) -> str | None:
    resolved = _resolve(loc, root)
    if resolved is None:
        return _FALLBACK.get(kind, "").format(**{k: _num(v) for k, v in ctx.items()}) or None
    tp, metadata, description = resolved
    if description:
        return description
    if typing.get_origin(tp) is Literal:
        options = typing.get_args(tp)
        if len(options) == 1:
            return repr(options[0])
        return "one of " + ", ".join(repr(o) for o in options)
    if _is_model(tp):
        return "a table"
    base = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(
        tp, "a value"
    )
    if kind == "finite_number" and tp is float:
        base = "a finite number"
    bounds = {}
    for item in metadata:
        for key in ("gt", "ge", "lt", "le", "pattern"):
            if getattr(item, key, None) is not None:
                bounds[key] = getattr(item, key)
    low = ("ge", bounds["ge"]) if "ge" in bounds else ("gt", bounds.get("gt"))
    high = ("le", bounds["le"]) if "le" in bounds else ("lt", bounds.get("lt"))
    if low[1] is not None and high[1] is not None and (low[0], high[0]) == ("ge", "le"):
        return f"{base} in [{_num(low[1])}, {_num(high[1])}]"
    sign = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    parts = [f"{sign[k]} {_num(v)}" for k, v in (low, high) if v is not None]
    if parts:
        return f"{base} {' and '.join(parts)}"
    if "pattern" in bounds:
        return f"{base} matching {bounds['pattern']}"
    return base


_FALLBACK = {
    "greater_than": "a number > {gt}",
    "greater_than_equal": "a number >= {ge}",
    "less_than": "a number < {lt}",
    "less_than_equal": "a number <= {le}",
    "float_type": "a number",
    "int_type": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "dict_type": "a table",
    "model_type": "a table",
    "literal_error": "one of {expected}",
    "too_short": "at least {min_length} items",
    "too_long": "at most {max_length} items",
    "string_pattern_mismatch": "a string matching {pattern}",
    "finite_number": "a finite number",
    "missing": "a value",
}

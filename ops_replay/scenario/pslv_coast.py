"""The PSLV-C25 coast and flight scenario: ``study = "pslv_coast"``, :class:`Scenario` and its
tables.

The long coast from PS3 burn-out to PS4 ignition (and, with [burn], the PS4 burn to
separation), the stations that see it, the navigation chains and their extrapolations, the
ship-borne radars and filters, training faults and the ``[expect]`` bounds of ``--check``.
Validated once by :func:`ops_replay.scenario.load_scenario`; the PSLV launch-window study
(:mod:`.pslv_window`) reuses its epoch, constants, burn-out, visibility and station tables.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal, Self

from pydantic import Field, ValidationInfo, field_validator, model_validator

from ops_replay.errors import ScenarioError

from ..core.timescales import utc_ns
from .fields import (
    EARTH_MU_RANGE,
    EARTH_RADIUS_RANGE_M,
    POLAR_RADIUS_M,
    SIGMA_FLOOR,
    Flag,
    Latitude,
    Longitude,
    MaskDeg,
    Number,
    ScenarioFile,
    ScenarioTable,
    StationId,
    Text,
    Vector3,
    at_most,
    check_count,
    check_norm,
    parse_utc,
    reject_duplicates,
    unique_by,
    wrap_lon_deg,
)
from .messages import expected

# --- bounds (README, "Scenario bounds") ---------------------------------------------------------

MAX_SAMPLES = 30_000
"""The most samples of the coast (span × sample_rate_hz, to separation with a [burn]); the
bundled coast has 16,000, the flight to separation 22,200. Each costs about 0.1 ms of run time
(the fuzz suite runs a scenario at each size bound, issue #12): 1,000,000 had taken minutes."""
MAX_STEPS = 100_000
"""The most extrapolation steps (span / step_s); the bundled coast has 16,000. About 30 µs each
over the chains × models (the recurrence is sequential)."""
MAX_SAMPLE_RATE_HZ = 100.0
"""The fastest sampling (the radars' 10 Hz in the bundled scenarios)."""
MAX_FLIGHT_S = 86_400.0
"""Flight times (coast, burn, events, faults, tracks) lie in [-MAX_FLIGHT_S, MAX_FLIGHT_S]."""
MAX_SPEED_M_S = 20_000.0
MIN_SPEED_M_S = 100.0
MAX_RADIUS_M = 1e9
MAX_STATIONS = 100
MAX_LIST = 1000
MAX_CHAINS = 16

FlightTime = Annotated[
    Number,
    Field(ge=-MAX_FLIGHT_S, le=MAX_FLIGHT_S, description="a flight time in [-86400, 86400] s"),
]
Sigma = Annotated[
    Number,
    Field(ge=SIGMA_FLOOR, le=1e6, description="a standard deviation in [1e-06, 1e+06] of its unit"),
]
Bias = Annotated[Number, Field(ge=-1e6, le=1e6, description="a bias in [-1e+06, 1e+06]")]
SizeSigma = Annotated[Number, Field(gt=0, le=1000, description="a size in (0, 1000] sigma")]
Height = Annotated[Number, Field(ge=-1000, le=100_000, description="a height in [-1000, 100000] m")]

__all__ = [
    "FILTERS",
    "TRUTH_START",
    "Bound",
    "Burn",
    "Burnout",
    "Coast",
    "Constants",
    "Dynamics",
    "Epoch",
    "EventSpec",
    "Extrapolation",
    "FaultSpec",
    "NavChain",
    "Pointing",
    "PointingPriority",
    "RadarOverride",
    "Scenario",
    "StationSpec",
    "TrackPoint",
    "Tracking",
    "Visibility",
]

TRUTH_START = "truth_start"
"""The extrapolation chain that starts from the true burn-out state (no navigation error)."""


class Epoch(ScenarioTable):
    liftoff_utc: datetime
    sidereal_angle: Literal["gmst", "gast"]

    @field_validator("liftoff_utc", mode="before")
    @classmethod
    def _utc(cls, value: Any) -> datetime:
        return parse_utc(value)

    @property
    def liftoff_utc_ns(self) -> int:
        """Lift-off as integer nanoseconds since the Unix epoch (exact)."""
        return utc_ns(self.liftoff_utc)


class Constants(ScenarioTable):
    """The Earth's constants, each within a stated range around its physical value."""

    mu_m3_s2: Annotated[Number, Field(ge=EARTH_MU_RANGE[0], le=EARTH_MU_RANGE[1])]
    equatorial_radius_m: Annotated[
        Number, Field(ge=EARTH_RADIUS_RANGE_M[0], le=EARTH_RADIUS_RANGE_M[1])
    ]
    inverse_flattening: Annotated[Number, Field(ge=250, le=350)]
    j2: Annotated[Number, Field(gt=0, le=2e-3)]
    earth_rate_rad_s: Annotated[Number, Field(ge=7.0e-5, le=7.5e-5)]


class Coast(ScenarioTable):
    start_s: FlightTime
    end_s: Number
    sample_rate_hz: Annotated[Number, Field(gt=0), at_most(MAX_SAMPLE_RATE_HZ, "Hz")]

    @field_validator("end_s")
    @classmethod
    def _after_start(cls, end_s: float, info: ValidationInfo) -> float:
        start_s = info.data.get("start_s")
        if start_s is not None and not end_s > start_s:
            raise expected(f"a flight time after coast.start_s = {start_s!r} s")
        if end_s > MAX_FLIGHT_S:
            raise expected(f"a flight time <= {MAX_FLIGHT_S:g} s")
        return end_s

    @model_validator(mode="after")
    def _samples(self) -> Self:
        n = (self.end_s - self.start_s) * self.sample_rate_hz
        check_count(
            n, MAX_SAMPLES, "samples ((end_s - start_s) x sample_rate_hz)", "sample_rate_hz"
        )
        return self


class Burnout(ScenarioTable):
    """A state above the Earth's surface with a finite, plausible speed."""

    frame: Literal["ecef", "eci"]
    r_m: Vector3
    v_m_s: Vector3

    @model_validator(mode="after")
    def _plausible(self) -> Self:
        check_norm(
            self.r_m,
            POLAR_RADIUS_M,
            MAX_RADIUS_M,
            f"a position from {POLAR_RADIUS_M:.0f} m (the Earth's polar radius) to "
            f"{MAX_RADIUS_M:g} m from the centre",
            "r_m",
        )
        check_norm(
            self.v_m_s,
            MIN_SPEED_M_S,
            MAX_SPEED_M_S,
            f"a speed from {MIN_SPEED_M_S:g} to {MAX_SPEED_M_S:g} m/s",
            "v_m_s",
        )
        return self


class Burn(ScenarioTable):
    """PS4 as a finite burn from ignition to separation (issue #6). The values are
    reconstructions (public: ignition ≈ 2005 s, cut-off ≈ 43 min, separation under a minute
    later, target 250 × 23,500 km): scenario inputs, labelled as such. Thrust along the
    inertial velocity; cut-off when the osculating apogee height reaches the target."""

    ignition_s: FlightTime
    thrust_n: Annotated[Number, Field(gt=0), at_most(1e8, "N")]
    isp_s: Annotated[Number, Field(gt=0), at_most(1000, "s")]
    mass_kg: Annotated[Number, Field(gt=0), at_most(1e7, "kg")]
    target_apogee_height_km: Annotated[Number, Field(gt=0), at_most(1e6, "km")]
    separation_s: FlightTime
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
            raise expected(f"a flight time after burn.ignition_s = {ign!r} s")
        return sep


class Dynamics(ScenarioTable):
    j2: Flag
    drag: Flag
    atmosphere: Literal["vallado_exponential"]
    ballistic_coefficient_m2_kg: Annotated[Number, Field(ge=0), at_most(1.0, "m²/kg")]
    rtol: Annotated[Number, Field(gt=0, lt=1e-3)]
    atol_m: Annotated[Number, Field(gt=0), at_most(1000, "m")]


class NavChain(ScenarioTable):
    position_sigma_m: Annotated[Number, Field(ge=0), at_most(1e6, "m")]
    velocity_sigma_m_s: Annotated[Number, Field(ge=0), at_most(1e4, "m/s")]


class Extrapolation(ScenarioTable):
    step_s: Annotated[Number, Field(gt=0)]
    chains: Annotated[
        list[Text],
        Field(
            min_length=1,
            max_length=MAX_CHAINS + 1,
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
        reject_duplicates(items, "a name")
        return items


class Visibility(ScenarioTable):
    mask_deg: MaskDeg
    refraction: Literal["none"]
    edge_tolerance_s: Annotated[Number, Field(gt=0, le=0.1)]

    @field_validator("edge_tolerance_s")
    @classmethod
    def _floor(cls, tol: float) -> float:
        if tol < 1e-6:
            raise expected("a tolerance >= 1e-06 s (a microsecond)")
        return tol


class Pointing(ScenarioTable):
    stations: Annotated[
        list[Text], Field(max_length=MAX_STATIONS, description="a list of station ids")
    ]
    dish_diameter_m: Annotated[Number, Field(gt=0), at_most(1000, "m")]
    frequency_mhz: Annotated[Number, Field(gt=0), at_most(1e6, "MHz")]

    @field_validator("stations")
    @classmethod
    def _distinct(cls, items: list[str]) -> list[str]:
        reject_duplicates(items, "a station id")
        return items


class FaultSpec(ScenarioTable):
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
    start_s: FlightTime
    end_s: FlightTime | None = None
    station: Text | None = None
    chain: Text | None = None
    chains: Annotated[list[Text], Field(max_length=MAX_CHAINS)] | None = None
    fraction: Annotated[Number, Field(gt=0, le=1)] | None = None
    size_sigma: SizeSigma | None = None
    range_m: Bias = 0.0
    az_mrad: Bias = 0.0
    el_mrad: Bias = 0.0

    @model_validator(mode="after")
    def _complete(self) -> Self:
        if self.end_s is not None and not self.end_s > self.start_s:
            raise expected(f"a time after start_s = {self.start_s!r} s", "end_s", got=self.end_s)
        needs_station = self.kind in (
            "radar_dropout",
            "outlier_burst",
            "radar_bias",
            "station_lost",
        )
        if needs_station and self.station is None:
            raise expected(f"a station for a {self.kind} fault", "station", got=None)
        if self.kind == "nav_chain_failure" and self.chain is None:
            raise expected("a navigation chain for a nav_chain_failure fault", "chain", got=None)
        if self.kind == "outlier_burst" and (self.fraction is None or self.size_sigma is None):
            raise expected(
                "fraction and size_sigma for an outlier_burst", "fraction", got=self.fraction
            )
        return self

    def active(self, t_s):
        """Mask (or bool) of the times inside the fault's span."""
        import numpy as np

        t = np.asarray(t_s, float)
        end = np.inf if self.end_s is None else self.end_s
        return (t >= self.start_s) & (t < end)


class EventSpec(ScenarioTable):
    code: Annotated[
        Text,
        Field(pattern=r"^[A-Z0-9_]+$", description="an event code of capitals, digits and _"),
    ]
    t_s: FlightTime
    text: Text
    critical: Flag = False


class TrackPoint(ScenarioTable):
    """A ship waypoint; ``height_m = None`` means the station's ``height_m``."""

    t_s: FlightTime
    lat_deg: Latitude
    lon_deg: Longitude
    height_m: Height | None = None

    @field_validator("lon_deg")
    @classmethod
    def _normalise_lon(cls, lon: float) -> float:
        return wrap_lon_deg(lon)


class StationSpec(ScenarioTable):
    id: StationId
    name: Text
    kind: Literal["ground", "ship"]
    lat_deg: Latitude
    lon_deg: Longitude
    height_m: Height
    mask_deg: MaskDeg | None = None
    """Per-station override of ``visibility.mask_deg``."""
    track: (
        Annotated[
            list[TrackPoint],
            Field(
                min_length=2,
                max_length=10_000,
                description="a list of at least 2 (at most 10000) [[stations.track]] waypoints",
            ),
        ]
        | None
    ) = None
    """Waypoints of a moving ship, in strictly increasing ``t_s``."""

    @field_validator("lon_deg")
    @classmethod
    def _normalise_lon(cls, lon: float) -> float:
        return wrap_lon_deg(lon)

    @field_validator("track")
    @classmethod
    def _increasing(cls, track: list[TrackPoint] | None) -> list[TrackPoint] | None:
        points = track or []
        for i in range(1, len(points)):
            before, point = points[i - 1], points[i]
            if not point.t_s > before.t_s:
                raise expected(
                    f"a time after track[{i - 1}].t_s = {before.t_s!r} s", i, "t_s", got=point.t_s
                )
        return track

    @model_validator(mode="after")
    def _only_ships_move(self) -> Self:
        if self.track is not None and self.kind != "ship":
            raise expected("'ship' for a station with a track", "kind", got=self.kind)
        return self


FILTERS = ("lkf_ca", "lkf_polar", "ekf")
"""The estimators of issue #3: the paper's linear KF (constant acceleration, ENU), the decoupled
polar filter, and the reference EKF in ECI."""


class RadarOverride(ScenarioTable):
    """Per-station radar values that differ from the [tracking] defaults."""

    mask_deg: MaskDeg | None = None
    sigma_range_m: Sigma | None = None
    sigma_az_mrad: Sigma | None = None
    sigma_el_mrad: Sigma | None = None
    bias_range_m: Bias = 0.0
    bias_az_mrad: Bias = 0.0
    bias_el_mrad: Bias = 0.0
    outlier_fraction: Annotated[
        Number, Field(ge=0, lt=1, description="a fraction of samples in [0, 1)")
    ] = 0.0
    outlier_size_sigma: SizeSigma = 20.0


class Tracking(ScenarioTable):
    """Ship-borne radar tracking and the filters that process it (paper §4, §5)."""

    radars: Annotated[
        list[Text],
        Field(max_length=MAX_STATIONS, description="a list of radar-equipped station ids"),
    ]
    mask_deg: MaskDeg
    sigma_range_m: Sigma
    sigma_az_mrad: Sigma
    sigma_el_mrad: Sigma
    filters: Annotated[
        list[Literal["lkf_ca", "lkf_polar", "ekf"]],
        Field(min_length=1, description="a non-empty list from 'lkf_ca', 'lkf_polar', 'ekf'"),
    ]
    gate_chi2: Annotated[
        Number, Field(gt=0, le=1e6, description="a chi-square gate in (0, 1e6] (3 dof)")
    ]
    pool_after_s: Annotated[Number, Field(ge=0), at_most(MAX_FLIGHT_S, "s")]
    init_source: Text
    init_velocity_sigma_m_s: Sigma
    init_acceleration_sigma_m_s2: Sigma
    lkf_ca_tau_c_s: Annotated[Number, Field(ge=1e-3, le=1e6)]
    lkf_polar_tau_c_s: Annotated[Number, Field(ge=1e-3, le=1e6)]
    lkf_polar_gated: Flag = False
    """The polar filter's constant Q cannot follow the angles at closest approach: gated, its
    NIS runs into the hundreds there, the gate rejects every later measurement and the track is
    lost. Ungated (the default) it shows the degradation the paper reports and recovers."""
    ekf_q_accel_m2_s3: Annotated[Number, Field(ge=0, le=1e6)]
    ekf_q_accel_burn_m2_s3: Annotated[Number, Field(ge=0, le=1e6)] = 3e-2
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
    overrides: Annotated[dict[str, RadarOverride], Field(default_factory=dict)]

    @field_validator("radars", "filters")
    @classmethod
    def _distinct(cls, items: list[str]) -> list[str]:
        reject_duplicates(items, "a name")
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


RangeIs = Literal["one_way", "round_trip"]
ModulusBy = Literal["continuity", "prediction"]


class TdmStation(ScenarioTable):
    """How one station's TDM observations become its radar stream. CCSDS 503.0-B-2 leaves
    these to the agencies' interface agreement (§3.5.2.6: a two-way RANGE may hold the round
    trip or half of it; §3.3.3.29 RANGE_MODULUS: how the ambiguity is resolved); the scenario
    states them, never the code."""

    participant: Text | None = None
    """The TDM's PARTICIPANT_n name of this station (default: the station id)."""
    range_is: RangeIs | None = None
    modulus: ModulusBy | None = None


class TdmSettings(ScenarioTable):
    """Replay of a CCSDS TDM (issue #13 §3): the measurement model's settings per participant
    (``[tdm.stations.<ID>]`` overrides the defaults here)."""

    range_is: RangeIs | None = None
    """What RANGE holds on a two-way path (PATH = 1,2,1): "one_way", the slant range (half the
    round trip — what ops-replay's radars report and ``export-tdm`` writes), or "round_trip"
    (halved when the stream is made). No default: a two-way range without it is refused."""
    modulus: ModulusBy = "continuity"
    """How a RANGE_MODULUS is resolved: "continuity" (the first value by the prediction — the
    reference trajectory if given, else the scenario's nominal one — each later one by the
    nearest to its predecessor: a wrap never shows as a jump) or "prediction" (each value by
    the prediction alone)."""
    stations: Annotated[dict[StationId, TdmStation], Field(default_factory=dict)]

    def of(self, station_id: str) -> dict[str, str | None]:
        """The effective settings of one station."""
        o = self.stations.get(station_id, TdmStation())
        return {
            "participant": o.participant or station_id,
            "range_is": o.range_is or self.range_is,
            "modulus": o.modulus or self.modulus,
        }


SOURCE_PATTERN = r"^(radar:(own|any|[A-Z][A-Z0-9_]*)|[a-z0-9_]+_(two_body|j2|telemetry))$"


class PointingPriority(ScenarioTable):
    """Antenna-pointing source priority per real-time chain (paper §2: dual chains)."""

    radar_filter: Literal["lkf_ca", "lkf_polar", "ekf"]
    chains: Annotated[
        dict[str, list[Annotated[Text, Field(pattern=SOURCE_PATTERN)]]],
        Field(
            description="a table of chain = [sources...] with sources like 'radar:own', "
            "'radar:any', 'radar:SHIP_FIJI', 'gains_j2', 'ins_two_body', 'gains_telemetry'"
        ),
    ]


class Bound(ScenarioTable):
    """An expectation on one summary figure: min and/or max, inclusive."""

    min: Number | None = None
    max: Number | None = None

    @model_validator(mode="after")
    def _some(self) -> Self:
        if self.min is None and self.max is None:
            raise expected("a bound with min, max or both", "min", got=None)
        if self.min is not None and self.max is not None and self.min > self.max:
            raise expected(f"a max >= min = {self.min!r}", "max", got=self.max)
        return self


ExpectKey = Annotated[Text, Field(pattern=r"^[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*$")]


class Scenario(ScenarioFile):
    epoch: Epoch
    constants: Constants
    coast: Coast
    burnout_state: Burnout
    dynamics: Dynamics
    navigation: Annotated[
        dict[str, NavChain],
        Field(
            max_length=MAX_CHAINS,
            description="a table of at most 16 [navigation.<chain>] tables",
        ),
    ]
    extrapolation: Extrapolation
    visibility: Visibility
    pointing: Pointing
    events: Annotated[
        list[EventSpec],
        Field(max_length=MAX_LIST, description="a list of at most 1000 [[events]] tables"),
    ]
    faults: Annotated[
        list[FaultSpec],
        Field(
            default_factory=list,
            max_length=100,
            description="a list of at most 100 [[faults]] tables",
        ),
    ]
    stations: Annotated[
        list[StationSpec],
        Field(max_length=MAX_STATIONS, description="a list of at most 100 [[stations]] tables"),
    ]
    burn: Burn | None = None
    tracking: Tracking | None = None
    priority: PointingPriority | None = None
    tdm: TdmSettings | None = None
    expect: Annotated[
        dict[ExpectKey, Bound],
        Field(
            default_factory=dict,
            description='a table of "summary.dotted.key" = {min = .., max = ..}',
        ),
    ]
    expect_montecarlo: Annotated[
        dict[ExpectKey, Bound],
        Field(
            default_factory=dict,
            description='a table of "montecarlo.dotted.key" = {min = .., max = ..}',
        ),
    ]

    @field_validator("navigation")
    @classmethod
    def _not_reserved(cls, navigation: dict[str, NavChain]) -> dict[str, NavChain]:
        if TRUTH_START in navigation:
            raise expected(
                f"a chain name other than {TRUTH_START!r} (it is reserved)",
                TRUTH_START,
                got=TRUTH_START,
            )
        return navigation

    @field_validator("stations")
    @classmethod
    def _unique_ids(cls, stations: list[StationSpec]) -> list[StationSpec]:
        return unique_by(stations, "id", "a station id", "stations")

    @model_validator(mode="after")
    def _sizes(self) -> Self:
        span = self.coast.end_s - self.coast.start_s
        check_count(
            span / self.extrapolation.step_s,
            MAX_STEPS,
            "extrapolation steps ((coast.end_s - coast.start_s) / step_s)",
            "extrapolation",
            "step_s",
            got=self.extrapolation.step_s,
        )
        if self.burn is not None:
            check_count(
                (self.burn.separation_s - self.coast.start_s) * self.coast.sample_rate_hz,
                MAX_SAMPLES,
                "samples ((burn.separation_s - coast.start_s) x coast.sample_rate_hz)",
                "burn",
                "separation_s",
                got=self.burn.separation_s,
            )
        return self

    @model_validator(mode="after")
    def _references(self) -> Self:
        ids = [s.id for s in self.stations]
        for i, sid in enumerate(self.pointing.stations):
            if sid not in ids:
                raise expected(
                    f"one of the scenario's station ids {', '.join(ids) or '(none)'}",
                    "pointing",
                    "stations",
                    i,
                    got=sid,
                )
        if self.tdm is not None and self.tracking is None:
            raise expected("a [tracking] table: [tdm] describes its radars", "tdm", got="[tdm]")
        if self.tracking is not None:
            for i, sid in enumerate(self.tracking.radars):
                if sid not in ids:
                    raise expected(
                        f"one of the scenario's station ids {', '.join(ids)}",
                        "tracking",
                        "radars",
                        i,
                        got=sid,
                    )
            for sid in self.tracking.overrides:
                if sid not in self.tracking.radars:
                    raise expected(
                        "a station listed in tracking.radars",
                        "tracking",
                        "overrides",
                        sid,
                        got=sid,
                    )
            for sid in self.tdm.stations if self.tdm is not None else ():
                if sid not in self.tracking.radars:
                    raise expected(
                        "a station listed in tracking.radars", "tdm", "stations", sid, got=sid
                    )
            sources = {
                f"{c}_{m}" for c in self.extrapolation.chains for m in self.extrapolation.models
            }
            if self.tracking.init_source not in sources:
                raise expected(
                    f"one of the extrapolations {', '.join(sorted(sources))}",
                    "tracking",
                    "init_source",
                    got=self.tracking.init_source,
                )
        if self.burn is not None and self.burn.ignition_s != self.coast.end_s:
            raise expected(
                f"the coast's end, coast.end_s = {self.coast.end_s!r} s (the coast ends at "
                "PS4 ignition)",
                "burn",
                "ignition_s",
                got=self.burn.ignition_s,
            )
        for i, f in enumerate(self.faults):
            if f.station is not None and f.station not in ids:
                raise expected(
                    f"one of the scenario's station ids {', '.join(ids)}",
                    "faults",
                    i,
                    "station",
                    got=f.station,
                )
            for chain in [*([f.chain] if f.chain else []), *(f.chains or [])]:
                if chain not in self.navigation:
                    raise expected(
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
                        raise expected(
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
                raise expected(
                    "a filter listed in tracking.filters",
                    "priority",
                    "radar_filter",
                    got=self.priority.radar_filter,
                )
        chains = [*self.navigation, TRUTH_START]
        for i, chain in enumerate(self.extrapolation.chains):
            if chain not in chains:
                raise expected(
                    f"one of the scenario's navigation chains {', '.join(chains)}",
                    "extrapolation",
                    "chains",
                    i,
                    got=chain,
                )
        return self

    def expect_names(self) -> dict[str, frozenset[str]]:
        """Station ids, the extrapolated chains and models, and the radar filters when there is
        a [tracking] table."""
        names = {
            "station": frozenset(s.id for s in self.stations),
            "chain": frozenset(self.extrapolation.chains),
            "model": frozenset(self.extrapolation.models),
        }
        if self.tracking is not None:
            names["filter"] = frozenset(self.tracking.filters)
        return names

    def station(self, station_id: str) -> StationSpec:
        """The station with this id; a :class:`ScenarioError` if there is none."""
        for station in self.stations:
            if station.id == station_id:
                return station
        ids = ", ".join(s.id for s in self.stations)
        raise ScenarioError(f"{self.path}: no station {station_id!r}; expected one of {ids}")

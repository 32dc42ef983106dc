"""summary.json of the PSLV-C25 long-coast study (``pslv_coast``): truth, extrapolation,
visibility, pointing, capture, and — when the scenario has them — the PS4 burn, the radar
filters, the pointing-source selection, and (``ops-replay replay``) the replay block.

Flight times ``t_s`` are seconds since lift-off; dynamic keys (station ids, chain, model and
filter names) are the scenario's.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from .base import (
    NULL_WHEN_GIVEN,
    ChainKey,
    FilterKey,
    ModelKey,
    RunOutputs,
    StationKey,
    SummaryModel,
)
from .tracking import FilterFigures

__all__ = [
    "BurnElements",
    "BurnSummary",
    "CaptureSummary",
    "ChainPointing",
    "CoastSpan",
    "CoastSummary",
    "CriticalEvent",
    "CriticalVisibility",
    "Damage",
    "EndOsculatingElements",
    "EndState",
    "ExtrapolationEnd",
    "ExtrapolationRow",
    "Integrator",
    "LostMessages",
    "ModelSensitivity",
    "PointingMaxError",
    "PointingSummary",
    "ReplaySummary",
    "TruthSummary",
    "VisibilitySummary",
    "VisibilityWindow",
    "Within10m",
]


class CoastSpan(SummaryModel):
    """The coast's tracking grid."""

    start_s: float = Field(description="first grid time, s after lift-off")
    end_s: float = Field(description="last grid time, s after lift-off")
    samples: int = Field(description="number of grid samples")
    sample_rate_hz: float = Field(description="grid rate, Hz")


class Integrator(SummaryModel):
    method: str = Field(description="scipy solve_ivp method")
    rtol: float = Field(description="relative tolerance")
    atol_m: float = Field(description="absolute position tolerance, m")


class EndState(SummaryModel):
    """The reference trajectory's last sample."""

    t_s: float = Field(description="flight time, s")
    r_ecef_m: list[float] = Field(description="ECEF position [x, y, z], m")
    v_ecef_m_s: list[float] = Field(description="ECEF velocity [x, y, z], m/s")
    lat_deg: float = Field(description="geodetic latitude (WGS-84), degrees")
    lon_deg: float = Field(description="longitude, degrees in [-180, 180]")
    alt_m: float = Field(description="height above the WGS-84 ellipsoid, m")


class EndOsculatingElements(SummaryModel):
    """Osculating elements (at the end: in the lift-off true-of-date frame)."""

    perigee_height_km: float = Field(description="perigee height above the equatorial radius, km")
    apogee_height_km: float = Field(description="apogee height above the equatorial radius, km")
    inclination_deg: float
    raan_deg: float = Field(description="right ascension of the ascending node, degrees")
    argp_deg: float = Field(description="argument of perigee, degrees")


class ModelSensitivity(SummaryModel):
    """How far simpler dynamics, started from the truth at burn-out, end from it (empty for a
    capture without truth)."""

    two_body_vs_truth_m: float | None = Field(
        default=None, description="two-body propagation's distance from the truth at the end, m"
    )
    j2_only_vs_truth_m: float | None = Field(
        default=None,
        description="J2-only propagation's distance from the truth at the end, m "
        "(when the truth has drag and J2)",
    )


class TruthSummary(SummaryModel):
    """The reference trajectory: the simulated truth, or (without truth) the best
    extrapolation."""

    model: str = Field(description="dynamics model of the reference trajectory")
    is_truth: bool = Field(description="false when the reference is an extrapolation")
    integrator: Integrator
    end: EndState
    end_osculating_eci: EndOsculatingElements
    model_sensitivity_at_end_m: ModelSensitivity


class ExtrapolationRow(SummaryModel):
    """One extrapolation (navigation chain × model) against the truth."""

    chain: str = Field(description="navigation chain the extrapolation starts from")
    model: str = Field(description="extrapolation model (two_body, j2)")
    start_position_error_m: float = Field(description="chain's position error at the start, m")
    start_velocity_error_m_s: float = Field(description="chain's velocity error at the start, m/s")
    err_at_end_m: float | None = Field(description="position error at the coast's end, m")
    max_err_m: float | None = Field(description="largest position error over the coast, m")


class ExtrapolationEnd(SummaryModel):
    err_at_end_m: float | None = Field(description="position error at the coast's end, m")
    max_err_m: float | None = Field(description="largest position error over the coast, m")


class VisibilityWindow(SummaryModel):
    """One visibility window (AOS..LOS) of a station."""

    station: str
    aos_s: float = Field(description="acquisition of signal, s after lift-off")
    los_s: float = Field(description="loss of signal, s after lift-off")
    aos_truncated: bool = Field(description="the window was already open at the coast's start")
    los_truncated: bool = Field(description="the window was still open at the coast's end")
    max_el_deg: float = Field(description="highest elevation, degrees")
    t_max_el_s: float = Field(description="time of the highest elevation, s")
    min_range_m: float = Field(description="closest slant range, m")
    t_min_range_s: float = Field(description="time of closest approach, s")


class VisibilitySummary(SummaryModel):
    mask_deg: float = Field(description="default elevation mask, degrees")
    windows: list[VisibilityWindow] = Field(description="every window, in time order")
    stations_without_visibility: list[str]
    by_station: dict[StationKey, VisibilityWindow] = Field(
        description="each station's first window, by station id"
    )


class CriticalVisibility(SummaryModel):
    station: str
    el_deg: float = Field(description="elevation at the event, degrees")
    az_deg: float = Field(description="azimuth at the event, degrees")
    range_m: float = Field(description="slant range at the event, m")


class CriticalEvent(SummaryModel):
    code: str = Field(description="event code")
    t_s: float = Field(description="flight time of the event, s")
    visible_from: list[CriticalVisibility] = Field(description="stations that see it")


class PointingMaxError(SummaryModel):
    """The largest pointing error of a station pointing from one extrapolation."""

    station: str
    chain: str
    model: str
    max_error_deg: float = Field(description="largest pointing error, degrees")
    t_max_s: float = Field(description="time of the largest error, s")
    exceeds_half_power_half_width: bool = Field(
        description="the error exceeds half the half-power beam width"
    )


class PointingSummary(SummaryModel):
    dish_diameter_m: float
    frequency_mhz: float = Field(description="downlink frequency, MHz")
    half_power_beamwidth_deg: float = Field(description="half-power beam width (70 λ/D), degrees")
    max_error: list[PointingMaxError]
    max_error_deg: dict[StationKey, dict[ChainKey, dict[ModelKey, float]]] = Field(
        description="max_error_deg by station, chain and model, degrees"
    )


class CaptureSummary(SummaryModel):
    """What the run's products were computed from."""

    simulated: bool = Field(description="the capture was simulated (not recorded)")
    has_truth: bool = Field(description="the capture carries a usable simulation-only truth")
    chains_missing: list[str] = Field(
        description="why a navigation chain has no state at the coast's start"
    )
    truth_note: str | None = Field(description="why the capture's truth was not used")
    geometry_from: str = Field(
        description="'truth', or the extrapolation that visibility and look angles follow"
    )
    note: str | None = Field(
        default=None, description="what changes without truth (only for a capture without it)"
    )


class BurnElements(EndOsculatingElements):
    """Osculating elements of the nominal burn, with their frame."""

    frame: str = Field(description="frame of the elements (tod_at_liftoff)")


class BurnSummary(SummaryModel):
    """The nominal PS4 burn (scenarios with a [burn] table)."""

    t_ignition_s: float = Field(description="PS4 ignition, s after lift-off")
    t_cutoff_s: float = Field(description="PS4 cut-off, s after lift-off")
    t_separation_s: float = Field(description="separation, s after lift-off")
    mass_cutoff_kg: float = Field(description="vehicle mass at cut-off, kg")
    cutoff: BurnElements
    separation: BurnElements
    reconstruction: str = Field(description="which burn inputs are reconstructions")
    truth_thrust_error_fraction: float = Field(
        description="thrust error the simulated truth flies and the filters do not know"
    )
    truth_isp_error_fraction: float = Field(
        description="Isp error the simulated truth flies and the filters do not know"
    )


class ChainPointing(SummaryModel):
    """One station's real-time chain pointing from its prioritised sources."""

    sources_s: dict[str, float] = Field(description="seconds pointed from each source")
    switches: int = Field(description="number of source switches")
    err_max_mrad: float | None = Field(
        description="largest pointing error against the truth, mrad, over the samples with a "
        "truth; null without one"
    )
    err_rms_mrad: float | None = Field(
        description="RMS pointing error against the truth, mrad, over the samples with a "
        "truth; null without one"
    )


class Within10m(SummaryModel):
    """What "position within 10 m" can mean for one station's radar."""

    angle_sigma_mrad: float = Field(description="angle noise σ (larger of az, el), mrad")
    min_range_m: float = Field(description="closest slant range of the pass, m")
    max_range_m: float = Field(description="larger slant range of the pass's two ends, m")
    single_look_cross_range_sigma_at_cpa_m: float = Field(
        description="cross-range σ of one look at closest approach, m"
    )
    single_look_cross_range_sigma_at_pass_end_m: float = Field(
        description="cross-range σ of one look at the farther pass end, m"
    )
    angle_sigma_for_10m_at_cpa_mrad: float = Field(
        description="angle σ that one look would need for 10 m at closest approach, mrad"
    )
    los_rms_m: dict[str, float | None] = Field(
        description="each filter's RMS error along the line of sight, m"
    )
    cross_rms_m: dict[str, float | None] = Field(
        description="each filter's RMS error across the line of sight, m"
    )
    verdict: str


class LostMessages(SummaryModel):
    """Messages of one channel the capture lost, for one reason."""

    channel: str = Field(description="topic of the channel (or 'channel N' when unregistered)")
    reason: str = Field(
        description="not_read (a sequence gap or a shortfall against the Statistics count) or "
        "the reader's reason for rejecting them (out_of_bounds, non_finite, bad_value, …)"
    )
    count: int = Field(description="messages lost")
    t_first_s: float | None = Field(
        description="flight time of the first lost message, s (estimated for not_read)"
    )
    t_last_s: float | None = Field(
        description="flight time of the last lost message, s (estimated for not_read)"
    )


class Damage(SummaryModel):
    """What reading the capture skipped or could not recover."""

    truncated: bool
    truncated_at_offset: int | None = Field(description="byte offset where reading stopped")
    summary_missing: bool = Field(description="the MCAP summary section is missing")
    crc_errors: int
    messages_recovered: int
    skipped: dict[str, int] = Field(description="skipped messages by reason")
    notes: list[str]
    unknown_records: int = Field(description="records of unknown type (data section, chunks)")
    chunk_index_mismatches: int = Field(
        description="chunks in the chunk index that were not read, or read but not indexed"
    )


class ReplaySummary(SummaryModel):
    """``ops-replay replay`` only: the capture replayed and what reading it found."""

    capture: str = Field(description="path of the capture (.mcap)")
    notes: list[str] = Field(description="mismatches between the capture and the scenario")
    damage: Damage
    lost: list[LostMessages] = Field(
        description="lost messages by channel and reason, with time span"
    )
    unverified: list[str] = Field(
        description="what could not be verified (a CRC, the Statistics counts, the chunk "
        "index or a channel's sequence numbers absent)",
    )
    not_made: list[str] = Field(description="products the remaining data did not allow, and why")
    damaged: bool = Field(
        description="anything was lost, corrupt or could not be verified (the replay exits 3)"
    )


class TdmIntake(SummaryModel):
    """``replay FILE.tdm`` only: what the TDM gave and how it became radar streams (issue #13)."""

    source: str = Field(description="path of the TDM")
    encoding: str = Field(description="KVN or XML")
    version: str = Field(description="CCSDS_TDM_VERS as written")
    segments: int
    samples_used: dict[str, int] = Field(
        description="radar samples (an epoch with RANGE, ANGLE_1 and ANGLE_2) per station"
    )
    kept_not_used: dict[str, int] = Field(
        description="observations read and kept but used by no filter (Doppler, frequencies, "
        "…), per keyword"
    )
    timetag_ref: list[str] = Field(description="the TIMETAG_REF values of the radar segments")
    notes: list[str] = Field(description="corrections applied or not, per station and segment")
    range_is: dict[str, str | None] = Field(
        description="the scenario's [tdm] range_is per station: what a two-way RANGE held"
    )
    reference: str | None = Field(
        default=None, description="--reference OEM: the trajectory the errors are taken against"
    )
    nav: dict[str, str] = Field(description="--nav CHAIN=FILE.oem: telemetry of each chain")


class LightTime(SummaryModel):
    """What the light time, which the radar model leaves out, does to one station's figures
    (issue #13): the one-way light time τ = ρ/c and, if ignored, a range error ≈ |ρ̇| τ and an
    angle error ≈ ω_LOS τ (ρ̇ the range rate, ω_LOS the line of sight's angular rate)."""

    max_one_way_s: float = Field(description="largest one-way light time while visible, s")
    max_range_effect_m: float = Field(description="largest |range rate| × τ while visible, m")
    max_angle_effect_mrad: float = Field(
        description="largest line-of-sight rate × τ while visible, mrad"
    )


class CoastSummary(SummaryModel):
    """summary.json of a ``pslv_coast`` run or replay."""

    scenario: str = Field(description="scenario name")
    study: str
    scenario_sha256: str = Field(description="sha256 of the scenario file's bytes, hex")
    schema_version: int = Field(description="the scenario file's schema version")
    seed: int = Field(description="random seed of the run")
    liftoff_utc: str = Field(description="lift-off instant, ISO 8601 UTC")
    sidereal_angle: str = Field(description="Earth rotation angle used: gmst or gast")
    theta0_rad: float = Field(description="sidereal angle at lift-off, rad")
    coast: CoastSpan
    truth: TruthSummary
    extrapolation: list[ExtrapolationRow]
    extrapolation_by_chain: dict[ChainKey, dict[ModelKey, ExtrapolationEnd]] = Field(
        description="the extrapolation rows' errors by chain and model"
    )
    visibility: VisibilitySummary
    critical_events: list[CriticalEvent]
    pointing: PointingSummary
    capture: CaptureSummary
    burn: BurnSummary | None = Field(
        default=None, description="the nominal PS4 burn (scenarios with a [burn] table)"
    )
    filters: dict[StationKey, dict[FilterKey, FilterFigures]] | None = Field(
        default=None, description="radar filter figures by station and filter (with [tracking])"
    )
    primary_filter: Annotated[str | None, NULL_WHEN_GIVEN] = Field(
        default=None,
        description="the filter that points the antennas ([priority] radar_filter): present "
        "with [tracking], null without [priority]",
    )
    pointing_selection: dict[StationKey, dict[str, ChainPointing]] | None = Field(
        default=None, description="antenna pointing by station and chain (with [tracking])"
    )
    within_10m: dict[StationKey, Within10m] | None = Field(
        default=None, description="the 10 m position question per station (with [tracking])"
    )
    orbit_products: dict[str, str] | None = Field(
        default=None,
        description="the CCSDS orbit files the run writes, by kind (truth, <station>_<filter>, "
        "ps4_ignition, ps4_cutoff, separation): paths relative to outputs.tables (OEM: oem/*.oem,"
        " OPM: opm/*.opm; README 'Orbit products')",
    )
    outputs: RunOutputs | None = Field(default=None, description="where the run wrote its files")
    replay: ReplaySummary | None = Field(default=None, description="ops-replay replay only")
    tdm: TdmIntake | None = Field(default=None, description="ops-replay replay FILE.tdm only")
    light_time: dict[StationKey, LightTime] | None = Field(
        default=None,
        description="per radar station: the light time the measurement model leaves out and "
        "its effect on the radar figures",
    )

"""summary.json of an ``orbit_tracking`` replay (issue #14): measurements used, residual
statistics per station and kind, the biases with their 3σ, the final state, the state
propagated back to the initial epoch, NIS, and the per-term table."""

from __future__ import annotations

from pydantic import Field

from .base import RunOutputs, StationKey, SummaryModel

__all__ = ["OrbitSummary"]


class StationCount(SummaryModel):
    station: str
    range: int
    azel: int


class MeasurementsUsed(SummaryModel):
    total: int = Field(description="measurements used (a range or an az/el pair each)")
    range: int
    azel: int
    per_station: list[StationCount]


class ResidualStats(SummaryModel):
    station: str = Field(description="a station, or 'all'")
    kind: str = Field(description="range (m), az or el (deg)")
    unit: str
    n: int
    prefit_mean: float
    prefit_rms: float
    prefit_std: float
    post_mean: float
    post_rms: float
    post_std: float


class PrefitFrom(SummaryModel):
    from_utc: str
    range_rms_m: float | None = Field(description="null: no range measured from then on")
    az_rms_deg: float | None
    el_rms_deg: float | None


class BiasEstimate(SummaryModel):
    station: str
    range_bias_m: float
    range_bias_3sigma_m: float
    az_bias_deg: float
    az_bias_3sigma_deg: float
    el_bias_deg: float
    el_bias_3sigma_deg: float


class StateAt(SummaryModel):
    epoch_utc: str
    r_eme2000_m: list[float]
    v_eme2000_m_s: list[float]
    position_3sigma_m: float = Field(description="3 × √trace of the position covariance")


class Empirical(SummaryModel):
    acceleration_m_s2: list[float]
    acceleration_3sigma_m_s2: list[float]
    drift_m_s3: list[float]
    drift_3sigma_m_s3: list[float]


class NisFigures(SummaryModel):
    mean_range: float | None = Field(description="mean NIS of the ranges (χ²(1): 1)")
    mean_azel: float | None = Field(description="mean NIS of the az/el pairs (χ²(2): 2)")
    inside_95_range: float | None = Field(description="fraction inside the 95 % χ²(1) interval")
    inside_95_azel: float | None


class Reference(SummaryModel):
    """Differences from the scenario's reference solution (Orekit's least squares)."""

    source: str | None = Field(default=None, description="the reference's source, as stated")
    initial_position_difference_m: float
    range_bias_difference_m: dict[StationKey, float]


class TermRow(SummaryModel):
    term: str = Field(description="the model term switched off ('none': the full model)")
    post_std_range_m: float | None = Field(description="null: no such measurement")
    post_std_az_deg: float | None
    post_std_el_deg: float | None
    prefit_rms_range_m: float | None = Field(description="pre-fit RMS from prefit_from_utc")
    prefit_rms_az_deg: float | None
    prefit_rms_el_deg: float | None
    max_range_bias_difference_m: float | None = Field(
        description="largest |estimated − reference| range bias (null without a reference)"
    )
    initial_position_difference_m: float | None = Field(
        description="final state propagated back: distance to the reference state"
    )
    nis_mean: float | None


class OrbitSummary(SummaryModel):
    """summary.json of an ``orbit_tracking`` replay."""

    scenario: str
    study: str
    scenario_sha256: str
    seed: int
    satellite: str
    tdm: str = Field(description="the TDM replayed")
    measurements: MeasurementsUsed
    residuals: list[ResidualStats]
    prefit_from: PrefitFrom
    biases: list[BiasEstimate]
    empirical: Empirical
    final_state: StateAt
    initial_epoch_state: StateAt = Field(description="the final state propagated back")
    nis: NisFigures
    reference: Reference | None = None
    term_table: list[TermRow]
    run_time_s: float
    outputs: RunOutputs | None = Field(default=None, description="where the run wrote its files")

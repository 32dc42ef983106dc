"""montecarlo.json of ``ops-replay montecarlo`` (a ``pslv_coast`` scenario run N times): each
filter's figures pooled over the runs, and the per-step mean NIS/NEES against the two-sided
95 % χ² bounds of an N-run average [BLK §5.4.2]."""

from __future__ import annotations

from pydantic import Field

from .base import FilterKey, StationKey, SummaryModel
from .tracking import FilterFigures

__all__ = ["Consistency", "ConsistencySet", "MonteCarloFilterFigures", "MonteCarloSummary"]


class Consistency(SummaryModel):
    """One χ² statistic's per-step mean over the runs against its N-run bounds."""

    dof: int = Field(description="degrees of freedom of the statistic")
    bounds: list[float] = Field(
        description="[lower, upper] two-sided 95 % bounds of the N-run mean"
    )
    frac_inside: float | None = Field(
        description="fraction of the steps whose mean lies inside the bounds"
    )


class ConsistencySet(SummaryModel):
    nis: Consistency = Field(description="normalised innovation squared (3 dof)")
    nees_pos: Consistency = Field(description="position NEES (3 dof)")
    nees: Consistency | None = Field(
        default=None, description="full-state NEES (absent for a polar filter)"
    )


class MonteCarloFilterFigures(FilterFigures):
    """A run's filter figures pooled over all runs, with the per-step consistency."""

    consistency: ConsistencySet


class MonteCarloSummary(SummaryModel):
    """montecarlo.json."""

    scenario: str = Field(description="scenario name")
    scenario_sha256: str = Field(description="sha256 of the scenario file's bytes, hex")
    seed: int = Field(description="the scenario's seed, from which the runs' seeds derive")
    runs: int = Field(description="number of runs")
    seeds: list[int] = Field(description="each run's seed (NumPy SeedSequence spawning)")
    filters: dict[StationKey, dict[FilterKey, MonteCarloFilterFigures]] = Field(
        description="pooled filter figures by station and filter"
    )

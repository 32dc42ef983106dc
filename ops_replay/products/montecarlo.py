"""Products of a Monte Carlo of the radar filters (issue #3 §8): what the JSON and recording
sinks read.

``summary`` is ``montecarlo.json``: the scenario's identity, the runs and their seeds, and per
station × filter the pooled figures and the consistency fractions. ``consistency`` holds the
per-step series behind those fractions: the mean over runs of NIS and NEES at each tracking
step against the two-sided 95 % bounds of an N-run average [BLK §5.4.2].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .summary import MonteCarloSummary

from . import RunInfo

__all__ = ["ConsistencySeries", "FilterConsistency", "MonteCarloProducts"]


@dataclass(frozen=True)
class ConsistencySeries:
    """Per-step mean over runs of one χ²(dof) statistic and its N-run acceptance interval."""

    dof: int
    lower: float  # two-sided 95 % bounds of the N-run average
    upper: float
    frac_inside: float | None  # fraction of steps with a mean inside [lower, upper]
    mean: np.ndarray  # (M,) NaN where no run has an accepted update


@dataclass(frozen=True)
class FilterConsistency:
    """One station × filter: the steps' flight times and each statistic's series."""

    station: str
    filter: str
    t_s: np.ndarray  # (M,) flight time since lift-off
    stats: dict[str, ConsistencySeries]  # "nis", "nees_pos" and, with a full-state NEES, "nees"
    spread: dict[str, np.ndarray] = field(default_factory=dict)
    """Per step over the runs: ``"pos_rms_m"`` the RMS of |position error|, and
    ``"pos_sigma_m"`` √(mean tr P_pos), the filter's own figure for it (a consistent filter
    has E|e|² = tr P [BLK §5.4]); NaN where no run has an accepted update."""


@dataclass(frozen=True)
class MonteCarloProducts:
    info: RunInfo
    runs: int
    consistency: tuple[FilterConsistency, ...]
    summary: MonteCarloSummary

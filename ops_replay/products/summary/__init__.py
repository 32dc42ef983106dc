"""Typed summaries: each study's summary.json (and montecarlo.json) as frozen pydantic models.

The JSON is the product's data interface: field names are its keys, in its order, and
:func:`summary_json` writes a model to exactly the text the sinks have always written. See
:mod:`.base` for how absent sections and nulls are written, ``docs/summary.md`` for the keys,
and ``docs/schema/`` for the exported JSON Schemas.
"""

from __future__ import annotations

from typing import TypeVar

from .base import NULL_WHEN_GIVEN, RunOutputs, SummaryModel, non_finite_keys, summary_json
from .coast import CoastSummary, ReplaySummary
from .esscan import EsscanSummary
from .expect import check_expect_keys, require_expect_keys
from .montecarlo import MonteCarloSummary
from .tracking import FilterFigures
from .window import WindowSummary

__all__ = [
    "NULL_WHEN_GIVEN",
    "CoastSummary",
    "EsscanSummary",
    "FilterFigures",
    "MonteCarloSummary",
    "ReplaySummary",
    "RunOutputs",
    "SummaryModel",
    "WindowSummary",
    "check_expect_keys",
    "non_finite_keys",
    "parse_summary",
    "require_expect_keys",
    "summary_json",
]


M = TypeVar("M", bound=SummaryModel)


def parse_summary(model_type: type[M], text: str | bytes) -> M:
    """A summary model from the text of a summary.json / montecarlo.json (``NaN`` allowed, as
    the sinks write it)."""
    return model_type.model_validate_json(text)

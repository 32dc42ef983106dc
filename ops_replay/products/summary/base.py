"""What every summary model shares: frozen, strict, no unknown keys; absent sections left out of
the JSON; and the one writer of summary.json / montecarlo.json.

The summaries are the product's data interface (users script against summary.json, ``[expect]``
bounds name its keys): a model's field names *are* the JSON keys, in the JSON's order.

Four kinds of field, and how each is written:

- ``x: float`` — always written.
- ``x: float | None`` (no default) — always written, ``null`` when there is no value.
- ``x: Section | None = None`` — an optional section: left out of the JSON when ``None``.
- ``x: Annotated[Section | None, NULL_WHEN_GIVEN] = None`` — present-or-absent *and* nullable
  (a filter's ``after_ignition``): left out when it was not given, ``null`` when it was given as
  ``None``. Parsing keeps that distinction (an absent key is "not given").

Parsing JSON rejects ``null`` for an optional section (the sinks never write one), and the
exported JSON Schema says so: optional sections are not required and not nullable.

Validation is strict (a string is not a number, a float is not an integer, a bool is neither):
a pipeline mistake fails loudly instead of changing the JSON. NumPy scalars and arrays are
accepted as their Python values (``.item()`` / ``.tolist()``), as the table sinks' JSON default
did; NaN is a number, written ``NaN`` as before.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Annotated, Any, Self

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    model_serializer,
    model_validator,
)

__all__ = [
    "NULL_WHEN_GIVEN",
    "ChainKey",
    "FilterKey",
    "KeyOf",
    "ModelKey",
    "RunOutputs",
    "StationKey",
    "SummaryModel",
    "non_finite_keys",
    "summary_json",
]


class _NullWhenGiven:
    """Field metadata: absent from the JSON unless given; ``null`` when given as ``None``."""

    def __repr__(self) -> str:
        return "NULL_WHEN_GIVEN"


NULL_WHEN_GIVEN = _NullWhenGiven()


@dataclass(frozen=True)
class KeyOf:
    """Metadata of a dict's key type: its keys are names the scenario declares (``domain``:
    ``station``, ``filter``, ``chain``, ``model``), so that an ``[expect]`` key naming another
    is refused before anything runs (:mod:`.expect`). The JSON is unchanged."""

    domain: str


StationKey = Annotated[str, KeyOf("station")]
FilterKey = Annotated[str, KeyOf("filter")]
ChainKey = Annotated[str, KeyOf("chain")]  # an extrapolated chain (TRAJEX's start)
ModelKey = Annotated[str, KeyOf("model")]  # an extrapolation model


def _plain(value: Any) -> Any:
    """NumPy scalars and arrays as Python values, through dicts, lists and tuples (not into
    models, which convert their own input)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _absent_is_not_null(schema: dict[str, Any], model_type: type[BaseModel]) -> None:
    """The JSON Schema of what the JSON holds: an optional section is not required and never
    ``null`` (its ``None`` means "left out"); a ``NULL_WHEN_GIVEN`` field is not required and
    may be ``null``. Neither has a default in the JSON."""
    for name, field in model_type.model_fields.items():
        if field.is_required():
            continue
        prop = schema["properties"][name]
        prop.pop("default", None)
        if NULL_WHEN_GIVEN in field.metadata:
            continue
        branches = [b for b in prop.pop("anyOf") if b != {"type": "null"}]
        (only,) = branches
        prop.update(only)


class SummaryModel(BaseModel):
    """Base of every summary model and of each of their parts."""

    model_config = ConfigDict(
        frozen=True,
        extra="forbid",
        strict=True,
        protected_namespaces=(),  # JSON keys like model_comparison are field names here
        json_schema_extra=_absent_is_not_null,
    )

    @model_validator(mode="before")
    @classmethod
    def _prepare_input(cls, data: Any, info: ValidationInfo) -> Any:
        if not isinstance(data, dict):
            return data
        if info.mode == "json":  # the JSON leaves an absent section out, never writes null
            for name, field in cls.model_fields.items():
                if (
                    not field.is_required()
                    and NULL_WHEN_GIVEN not in field.metadata
                    and name in data
                    and data[name] is None
                ):
                    raise ValueError(f"{name}: an optional section is left out, never null")
            return data
        return _plain(data)

    def replaced(self, **changes: Any) -> Self:
        """A validated copy with ``changes`` (e.g. ``outputs=RunOutputs(...)`` once the sinks
        know the paths); fields not given stay as they are, absent ones absent. (Pydantic's
        ``model_copy(update=...)`` does not validate.)"""
        given = {name: getattr(self, name) for name in self.model_fields_set}
        return type(self).model_validate(given | changes)

    @model_serializer(mode="wrap")
    def _leave_out_absent(self, handler: Any) -> dict[str, Any]:
        data = handler(self)
        for name, field in type(self).model_fields.items():
            if field.is_required() or getattr(self, name) is not None:
                continue
            if NULL_WHEN_GIVEN in field.metadata and name in self.model_fields_set:
                continue
            data.pop(name, None)
        return data


class RunOutputs(SummaryModel):
    """Where a run wrote its files (``outputs`` in summary.json)."""

    rrd: str = Field(description="path of the Rerun recording (.rrd)")
    tables: str = Field(description="folder of the Parquet tables and this summary.json")


def summary_json(summary: SummaryModel) -> str:
    """The text of summary.json / montecarlo.json for ``summary``, exactly as the sinks have
    always written it: ``json.dumps`` with a 2-space indent (ASCII, NaN as ``NaN``) and a final
    newline."""
    return json.dumps(summary.model_dump(mode="python"), indent=2) + "\n"


def non_finite_keys(summary: SummaryModel) -> list[str]:
    """The dotted keys of every NaN or infinite number in ``summary`` (what a run must not
    publish: :func:`ops_replay.pipeline.run_study` refuses to write such a summary)."""
    out: list[str] = []

    def walk(value: Any, at: str) -> None:
        if isinstance(value, float) and not math.isfinite(value):
            out.append(at)
        elif isinstance(value, dict):
            for k, v in value.items():
                walk(v, f"{at}.{k}" if at else str(k))
        elif isinstance(value, list | tuple):
            for i, v in enumerate(value):
                walk(v, f"{at}[{i}]")

    walk(summary.model_dump(mode="python"), "")
    return out

"""The JSON Schemas of summary.json and montecarlo.json, one file per study, from the summary
models (:mod:`ops_replay.products.summary`): their texts only. The files in ``docs/schema/``
are written by a sink (the products write nothing), :mod:`ops_replay.sinks.schemas`::

    python -m ops_replay.sinks.schemas docs/schema/          # write them
    python -m ops_replay.sinks.schemas docs/schema/ --check  # exit 1 if one is out of date

``SCHEMAS`` names each file's model, from the study registry (:mod:`ops_replay.studies`).
"""

from __future__ import annotations

import json
from typing import Any

from ..studies import STUDIES
from .summary import SummaryModel

__all__ = ["SCHEMAS", "json_schema", "schema_texts"]

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def _registered() -> dict[str, type[SummaryModel]]:
    """File stem → model: ``<study>.summary`` (summary.json), ``<study>.montecarlo``
    (montecarlo.json), for every study of the registry."""
    out: dict[str, type[SummaryModel]] = {}
    for study in STUDIES.values():
        out[f"{study.name}.summary"] = study.load("summary")
        if study.montecarlo_summary is not None:
            out[f"{study.name}.montecarlo"] = study.load("montecarlo_summary")
    return out


SCHEMAS: dict[str, type[SummaryModel]] = _registered()


def json_schema(model_type: type[SummaryModel]) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of the JSON that ``model_type`` reads and writes."""
    return {"$schema": JSON_SCHEMA_DIALECT, **model_type.model_json_schema(mode="validation")}


def schema_texts(schemas: dict[str, type[SummaryModel]] = SCHEMAS) -> dict[str, str]:
    """``{file name: text}`` of every schema file, as
    :func:`ops_replay.sinks.schemas.write_schemas` writes them."""
    return {
        f"{stem}.schema.json": json.dumps(json_schema(model), indent=2, ensure_ascii=False) + "\n"
        for stem, model in schemas.items()
    }

"""The exported JSON Schemas: committed, up to date, and saying what the JSON holds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ops_replay.products.schema import SCHEMAS, json_schema, main, schema_texts
from ops_replay.products.summary import CoastSummary, EsscanSummary, MonteCarloSummary

SCHEMA_DIR = Path(__file__).resolve().parents[2] / "docs" / "schema"


def test_the_committed_schemas_are_up_to_date() -> None:
    expected = schema_texts()
    committed = {p.name: p.read_text(encoding="utf-8") for p in SCHEMA_DIR.glob("*.json")}
    assert sorted(committed) == sorted(expected), (
        "run python -m ops_replay.products.schema docs/schema/"
    )
    for name, text in expected.items():
        assert committed[name] == text, (
            f"{name} is stale: python -m ops_replay.products.schema docs/schema/"
        )


def test_one_schema_per_study_summary_and_for_montecarlo() -> None:
    assert sorted(schema_texts()) == [
        "kalpana1_window.summary.schema.json",
        "orbit_tracking.summary.schema.json",
        "pslv_coast.montecarlo.schema.json",
        "pslv_coast.summary.schema.json",
        "pslv_window.summary.schema.json",
    ]


def test_required_nullable_and_optional_keys() -> None:
    schema = json_schema(CoastSummary)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["additionalProperties"] is False
    assert "capture" in schema["required"]
    for optional in ("burn", "filters", "primary_filter", "outputs", "replay"):
        assert optional not in schema["required"]
        assert "default" not in schema["properties"][optional]
    # an optional section is never null in the JSON; primary_filter may be
    assert schema["properties"]["burn"] == {
        "$ref": "#/$defs/BurnSummary",
        "description": "the nominal PS4 burn (scenarios with a [burn] table)",
    }
    assert {"type": "null"} in schema["properties"]["primary_filter"]["anyOf"]
    figures = schema["$defs"]["FilterFigures"]
    assert "pos_rms_cpa_m" in figures["required"]  # always written, null when undefined
    assert {"type": "null"} in figures["properties"]["pos_rms_cpa_m"]["anyOf"]
    assert "after_ignition" not in figures["required"]
    assert {"type": "null"} in figures["properties"]["after_ignition"]["anyOf"]


def test_the_figures_carry_their_descriptions_and_units() -> None:
    figures = json_schema(CoastSummary)["$defs"]["FilterFigures"]["properties"]
    assert figures["pos_rms_cpa_m"]["description"].startswith("RMS position error within ±10 s")
    mc = json_schema(MonteCarloSummary)["$defs"]["MonteCarloFilterFigures"]
    assert "consistency" in mc["required"]
    case = json_schema(EsscanSummary)["$defs"]["EsscanCase"]["properties"]
    assert case["es_start_min"]["description"] == "Earth-sensor data start, min after injection"


def test_the_command_writes_and_checks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path), "--check"]) == 1
    assert "out of date" in capsys.readouterr().err
    assert main([str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(schema_texts())
    assert main([str(tmp_path), "--check"]) == 0
    name = next(iter(schema_texts()))
    (tmp_path / name).write_text("{}\n", encoding="utf-8")
    assert main([str(tmp_path), "--check"]) == 1
    assert (
        json.loads((SCHEMA_DIR / name).read_text())["title"]
        == SCHEMAS[name.removesuffix(".schema.json")].__name__
    )

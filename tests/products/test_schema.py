"""The exported JSON Schemas: committed, up to date, and saying what the JSON holds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ops_replay.products.schema import SCHEMAS, json_schema, schema_texts
from ops_replay.products.summary import CoastSummary, EsscanSummary, MonteCarloSummary
from ops_replay.sinks import atomic
from ops_replay.sinks.schemas import main

SCHEMA_DIR = Path(__file__).resolve().parents[2] / "docs" / "schema"


def test_the_committed_schemas_are_up_to_date() -> None:
    expected = schema_texts()
    committed = {p.name: p.read_text(encoding="utf-8") for p in SCHEMA_DIR.glob("*.json")}
    assert sorted(committed) == sorted(expected), (
        "run python -m ops_replay.sinks.schemas docs/schema/"
    )
    for name, text in expected.items():
        assert committed[name] == text, (
            f"{name} is stale: python -m ops_replay.sinks.schemas docs/schema/"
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


def test_the_command_writes_atomically_and_as_one_group(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every schema file is complete before any is named; a failure on the last one leaves
    each earlier file as it was and no temporary."""
    texts = schema_texts()
    for name in texts:
        (tmp_path / name).write_text("previous\n", encoding="utf-8")
    seen: list[tuple[str, list[str]]] = []

    def written(final: Path) -> None:
        seen.append((final.name, [p.read_text() for p in sorted(tmp_path.iterdir())]))
        if len(seen) == len(texts):
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic, "_written", written)
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "No space left on device" in err[0], err
    assert [n for n, _ in seen] == list(texts)
    assert all(contents == ["previous\n"] * len(texts) for _, contents in seen)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(texts)  # no temporary
    assert all((tmp_path / n).read_text() == "previous\n" for n in texts)


def test_the_command_refuses_a_symlink_at_a_schema_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "precious.json"
    target.write_text("keep me", encoding="utf-8")
    out = tmp_path / "schema"
    out.mkdir()
    name = list(schema_texts())[-1]  # the others are complete by then, and discarded
    (out / name).symlink_to(target)
    assert main([str(out)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "is a symlink; refusing to write through it" in err[0], err
    assert target.read_text(encoding="utf-8") == "keep me"
    assert sorted(p.name for p in out.iterdir()) == [name]  # nothing else was named

"""The CLI run writes the tables and a recording that reads back; the scenario's validation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import polars as pl
import pytest

from ops_replay.errors import ScenarioError
from ops_replay.scenario import load_scenario
from ops_replay.sinks.rerun.read import entity_paths, read_entity, read_store
from tests.window import DEFAULT, variant


@pytest.fixture(scope="module")
def run_dir(bundled) -> Path:
    """The default's ``run`` (CI's scenario loop's, or run once for the session)."""
    return bundled("pslv_window")


def test_tables_written_with_the_issue_names(run_dir: Path) -> None:
    tables = run_dir / "pslv_c25_window"
    inj = pl.read_parquet(tables / "injection.parquet")
    assert inj.height == 23
    for col in ("t_ignition_s", "t_cutoff_s", "t_separation_s", "cutoff_perigee_height_km",
                "cutoff_apogee_height_km", "cutoff_inclination_deg", "cutoff_raan_deg",
                "cutoff_argp_deg", "separation_argp_deg", "ignition_lat_deg",
                "separation_lon_deg"):  # fmt: skip
        assert col in inj.columns, col
    ref = inj.filter(pl.col("date") == pl.date(2013, 11, 5)).row(0, named=True)
    assert ref["t_separation_s"] == pytest.approx(2625.0)
    assert ref["cutoff_argp_deg"] == pytest.approx(282.55, abs=1e-5)
    place = pl.read_parquet(tables / "ship_placement.parquet")
    for ship in ("OP1", "OP2"):
        sub = place.filter(pl.col("ship") == ship)
        assert sub.height >= 10_000
        assert sub["chosen"].sum() == 1
    assert place.filter(pl.col("ship") == "OP1")["ignition_worst_el_deg"].null_count() == 0
    cov = pl.read_parquet(tables / "ship_coverage.parquet")
    assert cov.height == 23 * 2
    assert cov["visible"].all()
    summary = json.loads((tables / "summary.json").read_text())
    positions = summary["ships"]["positions"]
    assert {p["ship"] for p in positions} == {"OP1", "OP2"}
    assert all(math.isfinite(p["lat_deg"]) for p in positions)


def test_recording_reads_back(run_dir: Path) -> None:
    rrd = run_dir / "pslv_c25_window.rrd"
    read_store(rrd)  # raises on a truncated or footer-less file
    paths = entity_paths(rrd)
    for path in ("/map/ground_track/2013-10-28", "/map/ground_track/2013-11-19",
                 "/map/ignition_points", "/map/separation_points", "/map/ships/OP1",
                 "/map/ships/OP1/coverage_ignition", "/map/ships/OP2/coverage_separation",
                 "/map/coastlines", "/map/ships/OP1/box", "/map/ships/OP2/box",
                 "/heatmap/ignition", "/heatmap/separation", "/days/t_ignition_s",
                 "/days/ships/OP2/separation/el_deg", "/world/thrust", "/world/burns/2013-11-05"):  # fmt: skip  # noqa: E501
        assert path in paths, path
    ign = read_entity(rrd, "/days/t_ignition_s")
    assert "launch_day" in ign.columns and ign.height == 23
    # the per-day plots read in dates: each day's lift-off instant on launch_utc
    inj = pl.read_parquet(run_dir / "pslv_c25_window" / "injection.parquet")
    utc = ign.sort("launch_day")["launch_utc"].cast(pl.Int64).to_list()
    assert utc == inj["liftoff_utc"].dt.replace_time_zone(None).cast(pl.Int64).to_list()
    thrust = read_entity(rrd, "/world/thrust")
    assert thrust.height > 400  # one arrow per sample of the reference day's burn and after


def test_day_list_form_and_validation(tmp_path: Path) -> None:
    text = DEFAULT.read_text(encoding="utf-8")
    start = text.index("[window]")
    end = text.index("[visibility]")
    days = '[[days]]\ndate = "2013-11-05"\naop_deg = 282.55\n\n'
    path = tmp_path / "days.toml"
    path.write_text(text[:start] + days + text[end:], encoding="utf-8")
    sc = load_scenario(path)
    assert [d for d, _, _ in sc.launch_days()] == [sc.epoch.liftoff_utc.date()]
    bad = variant(tmp_path, ('separation_mode = "fixed_delay"', 'separation_mode = "later"'))
    with pytest.raises(ScenarioError, match=r"burn\.separation_mode"):
        load_scenario(bad)


def test_recording_is_well_formed_in_strict_mode(tmp_path: Path) -> None:
    import rerun as rr

    from ops_replay.sinks.rerun.pslv_window import write_recording
    from tests.window import default_products

    rr.set_strict_mode(True)
    try:
        path = write_recording(default_products(), tmp_path / "strict.rrd")
    finally:
        rr.set_strict_mode(False)
    read_store(path)
    heat = read_entity(path, "/heatmap/ignition", static=True)
    assert heat.height == 1

"""End-to-end: the bundled PSLV-C25 scenario through ``ops-replay run``, checked against the
issue's independent self-check computation and the paper's setting (issue #2 acceptance)."""

from __future__ import annotations

import json
import math

import numpy as np
import polars as pl
import pytest

from ops_replay.cli import main
from tests.acceptance.conftest import expectation_failures

# Independent computation quoted in issue #2 (same inputs, refined windows, 0° mask).
SELF_CHECK_END_ECEF_M = np.array([-5860168.475, -2077634.047, -2151482.193])
SELF_CHECK_END_GEODETIC = (-19.203, -160.479, 203.45e3)  # deg, deg, m
SELF_CHECK_WINDOWS = {
    # station: (aos_s, los_s, aos_truncated, los_truncated, max_el_deg)
    "PORT_BLAIR": (405.0, 511.9, True, False, 9.7),
    "BRUNEI": (431.0, 867.7, False, False, 34.6),
    "BIAK": (781.8, 1207.1, False, False, 21.4),
    "SHIP_FIJI": (1479.9, 1924.1, False, False, 53.3),
    "OP1": (1834.1, 2005.0, False, True, 24.0),
}
NO_VISIBILITY = {"OP2", "CUIABA", "ALCANTARA"}
HALF_SECOND = 0.5  # s: the window tolerance
HALF_LAST_DIGIT_DEG = 0.05 + 1e-9  # deg: the self-check prints one decimal
FIVE_M = 5.0  # m


@pytest.fixture(scope="module")
def run_dir(bundled):
    """The default's ``run`` (CI's scenario loop's, or run once for the session)."""
    return bundled("coast")


@pytest.fixture(scope="module")
def tables(run_dir):
    """The run's own tables (the folder is shared: CI's sweep writes its sweep.parquet there)."""
    from ops_replay.sinks.tables_sweep import SWEEP_TABLE

    d = run_dir / "pslv_c25_coast"
    return {p.stem: pl.read_parquet(p) for p in d.glob("*.parquet") if p.name != SWEEP_TABLE}


@pytest.fixture(scope="module")
def summary(run_dir):
    return json.loads((run_dir / "pslv_c25_coast" / "summary.json").read_text())


def test_outputs_exist(run_dir):
    assert (run_dir / "pslv_c25_coast.rrd").stat().st_size > 0
    names = {p.name for p in (run_dir / "pslv_c25_coast").iterdir()}
    assert {
        "truth.parquet",
        "extrapolation.parquet",
        "visibility.parquet",
        "summary.json",
        "look_angles.parquet",
        "pointing.parquet",
    } <= names
    assert not any(n.endswith(".tmp") for n in names)


def test_truth_table_columns_and_grid(tables):
    truth = tables["truth"]
    for col in (
        "t_s",
        "x_ecef_m",
        "y_ecef_m",
        "z_ecef_m",
        "vx_ecef_m_s",
        "vy_ecef_m_s",
        "vz_ecef_m_s",
        "lat_deg",
        "lon_deg",
        "alt_m",
    ):
        assert col in truth.columns
    assert truth.height == 16_001
    t = truth["t_s"].to_numpy()
    assert t[0] == 405.0 and t[-1] == 2005.0
    np.testing.assert_allclose(np.diff(t), 0.1, atol=1e-9)


def test_truth_at_ignition_matches_self_check(tables):
    end = tables["truth"].filter(pl.col("t_s") == 2005.0)
    r = end.select("x_ecef_m", "y_ecef_m", "z_ecef_m").to_numpy()[0]
    assert np.linalg.norm(r - SELF_CHECK_END_ECEF_M) < FIVE_M
    lat, lon, alt = end["lat_deg"][0], end["lon_deg"][0], end["alt_m"][0]
    assert abs(lat - SELF_CHECK_END_GEODETIC[0]) < 0.0005 + 1e-9
    assert abs(lon - SELF_CHECK_END_GEODETIC[1]) < 0.0005 + 1e-9
    assert abs(alt - SELF_CHECK_END_GEODETIC[2]) < 5.0 + 1e-9  # m, printed to 0.01 km


def test_visibility_windows_match_self_check(tables):
    vis = tables["visibility"]
    assert set(vis["station"]) == set(SELF_CHECK_WINDOWS)
    for station, (aos, los, aos_tr, los_tr, max_el) in SELF_CHECK_WINDOWS.items():
        row = vis.filter(pl.col("station") == station).row(0, named=True)
        assert abs(row["aos_s"] - aos) <= HALF_SECOND, station
        assert abs(row["los_s"] - los) <= HALF_SECOND, station
        assert row["aos_truncated"] is aos_tr and row["los_truncated"] is los_tr, station
        assert abs(row["max_el_deg"] - max_el) <= HALF_LAST_DIGIT_DEG, station
    fiji = vis.filter(pl.col("station") == "SHIP_FIJI").row(0, named=True)
    assert abs(fiji["t_max_el_s"] - 1702.0) <= 1.0  # self-check: "53.3° at 1702 s, 250 km"
    assert abs(fiji["min_range_m"] - 250e3) <= 0.5e3


def test_window_edges_are_refined_below_the_sample(tables):
    """Edges come from refinement, not from the 10-Hz samples: at an untruncated AOS the
    elevation (from look_angles at the neighbouring samples) changes sign across the edge."""
    vis = tables["visibility"]
    looks = tables["look_angles"]
    row = vis.filter(pl.col("station") == "BRUNEI").row(0, named=True)
    aos = row["aos_s"]
    assert abs(aos * 10 - round(aos * 10)) > 1e-6  # not on the grid
    el = looks.filter((pl.col("station") == "BRUNEI") & (pl.col("t_s") - aos).abs().lt(0.1))
    el = el.sort("t_s")["el_deg"].to_numpy()
    assert el[0] < 0.0 < el[-1]


def test_stations_without_visibility(summary):
    assert NO_VISIBILITY <= set(summary["visibility"]["stations_without_visibility"])


def test_critical_event_seen_by_op1_only(summary):
    (ign,) = [e for e in summary["critical_events"] if e["code"] == "PS4_IGNITION"]
    assert ign["t_s"] == 2005.0
    assert [s["station"] for s in ign["visible_from"]] == ["OP1"]
    assert abs(ign["visible_from"][0]["el_deg"] - 24.0) < 0.5


def test_extrapolation_table_and_headline_errors(tables):
    ext = tables["extrapolation"]
    assert set(ext["chain"]) == {"ins", "gains", "truth_start"}
    assert set(ext["model"]) == {"two_body", "j2"}
    assert ext.height == 6 * 16_001
    end = ext.filter(pl.col("t_s") == 2005.0)

    def err(chain, model):
        return end.filter((pl.col("chain") == chain) & (pl.col("model") == model))["err_m"][0]

    # Issue #2: from the exact burn-out state, two-body TRAJEX ends 21.6 ± 0.3 km from the truth;
    # the J2-aware extrapolation stays within 30 m of the J2 + drag truth.
    assert abs(err("truth_start", "two_body") - 21.6e3) <= 0.3e3
    assert err("truth_start", "j2") <= 30.0
    # Errors are computed against the truth table, row by row.
    truth = tables["truth"].select("t_s", "x_ecef_m", "y_ecef_m", "z_ecef_m")
    one = ext.filter((pl.col("chain") == "gains") & (pl.col("model") == "j2")).join(
        truth, on="t_s", suffix="_truth"
    )
    d = (
        one.select(
            (pl.col("x_ecef_m") - pl.col("x_ecef_m_truth")) ** 2
            + (pl.col("y_ecef_m") - pl.col("y_ecef_m_truth")) ** 2
            + (pl.col("z_ecef_m") - pl.col("z_ecef_m_truth")) ** 2
        )
        .to_series()
        .sqrt()
        .to_numpy()
    )
    np.testing.assert_allclose(d, one["err_m"].to_numpy(), rtol=0, atol=1e-6)


def test_pointing_error_from_ship_fiji(tables, summary):
    """The two-body extrapolation points SHIP_FIJI's antenna ≈ 3° off near closest approach —
    wider than a 4.6 m S-band dish's beam — while the J2-aware one stays well inside it."""
    pt = tables["extrapolation_pointing"].filter(pl.col("station") == "SHIP_FIJI")
    assert pt.height > 0
    worst = pt.group_by("chain", "model").agg(pl.col("pointing_error_deg").max())
    two_body = worst.filter(pl.col("model") == "two_body")["pointing_error_deg"]
    j2 = worst.filter(pl.col("model") == "j2")["pointing_error_deg"]
    beam = summary["pointing"]["half_power_beamwidth_deg"]
    assert 1.9 < beam < 2.2  # 70 λ/D for 4.6 m at 2250 MHz = 2.03°
    assert (two_body > 2.5).all() and (two_body < 3.5).all()
    assert (j2 < beam / 2).all()
    # Samples only while SHIP_FIJI sees the vehicle.
    vis = tables["visibility"].filter(pl.col("station") == "SHIP_FIJI").row(0, named=True)
    assert pt["t_s"].min() >= vis["aos_s"] and pt["t_s"].max() <= vis["los_s"]


def test_look_angles_consistent_with_truth_rates(tables):
    """Range rate in the table equals the time derivative of the tabulated range."""
    lk = tables["look_angles"].filter(pl.col("station") == "SHIP_FIJI").sort("t_s")
    t = lk["t_s"].to_numpy()
    rng = lk["range_m"].to_numpy()
    num = np.gradient(rng, t)
    np.testing.assert_allclose(lk["range_rate_m_s"].to_numpy()[1:-1], num[1:-1], atol=0.05)
    el = np.radians(lk["el_deg"].to_numpy())
    np.testing.assert_allclose(
        np.radians(lk["el_rate_deg_s"].to_numpy())[1:-1], np.gradient(el, t)[1:-1], atol=1e-6
    )


def test_summary_headline_keys(summary):
    for key in (
        "scenario",
        "seed",
        "scenario_sha256",
        "coast",
        "truth",
        "extrapolation",
        "visibility",
        "critical_events",
        "pointing",
        "outputs",
    ):
        assert key in summary
    assert summary["coast"]["samples"] == 16_001
    sens = summary["truth"]["model_sensitivity_at_end_m"]
    assert abs(sens["two_body_vs_truth_m"] - 21.6e3) <= 0.3e3
    assert 20.0 <= sens["j2_only_vs_truth_m"] <= 26.0  # "J2 vs J2+drag: ≈ 23 m"
    assert math.isclose(
        summary["truth"]["end_osculating_eci"]["inclination_deg"], 19.2, abs_tol=0.05
    )


# --- the recording, read back (issue #2: "a test asserts entity paths, row counts and values
# against the tables") ---------------------------------------------------------------------

STATIONS = (
    "SHAR",
    "PORT_BLAIR",
    "BRUNEI",
    "BIAK",
    "CUIABA",
    "ALCANTARA",
    "SHIP_FIJI",
    "OP1",
    "OP2",
)


@pytest.fixture(scope="module")
def rrd(run_dir):
    return run_dir / "pslv_c25_coast.rrd"


def test_recording_reads_back_whole(rrd):
    from ops_replay.sinks.rerun.read import read_store

    read_store(rrd)  # RrdReader(path).store(): raises on a truncated or footer-less file


def test_recording_entity_paths(rrd):
    from ops_replay.sinks.rerun.read import entity_paths

    paths = entity_paths(rrd)
    expected = {
        "/world/earth",
        "/world/truth/track",
        "/world/truth/vehicle",
        "/map/vehicle",
        "/map/ground_track",
        "/series/altitude_km",
        "/series/inertial_speed_m_s",
        "/events",
    }
    for chain in ("ins", "gains", "truth_start"):
        for model in ("two_body", "j2"):
            expected |= {
                f"/world/extrapolation/{chain}/{model}/track",
                f"/series/extrapolation_error_m/{chain}/{model}",
            }
    for st in STATIONS:
        expected |= {
            f"/world/stations/{st}",
            f"/map/stations/{st}",
            f"/visibility/{st}",
            f"/series/look_angles/{st}/el_deg",
        }
    for st in ("SHIP_FIJI", "OP1"):
        expected.add(f"/series/pointing_error_deg/{st}/ins/two_body")
    missing = expected - paths
    assert not missing, sorted(missing)


def test_recording_rows_and_values_match_tables(rrd, tables):
    from ops_replay.sinks.rerun.read import column_values, read_entity

    truth = tables["truth"]
    alt = read_entity(rrd, "/series/altitude_km")
    assert alt.height == 16_001
    np.testing.assert_allclose(
        column_values(alt, "Scalars:scalars"), truth["alt_m"].to_numpy() / 1e3, rtol=0, atol=1e-9
    )
    # flight_time is a duration since lift-off; utc is lift-off + t.
    ft = alt["flight_time"].dt.total_nanoseconds().to_numpy() / 1e9
    np.testing.assert_allclose(ft, truth["t_s"].to_numpy(), atol=1e-6)
    assert (alt["utc"].cast(pl.Int64).to_numpy() == truth["utc"].cast(pl.Int64).to_numpy()).all()

    veh = read_entity(rrd, "/world/truth/vehicle")
    assert veh.height == 16_001
    pos = column_values(veh, "Points3D:positions").astype(float)
    ref = truth.select("x_ecef_m", "y_ecef_m", "z_ecef_m").to_numpy()
    assert np.abs(pos - ref).max() < 1.0  # m: Rerun stores 3-D positions as float32

    geo = read_entity(rrd, "/map/vehicle")
    assert geo.height == 16_001
    latlon = column_values(geo, "GeoPoints:positions")
    np.testing.assert_allclose(latlon[:, 0], truth["lat_deg"].to_numpy(), atol=1e-9)

    ext = tables["extrapolation"]
    for chain in ("ins", "gains", "truth_start"):
        for model in ("two_body", "j2"):
            df = read_entity(rrd, f"/series/extrapolation_error_m/{chain}/{model}")
            assert df.height == 16_001
            want = ext.filter((pl.col("chain") == chain) & (pl.col("model") == model))
            np.testing.assert_allclose(
                column_values(df, "Scalars:scalars"),
                want["err_m"].to_numpy(),
                rtol=1e-12,
                atol=1e-9,
            )

    el = read_entity(rrd, "/series/look_angles/SHIP_FIJI/el_deg")
    want = tables["look_angles"].filter(pl.col("station") == "SHIP_FIJI")
    np.testing.assert_allclose(
        column_values(el, "Scalars:scalars"), want["el_deg"].to_numpy(), atol=1e-9
    )

    ev = read_entity(rrd, "/events")
    assert ev.height == tables["events"].height
    assert set(column_values(ev, "TextLog:text")) == set(tables["events"]["text"])


def test_recording_visibility_lanes_follow_windows(rrd, tables):
    from ops_replay.sinks.rerun.read import column_values, read_entity

    lane = read_entity(rrd, "/visibility/SHIP_FIJI")
    t = lane["flight_time"].dt.total_nanoseconds().to_numpy() / 1e9
    states = list(column_values(lane, "StateChange:state"))
    win = tables["visibility"].filter(pl.col("station") == "SHIP_FIJI").row(0, named=True)
    changes = dict(zip(np.round(t, 3), states, strict=True))
    assert any(abs(tc - win["aos_s"]) < 1e-3 for tc in changes)
    assert any(abs(tc - win["los_s"]) < 1e-3 for tc in changes)


def test_recording_has_default_blueprint(rrd):
    from ops_replay.sinks.rerun.read import blueprint_timeline, blueprint_views

    views = blueprint_views(rrd)
    assert views, "no blueprint embedded"
    assert blueprint_timeline(rrd) == "flight_time"
    # Rerun stores view classes by short name: 3-D scene, map, plots, visibility lanes, log.
    assert {"3D", "Map", "TimeSeries", "StateTimeline", "TextLog"} <= {v["class"] for v in views}
    origins = {v["origin"] for v in views}
    assert {"/world", "/map", "/visibility", "/events"} <= origins


# --- determinism ------------------------------------------------------------------------------


def test_same_scenario_and_seed_give_identical_outputs(run_dir, tables, tmp_path):
    """A second run of the default, as a user runs it (a fresh process, not quiet), gives the
    same tables, summary and recording; it prints the summary and leaves no traceback. (The one
    deliberate second run of a bundled scenario: reproducibility needs two.)"""
    import subprocess
    import sys

    from ops_replay.sinks.rerun.read import read_all

    res = subprocess.run(
        [sys.executable, "-m", "ops_replay", "run", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env={"CI": "1", "PATH": "/usr/bin:/bin"},
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert "PS4_IGNITION at 2005.0 s seen by: OP1" in res.stdout
    assert "Traceback" not in res.stderr
    for name, df in tables.items():
        again = pl.read_parquet(tmp_path / "pslv_c25_coast" / f"{name}.parquet")
        assert df.equals(again), name
    s1 = json.loads((run_dir / "pslv_c25_coast" / "summary.json").read_text())
    s2 = json.loads((tmp_path / "pslv_c25_coast" / "summary.json").read_text())
    s1.pop("outputs")
    s2.pop("outputs")
    assert s1 == s2
    a = read_all(run_dir / "pslv_c25_coast.rrd")
    b = read_all(tmp_path / "pslv_c25_coast.rrd")
    assert a.keys() == b.keys()
    for key, fa in a.items():
        fb = b[key]
        if key[1]:  # static: each component's last value is what counts; its rows and columns
            # come in any order from one process to another (tools/compare_outputs.py alike)
            fa, fb = (
                f.select(sorted(f.columns)).select(pl.all().drop_nulls().last()) for f in (fa, fb)
            )
        assert fa.equals(fb), key


def test_another_seed_changes_the_chains_not_the_truth(tables, tmp_path):
    assert main(["run", "--quiet", "--seed", "7", "--out", str(tmp_path)]) == 0
    d = tmp_path / "pslv_c25_coast"
    assert tables["truth"].equals(pl.read_parquet(d / "truth.parquet"))
    ext = pl.read_parquet(d / "extrapolation.parquet")
    ins = (pl.col("chain") == "ins") & (pl.col("t_s") == 2005.0)
    assert ext.filter(ins)["err_m"][0] != tables["extrapolation"].filter(ins)["err_m"][0]
    exact = (pl.col("chain") == "truth_start") & (pl.col("t_s") == 2005.0)
    assert ext.filter(exact)["err_m"].to_list() == (
        tables["extrapolation"].filter(exact)["err_m"].to_list()
    )


# --- the CLI, as a user runs it ---------------------------------------------------------------


def test_cli_run_unwritable_output_is_one_line_exit_2(tmp_path):
    import subprocess
    import sys

    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    res = subprocess.run(
        [sys.executable, "-m", "ops_replay", "run", "--quiet", "--out", str(blocker / "x")],
        capture_output=True,
        text=True,
        env={"CI": "1", "PATH": "/usr/bin:/bin"},
        timeout=300,
    )
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ops-replay: "), res.stderr
    assert str(blocker / "x") in lines[0]


# --- expectations and --check (issue #3 §9, the CI gate) --------------------------------------


def test_check_passes_on_the_default(summary):
    """The default's [expect] bounds hold on its summary (what ``run --check`` checks)."""
    assert expectation_failures(summary, "scenarios/pslv_c25_coast.toml") == []


def test_check_fails_naming_the_bound(tmp_path, capsys):
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH

    text = DEFAULT_SCENARIO_PATH.read_text().replace(
        '"pointing.max_error_deg.SHIP_FIJI.truth_start.j2" = { max = 0.1 }',
        '"pointing.max_error_deg.SHIP_FIJI.truth_start.j2" = { max = 0.001 }',
    )
    bad = tmp_path / "impossible.toml"
    bad.write_text(text)
    assert main(["run", str(bad), "--quiet", "--check", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "pointing.max_error_deg.SHIP_FIJI.truth_start.j2" in err[0] and "> max 0.001" in err[0]
    assert (tmp_path / "pslv_c25_coast.rrd").exists()  # outputs are kept for the CI artifact


def test_check_unknown_key_is_bad_input(tmp_path, capsys):
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH

    text = DEFAULT_SCENARIO_PATH.read_text().replace('"truth.end.alt_m"', '"truth.end.altitude"')
    bad = tmp_path / "typo.toml"
    bad.write_text(text)
    assert main(["run", str(bad), "--quiet", "--check", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expect.truth.end.altitude" in err[0]

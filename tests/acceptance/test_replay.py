"""Issue #5: capture → replay gives what run gives; damaged and truth-less captures; live,
paced streaming; training scenarios with faults."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import polars as pl
import pytest

from ops_replay.cli import main
from ops_replay.scenario import DEFAULT_SCENARIO_PATH
from tests.acceptance.conftest import expectation_failures

ROOT = DEFAULT_SCENARIO_PATH.parents[1]
TABLES = (
    "truth",
    "extrapolation",
    "visibility",
    "look_angles",
    "measurements",
    "estimates",
    "pointing",
    "extrapolation_pointing",
    "events",
)
ENV = {**os.environ, "CI": "1"}


@pytest.fixture(scope="module")
def outputs(bundled):
    """The default's run, its capture and the capture's replay (CI's scenario loop's, or run
    once for the session)."""
    out = bundled("coast")
    bundled("replay")  # after the capture
    return SimpleNamespace(run=out, mcap=out / "pslv_c25_coast.mcap", replay=out / "replay")


def _summary(path):
    s = json.loads(path.read_text())
    for key in ("outputs", "replay"):
        s.pop(key, None)
    return s


def _same_outputs(a, b):
    for name in TABLES:
        x = pl.read_parquet(a / "pslv_c25_coast" / f"{name}.parquet")
        y = pl.read_parquet(b / "pslv_c25_coast" / f"{name}.parquet")
        assert x.equals(y), name
    assert _summary(a / "pslv_c25_coast" / "summary.json") == _summary(
        b / "pslv_c25_coast" / "summary.json"
    )


def test_replay_of_a_capture_equals_the_run(outputs):
    """Round trip: the same estimates, pointing and summary figures — identical."""
    _same_outputs(outputs.run, outputs.replay)


def test_rewritten_capture_replays_to_the_same_figures(outputs, tmp_path):
    from ops_replay.sinks.mcap_read import rewrite_capture

    other = tmp_path / "rewritten.mcap"
    rewrite_capture(outputs.mcap, other, use_statistics=True, enable_data_crcs=True)
    assert other.read_bytes() != outputs.mcap.read_bytes()
    assert main(["replay", str(other), "--quiet", "--out", str(tmp_path / "r")]) == 0
    _same_outputs(outputs.run, tmp_path / "r")


def test_truncated_capture_replays_with_distinct_exit_code(outputs, tmp_path):
    data = outputs.mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.9)])
    res = subprocess.run(
        [sys.executable, "-m", "ops_replay", "replay", str(cut), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=300,
        cwd=ROOT,
    )
    assert res.returncode == 3, res.stderr
    assert "Traceback" not in res.stderr
    assert "capture damaged" in res.stderr and "truncated" in res.stderr
    s = json.loads((tmp_path / "o" / "pslv_c25_coast" / "summary.json").read_text())
    assert s["replay"]["damaged"] and s["replay"]["damage"]["truncated"]
    # What was recovered was replayed: the radar stream is shorter than the run's.
    full = pl.read_parquet(outputs.run / "pslv_c25_coast" / "measurements.parquet")
    part = pl.read_parquet(tmp_path / "o" / "pslv_c25_coast" / "measurements.parquet")
    assert 0 < part.height <= full.height


def test_capture_without_truth(outputs, tmp_path):
    """A real capture has no truth: the replay says so, error figures are null, the
    consistency figure (NIS) and the residuals remain."""
    from dataclasses import replace

    from ops_replay.sinks.mcap_capture import write_capture
    from ops_replay.sinks.mcap_read import read_capture
    from ops_replay.sinks.rerun.read import entity_paths

    cap = read_capture(outputs.mcap)
    real = tmp_path / "real.mcap"
    write_capture(replace(cap, truth=None), real)
    assert main(["replay", str(real), "--quiet", "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "pslv_c25_coast" / "summary.json").read_text())
    assert s["capture"]["has_truth"] is False and "no truth" in s["capture"]["note"]
    ekf = s["filters"]["SHIP_FIJI"]["ekf"]
    assert ekf["pos_rms_m"] is None and ekf["inside_3sigma"]["range"] is None
    assert 2.5 < ekf["nis_mean"] < 3.5
    rrd = tmp_path / "o" / "pslv_c25_coast.rrd"
    paths = entity_paths(rrd)
    assert "/tracking/SHIP_FIJI/ekf/residual/range_m" in paths
    assert not any(p.startswith("/tracking/SHIP_FIJI/ekf/error/") for p in paths)
    # The default layout shows residuals and NIS instead of the (empty) error figures.
    from ops_replay.sinks.rerun.read import blueprint_views

    origins = {v["origin"] for v in blueprint_views(rrd)}
    # One view per innovation component (range m, azimuth and elevation mrad), each on its scale.
    for leaf in ("range_m", "az_mrad", "el_mrad"):
        assert f"/tracking/SHIP_FIJI/ekf/residual/{leaf}" in origins, leaf
    assert not any(o.startswith("/tracking/SHIP_FIJI/ekf/error") for o in origins)


def test_live_max_speed_streams_the_whole_recording(outputs, tmp_path):
    from ops_replay.sinks.rerun.read import column_values, read_entity, read_store

    cap = outputs.mcap
    assert main(["replay", str(cap), "--speed", "max", "--quiet", "--out", str(tmp_path)]) == 0
    live = tmp_path / "pslv_c25_coast_live.rrd"
    read_store(live)  # complete: footer written
    a = read_entity(tmp_path / "pslv_c25_coast.rrd", "/series/altitude_km")
    b = read_entity(live, "/series/altitude_km")
    assert (column_values(a, "Scalars:scalars") == column_values(b, "Scalars:scalars")).all()


def test_ctrl_c_leaves_a_complete_live_recording(outputs, tmp_path):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ops_replay",
            "replay",
            str(outputs.mcap),
            "--speed",
            "1",
            "--quiet",
            "--out",
            str(tmp_path),
        ],
        env=ENV,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    live = tmp_path / "pslv_c25_coast_live.rrd"
    # The replay's own outputs come first, then the paced stream; the live recording has no
    # name while it streams (atomic outputs) and is put in place, complete, at the interrupt.
    summary = tmp_path / "pslv_c25_coast" / "summary.json"
    deadline = time.monotonic() + 120
    while not summary.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)  # a couple of seconds of flight streamed
    assert proc.poll() is None and not live.exists()
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    from ops_replay.sinks.rerun.read import read_entity, read_store

    read_store(live)
    rows = read_entity(live, "/series/altitude_km").height
    assert 0 < rows < 16_001


@pytest.mark.parametrize(
    "name", ["radar_dropout_at_cpa", "outlier_burst", "ins_failure_and_station_lost"]
)
def test_training_scenarios_hold_their_expectations(name, bundled):
    d = bundled(f"training/{name}") / f"training_{name}"
    s = json.loads((d / "summary.json").read_text())
    assert expectation_failures(s, f"scenarios/training/{name}.toml") == []
    events = pl.read_parquet(d / "events.parquet")
    assert events.filter(pl.col("code").str.starts_with("FAULT_")).height >= 1
    if name == "ins_failure_and_station_lost":
        assert any("ins" in n for n in s["capture"]["chains_missing"])
        pt = pl.read_parquet(d / "pointing.parquet")
        assert not pt["source"].str.starts_with("ins").any()
    if name == "radar_dropout_at_cpa":
        m = pl.read_parquet(d / "measurements.parquet").filter(pl.col("station") == "SHIP_FIJI")
        assert m.filter(pl.col("t_s").is_between(1690.0, 1714.9)).height == 0


def test_telemetry_streams_follow_the_receiving_stations():
    """INS/GAINS frames at 2 Hz wherever a station sees the vehicle, named by the station that
    received them; a lost station receives nothing, a failed chain sends nothing."""
    import numpy as np

    from ops_replay.pipeline.simulate import simulate_capture
    from ops_replay.scenario import load_scenario

    cap = simulate_capture(load_scenario(DEFAULT_SCENARIO_PATH))
    by = {n.chain: n for n in cap.nav}
    gains = by["gains"]
    assert np.allclose(np.diff(gains.t_s).min(), 0.5)
    # the coverage gap between BIAK (LOS 1207.1 s) and SHIP_FIJI (AOS 1479.9 s) has no frames
    assert not ((gains.t_s > 1207.5) & (gains.t_s < 1479.5)).any()
    assert {"PORT_BLAIR", "BRUNEI", "BIAK", "SHIP_FIJI", "OP1"} <= set(gains.station)
    assert len(gains.t_s) > 2000
    faulty = simulate_capture(
        load_scenario(
            DEFAULT_SCENARIO_PATH.parent / "training" / "ins_failure_and_station_lost.toml"
        )
    )
    by = {n.chain: n for n in faulty.nav}
    assert by["ins"].t_s.size == 0
    g = by["gains"]
    assert "BIAK" not in set(g.station[(g.t_s >= 950.0) & (g.t_s < 1070.0)])

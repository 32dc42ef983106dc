"""The Monte Carlo's sinks, on synthetic products (no pipeline): the recording read back (per
step mean and N-run bounds on ``flight_time``, a recording id of its own), and
``montecarlo.json`` written whole."""

from __future__ import annotations

import json
import uuid
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from scipy.stats import chi2

from ops_replay.products import RunInfo
from ops_replay.products.montecarlo import (
    ConsistencySeries,
    FilterConsistency,
    MonteCarloProducts,
)
from ops_replay.products.summary import MonteCarloSummary, parse_summary
from ops_replay.sinks.json_file import write_montecarlo
from ops_replay.sinks.rerun import montecarlo, paths, stream, style
from ops_replay.sinks.rerun.read import (
    blueprint_timeline,
    blueprint_views,
    entity_paths,
    read_entity,
    recording_info,
)

from .products.samples import montecarlo_summary

RUNS = 20


def series(rng, dof: int, t_s: np.ndarray) -> ConsistencySeries:
    """N-run averages of χ²(dof) draws, one per step, against the χ²(N·dof)/N bounds."""
    tail = 0.5 * (1.0 - 0.95)
    lo, hi = chi2.ppf([tail, 1.0 - tail], dof * RUNS) / RUNS
    mean = rng.chisquare(dof, size=(RUNS, t_s.size)).mean(axis=0)
    mean[0] = np.nan  # no accepted update at the first step
    ok = np.isfinite(mean)
    inside = float(np.mean((mean[ok] >= lo) & (mean[ok] <= hi)))
    return ConsistencySeries(dof, float(lo), float(hi), inside, mean)


@pytest.fixture(scope="module")
def products() -> MonteCarloProducts:
    rng = np.random.default_rng(12)
    t_s = 1522.2 + 0.1 * np.arange(50)
    info = RunInfo("mc_test", "ab" * 32, 7, 1_383_642_480_000_000_000, study="pslv_coast")
    cons = (
        FilterConsistency(
            "BIAK",
            "ekf",
            t_s,
            {
                "nis": series(rng, 3, t_s),
                "nees_pos": series(rng, 3, t_s),
                "nees": series(rng, 9, t_s),
            },
        ),
        FilterConsistency(
            "BIAK", "lkf_polar", t_s, {"nis": series(rng, 3, t_s), "nees_pos": series(rng, 3, t_s)}
        ),
    )
    summary = MonteCarloSummary.model_validate(
        {**montecarlo_summary(), "scenario": info.scenario_name, "runs": RUNS,
         "seeds": list(range(RUNS))}
    )  # fmt: skip
    return MonteCarloProducts(info, RUNS, cons, summary)


@pytest.fixture(scope="module")
def rrd(products, tmp_path_factory) -> Path:
    previous = rr.strict_mode()
    rr.set_strict_mode(True)
    try:
        return montecarlo.write_recording(products, tmp_path_factory.mktemp("mc") / "mc.rrd")
    finally:
        rr.set_strict_mode(previous)


def test_one_entity_per_station_filter_statistic(rrd):
    got = {p for p in entity_paths(rrd) if not p.startswith("/__properties")}
    assert got == {
        "/montecarlo/BIAK/ekf/nis",
        "/montecarlo/BIAK/ekf/nees_pos",
        "/montecarlo/BIAK/ekf/nees",
        "/montecarlo/BIAK/lkf_polar/nis",
        "/montecarlo/BIAK/lkf_polar/nees_pos",
    }


def test_mean_and_bounds_per_step(rrd, products):
    for fc in products.consistency:
        for stat, c in fc.stats.items():
            df = read_entity(rrd, f"/montecarlo/{fc.station}/{fc.filter}/{stat}")
            assert df.height == fc.t_s.size
            values = np.asarray(df["Scalars:scalars"].to_list(), dtype=np.float64)
            np.testing.assert_array_equal(values[:, 0], c.mean)  # NaN at the first step kept
            np.testing.assert_array_equal(values[:, 1:], np.tile([c.lower, c.upper], (50, 1)))
            t_s = df["flight_time"].dt.total_nanoseconds().to_numpy() / 1e9
            np.testing.assert_allclose(t_s, fc.t_s, rtol=0, atol=1e-9)  # 1 ns
            legend = read_entity(rrd, f"/montecarlo/{fc.station}/{fc.filter}/{stat}", static=True)
            assert legend["SeriesLines:names"][0].to_list() == [
                f"mean {stat} (20 runs)",
                "95% lower",
                "95% upper",
            ]


def test_recording_id_is_the_runs_not_the_scenarios(rrd, products):
    info = recording_info(rrd)
    # a blueprint of its own: not the run's application id (the viewer keeps one per id)
    assert info["application_id"] == f"ops-replay-{products.info.scenario_name}-montecarlo"
    assert info["application_id"] != stream.application_id(products.info)
    # its own blueprint, under its own application id
    assert [b["application_id"] for b in info["blueprints"]] == [info["application_id"]]
    want = uuid.uuid5(stream.RECORDING_NAMESPACE, f"{'ab' * 32}:7:montecarlo:{RUNS}")
    assert info["recording_id"] == str(want) != stream.recording_id(products.info)


def test_blueprint_a_view_per_statistic_each_filter_named_once_per_station(rrd, products):
    views = blueprint_views(rrd)
    logged = entity_paths(rrd)
    assert views and all(v["class"] == "TimeSeries" for v in views)
    assert {v["origin"] for v in views} <= logged  # no view of data the recording lacks
    want = {
        paths.montecarlo(fc.station, fc.filter, stat)
        for fc in products.consistency
        for stat in fc.stats
    }
    assert {v["origin"] for v in views} == want
    names = [v["name"] for v in views]
    assert len(set(names)) == len(names)  # no duplicated titles
    for fc in products.consistency:
        label = style.filter_label(fc.filter)
        mine = [
            v["name"]
            for v in views
            if v["origin"].startswith(f"/montecarlo/{fc.station}/{fc.filter}/")
        ]
        assert all(n.startswith(f"{label}: ") for n in mine)
    assert blueprint_timeline(rrd) == stream.FLIGHT_TIME


def view_range_s(view) -> tuple[float, float]:
    """The x range a time-series view shows, in seconds (absolute boundaries)."""
    (rng,) = view.properties["TimeAxis"].view_range.as_arrow_array().to_pylist()
    return rng["start"] / 1e9, rng["end"] / 1e9


def test_blueprint_views_cover_the_pass(products):
    for fc in products.consistency:
        views = montecarlo.filter_views(fc, products.runs)
        assert len(views) == len(fc.stats)  # no spread in these products: no RMS view
        for view in views:
            start_s, end_s = view_range_s(view)
            assert start_s <= fc.t_s[0] + 1e-9 and end_s >= fc.t_s[-1] - 1e-9


def test_rms_spread_per_step(tmp_path, products):
    rng = np.random.default_rng(3)
    fc = products.consistency[0]
    spread = {
        "pos_rms_m": rng.uniform(10, 20, fc.t_s.size),
        "pos_sigma_m": np.full(fc.t_s.size, 15.0),
    }
    with_spread = replace(products, consistency=(replace(fc, spread=spread),))
    path = montecarlo.write_recording(with_spread, tmp_path / "s.rrd")
    df = read_entity(path, paths.montecarlo(fc.station, fc.filter, paths.POS_RMS_M))
    values = np.asarray(df["Scalars:scalars"].to_list(), dtype=np.float64)
    np.testing.assert_array_equal(
        values, np.stack([spread["pos_rms_m"], spread["pos_sigma_m"]], -1)
    )
    origins = {v["origin"] for v in blueprint_views(path)}
    assert paths.montecarlo(fc.station, fc.filter, paths.POS_RMS_M) in origins


def test_json_is_the_summary_written_whole(products, tmp_path):
    path = write_montecarlo(products, tmp_path / "a" / "mc_test")
    assert path == tmp_path / "a" / "mc_test" / "montecarlo.json"
    assert json.loads(path.read_text()) == products.summary.model_dump()
    assert parse_summary(MonteCarloSummary, path.read_text()) == products.summary
    assert [p.name for p in path.parent.iterdir()] == ["montecarlo.json"]  # no .tmp left


def test_a_monte_carlo_with_a_non_finite_figure_writes_nothing(monkeypatch, tmp_path):
    """As a run refuses a summary with NaN or inf (one line, exit 2), so does a Monte Carlo:
    montecarlo.json and its recording are not written."""
    from dataclasses import replace as dc_replace

    from ops_replay.errors import ScenarioError
    from ops_replay.pipeline import montecarlo as mc
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH, load_scenario

    sc = load_scenario(DEFAULT_SCENARIO_PATH)
    real = mc.run_campaign

    def poisoned(*args, **kwargs):
        p = real(*args, **kwargs)
        bad = p.summary.model_dump()
        station = next(iter(bad["filters"]))
        name = next(iter(bad["filters"][station]))
        bad["filters"][station][name]["nis_mean"] = float("nan")
        return dc_replace(p, summary=type(p.summary).model_validate(bad))

    monkeypatch.setattr(mc, "run_campaign", poisoned)
    with pytest.raises(ScenarioError, match=r"non-finite number for filters\..*nis_mean"):
        mc.execute(sc, tmp_path, runs=2, quiet=True, workers=1)
    assert not list(tmp_path.rglob("*.json")) and not list(tmp_path.rglob("*.rrd"))


def test_a_numeric_failure_while_the_monte_carlo_writes_leaves_nothing(
    monkeypatch, tmp_path, products
):
    """A numeric failure in the recording sink, after montecarlo.json is complete: one line
    (a ScenarioError naming the scenario and the error), and neither file is named."""
    from ops_replay.errors import ScenarioError
    from ops_replay.pipeline import montecarlo as mc
    from ops_replay.scenario import DEFAULT_SCENARIO_PATH, load_scenario
    from ops_replay.sinks.rerun import montecarlo as mc_sink

    sc = load_scenario(DEFAULT_SCENARIO_PATH)
    real = mc_sink.write_recording

    def failing(*args, **kwargs):
        real(*args, **kwargs)
        np.linalg.inv(np.zeros((6, 6)))

    monkeypatch.setattr(mc, "run_montecarlo", lambda *args, **kwargs: products)
    monkeypatch.setattr(mc_sink, "write_recording", failing)
    with pytest.raises(ScenarioError, match="LinAlgError: Singular matrix") as err:
        mc.execute(sc, tmp_path, runs=RUNS, quiet=True)
    assert "\n" not in str(err.value) and str(sc.path) in str(err.value)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == []

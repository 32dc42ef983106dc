"""The Monte Carlo in batches (issue #15 §1): the figures of N runs from mergeable sums equal
the present code's (a golden file saved before the batching, at N = 20) to 1e-12 relative,
whatever the batch size; a run's seed computed alone is spawn's; one batch's sums give a single
run's figures exactly; and the peak memory does not grow with N."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ops_replay.pipeline import montecarlo as mc
from ops_replay.products.summary import summary_json
from ops_replay.scenario import DEFAULT_SCENARIO_PATH, load_scenario

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
SHORT = Path(__file__).resolve().parent / "short_pass.toml"
REL = 1e-12


def compare(got, want, path="", rel=REL) -> list[str]:
    """Every difference between two JSON values: keys, lengths, exact ints and strings,
    floats beyond ``rel`` relative."""
    out = []
    if isinstance(want, dict):
        if not isinstance(got, dict) or got.keys() != want.keys():
            return [f"{path}: keys {sorted(got) if isinstance(got, dict) else got!r}"]
        for k in want:
            out += compare(got[k], want[k], f"{path}.{k}", rel)
    elif isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return [f"{path}: {got!r} != {want!r}"]
        for i, (a, b) in enumerate(zip(got, want, strict=True)):
            out += compare(a, b, f"{path}[{i}]", rel)
    elif isinstance(want, float) and isinstance(got, float):
        if not abs(got - want) <= rel * abs(want):
            out.append(f"{path}: {got!r} != {want!r}")
    elif got != want or type(got) is not type(want):
        out.append(f"{path}: {got!r} != {want!r}")
    return out


def test_a_runs_seed_alone_is_spawns():
    children = np.random.SeedSequence(20131105).spawn(30)
    spawned = [int(c.generate_state(1, dtype=np.uint32)[0]) for c in children]
    assert mc.derive_seeds(20131105, 30) == spawned
    assert mc.derive_seeds(20131105, 7, start=23) == spawned[23:]


@pytest.mark.slow  # ≈ 15 s: the default scenario's 20 runs
def test_batches_reproduce_the_golden_file_of_the_code_before_them():
    """N = 20 in batches of 7, 7, 6 (odd ones padded), TRAJEX chunks of 14: montecarlo.json
    and the recording's per-step series as the all-runs-at-once code gave them."""
    sc = load_scenario(DEFAULT_SCENARIO_PATH)
    p = mc.run_campaign(sc, 20, batch_runs=7, chunk_runs=14)
    got = json.loads(summary_json(p.summary))
    want = json.loads((GOLDEN / "montecarlo_n20.json").read_text())
    assert compare(got, want) == []
    series = np.load(GOLDEN / "montecarlo_n20.npz")
    seen = set()
    for fc in p.consistency:
        base = f"{fc.station}/{fc.filter}"
        arrays = {"t_s": fc.t_s} | {f"spread/{k}": v for k, v in fc.spread.items()}
        for k, c in fc.stats.items():
            arrays[f"{k}/mean"] = c.mean
            arrays[f"{k}/bounds"] = np.array([c.lower, c.upper])
        for k, v in arrays.items():
            ref = series[f"{base}/{k}"]
            np.testing.assert_allclose(v, ref, rtol=REL, atol=0, equal_nan=True, err_msg=k)
            seen.add(f"{base}/{k}")
    assert seen == set(series.files)


@pytest.mark.slow  # ≈ 25 s: 20 runs of the flight to separation
def test_batches_reproduce_the_golden_file_with_a_burn():
    """The figures pooled after PS4 ignition (``after_ignition``) too."""
    path = DEFAULT_SCENARIO_PATH.parent / "pslv_c25_to_separation.toml"
    p = mc.run_campaign(load_scenario(path), 20, batch_runs=7, chunk_runs=14)
    got = json.loads(summary_json(p.summary))
    want = json.loads((GOLDEN / "montecarlo_separation_n20.json").read_text())
    assert compare(got, want) == []


@pytest.fixture(scope="module")
def short():
    sc = load_scenario(SHORT)
    return sc, mc.campaign_context(sc)


def test_batch_size_changes_nothing_but_rounding(short):
    sc, ctx = short
    one = mc.run_campaign(sc, 6, batch_runs=6, ctx=ctx)
    for batch in (1,):
        other = mc.run_campaign(sc, 6, batch_runs=batch, chunk_runs=4, ctx=ctx)
        assert compare(other.summary.model_dump(), one.summary.model_dump(), rel=1e-13) == []


def test_one_batchs_sums_give_a_runs_figures(short):
    """The sums of one run, finished, are the single-run figures of
    :func:`~ops_replay.pipeline.tracking.pooled_statistics` exactly (the same selections)."""
    from ops_replay.pipeline.tracking import (
        estimate_errors,
        pooled_statistics,
        radar_passes,
        run_filters,
    )

    sc, ctx = short
    seeds = mc.derive_seeds(sc.seed, 2)
    init = mc.init_source_states(sc, ctx.fr, seeds, ctx.heads)
    for rp in radar_passes(sc, ctx.tracks, ctx.looks, n_runs=2, seeds=seeds):
        src = init[int(rp.idx[0])]
        for name in sc.tracking.filters:
            res = run_filters(
                sc, ctx.fr, rp, ctx.nominal, src, [name], use_filterpy=False, thrust=ctx.thrust
            )
            fp = res[name]
            geom = res.get("ekf_geometry") if name == "ekf" else None
            err = estimate_errors(name, fp, rp, ctx.fr, ctx.truth, geom)
            want = pooled_statistics(sc, rp, fp, err, ctx.cpa_s[rp.station])
            got = mc.pooled_figures(mc.filter_sums(sc, rp, fp, err, ctx.cpa_s[rp.station]))
            assert got.keys() == want.keys()
            assert compare(got, want, rel=1e-15) == [], name


def _peak_tree_rss(argv: list[str]) -> tuple[int, float]:
    """Run ``argv``; the peak of the summed RSS of its process tree (sampled every 20 ms)."""
    import psutil

    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    root = psutil.Process(proc.pid)
    peak = 0
    t0 = time.perf_counter()
    while proc.poll() is None:
        total = 0
        try:
            for p in [root, *root.children(recursive=True)]:
                try:
                    total += p.memory_info().rss
                except psutil.NoSuchProcess:
                    pass
        except psutil.NoSuchProcess:
            break
        peak = max(peak, total)
        time.sleep(0.02)
    assert proc.wait() == 0, argv
    return peak, time.perf_counter() - t0


@pytest.mark.slow  # ≈ 30 s: 250 runs in two commands
def test_peak_memory_does_not_grow_with_the_runs(tmp_path):
    """The peak at N = 200 within 10 % of the peak at N = 50 (the code before the batches held
    every run: ≈ 1.3 MB a run on this short pass, +200 MB at N = 200); batches of 25."""
    base = [sys.executable, "-m", "ops_replay", "montecarlo", str(SHORT), "--quiet"]
    base += ["--workers", "1", "--batch-runs", "25", "--out", str(tmp_path)]
    peaks = {}
    for n in (50, 200):
        peaks[n], _ = _peak_tree_rss([*base, "--runs", str(n)])
    assert peaks[200] <= 1.10 * peaks[50], peaks
    assert (
        json.loads((tmp_path / "campaign_short_pass" / "montecarlo.json").read_text())["runs"]
        == 200
    )

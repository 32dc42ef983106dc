"""A sweep's bad input is refused before anything runs, in one line naming the key (exit 2);
10^6 combinations are refused with the count and the bound (issue #15 §3)."""

from __future__ import annotations

import time

import pytest

from ops_replay.cli import main
from ops_replay.pipeline import sweep
from ops_replay.scenario import DEFAULT_SCENARIO_PATH


def _refused(capsys, tmp_path, *over: str, extra: tuple[str, ...] = ()) -> str:
    argv = ["sweep", str(DEFAULT_SCENARIO_PATH), "--workers", "1", "--out", str(tmp_path)]
    for o in over:
        argv += ["--over", o]
    t0 = time.perf_counter()
    assert main([*argv, *extra]) == 2
    assert time.perf_counter() - t0 < 30  # refused before any run (a run is ≈ 10 s)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ops-replay: "), err
    assert not list(tmp_path.iterdir())  # nothing written
    return err


def test_a_million_combinations_are_refused_with_the_count_and_the_bound(capsys, tmp_path):
    vals = ",".join(str(i) for i in range(100))
    err = _refused(capsys, tmp_path, f"tracking.gate_chi2={vals}", f"seed={vals}",
                   f"tracking.mask_deg={vals}")  # fmt: skip
    assert "1,000,000 combinations (100 × 100 × 100)" in err and "10,000" in err


@pytest.mark.parametrize(
    ("over", "named"),
    [
        ("tracking.sigma_az=1,2", "--over tracking.sigma_az: not a key of the scenario"),
        ("nosuch.key=1", "--over nosuch.key: not a key"),
        ("tracking=1", "--over tracking: names a table"),
        ("stations.99.lat_deg=1", "--over stations.99.lat_deg: stations is a list of 9"),
        ("tracking.sigma_az_mrad=1,-2", "--over tracking.sigma_az_mrad=-2"),
        ("tracking.sigma_az_mrad=1,abc", "--over tracking.sigma_az_mrad='abc'"),
        ("tracking.sigma_az_mrad=", "--over: expected KEY=V1,V2"),
        ("tracking.sigma_az_mrad=1,1", "--over tracking.sigma_az_mrad: a value is given twice"),
    ],
)
def test_bad_keys_and_values_name_the_key(capsys, tmp_path, over, named):
    assert named in _refused(capsys, tmp_path, over)


def test_a_key_twice_and_runs_on_a_study_without_monte_carlo(capsys, tmp_path):
    err = _refused(capsys, tmp_path, "seed=1", "seed=2")
    assert "--over seed: the key is given twice" in err


def test_values_are_toml_values():
    assert sweep.parse_over(["a.b=1e-7,2,true,x"]) == [("a.b", [1e-7, 2, True, "x"])]

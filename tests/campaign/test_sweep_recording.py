"""The sweep recording's x axis (issue #15 §3): a one-key numeric sweep plots its figures
against the swept value (a sequence timeline of the value scaled to integers); several keys
or a text key keep the combination index."""

import numpy as np

from ops_replay.products import RunInfo
from ops_replay.products.sweep import SweepProducts
from ops_replay.sinks.rerun.read import entity_paths, read_entity
from ops_replay.sinks.rerun.sweep import value_timeline, write_recording


def _products(keys, values) -> SweepProducts:
    n = len(values)
    info = RunInfo(
        scenario_name="s", scenario_hash="0" * 64, seed=1, liftoff_utc_ns=0, study="pslv_coast"
    )
    figures = {"run.filters.SHIP_FIJI.ekf.pos_rms_m": np.arange(n, dtype=float) + 40.0}
    return SweepProducts(info, tuple(keys), tuple(tuple(v) for v in values), figures, None)


def test_one_numeric_key_gets_a_timeline_of_its_values():
    name, ints = value_timeline(_products(["tracking.sigma_az_mrad"], [[2.0], [0.5], [1.0]]))
    assert name == "tracking.sigma_az_mrad × 10"
    assert ints.tolist() == [20, 5, 10]  # in the table's order; Rerun sorts the timeline
    name, ints = value_timeline(_products(["k"], [[1], [3]]))
    assert (name, ints.tolist()) == ("k", [1, 3])
    assert value_timeline(_products(["k"], [[1e-12], [0.3]])) is None  # not integers by 10⁹


def test_several_keys_or_a_text_key_keep_the_combination_index():
    assert value_timeline(_products(["a", "b"], [[1.0, 2.0], [1.0, 3.0]])) is None
    assert value_timeline(_products(["epoch.liftoff_utc"], [["2013-11-05"], ["x"]])) is None


def test_the_recording_holds_the_figures_on_the_value_timeline(tmp_path):
    rrd = write_recording(_products(["tracking.sigma_az_mrad"], [[0.5], [1.0], [2.0]]),
                          tmp_path / "s_sweep.rrd")  # fmt: skip
    assert any(p.startswith("/sweep/figures/") for p in entity_paths(rrd))
    df = read_entity(rrd, next(p for p in entity_paths(rrd) if p.startswith("/sweep/figures/")))
    assert "tracking.sigma_az_mrad × 10" in df.columns
    assert sorted(df["tracking.sigma_az_mrad × 10"].to_list()) == [5, 10, 20]

"""The scenario loop's sweep (issue #15 §3): the radar's azimuth noise at 0.5, 1 and 2 mrad on
the default coast. Its table has a row per value; the figures move as the physics says (more
angle noise, a worse cross-range fix); the 1 mrad row is the default run's own figures (the
same seed: common random numbers)."""

import polars as pl


def test_the_bundled_sweep_table(bundled):
    out = bundled("sweep")
    df = pl.read_parquet(out / "pslv_c25_coast" / "sweep.parquet")
    assert df["combination"].to_list() == [0, 1, 2]
    assert df["over.tracking.sigma_az_mrad"].to_list() == [0.5, 1.0, 2.0]
    cross = df["run.filters.SHIP_FIJI.ekf.cross_rms_m"].to_list()
    assert cross[0] < cross[1] < cross[2], cross
    run = bundled.summary("coast")["filters"]["SHIP_FIJI"]["ekf"]
    assert df["run.filters.SHIP_FIJI.ekf.pos_rms_m"][1] == run["pos_rms_m"]

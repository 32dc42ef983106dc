"""The year scan's Sun (pipeline.esscan.build.sun_source): exact from a table when every
sample falls on one grid (the bundled steps), else a 60 s table interpolated linearly — not the
formula per sample, which had made an unaligned candidate step cost four times as much (issue
#12). Against the direct formula: the candidates' figures agree to far below their own step."""

from __future__ import annotations

import numpy as np

from ops_replay.core import launch_window as lw
from ops_replay.core.sun import SunGrid, sun_xyz_direct
from ops_replay.pipeline.esscan import build as esscan
from ops_replay.scenario import load_scenario

from .conftest import DEFAULT

NS = 1_000_000_000


def _with_step(scenario, minutes: float):
    scan = scenario.year_scan.model_copy(update={"candidate_step_min": minutes})
    return scenario.model_copy(update={"year_scan": scan})


def test_the_bundled_steps_get_the_exact_table() -> None:
    sc = load_scenario(DEFAULT)
    orbit = esscan.transfer_orbit(sc)
    days = esscan.midnights_utc_ns(sc.year_scan.start_date, sc.year_scan.days)
    sun = esscan.sun_source(sc, orbit, days)
    assert isinstance(sun.__self__, SunGrid) and sun.__self__.step_ns == 60 * NS
    on_grid = days[40] + np.arange(0, 600) * 60 * NS
    np.testing.assert_array_equal(sun(on_grid), sun_xyz_direct(on_grid))


def test_an_unaligned_step_gets_an_interpolated_table_that_agrees_with_the_formula() -> None:
    sc = _with_step(load_scenario(DEFAULT), 3.7)  # 222 s: a common grid of 6 s, 5.3 M entries
    orbit = esscan.transfer_orbit(sc)
    cfg = esscan.sensor_config(sc)
    days = esscan.midnights_utc_ns(sc.year_scan.start_date, sc.year_scan.days)
    sun = esscan.sun_source(sc, orbit, days)
    assert isinstance(sun.__self__, SunGrid) and sun.__self__.step_ns == 60 * NS
    offsets = np.round(np.arange(480 * 60, 840 * 60 + 1, 222) * NS).astype(np.int64)
    t_inj = (days[[0, 80, 171, 264, 355]][:, None] + offsets[None, :]).ravel()
    span = lw.calibration_deadline_grid_s(orbit, cfg) + cfg.step_s
    got = lw.evaluate_candidates(orbit, cfg, sun, t_inj, span_s=span)
    ref = lw.evaluate_candidates(orbit, cfg, sun_xyz_direct, t_inj, span_s=span)
    for name in ("es_start_s", "es_end_s", "es_data_s", "eclipse_entry_s", "eclipse_s"):
        a, b = getattr(got, name), getattr(ref, name)
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        ok = ~np.isnan(a)
        assert ok.any(), name
        # 1e-3 s: the refinement tolerances are 0.5 s; the table errs by 1.8e-11 rad
        np.testing.assert_allclose(a[ok], b[ok], rtol=0, atol=1e-3, err_msg=name)

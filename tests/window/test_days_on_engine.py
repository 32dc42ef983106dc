"""The PSLV window's per-day ignition solves on the campaign engine (issue #15): a local dask
cluster of two worker processes gives the same days, bit for bit, as the serial path, and a day
that cannot be solved is the same one-line error from a worker as from this process."""

from pathlib import Path

import pytest

from ops_replay.errors import UserError
from ops_replay.pipeline import pslv_window as pw
from ops_replay.pipeline.engine import DaskEngine, SerialEngine
from ops_replay.scenario import load_scenario

BUNDLED = Path(__file__).resolve().parents[2] / "scenarios" / "pslv_c25_window.toml"


def _three_days(tmp_path: Path, **replace: str) -> Path:
    text = BUNDLED.read_text()
    text = text.replace('first_date = "2013-10-28"', 'first_date = "2013-11-04"')
    text = text.replace('last_date = "2013-11-19"', 'last_date = "2013-11-06"')
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "pslv_c25_window.toml"
    path.write_text(text)
    return path


@pytest.mark.slow  # ≈ 5 s: a two-worker cluster started
def test_days_solved_on_two_workers_equal_the_serial_ones(tmp_path):
    sc = load_scenario(_three_days(tmp_path))
    serial, *_ = pw.solve_days(sc, engine=SerialEngine())
    engine = DaskEngine(workers=2)
    try:
        assert engine.workers == 2
        dask_days, *_ = pw.solve_days(sc, engine=engine)
    finally:
        engine.close()
    assert [d.date for d in serial] == ["2013-11-04", "2013-11-05", "2013-11-06"]
    for a, b in zip(serial, dask_days, strict=True):
        assert a.t_ignition_s == b.t_ignition_s  # the same floats, not merely close
        assert a.cutoff == b.cutoff
        assert a.required_aop_rad == b.required_aop_rad


@pytest.mark.slow
def test_a_day_that_cannot_be_solved_is_the_same_line_from_a_worker(tmp_path):
    # an ignition bracket that holds no root: the solver's one-line error
    sc = load_scenario(
        _three_days(
            tmp_path,
            **{"ignition_search_max_s = 2300.0": "ignition_search_max_s = 1800.0"},
        )
    )
    with pytest.raises(UserError) as serial:
        pw.solve_days(sc, engine=SerialEngine())
    engine = DaskEngine(workers=2)
    try:
        with pytest.raises(UserError) as on_dask:
            pw.solve_days(sc, engine=engine)
    finally:
        engine.close()
    assert "ignition_search_min_s/max_s" in str(serial.value)
    assert str(on_dask.value) == str(serial.value)

"""The review helpers of the study blueprints (:mod:`ops_replay.sinks.rerun.review`)."""

from __future__ import annotations

import numpy as np

from ops_replay.sinks.rerun import review


def test_quiet_corner_avoids_the_data():
    x = np.linspace(0.0, 1.0, 200)
    assert review.quiet_corner([x], [x], (0.0, 1.0)) == "LeftTop"  # rising line
    assert review.quiet_corner([x], [1 - x], (0.0, 1.0)) == "RightTop"
    # a steep drop at the left edge crosses the top-left corner though few samples lie there
    y = np.concatenate([[1.0], np.full(199, 0.5)])
    assert review.quiet_corner([x], [y], (0.0, 1.0)) != "LeftTop"
    # lines along the top and the bottom: no corner is free, the legend is hidden
    assert review.quiet_corner([x, x], [np.ones(200), np.zeros(200)], (0.0, 1.0)) is None


def test_nice_ticks_cover_the_range_in_round_steps():
    t = review.nice_ticks(0.37, 9.2)
    assert t[0] <= 0.37 and t[-1] >= 9.2
    steps = np.diff(t)
    np.testing.assert_allclose(steps, steps[0])
    assert steps[0] in (1.0, 2.0, 5.0)


def test_month_ticks_on_the_first_of_each_month():
    days = np.arange("2002-01-01", "2003-01-01", dtype="datetime64[D]").astype("datetime64[ns]")
    pos, labels = review.month_ticks(days.astype(np.int64))
    assert labels[0] == "Jan" and labels[-1] == "Dec" and len(labels) == 12
    assert pos[1] == 31.0  # Feb 1 is the 32nd date


def test_a_chart_of_one_point_is_centred_and_finite(tmp_path):
    """A one-day year scan (year_scan.days = 1, its bound) gave x_range (0, 0): a division by
    zero, a RuntimeWarning on stderr and NaN positions (found by running at the bounds)."""
    import rerun as rr

    from ops_replay.sinks.rerun.read import read_all

    path = tmp_path / "chart.rrd"
    rec = rr.RecordingStream("ops-replay-test-chart")
    rec.save(path)
    one = review.ChartSeries("es start", np.array([0.0]), np.array([42.0]), (255, 0, 0))
    review.log_chart(rec, "/chart", [one], x_range=(0.0, 0.0), x_ticks=(np.array([0.0]), ["1 Jan"]),
                     y_unit="min")  # fmt: skip
    rec.flush()
    rec.disconnect()
    frames = read_all(path)
    points = [
        np.asarray(v, float)
        for (entity, _), df in frames.items()
        if entity.startswith("/chart")
        for col in df.columns
        if col.endswith(("positions", "strips"))
        for cell in df[col].to_list()
        for v in cell
    ]
    assert points and all(np.isfinite(p).all() for p in points)
    series = np.concatenate([p.reshape(-1, 2) for p in points])
    assert review.PLOT_W / 2 in series[:, 0]  # the point sits in the middle


def test_a_line_at_a_round_extreme_is_inside_the_frame(monkeypatch):
    """ES start at 106 and 140 min (KALPANA's year window): 140 is a round tick, so the chart
    must reach past it, not end on it (the line would sit on the frame's top edge)."""
    labels: dict[str, list[str]] = {}
    monkeypatch.setattr(
        review, "_log_text", lambda _rec, path, _xy, text: labels.update({path: text})
    )

    class _Rec:
        def log(self, *_a, **_k):
            pass

    x = np.arange(365.0)
    lines = [
        review.ChartSeries("open", x, np.full(365, 140.0), (0, 200, 0)),
        review.ChartSeries("close", x, np.full(365, 106.0), (200, 0, 0)),
    ]
    review.log_chart(_Rec(), "/c", lines, x_range=(0.0, 364.0), x_ticks=(np.zeros(0), []),
                     y_unit="min")  # fmt: skip
    assert labels["/c/y_ticks"][0] == "100" and labels["/c/y_ticks"][-1] == "150 min"

"""The orbit-tracking recording's residual scale (ops_replay/sinks/rerun/orbit.py): the y range
comes from the converged pre-fit 3σ, never cuts a post-update residual, and the pre-fit points
it leaves off scale are counted in the view's title."""

from __future__ import annotations

import numpy as np

from ops_replay.sinks.rerun.orbit import off_scale_note, residual_half_range

T0 = np.datetime64("2010-11-02T03:00:00", "ns").astype(np.int64)
MIN = 60 * 10**9


def test_half_range_from_the_converged_envelope():
    # a start transient of 300 km, 6.7 km, 276 m, then the envelope settles near 73 m
    s3 = np.array([3.0e5, 6.7e3, 276.0] + [73.0] * 20)
    post = np.full(s3.size, 5.0)
    assert residual_half_range(s3, post) == 150.0  # 2 × 73 = 146, rounded up


def test_half_range_never_cuts_a_post_update_residual():
    s3 = np.full(10, 0.06)
    post = np.array([0.01] * 9 + [0.2])
    half = residual_half_range(s3, post)
    assert half >= np.max(np.abs(post))


def test_off_scale_note_counts_and_times():
    t = T0 + MIN * np.arange(5)
    pre = np.array([13629.7, 505.1, 9.0, -8.0, 300.0])
    s3 = np.array([3.0e5, 6.7e3, 73.0, 73.0, 73.0])
    note = off_scale_note(t, pre, s3, 150.0)
    assert "2 unconverged off scale: 03:00, 03:01 UTC" in note  # their own 3σ off scale too
    assert "1 off scale: 03:04 UTC" in note  # an outlier of a converged filter, told apart
    assert off_scale_note(t, np.zeros(5), s3, 150.0) == ""


def test_sigma_lines_break_between_passes():
    from ops_replay.sinks.rerun.orbit import _gaps_broken

    # two passes at a 4-min cadence, the first with a 20-min hole (not a gap between passes)
    t = T0 + MIN * np.array([0, 4, 8, 28, 32, 300, 304, 308])
    t_b, v_b = _gaps_broken(t, np.arange(8.0))
    assert t_b.size == 9 and np.isnan(v_b[5]) and t[4] < t_b[5] < t[5]  # one break, mid-gap
    assert np.array_equal(np.delete(v_b, 5), np.arange(8.0))


def test_reference_range_bias_line_is_the_estimate_less_the_difference():
    """The bias tab's reference line (the scenario's [reference], e.g. Orekit's LS) sits at the
    final range-bias estimate minus the summary's difference from it; none without one."""
    from types import SimpleNamespace as NS

    from ops_replay.sinks.rerun.orbit import _reference_range_bias

    x = np.zeros((3, 18))
    x[-1, 12 + 3 * 1] = 13462.5  # station 1's range bias, final estimate
    x[0, 12 + 3 * 1] = 99999.0  # an early estimate: not the one compared
    ref = NS(range_bias_difference_m={"Uralla": 12.25})
    p = NS(summary=NS(reference=ref), stations=(NS(name="Fucino"), NS(name="Uralla")), x=x)
    assert _reference_range_bias(p, "Uralla") == 13450.25
    assert _reference_range_bias(p, "Fucino") is None  # no reference value for it
    assert _reference_range_bias(NS(summary=NS(reference=None), stations=p.stations, x=x),
                                 "Uralla") is None  # fmt: skip

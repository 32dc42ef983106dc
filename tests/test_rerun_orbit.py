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

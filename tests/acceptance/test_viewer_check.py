"""The viewer check over every bundled kind of recording (issue #11): the default coast, the
flight to separation, the KALPANA-1 study, the launch-window study, a Monte Carlo and a live
replay's ``.rrd``, each opened in a headless Rerun viewer at its defaults, every tab painted.

In CI, ``.ci/run``'s viewer-check stage has run ``ops-replay viewer-check`` over the artifacts
and written ``screens/report.json`` and the PNGs there; this test reads that report (a stale or
partial one fails). A developer's run checks the session's recordings itself (≈ 2.5 min).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ops_replay.sinks.rerun import viewer_check

# (command of BUNDLED that writes it, the recording under {out})
RECORDINGS = [
    ("coast", "pslv_c25_coast.rrd"),
    ("to_separation", "pslv_c25_to_separation.rrd"),
    ("kalpana", "kalpana1_launch_window.rrd"),
    ("pslv_window", "pslv_c25_window.rrd"),
    ("montecarlo", "pslv_c25_coast_montecarlo.rrd"),
    ("live_replay", "live/pslv_c25_coast_live.rrd"),
    ("tdm_replay_bare", "tdm_bare/pslv_c25_coast.rrd"),
    ("sweep", "pslv_c25_coast_sweep.rrd"),
]
W3B = "w3b/w3b.rrd"
"""The W3B orbit-tracking recording: made by .ci/run's W3B stage (a tool, then a replay), not a
BUNDLED command; checked with the others when the CI outputs are shared."""


@pytest.fixture(scope="module")
def report(bundled) -> dict:
    paths = [bundled(key) / name for key, name in RECORDINGS]
    if bundled.shared:
        paths.append(bundled.out / W3B)
    screens = bundled.out / "screens"
    made = screens / "report.json"
    if not bundled.shared or not made.is_file():
        viewer_check.check_recordings(paths, screens, progress=print)
    elif any(p.stat().st_mtime > made.stat().st_mtime for p in paths):
        pytest.fail(f"{made} is older than the recordings it checked (stale)")
    return json.loads(made.read_text(encoding="utf-8"))


def test_every_bundled_kind_of_recording_was_checked(report, bundled):
    checked = [Path(r["path"]).resolve() for r in report["recordings"]]
    expected = [(bundled.out / name).resolve() for _, name in RECORDINGS]
    expected += [(bundled.out / W3B).resolve()] if bundled.shared else []
    assert checked == expected


def test_no_view_is_empty_or_warns(report):
    assert report["failures"] == []
    for rec in report["recordings"]:
        assert rec["pages"], rec["path"]
        for page in rec["pages"]:
            assert page["views"], (rec["path"], page["label"])
            for v in page["views"]:
                assert v["changed_fraction"] >= viewer_check.MIN_CHANGED_FRACTION, (page, v)
                assert v["reports"] == [] and v["problems"] == [], (page, v)


def test_each_tab_has_its_screenshot(report):
    for rec in report["recordings"]:
        shots = [Path(p["screenshot"]) for p in rec["pages"]]
        assert len(set(shots)) == len(shots)
        for png in shots:
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
            assert png.stat().st_size > 20_000, f"{png}: too small for a painted tab"


def test_the_recordings_land_paused(report):
    """A reviewer lands at the first time of the blueprint's timeline (a blueprint cannot set
    the cursor): every recording's blueprint holds it there, paused, instead of playing away
    from the data the views are framed on."""
    for rec in report["recordings"]:
        assert rec["timeline"], rec["path"]
        assert rec["play_state"] == "Paused", rec["path"]

"""The ESSCAN recording's blueprint for review (issue #11 item 2): every profile view shows
its whole case (the AMF#1 readings their own phase), the year is static (it shows on the
landing timeline), no view names data the recording lacks, and the time panel is paused."""

from __future__ import annotations

import pytest

from ops_replay.sinks.rerun import esscan, paths
from ops_replay.sinks.rerun.read import blueprint_timeline, blueprint_views, entity_paths

pytestmark = pytest.mark.slow  # one study build per session (shared with the acceptance tests)


def view_range_s(view) -> tuple[float, float]:
    axis = view.properties.get("TimeAxis")
    (rng,) = axis.view_range.as_arrow_array().to_pylist()
    return rng["start"] / 1e9, rng["end"] / 1e9


def test_profile_views_cover_their_case(products):
    for c in products.cases:
        col, world = esscan.case_views(c, products.half_fov_rad).contents
        # the 3-D view beside the plots holds this case's world only (and the Earth)
        assert world.origin == paths.WORLD and c.label in world.name
        assert world.contents == [f"+ {paths.EARTH}", f"+ {paths.WORLD}/{c.label}/**"]
        views = [v for v in col.contents if hasattr(v, "properties")]
        views += [v for h in col.contents if not hasattr(h, "properties") for v in h.contents]
        assert len(views) == 6
        for v in views:
            start, end = view_range_s(v)
            t = c.amf.t_s if v.origin.startswith(paths.amf(c.label)) else c.t_s
            assert start <= t[0] + 1e-9 and end >= t[-1] - 1e-9, v.name


def test_every_view_origin_is_logged_and_the_year_is_static(written):
    rrd = written / "study.rrd"
    logged = entity_paths(rrd)
    views = blueprint_views(rrd)
    for v in views:
        origin = v["origin"]
        assert any(p == origin or p.startswith(origin + "/") for p in logged), origin
    charts = [v for v in views if v["origin"].startswith(paths.YEAR_CHARTS)]
    assert {v["origin"] for v in charts} == {paths.year_chart(k) for k in esscan.YEAR_CHARTS}
    assert blueprint_timeline(rrd) == esscan.TIME_SINCE_INJECTION

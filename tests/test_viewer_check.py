"""The viewer check (``ops-replay viewer-check``) against the real headless Rerun viewer, on
small recordings made here whose answer is known: a tab with data, a view of an entity that
does not exist (empty), a view with a warning, a view with no time range; nested tabs, each
leaf visited once; bad input (not an .rrd, another Rerun version, missing), and a viewer with
no graphics adapter, each one line and exit 2. About 15 s."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb

from ops_replay.cli import main
from ops_replay.sinks.rerun import viewer, viewer_check

T = "flight_time"
B = rrb.TimeRangeBoundary
WHOLE = rrb.TimeAxis(
    view_range=rrb.TimeRange(start=B.absolute(seconds=0), end=B.absolute(seconds=100))
)


def _plot(origin: str, name: str, **kw) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=kw.pop("axis_x", WHOLE), **kw)


def _write(path: Path, root: rrb.Container | rrb.View, app: str = "ops-replay-test") -> Path:
    rec = rr.RecordingStream(app, recording_id=path.stem)
    t = np.arange(0.0, 100.0, 1.0)
    for name, y in (("a", np.sin(t / 10)), ("b", np.cos(t / 10))):
        rec.send_columns(
            f"/series/{name}",
            indexes=[rr.TimeColumn(T, duration=t)],
            columns=rr.Scalars.columns(scalars=y),
        )
    rec.log("/world/points", rr.Points3D([[0, 0, 0], [1, 1, 1]], radii=0.1), static=True)
    rec.save(str(path), default_blueprint=rrb.Blueprint(root, rrb.TimePanel(timeline=T)))
    return path


@pytest.fixture
def spawned(monkeypatch):
    """The viewers the check starts, to prove none survives it."""
    started: list[viewer.SpawnedViewer] = []
    real = viewer.spawn_viewer

    def spawn(*args, **kwargs):
        started.append(real(*args, **kwargs))
        return started[-1]

    monkeypatch.setattr(viewer, "spawn_viewer", spawn)
    return started


def _gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


def test_pages_are_every_leaf_of_every_nested_tab_container():
    """A blueprint dict as the viewer reads it: root Tabs [Overview (Horizontal: view v1 and
    Tabs [v2, v3]), Tabs [v4, Grid(v5, v6)]]: four pages, each painting what it should."""

    def tabs(uuid, contents, name=None, active=None):
        c = {"container_kind": "Tabs", "contents": contents}
        if name:
            c["display_name"] = name
        if active:
            c["active_tab"] = active
        return {f"/container/{uuid}": {"ContainerBlueprint": c}}

    def view(uuid, name):
        return {
            f"/view/{uuid}": {"ViewBlueprint": {"class_identifier": "3D", "display_name": name}}
        }

    bp = {
        "/viewport": {"ViewportBlueprint": {"root_container": "root"}},
        **tabs("root", ["container/over", "container/radar"]),
        "/container/over": {
            "ContainerBlueprint": {
                "container_kind": "Horizontal",
                "contents": ["view/v1", "container/plots"],
                "display_name": "Overview",
            }
        },
        **tabs("plots", ["view/v2", "view/v3"], active="view/v3"),
        **tabs("radar", ["view/v4", "container/grid"], name="Radar"),
        "/container/grid": {
            "ContainerBlueprint": {
                "container_kind": "Grid",
                "contents": ["view/v5", "view/v6"],
                "display_name": "Errors",
            }
        },
        **{k: v for i in range(1, 7) for k, v in view(f"v{i}", f"V{i}").items()},
    }
    got = {p.label: p.views for p in viewer_check.pages(bp)}
    assert got == {
        "Overview › V2": ("v1", "v2"),
        "Overview › V3": ("v1", "v3"),  # the Overview page itself is this one (deeper label kept)
        "Radar › V4": ("v4",),
        "Radar › Errors": ("v5", "v6"),
    }


def test_a_view_without_time_range_is_named(tmp_path):
    bp = {
        "/view/x": {"ViewBlueprint": {"class_identifier": "TimeSeries"}},
        "/view/y": {"ViewBlueprint": {"class_identifier": "TimeSeries"}},
        "/view/y/TimeAxis": {"TimeAxis": {"view_range": {"start": "Infinite", "end": "Infinite"}}},
        "/view/z": {"ViewBlueprint": {"class_identifier": "3D"}},
    }
    assert "no time-axis view range" in viewer_check.time_axis_problem(bp, "x")
    assert viewer_check.time_axis_problem(bp, "y") is None
    assert viewer_check.time_axis_problem(bp, "z") is None


def test_check_finds_the_empty_view_and_screenshots_every_tab(tmp_path, spawned):
    rrd = _write(
        tmp_path / "nested.rrd",
        rrb.Tabs(
            rrb.Grid(
                _plot("/series", "Both series"),
                rrb.Spatial3DView(origin="/world", name="Points"),
                name="Good",
            ),
            rrb.Tabs(
                _plot("/series/a", "Series a"),
                _plot("/series/nothing_here", "Declared, never logged"),
                name="Inner",
            ),
        ),
    )
    screens = tmp_path / "screens"
    report = viewer_check.check_recordings([rrd], screens)
    (rec,) = report.recordings
    assert [p.label for p in rec.pages] == [
        "Good",
        "Inner › Series a",
        "Inner › Declared, never logged",
    ]
    failures = report.failures()
    assert len(failures) == 1, failures
    assert (
        "tab 'Inner › Declared, never logged', view 'Declared, never logged' is empty"
        in (failures[0])
    )
    assert str(rrd) in failures[0]
    fractions = {v.name: v.changed_fraction for p in rec.pages for v in p.views}
    assert fractions["Both series"] > 10 * viewer_check.MIN_CHANGED_FRACTION
    assert fractions["Points"] > viewer_check.MIN_CHANGED_FRACTION
    assert fractions["Declared, never logged"] == 0.0
    pngs = sorted(p.name for p in (screens / "nested").glob("*.png"))
    assert pngs == ["01-good.png", "02-inner-series-a.png", "03-inner-declared-never-logged.png"]
    assert all((screens / "nested" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in pngs)
    assert json.loads((screens / "report.json").read_text())["failures"] == failures
    (v,) = spawned
    assert _gone(v.proc.pid), "the headless viewer outlived the check"


def test_cli_fails_naming_a_view_with_no_time_range(tmp_path, spawned, capsys):
    rrd = _write(
        tmp_path / "default_axis.rrd",
        rrb.Horizontal(
            _plot("/series", "Ranged"),
            rrb.TimeSeriesView(origin="/series", name="Viewer's default window"),
        ),
    )
    assert main(["viewer-check", str(rrd), "--screens", str(tmp_path / "s"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert 'view "Viewer\'s default window": has no time-axis view range' in err[0]
    assert all(_gone(v.proc.pid) for v in spawned)


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (
            b"PAR1 not a recording",
            "not a Rerun recording (expected an .rrd file starting with 'RRF2'",
        ),
        (
            b"RRF2\x00\x1c\x00\x00\x01\x02\x00\x00",
            "written by Rerun 0.28.0; this check's viewer is",
        ),
        (None, "no such recording"),
    ],
)
def test_bad_recordings_are_one_line_and_exit_2(tmp_path, capsys, spawned, content, expected):
    path = tmp_path / "input.rrd"
    if content is not None:
        path.write_bytes(content)
    assert main(["viewer-check", str(path), "--screens", str(tmp_path / "s")]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and expected in lines[0], lines
    assert "Traceback" not in captured.err
    assert spawned == [], "bad input must be found before a viewer starts"


def test_no_graphics_adapter_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch, spawned):
    """The Vulkan loader pointed at no driver: the viewer listens, then panics at its first
    paint; the check says so in one line, with the package that fixes it."""
    rrd = _write(tmp_path / "one.rrd", _plot("/series", "Both"))
    monkeypatch.setenv("VK_ICD_FILENAMES", str(tmp_path / "no_driver.json"))
    monkeypatch.setenv("VK_DRIVER_FILES", str(tmp_path / "no_driver.json"))
    assert main(["viewer-check", str(rrd), "--screens", str(tmp_path / "s")]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, lines
    assert "no usable graphics adapter" in lines[0] and "mesa-vulkan-drivers" in lines[0]
    assert "Traceback" not in captured.err
    assert all(_gone(v.proc.pid) for v in spawned)

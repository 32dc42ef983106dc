"""``viewer="spawn"`` against a real Rerun viewer: the native executable of the installed
rerun-sdk, headless (offscreen, software Vulkan: Debian's ``mesa-vulkan-drivers``, which
``.ci/run`` installs), bound to 127.0.0.1 on a free port. The data are observed on the
viewer's side (``rerun.experimental.ViewerClient``); the viewer's process group is killed and
the test asserts that nothing of it survives. About 2.5 s in all.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
import types
from collections.abc import Callable
from pathlib import Path

import pytest
from rerun.chunk import RrdReader
from rerun.experimental import ViewerClient

from ops_replay.errors import ViewerError
from ops_replay.sinks.rerun import coast, live, stream, viewer
from tests.factories import make_coast_products

ARRIVAL_TIMEOUT_S = 10.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((viewer.LOOPBACK, 0))
        return s.getsockname()[1]


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex((viewer.LOOPBACK, port)) == 0


def _listen_addresses(port: int) -> set[str]:
    """The local addresses (hex, as the kernel prints them) of the sockets listening on
    ``port``, IPv4 and IPv6 (``/proc/net/tcp*``: state 0A is LISTEN)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].split(":")
            if fields[3] == "0A" and int(hex_port, 16) == port:
                found.add(address)
    return found


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _file_contents(path: Path) -> tuple[set[str], dict[str, tuple[int, int]]]:
    """The entity paths holding data and each timeline's (first, last) time, from the file."""
    entities: set[str] = set()
    ranges: dict[str, tuple[int, int]] = {}
    for ch in RrdReader(str(path)).stream().to_chunks():
        if not ch.entity_path.startswith("/__"):  # properties
            entities.add(ch.entity_path)
        if ch.is_static:
            continue
        batch = ch.to_record_batch()
        for name in ch.timeline_names:
            col = batch.column(name).cast("int64").to_numpy(zero_copy_only=False)
            lo, hi = ranges.get(name, (int(col.min()), int(col.max())))
            ranges[name] = (min(lo, int(col.min())), max(hi, int(col.max())))
    return entities, ranges


def _timelines_held(
    client: ViewerClient, failure: Callable[[], str | None], store_id: str, expected: dict
) -> dict:
    """Each timeline's (first, last) time of recording ``store_id`` as the viewer reports it:
    as soon as it equals ``expected``, else what it is after ``ARRIVAL_TIMEOUT_S``
    (``failure()``: why the viewer is gone, ``None`` while it runs)."""
    deadline = time.monotonic() + ARRIVAL_TIMEOUT_S
    timelines: dict = {}
    while time.monotonic() < deadline:
        assert failure() is None, failure()
        state = client.get_state()
        held = {r.store_id: r for r in state.recordings}
        if store_id in held:
            timelines = {t.name: (t.start, t.end) for t in held[store_id].timelines}
            if timelines == expected and not state.loading:
                break
        time.sleep(0.05)
    return timelines


@pytest.fixture
def headless_spawn(monkeypatch):
    """``viewer="spawn"`` as the writers do it, with the spawned viewer headless; yields the
    viewers spawned, and kills their process groups afterwards whatever happened."""
    spawned: list[viewer.SpawnedViewer] = []

    def spawn(port: int, **kwargs) -> viewer.SpawnedViewer:
        spawned.append(viewer.spawn_viewer(port, headless=True, **kwargs))
        return spawned[-1]

    monkeypatch.setattr(stream, "spawn_viewer", spawn)
    monkeypatch.setattr(live, "spawn_viewer", spawn)
    yield spawned
    for v in spawned:
        viewer.stop_viewer(v.proc)  # its stderr file is released by the writer


def test_spawned_viewer_receives_the_recording(headless_spawn, tmp_path):
    products = make_coast_products()
    port = _free_port()
    rrd = coast.write_recording(products, tmp_path / "coast.rrd", viewer="spawn", port=port)
    (spawned,) = headless_spawn
    assert spawned.proc.args[0] == viewer.viewer_executable()
    assert spawned.url == f"rerun+http://127.0.0.1:{port}/proxy"

    # What the viewer holds, as it reports it: the recording of this run, whole.
    store_id = (
        f"Recording:{stream.application_id(products.info)}:{stream.recording_id(products.info)}"
    )
    client = ViewerClient.connect(spawned.url)
    entities, ranges = _file_contents(rrd)
    assert _timelines_held(client, spawned.failure, store_id, ranges) == ranges
    assert ranges[stream.FLIGHT_TIME][1] > ranges[stream.FLIGHT_TIME][0]
    schema = client.get_recording_schema(store_id, paths_only=True)
    assert {e.entity_path for e in schema.entities} >= entities
    assert "/series/altitude_km" in entities

    # Loopback only (0100007F is 127.0.0.1), and nothing survives the kill of its group.
    assert _listen_addresses(port) == {"0100007F"}
    viewer.stop_viewer(spawned.proc)
    assert spawned.proc.poll() is not None
    assert not _group_alive(spawned.proc.pid)
    assert not _listening(port)
    assert _listen_addresses(port) == set()


def test_live_stream_reaches_a_spawned_viewer(headless_spawn, tmp_path):
    """``replay --spawn``'s path: the paced live stream (here as fast as possible)."""
    products = make_coast_products()
    rrd = coast.write_recording(products, tmp_path / "coast.rrd")
    port = _free_port()
    report = live.stream_live(
        rrd,
        tmp_path / "coast_live.rrd",
        products.info,
        coast.blueprint(products),
        speed=None,
        viewer="spawn",
        port=port,
    )
    assert not report.interrupted
    (spawned,) = headless_spawn
    store_id = (
        f"Recording:{stream.application_id(products.info)}:{stream.recording_id(products.info)}"
    )
    ranges = _file_contents(tmp_path / "coast_live.rrd")[1]
    assert ranges == _file_contents(rrd)[1]  # the whole recording was streamed
    held = _timelines_held(ViewerClient.connect(spawned.url), spawned.failure, store_id, ranges)
    assert held == ranges
    viewer.stop_viewer(spawned.proc)
    assert not _group_alive(spawned.proc.pid)


def test_no_display_is_one_line_and_starts_nothing(monkeypatch, tmp_path):
    for name in viewer.DISPLAY_VARIABLES:
        monkeypatch.delenv(name, raising=False)

    def no_popen(*args, **kwargs):
        raise AssertionError("a viewer was started")

    monkeypatch.setattr(viewer.subprocess, "Popen", no_popen)
    path = tmp_path / "c.rrd"
    with pytest.raises(ViewerError, match="no display") as err:
        coast.write_recording(make_coast_products(), path, viewer="spawn", port=_free_port())
    assert f"rerun --bind 127.0.0.1 {path}" in str(err.value)
    assert path.is_file()


def test_viewer_that_exits_is_one_line(monkeypatch, tmp_path):
    """A viewer that cannot run (here: an unknown flag) fails with its own error line."""
    real = viewer.viewer_command
    monkeypatch.setattr(
        viewer,
        "viewer_command",
        lambda port, headless=False, window_size=None: [*real(port), "--no-such-flag"],
    )
    with pytest.raises(ViewerError, match="exited with code") as err:
        viewer.spawn_viewer(_free_port(), headless=True, timeout_s=10.0)
    assert "--no-such-flag" in str(err.value)  # the viewer's own error line


def test_no_graphics_adapter_is_one_line(headless_spawn, monkeypatch, tmp_path):
    """A viewer with no usable graphics adapter (here: Vulkan only, and no Vulkan driver) exits
    just after it starts listening; the writer waits for that and says so in one line."""
    monkeypatch.setenv("VK_ICD_FILENAMES", str(tmp_path / "no_such_driver.json"))
    monkeypatch.setenv("WGPU_BACKEND", "vulkan")
    path = tmp_path / "c.rrd"
    with pytest.raises(ViewerError, match="No graphics adapter was found"):
        coast.write_recording(make_coast_products(), path, viewer="spawn", port=_free_port())
    assert path.is_file()
    for v in headless_spawn:
        assert v.proc.poll() is not None
        assert not _group_alive(v.proc.pid)


def test_printed_connect_command_views_the_served_recording(monkeypatch, capsys, tmp_path):
    """``viewer="serve"`` prints a ``rerun --bind 127.0.0.1 --connect …`` command; run as
    printed (headless, and with ``--port`` to know where its own server listens: loopback),
    that viewer receives the served recording."""
    products = make_coast_products()
    serve_port, own_port = _free_port(), _free_port()
    seen: dict = {}

    def serving(_seconds: float) -> None:  # the serve loop's sleep: a viewer connects, Ctrl-C
        if "proc" in seen:
            raise KeyboardInterrupt
        (line,) = [ln for ln in capsys.readouterr().err.splitlines() if "rerun " in ln]
        command = line.split("connect with: ", 1)[1].split("  (Ctrl-C")[0].split()
        assert command[:3] == ["rerun", "--bind", "127.0.0.1"], command
        assert command[3:] == ["--connect", f"rerun+http://127.0.0.1:{serve_port}/proxy"]
        argv = [viewer.viewer_executable(), *command[1:], "--headless", "--port", str(own_port)]
        proc = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        seen["proc"] = proc
        try:
            deadline = time.monotonic() + ARRIVAL_TIMEOUT_S
            while not _listening(own_port):
                assert proc.poll() is None, f"the connecting viewer exited ({proc.returncode})"
                assert time.monotonic() < deadline, "the connecting viewer never listened"
                time.sleep(0.05)
            info = products.info
            store_id = f"Recording:{stream.application_id(info)}:{stream.recording_id(info)}"
            ranges = _file_contents(tmp_path / "coast.rrd")[1]
            client = ViewerClient.connect(f"rerun+http://127.0.0.1:{own_port}/proxy")

            def gone() -> str | None:
                return None if proc.poll() is None else f"viewer exited ({proc.returncode})"

            seen["held"] = _timelines_held(client, gone, store_id, ranges)
            seen["ranges"] = ranges
            seen["addresses"] = _listen_addresses(own_port)
        finally:
            viewer.stop_viewer(proc)
        raise KeyboardInterrupt

    monkeypatch.setattr(stream, "time", types.SimpleNamespace(sleep=serving))
    coast.write_recording(products, tmp_path / "coast.rrd", viewer="serve", port=serve_port)
    assert seen["held"] == seen["ranges"]
    assert seen["addresses"] == {"0100007F"}
    assert not _group_alive(seen["proc"].pid)

"""MCAP captures (issue #5 §1 and §4): round trip, layout, determinism, Rerun's importer,
truncation and corruption recovery against the chunk layout, hostile messages, bad files.

The capture here is synthetic (numpy only, no pipeline): three radars (one of them invalid for
a stretch), two navigation chains at 2 Hz switching receiving station, AOS/LOS, events, 10 Hz
truth. Expected recovery counts are computed from the intact file's own chunk layout (the
summary's chunk indexes, each chunk record parsed on its own), not from the reader under test.
"""

from __future__ import annotations

import io
import struct
import subprocess
import sys
from collections import Counter
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.Log_pb2 import Log
from google.protobuf import descriptor_pb2
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer

from ops_replay.core.frames import geodetic_to_ecef
from ops_replay.errors import CaptureError, UserError
from ops_replay.products.capture import (
    Capture,
    CaptureMeta,
    LoggedEvent,
    NavStream,
    RadarStream,
    StationStatus,
    TruthStream,
)
from ops_replay.sinks import mcap_capture as mc
from ops_replay.sinks.mcap_capture import write_capture
from ops_replay.sinks.mcap_read import read_capture, rewrite_capture

LIFTOFF_UTC_NS = 1_404_109_800_123_456_789  # an instant with sub-second digits
T0_S, SPAN_S = 405.0, 300.0


# ------------------------------------------------------------------------------------------
# A synthetic capture
# ------------------------------------------------------------------------------------------


def _orbit(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A circular orbit in ECEF-like coordinates (shape only; physics is not tested here)."""
    w = 2 * np.pi / 5400.0
    a = 6_578_137.0
    inc = np.radians(19.2)
    c, s = np.cos(w * t_s), np.sin(w * t_s)
    r = a * np.column_stack([c, s * np.cos(inc), s * np.sin(inc)])
    v = a * w * np.column_stack([-s, c * np.cos(inc), c * np.sin(inc)])
    return r, v


def _radar(rng: np.random.Generator, station: str, start_s: float, n: int) -> RadarStream:
    t = start_s + np.arange(n) / 10.0
    quality = np.zeros(n, np.int8)
    quality[n // 3 : n // 3 + 20] = 2  # a dropout stretch
    quality[n // 2 : n // 2 + 10] = 1
    return RadarStream(
        station=station,
        t_s=t,
        range_m=rng.uniform(3e5, 2.5e6, n),
        az_rad=rng.uniform(0.0, 2 * np.pi, n),
        el_rad=rng.uniform(0.0, 1.5, n),
        sigma_range_m=np.full(n, 15.0),
        sigma_az_rad=np.full(n, 2e-4) * rng.uniform(1.0, 1.1, n),
        sigma_el_rad=np.full(n, 2e-4),
        quality=quality,
    )


def make_capture(seed: int = 7, truth: bool = True) -> Capture:
    rng = np.random.default_rng(seed)
    t_truth = T0_S + np.arange(int(SPAN_S * 10) + 1) / 10.0
    r, v = _orbit(t_truth)
    t_nav = T0_S + np.arange(int(SPAN_S * 2) + 1) / 2.0
    r_nav, v_nav = _orbit(t_nav)
    stations = np.where(t_nav < T0_S + 150.0, "SHAR", "BIAK")
    nav = [
        NavStream(
            chain,
            t_nav.copy(),
            r_nav + rng.normal(0.0, 100.0, r_nav.shape),
            v_nav + rng.normal(0.0, 0.1, v_nav.shape),
            stations.copy(),
        )
        for chain in ("ins", "gains")
    ]
    radars = [
        _radar(rng, "SHAR", T0_S + 0.05, 800),
        _radar(rng, "BIAK", T0_S + 120.0, 700),
        _radar(rng, "SHIP_FIJI", T0_S + 200.0 + 1 / 3, 500),  # times not on the ns grid
    ]
    status = [
        StationStatus(T0_S, "SHAR", "AOS"),
        StationStatus(T0_S + 120.0, "BIAK", "AOS"),
        StationStatus(T0_S + 160.25, "SHAR", "LOS"),
        StationStatus(T0_S + 200.0, "SHIP_FIJI", "AOS"),
        StationStatus(T0_S + 270.0, "BIAK", "LOS"),
        StationStatus(T0_S + 270.0, "SHIP_FIJI", "LOS"),  # two stations at one instant
    ]
    events = [
        LoggedEvent(T0_S, "PS3_BURNOUT", "PS3 burn-out"),
        LoggedEvent(T0_S + 160.25, "LOS", "LOS SHAR", "WARN"),
        LoggedEvent(T0_S + 160.25, "SOURCE", "pointing source → GAINS"),  # same instant
        LoggedEvent(T0_S + 299.5, "NAV_FAIL", "INS chain failed", "ERROR"),
    ]
    return Capture(
        meta=CaptureMeta("synthetic_coast", "ab" * 32, 1234, LIFTOFF_UTC_NS, simulated=truth),
        radars=radars,
        nav=nav,
        status=status,
        events=events,
        truth=TruthStream(t_truth, r, v) if truth else None,
    )


def assert_same_capture(a: Capture, b: Capture) -> None:
    """Field-by-field equality, exact for every float64 (damage not compared)."""
    assert a.meta == b.meta
    assert [r.station for r in a.radars] == [r.station for r in b.radars]
    for ra, rb in zip(a.radars, b.radars, strict=True):
        for name in ("t_s", "range_m", "az_rad", "el_rad", "sigma_range_m", "sigma_az_rad"):
            np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name), err_msg=name)
        np.testing.assert_array_equal(ra.sigma_el_rad, rb.sigma_el_rad)
        np.testing.assert_array_equal(ra.quality, rb.quality)
        assert rb.t_s.dtype == np.float64 and rb.quality.dtype == np.int8
    assert [n.chain for n in a.nav] == [n.chain for n in b.nav]
    for na, nb in zip(a.nav, b.nav, strict=True):
        np.testing.assert_array_equal(na.t_s, nb.t_s)
        np.testing.assert_array_equal(na.r_ecef_m, nb.r_ecef_m)
        np.testing.assert_array_equal(na.v_ecef_m_s, nb.v_ecef_m_s)
        assert na.station.tolist() == nb.station.tolist()
        assert nb.r_ecef_m.shape == (len(nb.t_s), 3)
    assert a.status == b.status
    assert a.events == b.events
    assert (a.truth is None) == (b.truth is None)
    if a.truth is not None:
        np.testing.assert_array_equal(a.truth.t_s, b.truth.t_s)
        np.testing.assert_array_equal(a.truth.r_ecef_m, b.truth.r_ecef_m)
        np.testing.assert_array_equal(a.truth.v_ecef_m_s, b.truth.v_ecef_m_s)


def n_messages(c: Capture) -> int:
    """Messages the writer emits: nav counts twice (state + LocationFix mirror)."""
    n = sum(len(r.t_s) for r in c.radars) + 2 * sum(len(n.t_s) for n in c.nav)
    n += len(c.status) + len(c.events)
    return n + (len(c.truth.t_s) if c.truth is not None else 0)


@pytest.fixture(scope="module")
def capture() -> Capture:
    return make_capture()


@pytest.fixture(scope="module")
def capture_file(tmp_path_factory, capture) -> Path:
    return write_capture(capture, tmp_path_factory.mktemp("mcap") / "capture.mcap")


SWEEP_THINNING = 8  # every 8th sample of each stream
SWEEP_CHUNK_BYTES = 8 * 1024  # an eighth of the default 64 KiB: about as many chunks


def _thinned(c: Capture, k: int) -> Capture:
    """Every ``k``-th sample of each radar, navigation and truth stream: the same topics,
    schemas, statuses, events and time span, a ``k``-th of the messages."""

    def thin(stream):
        n = len(stream.t_s)
        return replace(
            stream,
            **{
                f.name: getattr(stream, f.name)[::k]
                for f in fields(stream)
                if isinstance(getattr(stream, f.name), np.ndarray)
                and len(getattr(stream, f.name)) == n
            },
        )

    truth = thin(c.truth) if c.truth is not None else None
    return replace(c, radars=[thin(r) for r in c.radars], nav=[thin(n) for n in c.nav], truth=truth)


@pytest.fixture(scope="module")
def sweep_capture(capture) -> Capture:
    """For the sweeps that read a damaged copy tens of times (reading costs per message)."""
    return _thinned(capture, SWEEP_THINNING)


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory, sweep_capture) -> Path:
    path = tmp_path_factory.mktemp("mcap") / "sweep.mcap"
    return write_capture(sweep_capture, path, chunk_size=SWEEP_CHUNK_BYTES)


def test_sweep_capture_has_the_layout_the_sweeps_need(sweep_file) -> None:
    """Several chunks (the sweeps cut and flip inside chunks 0, 1, 3 and the last)."""
    assert len(chunk_layout(sweep_file)) >= 6


# ------------------------------------------------------------------------------------------
# The intact file's chunk layout (independent of the reader under test)
# ------------------------------------------------------------------------------------------


def chunk_layout(path: Path) -> list[tuple[int, int, Counter]]:
    """(start offset, end offset, messages per topic) of every chunk, from the summary's chunk
    indexes, each chunk record parsed on its own."""
    data = path.read_bytes()
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    topics = {cid: ch.topic for cid, ch in summary.channels.items()}
    layout = []
    for ci in summary.chunk_indexes:
        start, end = ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length
        opcode, length = struct.unpack_from("<BQ", data, start)
        assert opcode == 0x06 and 9 + length == ci.chunk_length
        chunk = Chunk.read(ReadDataStream(io.BytesIO(data[start + 9 : end])))
        records = breakup_chunk(chunk, validate_crc=True)
        counts = Counter(topics[r.channel_id] for r in records if isinstance(r, Message))
        layout.append((start, end, counts))
    return layout


def data_end_offset(path: Path) -> int:
    data = path.read_bytes()
    stream = io.BytesIO(data)
    offset = 0
    for record in StreamReader(stream, emit_chunks=True).records:
        if isinstance(record, DataEnd):
            return offset
        offset = stream.tell()
    raise AssertionError("no DataEnd")


def expected_prefix(layout, cut: int) -> Counter:
    got: Counter = Counter()
    for _, end, counts in layout:
        if end <= cut:
            got.update(counts)
    return got


def recovered_counts(c: Capture) -> Counter:
    got: Counter = Counter()
    for r in c.radars:
        got[mc.radar_topic(r.station)] += len(r.t_s)
    for n in c.nav:
        got[mc.nav_state_topic(n.chain)] += len(n.t_s)
    for s in c.status:
        got[mc.status_topic(s.station)] += 1
    got[mc.EVENTS_TOPIC] += len(c.events)
    if c.truth is not None:
        got[mc.TRUTH_TOPIC] += len(c.truth.t_s)
    return +got


def assert_prefix_of(part: Capture, whole: Capture) -> None:
    """Every recovered stream is an exact prefix of the original one (no changed values)."""
    by_station = {r.station: r for r in whole.radars}
    for r in part.radars:
        k = len(r.t_s)
        w = by_station[r.station]
        for name in ("t_s", "range_m", "az_rad", "el_rad", "sigma_az_rad", "quality"):
            np.testing.assert_array_equal(getattr(r, name), getattr(w, name)[:k])
    by_chain = {n.chain: n for n in whole.nav}
    for n in part.nav:
        k = len(n.t_s)
        np.testing.assert_array_equal(n.r_ecef_m, by_chain[n.chain].r_ecef_m[:k])
        np.testing.assert_array_equal(n.v_ecef_m_s, by_chain[n.chain].v_ecef_m_s[:k])
    assert part.status == whole.status[: len(part.status)]
    assert part.events == whole.events[: len(part.events)]
    if part.truth is not None:
        k = len(part.truth.t_s)
        np.testing.assert_array_equal(part.truth.r_ecef_m, whole.truth.r_ecef_m[:k])


# ------------------------------------------------------------------------------------------
# Round trip, layout, determinism
# ------------------------------------------------------------------------------------------


def test_round_trip_is_exact(capture, capture_file):
    back = read_capture(capture_file)
    assert_same_capture(capture, back)
    assert not back.damage.damaged
    assert back.damage.skipped == {} and back.damage.notes == []
    assert back.damage.messages_recovered == n_messages(capture)


def test_round_trip_without_truth(tmp_path):
    c = make_capture(seed=3, truth=False)
    back = read_capture(write_capture(c, tmp_path / "real.mcap"))
    assert back.truth is None and back.meta.simulated is False
    assert_same_capture(c, back)


def test_event_times_are_the_log_time_to_the_ns(tmp_path, capture):
    """Events (foxglove.Log) carry no t_s: they read back as log_time, within 0.5 ns."""
    t = T0_S + 1 / 3
    c = Capture(capture.meta, [], [], [], [LoggedEvent(t, "X", "third", "DEBUG")])
    back = read_capture(write_capture(c, tmp_path / "e.mcap"))
    assert abs(back.events[0].t_s - t) <= 0.5e-9 + 2 * np.spacing(t)
    assert back.events[0].level == "DEBUG"


def test_topics_schemas_metadata_and_layout(capture, capture_file):
    with capture_file.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
        times = {}
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            times.setdefault(channel.topic, []).append(message.log_time)
    topics = {ch.topic: ch for ch in summary.channels.values()}
    schema = {t: summary.schemas[ch.schema_id] for t, ch in topics.items()}
    expected = {
        "/radar/SHAR/measurement": "ops_replay.v1.RadarMeasurement",
        "/radar/BIAK/measurement": "ops_replay.v1.RadarMeasurement",
        "/radar/SHIP_FIJI/measurement": "ops_replay.v1.RadarMeasurement",
        "/telemetry/ins/state": "ops_replay.v1.NavState",
        "/telemetry/gains/state": "ops_replay.v1.NavState",
        "/telemetry/ins/location": "foxglove.LocationFix",
        "/telemetry/gains/location": "foxglove.LocationFix",
        "/station/SHAR/status": "ops_replay.v1.StationStatus",
        "/station/BIAK/status": "ops_replay.v1.StationStatus",
        "/station/SHIP_FIJI/status": "ops_replay.v1.StationStatus",
        "/events": "foxglove.Log",
        "/sim/truth": "ops_replay.v1.TruthState",
    }
    assert {t: s.name for t, s in schema.items()} == expected
    assert {s.encoding for s in schema.values()} == {"protobuf"}
    assert {ch.message_encoding for ch in topics.values()} == {"protobuf"}
    assert topics["/sim/truth"].metadata == {"simulation_only": "true"}
    assert all(ch.metadata == {} for t, ch in topics.items() if t != "/sim/truth")
    assert [m.name for m in metadata] == ["ops_replay"]
    assert metadata[0].metadata == {
        "scenario_name": "synthetic_coast",
        "scenario_sha256": "ab" * 32,
        "seed": "1234",
        "liftoff_utc_ns": str(LIFTOFF_UTC_NS),
        "simulated": "true",
        "schema_version": "1",
    }
    # log_time = liftoff + round(t_s·1e9)
    shar = capture.radars[0]
    assert times["/radar/SHAR/measurement"] == [
        LIFTOFF_UTC_NS + round(t * 1e9) for t in shar.t_s.tolist()
    ]
    # Small chunks with CRCs, and the data-section CRC.
    assert summary.statistics.message_count == n_messages(capture)
    assert len(summary.chunk_indexes) >= 5
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    assert max(ci.uncompressed_size for ci in summary.chunk_indexes) < 64 * 1024 + 1024
    data = capture_file.read_bytes()
    stream = io.BytesIO(data)
    in_file: list[int] = []
    for record in StreamReader(stream, emit_chunks=True).records:
        if isinstance(record, Chunk):
            assert record.uncompressed_crc != 0
            in_file += [r.log_time for r in breakup_chunk(record) if isinstance(r, Message)]
        elif isinstance(record, DataEnd):
            assert record.data_section_crc != 0
    assert in_file == sorted(in_file)  # merge-sorted across topics


def test_location_fix_mirrors_the_navigation_position(capture, capture_file):
    with capture_file.open("rb") as f:
        fixes = [
            LocationFix.FromString(m.data)
            for _s, _c, m in make_reader(f).iter_messages(topics=["/telemetry/gains/location"])
        ]
    gains = capture.nav[1]
    assert len(fixes) == len(gains.t_s)
    lat = np.radians([fx.latitude for fx in fixes])
    lon = np.radians([fx.longitude for fx in fixes])
    alt = np.array([fx.altitude for fx in fixes])
    np.testing.assert_allclose(geodetic_to_ecef(lat, lon, alt), gains.r_ecef_m, rtol=0, atol=1e-6)
    assert {fx.position_covariance_type for fx in fixes} == {LocationFix.UNKNOWN}
    assert fixes[0].frame_id == "gains"
    ns = LIFTOFF_UTC_NS + round(gains.t_s[3] * 1e9)
    assert (fixes[3].timestamp.seconds, fixes[3].timestamp.nanos) == divmod(ns, 10**9)


def test_same_capture_same_bytes(tmp_path, capture, capture_file):
    again = write_capture(make_capture(), tmp_path / "again.mcap")
    assert again.read_bytes() == capture_file.read_bytes()


def test_writer_rejects_what_could_not_be_read_back(tmp_path, capture):
    r = capture.radars[0]
    bad_range = r.range_m.copy()
    bad_range[5] = np.nan
    cases = [
        (RadarStream(**{**r.__dict__, "range_m": bad_range}), "non-finite"),
        (RadarStream(**{**r.__dict__, "t_s": r.t_s[::-1].copy()}), "strictly increasing"),
        (RadarStream(**{**r.__dict__, "station": "A/B"}), "topic segment"),
    ]
    for radar, message in cases:
        c = Capture(capture.meta, [radar], [], [], [])
        with pytest.raises(ValueError, match=message):
            write_capture(c, tmp_path / "bad.mcap")
    c = Capture(capture.meta, [], [], [], [LoggedEvent(1.0, "X", "x", "LOUD")])
    with pytest.raises(ValueError, match="level"):
        write_capture(c, tmp_path / "bad.mcap")


# ------------------------------------------------------------------------------------------
# Rerun's importer; another MCAP writer
# ------------------------------------------------------------------------------------------


def test_rerun_mcap_convert_yields_geopoints_and_textlog(tmp_path, capture, capture_file):
    from ops_replay.sinks.rerun.read import column_values, entity_paths, read_entity

    rrd = tmp_path / "capture.rrd"
    proc = subprocess.run(
        [sys.executable, "-m", "rerun", "mcap", "convert", str(capture_file), "-o", str(rrd)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    paths = entity_paths(rrd)
    assert {"/telemetry/ins/location", "/telemetry/gains/location", "/events"} <= paths
    fixes = read_entity(rrd, "/telemetry/ins/location")
    lat_lon = column_values(fixes, "GeoPoints:positions")
    with capture_file.open("rb") as f:
        sent = [
            LocationFix.FromString(m.data)
            for _s, _c, m in make_reader(f).iter_messages(topics=["/telemetry/ins/location"])
        ]
    np.testing.assert_array_equal(lat_lon, [[fx.latitude, fx.longitude] for fx in sent])
    log = read_entity(rrd, "/events")
    assert column_values(log, "TextLog:text").tolist() == [e.text for e in capture.events]
    assert column_values(log, "TextLog:level").tolist() == ["INFO", "WARN", "INFO", "ERROR"]


@pytest.mark.parametrize(
    "layout",
    [
        {"chunk_size": 1 << 20, "compression": "lz4", "index_types": "chunk"},
        {
            "chunk_size": 4096,
            "compression": "none",
            "index_types": "none",
            "enable_data_crcs": True,
        },
        {"compression": "zstd", "use_chunking": False, "index_types": "all"},
    ],
    ids=["lz4-1MiB-chunkindex", "uncompressed-4KiB-noindex", "unchunked"],
)
def test_rewritten_by_another_writer_reads_the_same(tmp_path, capture, capture_file, layout):
    dst = rewrite_capture(capture_file, tmp_path / "rewritten.mcap", **layout)
    assert dst.read_bytes() != capture_file.read_bytes()
    back = read_capture(dst)
    assert_same_capture(capture, back)
    d = back.damage
    assert d.skipped == {} and d.lost == [] and not (d.truncated or d.crc_errors)
    # Written without Statistics (and, but for one layout, without the data-section CRC):
    # what the file does not allow to check is named, and the capture is not "verified".
    assert d.damaged and any("Statistics" in u for u in d.unverified)
    assert any("data-section CRC" in u for u in d.unverified) != layout.get(
        "enable_data_crcs", False
    )


# ------------------------------------------------------------------------------------------
# Damage: truncation, a killed writer, flipped bits
# ------------------------------------------------------------------------------------------


def test_truncated_at_50_offsets_recovers_every_complete_chunk(tmp_path, sweep_capture, sweep_file):
    capture, capture_file = sweep_capture, sweep_file
    data = capture_file.read_bytes()
    layout = chunk_layout(capture_file)
    first_chunk = layout[0][0]  # header and metadata precede it
    cuts = np.linspace(first_chunk, len(data) - 1, 50).astype(int).tolist()
    cuts[1] = layout[1][1]  # exactly at a chunk's end
    cuts[2] = layout[1][1] - 1  # one byte short of it
    summary_start = data_end_offset(capture_file) + 13  # DataEnd is 13 bytes
    footer_end = len(data) - 8  # then only the closing magic
    cuts[3] = (summary_start + footer_end) // 2  # inside the summary
    cuts[4] = summary_start  # right after DataEnd
    cut_file = tmp_path / "cut.mcap"
    for cut in cuts:
        cut_file.write_bytes(data[:cut])
        part = read_capture(cut_file)
        expected = expected_prefix(layout, cut)
        d = part.damage
        assert d.damaged and d.truncated, cut
        assert d.truncated_at_offset is not None and d.truncated_at_offset <= cut
        assert d.crc_errors == 0 and d.skipped == {}, (cut, d)
        assert d.messages_recovered == sum(expected.values()), cut
        assert recovered_counts(part) == Counter(
            {t: n for t, n in expected.items() if not t.endswith("/location")}
        ), cut
        assert part.meta == capture.meta
        assert_prefix_of(part, capture)
        assert d.summary_missing == (cut < footer_end), cut


def test_writer_killed_before_finish(tmp_path, capture, capture_file, monkeypatch):
    """A writer that dies before ``finish()``: the capture is written atomically (issue #12
    §3), so the previous complete capture stays, byte-identical, and no temporary is left. What
    a non-atomic writer would have left — everything but the chunk in memory, no DataEnd,
    summary or footer — still reads back as a truncated prefix."""

    def killed(self):
        raise KeyboardInterrupt("killed before finish")

    path = tmp_path / "killed.mcap"
    path.write_bytes(capture_file.read_bytes())
    monkeypatch.setattr(Writer, "finish", killed)
    with pytest.raises(KeyboardInterrupt):
        write_capture(capture, path)
    monkeypatch.undo()
    assert path.read_bytes() == capture_file.read_bytes()
    assert [p.name for p in tmp_path.iterdir()] == ["killed.mcap"]
    layout = chunk_layout(capture_file)
    size = layout[-1][0]  # up to the last chunk, which was still in the writer's memory
    prefix = tmp_path / "prefix.mcap"
    prefix.write_bytes(capture_file.read_bytes()[:size])
    part = read_capture(prefix)
    d = part.damage
    assert d.truncated and d.summary_missing and d.truncated_at_offset == size
    assert d.messages_recovered == sum(expected_prefix(layout, size).values())
    assert_prefix_of(part, capture)


def test_summary_cut_off(tmp_path, capture, capture_file):
    end = data_end_offset(capture_file)
    path = tmp_path / "nosummary.mcap"
    path.write_bytes(capture_file.read_bytes()[:end])
    part = read_capture(path)
    assert part.damage.summary_missing and part.damage.truncated_at_offset == end
    assert_same_capture(capture, part)  # every chunk precedes the summary
    assert part.damage.messages_recovered == n_messages(capture)


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_flipped_bit_in_a_chunk_is_detected_and_the_chunk_skipped(
    tmp_path, sweep_capture, sweep_file, compression
):
    capture, capture_file = sweep_capture, sweep_file
    src = capture_file
    if compression == "none":
        src = rewrite_capture(
            capture_file,
            tmp_path / "plain.mcap",
            chunk_size=SWEEP_CHUNK_BYTES,
            compression="none",
            index_types="all",  # message indexes: the lost chunk's count is known
        )
    data = src.read_bytes()
    layout = chunk_layout(src)
    rng = np.random.default_rng(5)
    path = tmp_path / "flipped.mcap"
    for k in (0, 1, 3, len(layout) - 1):  # chunk 0 holds the schemas and channels
        start, end, counts = layout[k]
        payload_start = start + 9 + 8 + 8 + 8 + 4 + 4 + len(compression.replace("none", "")) + 8
        for pos in rng.integers(payload_start, end, 3).tolist():
            flipped = bytearray(data)
            flipped[pos] ^= 1 << int(rng.integers(0, 8))
            path.write_bytes(bytes(flipped))
            part = read_capture(path)
            d = part.damage
            assert d.damaged and d.crc_errors >= 1, (k, pos)
            assert not d.truncated
            assert d.skipped == {"chunk_corrupt": sum(counts.values())}, (k, pos)
            assert d.messages_recovered == sum(n for _, _, c in layout for n in c.values()) - sum(
                counts.values()
            )
            # What was kept is exactly the original minus that chunk's messages.
            expected = Counter()
            for j, (_, _, c) in enumerate(layout):
                if j != k:
                    expected.update(c)
            assert recovered_counts(part) == Counter(
                {t: n for t, n in expected.items() if not t.endswith("/location")}
            )
            _assert_values_unchanged(part, capture)


def _assert_values_unchanged(part: Capture, whole: Capture) -> None:
    by_station = {r.station: r for r in whole.radars}
    for r in part.radars:
        w = by_station[r.station]
        idx = np.searchsorted(w.t_s, r.t_s)
        np.testing.assert_array_equal(w.t_s[idx], r.t_s)
        np.testing.assert_array_equal(w.range_m[idx], r.range_m)
        np.testing.assert_array_equal(w.el_rad[idx], r.el_rad)
    if part.truth is not None:
        idx = np.searchsorted(whole.truth.t_s, part.truth.t_s)
        np.testing.assert_array_equal(whole.truth.r_ecef_m[idx], part.truth.r_ecef_m)


def test_any_flipped_bit_is_detected(tmp_path, sweep_file):
    """Chunk CRCs, the data-section CRC and the summary CRC cover every byte but the two
    magics: one flipped bit anywhere makes the capture damaged or unreadable, never a
    traceback and never a clean read."""
    data = sweep_file.read_bytes()
    rng = np.random.default_rng(11)
    path = tmp_path / "flip.mcap"
    outcomes = Counter()
    for pos in rng.integers(8, len(data), 60).tolist():
        flipped = bytearray(data)
        flipped[pos] ^= 1 << int(rng.integers(0, 8))
        path.write_bytes(bytes(flipped))
        try:
            part = read_capture(path)
        except CaptureError as err:
            assert "\n" not in str(err)
            outcomes["unreadable"] += 1
            continue
        assert part.damage.damaged, pos
        outcomes["crc" if part.damage.crc_errors else "truncated"] += 1
    assert outcomes["crc"] >= 40  # nearly all bytes are chunk data


def test_flipped_bit_in_the_summary_is_reported(tmp_path, capture, capture_file):
    data = bytearray(capture_file.read_bytes())
    data[data_end_offset(capture_file) + 13 + 20] ^= 0x04  # inside the first summary record
    path = tmp_path / "summary.mcap"
    path.write_bytes(bytes(data))
    part = read_capture(path)
    assert part.damage.crc_errors >= 1 and part.damage.damaged
    assert_same_capture(capture, part)


# ------------------------------------------------------------------------------------------
# Hostile messages, bad files
# ------------------------------------------------------------------------------------------


def _radar_msg(t_s: float, station: str = "SHAR", **override) -> bytes:
    fields = {
        "schema_version": 1,
        "t_s": t_s,
        "station": station,
        "range_m": 1e6 + t_s,
        "az_rad": 1.0,
        "el_rad": 0.5,
        "sigma_range_m": 15.0,
        "sigma_az_rad": 2e-4,
        "sigma_el_rad": 2e-4,
        "quality": 0,
        **override,
    }
    fields = {k: v for k, v in fields.items() if v is not None}
    return mc.MESSAGE_CLASSES[mc.RADAR_SCHEMA](**fields).SerializeToString()


def _nav_msg(t_s: float, x: float = 7e6) -> bytes:
    return mc.MESSAGE_CLASSES[mc.NAV_SCHEMA](
        schema_version=1,
        t_s=t_s,
        chain="ins",
        station="SHAR",
        x_ecef_m=x,
        y_ecef_m=0.0,
        z_ecef_m=0.0,
        vx_ecef_m_s=0.0,
        vy_ecef_m_s=7.5e3,
        vz_ecef_m_s=0.0,
    ).SerializeToString()


def test_hostile_messages_are_skipped_and_counted(tmp_path):
    meta = CaptureMeta("hostile", "00" * 32, 1, LIFTOFF_UTC_NS)
    path = tmp_path / "hostile.mcap"
    ns = lambda t: LIFTOFF_UTC_NS + round(t * 1e9)  # noqa: E731
    with path.open("wb") as f:
        w = Writer(f, chunk_size=2048)
        w.start()
        w.add_metadata(mc.METADATA_NAME, mc.capture_metadata(Capture(meta, [], [], [], [])))
        sid = {
            name: w.register_schema(name, "protobuf", mc.schema_data(name))
            for name in (mc.RADAR_SCHEMA, mc.NAV_SCHEMA, mc.LOG_SCHEMA)
        }
        json_sid = w.register_schema(mc.RADAR_SCHEMA, "jsonschema", b"{}")
        # Same name, other layout: range_m a float32 — decoding it as ours would be silent garbage.
        other = descriptor_pb2.FileDescriptorProto()
        other.CopyFrom(mc._FILE_DESCRIPTOR)
        other.message_type[0].field[3].type = descriptor_pb2.FieldDescriptorProto.TYPE_FLOAT
        other_sid = w.register_schema(
            mc.RADAR_SCHEMA,
            "protobuf",
            descriptor_pb2.FileDescriptorSet(file=[other]).SerializeToString(),
        )
        radar = w.register_channel("/radar/SHAR/measurement", "protobuf", sid[mc.RADAR_SCHEMA])
        nav = w.register_channel("/telemetry/ins/state", "protobuf", sid[mc.NAV_SCHEMA])
        events = w.register_channel("/events", "protobuf", sid[mc.LOG_SCHEMA])
        unknown = w.register_channel("/camera/front", "protobuf", sid[mc.RADAR_SCHEMA])
        wrong = w.register_channel("/radar/BIAK/measurement", "protobuf", sid[mc.LOG_SCHEMA])
        as_json = w.register_channel("/radar/PORT_BLAIR/measurement", "json", json_sid)
        relaid = w.register_channel("/radar/CUIABA/measurement", "protobuf", other_sid)

        def add(channel, t, data):
            w.add_message(channel, ns(t), data, ns(t))

        for k in range(10):
            add(radar, 410.0 + k / 10, _radar_msg(410.0 + k / 10))
        add(radar, 410.5, _radar_msg(410.5))  # out of order (exact copy of an earlier one)
        add(radar, 410.9, _radar_msg(410.9))  # exact duplicate of the last
        add(radar, 410.9, _radar_msg(410.9, range_m=2e6))  # same instant, other values
        add(radar, 411.0, _radar_msg(411.0, range_m=float("nan")))
        add(radar, 411.1, _radar_msg(411.1, el_rad=float("inf")))
        add(radar, 411.2, _radar_msg(411.2, range_m=None))  # field missing
        add(radar, 411.3, _radar_msg(411.3, schema_version=2))
        add(radar, 411.4, _radar_msg(411.4, quality=7))
        add(radar, 411.5, _radar_msg(411.5, station="BIAK"))  # payload ≠ topic
        add(radar, 411.6, b"\xff\xff\xff\xff")  # not protobuf
        add(radar, 411.7, _radar_msg(411.7))  # good again: the stream goes on
        add(nav, 410.0, _nav_msg(410.0))
        add(nav, 410.5, _nav_msg(410.5, x=float("nan")))
        add(nav, 411.0, _nav_msg(411.0))
        add(unknown, 410.0, _radar_msg(410.0))
        add(wrong, 410.0, _radar_msg(410.0, station="BIAK"))
        add(as_json, 410.0, b'{"range_m": 1}')
        add(relaid, 410.0, _radar_msg(410.0, station="CUIABA"))
        add(radar, 411.8, _radar_msg(411.8, sigma_range_m=0.0))
        w.add_message(99, ns(410.0), _radar_msg(410.0), ns(410.0))  # no such channel
        for text in ("a", "b", "b"):  # two events at one instant, then an exact duplicate
            log = Log(level=Log.INFO, message=text, name="E").SerializeToString()
            add(events, 412.0, log)
        add(events, 412.5, Log(level=17, message="?", name="E").SerializeToString())
        w.finish()
    c = read_capture(path)
    assert c.damage.skipped == {
        "bad_value": 3,
        "duplicate": 2,
        "duplicate_time": 1,
        "missing_field": 1,
        "non_finite": 3,
        "out_of_order": 1,
        "schema_version": 1,
        "topic_mismatch": 1,
        "undecodable": 1,
        "unknown_channel": 1,
        "unknown_topic": 1,
        "wrong_schema": 3,
    }
    # Every rejected message of a known channel is a loss, named with its channel and times;
    # exact duplicates and foreign channels (unknown topic, other schema) are not.
    lost = {(x.channel, x.reason): x.count for x in c.damage.lost}
    assert lost == {
        ("/radar/SHAR/measurement", "bad_value"): 2,
        ("/radar/SHAR/measurement", "duplicate_time"): 1,
        ("/radar/SHAR/measurement", "missing_field"): 1,
        ("/radar/SHAR/measurement", "non_finite"): 2,
        ("/radar/SHAR/measurement", "out_of_order"): 1,
        ("/radar/SHAR/measurement", "schema_version"): 1,
        ("/radar/SHAR/measurement", "topic_mismatch"): 1,
        ("/radar/SHAR/measurement", "undecodable"): 1,
        ("/telemetry/ins/state", "non_finite"): 1,
        ("/events", "bad_value"): 1,
        ("channel 99", "unknown_channel"): 1,
    }
    [nan] = [x for x in c.damage.lost if x.reason == "non_finite" and "radar" in x.channel]
    assert (nan.t_first_s, nan.t_last_s) == pytest.approx((411.0, 411.1))
    # Written with sequence 0 throughout: gaps cannot be told, and that is said.
    assert any("no sequence numbers" in u for u in c.damage.unverified)
    assert c.damage.damaged
    [shar] = [r for r in c.radars if r.station == "SHAR"]
    np.testing.assert_array_equal(shar.t_s, [410.0 + k / 10 for k in range(10)] + [411.7])
    assert [r.station for r in c.radars] == ["SHAR"]
    assert c.nav[0].t_s.tolist() == [410.0, 411.0]
    assert [e.text for e in c.events] == ["a", "b"]
    assert c.damage.messages_recovered == 11 + 2 + 2


def _one_line_naming(err: pytest.ExceptionInfo, path: Path) -> None:
    message = str(err.value)
    assert "\n" not in message and str(path) in message
    assert isinstance(err.value, UserError) and err.value.exit_code == 2


@pytest.mark.parametrize(
    "content",
    [b"", b"this is a CSV file\n1,2,3\n", b"\x89MCA", b"\x89PNG\r\n\x1a\n" + bytes(100)],
    ids=["empty", "text", "magic-cut", "png"],
)
def test_not_mcap_raises_capture_error(tmp_path, content):
    path = tmp_path / "input.mcap"
    path.write_bytes(content)
    with pytest.raises(CaptureError) as err:
        read_capture(path)
    _one_line_naming(err, path)


def test_missing_file_and_foreign_mcap_raise_capture_error(tmp_path, capture_file):
    missing = tmp_path / "nope.mcap"
    with pytest.raises(CaptureError) as err:
        read_capture(missing)
    _one_line_naming(err, missing)
    foreign = tmp_path / "foreign.mcap"
    with foreign.open("wb") as f:
        w = Writer(f)
        w.start()
        ch = w.register_channel("/x", "json", 0)
        w.add_message(ch, 1, b"{}", 1)
        w.finish()
    with pytest.raises(CaptureError, match="no 'ops_replay' metadata") as err:
        read_capture(foreign)
    _one_line_naming(err, foreign)
    cut = tmp_path / "cut_in_header.mcap"
    cut.write_bytes(capture_file.read_bytes()[:40])
    with pytest.raises(CaptureError, match="cut at byte") as err:
        read_capture(cut)
    _one_line_naming(err, cut)

"""Issue #12 item 2: a capture accounts for every message. Each case a fuzzing session found
is a named regression test here, on a fresh small synthetic capture damaged in the test."""

from __future__ import annotations

import itertools
import struct
import zlib

import numpy as np
import pytest

from ops_replay.sinks import mcap_capture as mc
from ops_replay.sinks.mcap_capture import write_capture
from ops_replay.sinks.mcap_read import T_BOUND_S, _longest_non_decreasing, read_capture

from .damage import chunk_offsets, rewrite
from .test_mcap import SWEEP_CHUNK_BYTES, _thinned, make_capture


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    path = tmp_path_factory.mktemp("losses") / "small.mcap"
    return write_capture(_thinned(make_capture(), 8), path, chunk_size=SWEEP_CHUNK_BYTES)


def _lost(c):
    return {(x.channel, x.reason): x.count for x in c.damage.lost}


def _edit_one(topic_part: str, change, seq: int = 5):
    def edit(topic, m):
        if topic_part in topic and m.sequence == seq:
            return change(m)
        return m.log_time, m.data

    return edit


def _payload(schema: str, **values):
    def change(m):
        p = mc.MESSAGE_CLASSES[schema].FromString(m.data)
        for k, v in values.items():
            setattr(p, k, v)
        return m.log_time, p.SerializeToString()

    return change


def test_undamaged_capture_reports_nothing(small):
    d = read_capture(small).damage
    assert not d.damaged and d.lost == [] and d.unverified == [] and d.notes == []


@pytest.mark.parametrize(
    ("name", "topic", "change"),
    [
        ("radar_t_s_1e300", "/radar/", _payload(mc.RADAR_SCHEMA, t_s=1e300)),
        ("radar_sigma_1e-300", "/radar/", _payload(mc.RADAR_SCHEMA, sigma_range_m=1e-300)),
        (
            "nav_at_earth_centre",
            "/telemetry/ins/state",
            _payload(mc.NAV_SCHEMA, x_ecef_m=0.0, y_ecef_m=0.0, z_ecef_m=0.0),
        ),
        ("log_time_0", "/radar/", lambda m: (0, m.data)),
        ("log_time_2_64_minus_1", "/radar/", lambda m: (2**64 - 1, m.data)),
    ],
)
def test_message_outside_bounds_is_lost_and_named(tmp_path, small, name, topic, change):
    c = read_capture(rewrite(small, tmp_path / f"{name}.mcap", _edit_one(topic, change)))
    hits = [x for x in c.damage.lost if x.reason == "out_of_bounds"]  # sequence 5 of each
    assert hits and all(x.count == 1 and topic in x.channel for x in hits)
    assert all(x.t_first_s is not None for x in hits)
    assert c.damage.damaged


def test_chunk_length_field_past_2_63_is_damage_not_a_traceback(tmp_path, small):
    data = bytearray(small.read_bytes())
    offset, _ = chunk_offsets(small)[2]
    data[offset + 8] ^= 0x80  # the high bit of the chunk's 8-byte length field
    path = tmp_path / "len.mcap"
    path.write_bytes(bytes(data))
    d = read_capture(path).damage
    assert d.damaged and d.truncated


def test_unknown_record_type_without_data_crc_is_reported(tmp_path, small):
    """Written without the data-section CRC, a flipped record type made a chunk (and its
    messages) vanish silently."""
    src = rewrite(
        small,
        tmp_path / "nocrc.mcap",
        lambda t, m: (m.log_time, m.data),
        chunk_size=SWEEP_CHUNK_BYTES,
        enable_data_crcs=False,
    )
    data = bytearray(src.read_bytes())
    offset, _ = chunk_offsets(src)[2]
    data[offset] = 0x7F
    path = tmp_path / "rtype.mcap"
    path.write_bytes(bytes(data))
    d = read_capture(path).damage
    assert d.unknown_records == 1 and d.chunk_index_mismatches == 1
    assert any(x.reason == "not_read" and x.channel == mc.TRUTH_TOPIC for x in d.lost)
    assert any("data-section CRC absent" in u for u in d.unverified)
    assert d.damaged


def test_removed_chunk_with_crcs_recomputed_is_named(tmp_path, small):
    """A whole chunk cut out (its message indexes too) and every CRC recomputed: the sequence
    gaps and the chunk index still name it."""
    data = small.read_bytes()
    chunks = chunk_offsets(small)
    a, b = chunks[3][0], chunks[4][0]
    cut = bytearray(data[:a] + data[b:])
    # recompute the data-section CRC (DataEnd) and zero the summary CRC's field as a tool would
    pos = 8
    while True:
        opcode, length = struct.unpack_from("<BQ", cut, pos)
        if opcode == 0x0F:  # DataEnd
            struct.pack_into("<I", cut, pos + 9, zlib.crc32(cut[:pos]))
            break
        pos += 9 + length
    path = tmp_path / "removed.mcap"
    path.write_bytes(bytes(cut))
    d = read_capture(path).damage
    lost = {x.channel: x for x in d.lost if x.reason == "not_read"}
    assert mc.TRUTH_TOPIC in lost and lost[mc.TRUTH_TOPIC].count > 0
    assert lost[mc.TRUTH_TOPIC].t_first_s < lost[mc.TRUTH_TOPIC].t_last_s
    assert d.chunk_index_mismatches >= 1 and d.damaged


@pytest.mark.parametrize("what", ["zeroed_data_crc", "no_statistics", "no_summary_crc"])
def test_what_could_not_be_verified_is_named(tmp_path, small, what):
    options = {
        "zeroed_data_crc": {"enable_data_crcs": False},
        "no_statistics": {"use_statistics": False},
        "no_summary_crc": {"enable_crcs": False},
    }[what]
    path = rewrite(small, tmp_path / f"{what}.mcap", lambda t, m: (m.log_time, m.data), **options)
    d = read_capture(path).damage
    assert d.lost == [] and d.unverified and d.damaged


def test_first_chunk_flipped_names_every_loss_with_its_span(tmp_path, small):
    data = bytearray(small.read_bytes())
    offset, length = chunk_offsets(small)[0]
    data[offset + length - 40] ^= 0x10
    path = tmp_path / "first.mcap"
    path.write_bytes(bytes(data))
    c = read_capture(path)
    lost = {x.channel: x for x in c.damage.lost}
    truth = lost[mc.TRUTH_TOPIC]
    assert truth.reason == "not_read" and truth.count > 0
    assert truth.t_first_s == pytest.approx(c.truth.t_s[0] - truth.count * 0.8, abs=1.0)
    assert c.damage.skipped.get("chunk_corrupt", 0) == sum(
        x.count for x in c.damage.lost if x.reason == "not_read"
    )


def test_one_far_future_log_time_loses_only_that_message(tmp_path, small):
    """A radar message whose log_time is 11.6 days late (inside the ±T_BOUND_S time bound, so
    not out of bounds) made every later message of its channel ``out_of_order``: now only that
    message is lost, and the rest of each channel is what the undamaged capture holds."""
    late_ns = int(0.1 * T_BOUND_S * 1e9)  # 1e6 s
    path = rewrite(
        small, tmp_path / "far.mcap", _edit_one("/radar/", lambda m: (m.log_time + late_ns, m.data))
    )
    ref, c = read_capture(small), read_capture(path)
    topics = [f"/radar/{r.station}/measurement" for r in ref.radars]
    assert len(topics) >= 2
    assert _lost(c) == {(t, "out_of_order"): 1 for t in topics}
    assert c.damage.messages_recovered == ref.damage.messages_recovered - len(topics)
    for before, after in zip(ref.radars, c.radars, strict=True):
        keep = np.arange(len(before.t_s)) != 5  # sequence 5 of each channel
        np.testing.assert_array_equal(after.t_s, before.t_s[keep])
        np.testing.assert_array_equal(after.range_m, before.range_m[keep])
    [x] = [x for x in c.damage.lost if x.channel == topics[0]]
    assert x.t_first_s == x.t_last_s == pytest.approx(ref.radars[0].t_s[5] + 1e6, abs=1e-3)


def test_a_late_run_of_messages_is_lost_as_a_run_and_the_rest_kept(tmp_path, small):
    """Three consecutive messages shifted late: those three are out of order, nothing else."""

    def edit(topic, m):
        if "/telemetry/ins/state" in topic and 10 <= m.sequence < 13:
            return m.log_time + 10**15, m.data  # 1e6 s late
        return m.log_time, m.data

    c = read_capture(rewrite(small, tmp_path / "run.mcap", edit))
    assert _lost(c) == {("/telemetry/ins/state", "out_of_order"): 3}


@pytest.mark.parametrize("seed", range(40))
def test_longest_non_decreasing_run_against_brute_force(seed):
    """The order plan's subsequence against every subset of a short random sequence."""
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 6, int(rng.integers(0, 11))).tolist()
    got = _longest_non_decreasing(values)
    assert got == sorted(got) and all(values[a] <= values[b] for a, b in itertools.pairwise(got))
    best = max(
        (
            len(idx)
            for r in range(len(values) + 1)
            for idx in itertools.combinations(range(len(values)), r)
            if all(values[a] <= values[b] for a, b in itertools.pairwise(idx))
        ),
        default=0,
    )
    assert len(got) == best

"""Issue #12 item 2, in the recording: a replay of a damaged capture names every loss in the
``.rrd``'s event log (``/events``, a Rerun TextLog) — a WARN line per lost channel and reason
with its count, an ERROR line for the integrity failures — and in ``events.parquet`` under the
codes CAPTURE_LOSS / CAPTURE_DAMAGED. The .rrd is read back with Rerun's own reader
(``rerun.chunk.RrdReader``); the damage is made here, so the counts, channels and times of two
of the losses are known independently of the reader.

A whole (short) replay: marked ``slow``, as the other replays of tests/capture/."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import polars as pl
import pytest
from rerun.chunk import RrdReader

from ops_replay.cli import main
from ops_replay.sinks import mcap_capture as mc
from ops_replay.sinks.mcap_read import scan_capture

from .damage import chunk_offsets, rewrite

pytestmark = pytest.mark.slow
SHORT = Path(__file__).resolve().parents[1] / "fuzz" / "short_coast.toml"
NAME = "fuzz_short_coast"
GAINS, INS = "/telemetry/gains/state", "/telemetry/ins/state"
GAINS_SEQ, INS_SEQ = 20, 7
LATE_NS = 10**15  # 1e6 s: inside the reader's time bound, far past the coast


def _quiet(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue()


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    """A fresh capture of the short coast (no radar sees its 200 s) with three kinds of
    damage: one GAINS state at the Earth's centre (out of bounds), one INS state 1e6 s late
    (out of order), one bit flipped in a chunk near the end (CRC error, its messages not
    read); then replayed."""
    folder = tmp_path_factory.mktemp("loss_events")
    fresh = folder / "fresh.mcap"
    assert _quiet(["capture", str(SHORT), "--quiet", "--out", str(fresh)])[0] == 0
    raw = scan_capture(fresh)
    liftoff = int(next(m for m in raw.metadata if m.name == mc.METADATA_NAME).metadata[
        "liftoff_utc_ns"
    ])  # fmt: skip
    counts: dict[str, int] = {}
    for m in raw.messages:
        topic = raw.channels[m.channel_id].topic
        counts[topic] = counts.get(topic, 0) + 1
    assert counts[GAINS] > GAINS_SEQ and counts[INS] > INS_SEQ
    hit: dict[str, float] = {}

    def edit(topic, m):
        if topic == GAINS and m.sequence == GAINS_SEQ:
            p = mc.MESSAGE_CLASSES[mc.NAV_SCHEMA].FromString(m.data)
            p.x_ecef_m = p.y_ecef_m = p.z_ecef_m = 0.0
            hit[topic] = (m.log_time - liftoff) / 1e9
            return m.log_time, p.SerializeToString()
        if topic == INS and m.sequence == INS_SEQ:
            hit[topic] = (m.log_time - liftoff) / 1e9
            return m.log_time + LATE_NS, m.data
        return m.log_time, m.data

    damaged = rewrite(fresh, folder / "edited.mcap", edit, chunk_size=16 * 1024)
    data = bytearray(damaged.read_bytes())
    offset, length = chunk_offsets(damaged)[-2]
    data[offset + length // 2] ^= 0x20
    path = folder / "damaged.mcap"
    path.write_bytes(bytes(data))
    out = folder / "out"
    code, err = _quiet(
        ["replay", str(path), "--scenario", str(SHORT), "--quiet", "--out", str(out)]
    )
    assert code == 3, err
    summary = json.loads((out / NAME / "summary.json").read_text())
    return {"out": out, "hit": hit, "lost": summary["replay"]["lost"]}


def _recorded_events(rrd: Path) -> pl.DataFrame:
    """The /events rows of the recording: flight time (s), text, level."""
    reader = RrdReader(rrd)
    rows = []
    for chunk in reader.stream().filter(content="/events").to_chunks():
        if chunk.entity_path != "/events" or chunk.is_empty:
            continue
        df = pl.from_arrow(chunk.to_record_batch())
        for t, text, level in zip(
            df["flight_time"], df["TextLog:text"], df["TextLog:level"], strict=True
        ):
            rows += [
                (t.total_seconds(), x, lv) for x, lv in zip(text, level, strict=True)
            ]  # a row holds a batch of instances
    return pl.DataFrame(rows, schema=["t_s", "text", "level"], orient="row")


def test_the_recording_names_each_constructed_loss_with_channel_count_and_time(replayed):
    """Each loss made here is one WARN line of count 1, at the message's own time: for the
    late one, the time it carries (1e6 s on), which the line states and the log shows at the
    coast's end (loss events are clipped to the coast, 405–605 s)."""
    events = _recorded_events(replayed["out"] / f"{NAME}.rrd")
    late_s = replayed["hit"][INS] + LATE_NS / 1e9
    for channel, reason, t_said, t_shown in (
        (GAINS, "out_of_bounds", replayed["hit"][GAINS], replayed["hit"][GAINS]),
        (INS, "out_of_order", late_s, 605.0),
    ):
        line = f"capture lost 1 messages of {channel} ({reason}), t = {t_said:.1f} s"
        [row] = events.filter(pl.col("text") == line).rows(named=True)
        assert row["level"] == "WARN"
        assert row["t_s"] == pytest.approx(t_shown, abs=1e-6)


def test_the_recording_names_every_reported_loss_and_the_damage(replayed):
    events = _recorded_events(replayed["out"] / f"{NAME}.rrd")
    lost = replayed["lost"]
    assert any(x["reason"] == "not_read" and x["count"] > 0 for x in lost)  # the CRC'd chunk
    warn = events.filter(pl.col("text").str.starts_with("capture lost "))
    assert warn.height == len(lost)
    for x in lost:
        line = f"capture lost {x['count']} messages of {x['channel']} ({x['reason']})"
        assert warn.filter(pl.col("text").str.starts_with(line)).height == 1, line
    assert set(warn["level"]) == {"WARN"}
    [damaged] = events.filter(pl.col("text").str.starts_with("capture damaged: ")).rows(named=True)
    assert damaged["level"] == "ERROR" and "CRC errors" in damaged["text"]


def test_the_event_table_carries_the_same_entries_under_their_codes(replayed):
    table = pl.read_parquet(replayed["out"] / NAME / "events.parquet")
    loss = table.filter(pl.col("code") == "CAPTURE_LOSS")
    assert loss.height == len(replayed["lost"]) and set(loss["level"]) == {"WARN"}
    for x in replayed["lost"]:
        line = f"capture lost {x['count']} messages of {x['channel']} ({x['reason']})"
        assert loss.filter(pl.col("text").str.starts_with(line)).height == 1, line
    assert table.filter(pl.col("code") == "CAPTURE_DAMAGED").height == 1

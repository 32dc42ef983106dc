"""Damaging a fresh capture for the loss-accounting tests (issue #12): rewrite it message by
message with one message changed, or with chunks removed, flipped or re-typed."""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path

from mcap.writer import IndexType, Writer

from ops_replay.sinks.mcap_read import scan_capture


def rewrite(src: Path, dst: Path, edit: Callable, **options) -> Path:
    """Copy ``src`` into ``dst`` with ``edit(topic, message) -> (log_time, data) | None`` applied
    to every message (None drops it); the layout is the project writer's (Statistics, chunk
    index, every CRC) unless ``options`` say otherwise."""
    raw = scan_capture(src)
    layout = {
        "chunk_size": 64 * 1024,
        "index_types": IndexType.ALL,
        "enable_crcs": True,
        "enable_data_crcs": True,
        **options,
    }
    with dst.open("wb") as stream:
        w = Writer(stream, **layout)
        w.start(profile="", library="damaged copy")
        for md in raw.metadata:
            w.add_metadata(md.name, dict(md.metadata))
        sids = {
            sid: w.register_schema(s.name, s.encoding, s.data)
            for sid, s in sorted(raw.schemas.items())
        }
        cids = {
            cid: w.register_channel(
                c.topic, c.message_encoding, sids[c.schema_id], dict(c.metadata)
            )
            for cid, c in sorted(raw.channels.items())
        }
        for m in raw.messages:
            got = edit(raw.channels[m.channel_id].topic, m)
            if got is not None:
                log_time, data = got
                w.add_message(cids[m.channel_id], log_time, data, log_time, m.sequence)
        w.finish()
    return dst


def chunk_offsets(path: Path) -> list[tuple[int, int]]:
    """(offset, record length with opcode and length field) of every top-level chunk."""
    data = path.read_bytes()
    out, pos = [], 8
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode == 0x06:
            out.append((pos, 9 + length))
        if opcode == 0x02:  # footer
            break
        pos += 9 + length
    return out

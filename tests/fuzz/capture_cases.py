"""Damaged captures: each case is the fuzz suite's fresh capture with one kind of damage —
a truncation, bit flips (anywhere, in record headers and length fields, in the summary),
a chunk removed / duplicated / moved (CRCs left or recomputed), a crafted record inserted,
or one message rewritten (``tests/capture/damage.py``). The list is a function of the seed."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ops_replay.sinks import mcap_capture as mc

from ..capture.damage import chunk_offsets, rewrite

KINDS = (
    "truncate",
    "truncate_at_chunk",
    "flip",
    "flip_header",
    "flip_record_header",
    "flip_summary",
    "length_field",
    "remove_chunk",
    "remove_chunk_crc_fixed",
    "duplicate_chunk",
    "swap_chunks",
    "crafted_unknown",
    "crafted_message",
    "crafted_huge_length",
    "message",
)
MESSAGE_EDITS = ("random_bytes", "cut_bytes", "log_time_0", "log_time_max", "drop", "nan_field")


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, whole length) of every top-level record."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            break
        out.append((pos, opcode, 9 + length))
        pos += 9 + length
    return out


def fix_data_crc(data: bytearray) -> bytearray:
    """The DataEnd CRC recomputed over what precedes it, as a tool would."""
    for pos, opcode, _ in _records(bytes(data)):
        if opcode == 0x0F:
            struct.pack_into("<I", data, pos + 9, zlib.crc32(data[:pos]))
    return data


@dataclass(frozen=True)
class CaptureCase:
    id: str
    kind: str
    args: tuple

    def make(self, base: Path, dst: Path) -> Path:
        data = bytearray(base.read_bytes())
        chunks = chunk_offsets(base)
        k, a = self.kind, self.args
        if k in ("truncate", "truncate_at_chunk"):
            data = data[: a[0]]
        elif k in ("flip", "flip_header", "flip_record_header", "flip_summary"):
            for offset, bit in a:
                data[offset] ^= 1 << bit
        elif k == "length_field":
            offset, value = a
            struct.pack_into("<Q", data, offset, value)
        elif k in ("remove_chunk", "remove_chunk_crc_fixed"):
            off, length = chunks[a[0]]
            end = chunks[a[0] + 1][0] if a[0] + 1 < len(chunks) else off + length
            data = data[:off] + data[end:]  # the chunk and its message indexes
            if k == "remove_chunk_crc_fixed":
                data = fix_data_crc(data)
        elif k == "duplicate_chunk":
            off, length = chunks[a[0]]
            data = data[: off + length] + data[off : off + length] + data[off + length :]
        elif k == "swap_chunks":
            (i_off, i_len), (j_off, j_len) = chunks[a[0]], chunks[a[1]]
            ci, cj = bytes(data[i_off : i_off + i_len]), bytes(data[j_off : j_off + j_len])
            data = data[:i_off] + cj + data[i_off + i_len : j_off] + ci + data[j_off + j_len :]
            if a[2]:
                data = fix_data_crc(data)
        elif k.startswith("crafted"):
            offset, record = a
            data = data[:offset] + record + data[offset:]
            if k != "crafted_huge_length":
                data = fix_data_crc(data)
        elif k == "message":
            return rewrite(base, dst, _message_edit(*a))
        dst.write_bytes(bytes(data))
        return dst


def _message_edit(what: str, topic_part: str, seq: int, noise: int):
    rng = np.random.default_rng(noise)

    def edit(topic, m):
        if topic_part not in topic or m.sequence != seq:
            return m.log_time, m.data
        if what == "random_bytes":
            return m.log_time, rng.bytes(max(1, len(m.data)))
        if what == "cut_bytes":
            return m.log_time, m.data[: len(m.data) // 2]
        if what == "log_time_0":
            return 0, m.data
        if what == "log_time_max":
            return 2**64 - 1, m.data
        if what == "drop":
            return None
        # nan_field: the first float field of the payload set to NaN
        schema = {"/radar/": mc.RADAR_SCHEMA, "/sim/truth": mc.TRUTH_SCHEMA}.get(
            topic_part, mc.NAV_SCHEMA
        )
        p = mc.MESSAGE_CLASSES[schema].FromString(m.data)
        for f in p.DESCRIPTOR.fields:
            repeated = f.is_repeated if hasattr(f, "is_repeated") else f.label == f.LABEL_REPEATED
            if f.type in (f.TYPE_DOUBLE, f.TYPE_FLOAT) and not repeated:
                setattr(p, f.name, float("nan"))
                break
        return m.log_time, p.SerializeToString()

    return edit


def capture_cases(base: Path, seed: int, n: int) -> list[CaptureCase]:
    """``n`` cases over :data:`KINDS` in turn, each drawn with ``default_rng(seed)``."""
    rng = np.random.default_rng(seed + 1)
    data = base.read_bytes()
    size = len(data)
    chunks = chunk_offsets(base)
    records = _records(data)
    summary_start = next((off for off, op, _ in records if op == 0x0F), size)
    cases: list[CaptureCase] = []

    def integer(lo: int, hi: int) -> int:
        return int(rng.integers(lo, hi))

    while len(cases) < n:
        kind = KINDS[len(cases) % len(KINDS)]
        if kind == "truncate":
            args = (integer(0, size),)
        elif kind == "truncate_at_chunk":
            off, length = chunks[integer(0, len(chunks))]
            args = (off + length + integer(-3, 4),)
        elif kind == "flip":
            args = tuple((integer(0, size), integer(0, 8)) for _ in range(integer(1, 4)))
        elif kind == "flip_header":
            args = ((integer(0, 64), integer(0, 8)),)
        elif kind == "flip_record_header":
            off, _, length = records[integer(0, len(records))]
            args = ((off + integer(0, min(length, 40)), integer(0, 8)),)
        elif kind == "flip_summary":
            args = ((integer(summary_start, size), integer(0, 8)),)
        elif kind == "length_field":
            off, _, _ = records[integer(0, len(records))]
            value = [2**63, 2**64 - 1, 0, 1, 2**31, size][integer(0, 6)]
            args = (off + 1, value)
        elif kind in ("remove_chunk", "remove_chunk_crc_fixed", "duplicate_chunk"):
            args = (integer(0, len(chunks)),)
        elif kind == "swap_chunks":
            i, j = sorted(rng.choice(len(chunks), 2, replace=False).tolist())
            args = (i, j, bool(integer(0, 2)))
        elif kind.startswith("crafted"):
            where = [off for off, _, _ in records][integer(0, len(records))]
            if kind == "crafted_unknown":
                body = rng.bytes(integer(0, 64))
                record = struct.pack("<BQ", integer(0x11, 0x100), len(body)) + body
            elif kind == "crafted_message":
                body = struct.pack(
                    "<HIQQ", integer(0, 20), integer(0, 10_000), integer(0, 2**63), 0
                ) + rng.bytes(integer(0, 80))
                record = struct.pack("<BQ", 0x05, len(body)) + body
            else:
                record = struct.pack("<BQ", [0x05, 0x06, 0x80][integer(0, 3)], 2**62)
            args = (where, record)
        else:
            what = MESSAGE_EDITS[integer(0, len(MESSAGE_EDITS))]
            topic = ["/radar/", "/telemetry/ins/state", "/sim/truth", "/events"][integer(0, 4)]
            if what == "nan_field" and topic == "/events":
                topic = "/radar/"
            args = (what, topic, integer(0, 40), integer(0, 2**31))
        cases.append(CaptureCase(f"{len(cases):03d}-{kind}-{_show(args)}", kind, args))
    return cases


def _show(args: tuple) -> str:
    text = "-".join((f"{a[:4].hex()}+{len(a)}B" if isinstance(a, bytes) else str(a)) for a in args)
    return text[:48]

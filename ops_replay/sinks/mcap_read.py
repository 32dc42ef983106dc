"""Read an ops-replay MCAP capture back into a :class:`~ops_replay.products.capture.Capture`,
tolerating damage (issue #5 §4); and re-write a capture with another MCAP layout.

Reading is always front to back (``mcap.stream_reader.StreamReader`` with ``validate_crcs=True``
and ``emit_chunks=True``; each chunk is then decompressed and CRC-checked here), never through
the summary, so a truncated file or one whose writer died before ``finish()`` still yields
every message of every complete chunk (the seeking reader yields nothing there).

Damage semantics (:class:`~ops_replay.products.capture.Damage`):

- **Truncation / framing loss**: reading stops at the first record that cannot be read whole;
  ``truncated=True`` and ``truncated_at_offset`` is the byte offset where that record starts
  (the file size for a writer killed between chunks). Everything before it is kept, so every
  complete chunk's messages are recovered; the incomplete chunk is lost. ``summary_missing`` is
  True when the footer was not reached.
- **CRC / corruption**: a chunk whose decompression fails or whose CRC does not match is
  *skipped* and reading goes on with the next record (the outer record framing is intact, so
  later chunks are still good); its messages are counted under ``skipped["chunk_corrupt"]``
  (from the chunk's message-index records, when present). A mismatch of the data-section CRC
  (DataEnd) or of the summary CRC (Footer) is counted too — so one flipped bit in a chunk
  usually counts twice: ``crc_errors`` is the number of failed integrity checks. Schema and
  channel records lost in a skipped chunk are taken from the summary's copies when it is intact.
- **Hostile messages** are skipped and counted by reason in ``skipped`` (never a traceback):
  ``unknown_channel`` (no channel record), ``unknown_topic``, ``wrong_schema`` (a known topic
  with another schema name or encoding, or a descriptor whose fields differ in number or type
  from this reader's), ``undecodable``, ``missing_field``, ``schema_version``
  (a project message of another version), ``non_finite`` (NaN/inf), ``bad_value`` (quality
  not 0/1/2, a σ ≤ 0, status not AOS/LOS, unknown log level, empty station), ``topic_mismatch`` (the
  payload's station/chain differs from the topic's), ``out_of_order`` (outside the longest run
  of the topic's messages, in file order, whose log_time never decreases: one message with a
  far-future log_time is the only one lost, not every later one), ``duplicate`` (same topic,
  log_time and bytes as a kept one) and ``duplicate_time`` (same topic and log_time, other
  bytes, on a one-sample-per-instant stream; ``/events`` may hold several events at one
  instant).

``messages_recovered`` counts the messages kept (the ``/telemetry/*/location`` display mirrors
included).

**Accounting for every message** (issue #12): the writer numbers each channel's messages
0, 1, 2, … (the MCAP ``sequence``); the reader finds the gaps per channel, and the shortfall
against the summary's Statistics count (a lost last chunk), as ``Damage.lost`` rows
(channel, ``not_read``, count, time span — exact from a corrupt chunk's message index, else
estimated at the channel's rate). Every message of a known channel the reader rejects is a
loss too (its reason, its own times), but exact duplicates and foreign channels
(``unknown_topic``, ``wrong_schema``). Messages outside physical or time bounds
(:data:`T_BOUND_S` and the bounds beside it) are rejected as ``out_of_bounds``. The chunk index
is checked against the chunks read (by time span and size: offsets shift when a chunk is cut
out); records of unknown type (top level or inside chunks) are counted. What the file does not
allow to check — no data-section, summary or chunk CRC, no Statistics record, no chunk index,
a channel without sequence numbers — is listed in ``Damage.unverified``. ``Damage.damaged``
is True for any of these, for truncation, a missing summary or any integrity failure; a
replay of a damaged capture exits 3. A file that is empty, not MCAP or carries no
``ops_replay`` metadata record raises :class:`~ops_replay.errors.CaptureError` with a one-line
message naming the file.
"""

from __future__ import annotations

import bisect
import io
import math
import re
import struct
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zstandard
from google.protobuf import descriptor_pb2
from google.protobuf.message import DecodeError
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    MessageIndex,
    Metadata,
    Schema,
    Statistics,
)
from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream
from mcap.writer import IndexType, Writer

from ..errors import CaptureError, OutputError
from ..products.capture import (
    Capture,
    CaptureMeta,
    Damage,
    LoggedEvent,
    Lost,
    NavStream,
    RadarStream,
    StationStatus,
    TruthStream,
)
from .atomic import atomic_file
from .mcap_capture import (
    CAPTURE_SCHEMA_VERSION,
    FOXGLOVE_TO_LEVEL,
    LOCATION_SCHEMA,
    LOG_SCHEMA,
    MESSAGE_CLASSES,
    METADATA_KEYS,
    METADATA_NAME,
    NAV_SCHEMA,
    PROTOBUF,
    QUALITY_VALUES,
    RADAR_SCHEMA,
    REQUIRED_FIELDS,
    STATUS_SCHEMA,
    STATUS_VALUES,
    TRUTH_SCHEMA,
    compression_type,
)

__all__ = ["RawCapture", "read_capture", "rewrite_capture", "scan_capture"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_MAX_NOTES = 20
_MAX_UNCOMPRESSED = 1 << 30  # a chunk claiming more is corrupt (ours are ≈ 64 KiB)

# What a record parser raises on bytes that are cut short or garbled.
_RECORD_ERRORS = (
    McapError,
    struct.error,
    EOFError,
    ValueError,
    UnicodeDecodeError,
    MemoryError,
    OverflowError,  # a length field ≥ 2**63
)
# ... and what decompressing a garbled chunk raises (lz4.frame raises RuntimeError).
_CHUNK_ERRORS = (*_RECORD_ERRORS, RuntimeError, zstandard.ZstdError)

# Topic → (kind, schema name); the name in the topic is group 1.
_TOPICS = (
    (re.compile(r"^/radar/([A-Za-z0-9_.-]+)/measurement$"), "radar", RADAR_SCHEMA),
    (re.compile(r"^/telemetry/([A-Za-z0-9_.-]+)/state$"), "nav", NAV_SCHEMA),
    (re.compile(r"^/telemetry/([A-Za-z0-9_.-]+)/location$"), "location", LOCATION_SCHEMA),
    (re.compile(r"^/station/([A-Za-z0-9_.-]+)/status$"), "status", STATUS_SCHEMA),
    (re.compile(r"^/events$"), "events", LOG_SCHEMA),
    (re.compile(r"^/sim/truth$"), "truth", TRUTH_SCHEMA),
)
_XYZ = ("x_ecef_m", "y_ecef_m", "z_ecef_m", "vx_ecef_m_s", "vy_ecef_m_s", "vz_ecef_m_s")
_RADAR_FLOATS = (
    "t_s",
    "range_m",
    "az_rad",
    "el_rad",
    "sigma_range_m",
    "sigma_az_rad",
    "sigma_el_rad",
)


def _classify(topic: str) -> tuple[str, str, str] | None:
    for pattern, kind, schema in _TOPICS:
        m = pattern.match(topic)
        if m:
            return kind, (m.group(1) if m.groups() else ""), schema
    return None


# --------------------------------------------------------------------------------------------
# Front-to-back scan: the records, with damage accounting
# --------------------------------------------------------------------------------------------


@dataclass
class RawCapture:
    """Everything a front-to-back scan recovered, before decoding (file order kept)."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    messages: list[Message] = field(default_factory=list)
    footer: Footer | None = None
    data_end: DataEnd | None = None
    statistics: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    chunks_read: dict[int, tuple[int, int, int]] = field(default_factory=dict)  # offset → key
    chunks_without_crc: int = 0
    unknown_records: Counter = field(default_factory=Counter)  # "opcode 0x.." → count
    lost_index: dict[int, list[int]] = field(default_factory=dict)  # corrupt chunks' log_times
    sequences: dict[int, list[tuple[int, int]]] = field(default_factory=dict)  # set by decoding
    rejected: dict[tuple[int, str], list[int]] = field(default_factory=dict)  # set by decoding
    truncated: bool = False
    truncated_at_offset: int | None = None
    crc_errors: int = 0
    skipped: Counter = field(default_factory=Counter)
    notes: list[str] = field(default_factory=list)

    def note(self, text: str) -> None:
        if len(self.notes) < _MAX_NOTES:
            self.notes.append(text)
        elif len(self.notes) == _MAX_NOTES:
            self.notes.append("… further notes omitted")


def _describe(err: BaseException) -> str:
    text = " ".join(str(err).split()) or "unexpected end of data"
    return f"{type(err).__name__}: {text}"[:200]


def _open_bytes(path: Path) -> bytes:
    try:
        data = path.read_bytes()
    except OSError as err:
        raise CaptureError(f"{path}: cannot read the capture: {err.strerror or err}") from err
    if not data:
        raise CaptureError(f"{path}: empty file, not an MCAP capture")
    if not data.startswith(MCAP_MAGIC):
        if MCAP_MAGIC.startswith(data):
            raise CaptureError(f"{path}: MCAP file cut after {len(data)} bytes, nothing to read")
        raise CaptureError(f"{path}: not an MCAP file (no MCAP magic at the start)")
    return data


def _summary_crc_ok(data: bytes, footer: Footer, footer_offset: int) -> bool:
    """The Footer's CRC covers the summary section and the footer's first fields."""
    if footer.summary_crc == 0:
        return True
    start = footer.summary_start if footer.summary_start else footer_offset
    end = footer_offset + 1 + 8 + 8 + 8  # opcode, length, summary_start, summary_offset_start
    if not 0 < start <= footer_offset:
        return False
    return zlib.crc32(data[start:end]) == footer.summary_crc


def _unpack_chunk(raw: RawCapture, chunk: Chunk, offset: int) -> bool:
    """Add a chunk's records; False (and counted) when it is corrupt."""
    try:
        if chunk.uncompressed_size > _MAX_UNCOMPRESSED:
            raise ValueError(f"implausible uncompressed size {chunk.uncompressed_size}")
        compression_ok = chunk.compression in ("", "zstd", "lz4")
        if not compression_ok:
            raise ValueError(f"unknown compression {chunk.compression!r}")
        records = _breakup_chunk(raw, chunk, offset)
    except CRCValidationError as err:
        raw.crc_errors += 1
        raw.note(f"chunk at byte {offset}: CRC mismatch ({err}); chunk skipped")
        return False
    except _CHUNK_ERRORS as err:
        raw.crc_errors += 1
        raw.note(f"chunk at byte {offset}: corrupt ({_describe(err)}); chunk skipped")
        return False
    for record in records:
        _add_record(raw, record)
    return True


_KNOWN_OPCODES = {int(op) for op in Opcode}
_CHUNK_RECORDS = {Opcode.CHANNEL: Channel, Opcode.SCHEMA: Schema}


def _breakup_chunk(raw: RawCapture, chunk: Chunk, offset: int) -> list:
    """The chunk's records (mcap's ``breakup_chunk``, which skips unknown record types silently
    and trusts each record's length): unknown types are counted, a length past the chunk's end
    is corruption."""
    if chunk.uncompressed_crc == 0:
        raw.chunks_without_crc += 1
    stream, stream_length = get_chunk_data_stream(chunk, validate_crc=True)
    records: list = []
    while stream.count < stream_length:
        opcode = stream.read1()
        length = stream.read8()
        if length > stream_length - stream.count:
            raise ValueError(f"record length {length} past the chunk's end")
        if opcode == Opcode.MESSAGE:
            records.append(Message.read(stream, length))
        elif opcode in _CHUNK_RECORDS:
            records.append(_CHUNK_RECORDS[opcode].read(stream))
        else:
            raw.unknown_records[f"0x{opcode:02x}"] += 1
            raw.note(f"chunk at byte {offset}: record of unknown type 0x{opcode:02x} skipped")
            stream.read(length)
    return records


def _chunk_key(chunk: Chunk | ChunkIndex) -> tuple[int, int, int]:
    """What a chunk and its index entry share, other than the offset (which shifts when an
    earlier chunk is lost): its time span and uncompressed size."""
    return chunk.message_start_time, chunk.message_end_time, chunk.uncompressed_size


def _unknown_top_level(raw: RawCapture, data: bytes, offset: int, end: int) -> None:
    """Records of unknown type between ``offset`` and ``end`` (the StreamReader skips them
    without a word): counted and named by where they start."""
    while offset + 9 <= end:
        opcode, length = struct.unpack_from("<BQ", data, offset)
        if opcode in _KNOWN_OPCODES:
            return
        raw.unknown_records[f"0x{opcode:02x}"] += 1
        raw.note(f"record of unknown type 0x{opcode:02x} at byte {offset} skipped")
        offset += 9 + length


def _add_record(raw: RawCapture, record: object) -> None:
    if isinstance(record, Message):
        raw.messages.append(record)
    elif isinstance(record, Schema):
        raw.schemas.setdefault(record.id, record)
    elif isinstance(record, Channel):
        raw.channels.setdefault(record.id, record)
    elif isinstance(record, Metadata):
        raw.metadata.append(record)
    elif isinstance(record, Header):
        raw.header = raw.header or record
    elif isinstance(record, Statistics):
        raw.statistics = raw.statistics or record
    elif isinstance(record, ChunkIndex):
        raw.chunk_indexes.append(record)
    elif isinstance(record, DataEnd):
        raw.data_end = raw.data_end or record


def scan_capture(path: Path) -> RawCapture:
    """Read every record front to back (see the module docstring); raises only
    :class:`CaptureError` for a file that is unreadable, empty or not MCAP."""
    path = Path(path)
    data = _open_bytes(path)
    raw = RawCapture()
    stream = io.BytesIO(data)
    validate = True
    last_chunk_bad = False
    while True:
        reader = StreamReader(
            stream,
            skip_magic=not validate,  # a resumed reader starts mid-file
            emit_chunks=True,
            validate_crcs=validate,
            record_size_limit=len(data),
        )
        records = reader.records
        offset = stream.tell() + (len(MCAP_MAGIC) if validate else 0)  # magic checked above
        try:
            for record in records:
                _unknown_top_level(raw, data, offset, stream.tell())  # one opcode looked at
                if isinstance(record, Chunk):
                    last_chunk_bad = not _unpack_chunk(raw, record, offset)
                    raw.chunks_read[offset] = _chunk_key(record)
                elif isinstance(record, MessageIndex):
                    if last_chunk_bad:
                        raw.skipped["chunk_corrupt"] += len(record.records)
                        raw.lost_index.setdefault(record.channel_id, []).extend(
                            t for t, _ in record.records
                        )
                else:
                    last_chunk_bad = False
                    if isinstance(record, Footer):
                        raw.footer = record
                        if not _summary_crc_ok(data, record, offset):
                            raw.crc_errors += 1
                            raw.note(f"summary CRC mismatch (footer at byte {offset})")
                    else:
                        _add_record(raw, record)
                offset = stream.tell()
            return raw
        except CRCValidationError as err:
            raw.crc_errors += 1
            if not isinstance(err.record, DataEnd):  # not raised by mcap 1.6 with emit_chunks
                raw.truncated, raw.truncated_at_offset = True, offset
                raw.note(f"reading stopped at byte {offset}: {_describe(err)}")
                return raw
            # The data section's CRC: the damage is already behind us (and, for a corrupt
            # chunk, counted there); read on into the summary without the running CRC.
            raw.note(f"data-section CRC mismatch (DataEnd at byte {offset})")
            validate = False
        except _RECORD_ERRORS as err:
            raw.truncated, raw.truncated_at_offset = True, offset
            if raw.footer is not None:
                raw.note(f"trailing magic missing or damaged at byte {offset}")
            else:
                raw.note(f"reading stopped at byte {offset} of {len(data)}: {_describe(err)}")
            return raw


# --------------------------------------------------------------------------------------------
# Decoding into a Capture
# --------------------------------------------------------------------------------------------


def _meta(path: Path, raw: RawCapture) -> CaptureMeta:
    records = [m for m in raw.metadata if m.name == METADATA_NAME]
    if not records:
        where = f" (file cut at byte {raw.truncated_at_offset})" if raw.truncated else ""
        raise CaptureError(
            f"{path}: not an ops-replay capture: no '{METADATA_NAME}' metadata record{where}"
        )
    if len(records) > 1:
        raw.note(f"{len(records)} '{METADATA_NAME}' metadata records; the first is used")
    md = records[0].metadata
    missing = [k for k in METADATA_KEYS if k not in md]
    if missing:
        raise CaptureError(f"{path}: '{METADATA_NAME}' metadata lacks {', '.join(missing)}")
    try:
        version = int(md["schema_version"])
        seed = int(md["seed"])
        liftoff = int(md["liftoff_utc_ns"])
    except ValueError as err:
        raise CaptureError(f"{path}: '{METADATA_NAME}' metadata: {err}") from err
    if version != CAPTURE_SCHEMA_VERSION:
        raise CaptureError(
            f"{path}: capture schema version {version}; this ops-replay reads "
            f"version {CAPTURE_SCHEMA_VERSION}"
        )
    if md["simulated"] not in ("true", "false"):
        raise CaptureError(f"{path}: '{METADATA_NAME}' metadata: simulated must be true or false")
    return CaptureMeta(
        scenario_name=md["scenario_name"],
        scenario_sha256=md["scenario_sha256"],
        seed=seed,
        liftoff_utc_ns=liftoff,
        simulated=md["simulated"] == "true",
        schema_version=version,
    )


class _Decoder:
    """Per-message validation; ``accept`` returns the decoded values or the reason to skip."""

    def __init__(self, raw: RawCapture, liftoff_utc_ns: int) -> None:
        self.raw = raw
        self.liftoff = liftoff_utc_ns
        self.last: dict[str, tuple[int, set[bytes]]] = {}  # topic → (log_time, payloads there)
        self.late: set[int] = set()  # messages out of their topic's time order (plan_order)
        self.t_from_log_time = 0
        self.channel_kind: dict[int, tuple[str, str, str] | str] = {}
        self.schema_ok: dict[int, bool] = {}

    def kind_of(self, channel_id: int) -> tuple[str, str, str] | str:
        """(kind, name, topic) of a channel, or the reason its messages are skipped."""
        cached = self.channel_kind.get(channel_id)
        if cached is not None:
            return cached
        channel = self.raw.channels.get(channel_id)
        if channel is None:
            result: tuple[str, str, str] | str = "unknown_channel"
        else:
            known = _classify(channel.topic)
            schema = self.raw.schemas.get(channel.schema_id)
            if known is None:
                result = "unknown_topic"
            elif (
                schema is None
                or schema.name != known[2]
                or schema.encoding != PROTOBUF
                or channel.message_encoding != PROTOBUF
                or not self.schema_matches(schema)
            ):
                result = "wrong_schema"
            else:
                result = (known[0], known[1], channel.topic)
        self.channel_kind[channel_id] = result
        return result

    def schema_matches(self, schema: Schema) -> bool:
        """The file's descriptor of the message has every field this reader uses, with the same
        number and type (extra fields are fine: additions within a version)."""
        cached = self.schema_ok.get(schema.id)
        if cached is None:
            cached = self.schema_ok[schema.id] = _descriptor_matches(schema)
        return cached

    def flight_time(self, msg, log_time: int) -> float:
        """``t_s`` from the payload when it agrees with log_time to the ns, else from log_time."""
        t = msg.t_s
        if self.liftoff + round(t * 1e9) == log_time:
            return t
        self.t_from_log_time += 1
        return (log_time - self.liftoff) / 1e9

    def plan_order(self, topics: list[str | None], log_times: list[int]) -> None:
        """Find, per topic, the messages that break its time order: those outside the longest
        run of its messages (in file order) whose log_time never decreases. ``topics[i]`` is
        message i's topic, None for a message already rejected (it takes no part). One message
        with a far-future log_time is thus the only one out of order — not every later message
        of its topic, as a comparison with the last kept one would make it."""
        by_topic: dict[str, list[int]] = {}
        for i, topic in enumerate(topics):
            if topic is not None:
                by_topic.setdefault(topic, []).append(i)
        late: set[int] = set()
        for indices in by_topic.values():
            times = [log_times[i] for i in indices]
            keep = _longest_non_decreasing(times)
            if len(keep) < len(indices):
                kept = set(keep)
                late.update(i for k, i in enumerate(indices) if k not in kept)
        self.late = late

    def order(
        self, index: int, topic: str, log_time: int, data: bytes, many_per_instant: bool
    ) -> str | None:
        """Out-of-order (see :meth:`plan_order`) / duplicate check of message ``index``
        against the last kept message of the topic."""
        if index in self.late:
            return "out_of_order"
        last = self.last.get(topic)
        if last is not None:
            last_time, seen = last
            if log_time < last_time:  # not planned: kept in file order all the same
                return "out_of_order"
            if log_time == last_time:
                if data in seen:
                    return "duplicate"
                if not many_per_instant:
                    return "duplicate_time"
                seen.add(data)
                return None
        self.last[topic] = (log_time, {data})
        return None


def _longest_non_decreasing(values: list[int]) -> list[int]:
    """Positions of a longest non-decreasing subsequence of ``values`` (patience sorting,
    O(n log n)); of the longest ones, the one that ends lowest, so that a late outlier at the
    end is the one left out."""
    tails: list[int] = []  # tails[k]: the lowest last value of a run of length k + 1
    tail_at: list[int] = []  # ... and its position
    before = [-1] * len(values)  # the previous position in the run ending at each position
    for pos, v in enumerate(values):
        k = bisect.bisect_right(tails, v)
        if k == len(tails):
            tails.append(v)
            tail_at.append(pos)
        else:
            tails[k] = v
            tail_at[k] = pos
        before[pos] = tail_at[k - 1] if k > 0 else -1
    out: list[int] = []
    pos = tail_at[-1] if tail_at else -1
    while pos >= 0:
        out.append(pos)
        pos = before[pos]
    out.reverse()
    return out


# The fields read from each schema (the project schemas: all of them).
_USED_FIELDS = {
    **REQUIRED_FIELDS,
    LOCATION_SCHEMA: ("latitude", "longitude", "altitude"),
    LOG_SCHEMA: ("level", "message", "name"),
}


def _descriptor_matches(schema: Schema) -> bool:
    try:
        fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    except (DecodeError, RuntimeError, ValueError):
        return False
    package, _, name = schema.name.rpartition(".")
    expected = MESSAGE_CLASSES[schema.name].DESCRIPTOR.fields_by_name
    for file in fds.file:
        if file.package != package:
            continue
        for message in file.message_type:
            if message.name == name:
                have = {f.name: (f.number, f.type) for f in message.field}
                return all(
                    have.get(f) == (expected[f].number, expected[f].type)
                    for f in _USED_FIELDS[schema.name]
                )
    return False


def _decode(msg_class, required: tuple[str, ...], data: bytes):
    try:
        m = msg_class.FromString(data)
    except (DecodeError, RuntimeError, ValueError):
        return None, "undecodable"
    for name in required:
        if not m.HasField(name):
            return None, "missing_field"
    if required and m.schema_version != CAPTURE_SCHEMA_VERSION:
        return None, "schema_version"
    return m, None


# Physical and time bounds (issue #12): a message outside them is damage, rejected as
# ``out_of_bounds`` — the processing downstream (time grids, matrix inversions, orbit
# elements) assumes them. Flight times within ±T_BOUND_S of lift-off (≈ 116 days).
T_BOUND_S = 1e7
RANGE_BOUNDS_M = (0.0, 1e8)  # slant range: beyond the Moon is not a launch range's radar
SIGMA_RANGE_BOUNDS_M = (1e-3, 1e6)  # 1 mm … 1000 km: every covariance stays invertible
SIGMA_ANGLE_BOUNDS_RAD = (1e-7, math.pi)  # 0.1 µrad … π
RADIUS_BOUNDS_M = (6.0e6, 1e9)  # above the Earth's centre (polar radius 6,357 km), below 1e9
SPEED_MAX_M_S = 1e5


def _state_in_bounds(m) -> bool:
    r = math.hypot(m.x_ecef_m, m.y_ecef_m, m.z_ecef_m)
    v = math.hypot(m.vx_ecef_m_s, m.vy_ecef_m_s, m.vz_ecef_m_s)
    return (
        abs(m.t_s) <= T_BOUND_S
        and RADIUS_BOUNDS_M[0] <= r <= RADIUS_BOUNDS_M[1]
        and v <= SPEED_MAX_M_S
    )


def _radar_in_bounds(m) -> bool:
    lo, hi = SIGMA_ANGLE_BOUNDS_RAD
    return (
        abs(m.t_s) <= T_BOUND_S
        and RANGE_BOUNDS_M[0] < m.range_m <= RANGE_BOUNDS_M[1]
        and abs(m.az_rad) <= 4 * math.pi
        and abs(m.el_rad) <= math.pi / 2 + 1e-9
        and SIGMA_RANGE_BOUNDS_M[0] <= m.sigma_range_m <= SIGMA_RANGE_BOUNDS_M[1]
        and lo <= m.sigma_az_rad <= hi
        and lo <= m.sigma_el_rad <= hi
    )


def _check(m, kind: str, name: str) -> str | None:
    """Value checks per kind: finite floats, enumerations, physical and time bounds, topic
    consistency."""
    if kind == "radar":
        if not all(math.isfinite(getattr(m, f)) for f in _RADAR_FLOATS):
            return "non_finite"
        if (
            m.quality not in QUALITY_VALUES
            or min(m.sigma_range_m, m.sigma_az_rad, m.sigma_el_rad) <= 0
        ):
            return "bad_value"
        if not _radar_in_bounds(m):
            return "out_of_bounds"
        return "topic_mismatch" if m.station != name else None
    if kind == "nav":
        if not (math.isfinite(m.t_s) and all(math.isfinite(getattr(m, f)) for f in _XYZ)):
            return "non_finite"
        if not m.station:
            return "bad_value"
        if not _state_in_bounds(m):
            return "out_of_bounds"
        return "topic_mismatch" if m.chain != name else None
    if kind == "truth":
        if not (math.isfinite(m.t_s) and all(math.isfinite(getattr(m, f)) for f in _XYZ)):
            return "non_finite"
        return None if _state_in_bounds(m) else "out_of_bounds"
    if kind == "status":
        if not math.isfinite(m.t_s):
            return "non_finite"
        if abs(m.t_s) > T_BOUND_S:
            return "out_of_bounds"
        if m.status not in STATUS_VALUES:
            return "bad_value"
        return "topic_mismatch" if m.station != name else None
    if kind == "location":
        if not all(math.isfinite(x) for x in (m.latitude, m.longitude, m.altitude)):
            return "non_finite"
        return None
    if kind == "events":
        return None if m.level in FOXGLOVE_TO_LEVEL else "bad_value"
    return "unknown_topic"  # pragma: no cover


def _assemble(raw: RawCapture, meta: CaptureMeta) -> tuple[Capture, int]:
    dec = _Decoder(raw, meta.liftoff_utc_ns)
    skipped = raw.skipped
    rows: dict[str, list] = {}  # topic → decoded rows, in file order
    status: list[StationStatus] = []
    events: list[LoggedEvent] = []
    kept = 0
    schema_of = {
        "radar": RADAR_SCHEMA,
        "nav": NAV_SCHEMA,
        "location": LOCATION_SCHEMA,
        "status": STATUS_SCHEMA,
        "events": LOG_SCHEMA,
        "truth": TRUTH_SCHEMA,
    }
    classes = {k: MESSAGE_CLASSES[s] for k, s in schema_of.items()}
    required = {k: REQUIRED_FIELDS.get(s, ()) for k, s in schema_of.items()}
    sequences: dict[int, list[tuple[int, int]]] = {}  # channel → (sequence, log_time), all read
    rejected: dict[tuple[int, str], list[int]] = {}  # (channel, reason) → log_times
    # First every message's own checks; then the time order per topic over the messages that
    # passed them; then the order and duplicate checks, and the rows.
    checked: list[tuple] = []  # per message: (kind, topic, decoded, reason)
    for message in raw.messages:
        sequences.setdefault(message.channel_id, []).append((message.sequence, message.log_time))
        kind_name = dec.kind_of(message.channel_id)
        if isinstance(kind_name, str):
            checked.append((None, None, None, kind_name))
            continue
        kind, name, topic = kind_name
        m, reason = _decode(classes[kind], required[kind], message.data)
        if reason is None:
            reason = _check(m, kind, name)
        if reason is None and abs(message.log_time - meta.liftoff_utc_ns) > T_BOUND_S * 1e9:
            reason = "out_of_bounds"
        checked.append((kind, topic, m, reason))
    dec.plan_order(
        [topic if reason is None else None for _, topic, _, reason in checked],
        [message.log_time for message in raw.messages],
    )
    for index, (message, (kind, topic, m, reason)) in enumerate(
        zip(raw.messages, checked, strict=True)
    ):
        if reason is None:
            reason = dec.order(index, topic, message.log_time, message.data, kind == "events")
        if reason is not None:
            skipped[reason] += 1
            rejected.setdefault((message.channel_id, reason), []).append(message.log_time)
            continue
        kept += 1
        lt = message.log_time
        if kind == "radar":
            rows.setdefault(topic, []).append(
                (
                    dec.flight_time(m, lt),
                    m.range_m,
                    m.az_rad,
                    m.el_rad,
                    m.sigma_range_m,
                    m.sigma_az_rad,
                    m.sigma_el_rad,
                    m.quality,
                )
            )
        elif kind in ("nav", "truth"):
            row = (dec.flight_time(m, lt), *(getattr(m, f) for f in _XYZ))
            rows.setdefault(topic, []).append((row, m.station) if kind == "nav" else row)
        elif kind == "status":
            status.append(StationStatus(dec.flight_time(m, lt), m.station, m.status))
        elif kind == "events":
            level = FOXGLOVE_TO_LEVEL[m.level]
            events.append(LoggedEvent((lt - meta.liftoff_utc_ns) / 1e9, m.name, m.message, level))
    if dec.t_from_log_time:
        raw.note(f"{dec.t_from_log_time} messages: t_s disagrees with log_time; log_time used")

    # Streams in channel-id order (the writer's registration order); one stream per topic.
    by_topic: dict[str, tuple[str, str]] = {}
    for cid in sorted(raw.channels):
        kind_name = dec.kind_of(cid)
        if not isinstance(kind_name, str):
            kind, name, topic = kind_name
            by_topic.setdefault(topic, (kind, name))
    radars, nav, truth = [], [], None
    for topic, (kind, name) in by_topic.items():
        got = rows.get(topic, [])
        if kind == "radar":
            a = np.array(got, float).reshape(-1, 8)
            radars.append(
                RadarStream(
                    station=name,
                    t_s=a[:, 0].copy(),
                    range_m=a[:, 1].copy(),
                    az_rad=a[:, 2].copy(),
                    el_rad=a[:, 3].copy(),
                    sigma_range_m=a[:, 4].copy(),
                    sigma_az_rad=a[:, 5].copy(),
                    sigma_el_rad=a[:, 6].copy(),
                    quality=np.array([r[7] for r in got], np.int8),
                )
            )
        elif kind == "nav":
            a = np.array([r for r, _ in got], float).reshape(-1, 7)
            nav.append(
                NavStream(
                    chain=name,
                    t_s=a[:, 0].copy(),
                    r_ecef_m=a[:, 1:4].copy(),
                    v_ecef_m_s=a[:, 4:7].copy(),
                    station=np.array([s for _, s in got], dtype=str),
                )
            )
        elif kind == "truth":
            a = np.array(got, float).reshape(-1, 7)
            truth = TruthStream(a[:, 0].copy(), a[:, 1:4].copy(), a[:, 4:7].copy())
    capture = Capture(meta, radars, nav, status, events, truth)
    raw.sequences, raw.rejected = sequences, rejected
    return capture, kept


# --------------------------------------------------------------------------------------------
# Accounting for every message (issue #12)
# --------------------------------------------------------------------------------------------

# Skips that are not a loss: an exact copy of a kept message, and foreign data (a topic or a
# schema this reader does not know — another system's channel in the same file).
_NOT_LOST = {"duplicate", "unknown_topic", "wrong_schema"}


def _topic(raw: RawCapture, cid: int) -> str:
    channel = raw.channels.get(cid)
    return channel.topic if channel is not None else f"channel {cid}"


def _runs(missing: list[int]) -> list[tuple[int, int]]:
    runs: list[tuple[int, int]] = []
    for q in missing:
        if runs and runs[-1][1] == q - 1:
            runs[-1] = (runs[-1][0], q)
        else:
            runs.append((q, q))
    return runs


def _sequence_losses(
    raw: RawCapture, cid: int, seen: dict[int, int], expected: int | None, liftoff: int
) -> tuple[int, float | None, float | None]:
    """(count, t_first_s, t_last_s) of the sequence numbers 0 … expected−1 (or … the highest
    seen) that were not read; times interpolated at the channel's rate around each gap."""
    top = expected if expected is not None else max(seen) + 1
    have = sorted(q for q in seen if q < top)
    missing_count = top - len(have)
    if missing_count <= 0:
        return 0, None, None
    exact = raw.lost_index.get(cid)
    if exact and len(exact) == missing_count:  # the lost chunk's message index: exact times
        return missing_count, (min(exact) - liftoff) / 1e9, (max(exact) - liftoff) / 1e9
    if len(have) < 2:
        return missing_count, None, None
    times_ns = np.array([seen[q] for q in have], float)
    seqs = np.array(have, float)
    dt = float(np.median(np.diff(times_ns) / np.diff(seqs))) if len(have) > 1 else 0.0
    have_set = set(have)
    missing = [q for q in range(top) if q not in have_set] if top <= 1 << 22 else []
    if not missing:  # an absurd count: no times
        return missing_count, None, None
    firsts, lasts = [], []
    for a, b in _runs(missing):
        k = int(np.searchsorted(seqs, a))  # the first seen after the run
        if 0 < k < len(seqs):
            p, s_ = k - 1, k
            step = (times_ns[s_] - times_ns[p]) / (seqs[s_] - seqs[p])
            firsts.append(times_ns[p] + step * (a - seqs[p]))
            lasts.append(times_ns[p] + step * (b - seqs[p]))
        elif k == 0:
            firsts.append(times_ns[0] - dt * (seqs[0] - a))
            lasts.append(times_ns[0] - dt * (seqs[0] - b))
        else:
            firsts.append(times_ns[-1] + dt * (a - seqs[-1]))
            lasts.append(times_ns[-1] + dt * (b - seqs[-1]))
    return missing_count, float(min(firsts) - liftoff) / 1e9, float(max(lasts) - liftoff) / 1e9


def _account(raw: RawCapture, liftoff: int) -> tuple[list[Lost], list[str], int]:
    """Every message accounted for: (lost by channel and reason, what could not be verified,
    chunk-index mismatches)."""
    lost: list[Lost] = []
    unverified: list[str] = []
    stats = raw.statistics
    counts = dict(stats.channel_message_counts) if stats is not None else {}
    cids = sorted(set(raw.channels) | set(counts) | set(raw.sequences))
    unnumbered = []
    for cid in cids:
        read = raw.sequences.get(cid, [])
        seen: dict[int, int] = {}
        for q, lt in read:
            seen.setdefault(q, lt)
        numbered = len(seen) > 1 or (len(read) == 1 and read[0][0] > 0)
        expected = counts.get(cid)
        if numbered or (not read and expected):
            n, t0, t1 = (
                _sequence_losses(raw, cid, seen, expected, liftoff)
                if seen
                else (
                    expected or 0,
                    *_index_span(raw, cid, liftoff),
                )
            )
            if n:
                lost.append(Lost(_topic(raw, cid), "not_read", n, t0, t1))
            if expected is not None and seen and max(seen) >= expected:
                raw.note(
                    f"{_topic(raw, cid)}: sequence {max(seen)} read, the Statistics count is "
                    f"{expected}"
                )
                unverified.append(f"{_topic(raw, cid)}: sequence numbers beyond its count")
        elif len(read) > 1:
            if expected is not None and expected > len(read):
                t0, t1 = _index_span(raw, cid, liftoff)
                lost.append(Lost(_topic(raw, cid), "not_read", expected - len(read), t0, t1))
            unnumbered.append(_topic(raw, cid))
    if unnumbered:
        head = ", ".join(unnumbered[:5]) + (
            f" and {len(unnumbered) - 5} more" if len(unnumbered) > 5 else ""
        )
        unverified.append(f"no sequence numbers (gaps not detectable) on {head}")
    for (cid, reason), times in sorted(raw.rejected.items()):
        if reason in _NOT_LOST:
            continue
        lost.append(
            Lost(
                _topic(raw, cid),
                reason,
                len(times),
                (min(times) - liftoff) / 1e9,
                (max(times) - liftoff) / 1e9,
            )
        )
    if stats is None:
        unverified.append("no Statistics record: per-channel message counts not checked")
    if not raw.chunk_indexes and raw.chunks_read:
        unverified.append("no chunk index: the chunks read not checked against it")
    if raw.data_end is not None and raw.data_end.data_section_crc == 0:
        unverified.append("data-section CRC absent (DataEnd CRC is 0)")
    if raw.footer is not None and raw.footer.summary_crc == 0:
        unverified.append("summary CRC absent (Footer CRC is 0)")
    if raw.chunks_without_crc:
        unverified.append(f"{raw.chunks_without_crc} chunks without a CRC")
    mismatches = 0
    indexed = Counter(_chunk_key(ci) for ci in raw.chunk_indexes)
    read = Counter(raw.chunks_read.values())
    for ci in raw.chunk_indexes:
        key = _chunk_key(ci)
        if read[key] > 0:
            read[key] -= 1
        else:
            mismatches += 1
            raw.note(
                f"chunk at byte {ci.chunk_start_offset} in the chunk index "
                f"({(ci.message_start_time - liftoff) / 1e9:.1f}–"
                f"{(ci.message_end_time - liftoff) / 1e9:.1f} s) was not read"
            )
    if raw.chunk_indexes:
        for offset, key in sorted(raw.chunks_read.items()):
            if indexed[key] > 0:
                indexed[key] -= 1
            else:
                mismatches += 1
                raw.note(f"chunk at byte {offset} is not in the chunk index")
    return lost, unverified, mismatches


def _index_span(raw: RawCapture, cid: int, liftoff: int) -> tuple[float | None, float | None]:
    times = raw.lost_index.get(cid)
    if times:
        return (min(times) - liftoff) / 1e9, (max(times) - liftoff) / 1e9
    return None, None


def read_capture(path: Path) -> Capture:
    """Read a capture front to back; its ``damage`` says what was lost or skipped.

    Raises :class:`~ops_replay.errors.CaptureError` (one line naming the file) only for a file
    that cannot be read, is empty, is not MCAP, or has no usable ``ops_replay`` metadata record;
    a damaged but readable capture is returned with ``damage.damaged`` True.
    """
    path = Path(path)
    raw = scan_capture(path)
    meta = _meta(path, raw)
    capture, kept = _assemble(raw, meta)
    lost, unverified, mismatches = _account(raw, meta.liftoff_utc_ns)
    damage = Damage(
        truncated=raw.truncated,
        truncated_at_offset=raw.truncated_at_offset,
        summary_missing=raw.footer is None,
        crc_errors=raw.crc_errors,
        messages_recovered=kept,
        skipped=dict(sorted(raw.skipped.items())),
        notes=list(raw.notes),
        lost=lost,
        unverified=unverified,
        unknown_records=sum(raw.unknown_records.values()),
        chunk_index_mismatches=mismatches,
    )
    return Capture(
        capture.meta,
        capture.radars,
        capture.nav,
        capture.status,
        capture.events,
        capture.truth,
        damage,
    )


# --------------------------------------------------------------------------------------------
# Re-writing with another layout
# --------------------------------------------------------------------------------------------

_INDEX_TYPES = {"all": IndexType.ALL, "chunk": IndexType.CHUNK, "none": IndexType.NONE}


def rewrite_capture(
    src: Path,
    dst: Path,
    *,
    chunk_size: int = 1024 * 1024,
    compression: str = "lz4",
    index_types: str = "chunk",
    use_chunking: bool = True,
    use_statistics: bool = False,
    use_summary_offsets: bool = False,
    enable_data_crcs: bool = False,
) -> Path:
    """Copy every recovered message of ``src`` (bytes, times and sequence unchanged, file
    order kept) and its metadata records into ``dst`` with another layout, using the plain
    ``mcap`` Writer: other chunk size and compression (``zstd``/``lz4``/``none``), other
    indexes (``all``/``chunk``/``none``), optionally unchunked. The defaults differ from
    :func:`~ops_replay.sinks.mcap_capture.write_capture` on every layout option. Schemas and
    channels are registered in the source's id order. Raises :class:`CaptureError` as
    :func:`read_capture` does, :class:`OutputError` when ``dst`` cannot be written."""
    src, dst = Path(src), Path(dst)
    raw = scan_capture(src)
    if index_types not in _INDEX_TYPES:
        raise ValueError(f"index_types must be one of {sorted(_INDEX_TYPES)}")
    try:
        with atomic_file(dst) as stream:  # renamed into place when complete
            writer = Writer(
                stream,
                chunk_size=int(chunk_size),
                compression=compression_type(compression),
                index_types=_INDEX_TYPES[index_types],
                use_chunking=use_chunking,
                use_statistics=use_statistics,
                use_summary_offsets=use_summary_offsets,
                enable_crcs=True,
                enable_data_crcs=enable_data_crcs,
            )
            library = raw.header.library if raw.header else ""
            writer.start(profile="", library=f"rewrite of [{library}] by mcap-python")
            for md in raw.metadata:
                writer.add_metadata(md.name, dict(md.metadata))
            schema_ids = {
                sid: writer.register_schema(s.name, s.encoding, s.data)
                for sid, s in sorted(raw.schemas.items())
            }
            channel_ids = {
                cid: writer.register_channel(
                    c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), dict(c.metadata)
                )
                for cid, c in sorted(raw.channels.items())
            }
            for m in raw.messages:
                if m.channel_id in channel_ids:
                    writer.add_message(
                        channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence
                    )
            writer.finish()
    except OSError as err:
        raise OutputError(f"{dst}: cannot write the capture: {err.strerror or err}") from err
    return dst

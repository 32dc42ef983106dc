"""Write a :class:`~ops_replay.products.capture.Capture` as an MCAP file (issue #5 §1).

Layout
------
One MCAP file, zstd-compressed chunks of ≈ ``chunk_size`` bytes (64 KiB by default, so that a
writer killed mid-run loses at most one chunk), chunk CRCs *and* the data-section CRC on, every
index and the summary written at ``finish()``. The ``ops_replay`` metadata record is written
right after the header, outside any chunk, so that even a file cut after its first bytes still
names its scenario. Messages are merge-sorted by ``log_time`` across topics (ties: the topic
order below, then the order within the stream), so the file reads in flight-time order.

Topics (``{STATION}`` a station id such as ``SHAR``, ``{chain}`` a navigation chain such as
``ins``)::

    /radar/{STATION}/measurement   ops_replay.v1.RadarMeasurement   10 Hz R/Az/El, σ, quality
    /telemetry/{chain}/state       ops_replay.v1.NavState           2 Hz ECEF r, v; receiving stn
    /telemetry/{chain}/location    foxglove.LocationFix             the same position, WGS-84
    /station/{STATION}/status      ops_replay.v1.StationStatus      AOS / LOS
    /events                        foxglove.Log                     mission events
    /sim/truth                     ops_replay.v1.TruthState         10 Hz ECEF truth; channel
                                                                    metadata simulation_only=true

Encoding: protobuf throughout (``message_encoding = schema_encoding = "protobuf"``, the schema
data a serialised ``FileDescriptorSet``). The Foxglove schemas must be protobuf for Rerun's MCAP
importer and Foxglove to display them unaided (DEPENDENCY_FACTS.md); the project schemas use
protobuf too, for one encoding in the file, exact float64 (``double`` is the IEEE value, where
JSON needs a decimal round trip and has no NaN/inf), ≈4× smaller messages and ≈3× faster
encoding and decoding than ``json`` in this venv (20k radar messages: 0.04 s vs 0.13 s to
encode, 0.04 s vs 0.12 s to decode). The project descriptors are built programmatically
(``descriptor_pb2``), no ``protoc`` step. They are proto2 so that every field has *presence*:
the reader can tell a missing field from a zero and skip such a message instead of replaying a
0 m range.

Versioning: the schema version is in the protobuf package (``ops_replay.v1``), so the MCAP
schema name — which protobuf decoders require to be the message's full name — is e.g.
``ops_replay.v1.RadarMeasurement``; every project message also carries ``schema_version = 1``
and so does the metadata record. An incompatible change makes ``ops_replay.v2``.

Time: ``log_time = publish_time = meta.liftoff_utc_ns + round(t_s·1e9)`` (UTC ns) is
authoritative; the project messages also carry ``t_s`` as the exact float64 so that a round
trip is bit-identical (the reader uses it only when it agrees with ``log_time`` to the ns).
Events (``foxglove.Log``) carry no ``t_s``: their flight time is ``log_time`` to 1 ns.

The output is deterministic: the same capture gives the same bytes (no wall clock anywhere;
zstd is deterministic for a given library version).
"""

from __future__ import annotations

import re
from pathlib import Path

import mcap
import numpy as np
from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix
from foxglove_schemas_protobuf.Log_pb2 import Log
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.writer import CompressionType, IndexType, Writer
from mcap_protobuf.schema import build_file_descriptor_set

from .. import __version__
from ..core.frames import ecef_to_geodetic
from ..errors import OutputError
from ..products.capture import Capture
from .atomic import atomic_file

__all__ = [
    "CAPTURE_SCHEMA_VERSION",
    "EVENTS_TOPIC",
    "LEVEL_TO_FOXGLOVE",
    "METADATA_NAME",
    "NAV_SCHEMA",
    "RADAR_SCHEMA",
    "STATUS_SCHEMA",
    "TRUTH_SCHEMA",
    "TRUTH_TOPIC",
    "write_capture",
]

CAPTURE_SCHEMA_VERSION = 1
PACKAGE = f"ops_replay.v{CAPTURE_SCHEMA_VERSION}"
RADAR_SCHEMA = f"{PACKAGE}.RadarMeasurement"
NAV_SCHEMA = f"{PACKAGE}.NavState"
STATUS_SCHEMA = f"{PACKAGE}.StationStatus"
TRUTH_SCHEMA = f"{PACKAGE}.TruthState"
LOCATION_SCHEMA = "foxglove.LocationFix"
LOG_SCHEMA = "foxglove.Log"
PROTOBUF = "protobuf"  # both the schema encoding and the message encoding

METADATA_NAME = "ops_replay"
METADATA_KEYS = (
    "scenario_name",
    "scenario_sha256",
    "seed",
    "liftoff_utc_ns",
    "simulated",
    "schema_version",
)

EVENTS_TOPIC = "/events"
TRUTH_TOPIC = "/sim/truth"
TRUTH_CHANNEL_METADATA = {"simulation_only": "true"}
NAME_PATTERN = re.compile(r"^[A-Za-z0-9_.-]+$")  # one topic segment: a station id or chain name

STATUS_VALUES = ("AOS", "LOS")
QUALITY_VALUES = (0, 1, 2)  # good, degraded, invalid (a dropout flag)

# Rerun TextLog levels (what the project logs) ↔ foxglove.Log.Level. Reading maps back to the
# left-hand canonical names, so "WARNING" reads back as "WARN" and "FATAL" as "CRITICAL".
LEVEL_TO_FOXGLOVE = {
    "DEBUG": Log.DEBUG,
    "INFO": Log.INFO,
    "WARN": Log.WARNING,
    "WARNING": Log.WARNING,
    "ERROR": Log.ERROR,
    "CRITICAL": Log.FATAL,
    "FATAL": Log.FATAL,
}
FOXGLOVE_TO_LEVEL = {
    Log.DEBUG: "DEBUG",
    Log.INFO: "INFO",
    Log.WARNING: "WARN",
    Log.ERROR: "ERROR",
    Log.FATAL: "CRITICAL",
}

_F = descriptor_pb2.FieldDescriptorProto
_D, _U, _S = _F.TYPE_DOUBLE, _F.TYPE_UINT32, _F.TYPE_STRING
_XYZ_R = (("x_ecef_m", _D), ("y_ecef_m", _D), ("z_ecef_m", _D))
_XYZ_V = (("vx_ecef_m_s", _D), ("vy_ecef_m_s", _D), ("vz_ecef_m_s", _D))

# Field lists in field-number order (1, 2, …). Never renumber: add fields at the end, or make v2.
PROJECT_MESSAGES: dict[str, tuple[tuple[str, int], ...]] = {
    "RadarMeasurement": (
        ("schema_version", _U),
        ("t_s", _D),  # flight time, s since lift-off (log_time is authoritative)
        ("station", _S),
        ("range_m", _D),
        ("az_rad", _D),  # [0, 2π), from north through east
        ("el_rad", _D),
        ("sigma_range_m", _D),  # the 1σ the radar reports with this sample
        ("sigma_az_rad", _D),
        ("sigma_el_rad", _D),
        ("quality", _U),  # 0 good, 1 degraded, 2 invalid
    ),
    "NavState": (
        ("schema_version", _U),
        ("t_s", _D),
        ("chain", _S),  # "ins" | "gains"
        ("station", _S),  # the telemetry station this frame came through
        *_XYZ_R,
        *_XYZ_V,  # ECEF, relative to the rotating Earth
    ),
    "StationStatus": (
        ("schema_version", _U),
        ("t_s", _D),
        ("station", _S),
        ("status", _S),  # "AOS" | "LOS"
    ),
    "TruthState": (
        ("schema_version", _U),
        ("t_s", _D),
        *_XYZ_R,
        *_XYZ_V,
    ),
}
PROTO_FILE_NAME = f"ops_replay/v{CAPTURE_SCHEMA_VERSION}/capture.proto"


def _project_file_descriptor() -> descriptor_pb2.FileDescriptorProto:
    fdp = descriptor_pb2.FileDescriptorProto(name=PROTO_FILE_NAME, package=PACKAGE, syntax="proto2")
    for message_name, fields in PROJECT_MESSAGES.items():
        msg = fdp.message_type.add(name=message_name)
        for number, (field_name, field_type) in enumerate(fields, start=1):
            msg.field.add(name=field_name, number=number, type=field_type, label=_F.LABEL_OPTIONAL)
    return fdp


_FILE_DESCRIPTOR = _project_file_descriptor()
_POOL = descriptor_pool.DescriptorPool()
_POOL.Add(_FILE_DESCRIPTOR)
# The generated classes, by full name; the reader decodes with these (the name pins the version).
MESSAGE_CLASSES = {
    f"{PACKAGE}.{name}": message_factory.GetMessageClass(
        _POOL.FindMessageTypeByName(f"{PACKAGE}.{name}")
    )
    for name in PROJECT_MESSAGES
}
MESSAGE_CLASSES[LOCATION_SCHEMA] = LocationFix
MESSAGE_CLASSES[LOG_SCHEMA] = Log
# Fields a message must carry to be used (proto2 presence), by schema name.
REQUIRED_FIELDS = {f"{PACKAGE}.{n}": tuple(f for f, _ in fs) for n, fs in PROJECT_MESSAGES.items()}


def schema_data(schema_name: str) -> bytes:
    """The MCAP schema data of a schema: its serialised ``FileDescriptorSet`` (deterministic)."""
    if schema_name in (LOCATION_SCHEMA, LOG_SCHEMA):
        fds = build_file_descriptor_set(MESSAGE_CLASSES[schema_name])
    else:
        fds = descriptor_pb2.FileDescriptorSet(file=[_FILE_DESCRIPTOR])
    return fds.SerializeToString(deterministic=True)


def radar_topic(station: str) -> str:
    return f"/radar/{station}/measurement"


def nav_state_topic(chain: str) -> str:
    return f"/telemetry/{chain}/state"


def nav_location_topic(chain: str) -> str:
    return f"/telemetry/{chain}/location"


def status_topic(station: str) -> str:
    return f"/station/{station}/status"


_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def compression_type(name: str) -> CompressionType:
    try:
        return _COMPRESSION[name]
    except KeyError:
        raise ValueError(
            f"compression must be one of {sorted(_COMPRESSION)}, not {name!r}"
        ) from None


def log_times_ns(liftoff_utc_ns: int, t_s: np.ndarray) -> np.ndarray:
    """``liftoff_utc_ns + round(t_s·1e9)`` as int64 (round half to even, like ``np.rint``)."""
    return np.int64(liftoff_utc_ns) + np.rint(np.asarray(t_s, float) * 1e9).astype(np.int64)


def _timestamp(log_time_ns: int) -> Timestamp:
    seconds, nanos = divmod(int(log_time_ns), 1_000_000_000)
    return Timestamp(seconds=seconds, nanos=nanos)


class _Topic:
    """One channel's messages before the merge: log times and serialised payloads."""

    def __init__(self, topic: str, schema: str, metadata: dict[str, str] | None = None) -> None:
        self.topic = topic
        self.schema = schema
        self.metadata = metadata or {}
        self.log_time: np.ndarray = np.zeros(0, np.int64)
        self.payloads: list[bytes] = []


def _check_name(kind: str, name: str) -> None:
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise ValueError(f"{kind} name {name!r} cannot be a topic segment ({NAME_PATTERN.pattern})")


def _check_finite(what: str, *arrays: np.ndarray) -> None:
    for a in arrays:
        bad = ~np.isfinite(np.asarray(a, float))
        if bad.any():
            index = np.argwhere(bad)[0].tolist()
            raise ValueError(f"{what}: non-finite value at index {index}")


def _check_increasing(what: str, log_time: np.ndarray) -> None:
    if log_time.size and (np.diff(log_time) <= 0).any():
        i = int(np.argmax(np.diff(log_time) <= 0))
        raise ValueError(
            f"{what}: log_time not strictly increasing at sample {i + 1} (a reader would skip it "
            "as out-of-order or duplicate)"
        )
    if log_time.size and log_time[0] < 0:
        raise ValueError(f"{what}: instant before the Unix epoch")


def _vector_rows(*arrays: np.ndarray) -> list[list[float]]:
    return np.column_stack([np.asarray(a, float) for a in arrays]).tolist()


def _radar_topics(capture: Capture) -> list[_Topic]:
    cls = MESSAGE_CLASSES[RADAR_SCHEMA]
    out = []
    for rs in capture.radars:
        _check_name("station", rs.station)
        what = f"radar {rs.station}"
        cols = (rs.t_s, rs.range_m, rs.az_rad, rs.el_rad)
        sig = (rs.sigma_range_m, rs.sigma_az_rad, rs.sigma_el_rad)
        n = len(rs.t_s)
        if any(len(a) != n for a in (*cols, *sig, rs.quality)):
            raise ValueError(f"{what}: arrays of different lengths")
        _check_finite(what, *cols, *sig)
        if any((np.asarray(a, float) <= 0).any() for a in sig):
            raise ValueError(f"{what}: a σ ≤ 0")
        quality = np.asarray(rs.quality)
        if not np.isin(quality, QUALITY_VALUES).all():
            raise ValueError(f"{what}: quality must be one of {QUALITY_VALUES}")
        topic = _Topic(radar_topic(rs.station), RADAR_SCHEMA)
        topic.log_time = log_times_ns(capture.meta.liftoff_utc_ns, rs.t_s)
        _check_increasing(what, topic.log_time)
        station = rs.station
        topic.payloads = [
            cls(
                schema_version=CAPTURE_SCHEMA_VERSION,
                t_s=t,
                station=station,
                range_m=r,
                az_rad=az,
                el_rad=el,
                sigma_range_m=sr,
                sigma_az_rad=sa,
                sigma_el_rad=se,
                quality=int(q),
            ).SerializeToString()
            for (t, r, az, el, sr, sa, se), q in zip(
                _vector_rows(*cols, *sig), quality.tolist(), strict=True
            )
        ]
        out.append(topic)
    return out


def _nav_topics(capture: Capture) -> list[_Topic]:
    state_cls = MESSAGE_CLASSES[NAV_SCHEMA]
    out = []
    for nav in capture.nav:
        _check_name("chain", nav.chain)
        what = f"navigation chain {nav.chain}"
        r = np.asarray(nav.r_ecef_m, float).reshape(-1, 3)
        v = np.asarray(nav.v_ecef_m_s, float).reshape(-1, 3)
        n = len(nav.t_s)
        stations = [str(s) for s in np.asarray(nav.station).tolist()]
        if len(r) != n or len(v) != n or len(stations) != n:
            raise ValueError(f"{what}: arrays of different lengths")
        if any(not s for s in stations):
            raise ValueError(f"{what}: a frame without a receiving station")
        _check_finite(what, nav.t_s, r, v)
        log_time = log_times_ns(capture.meta.liftoff_utc_ns, nav.t_s)
        _check_increasing(what, log_time)
        rows = _vector_rows(nav.t_s, r, v)
        state = _Topic(nav_state_topic(nav.chain), NAV_SCHEMA)
        state.log_time = log_time
        state.payloads = [
            state_cls(
                schema_version=CAPTURE_SCHEMA_VERSION,
                t_s=t,
                chain=nav.chain,
                station=stn,
                x_ecef_m=x,
                y_ecef_m=y,
                z_ecef_m=z,
                vx_ecef_m_s=vx,
                vy_ecef_m_s=vy,
                vz_ecef_m_s=vz,
            ).SerializeToString()
            for (t, x, y, z, vx, vy, vz), stn in zip(rows, stations, strict=True)
        ]
        lat, lon, h = ecef_to_geodetic(r)
        location = _Topic(nav_location_topic(nav.chain), LOCATION_SCHEMA)
        location.log_time = log_time
        no_covariance = [0.0] * 9  # with type UNKNOWN, as ROS NavSatFix does
        location.payloads = [
            LocationFix(
                timestamp=_timestamp(lt),
                frame_id=nav.chain,
                latitude=la,
                longitude=lo,
                altitude=alt,
                position_covariance=no_covariance,
                position_covariance_type=LocationFix.UNKNOWN,
            ).SerializeToString()
            for lt, (la, lo, alt) in zip(
                log_time.tolist(), _vector_rows(np.degrees(lat), np.degrees(lon), h), strict=True
            )
        ]
        out += [state, location]
    return out


def _status_topics(capture: Capture) -> list[_Topic]:
    """One topic per station, in the order stations first appear; each stably time-sorted."""
    cls = MESSAGE_CLASSES[STATUS_SCHEMA]
    items = list(capture.status)
    for s in items:
        _check_name("station", s.station)
        if s.status not in STATUS_VALUES:
            raise ValueError(f"station {s.station}: status {s.status!r} not in {STATUS_VALUES}")
    t = np.array([s.t_s for s in items], float)
    _check_finite("station status", t)
    log_time = log_times_ns(capture.meta.liftoff_utc_ns, t)
    topics: dict[str, _Topic] = {}
    for i in np.argsort(log_time, kind="stable").tolist():
        s = items[i]
        topic = topics.setdefault(s.station, _Topic(status_topic(s.station), STATUS_SCHEMA))
        topic.payloads.append(
            cls(
                schema_version=CAPTURE_SCHEMA_VERSION, t_s=s.t_s, station=s.station, status=s.status
            ).SerializeToString()
        )
        topic.log_time = np.append(topic.log_time, log_time[i])
    for station, topic in topics.items():
        _check_increasing(f"station {station} status", topic.log_time)
    # Registration order: first appearance in the capture's list (not in time order).
    first = list(dict.fromkeys(s.station for s in items))
    return [topics[name] for name in first]


def _event_topic(capture: Capture) -> _Topic:
    events = list(capture.events)
    for e in events:
        if e.level not in LEVEL_TO_FOXGLOVE:
            raise ValueError(
                f"event {e.code}: level {e.level!r} not in {sorted(LEVEL_TO_FOXGLOVE)}"
            )
    t = np.array([e.t_s for e in events], float)
    _check_finite("events", t)
    log_time = log_times_ns(capture.meta.liftoff_utc_ns, t)
    order = np.argsort(log_time, kind="stable")
    topic = _Topic(EVENTS_TOPIC, LOG_SCHEMA)
    topic.log_time = log_time[order]
    if topic.log_time.size and topic.log_time[0] < 0:
        raise ValueError("events: instant before the Unix epoch")
    topic.payloads = [
        Log(
            timestamp=_timestamp(log_time[i]),
            level=LEVEL_TO_FOXGLOVE[events[i].level],
            message=events[i].text,
            name=events[i].code,
        ).SerializeToString()
        for i in order.tolist()
    ]
    return topic


def _truth_topic(capture: Capture) -> list[_Topic]:
    truth = capture.truth
    if truth is None:
        return []
    cls = MESSAGE_CLASSES[TRUTH_SCHEMA]
    r = np.asarray(truth.r_ecef_m, float).reshape(-1, 3)
    v = np.asarray(truth.v_ecef_m_s, float).reshape(-1, 3)
    if len(r) != len(truth.t_s) or len(v) != len(truth.t_s):
        raise ValueError("truth: arrays of different lengths")
    _check_finite("truth", truth.t_s, r, v)
    topic = _Topic(TRUTH_TOPIC, TRUTH_SCHEMA, TRUTH_CHANNEL_METADATA)
    topic.log_time = log_times_ns(capture.meta.liftoff_utc_ns, truth.t_s)
    _check_increasing("truth", topic.log_time)
    topic.payloads = [
        cls(
            schema_version=CAPTURE_SCHEMA_VERSION,
            t_s=t,
            x_ecef_m=x,
            y_ecef_m=y,
            z_ecef_m=z,
            vx_ecef_m_s=vx,
            vy_ecef_m_s=vy,
            vz_ecef_m_s=vz,
        ).SerializeToString()
        for t, x, y, z, vx, vy, vz in _vector_rows(truth.t_s, r, v)
    ]
    return [topic]


def capture_metadata(capture: Capture) -> dict[str, str]:
    """The ``ops_replay`` metadata record: every value a string (MCAP metadata is str → str)."""
    m = capture.meta
    if int(m.liftoff_utc_ns) < 0:
        raise ValueError("liftoff_utc_ns before the Unix epoch")
    return {
        "scenario_name": str(m.scenario_name),
        "scenario_sha256": str(m.scenario_sha256),
        "seed": str(int(m.seed)),
        "liftoff_utc_ns": str(int(m.liftoff_utc_ns)),
        "simulated": "true" if m.simulated else "false",
        "schema_version": str(int(m.schema_version)),
    }


def capture_topics(capture: Capture) -> list[_Topic]:
    """Every channel of the capture, in registration order (also the merge's tie-break)."""
    topics = [
        *_truth_topic(capture),
        *_radar_topics(capture),
        *_nav_topics(capture),
        *_status_topics(capture),
        _event_topic(capture),
    ]
    names = [t.topic for t in topics]
    if len(set(names)) != len(names):
        duplicated = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"two streams map to the same topic: {duplicated}")
    return topics


def merge_order(topics: list[_Topic]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(topic index, index within topic, log_time) of every message in file order: sorted by
    log_time, ties broken by registration order then stream order (a stable merge sort)."""
    which = np.concatenate([np.full(len(t.payloads), k, np.int64) for k, t in enumerate(topics)])
    within = np.concatenate([np.arange(len(t.payloads), dtype=np.int64) for t in topics])
    log_time = np.concatenate([t.log_time.astype(np.int64) for t in topics])
    order = np.argsort(log_time, kind="stable")  # the concatenation is in tie-break order
    return which[order], within[order], log_time[order]


def write_capture(
    capture: Capture,
    path: Path,
    *,
    chunk_size: int = 64 * 1024,
    compression: str = "zstd",
) -> Path:
    """Write ``capture`` to ``path`` as MCAP (see the module docstring) and return the path.

    ``capture.status`` and ``capture.events`` are written in log_time order (a stable sort), so
    they read back identical when the lists are time-sorted, as the simulation makes them.
    The file is written atomically (:mod:`.atomic`): a crash or kill leaves the previous
    complete capture or none, and a symlink at ``path`` is refused, never followed.

    Raises ``ValueError`` for a capture that could not be read back as written (non-finite
    values, a stream not strictly increasing in log_time, an unknown status/level/quality, a
    name that cannot be a topic segment) — before anything is written — and
    :class:`~ops_replay.errors.OutputError` when the file cannot be written.
    """
    path = Path(path)
    metadata = capture_metadata(capture)
    topics = capture_topics(capture)
    which, within, log_time = merge_order(topics)
    writer_options = {
        "chunk_size": int(chunk_size),
        "compression": compression_type(compression),
        "index_types": IndexType.ALL,
        "enable_crcs": True,  # chunk CRCs (and the summary CRC)
        "enable_data_crcs": True,  # the data-section CRC in DataEnd (off by default)
    }
    try:
        with atomic_file(path) as stream:
            writer = Writer(stream, **writer_options)
            writer.start(
                profile="", library=f"ops-replay/{__version__} mcap-python/{mcap.__version__}"
            )
            writer.add_metadata(METADATA_NAME, metadata)
            schema_ids: dict[str, int] = {}
            channel_ids = []
            for t in topics:
                if t.schema not in schema_ids:
                    schema_ids[t.schema] = writer.register_schema(
                        t.schema, PROTOBUF, schema_data(t.schema)
                    )
                channel_ids.append(
                    writer.register_channel(t.topic, PROTOBUF, schema_ids[t.schema], t.metadata)
                )
            payloads = [t.payloads for t in topics]
            for k, i, lt in zip(which.tolist(), within.tolist(), log_time.tolist(), strict=True):
                writer.add_message(channel_ids[k], lt, payloads[k][i], lt, i)
            writer.finish()
    except OSError as err:
        raise OutputError(f"{path}: cannot write the capture: {err.strerror or err}") from err
    return path

"""Recording identity, the stream, its properties and time columns, and the one writer.

Every recording of the package goes through here:

- one explicit :class:`rerun.RecordingStream` per write (never the global stream), with the
  wall-clock ``log_time`` timeline off and no automatic properties (they carry the wall-clock
  start time), so two writes of the same products read back identically;
- a recording id derived from the scenario's hash and seed (uuid5 in a fixed namespace), with
  qualifiers for recordings other than a run's own (the Monte Carlo's);
- :func:`write_streams` writes the ``.rrd`` (blueprint embedded, footer written; atomically,
  :mod:`ops_replay.sinks.atomic`: a killed write leaves the previous complete file or none, a
  symlink at the path is refused) and only then streams to a viewer
  (:mod:`ops_replay.sinks.rerun.viewer`, loopback only);
  :func:`recording_writer` turns a study's ``send_all`` and ``blueprint`` into its
  ``write_recording``.

Timelines shared by the studies: ``flight_time`` (duration, seconds since lift-off) and
``utc`` (timestamp, ``info.liftoff_utc_ns + t_s·1e9``); a study's own timelines are named in
its module.
"""

from __future__ import annotations

import sys
import time
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...errors import ViewerError
from ...products import RunInfo
from ..atomic import atomic_path
from . import paths
from .style import Rgb
from .viewer import SETTLE_S, connect_command, serve_sink, spawn_viewer

__all__ = [
    "APPLICATION_ID",
    "FLIGHT_TIME",
    "RECORDING_NAMESPACE",
    "UTC",
    "VIEWER_MODES",
    "application_id",
    "duration_column",
    "flight_series",
    "log_series",
    "nanoseconds",
    "new_stream",
    "recording_id",
    "recording_writer",
    "send_properties",
    "send_recording_name",
    "sequence_column",
    "time_columns",
    "write_streams",
]

APPLICATION_ID = "ops-replay"
FLIGHT_TIME = "flight_time"
UTC = "utc"
VIEWER_MODES = (None, "spawn", "serve")

RECORDING_NAMESPACE = uuid.UUID("6b1f3c1e-8a0d-5e43-9c57-2f0e4b7d9a15")
"""Fixed namespace of the recording ids: never change it, or old recordings stop matching."""


# --------------------------------------------------------------------------------------------
# Identity and stream
# --------------------------------------------------------------------------------------------


def recording_id(info: RunInfo, *qualifiers: object) -> str:
    """Deterministic recording id: uuid5 of ``"{scenario_hash}:{seed}"`` (then ``":{q}"`` for
    each qualifier, e.g. ``"montecarlo", 100``) in :data:`RECORDING_NAMESPACE`."""
    name = ":".join([info.scenario_hash, str(info.seed), *(str(q) for q in qualifiers)])
    return str(uuid.uuid5(RECORDING_NAMESPACE, name))


def application_id(info: RunInfo, *qualifiers: object) -> str:
    """The recording's application id: ``ops-replay-<scenario>`` (then ``-<first qualifier>``,
    e.g. ``-montecarlo``). The viewer keeps one blueprint per application id, so each kind of
    recording gets its own: opening a KALPANA recording after a coast one (or a Monte Carlo
    beside its run) must not show it the other's blueprint. A replay of a run's capture is the
    same kind as the run. (Rerun 0.41 accepts letters, digits, ``_`` and ``-`` in an id as
    given; other characters are migrated to a hashed name.)"""
    parts = [APPLICATION_ID, info.scenario_name, *(str(q) for q in qualifiers[:1])]
    return "-".join(parts)


def new_stream(info: RunInfo, *qualifiers: object) -> rr.RecordingStream:
    """An explicit stream, reproducible: no wall-clock ``log_time``, no wall-clock start time."""
    rec = rr.RecordingStream(
        application_id=application_id(info, *qualifiers),
        recording_id=recording_id(info, *qualifiers),
        send_properties=False,  # the automatic properties carry the wall-clock start time
    )
    rec.set_log_time_enabled(False)
    return rec


def send_recording_name(rec: rr.RecordingStream, info: RunInfo) -> None:
    rec.send_recording_name(f"{info.scenario_name} (seed {info.seed})")


def send_properties(rec: rr.RecordingStream, info: RunInfo) -> None:
    """The recording's name, its start time (lift-off) and the ``scenario`` property (name,
    hash, seed, study, description, lift-off) read back by
    :func:`ops_replay.sinks.rerun.read.recording_info`."""
    send_recording_name(rec, info)
    rec.send_recording_start_time_nanos(int(info.liftoff_utc_ns))
    rec.send_property(
        paths.SCENARIO_PROPERTY,
        rr.AnyValues(
            scenario_name=info.scenario_name,
            scenario_hash=info.scenario_hash,
            seed=int(info.seed),
            study=info.study,
            description=info.description,
            liftoff_utc_ns=int(info.liftoff_utc_ns),
        ),
    )


# --------------------------------------------------------------------------------------------
# Time columns and series
# --------------------------------------------------------------------------------------------


def nanoseconds(t_s: np.ndarray) -> np.ndarray:
    """Seconds to integer nanoseconds, rounded to the nearest (int64)."""
    return np.round(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)


def duration_column(timeline: str, t_s: np.ndarray) -> rr.TimeColumn:
    """A duration timeline of seconds, rounded to 1 ns."""
    return rr.TimeColumn(timeline, duration=nanoseconds(t_s).astype("timedelta64[ns]"))


def sequence_column(timeline: str, sequence: np.ndarray) -> rr.TimeColumn:
    return rr.TimeColumn(timeline, sequence=sequence)


def time_columns(info: RunInfo, t_s: np.ndarray) -> list[rr.TimeColumn]:
    """``flight_time`` (duration) and ``utc`` (timestamp) for an array of flight times."""
    ns = nanoseconds(t_s)
    return [
        rr.TimeColumn(FLIGHT_TIME, duration=ns.astype("timedelta64[ns]")),
        rr.TimeColumn(UTC, timestamp=(ns + np.int64(info.liftoff_utc_ns)).astype("datetime64[ns]")),
    ]


def log_series(
    rec: rr.RecordingStream,
    entity: str,
    indexes: Sequence[rr.TimeColumn],
    values: np.ndarray,
    *,
    name: str,
    color: Rgb,
    width: float | None = None,
) -> None:
    """A Scalars column on ``indexes`` (when it has rows) and its static legend styling."""
    style = rr.SeriesLines(names=[name], colors=[color], widths=None if width is None else [width])
    rec.log(entity, style, static=True)
    if len(values) == 0:
        return
    rec.send_columns(
        entity,
        indexes=indexes,
        columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
    )


def flight_series(
    rec: rr.RecordingStream,
    info: RunInfo,
    entity: str,
    t_s: np.ndarray,
    values: np.ndarray,
    *,
    name: str,
    color: Rgb,
    width: float | None = None,
) -> None:
    """:func:`log_series` on both flight timelines (:func:`time_columns`)."""
    log_series(rec, entity, time_columns(info, t_s), values, name=name, color=color, width=width)


# --------------------------------------------------------------------------------------------
# Writing, spawning, serving
# --------------------------------------------------------------------------------------------


def write_streams(
    new: Callable[[], rr.RecordingStream],
    send: Callable[[rr.RecordingStream], None],
    bp: rrb.Blueprint | None,
    rrd_path: Path,
    *,
    viewer: str | None = None,
    port: int = 9876,
) -> Path:
    """Every recording's writer: ``send`` the content through a fresh stream into ``rrd_path``
    (blueprint embedded when given, footer written), then — only once the file is complete —
    to a viewer: ``"spawn"`` a local viewer on 127.0.0.1:``port``, or ``"serve"`` over gRPC on
    127.0.0.1:``port`` until Ctrl-C (the connect command printed on stderr). A failing viewer
    (e.g. no display) raises ``ViewerError`` (one line, exit 2) with the file already in place."""
    if viewer not in VIEWER_MODES:
        raise ValueError(f"viewer must be None, 'spawn' or 'serve', not {viewer!r}")
    rrd_path = Path(rrd_path)
    rrd_path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(rrd_path) as tmp:
        rec = new()
        rec.set_sinks(rr.FileSink(tmp), default_blueprint=bp)
        try:
            send(rec)
            rec.flush()
        finally:
            rec.disconnect()  # closes the file and writes its footer, before the rename
    if viewer is None:
        return rrd_path
    spawned = None
    if viewer == "spawn":
        spawned = spawn_viewer(port, recording=rrd_path)
        sink = spawned.sink
    else:
        sink = serve_sink(port)
    rec = new()
    rec.set_sinks(sink, default_blueprint=bp)
    severed: RuntimeError | None = None
    try:
        try:
            send(rec)
            rec.flush()
        except RuntimeError as err:  # the viewer went away mid-stream (e.g. no graphics adapter)
            if spawned is None:
                raise
            severed = err
        if viewer == "serve":
            print(
                f"Serving; connect with: {connect_command(sink.uri)}  (Ctrl-C to stop)",
                file=sys.stderr,
            )
            try:
                while True:
                    time.sleep(0.5)
            except KeyboardInterrupt:
                rec.flush()
    finally:
        rec.disconnect()
    if spawned is not None:
        failure = spawned.failure(settle_s=SETTLE_S)
        spawned.release()
        if failure is not None:
            raise ViewerError(f"{failure}; the .rrd file is written")
        if severed is not None:
            raise ViewerError(f"the viewer connection failed ({severed}); the .rrd file is written")
    return rrd_path


def recording_writer(
    send_all: Callable[[rr.RecordingStream, Any], None],
    blueprint_of: Callable[[Any], rrb.Blueprint | None],
    stream_of: Callable[[Any], rr.RecordingStream] = lambda p: new_stream(p.info),
) -> Callable[..., Path]:
    """A study's ``write_recording(products, rrd_path, *, viewer=None, port=9876)``: a fresh
    stream for the products (by default :func:`new_stream` of ``products.info``), their content
    sent through it and their blueprint embedded, by :func:`write_streams` (``viewer`` ``None``,
    ``"spawn"`` or ``"serve"``, loopback only)."""

    def write_recording(
        products: Any, rrd_path: Path, *, viewer: str | None = None, port: int = 9876
    ) -> Path:
        return write_streams(
            lambda: stream_of(products),
            lambda rec: send_all(rec, products),
            blueprint_of(products),
            rrd_path,
            viewer=viewer,
            port=port,
        )

    return write_recording

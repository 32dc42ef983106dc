"""Live, paced streaming of a finished recording to a viewer (issue #5 §3: controller training).

The analysis is computed first and written whole to ``<name>.rrd``; then its chunks are sent
again, slice by slice of flight time, to a viewer (``serve``: gRPC on 127.0.0.1, or ``spawn``:
a local viewer on 127.0.0.1) and to ``<name>_live.rrd``, paced so that flight time advances at
``speed`` × wall-clock time (``speed=None``: as fast as possible). What a trainee sees arrives
as it would have in flight; static content (Earth, stations, tracks) and the blueprint come
first. Ctrl-C stops the stream: the live file is flushed and closed, a complete recording of
what was streamed so far, and only then renamed into place (:mod:`ops_replay.sinks.atomic`):
while streaming the live file has no name, so a killed replay leaves the previous complete
``<name>_live.rrd`` or none, and a symlink at its path is refused.

Lag is measured per slice as the wall-clock time by which a slice's sending finished after the
instant its last flight time was due; the report gives its maximum and 99th percentile.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
from rerun.chunk import Chunk, RrdReader

from ...errors import ViewerError
from ...products import RunInfo
from ..atomic import atomic_path
from .stream import FLIGHT_TIME, new_stream
from .viewer import connect_command, serve_sink, spawn_viewer

CHUNK_ID_KEY = b"rerun:id"  # a record batch's chunk id, in its schema metadata
MIN_SLICE_S = 0.1  # flight-time resolution of the stream: the tracking interval


@dataclass(frozen=True)
class LiveReport:
    speed: float | None
    slices: int
    chunks_sent: int
    streamed_from_s: float
    streamed_until_s: float
    wall_s: float
    lag_max_s: float
    lag_p99_s: float
    interrupted: bool

    @property
    def realtime_factor(self) -> float:
        return (self.streamed_until_s - self.streamed_from_s) / self.wall_s if self.wall_s else 0.0


def _temporal_batches(rrd_path: Path):
    """Static chunks, and every temporal chunk as (record batch sorted by flight_time, ns)."""
    static, temporal = [], []
    for ch in RrdReader(str(rrd_path)).stream().to_chunks():
        if ch.is_static or FLIGHT_TIME not in ch.timeline_names:
            static.append(ch)
            continue
        batch = ch.to_record_batch()
        # Without its chunk id, each slice becomes a chunk of its own id: a viewer keeps one
        # chunk per id, so slices sharing the original's id were dropped after the first.
        meta = {k: v for k, v in (batch.schema.metadata or {}).items() if k != CHUNK_ID_KEY}
        batch = batch.replace_schema_metadata(meta)
        ft = batch.column(FLIGHT_TIME).cast("int64").to_numpy(zero_copy_only=False)
        if np.any(np.diff(ft) < 0):
            order = np.argsort(ft, kind="stable")
            batch, ft = batch.take(order), ft[order]
        temporal.append((batch, ft))
    return static, temporal


def stream_live(
    rrd_path: Path,
    live_path: Path,
    info: RunInfo,
    blueprint,
    *,
    speed: float | None = 1.0,
    viewer: str | None = None,
    port: int = 9876,
    from_s: float | None = None,
    to_s: float | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> LiveReport:
    """Stream ``rrd_path`` paced by flight time; see the module docstring."""
    static, temporal = _temporal_batches(rrd_path)
    if not temporal:
        raise ValueError(f"{rrd_path}: nothing on the {FLIGHT_TIME} timeline to stream")
    t_all_min = min(int(ft[0]) for _, ft in temporal)
    t_all_max = max(int(ft[-1]) for _, ft in temporal)
    t0 = round(from_s * 1e9) if from_s is not None else t_all_min
    t1 = round(to_s * 1e9) if to_s is not None else t_all_max
    # Coarser slices when fast: a slice carries ~50 ms of wall clock at most.
    slice_s = MIN_SLICE_S if speed is None else max(MIN_SLICE_S, 0.05 * speed)
    if speed is None:
        slice_s = 2.0
    step = round(slice_s * 1e9)
    edges = np.arange(t0, t1 + step, step, dtype=np.int64)
    edges[-1] = t1 + 1  # the last slice includes t1
    bounds = np.stack([np.searchsorted(ft, edges, side="left") for _, ft in temporal])
    if t0 == t_all_min:
        bounds[:, 0] = 0  # include anything before the first edge on the first slice

    # The live file is unnamed until the stream ends (or is interrupted): then renamed.
    with atomic_path(live_path) as tmp:
        rec = new_stream(info)
        sinks = [rr.FileSink(tmp)]
        spawned = None
        if viewer == "serve":
            serve = serve_sink(port)
            sinks.append(serve)
            print(
                f"Serving live; connect with: {connect_command(serve.uri)}  (Ctrl-C to stop)",
                file=sys.stderr,
            )
        elif viewer == "spawn":
            spawned = spawn_viewer(port, recording=rrd_path)
            sinks.append(spawned.sink)
        rec.set_sinks(*sinks, default_blueprint=blueprint)
        sent = 0
        lags = []
        interrupted = False
        streamed_until = t0
        start = time.perf_counter()
        try:
            rec.send_chunks(static)
            sent += len(static)
            for k in range(len(edges) - 1):
                lo, hi = bounds[:, k], bounds[:, k + 1]
                out = []
                for i in np.flatnonzero(hi > lo):
                    batch = temporal[i][0].slice(int(lo[i]), int(hi[i] - lo[i]))
                    out.extend(Chunk.from_record_batch(batch))
                due = min(int(edges[k + 1]), t1) - t0
                if speed is not None:
                    wait = start + due / 1e9 / speed - time.perf_counter()
                    if wait > 0:
                        time.sleep(wait)
                if out:
                    rec.send_chunks(out)
                    sent += len(out)
                if speed is not None:
                    lags.append(time.perf_counter() - (start + due / 1e9 / speed))
                streamed_until = min(int(edges[k + 1]), t1)
                if progress is not None:
                    progress((streamed_until - t0) / 1e9, (t1 - t0) / 1e9)
            rec.flush()
            if viewer == "serve":
                print("Stream complete; still serving (Ctrl-C to stop)", file=sys.stderr)
                while True:
                    time.sleep(0.5)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            rec.flush()
            rec.disconnect()  # the footer: complete up to what was streamed, then renamed
    wall = time.perf_counter() - start
    if spawned is not None:
        failure = spawned.failure()
        spawned.release()
        if failure is not None:
            raise ViewerError(f"{failure}; {live_path.name} holds what was streamed")
    lag = np.asarray(lags) if lags else np.zeros(1)
    return LiveReport(
        speed=speed,
        slices=len(edges) - 1,
        chunks_sent=sent,
        streamed_from_s=t0 / 1e9,
        streamed_until_s=streamed_until / 1e9,
        wall_s=wall,
        lag_max_s=float(lag.max()),
        lag_p99_s=float(np.quantile(lag, 0.99)),
        interrupted=interrupted,
    )

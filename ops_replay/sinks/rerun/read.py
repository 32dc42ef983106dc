"""Read ``.rrd`` recordings back (tests, replay tooling), with ``rerun.chunk.RrdReader``.

Frames from :func:`read_entity` have one row per logged row and these columns (rerun 0.41):

- the timelines, when the rows are temporal: ``flight_time`` (polars ``Duration("ns")``) and
  ``utc`` (``Datetime("ns")``); static rows have no timeline column;
- one column per component, named ``"{Archetype}:{field}"``, each cell a *list* (a row holds
  a batch of instances), e.g. ``Scalars:scalars`` (list[f64]), ``Points3D:positions``
  (list[array[f32, 3]]), ``GeoPoints:positions`` (list[array[f64, 2]], lat/lon degrees),
  ``TextLog:text`` / ``TextLog:level`` (list[str]), ``StateChange:state`` (list[str]),
  ``SeriesLines:names``, ``LineStrips3D:strips``, ``GeoLineStrings:line_strings``.

The ``rerun.controls.RowId`` column is dropped (it is time-based, so never reproducible, and
polars loads it as an Extension dtype). :func:`column_values` turns a one-instance-per-row
component column into a numpy array.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
from rerun.chunk import RrdReader

from . import paths
from .stream import FLIGHT_TIME

__all__ = [
    "ROW_ID",
    "blueprint_timeline",
    "blueprint_views",
    "column_values",
    "entity_paths",
    "read_all",
    "read_entity",
    "read_store",
    "recording_info",
]

ROW_ID = "rerun.controls.RowId"
_SORT_TIMELINE = FLIGHT_TIME


def read_store(path: str | Path) -> Any:
    """The recording store (a ``LazyStore``); raises on a truncated or footer-less file."""
    return RrdReader(Path(path)).store()


def entity_paths(path: str | Path) -> set[str]:
    """Every entity path of the recording, static and temporal (``/__properties…`` included)."""
    return {chunk.entity_path for chunk in RrdReader(Path(path)).stream().to_chunks()}


def _frame(chunk: Any) -> pl.DataFrame:
    batch = chunk.to_record_batch()
    if ROW_ID in batch.schema.names:
        batch = batch.drop_columns([ROW_ID])
    return pl.from_arrow(batch)  # type: ignore[return-value]


def read_entity(path: str | Path, entity: str, *, static: bool = False) -> pl.DataFrame:
    """The temporal (or, with ``static=True``, static) rows of exactly one entity.

    Chunks are concatenated (columns missing from a chunk are null), the row-id column is
    dropped, and rows are sorted by ``flight_time`` when present (stable, so rows at the same
    instant keep their logging order). Column names: see the module docstring. An entity with
    no such rows gives an empty frame.
    """
    chunks = RrdReader(Path(path)).stream().filter(content=entity, is_static=static).to_chunks()
    frames = [_frame(c) for c in chunks if c.entity_path == entity and not c.is_empty]
    return _concat(frames)


def _concat(frames: list[pl.DataFrame]) -> pl.DataFrame:
    if not frames:
        return pl.DataFrame()
    df = pl.concat(frames, how="diagonal_relaxed")
    if _SORT_TIMELINE in df.columns:
        df = df.sort(_SORT_TIMELINE, maintain_order=True)
    return df


def read_all(path: str | Path) -> dict[tuple[str, bool], pl.DataFrame]:
    """Every entity in one pass: ``{(entity_path, is_static): frame}``, frames built as in
    :func:`read_entity`. Handy for determinism checks (compare two files frame by frame)."""
    grouped: dict[tuple[str, bool], list[pl.DataFrame]] = {}
    for chunk in RrdReader(Path(path)).stream().to_chunks():
        if not chunk.is_empty:
            grouped.setdefault((chunk.entity_path, chunk.is_static), []).append(_frame(chunk))
    return {key: _concat(frames) for key, frames in sorted(grouped.items())}


def column_values(df: pl.DataFrame, column: str) -> np.ndarray:
    """A component column with one instance per row as numpy: (N,) for scalars and strings,
    (N, k) for fixed-size vectors such as ``Points3D:positions`` or ``GeoPoints:positions``."""
    s = df[column]
    lengths = s.list.len()
    if (lengths != 1).any():
        raise ValueError(f"{column}: expected one instance per row")
    first = s.list.first()
    if isinstance(first.dtype, pl.List):  # variable-length inner lists
        return np.asarray(first.to_list())
    return first.to_numpy()  # fixed-size arrays come out as (N, k)


def recording_info(path: str | Path) -> dict[str, Any]:
    """Application id and recording id of the (first) recording, plus the blueprints' ids
    and, when present, the ``scenario`` recording property written by the Rerun sink."""
    reader = RrdReader(Path(path))
    recordings = reader.recordings()
    info: dict[str, Any] = {
        "application_id": recordings[0].application_id if recordings else None,
        "recording_id": recordings[0].recording_id if recordings else None,
        "blueprints": [
            {"application_id": b.application_id, "recording_id": b.recording_id}
            for b in reader.blueprints()
        ],
    }
    props = read_entity(path, paths.SCENARIO_PROPERTY_ENTITY, static=True)
    if props.height:
        row = props.row(props.height - 1, named=True)
        info["scenario"] = {
            k.split(":", 1)[-1]: (v[0] if isinstance(v, list) and len(v) == 1 else v)
            for k, v in row.items()
        }
    return info


def _blueprint_chunks(path: str | Path, content: str) -> list[Any]:
    reader = RrdReader(Path(path))
    blueprints = reader.blueprints()
    if not blueprints:
        return []
    return reader.store(store=blueprints[0]).stream().filter(content=content).to_chunks()


def _last(df: pl.DataFrame, column: str) -> str | None:
    if column not in df.columns or not df.height:
        return None
    value = df[column][df.height - 1]
    return None if value is None or not len(value) else str(value[0])


_CORNERS = {1: "LeftTop", 2: "RightTop", 3: "LeftBottom", 4: "RightBottom"}


def _last_arrow(chunk: Any, column: str) -> Any:
    """The last non-null cell of a blueprint property column, read with pyarrow (polars cannot
    load the union of a time-range boundary)."""
    batch = chunk.to_record_batch()
    if column not in batch.schema.names:
        return None
    cells = [c for c in batch.column(column).to_pylist() if c]
    return cells[-1][0] if cells else None


def _view_property(view: dict[str, Any], chunk: Any) -> None:
    """``view_range`` (start, end) in seconds of an absolute time axis (None for an infinite
    end), ``legend`` (a corner name, or "hidden")."""
    kind = chunk.entity_path.rsplit("/", 1)[-1]
    if kind == "TimeAxis":
        vr = _last_arrow(chunk, "TimeAxis:view_range")
        if vr is not None:
            view["view_range"] = tuple(
                None if vr.get(k) is None else vr[k] / 1e9 for k in ("start", "end")
            )
    elif kind == "PlotLegend":
        visible = _last_arrow(chunk, "PlotLegend:visible")
        corner = _last_arrow(chunk, "PlotLegend:corner")
        if visible is False:
            view["legend"] = "hidden"
        elif corner is not None:
            view["legend"] = _CORNERS.get(corner, str(corner))


def blueprint_views(path: str | Path) -> list[dict[str, Any]]:
    """The views of the first embedded blueprint, sorted by class and origin, e.g.
    ``{"class": "TimeSeries", "origin": "/series/altitude_km", "name": "Altitude (km)",
    "contents": "+ $origin/**", "view_range": (405.0, 2005.0), "legend": "hidden"}`` (the last
    two where set: the x range in seconds of a time series or state timeline, the plot legend).
    Empty when the file holds no blueprint."""
    views: dict[str, dict[str, Any]] = {}
    for chunk in _blueprint_chunks(path, "/view/**"):
        is_contents = chunk.entity_path.endswith("/ViewContents")
        if chunk.entity_path.count("/") > 2 and not is_contents:
            _view_property(views.setdefault(chunk.entity_path.rsplit("/", 1)[0], {}), chunk)
            continue
        df = _frame(chunk)
        if is_contents:
            query = df["ViewContents:query"][-1].to_list() if df.height else []
            parent = views.setdefault(chunk.entity_path.rsplit("/", 1)[0], {})
            parent["contents"] = "\n".join(query or [])
            continue
        view = views.setdefault(chunk.entity_path, {})
        for column, key in (
            ("ViewBlueprint:class_identifier", "class"),
            ("ViewBlueprint:space_origin", "origin"),
            ("ViewBlueprint:display_name", "name"),
        ):
            value = _last(df, column)
            if value is not None:
                view[key] = value
    found = [v for v in views.values() if "class" in v]
    return sorted(found, key=lambda v: (v["class"], v.get("origin", "")))


def blueprint_timeline(path: str | Path) -> str | None:
    """The timeline the embedded blueprint's time panel selects, if any."""
    for chunk in _blueprint_chunks(path, "/time_panel"):
        value = _last(_frame(chunk), "TimePanelBlueprint:timeline")
        if value is not None:
            return value
    return None

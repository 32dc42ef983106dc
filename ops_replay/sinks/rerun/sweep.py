"""The sweep's recording (issue #15 §3): the key figures of every combination against the
swept values, ``<out>/<scenario>_sweep.rrd``, with its default blueprint.

Timeline ``combination`` (a sequence: the table's ``combination``, product order, the last key
fastest). A sweep over one numeric key has a second sequence timeline, the swept value itself
(scaled by the power of ten that makes every value an integer, named so: ``KEY × 10`` for
0.5, 1, 2), on which the recording opens — the figures then plot against the swept value, not
against its index. Entities:

- ``/sweep/over/<KEY>``: each numeric swept key's value per combination (what the x axis
  stands for; a text key is in the table view only);
- ``/sweep/figures/<group>``: one scalar series per station·filter (or per summary key) of a
  figure group (:func:`~ops_replay.products.sweep.figure_group`), e.g. ``run: pos_rms_m``
  with a line per station·filter;
- ``/sweep/table``: the table as markdown (the first 200 combinations).

Blueprint: a tab "figures" (a grid of a view per group), a tab "swept values" (a view per
numeric key) and a tab "table"; every plot framed on the whole sweep.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...products.sweep import SweepProducts, figure_group
from . import paths, review, style
from .stream import new_stream, recording_writer

__all__ = ["COMBINATION", "blueprint", "send_all", "value_timeline", "write_recording"]

COMBINATION = "combination"
MAX_TABLE_ROWS = 200


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in text).strip("_") or "x"


def _numeric_keys(p: SweepProducts) -> list[int]:
    return [
        i
        for i in range(len(p.keys))
        if all(isinstance(r[i], (int, float)) and not isinstance(r[i], bool) for r in p.values)
    ]


def value_timeline(p: SweepProducts) -> tuple[str, np.ndarray] | None:
    """(name, int64 values) of the swept-value timeline of a one-key numeric sweep, else None
    (several keys, a text key, or values no power of ten up to 10⁹ makes integers)."""
    if len(p.keys) != 1 or _numeric_keys(p) != [0]:
        return None
    vals = np.array([float(r[0]) for r in p.values])
    for k in range(10):
        scaled = vals * 10.0**k
        ints = np.round(scaled)
        exact = np.abs(scaled - ints) <= 1e-9 * np.abs(scaled)  # relative: 1e-12 is not 0
        if np.all(np.abs(ints) < 2.0**53) and exact.all():
            name = p.keys[0] if k == 0 else f"{p.keys[0]} × {10**k:,}"
            return name, ints.astype(np.int64)
    return None


def _groups(p: SweepProducts) -> dict[str, list[tuple[str, np.ndarray]]]:
    out: dict[str, list[tuple[str, np.ndarray]]] = {}
    for name, arr in p.figures.items():
        if not np.isfinite(arr).any():
            continue
        group, series = figure_group(name)
        out.setdefault(group, []).append((series, np.asarray(arr, float)))
    return out


def send_all(rec: rr.RecordingStream, p: SweepProducts) -> None:
    seq = np.arange(p.combinations)
    index = [rr.TimeColumn(COMBINATION, sequence=seq)]
    if (vt := value_timeline(p)) is not None:
        index.append(rr.TimeColumn(vt[0], sequence=vt[1]))
    for i in _numeric_keys(p):
        entity = paths.sweep_over(_slug(p.keys[i]))
        rec.log(
            entity,
            rr.SeriesLines(names=[p.keys[i]], colors=[style.FALLBACK_COLORS[0]]),
            static=True,
        )
        vals = np.array([float(r[i]) for r in p.values])
        rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=vals))
    for group, series in _groups(p).items():
        entity = paths.sweep_figures(_slug(group))
        names = [s for s, _ in series]
        colors = [style.STATION_PALETTE[k % len(style.STATION_PALETTE)] for k in range(len(names))]
        rec.log(entity, rr.SeriesLines(names=names, colors=colors), static=True)
        vals = np.stack([a for _, a in series], -1)
        rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=vals))
    rec.log(
        paths.SWEEP_TABLE, rr.TextDocument(_markdown(p), media_type="text/markdown"), static=True
    )


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "—" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


def _markdown(p: SweepProducts) -> str:
    figs = sorted(p.figures, key=lambda f: ".filters." not in f)[:8]  # the filters' first
    head = ["combination", *p.keys, *figs]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, row in enumerate(p.values[:MAX_TABLE_ROWS]):
        cells = [str(i), *(_fmt(v) for v in row), *(_fmt(float(p.figures[f][i])) for f in figs)]
        lines.append("| " + " | ".join(cells) + " |")
    more = p.combinations - MAX_TABLE_ROWS
    note = f"\n\n…and {more:,} more rows in sweep.parquet." if more > 0 else ""
    cols = f"\n\nFirst {len(figs)} of {len(p.figures)} figure columns; all in sweep.parquet."
    return "\n".join(lines) + note + cols


def _axis(p: SweepProducts) -> rrb.TimeAxis:
    if (vt := value_timeline(p)) is not None:
        lo, hi = int(vt[1].min()), int(vt[1].max())
        return review.sequence_axis(lo, max(hi, lo + 1))
    return review.sequence_axis(0, max(p.combinations - 1, 1))


def blueprint(p: SweepProducts) -> rrb.Blueprint:
    what = ", ".join(p.keys)
    runs = f", Monte Carlo of {p.runs} runs each" if p.runs else ""
    vt = value_timeline(p)
    against = vt[0] if vt is not None else f"combination of {what}"
    figures = [
        rrb.TimeSeriesView(
            origin=paths.sweep_figures(_slug(group)),
            name=group,
            axis_x=_axis(p),
            plot_legend=rrb.PlotLegend(visible=len(series) > 1),
        )
        for group, series in _groups(p).items()
    ]
    values = [
        rrb.TimeSeriesView(
            origin=paths.sweep_over(_slug(p.keys[i])),
            name=f"swept value {p.keys[i]} per combination",
            axis_x=_axis(p),
            plot_legend=rrb.PlotLegend(visible=False),
        )
        for i in _numeric_keys(p)
    ]
    tabs = [
        rrb.Grid(*figures, name=f"figures against {against} ({p.combinations} combinations{runs})")
    ]
    if values and vt is None:  # one numeric key: the x axis is its value already
        tabs.append(rrb.Vertical(*values, name="swept values"))
    tabs.append(rrb.TextDocumentView(origin=paths.SWEEP_TABLE, name="table"))
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=0),
        rrb.TimePanel(
            timeline=vt[0] if vt is not None else COMBINATION,
            state="collapsed",
            play_state="paused",
        ),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(
    send_all,
    blueprint,
    lambda p: new_stream(p.info, "sweep", p.combinations, *p.keys),
)
"""Write the products to ``rrd_path`` (blueprint embedded) and return the path."""

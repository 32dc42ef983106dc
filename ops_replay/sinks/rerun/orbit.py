"""The orbit-tracking recording (issue #14): residuals per station and kind with ±3σ, NIS
against its χ² bounds, the bias estimates with 3σ, the orbit in 3-D with the stations, the
passes, and a summary document.

Timelines: ``arc_time`` (duration since the initial epoch; the blueprint's) and ``utc``.
Entities: ``/residuals/<station>/<kind>/{prefit,post,+3σ,−3σ}``, ``/nis/<kind>``,
``/biases/<station>/<kind>``, ``/orbit/…`` (EME2000, km), ``/passes/<station>``,
``/summary``.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...core.kalman import chi2_bounds
from ...products.orbit_tracking import OrbitProducts
from .stream import new_stream, recording_writer, send_properties, send_recording_name
from .style import time_axis

__all__ = ["blueprint", "write_recording"]

ARC = "arc_time"
DEG = 180.0 / math.pi
N_ORBIT = 12
KINDS = (("range", "m", 0, 0, 1.0), ("az", "deg", 1, 0, DEG), ("el", "deg", 1, 1, DEG))
PRE = (230, 120, 30)
POST = (40, 110, 220)
BOUND = (150, 150, 150)
STATION_COLORS = [(230, 80, 80), (80, 180, 80), (80, 120, 230), (220, 170, 40), (170, 80, 200),
                  (40, 190, 190), (200, 100, 40), (120, 120, 120)]  # fmt: skip


def _cols(p: OrbitProducts, t_ns: np.ndarray) -> list[rr.TimeColumn]:
    t0 = np.int64(p.info.liftoff_utc_ns)
    return [
        rr.TimeColumn(ARC, duration=(t_ns - t0).astype("timedelta64[ns]")),
        rr.TimeColumn("utc", timestamp=t_ns.astype("datetime64[ns]")),
    ]


def _points(rec, entity, p, t_ns, v, name, color, radius=2.5):
    rec.log(entity, rr.SeriesPoints(names=[name], colors=[color], marker_sizes=[radius]),
            static=True)  # fmt: skip
    if len(v):
        rec.send_columns(entity, indexes=_cols(p, t_ns), columns=rr.Scalars.columns(scalars=v))


def _lines(rec, entity, p, t_ns, v, name, color):
    rec.log(entity, rr.SeriesLines(names=[name], colors=[color], widths=[1.0]), static=True)
    if len(v):
        rec.send_columns(entity, indexes=_cols(p, t_ns), columns=rr.Scalars.columns(scalars=v))


def _span_s(p: OrbitProducts) -> tuple[float, float]:
    t0 = p.info.liftoff_utc_ns
    return ((int(p.t_ns[0]) - t0) / 1e9 - 300.0, (int(p.t_ns[-1]) - t0) / 1e9 + 300.0)


def send_all(rec: rr.RecordingStream, p: OrbitProducts) -> None:
    send_recording_name(rec, p.info)
    send_properties(rec, p.info)
    for k, st in enumerate(p.stations):
        col = STATION_COLORS[k % len(STATION_COLORS)]
        for kind, unit, want, c, scale in KINDS:
            m = (p.station == k) & (p.kind == want)
            t = p.t_ns[m]
            base = f"/residuals/{st.name}/{kind}"
            _points(rec, f"{base}/prefit", p, t, p.prefit[m, c] * scale, f"pre-fit ({unit})", PRE)
            _points(rec, f"{base}/post", p, t, p.postfit[m, c] * scale, f"post-update ({unit})",
                    POST)  # fmt: skip
            _lines(rec, f"{base}/plus3sigma", p, t, 3 * p.prefit_sigma[m, c] * scale,
                   "+3σ pre-fit", BOUND)  # fmt: skip
            _lines(rec, f"{base}/minus3sigma", p, t, -3 * p.prefit_sigma[m, c] * scale,
                   "−3σ pre-fit", BOUND)  # fmt: skip
            _lines(rec, f"/biases/{st.name}/{kind}/estimate", p, p.t_ns,
                   p.x[:, N_ORBIT + 3 * k + KINDS.index((kind, unit, want, c, scale))] * scale,
                   f"{kind} bias ({unit})", col)  # fmt: skip
            j = N_ORBIT + 3 * k + [x[0] for x in KINDS].index(kind)
            est, sig = p.x[:, j] * scale, p.sigma[:, j] * scale
            _lines(rec, f"/biases/{st.name}/{kind}/plus3sigma", p, p.t_ns, est + 3 * sig,
                   "+3σ", BOUND)  # fmt: skip
            _lines(rec, f"/biases/{st.name}/{kind}/minus3sigma", p, p.t_ns, est - 3 * sig,
                   "−3σ", BOUND)  # fmt: skip
        m = p.station == k
        _points(rec, f"/passes/{st.name}", p, p.t_ns[m], p.elevation_rad[m] * DEG,
                f"{st.name} elevation (deg)", col)  # fmt: skip
    for dof, label in ((1, "range"), (2, "azel")):
        m = p.dof == dof
        lo, hi = chi2_bounds(dof)
        _points(rec, f"/nis/{label}/nis", p, p.t_ns[m], p.nis[m], f"NIS ({label}, χ²({dof}))", PRE)
        _lines(rec, f"/nis/{label}/upper", p, p.t_ns[m], np.full(m.sum(), hi), "95 % upper", BOUND)
        _lines(rec, f"/nis/{label}/lower", p, p.t_ns[m], np.full(m.sum(), lo), "95 % lower", BOUND)
    # 3-D, EME2000 in km
    km = p.trajectory_eme2000_m / 1e3
    rec.log("/orbit/trajectory", rr.LineStrips3D([km], colors=[POST], radii=[40.0]), static=True)
    rec.log("/orbit/earth", rr.Ellipsoids3D(half_sizes=[[6378.137, 6378.137, 6356.752]],
            colors=[(60, 90, 140)], fill_mode="solid"), static=True)  # fmt: skip
    rec.send_columns(
        "/orbit/satellite",
        indexes=_cols(p, p.trajectory_t_ns),
        columns=rr.Points3D.columns(positions=km, radii=np.full(len(km), 300.0)),
    )
    for k, st in enumerate(p.stations):
        rec.log(f"/orbit/stations/{st.name}", rr.Points3D.from_fields(
            colors=[STATION_COLORS[k % len(STATION_COLORS)]], radii=[250.0], labels=[st.name]),
            static=True)  # fmt: skip
        rec.send_columns(
            f"/orbit/stations/{st.name}",
            indexes=_cols(p, p.trajectory_t_ns),
            columns=rr.Points3D.columns(positions=p.station_eme2000_m[:, k] / 1e3),
        )
    rec.log("/summary", rr.TextDocument(summary_markdown(p), media_type="text/markdown"),
            static=True)  # fmt: skip


def summary_markdown(p: OrbitProducts) -> str:
    s = p.summary
    lines = [f"# {s.scenario}: {s.satellite}", "", f"TDM: `{s.tdm}`", ""]
    m = s.measurements
    lines += [f"**Measurements used**: {m.total} ({m.range} ranges, {m.azel} az/el pairs)", ""]
    lines += ["| station | ranges | az/el |", "|---|---|---|"]
    lines += [f"| {c.station} | {c.range} | {c.azel} |" for c in m.per_station]
    lines += ["", "**Residuals** (pre-fit / post-update)", "",
              "| station | kind | n | pre mean | pre RMS | pre std | post mean | post RMS "
              "| post std |",
              "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in s.residuals:
        lines.append(
            f"| {r.station} | {r.kind} ({r.unit}) | {r.n} | {r.prefit_mean:.4g} | "
            f"{r.prefit_rms:.4g} | {r.prefit_std:.4g} | {r.post_mean:.4g} | {r.post_rms:.4g} | "
            f"{r.post_std:.4g} |"
        )
    lines += [
        "",
        "**Biases** (± 3σ)",
        "",
        "| station | range m | az deg | el deg |",
        "|---|---|---|---|",
    ]
    for b in s.biases:
        lines.append(
            f"| {b.station} | {b.range_bias_m:.1f} ± {b.range_bias_3sigma_m:.1f} | "
            f"{b.az_bias_deg:.4f} ± {b.az_bias_3sigma_deg:.4f} | "
            f"{b.el_bias_deg:.4f} ± {b.el_bias_3sigma_deg:.4f} |"
        )
    f = s.final_state
    lines += ["", f"**Final state** {f.epoch_utc} (EME2000): r = {f.r_eme2000_m} m, "
              f"v = {f.v_eme2000_m_s} m/s", ""]  # fmt: skip
    lines += ["**Per-term table** (each term switched off in turn)", "",
              "| off | post std range m | az deg | el deg | pre RMS range m | az deg | el deg | "
              "max range-bias diff m | initial position diff m |",
              "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip

    def g(v, d):
        return "–" if v is None or v != v else f"{v:.{d}f}"

    for t in s.term_table:
        bd = (
            "–" if t.max_range_bias_difference_m is None else f"{t.max_range_bias_difference_m:.0f}"
        )
        pd = (
            "–"
            if t.initial_position_difference_m is None
            else f"{t.initial_position_difference_m:.0f}"
        )
        lines.append(
            f"| {t.term} | {g(t.post_std_range_m, 2)} | {g(t.post_std_az_deg, 4)} | "
            f"{g(t.post_std_el_deg, 4)} | {g(t.prefit_rms_range_m, 1)} | "
            f"{g(t.prefit_rms_az_deg, 4)} | {g(t.prefit_rms_el_deg, 4)} | {bd} | {pd} |"
        )
    return "\n".join(lines) + "\n"


def _ts(origin: str, name: str, span) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=time_axis(span),
                              plot_legend=rrb.PlotLegend(visible=True))  # fmt: skip


def station_tab(p: OrbitProducts, k: int, span) -> rrb.Container:
    st = p.stations[k]
    views = []
    for kind, unit, want, _, _ in KINDS:
        if not np.any((p.station == k) & (p.kind == want)):
            continue
        views.append(
            _ts(f"/residuals/{st.name}/{kind}", f"{st.name} {kind} residuals ({unit})", span)
        )
    return rrb.Vertical(*views, name=st.name)


def blueprint(p: OrbitProducts) -> rrb.Blueprint:
    span = _span_s(p)
    residuals = rrb.Tabs(*[station_tab(p, k, span) for k in range(len(p.stations))],
                         name="Residuals")  # fmt: skip
    nis = rrb.Vertical(
        *[_ts(f"/nis/{lab}", f"NIS {lab} against the 95 % χ² bounds", span)
          for dof, lab in ((1, "range"), (2, "azel")) if np.any(p.dof == dof)],
        name="NIS",
    )  # fmt: skip
    biases = rrb.Tabs(
        *[
            rrb.Vertical(
                *[_ts(f"/biases/{st.name}/{kind}", f"{st.name} {kind} bias ({unit}) ± 3σ", span)
                  for kind, unit, *_ in KINDS],
                name=st.name,
            )
            for st in p.stations
        ],
        name="Biases",
    )  # fmt: skip
    orbit = rrb.Spatial3DView(origin="/orbit", name="Orbit and stations (EME2000, km)")
    passes = _ts("/passes", "Passes: elevation of each measurement (deg)", span)
    summary = rrb.TextDocumentView(origin="/summary", name="Summary")
    return rrb.Blueprint(
        rrb.Tabs(summary, residuals, nis, biases, orbit, passes, active_tab=1),
        rrb.TimePanel(timeline=ARC, state="collapsed", play_state="paused"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(send_all, blueprint, lambda p: new_stream(p.info))
"""Write the products to ``rrd_path`` with the blueprint embedded."""

"""The orbit-tracking recording (issue #14): residuals per station and kind with ±3σ, NIS
against its χ² bounds, the bias estimates with 3σ, the orbit in 3-D with the stations, the
passes, and a summary document.

One timeline, ``utc`` (timestamp: clock time; every view's time axis is a UTC span), and no
relative one beside it: a view's time-axis range (``rrb.TimeAxis``) is one range, applied to
whichever timeline the time panel selects (Rerun 0.41 has no range per timeline), so on a
duration timeline every plot would open on an empty window decades away.
Entities: ``/residuals/<station>/<kind>/{prefit,post}/{residual,plus3sigma,minus3sigma}``
(the pre-fit residual z − h(x⁻) with ±3√S, the post-update residual z − h(x⁺) with ±3σ of
itself, √(R S⁻¹ R)), ``/nis/<kind>``, ``/biases/<station>/<kind>``, ``/orbit/…`` (EME2000,
km), ``/passes/<station>``, ``/summary``.

Residual views: one row per kind (range, az, el) in a station's tab, the pre-fit view on the
left and the post-update view on the right on the same axes; the y range of both is set by
:func:`residual_half_range` from the converged filter, and a title says how many pre-fit
points lie outside it (the start of the arc or of a pass, before the filter has converged)
and when.
"""

from __future__ import annotations

import math
from datetime import UTC as _TZ_UTC
from datetime import datetime

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...core.kalman import chi2_bounds
from ...products.orbit_tracking import OrbitProducts
from . import paths
from .stream import UTC, new_stream, recording_writer, send_properties, send_recording_name
from .style import legend_corner, lighter, time_axis

__all__ = ["blueprint", "residual_half_range", "write_recording"]

DEG = 180.0 / math.pi
N_ORBIT = 12
KINDS = (("range", "m", 0, 0, 1.0), ("az", "deg", 1, 0, DEG), ("el", "deg", 1, 1, DEG))
PRE = (230, 120, 30)
POST = (40, 110, 220)
BOUND = (150, 150, 150)
REFERENCE = (235, 235, 235)  # another tool's solution (the scenario's [reference])
STATION_COLORS = [(230, 80, 80), (80, 180, 80), (80, 120, 230), (220, 170, 40), (170, 80, 200),
                  (40, 190, 190), (200, 100, 40), (120, 120, 120)]  # fmt: skip
PRE_BOUND = "±3σ = ±3√S"
POST_BOUND = "±3σ = ±3√(R S⁻¹ R)"
PAD_S = 300.0  # time axes: this much either side of the data
SIGMA_MARGIN = 2.0  # residual y range: this × the converged pre-fit 3σ
POST_MARGIN = 1.1  # … and at least this × the largest post-update residual
GAP_FACTOR = 3.0  # ±3σ lines break over a gap longer than this × the median spacing …
GAP_MIN_S = 1800.0  # … and than this (a gap between passes, not a sparser cadence)


def _cols(t_ns: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn(UTC, timestamp=t_ns.astype("datetime64[ns]"))]


def _points(rec, entity, t_ns, v, name, color, radius=2.5):
    rec.log(entity, rr.SeriesPoints(names=[name], colors=[color], marker_sizes=[radius]),
            static=True)  # fmt: skip
    if len(v):
        rec.send_columns(entity, indexes=_cols(t_ns), columns=rr.Scalars.columns(scalars=v))


def _lines(rec, entity, t_ns, v, name, color):
    rec.log(entity, rr.SeriesLines(names=[name], colors=[color], widths=[1.0]), static=True)
    if len(v):
        rec.send_columns(entity, indexes=_cols(t_ns), columns=rr.Scalars.columns(scalars=v))


def _band(rec, base, t_ns, sigma3, name, color):
    """``base/plus3sigma`` and ``base/minus3sigma`` (one legend entry: the same name), each
    line broken over the gaps between passes (:func:`_gaps_broken`)."""
    t_b, s_b = _gaps_broken(t_ns, sigma3)
    _lines(rec, f"{base}/plus3sigma", t_b, s_b, name, color)
    _lines(rec, f"{base}/minus3sigma", t_b, -s_b, name, color)


def _gaps_broken(t_ns: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t_ns, v)`` with a NaN (a break in a drawn line, Rerun 0.41) in the middle of every
    gap longer than ``GAP_FACTOR`` × the median spacing and ``GAP_MIN_S``: a ±3σ line is not
    drawn across the hours between two passes, where the filter has no measurement of the
    kind."""
    if t_ns.size < 3:
        return t_ns, v
    dt = np.diff(t_ns)
    at = np.flatnonzero(dt > max(GAP_FACTOR * float(np.median(dt)), GAP_MIN_S * 1e9))
    if not at.size:
        return t_ns, v
    mid = t_ns[at] + dt[at] // 2
    return np.insert(t_ns, at + 1, mid), np.insert(v.astype(float), at + 1, np.nan)


def _utc_span_s(t_ns: np.ndarray) -> tuple[float, float]:
    """The span of ``t_ns`` on the ``utc`` timeline (seconds since 1970), padded."""
    return (int(t_ns.min()) / 1e9 - PAD_S, int(t_ns.max()) / 1e9 + PAD_S)


def _hhmm(t_ns: int) -> str:
    return datetime.fromtimestamp(int(t_ns) // 1_000_000_000, tz=_TZ_UTC).strftime("%H:%M")


def _nice_up(x: float) -> float:
    """The smallest 1, 1.5, 2, 2.5, 3, 4, 5, 6 or 8 × 10ⁿ not below ``x`` (> 0)."""
    e = 10.0 ** math.floor(math.log10(x))
    return next(m * e for m in (1, 1.5, 2, 2.5, 3, 4, 5, 6, 8, 10) if m * e >= x * (1 - 1e-12))


def residual_half_range(sigma3_pre: np.ndarray, post: np.ndarray) -> float:
    """The y half-range of a station's residual views of one kind (pre-fit and post-update
    alike, so the two read on the same scale), in the units drawn.

    Rule: ``SIGMA_MARGIN`` (2) × the *converged* pre-fit 3σ — the median of the pre-fit 3σ
    (3√S) over the view's measurements: the start transient (hundreds of km at the first
    measurement of the arc) and the first measurements of a pass after a gap are a minority
    of the points, so the median is the level the envelope settles to — and never less than
    ``POST_MARGIN`` (1.1) × the largest post-update residual, so that no post-update residual
    is off scale; rounded up to 1, 1.5, 2, 2.5, 3, 4, 5, 6 or 8 × 10ⁿ. The pre-fit points
    beyond it (the unconverged ones) are off scale: the view's title counts them and says when
    (:func:`off_scale_note`); their values are in ``measurements.parquet`` and in the
    summary's statistics.
    """
    level = SIGMA_MARGIN * float(np.median(sigma3_pre)) if sigma3_pre.size else 0.0
    top = POST_MARGIN * float(np.max(np.abs(post))) if post.size else 0.0
    return _nice_up(max(level, top, 1e-12))


def _fmt(v: float) -> str:
    return f"{v:g}"


def _residual_view_data(p: OrbitProducts, k: int, want: int, c: int, scale: float):
    m = (p.station == k) & (p.kind == want)
    return (
        p.t_ns[m],
        p.prefit[m, c] * scale,
        3 * p.prefit_sigma[m, c] * scale,
        p.postfit[m, c] * scale,
        3 * p.postfit_residual_sigma[m, c] * scale,
    )


def _reference_range_bias(p: OrbitProducts, station: str) -> float | None:
    """The reference solution's range bias of ``station`` (m), if the scenario gives one: the
    final estimate less the summary's difference from it."""
    ref = p.summary.reference
    if ref is None or station not in ref.range_bias_difference_m:
        return None
    k = [st.name for st in p.stations].index(station)
    return float(p.x[-1, N_ORBIT + 3 * k]) - ref.range_bias_difference_m[station]


def send_all(rec: rr.RecordingStream, p: OrbitProducts) -> None:
    send_recording_name(rec, p.info)
    send_properties(rec, p.info)
    for k, st in enumerate(p.stations):
        col = STATION_COLORS[k % len(STATION_COLORS)]
        for kind, unit, want, c, scale in KINDS:
            t, pre, s3, post, ps3 = _residual_view_data(p, k, want, c, scale)
            base = paths.orbit_residuals(st.name, kind)
            _points(rec, f"{base}/prefit/residual", t, pre,
                    f"pre-fit residual ({unit})", PRE)  # fmt: skip
            _band(rec, f"{base}/prefit", t, s3, PRE_BOUND, lighter(PRE))
            _points(rec, f"{base}/post/residual", t, post,
                    f"post-update residual ({unit})", POST)  # fmt: skip
            _band(rec, f"{base}/post", t, ps3, POST_BOUND, lighter(POST))
            j = N_ORBIT + 3 * k + [x[0] for x in KINDS].index(kind)
            est, sig = p.x[:, j] * scale, p.sigma[:, j] * scale
            _lines(rec, paths.orbit_bias(st.name, kind, "estimate"), p.t_ns, est,
                   f"{kind} bias ({unit})", col)  # fmt: skip
            _lines(rec, paths.orbit_bias(st.name, kind, "plus3sigma"), p.t_ns, est + 3 * sig,
                   "± 3σ", BOUND)  # fmt: skip
            _lines(rec, paths.orbit_bias(st.name, kind, "minus3sigma"), p.t_ns, est - 3 * sig,
                   "± 3σ", BOUND)  # fmt: skip
            if kind == "range" and (ref := _reference_range_bias(p, st.name)) is not None:
                _lines(rec, paths.orbit_bias(st.name, kind, "reference"), p.t_ns[[0, -1]],
                       np.array([ref, ref]), f"reference: {ref:,.1f} m", REFERENCE)  # fmt: skip
        m = p.station == k
        _points(rec, paths.orbit_passes(st.name), p.t_ns[m], p.elevation_rad[m] * DEG,
                f"{st.name} elevation (deg)", col)  # fmt: skip
    for dof, label in ((1, "range"), (2, "azel")):
        m = p.dof == dof
        lo, hi = chi2_bounds(dof)
        what = "a range" if dof == 1 else "an az/el pair"
        _points(rec, paths.orbit_nis(label, "nis"), p.t_ns[m], p.nis[m], f"NIS of {what}", PRE)
        _lines(rec, paths.orbit_nis(label, "upper"), p.t_ns[m], np.full(m.sum(), hi),
               f"χ²({dof}) 97.5 % point ({hi:.3g})", BOUND)  # fmt: skip
        _lines(rec, paths.orbit_nis(label, "lower"), p.t_ns[m], np.full(m.sum(), lo),
               f"χ²({dof}) 2.5 % point ({lo:.2g})", BOUND)  # fmt: skip
    # 3-D, EME2000 in km
    km = p.trajectory_eme2000_m / 1e3
    rec.log(paths.ORBIT_TRAJECTORY, rr.LineStrips3D([km], colors=[POST], radii=[40.0]), static=True)
    rec.log(paths.ORBIT_EARTH, rr.Ellipsoids3D(half_sizes=[[6378.137, 6378.137, 6356.752]],
            colors=[(60, 90, 140)], fill_mode="solid"), static=True)  # fmt: skip
    rec.send_columns(
        paths.ORBIT_SATELLITE,
        indexes=_cols(p.trajectory_t_ns),
        columns=rr.Points3D.columns(positions=km, radii=np.full(len(km), 300.0)),
    )
    for k, st in enumerate(p.stations):
        rec.log(paths.orbit_station(st.name), rr.Points3D.from_fields(
            colors=[STATION_COLORS[k % len(STATION_COLORS)]], radii=[250.0], labels=[st.name]),
            static=True)  # fmt: skip
        rec.send_columns(
            paths.orbit_station(st.name),
            indexes=_cols(p.trajectory_t_ns),
            columns=rr.Points3D.columns(positions=p.station_eme2000_m[:, k] / 1e3),
        )
    rec.log(paths.ORBIT_SUMMARY, rr.TextDocument(summary_markdown(p), media_type="text/markdown"),
            static=True)  # fmt: skip


def headline(s) -> list[str]:
    """The figures a reviewer checks first, above the tables: against the reference (when the
    scenario gives one), the pre-fit RMS after convergence, the NIS means."""
    out = []
    if (ref := s.reference) is not None:
        b = s.initial_epoch_state
        d = ref.range_bias_difference_m
        worst = max(d, key=lambda k: abs(d[k])) if d else None
        source = ref.source or "the scenario's"
        out.append(
            f"**Against the reference** ({source}): the final state "
            f"carried back to {b.epoch_utc} lands "
            f"**{ref.initial_position_difference_m:,.0f} m** from it (the filter's 3σ there: "
            f"{b.position_3sigma_m:,.0f} m)"
            + (f"; range biases within {abs(d[worst]):,.0f} m ({worst})" if worst else "")
        )
        out.append("")
    pf = s.prefit_from

    def v(x, unit, d):
        return "–" if x is None else f"{x:.{d}f}{unit}"

    out += [
        f"**Pre-fit RMS from {pf.from_utc}**: range {v(pf.range_rms_m, ' m', 1)}, "
        f"az {v(pf.az_rms_deg, '°', 4)}, el {v(pf.el_rms_deg, '°', 4)}",
        "",
    ]
    n = s.nis
    out += [
        f"**NIS mean**: ranges {v(n.mean_range, ' (χ²(1): 1)', 2)}, az/el pairs "
        f"{v(n.mean_azel, ' (χ²(2): 2)', 2)}",
        "",
    ]
    return out


def summary_markdown(p: OrbitProducts) -> str:
    s = p.summary
    lines = [f"# {s.scenario}: {s.satellite}", "", f"TDM: `{s.tdm}`", ""]
    m = s.measurements
    lines += headline(s)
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


def _ts(origin: str, name: str, span, *, axis_y=None, corner=None) -> rrb.TimeSeriesView:
    legend = rrb.PlotLegend(visible=True, corner=corner) if corner else rrb.PlotLegend(visible=True)
    extra = {} if axis_y is None else {"axis_y": axis_y}
    return rrb.TimeSeriesView(origin=origin, name=name, axis_x=time_axis(span),
                              plot_legend=legend, **extra)  # fmt: skip


def off_scale_note(t_ns: np.ndarray, pre: np.ndarray, sigma3: np.ndarray, half: float) -> str:
    """The title's note on the pre-fit residuals beyond ±``half``: ``""`` when none, else how
    many and when (UTC, the first three times), those whose own 3σ is beyond ``half`` too
    (the filter not yet converged: the start of the arc or of a pass) told from the others."""
    out = np.abs(pre) > half
    if not out.any():
        return ""

    def when(sel) -> str:
        times = sorted({_hhmm(t) for t in t_ns[sel]})
        return ", ".join(times[:3]) + (", …" if len(times) > 3 else "")

    early = out & (sigma3 > half)
    late = out & ~early
    parts = []
    if early.any():
        parts.append(f"{int(early.sum())} unconverged off scale: {when(early)} UTC")
    if late.any():
        parts.append(f"{int(late.sum())} off scale: {when(late)} UTC")
    return " · " + "; ".join(parts)


def _corner(t_ns, ys, half, span) -> str:
    t_s = t_ns / 1e9
    return legend_corner([(t_s, np.clip(y, -half, half)) for y in ys], span)


def station_tab(p: OrbitProducts, k: int) -> rrb.Container:
    """One row per kind the station measured: the pre-fit residuals with ±3√S (left), the
    post-update residuals with ±3√(R S⁻¹ R) (right), on the same axes: the station's own
    span in UTC and the y range of :func:`residual_half_range`."""
    st = p.stations[k]
    span = _utc_span_s(p.t_ns[p.station == k])
    rows = []
    for kind, unit, want, c, scale in KINDS:
        t, pre, s3, post, ps3 = _residual_view_data(p, k, want, c, scale)
        if not t.size:
            continue
        half = residual_half_range(s3, post)
        y_axis = rrb.ScalarAxis(range=(-half, half))
        base = paths.orbit_residuals(st.name, kind)
        scale_txt = f"y ±{_fmt(half)} {unit}"
        rows.append(
            rrb.Horizontal(
                _ts(f"{base}/prefit",
                    f"{st.name} {kind}: pre-fit residual z − h(x⁻) ± 3σ ({scale_txt})"
                    f"{off_scale_note(t, pre, s3, half)}",
                    span, axis_y=y_axis, corner=_corner(t, (pre, s3, -s3), half, span)),
                _ts(f"{base}/post",
                    f"{st.name} {kind}: post-update residual z − h(x⁺) ± 3σ ({scale_txt})",
                    span, axis_y=y_axis, corner=_corner(t, (post, ps3, -ps3), half, span)),
            )
        )  # fmt: skip
    return rrb.Vertical(*rows, name=st.name)


def _nis_view(p: OrbitProducts, dof: int, span) -> rrb.TimeSeriesView:
    m = p.dof == dof
    lo, hi = chi2_bounds(dof)
    t = p.t_ns[m]
    corner = legend_corner(
        [(t / 1e9, p.nis[m]), (t / 1e9, np.full(t.size, hi)), (t / 1e9, np.full(t.size, lo))],
        span,
    )
    what, label = ("range", "range") if dof == 1 else ("az/el pair", "azel")
    title = f"NIS of each {what} against the two-sided 95 % χ²({dof}) bounds"
    return _ts(paths.orbit_nis(label), title, span, corner=corner)


def blueprint(p: OrbitProducts) -> rrb.Blueprint:
    span = _utc_span_s(p.t_ns)
    measured = [k for k in range(len(p.stations)) if np.any(p.station == k)]
    residuals = rrb.Tabs(*[station_tab(p, k) for k in measured], name="Residuals")
    nis = rrb.Vertical(*[_nis_view(p, dof, span) for dof in (1, 2) if np.any(p.dof == dof)],
                       name="NIS")  # fmt: skip
    biases = rrb.Tabs(
        *[
            rrb.Vertical(
                *[_ts(paths.orbit_bias(st.name, kind), f"{st.name} {kind} bias ({unit}) ± 3σ", span)
                  for kind, unit, *_ in KINDS],
                name=st.name,
            )
            for st in p.stations
        ],
        name="Biases",
    )  # fmt: skip
    orbit = rrb.Spatial3DView(origin=paths.ORBIT, name="Orbit and stations (EME2000, km)")
    passes = _ts(paths.ORBIT_PASSES, "Passes: elevation of each measurement (deg)", span)
    summary = rrb.TextDocumentView(origin=paths.ORBIT_SUMMARY, name="Summary")
    return rrb.Blueprint(
        rrb.Tabs(summary, residuals, nis, biases, orbit, passes, active_tab=1),
        rrb.TimePanel(timeline=UTC, state="collapsed", play_state="paused"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(send_all, blueprint, lambda p: new_stream(p.info))
"""Write the products to ``rrd_path`` with the blueprint embedded."""

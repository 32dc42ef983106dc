"""The KALPANA-1 ESSCAN study's recording (``kalpana1_window``):
:class:`~ops_replay.products.esscan.EsscanProducts` to a ``.rrd`` with its default blueprint.

Stream and identity as every recording (:mod:`.stream`); only the recording name is sent as a
property. Timelines:

- ``time_since_injection``: duration, seconds since each case's injection;
- ``day_of_year``: sequence, 1 = the scan's first date (Jan 1).

Entity paths (:mod:`.paths`)::

    /cases/{label}/chord_deg             Scalars, full chord 2ξ
    /cases/{label}/beta_plus_xi_deg      Scalars, β + ξ
    /cases/{label}/fov_limit_deg         Scalars, the FOV limit (22.5°) on the same grid
    /cases/{label}/alt_km                Scalars
    /cases/{label}/visibility            StateChange "visible"/"not visible" (refined edges)
    /cases/{label}/eclipse               StateChange "sunlit"/"shadow" (sampled, the model named)
    /cases/{label}/amf/es_roll_deg       Scalars, AMF#1 attitude held from t_ref
    /cases/{label}/amf/es_pitch_deg      Scalars
    /cases/{label}/amf/dss_yaw_deg       Scalars
    /cases/{label}/amf/dss_pitch_deg     Scalars
    /world/earth                         static Ellipsoids3D (km)
    /world/{label}/orbit                 static LineStrips3D (km, ECI of date)
    /world/{label}/spacecraft            Points3D per sample
    /world/{label}/sun_direction         Arrows3D per sample (spacecraft → Sun, 8,000 km)
    /world/{label}/body_axes             Arrows3D per sample: roll, pitch, yaw (5,000 km)
    /year/open_utc_h, /year/close_utc_h  Scalars on day_of_year (UT hours)
    /year/sun_angle_deg/{open,close}     Scalars
    /year/eclipse_min/{open,close}       Scalars
    /year/es_start_min/{open,close}      Scalars
    /year/dv_penalty_m_s/{inc}           Scalars per target inclination (e.g. "0_5")
    /year/dv_penalty_m_s/paper_favourable_{inc}  Scalars at 0 on the paper's favourable days
    /year/prop_penalty_kg/{inc}          Scalars
    /year/dv_penalty_by_model/{model}/{inc}  Scalars: every inclination model, for comparison
    /year/node_rotation_deg              Scalars: |Ω_TO − target node| at the window mid-time
    /year/crossing_from_apogee_deg/{inc} Scalars: |ν − 180°| where the transfer orbit crosses
                                         the target plane (where the default model's AMF is)
    /year/picture                        static Image: ES start over day (x) × injection (y)
    /year/es_start_min_grid              static DepthImage of the same values (minutes, NaN: none)
    /notes                               static TextLog: shadow model, assumptions, and
                                         the paper's inclination figures against the model's
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...products.esscan import CaseProfile, EsscanProducts
from . import paths, review, style
from .stream import (
    duration_column,
    log_series,
    recording_writer,
    send_recording_name,
    sequence_column,
)
from .style import Rgb

__all__ = [
    "DAY_OF_YEAR",
    "TIME_SINCE_INJECTION",
    "blueprint",
    "shadow_changes",
    "visibility_changes",
    "write_recording",
    "year_picture",
]

TIME_SINCE_INJECTION = "time_since_injection"
DAY_OF_YEAR = "day_of_year"
VISIBLE, NOT_VISIBLE = "visible", "not visible"
SUNLIT, SHADOW = "sunlit", "shadow"
EDGES = ("open", "close")
_DEG = float(np.degrees(1.0))
_KM = 1e-3
_SUN_ARROW_KM = 8000.0
_AXIS_ARROW_KM = 5000.0
_SPACECRAFT_RADIUS_KM = 400.0
_EYE_RAISE = 0.9  # the 3-D view's eye: this far up the orbit normal per unit towards perigee
_EYE_REACH = 2.4  # … at this many times the orbit's half-extent from its centre
_EDGE_COLORS: dict[str, Rgb] = {"open": (46, 204, 113), "close": (231, 76, 60)}
_SUN_COLOR: Rgb = (255, 200, 0)
_AXIS_COLORS: list[Rgb] = [(255, 0, 0), (0, 255, 0), (0, 128, 255)]
_SUNLIT_COLOR, _SHADOW_COLOR = 0xF1C40FFF, 0x34495EFF
_AMF_COLORS: dict[str, Rgb] = {  # one per reading, named in the views' titles
    "es_roll": (231, 76, 60),  # red
    "es_pitch": (241, 196, 15),  # yellow
    "dss_yaw": (52, 152, 219),  # blue
    "dss_pitch": (155, 89, 182),  # purple
}
PICTURE_DIM = 0.45
"""Brightness of the picture outside the window of the active constraints."""


def _color(i: int) -> Rgb:
    return style.CASE_PALETTE[i % len(style.CASE_PALETTE)]


Index = tuple[str, np.ndarray]
"""(timeline, values) of a time column: seconds on ``time_since_injection`` or day numbers on
``day_of_year``."""


def _column(index: Index, ok: np.ndarray | slice = slice(None)) -> rr.TimeColumn:
    timeline, values = index
    if timeline == DAY_OF_YEAR:
        return sequence_column(timeline, values[ok])
    return duration_column(timeline, values[ok])


def _series(rec, entity: str, index: Index, values, name: str, color: Rgb) -> None:
    """A Scalars column plus its static legend; NaN rows are not logged (a gap, not a zero)."""
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(v)
    log_series(rec, entity, [_column(index, ok)], v[ok], name=name, color=color)


def _inc_tag(i_rad: float) -> str:
    """An inclination as an entity-path part: 1.5° → "1_5"."""
    return f"{np.degrees(i_rad):.1f}".replace(".", "_")


def _t_idx(t_s: np.ndarray) -> Index:
    return (TIME_SINCE_INJECTION, np.asarray(t_s, float))


def _day_idx(n: int) -> Index:
    return (DAY_OF_YEAR, np.arange(1, n + 1))


# --- cases ---------------------------------------------------------------------------------


def _state_lane(rec, entity, t_s, states, values, labels, colors) -> None:
    rec.log(entity, rr.StateConfiguration(values=values, labels=labels, colors=colors), static=True)
    rec.send_columns(
        entity,
        indexes=[_column(_t_idx(t_s))],
        columns=rr.StateChange.columns(state=states),
    )


def visibility_changes(c: CaseProfile) -> tuple[np.ndarray, list[str]]:
    """The state at injection, then the refined ES start and end."""
    t = [0.0]
    s = [VISIBLE if bool(c.visible[0]) else NOT_VISIBLE]
    if np.isfinite(c.es_start_s) and c.es_start_s > 0:
        t.append(c.es_start_s)
        s.append(VISIBLE)
    if np.isfinite(c.es_end_s):
        t.append(c.es_end_s)
        s.append(NOT_VISIBLE)
    return np.array(t), s


def shadow_changes(c: CaseProfile) -> tuple[np.ndarray, list[str]]:
    """The sampled shadow lane: a change at every sample where the state flips."""
    flips = np.flatnonzero(np.diff(c.in_shadow.astype(np.int8))) + 1
    idx = np.concatenate([[0], flips])
    return c.t_s[idx], [SHADOW if c.in_shadow[i] else SUNLIT for i in idx]


def _log_case(rec: rr.RecordingStream, p: EsscanProducts, i: int, c: CaseProfile) -> None:
    color = _color(i)
    idx = _t_idx(c.t_s)

    def at(leaf: str) -> str:
        return paths.case(c.label, leaf)

    _series(rec, at(paths.CHORD_DEG), idx, c.chord_rad * _DEG, f"{c.label} chord 2ξ (deg)", color)
    _series(
        rec,
        at(paths.BETA_PLUS_XI_DEG),
        idx,
        c.beta_plus_xi_rad * _DEG,
        f"{c.label} β+ξ (deg)",
        color,
    )
    _series(
        rec,
        at(paths.FOV_LIMIT_DEG),
        idx,
        np.full(len(c.t_s), p.half_fov_rad * _DEG),
        "FOV limit (deg)",
        style.BOUND_GREY,
    )
    _series(rec, at(paths.ALT_KM), idx, c.alt_m / 1e3, f"{c.label} altitude (km)", color)
    t, s = visibility_changes(c)
    _state_lane(
        rec,
        at(paths.CASE_VISIBILITY),
        t,
        s,
        [VISIBLE, NOT_VISIBLE],
        ["Earth in ES FOV", "not in FOV"],
        [style.IN_VIEW_COLOR, style.OUT_OF_VIEW_COLOR],
    )
    t, s = shadow_changes(c)
    _state_lane(
        rec,
        at(paths.CASE_ECLIPSE),
        t,
        s,
        [SUNLIT, SHADOW],
        ["sunlit", f"shadow ({p.shadow_model})"],
        [_SUNLIT_COLOR, _SHADOW_COLOR],
    )
    a = c.amf
    aidx = _t_idx(a.t_s)
    for leaf, values, name in (
        (paths.ES_ROLL_DEG, a.es_roll_rad, "ES roll (deg)"),
        (paths.ES_PITCH_DEG, a.es_pitch_rad, "ES pitch (deg)"),
        (paths.DSS_YAW_DEG, a.dss_yaw_series_rad, "DSS yaw (deg)"),
        (paths.DSS_PITCH_DEG, a.dss_pitch_series_rad, "DSS pitch (deg)"),
    ):
        key = leaf.removesuffix("_deg")
        _series(rec, paths.amf(c.label, leaf), aidx, values * _DEG, name, _AMF_COLORS[key])


def _log_world(rec: rr.RecordingStream, p: EsscanProducts) -> None:
    rec.log(paths.EARTH, style.earth_km(), static=True)
    for i, c in enumerate(p.cases):
        color = _color(i)

        def at(leaf: str, label: str = c.label) -> str:
            return paths.case_world(label, leaf)

        r_km = c.r_eci_m * _KM
        rec.log(at(paths.ORBIT), rr.LineStrips3D([r_km], colors=[color]), static=True)
        rec.log(
            at(paths.SPACECRAFT),
            rr.Points3D.from_fields(radii=[_SPACECRAFT_RADIUS_KM], colors=[color]),
            static=True,
        )
        idx = [_column(_t_idx(c.t_s))]
        rec.send_columns(
            at(paths.SPACECRAFT), indexes=idx, columns=rr.Points3D.columns(positions=r_km)
        )
        rec.log(at(paths.SUN_DIRECTION), rr.Arrows3D.from_fields(colors=[_SUN_COLOR]), static=True)
        rec.send_columns(
            at(paths.SUN_DIRECTION),
            indexes=idx,
            columns=rr.Arrows3D.columns(origins=r_km, vectors=c.sun_hat * _SUN_ARROW_KM),
        )
        axes = np.stack([c.roll_axis, c.pitch_axis, c.yaw_axis], axis=1)  # (K, 3, 3)
        axes = np.nan_to_num(axes) * _AXIS_ARROW_KM
        origins = np.repeat(r_km[:, None, :], 3, axis=1)
        rec.log(
            at(paths.BODY_AXES),
            rr.Arrows3D.from_fields(colors=_AXIS_COLORS, labels=["R", "P", "Y"]),
            static=True,
        )
        rec.send_columns(
            at(paths.BODY_AXES),
            indexes=idx,
            columns=rr.Arrows3D.columns(
                origins=origins.reshape(-1, 3), vectors=axes.reshape(-1, 3)
            ).partition([3] * len(c.t_s)),
        )


# --- the year ------------------------------------------------------------------------------


def _hours(ns: np.ndarray, day_ns: np.ndarray) -> np.ndarray:
    return np.where(ns >= 0, (ns - day_ns) / 3.6e12, np.nan)


def year_picture(p: EsscanProducts) -> np.ndarray:
    """ES start time over day (columns) × injection time (rows, earliest at the top), brighter
    inside the window of the active constraints (the shape of the paper's Fig. 4)."""
    g = p.grid
    es = g.es_start_s.T / 60.0  # (C, D)
    finite = es[np.isfinite(es)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    rgb = style.colormap((es - lo) / max(hi - lo, 1e-9)).astype(float)
    rgb[~g.feasible.T] *= PICTURE_DIM
    return rgb.astype(np.uint8)


def _log_year(rec: rr.RecordingStream, p: EsscanProducts) -> None:
    w = p.window
    n = len(w.day_utc_ns)
    idx = _day_idx(n)
    open_c, close_c = _EDGE_COLORS["open"], _EDGE_COLORS["close"]
    _series(rec, paths.OPEN_UTC_H, idx, _hours(w.open_utc_ns, w.day_utc_ns), "open (UT h)", open_c)
    _series(
        rec, paths.CLOSE_UTC_H, idx, _hours(w.close_utc_ns, w.day_utc_ns), "close (UT h)", close_c
    )
    for edge in EDGES:
        for series, values, label in (
            (paths.SUN_ANGLE, getattr(w, f"sun_angle_{edge}_rad") * _DEG, "sun angle at {} (deg)"),
            (
                paths.ECLIPSE_MIN,
                getattr(w, f"eclipse_{edge}_s") / 60,
                f"eclipse at {{}} (min, {p.shadow_model})",
            ),
            (paths.ES_START_MIN, getattr(w, f"es_start_{edge}_s") / 60, "ES start at {} (min)"),
        ):
            _series(
                rec,
                paths.year_edge(series, edge),
                idx,
                values,
                label.format(edge),
                _EDGE_COLORS[edge],
            )
    inc = p.inclination
    for k, i_rad in enumerate(inc.target_inclinations_rad):
        tag = _inc_tag(i_rad)
        color = _color(k)
        _series(
            rec,
            paths.per_inclination(paths.DV_PENALTY, tag),
            idx,
            inc.dv_penalty_m_s[k],
            f"ΔV penalty {np.degrees(i_rad):.1f}° (m/s)",
            color,
        )
        _series(
            rec,
            paths.per_inclination(paths.PROP_PENALTY, tag),
            idx,
            inc.prop_penalty_kg[k],
            f"propellant penalty {np.degrees(i_rad):.1f}° (kg)",
            color,
        )
    _log_inclination_evidence(rec, p, idx)
    rec.log(paths.YEAR_PICTURE, rr.Image(year_picture(p), color_model="RGB"), static=True)
    _log_picture_axes(rec, p)
    _log_year_charts(rec, p)
    # The values themselves (minutes; NaN where ES visibility starts after the deadline), as a
    # depth image so that hovering shows the number. (A Tensor would be its union-typed buffer,
    # which polars cannot load back.)
    rec.log(
        paths.ES_START_GRID,
        rr.DepthImage(
            (p.grid.es_start_s.T / 60.0).astype(np.float32),
            meter=1.0,
            colormap=rr.components.Colormap.Viridis,
        ),
        static=True,
    )


def _paper_favourable_days(p: EsscanProducts, target_deg: float) -> np.ndarray:
    """Day indices inside the paper's favourable period of a target (Table 3), if the
    scenario states it; the period may wrap the year."""
    pub = p.summary.inclination.published.model_dump() if p.summary.inclination.published else None
    if not pub:
        return np.zeros(0, dtype=np.int64)
    ends = {
        r["figure"]: r["paper"]
        for r in pub["rows"]
        if abs(r["target_inc_deg"] - target_deg) < 1e-6 and r["figure"].startswith("favourable_")
    }
    if len(ends) != 2:
        return np.zeros(0, dtype=np.int64)
    # "MM-DD" strings order like the dates they name within a year
    key = np.array(
        [
            d[5:]
            for d in np.datetime_as_string(
                p.inclination.day_utc_ns.astype("datetime64[ns]"), unit="D"
            )
        ]
    )
    a, b = ends["favourable_start"], ends["favourable_end"]
    inside = (key >= a) & (key <= b) if a <= b else (key >= a) | (key <= b)
    return np.flatnonzero(inside)


def _log_inclination_evidence(rec: rr.RecordingStream, p: EsscanProducts, idx: Index) -> None:
    """What a reviewer needs to judge the inclination-targeting claims: the node rotation the
    penalty follows, every model's penalty, and the paper's favourable periods on the zero line."""
    inc = p.inclination
    _series(
        rec,
        paths.NODE_ROTATION,
        idx,
        np.degrees(inc.node_rotation_rad),
        "|Ω_TO − target node| at window mid (deg)",
        style.BOUND_GREY,
    )
    for k, i_rad in enumerate(inc.target_inclinations_rad):
        deg = float(np.degrees(i_rad))
        _series(
            rec,
            paths.per_inclination(paths.CROSSING_FROM_APOGEE, _inc_tag(i_rad)),
            idx,
            np.degrees(inc.crossing_from_apogee_rad[k]),
            f"transfer/target plane crossing from apogee, {deg:.1f}° (deg)",
            _color(k),
        )
    n = len(inc.day_utc_ns)
    for m, (model, pens) in enumerate(sorted(inc.model_dv_penalty_m_s.items())):
        for k, i_rad in enumerate(inc.target_inclinations_rad):
            deg = float(np.degrees(i_rad))
            _series(
                rec,
                paths.dv_penalty_by_model(model, _inc_tag(i_rad)),
                idx,
                pens[k],
                f"{model} {deg:.1f}° (m/s)",
                _color(m * len(inc.target_inclinations_rad) + k),
            )
    for k, i_rad in enumerate(inc.target_inclinations_rad):
        deg = float(np.degrees(i_rad))
        days = _paper_favourable_days(p, deg)
        if days.size == 0:
            continue
        line = np.full(n, np.nan)
        line[days] = 0.0
        _series(
            rec,
            paths.paper_favourable(_inc_tag(i_rad)),
            idx,
            line,
            f"paper's favourable period {deg:.1f}° (Table 3)",
            _color(k),
        )


def _log_notes(rec: rr.RecordingStream, p: EsscanProducts) -> None:
    s = p.summary.model_dump()
    lines = [
        f"shadow model: {p.shadow_model}",
        f"window constraints: {', '.join(p.window.constraints)}",
        "assumptions: LAM Isp, thrust and the AMF#1 ΔV share are scenario inputs, not the paper's",
    ]
    if s.get("inclination"):
        inc = s["inclination"]
        lines.append(f"inclination model: {inc.get('model')}")
        node = inc.get("node_geometry", {})
        if node:
            lines.append(
                f"node rotation to the {node['target_node_deg']}° target: largest on "
                f"{node['max_node_rotation_at']}, least on {node['min_node_rotation_at']}"
            )
        for r in inc.get("published", {}).get("rows", []):
            got = r["computed"][inc["model"]]
            verdict = "holds" if r["holds"][inc["model"]] else "DOES NOT HOLD"
            lines.append(
                f"paper {r['target_inc_deg']}° {r['figure']}: {r['paper']} vs {got} "
                f"({r['tolerance']}): {verdict}"
            )
    rec.log(paths.NOTES, rr.TextLog("\n".join(lines), level="INFO"), static=True)


def send_all(rec: rr.RecordingStream, p: EsscanProducts) -> None:
    send_recording_name(rec, p.info)
    for i, c in enumerate(p.cases):
        _log_case(rec, p, i, c)
    _log_world(rec, p)
    _log_year(rec, p)
    _log_notes(rec, p)


# --- the year as static charts ------------------------------------------------------------

YEAR_CHARTS: dict[str, str] = {
    "window": "Window open/close (UT h)",
    "es_start": "ES start at the window edges (min after injection)",
    "sun_angle": "Sun angle from node at the window edges (deg)",
    "eclipse": "Eclipse at the window edges (min)",
    "dv_penalty": "ΔV penalty per target inclination (m/s); paper's favourable days at 0",
    "dv_penalty_by_model": "ΔV penalty, every inclination model (m/s)",
    "node_rotation": "Node rotation to the target: |Ω_TO − target node| at window mid (deg)",
    "crossing_from_apogee": "Where the AMF can reach the target plane: from apogee (deg)",
}
"""The year's charts (``/year/charts/{key}``) and their view titles."""
YEAR_TABS: dict[str, tuple[str, ...]] = {
    "Year: window": ("window", "es_start", "sun_angle", "eclipse"),
    "Year: inclination": (
        "dv_penalty",
        "dv_penalty_by_model",
        "node_rotation",
        "crossing_from_apogee",
    ),
}
_Y_UNITS = {
    "window": "h",
    "es_start": "min",
    "sun_angle": "°",
    "eclipse": "min",
    "dv_penalty": "m/s",
    "dv_penalty_by_model": "m/s",
    "node_rotation": "°",
    "crossing_from_apogee": "°",
}


def year_chart_series(p: EsscanProducts) -> dict[str, list[review.ChartSeries]]:
    """The lines of each year chart: the same values as the ``/year/…`` Scalars, x the day
    index (0 = the first date)."""
    w, inc = p.window, p.inclination
    x = np.arange(len(w.day_utc_ns), dtype=float)
    S = review.ChartSeries
    out: dict[str, list[review.ChartSeries]] = {
        "window": [
            S("open (UT h)", x, _hours(w.open_utc_ns, w.day_utc_ns), _EDGE_COLORS["open"]),
            S("close (UT h)", x, _hours(w.close_utc_ns, w.day_utc_ns), _EDGE_COLORS["close"]),
        ],
    }
    for key, attr, scale, what in (
        ("es_start", "es_start_{}_s", 1 / 60, "ES start at {} (min)"),
        ("sun_angle", "sun_angle_{}_rad", _DEG, "sun angle at {} (deg)"),
        ("eclipse", "eclipse_{}_s", 1 / 60, "eclipse at {} (min, " + p.shadow_model + ")"),
    ):
        out[key] = [
            S(what.format(e), x, getattr(w, attr.format(e)) * scale, _EDGE_COLORS[e]) for e in EDGES
        ]
    xi = np.arange(len(inc.day_utc_ns), dtype=float)
    incs = [float(np.degrees(i)) for i in inc.target_inclinations_rad]
    out["dv_penalty"] = [
        S(f"ΔV penalty {d:.1f}° (m/s)", xi, inc.dv_penalty_m_s[k], _color(k))
        for k, d in enumerate(incs)
    ]
    for k, d in enumerate(incs):
        days = _paper_favourable_days(p, d)
        if days.size:
            line = np.full(xi.size, np.nan)
            line[days] = 0.0
            out["dv_penalty"].append(
                S(f"paper's favourable period {d:.1f}° (Table 3)", xi, line, _color(k))
            )
    out["dv_penalty_by_model"] = [
        S(f"{model} {d:.1f}° (m/s)", xi, pens[k], _color(m * len(incs) + k))
        for m, (model, pens) in enumerate(sorted(inc.model_dv_penalty_m_s.items()))
        for k, d in enumerate(incs)
    ]
    out["node_rotation"] = [
        S("|Ω_TO − target node| (deg)", xi, np.degrees(inc.node_rotation_rad), style.BOUND_GREY)
    ]
    out["crossing_from_apogee"] = [
        S(f"target {d:.1f}° (deg)", xi, np.degrees(inc.crossing_from_apogee_rad[k]), _color(k))
        for k, d in enumerate(incs)
    ]
    return out


def _log_year_charts(rec: rr.RecordingStream, p: EsscanProducts) -> None:
    ticks = review.month_ticks(p.window.day_utc_ns)
    n = len(p.window.day_utc_ns)
    for key, series in year_chart_series(p).items():
        review.log_chart(
            rec,
            paths.year_chart(key),
            series,
            x_range=(0.0, float(n - 1)),
            x_ticks=ticks,
            y_unit=_Y_UNITS[key],
        )


def _log_picture_axes(rec: rr.RecordingStream, p: EsscanProducts) -> None:
    """Axes, units and the colour key of the ES-start picture (x: date, y: injection UT)."""
    g = p.grid
    n_days, n_cand = g.es_start_s.shape
    xt, xl = review.month_ticks(g.day_utc_ns)
    hours = g.offset_s / 3600.0
    ht = review.nice_ticks(float(hours.min()), float(hours.max()), 6)
    ht = ht[(ht >= hours.min()) & (ht <= hours.max())]
    rows = np.interp(ht, hours, np.arange(n_cand, dtype=float)) + 0.5
    review.image_axes(
        rec,
        paths.YEAR_PICTURE_AXES,
        width_px=n_days,
        height_px=n_cand,
        x_ticks=(xt + 0.5, xl),
        y_ticks=(rows, [f"{h:g} h" for h in ht]),
        x_title="date",
        y_title="injection (UT)",
    )
    es = g.es_start_s / 60.0
    finite = es[np.isfinite(es)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    ramp = style.colormap(np.linspace(0.0, 1.0, 256))
    review.colour_bar(
        rec,
        paths.YEAR_PICTURE_KEY,
        ramp,
        lo=lo,
        hi=hi,
        unit="ES start (min after injection)",
        x_px=n_days + n_days / 25.0,
        height_px=float(n_cand),
        extra=[
            "black: no ES start before the calibration deadline",
            f"dimmed (×{PICTURE_DIM}): outside the window of the active constraints",
        ],
    )


# --- blueprint -----------------------------------------------------------------------------


def _case_range(c: CaseProfile) -> tuple[float, float]:
    return float(c.t_s[0]), float(c.t_s[-1])


def _amf_range(c: CaseProfile) -> tuple[float, float]:
    return float(c.amf.t_s[0]), float(c.amf.t_s[-1])


def _ts_view(origin, name, t_range, x, ys, contents=None) -> rrb.TimeSeriesView:
    """A time-series view showing ``t_range`` (s), its legend where the data ``(x, ys)``
    are not (hidden for one series, or when the data cross every corner: the title names
    the series)."""
    corner = review.quiet_corner([x] * len(ys), ys, t_range) if len(ys) > 1 else None
    kw = {} if contents is None else {"contents": contents}
    return rrb.TimeSeriesView(
        origin=origin,
        name=name,
        axis_x=review.duration_axis(*t_range),
        plot_legend=review.legend(corner),
        **kw,
    )


def orbit_eye(r_km: np.ndarray) -> rrb.EyeControls3D:
    """A camera that frames the whole orbit r (K × 3, km) and the Earth: aimed at the centre of
    their bounding box from the perigee side, raised above the orbit plane (the apogee far,
    the ellipse seen obliquely), z (the pole) up. The viewer's own fit framed the Earth and
    cut the apogee off."""
    pts = np.vstack([r_km, np.zeros((1, 3))])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    half = float(np.max(np.linalg.norm(pts - centre, axis=1)))
    normal = np.cross(r_km[0], r_km[len(r_km) // 4])
    normal /= np.linalg.norm(normal)
    if normal[2] < 0:
        normal = -normal
    to_perigee = -r_km[int(np.argmax(np.linalg.norm(r_km, axis=1)))]
    to_perigee /= np.linalg.norm(to_perigee)
    d = to_perigee + _EYE_RAISE * normal
    eye = centre + _EYE_REACH * half * d / np.linalg.norm(d)
    return rrb.EyeControls3D(
        position=tuple(float(x) for x in eye),
        look_target=tuple(float(x) for x in centre),
        eye_up=(0.0, 0.0, 1.0),
    )


def case_views(c: CaseProfile, half_fov_rad: float) -> rrb.Container:
    """One case: chord, β + ξ against the FOV limit, altitude, the lanes, AMF readings; each
    over the whole profile (the AMF readings over their own phase, around the second apogee);
    beside them the case's own orbit, Sun direction and body axes in 3-D (the other cases'
    left out: nine orbits in one view hid each other)."""
    label = c.label
    base = paths.case(label)
    t_range = _case_range(c)

    def at(leaf: str) -> str:
        return paths.case(label, leaf)

    a = c.amf
    amf_range = _amf_range(c)
    plots = rrb.Vertical(
        _ts_view(at(paths.CHORD_DEG), "Chord width 2ξ (deg)", t_range, c.t_s, [c.chord_rad]),
        _ts_view(
            base,
            f"β + ξ vs the FOV limit {np.degrees(half_fov_rad):g}° (flat grey line), deg",
            t_range,
            c.t_s,
            [c.beta_plus_xi_rad, np.full(c.t_s.size, half_fov_rad)],
            contents=[
                paths.include(at(paths.BETA_PLUS_XI_DEG)),
                paths.include(at(paths.FOV_LIMIT_DEG)),
            ],
        ),
        _ts_view(at(paths.ALT_KM), "Altitude (km)", t_range, c.t_s, [c.alt_m]),
        rrb.StateTimelineView(
            origin=base,
            contents=[
                paths.include(at(paths.CASE_VISIBILITY)),
                paths.include(at(paths.CASE_ECLIPSE)),
            ],
            name="Lanes: Earth in the ES FOV, shadow",
            time_view=review.duration_axis(*t_range),
        ),
        rrb.Horizontal(
            _ts_view(
                paths.amf(label),
                "AMF#1 expected ES roll (red), pitch (yellow), deg, around apogee 2",
                amf_range,
                a.t_s,
                [a.es_roll_rad, a.es_pitch_rad],
                contents=[
                    paths.include(paths.amf(label, paths.ES_ROLL_DEG)),
                    paths.include(paths.amf(label, paths.ES_PITCH_DEG)),
                ],
            ),
            _ts_view(
                paths.amf(label),
                "AMF#1 expected DSS yaw (blue), pitch (purple), deg, around apogee 2",
                amf_range,
                a.t_s,
                [a.dss_yaw_series_rad, a.dss_pitch_series_rad],
                contents=[
                    paths.include(paths.amf(label, paths.DSS_YAW_DEG)),
                    paths.include(paths.amf(label, paths.DSS_PITCH_DEG)),
                ],
            ),
        ),
        row_shares=[1.0, 1.0, 1.0, 1.0, 1.4],
    )
    world = rrb.Spatial3DView(
        origin=paths.WORLD,
        contents=[paths.include(paths.EARTH), paths.include_subtree(paths.case_world(label))],
        name=f"{label}: orbit, Sun and body axes (km)",
        eye_controls=orbit_eye(c.r_eci_m * _KM),
    )
    return rrb.Horizontal(plots, world, column_shares=[3, 2], name=label)


def _year_of(p: EsscanProducts) -> str:
    first = np.datetime64(int(p.window.day_utc_ns[0]), "ns").astype("datetime64[D]")
    return str(first.item().year)


def _chart_view(key: str, year: str) -> rrb.Spatial2DView:
    return rrb.Spatial2DView(
        origin=paths.year_chart(key),
        name=f"{YEAR_CHARTS[key]}, {year}",
        visual_bounds=review.chart_bounds(),
    )


def year_views(p: EsscanProducts) -> list[rrb.Container | rrb.View]:
    """The year, static (it shows on every timeline): two tabs of charts, one of the picture."""
    year = _year_of(p)
    tabs: list[rrb.Container | rrb.View] = [
        rrb.Grid(*(_chart_view(k, year) for k in keys), grid_columns=2, name=name)
        for name, keys in YEAR_TABS.items()
    ]
    tabs.append(
        rrb.Spatial2DView(
            origin=paths.YEAR,
            contents=[
                paths.include(paths.YEAR_PICTURE),
                paths.include_subtree(paths.YEAR_PICTURE_AXES),
                paths.include_subtree(paths.YEAR_PICTURE_KEY),
            ],
            name=f"Year: ES start over date × injection time (min after injection), {year}",
        )
    )
    return tabs


def blueprint(p: EsscanProducts) -> rrb.Blueprint:
    """Default layout: the cases (tabs, each with its 3-D orbit) over the whole profiles on
    ``time_since_injection`` (paused at injection); the year in static tabs of its own."""
    return rrb.Blueprint(
        rrb.Tabs(
            rrb.Tabs(*(case_views(c, p.half_fov_rad) for c in p.cases), name="Profiles"),
            *year_views(p),
            active_tab=0,
        ),
        rrb.TimePanel(timeline=TIME_SINCE_INJECTION, state="collapsed", play_state="paused"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


write_recording = recording_writer(send_all, blueprint)
"""Write the products to ``rrd_path`` (blueprint embedded); ``viewer`` "spawn"/"serve" as the
coast recording (loopback only), after the file is complete."""

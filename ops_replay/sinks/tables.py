"""Parquet tables and summary.json for polars users: the product's scripted interface.

Names and columns are a data interface (users script against them): keep them, add freely.
``<dir>/truth.parquet``, ``extrapolation.parquet``, ``visibility.parquet``, ``look_angles.parquet``,
``pointing.parquet``, ``stations.parquet``, ``events.parquet`` and ``summary.json``. Degrees and
km appear only here at the edge, always with the unit in the column name.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import polars as pl

from ..errors import OutputError
from ..products import CoastProducts
from .atomic import atomic_path, output_folder
from .json_file import write_json

TABLES = (
    "truth",
    "extrapolation",
    "visibility",
    "look_angles",
    "extrapolation_pointing",
    "stations",
    "events",
    "measurements",
    "estimates",
    "pointing",
)


def _xyz(prefix: str, suffix: str, arr: np.ndarray) -> dict[str, np.ndarray]:
    return {
        f"{prefix}x_{suffix}": arr[:, 0],
        f"{prefix}y_{suffix}": arr[:, 1],
        f"{prefix}z_{suffix}": arr[:, 2],
    }


def utc_column(liftoff_utc_ns: int, t_s: np.ndarray) -> pl.Series:
    ns = int(liftoff_utc_ns) + np.round(np.asarray(t_s) * 1e9).astype(np.int64)
    return pl.Series("utc", ns).cast(pl.Datetime("ns", "UTC"))


def truth_frame(p: CoastProducts) -> pl.DataFrame:
    tr = p.truth
    return pl.DataFrame(
        {
            "t_s": tr.t_s,
            **_xyz("", "ecef_m", tr.r_ecef_m),
            **_xyz("v", "ecef_m_s", tr.v_ecef_m_s),
            "lat_deg": tr.lat_deg,
            "lon_deg": tr.lon_deg,
            "alt_m": tr.alt_m,
            **_xyz("", "eci_m", tr.r_eci_m),
            **_xyz("v", "eci_m_s", tr.v_eci_m_s),
            "speed_inertial_m_s": tr.speed_inertial_m_s,
        }
    ).with_columns(utc_column(p.info.liftoff_utc_ns, tr.t_s))


def extrapolation_frame(p: CoastProducts) -> pl.DataFrame:
    parts = [
        pl.DataFrame(
            {
                "t_s": x.t_s,
                "chain": [x.chain] * len(x.t_s),
                "model": [x.model] * len(x.t_s),
                **_xyz("", "ecef_m", x.r_ecef_m),
                **_xyz("v", "ecef_m_s", x.v_ecef_m_s),
                "err_m": x.err_m,
            }
        )
        for x in p.extrapolations
    ]
    return pl.concat(parts) if parts else pl.DataFrame()


def visibility_frame(p: CoastProducts) -> pl.DataFrame:
    schema = {
        "station": pl.String,
        "aos_s": pl.Float64,
        "los_s": pl.Float64,
        "aos_truncated": pl.Boolean,
        "los_truncated": pl.Boolean,
        "max_el_deg": pl.Float64,
        "t_max_el_s": pl.Float64,
        "min_range_m": pl.Float64,
        "t_min_range_s": pl.Float64,
        "duration_s": pl.Float64,
    }
    rows = [{**w.__dict__, "duration_s": w.los_s - w.aos_s} for w in p.windows]
    return pl.DataFrame(rows, schema=schema)


def look_angles_frame(p: CoastProducts) -> pl.DataFrame:
    deg = math.degrees(1.0)
    return pl.concat(
        [
            pl.DataFrame(
                {
                    "t_s": lk.t_s,
                    "station": [lk.station] * len(lk.t_s),
                    "az_deg": lk.az_rad * deg,
                    "el_deg": lk.el_rad * deg,
                    "range_m": lk.range_m,
                    "az_rate_deg_s": lk.az_rate_rad_s * deg,
                    "el_rate_deg_s": lk.el_rate_rad_s * deg,
                    "range_rate_m_s": lk.range_rate_m_s,
                    "visible": lk.visible,
                }
            )
            for lk in p.look_angles
        ]
    )


def extrapolation_pointing_frame(p: CoastProducts) -> pl.DataFrame:
    """Pointing error of every station in ``[pointing] stations`` if it pointed from each
    extrapolation (issue #2)."""
    deg = math.degrees(1.0)
    schema = {
        "t_s": pl.Float64,
        "station": pl.String,
        "chain": pl.String,
        "model": pl.String,
        "az_err_deg": pl.Float64,
        "el_err_deg": pl.Float64,
        "pointing_error_deg": pl.Float64,
    }
    parts = [
        pl.DataFrame(
            {
                "t_s": pe.t_s,
                "station": [pe.station] * len(pe.t_s),
                "chain": [pe.chain] * len(pe.t_s),
                "model": [pe.model] * len(pe.t_s),
                "az_err_deg": pe.az_err_rad * deg,
                "el_err_deg": pe.el_err_rad * deg,
                "pointing_error_deg": pe.angle_rad * deg,
            },
            schema=schema,
        )
        for pe in p.pointing
    ]
    return pl.concat(parts) if parts else pl.DataFrame(schema=schema)


def stations_frame(p: CoastProducts) -> pl.DataFrame:
    return pl.DataFrame(
        {
            "station": [s.id for s in p.stations],
            "name": [s.name for s in p.stations],
            "kind": [s.kind for s in p.stations],
            "lat_deg": [float(s.lat_deg[0]) for s in p.stations],
            "lon_deg": [float(s.lon_deg[0]) for s in p.stations],
            "height_m": [float(s.height_m[0]) for s in p.stations],
            "moving": [s.moving for s in p.stations],
            "mask_deg": [s.mask_deg for s in p.stations],
        }
    )


def events_frame(p: CoastProducts) -> pl.DataFrame:
    return pl.DataFrame(
        {
            "t_s": [e.t_s for e in p.events],
            "code": [e.name for e in p.events],
            "text": [e.text for e in p.events],
            "level": [e.level for e in p.events],
            "station": [e.station for e in p.events],
        },
        schema={
            "t_s": pl.Float64,
            "code": pl.String,
            "text": pl.String,
            "level": pl.String,
            "station": pl.String,
        },
    )


def measurements_frame(p: CoastProducts) -> pl.DataFrame:
    """Radar measurements (issue #3 §7): ``rejected`` is the gate's verdict of the filter that
    points the antennas (``[priority] radar_filter``, else the first filter); every filter's
    own verdict is in ``rejected_<filter>``."""
    schema = {
        "station": pl.String,
        "t_s": pl.Float64,
        "range_m": pl.Float64,
        "az_rad": pl.Float64,
        "el_rad": pl.Float64,
        "rejected": pl.Boolean,
    }
    tp = p.tracking
    if tp is None or not tp.measurements:
        return pl.DataFrame(schema=schema)
    primary = p.summary.primary_filter
    parts = []
    for m in tp.measurements:
        n = len(m.t_s)
        key = primary if primary in m.rejected else next(iter(m.rejected), None)
        cols = {
            "station": [m.station] * n,
            "t_s": m.t_s,
            "range_m": m.range_m,
            "az_rad": m.az_rad,
            "el_rad": m.el_rad,
            "rejected": m.rejected[key] if key else np.zeros(n, bool),
        }
        cols |= {f"rejected_{k}": v for k, v in m.rejected.items()}
        parts.append(pl.DataFrame(cols))
    return pl.concat(parts, how="diagonal")


def estimates_frame(p: CoastProducts) -> pl.DataFrame:
    """Filter estimates with errors, sigmas and consistency (issue #3 §7). Angles in rad."""
    tp = p.tracking
    if tp is None or not tp.estimates:
        return pl.DataFrame(schema={"station": pl.String, "filter": pl.String, "t_s": pl.Float64})
    parts = []
    for e in tp.estimates:
        n = len(e.t_s)
        parts.append(
            pl.DataFrame(
                {
                    "station": [e.station] * n,
                    "filter": [e.filter] * n,
                    "t_s": e.t_s,
                    **_xyz("", "ecef_m", e.r_ecef_m),
                    **_xyz("v", "ecef_m_s", e.v_ecef_m_s),
                    "range_m": e.aer[:, 0],
                    "az_rad": e.aer[:, 1],
                    "el_rad": e.aer[:, 2],
                    "range_err_m": e.aer_err[:, 0],
                    "az_err_rad": e.aer_err[:, 1],
                    "el_err_rad": e.aer_err[:, 2],
                    "range_sigma_m": e.aer_sigma[:, 0],
                    "az_sigma_rad": e.aer_sigma[:, 1],
                    "el_sigma_rad": e.aer_sigma[:, 2],
                    "pos_err_m": e.pos_err_m,
                    "pos_sigma_m": e.pos_sigma_m,
                    "vel_err_m_s": e.vel_err_m_s,
                    "vel_sigma_m_s": e.vel_sigma_m_s,
                    "los_err_m": e.los_err_m,
                    "cross_err_m": e.cross_err_m,
                    "nis": e.nis,
                    "nees_pos": e.nees_pos,
                    "nees": e.nees,
                    "accepted": e.accepted,
                }
            )
        )
    return pl.concat(parts)


def pointing_frame(p: CoastProducts) -> pl.DataFrame:
    """Antenna pointing from the prioritised source, per station and real-time chain (issue #3
    §5, §7): the selected ``source``, predicted az/el/range and rates, and the pointing error
    against the true line of sight (``err_mrad``)."""
    schema = {
        "station": pl.String,
        "t_s": pl.Float64,
        "source": pl.String,
        "az_rad": pl.Float64,
        "el_rad": pl.Float64,
        "range_m": pl.Float64,
        "err_mrad": pl.Float64,
        "chain": pl.String,
        "az_rate_rad_s": pl.Float64,
        "el_rate_rad_s": pl.Float64,
        "range_rate_m_s": pl.Float64,
    }
    tp = p.tracking
    if tp is None or not tp.pointing:
        return pl.DataFrame(schema=schema)
    return pl.concat(
        [
            pl.DataFrame(
                {
                    "station": [q.station] * len(q.t_s),
                    "t_s": q.t_s,
                    "source": q.source,
                    "az_rad": q.az_rad,
                    "el_rad": q.el_rad,
                    "range_m": q.range_m,
                    "err_mrad": q.err_rad * 1e3,
                    "chain": [q.chain] * len(q.t_s),
                    "az_rate_rad_s": q.az_rate_rad_s,
                    "el_rate_rad_s": q.el_rate_rad_s,
                    "range_rate_m_s": q.range_rate_m_s,
                },
                schema=schema,
            )
            for q in tp.pointing
        ]
    )


FRAMES = {
    "truth": truth_frame,
    "extrapolation": extrapolation_frame,
    "visibility": visibility_frame,
    "look_angles": look_angles_frame,
    "extrapolation_pointing": extrapolation_pointing_frame,
    "stations": stations_frame,
    "events": events_frame,
    "measurements": measurements_frame,
    "estimates": estimates_frame,
    "pointing": pointing_frame,
}


def write_frames(frames: dict, products, out_dir: Path) -> dict[str, Path]:
    """Write ``{name: make(products) -> DataFrame}`` as ``<name>.parquet`` and the products'
    summary as ``summary.json`` into ``out_dir``; each file appears whole (:mod:`.atomic`: a
    crash or kill leaves the previous complete table or none, and no temporary), and a symlink
    at ``out_dir`` or at a table's path is refused, never followed. Shared by every study's
    tables sink."""
    out_dir = output_folder(Path(out_dir))
    written = {}
    try:
        for name, make in frames.items():
            path = out_dir / f"{name}.parquet"
            frame = make(products)
            with atomic_path(path) as tmp:
                frame.write_parquet(tmp, statistics=False)
            written[name] = path
        written["summary"] = write_json(products.summary, out_dir / "summary.json")
    except OSError as err:
        raise OutputError(f"{out_dir}: cannot write the tables: {err.strerror or err}") from err
    return written


def write_tables(p: CoastProducts, out_dir: Path) -> dict[str, Path]:
    """The coast study's tables and summary.json (see :func:`write_frames`), and its CCSDS
    orbit products (:mod:`.ccsds_orbits`: ``oem/*.oem``, ``opm/*.opm``, listed in the summary's
    ``orbit_products``)."""
    from .ccsds_orbits import write_orbit_products

    written = write_frames(FRAMES, p, out_dir)
    for kind, path in write_orbit_products(p, out_dir).items():
        written[f"orbit:{kind}"] = Path(path)
    return written

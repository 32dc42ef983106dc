"""Parquet tables and summary.json of the orbit-tracking study (issue #14).

- ``measurements.parquet``: one row per measurement (time order): ``utc``, ``station``,
  ``kind`` (range / azel), measured ``range_m`` or ``az_deg``/``el_deg``, the pre-fit and
  post-update residuals (``prefit_*``, ``post_*``: m, deg), the σ of the pre-fit residual
  (``prefit_sigma_*`` = √S), of the post-update prediction (``post_sigma_*`` = √(H P⁺ Hᵀ))
  and of the post-update residual (``post_residual_sigma_*`` = √(R S⁻¹ R)), ``nis``, ``dof``,
  ``elevation_deg`` (geometric);
- ``states.parquet``: the posterior after each update: ``utc``, position/velocity (EME2000,
  m, m/s) with σ, the empirical acceleration and its drift, every station bias with its σ;
- ``term_table.parquet``: the per-term table;
- ``summary.json``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import polars as pl

from ..products.orbit_tracking import OrbitProducts
from .tables import write_frames

DEG = 180.0 / math.pi
N_ORBIT = 12


def _utc(t_ns) -> pl.Series:
    return pl.Series("utc", np.asarray(t_ns, np.int64), dtype=pl.Int64).cast(
        pl.Datetime("ns", "UTC")
    )


def measurements_frame(p: OrbitProducts) -> pl.DataFrame:
    rng = p.kind == 0
    names = np.array([s.name for s in p.stations])
    scale = np.where(rng[:, None], 1.0, DEG)
    return pl.DataFrame(
        {
            "utc": _utc(p.t_ns),
            "station": names[p.station].tolist(),
            "kind": np.where(rng, "range", "azel").tolist(),
            "range_m": np.where(rng, p.z[:, 0], np.nan),
            "az_deg": np.where(rng, np.nan, p.z[:, 0] * DEG),
            "el_deg": np.where(rng, np.nan, p.z[:, 1] * DEG),
            "prefit_1": p.prefit[:, 0] * scale[:, 0],
            "prefit_2": p.prefit[:, 1] * DEG,
            "post_1": p.postfit[:, 0] * scale[:, 0],
            "post_2": p.postfit[:, 1] * DEG,
            "prefit_sigma_1": p.prefit_sigma[:, 0] * scale[:, 0],
            "prefit_sigma_2": p.prefit_sigma[:, 1] * DEG,
            "post_sigma_1": p.postfit_sigma[:, 0] * scale[:, 0],
            "post_sigma_2": p.postfit_sigma[:, 1] * DEG,
            "post_residual_sigma_1": p.postfit_residual_sigma[:, 0] * scale[:, 0],
            "post_residual_sigma_2": p.postfit_residual_sigma[:, 1] * DEG,
            "nis": p.nis,
            "dof": p.dof,
            "elevation_deg": p.elevation_rad * DEG,
        }
    )


def states_frame(p: OrbitProducts) -> pl.DataFrame:
    cols: dict[str, object] = {"utc": _utc(p.t_ns)}
    labels = ["x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "ax_m_s2", "ay_m_s2", "az_m_s2",
              "jx_m_s3", "jy_m_s3", "jz_m_s3"]  # fmt: skip
    for i, lab in enumerate(labels):
        cols[lab] = p.x[:, i]
        cols[f"sigma_{lab}"] = p.sigma[:, i]
    for k, st in enumerate(p.stations):
        for j, (lab, sc) in enumerate(
            (("range_bias_m", 1.0), ("az_bias_deg", DEG), ("el_bias_deg", DEG))
        ):
            cols[f"{st.name}_{lab}"] = p.x[:, N_ORBIT + 3 * k + j] * sc
            cols[f"{st.name}_sigma_{lab}"] = p.sigma[:, N_ORBIT + 3 * k + j] * sc
    return pl.DataFrame(cols)


def term_frame(p: OrbitProducts) -> pl.DataFrame:
    return pl.DataFrame([r.model_dump() for r in p.summary.term_table])


FRAMES = {"measurements": measurements_frame, "states": states_frame, "term_table": term_frame}


def write_tables(p: OrbitProducts, out_dir: Path) -> dict[str, Path]:
    return write_frames(FRAMES, p, out_dir)

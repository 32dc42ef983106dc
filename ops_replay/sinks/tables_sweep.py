"""The sweep's table (issue #15 §3): ``<out>/<scenario>/sweep.parquet``, one row per
combination, written atomically (:mod:`.atomic`).

Columns (the data interface): ``combination`` (0-based, product order, the last key fastest);
``over.<KEY>`` for each swept key (Float64 when every value is a number, else Utf8: the value
as given); then each key figure, Float64, null where the run gave none: ``run.<summary key>``
(the scenario's run, e.g. ``run.filters.SHIP_FIJI.ekf.pos_rms_m``) and, with ``--runs``,
``mc.<montecarlo.json key>`` (e.g. ``mc.filters.SHIP_FIJI.ekf.consistency.nis.frac_inside``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from ..products.sweep import SweepProducts
from .atomic import atomic_path, output_folder

__all__ = ["SWEEP_TABLE", "sweep_frame", "write_sweep_table"]

SWEEP_TABLE = "sweep.parquet"


def _column(values: list[object]) -> pl.Series | list:
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return pl.Series(values, dtype=pl.Float64)
    return pl.Series([str(v) for v in values], dtype=pl.Utf8)


def sweep_frame(p: SweepProducts) -> pl.DataFrame:
    cols: dict[str, object] = {"combination": pl.Series(range(p.combinations), dtype=pl.Int64)}
    for i, key in enumerate(p.keys):
        cols[f"over.{key}"] = _column([row[i] for row in p.values])
    for name, arr in p.figures.items():
        a = np.asarray(arr, float)
        cols[name] = pl.Series(a, dtype=pl.Float64).fill_nan(None)
    return pl.DataFrame(cols)


def write_sweep_table(p: SweepProducts, out_dir: Path) -> Path:
    """``<out_dir>/sweep.parquet`` (``out_dir`` created); raises ``OSError`` on failure."""
    out_dir = output_folder(Path(out_dir))
    path = out_dir / SWEEP_TABLE
    with atomic_path(path) as tmp:
        sweep_frame(p).write_parquet(tmp, statistics=False)
    return path

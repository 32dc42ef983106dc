"""Products of a sweep (issue #15 §3): one row per combination of swept scenario values with
its key figures — what the sweep's table and recording sinks read.

``keys`` are the swept scenario keys (dotted, as given to ``--over``), ``values[i]`` the i-th
combination's values in key order (the product of the value lists, the last key fastest);
``figures`` maps each figure's column name (``run.<summary key>`` for the scenario's run,
``mc.<montecarlo.json key>`` for its Monte Carlo) to one float per combination (NaN where the
run gave none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import RunInfo

__all__ = ["SweepProducts", "figure_group"]


@dataclass(frozen=True)
class SweepProducts:
    info: RunInfo
    keys: tuple[str, ...]
    values: tuple[tuple[object, ...], ...]
    figures: dict[str, np.ndarray]
    runs: int | None  # the Monte Carlo's runs per combination, or None

    @property
    def combinations(self) -> int:
        return len(self.values)


def figure_group(column: str) -> tuple[str, str]:
    """(group, series) of a figure column, for the plots: a filter's figure groups by the
    figure across stations and filters (``run: pos_rms_m`` with series ``SHIP_FIJI.ekf``);
    any other by its summary section (``run: extrapolation_by_chain`` with series
    ``ins.j2.err_at_end_m``)."""
    source, _, key = column.partition(".")
    parts = key.split(".")
    if parts[0] == "filters" and len(parts) >= 4:
        return f"{source}: {'.'.join(parts[3:])}", ".".join(parts[1:3])
    return f"{source}: {parts[0]}", ".".join(parts[1:]) or parts[0]

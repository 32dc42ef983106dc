"""Products of the orbit-tracking study (issue #14): what the sinks write, frozen."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import RunInfo

__all__ = ["OrbitProducts", "StationInfo"]


@dataclass(frozen=True)
class StationInfo:
    name: str
    lat_deg: float
    lon_deg: float
    alt_m: float
    r_itrf_m: tuple[float, float, float]


@dataclass(frozen=True)
class OrbitProducts:
    """One orbit-tracking replay.

    Measurement rows (time order): ``t_ns`` reception UTC, ``station`` index, ``kind``
    (0 range, 1 az/el), ``z`` (N, 2) measured (m; rad), ``prefit``/``postfit`` (N, 2)
    residuals z − h(x⁻) / z − h(x⁺), ``prefit_sigma`` the σ of the pre-fit residual (√S),
    ``postfit_sigma`` that of the post-update prediction (√(H P⁺ Hᵀ)),
    ``postfit_residual_sigma`` that of the post-update residual (√(R S⁻¹ R)), ``nis`` and
    its ``dof``,
    ``elevation_rad``; ``x``/``sigma`` (N, n) the posterior state and its σ after each
    update. ``trajectory_t_ns``/``trajectory_eme2000_m``: the final estimate propagated over
    the arc; ``station_eme2000_m`` (T, S, 3) the stations on the same instants.
    """

    info: RunInfo
    summary: object  # OrbitSummary
    stations: tuple[StationInfo, ...]
    t_ns: np.ndarray = field(repr=False)
    station: np.ndarray = field(repr=False)
    kind: np.ndarray = field(repr=False)
    z: np.ndarray = field(repr=False)
    prefit: np.ndarray = field(repr=False)
    postfit: np.ndarray = field(repr=False)
    prefit_sigma: np.ndarray = field(repr=False)
    postfit_sigma: np.ndarray = field(repr=False)
    postfit_residual_sigma: np.ndarray = field(repr=False)
    nis: np.ndarray = field(repr=False)
    dof: np.ndarray = field(repr=False)
    elevation_rad: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    sigma: np.ndarray = field(repr=False)
    trajectory_t_ns: np.ndarray = field(repr=False)
    trajectory_eme2000_m: np.ndarray = field(repr=False)
    station_eme2000_m: np.ndarray = field(repr=False)

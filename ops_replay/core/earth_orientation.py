"""EME2000 ↔ ITRF with the IERS Earth orientation parameters (UT1 − UTC, polar motion).

    r_ITRF = W · R3(GAST) · (P N)ᵀ · r_EME2000

- P N: IAU-1976 precession and IAU-1980 nutation (:func:`.precession.gcrs_from_tod_matrix`,
  Vallado 4th ed. Eq. 3-88; the four-term nutation, 0.5″ in Δψ) at TT; EME2000 is taken as
  the GCRS (the 23 mas frame bias neglected: 4.5 m at 40,000 km, common to every station and
  absorbed in the estimated orbit);
- GAST(UT1) = GMST + equation of the equinoxes (:func:`.timescales.gast_rad`), UT1 = UTC +
  (UT1 − UTC) from the IERS Bulletin B;
- polar motion W = R1(−y_p) R2(−x_p) (IERS Conventions 2010 Eq. 5.3, s′ neglected: r_TIRS =
  R2(x_p) R1(y_p) r_ITRS inverted), x_p, y_p from the IERS Bulletin B.

The EOP are tabulated daily (0 h UTC) and interpolated linearly (:func:`eop_at`); the
rotations are the frame rotations of :mod:`.frames` (Vallado Eq. 3-15).
"""

from __future__ import annotations

import numpy as np

from .frames import rot1, rot2, rot3
from .precession import gcrs_from_tod_matrix
from .time_systems import calendar_ns_in
from .timescales import NS_PER_S, gast_rad, julian_centuries_j2000

__all__ = ["eop_at", "itrf_from_eme2000", "tt_centuries"]


def tt_centuries(utc_ns: int) -> float:
    """Julian centuries of TT from J2000.0 at a UTC instant."""
    tt = int(calendar_ns_in(np.int64(utc_ns), "TT"))
    return float(julian_centuries_j2000(tt))


def eop_at(utc_ns: int, table_utc_ns, ut1_utc_s, xp_rad, yp_rad) -> tuple[float, float, float]:
    """(UT1 − UTC, x_p, y_p) linearly interpolated in the daily table (held at its ends)."""
    t = float(utc_ns)
    grid = np.asarray(table_utc_ns, dtype=np.float64)
    return (
        float(np.interp(t, grid, ut1_utc_s)),
        float(np.interp(t, grid, xp_rad)),
        float(np.interp(t, grid, yp_rad)),
    )


def itrf_from_eme2000(
    utc_ns: int, ut1_minus_utc_s: float, xp_rad: float, yp_rad: float, pn=None
) -> np.ndarray:
    """The 3×3 rotation r_ITRF = M r_EME2000 at a UTC instant. ``pn``: the precession-nutation
    matrix (P N) if the caller holds it (it changes by < 1e-9 rad in an hour)."""
    w, a = itrf_from_eme2000_parts(utc_ns, ut1_minus_utc_s, xp_rad, yp_rad, pn)
    return w @ a


def itrf_from_eme2000_parts(
    utc_ns: int, ut1_minus_utc_s: float, xp_rad: float, yp_rad: float, pn=None
) -> tuple[np.ndarray, np.ndarray]:
    """(W, A) with M = W A of :func:`itrf_from_eme2000`: W the polar motion, A = R3(GAST)(P N)ᵀ
    (the Earth's rotation at later instants: W R3(ω Δt) A)."""
    if pn is None:
        pn = gcrs_from_tod_matrix(tt_centuries(utc_ns))
    ut1_ns = int(utc_ns) + round(ut1_minus_utc_s * NS_PER_S)
    theta = gast_rad(ut1_ns)
    return rot1(-yp_rad) @ rot2(-xp_rad), rot3(theta) @ pn.T

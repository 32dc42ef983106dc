"""True-of-date (lift-off) → GCRS: IAU-1976 precession and IAU-1980 nutation (truncated).

    r_GCRS ≈ P N r_TOD        (Vallado 4th ed. Eq. 3-88, the "IAU-76/FK5" reduction)

- precession P = ROT3(ζ) ROT2(-Θ) ROT3(z), with (Lieske et al. 1977; Vallado Eq. 3-89)
  ζ = 2306.2181″ T + 0.30188″ T² + 0.017998″ T³,
  Θ = 2004.3109″ T - 0.42665″ T² - 0.041833″ T³,
  z = 2306.2181″ T + 1.09468″ T² + 0.018203″ T³, T in Julian centuries of TT from J2000.0;
- nutation N = ROT1(-ε̄) ROT3(Δψ) ROT1(ε̄ + Δε), ε̄ the IAU-1980 mean obliquity
  (:func:`ops_replay.core.timescales.mean_obliquity_rad`), Δψ, Δε from the four leading terms
  of the IAU-1980 series as Meeus gives them (:func:`ops_replay.core.timescales.nutation_rad`;
  *Astronomical Algorithms* 2nd ed., ch. 22, p. 144: accuracy 0.5″ in Δψ and 0.1″ in Δε,
  ≈ 2.4e-6 rad — 1.4e-4°, far inside the 0.001° of an element table);
- ROTk are Vallado's frame rotations (Eq. 3-15, :mod:`ops_replay.core.frames`). The frame
  bias between FK5/J2000 and GCRS (≈ 23 mas) is neglected, like the IAU-2000 corrections.

The lift-off ECI frame of this project is true-of-date when its sidereal angle is GAST; with
GMST its x axis sits the equation of the equinoxes E east of the true equinox
(r_ecef = R3(GMST) r_eci and r_ecef = R3(GAST) r_tod give r_tod = R3(-E) r_eci).
"""

from __future__ import annotations

import numpy as np

from .frames import rot1, rot2, rot3
from .time_systems import calendar_ns_in
from .timescales import (
    ARCSEC_RAD,
    equation_of_equinoxes_rad,
    julian_centuries_j2000,
    mean_obliquity_rad,
    nutation_rad,
)

__all__ = ["eme2000_from_liftoff_matrix", "gcrs_from_tod_matrix", "precession_angles_rad"]


def precession_angles_rad(tt_centuries: float) -> tuple[float, float, float]:
    """(ζ, Θ, z) of the IAU-1976 precession (Vallado 4th ed. Eq. 3-89)."""
    t = tt_centuries
    zeta = (2306.2181 * t + 0.30188 * t * t + 0.017998 * t**3) * ARCSEC_RAD
    theta = (2004.3109 * t - 0.42665 * t * t - 0.041833 * t**3) * ARCSEC_RAD
    z = (2306.2181 * t + 1.09468 * t * t + 0.018203 * t**3) * ARCSEC_RAD
    return zeta, theta, z


def gcrs_from_tod_matrix(tt_centuries: float, equinox_offset_rad: float = 0.0) -> np.ndarray:
    """M with r_GCRS = M r (3×3). ``equinox_offset_rad`` is E when the frame of r has its x
    axis E east of the true equinox (a GMST lift-off frame: E = the equation of the
    equinoxes); 0 for a true-of-date frame."""
    zeta, theta, z = precession_angles_rad(tt_centuries)
    dpsi, deps = nutation_rad(tt_centuries)
    eps_bar = mean_obliquity_rad(tt_centuries)
    p = rot3(zeta) @ rot2(-theta) @ rot3(z)
    n = rot1(-eps_bar) @ rot3(dpsi) @ rot1(eps_bar + deps)
    return p @ n @ rot3(-equinox_offset_rad)


def eme2000_from_liftoff_matrix(liftoff_utc_ns: int, sidereal_angle: str = "gmst") -> np.ndarray:
    """M with r_EME2000 = M r_liftoff_ECI (3×3, constant over a flight: the lift-off frame is
    fixed at lift-off), for a lift-off frame built on ``sidereal_angle`` ("gmst": x axis the
    equation of the equinoxes east of the true equinox; "gast": true of date).

    :func:`gcrs_from_tod_matrix` at T = Julian centuries of TT from J2000.0 at lift-off (TT
    from UTC by the leap-second table, :mod:`ops_replay.core.time_systems`). The IAU-76/80
    reduction ends on the FK5 mean equator and equinox of J2000 — EME2000 — since the frame
    bias to the GCRS (≈ 23 mas) is not applied; what remains is the truncated nutation
    (Meeus' four terms: ≤ 0.5″ in Δψ, 0.1″ in Δε, ≈ 2.4e-6 rad; ≤ 16 m at the 6,600 km of the
    coast, ≤ 72 m at the 30,000 km apogee) and the missing celestial-pole offsets (≤ 0.1 mas).
    """
    if sidereal_angle not in ("gmst", "gast"):
        raise ValueError(f"sidereal angle kind must be 'gmst' or 'gast', got {sidereal_angle!r}")
    tt_ns = int(calendar_ns_in([int(liftoff_utc_ns)], "TT")[0])
    t = julian_centuries_j2000(tt_ns)
    e = equation_of_equinoxes_rad(int(liftoff_utc_ns)) if sidereal_angle == "gmst" else 0.0
    return gcrs_from_tod_matrix(t, e)

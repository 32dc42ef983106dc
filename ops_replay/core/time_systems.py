"""Time systems of the CCSDS navigation data messages (TDM 503.0-B-2 §3.3.2 ``TIME_SYSTEM``,
ODM 502.0-B-3 Annex B): UTC, TAI, GPS, TT, TCG and TDB, converted exactly in integer
nanoseconds where the definition is a constant offset, and to ≈ 30 µs for TDB.

An instant *in scale X* is held as "calendar nanoseconds": the count of nanoseconds since
1970-01-01T00:00:00 read on X's own clock as if every day had 86 400 s (what a CCSDS epoch
string written in X gives when parsed naively). The product's absolute instants are UTC
calendar nanoseconds (``*_utc_ns``, POSIX style: a leap second is not a count of its own).

- TAI − UTC = ΔAT, whole seconds from 1972-01-01 (IERS Bulletin C; table below). UTC before
  1972 (the rubber-second era) is refused: nothing in this product needs it.
- GPS = TAI − 19 s (IS-GPS-200, §3.3.4: GPS time was UTC at 1980-01-06, when ΔAT = 19 s).
- TT = TAI + 32.184 s (IAU 1991 Resolution A4; IERS Conventions 2010 §10.1).
- TCG: TT = TCG − L_G (JD_TCG − 2443144.5003725) · 86400 s, L_G = 6.969290134e-10
  (IAU 2000 Resolution B1.9; IERS Conventions 2010 Eq. 10.1; the constant T0 is
  1977-01-01T00:00:32.184 TT, JD 2443144.5003725).
- TDB ≈ TT + 0.001657 s sin g + 0.000014 s sin 2g, g = 357.53° + 0.98560028° (JD_TT − 2451545)
  (the Explanatory Supplement to the Astronomical Almanac, 3rd ed., Eq. 3.17; USNO Circular 179
  Eq. 2.6): good to ≈ 30 µs, which moves a LEO vehicle by < 0.3 m and a range by far less.

Leap seconds: the table holds every one through 2017-01-01 (ΔAT = 37 s). IERS Bulletin C 70
(July 2025) announced none at the end of December 2025, so the next possible one is at the end
of June 2026: :data:`LEAP_TABLE_VALID_UNTIL_UTC_NS` (2026-07-01) is where the table stops
being a statement of fact. Later epochs are converted with the last ΔAT (37 s); a caller that
writes a product may say so.
"""

from __future__ import annotations

from datetime import date

import numpy as np

NS_PER_S = 1_000_000_000
NS_PER_DAY = 86_400 * NS_PER_S

# (first UTC day of the new ΔAT, ΔAT in s) — IERS Bulletin C / USNO tai-utc.dat.
_LEAPS = (
    (date(1972, 1, 1), 10),
    (date(1972, 7, 1), 11),
    (date(1973, 1, 1), 12),
    (date(1974, 1, 1), 13),
    (date(1975, 1, 1), 14),
    (date(1976, 1, 1), 15),
    (date(1977, 1, 1), 16),
    (date(1978, 1, 1), 17),
    (date(1979, 1, 1), 18),
    (date(1980, 1, 1), 19),
    (date(1981, 7, 1), 20),
    (date(1982, 7, 1), 21),
    (date(1983, 7, 1), 22),
    (date(1985, 7, 1), 23),
    (date(1988, 1, 1), 24),
    (date(1990, 1, 1), 25),
    (date(1991, 1, 1), 26),
    (date(1992, 7, 1), 27),
    (date(1993, 7, 1), 28),
    (date(1994, 7, 1), 29),
    (date(1996, 1, 1), 30),
    (date(1997, 7, 1), 31),
    (date(1999, 1, 1), 32),
    (date(2006, 1, 1), 33),
    (date(2009, 1, 1), 34),
    (date(2012, 7, 1), 35),
    (date(2015, 7, 1), 36),
    (date(2017, 1, 1), 37),
)
_EPOCH_ORDINAL = date(1970, 1, 1).toordinal()
LEAP_UTC_NS = np.array([(d.toordinal() - _EPOCH_ORDINAL) * NS_PER_DAY for d, _ in _LEAPS])
LEAP_DAT_S = np.array([s for _, s in _LEAPS], dtype=np.int64)
UTC_DEFINED_FROM_NS = int(LEAP_UTC_NS[0])  # 1972-01-01T00:00:00 UTC
LEAP_TABLE_VALID_UNTIL_UTC_NS = (date(2026, 7, 1).toordinal() - _EPOCH_ORDINAL) * NS_PER_DAY

TT_MINUS_TAI_NS = 32_184_000_000
TAI_MINUS_GPS_NS = 19 * NS_PER_S
L_G = 6.969290134e-10
JD_UNIX_EPOCH = 2440587.5
JD_TCG_T0 = 2443144.5003725  # 1977-01-01T00:00:32.184 TT (= TCG = TCB there)

TIME_SYSTEMS = ("UTC", "TAI", "GPS", "TT", "TCG", "TDB")


class TimeSystemError(ValueError):
    """An instant the conversion cannot hold (UTC before 1972), or an unknown time system."""


def delta_at_s(utc_ns) -> np.ndarray:
    """TAI − UTC (s, integer) at UTC instants (calendar ns); raises before 1972."""
    t = np.asarray(utc_ns, dtype=np.int64)
    if t.size and int(t.min()) < UTC_DEFINED_FROM_NS:
        raise TimeSystemError("UTC before 1972-01-01 (no whole-second TAI − UTC there)")
    return LEAP_DAT_S[np.searchsorted(LEAP_UTC_NS, t, side="right") - 1]


def _tai_from_utc(utc_ns: np.ndarray) -> np.ndarray:
    return utc_ns + delta_at_s(utc_ns) * NS_PER_S


def _utc_from_tai(tai_ns: np.ndarray) -> np.ndarray:
    # ΔAT at the UTC instant: the TAI instant of each leap is LEAP_UTC_NS + its ΔAT.
    if tai_ns.size and int(tai_ns.min()) < UTC_DEFINED_FROM_NS + int(LEAP_DAT_S[0]) * NS_PER_S:
        raise TimeSystemError("UTC before 1972-01-01 (no whole-second TAI − UTC there)")
    leaps_tai = LEAP_UTC_NS + LEAP_DAT_S * NS_PER_S
    return tai_ns - LEAP_DAT_S[np.searchsorted(leaps_tai, tai_ns, side="right") - 1] * NS_PER_S


def _tt_from_tcg(tcg_ns: np.ndarray) -> np.ndarray:
    jd_tcg = JD_UNIX_EPOCH + tcg_ns / NS_PER_DAY
    return tcg_ns - np.rint(L_G * (jd_tcg - JD_TCG_T0) * NS_PER_DAY).astype(np.int64)


def _tcg_from_tt(tt_ns: np.ndarray) -> np.ndarray:
    # TCG − TT = L_G/(1 − L_G) (JD_TT − T0) · 86400 s (the same relation solved for TCG).
    jd_tt = JD_UNIX_EPOCH + tt_ns / NS_PER_DAY
    k = L_G / (1.0 - L_G)
    return tt_ns + np.rint(k * (jd_tt - JD_TCG_T0) * NS_PER_DAY).astype(np.int64)


def _tdb_minus_tt_ns(tt_ns: np.ndarray) -> np.ndarray:
    g = np.radians(357.53 + 0.98560028 * (JD_UNIX_EPOCH + tt_ns / NS_PER_DAY - 2451545.0))
    return np.rint((0.001657 * np.sin(g) + 0.000014 * np.sin(2.0 * g)) * NS_PER_S).astype(np.int64)


def _tt_from_tdb(tdb_ns: np.ndarray) -> np.ndarray:
    tt = tdb_ns - _tdb_minus_tt_ns(tdb_ns)  # the periodic term changes by < 1e-9 s in 2 ms
    return tdb_ns - _tdb_minus_tt_ns(tt)


def utc_ns_from(calendar_ns, system: str) -> np.ndarray:
    """UTC calendar ns of instants given as calendar ns read in ``system`` (int64 array)."""
    t = np.asarray(calendar_ns, dtype=np.int64)
    if system == "UTC":
        delta_at_s(t)  # refuses pre-1972
        return t
    if system == "TAI":
        return _utc_from_tai(t)
    if system == "GPS":
        return _utc_from_tai(t + TAI_MINUS_GPS_NS)
    if system == "TT":
        return _utc_from_tai(t - TT_MINUS_TAI_NS)
    if system == "TCG":
        return _utc_from_tai(_tt_from_tcg(t) - TT_MINUS_TAI_NS)
    if system == "TDB":
        return _utc_from_tai(_tt_from_tdb(t) - TT_MINUS_TAI_NS)
    raise TimeSystemError(f"time system {system!r}: expected one of {', '.join(TIME_SYSTEMS)}")


def calendar_ns_in(utc_ns, system: str) -> np.ndarray:
    """The inverse of :func:`utc_ns_from`: UTC calendar ns → calendar ns read in ``system``."""
    t = np.asarray(utc_ns, dtype=np.int64)
    if system == "UTC":
        delta_at_s(t)
        return t
    tai = _tai_from_utc(t)
    if system == "TAI":
        return tai
    if system == "GPS":
        return tai - TAI_MINUS_GPS_NS
    tt = tai + TT_MINUS_TAI_NS
    if system == "TT":
        return tt
    if system == "TCG":
        return _tcg_from_tt(tt)
    if system == "TDB":
        return tt + _tdb_minus_tt_ns(tt)
    raise TimeSystemError(f"time system {system!r}: expected one of {', '.join(TIME_SYSTEMS)}")

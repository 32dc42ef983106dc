"""The CCSDS Tracking Data Message (TDM): CCSDS 503.0-B-2 (2020, version 2.0) and 503.0-B-1
(2007, version 1.0), read in KVN and XML, written in KVN and XML as version 2.0.

One parser design for both encodings: a front end per encoding turns the text into the same
stream — header and metadata items ``(keyword, value, line)`` and the tracking data records as
columns ``(keyword, timetag, measurement, line)`` — and one builder validates the stream and
makes the objects. The KVN front end splits the lines with polars string operations (no Python
loop over data lines); the XML front end is expat with small handlers, every DTD refused (so no
entity can be declared, expanded or fetched). The builder parses the timetags and measurements
in bulk and, after a bulk failure, finds the first bad record to name its line.

Values are kept as written, in SI (blue book Table 3-5 units converted): RANGE km → m (``s``
and ``RU`` stay in s and range units: whether a range is round-trip or half round-trip and how
a modulus is resolved are the measurement model's, not the format's), angles deg → rad,
DOPPLER_* km/s → m/s, PRESSURE hPa → Pa, RHUMIDITY % → 1, STEC TECU → electrons/m²;
frequencies (Hz), rates (Hz/s), clock (s, s/s), delays (s), tropo (m), dBW, dBHz, counts and
magnitudes unchanged. Powers of ten are applied to the decimal text (``80452.7542`` km is the
double nearest 80452754.2 m, exactly), so a write → read round trip is bit-exact for every
value but the angles (≤ 1 ulp where no double maps exactly). Timetags become integer UTC
calendar ns through :mod:`ops_replay.core.time_systems` (UTC, TAI, GPS, TT, TCG, TDB).

Strictness (each a one-line :class:`~ops_replay.ccsds.common.CcsdsError`: file, line,
keyword; exit 2): unknown header, metadata or data keyword; indexed keyword beyond n = 5; a
data keyword absent from DATA_TYPES where DATA_TYPES is given; a missing TIME_SYSTEM or
participant; a time system that cannot be converted; an unknown unit or enumeration value; a
PATH that is not comma-separated participant indices without blanks (503.0-B-2 Table 3-3); a
CORRECTION_* without CORRECTIONS_APPLIED; NaN, Inf, or a number that overflows; a timetag not
in ASCII time code A or B, or before 1972 (UTC has no whole-second TAI − UTC there), or after
2261 (int64 ns); records of one keyword out of chronological order or repeated (3.4.10-11); an
empty data section; a truncated message (no META_STOP / DATA_STOP, unclosed XML). Lenient,
because Orekit's and the blue book's own examples need it: tabs as blanks, lines over 254
characters, angles outside [−180, 360), keywords of 2.0 in a 1.0 message, keywords in any
order, comments anywhere within a section.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path
from xml.parsers import expat
from xml.sax.saxutils import escape, quoteattr

import numpy as np
import polars as pl

from ..core.time_systems import TIME_SYSTEMS, TimeSystemError, calendar_ns_in, utc_ns_from
from .common import CcsdsError, ccsds_error, parse_epoch, read_message, shown

__all__ = [
    "DATA_KEYWORDS",
    "METADATA_KEYWORDS",
    "Tdm",
    "TdmObservations",
    "TdmSegment",
    "data_units",
    "format_tdm",
    "make_segment",
    "parse_tdm",
    "read_tdm",
]

# --------------------------------------------------------------------------------------------
# Keywords and units (503.0-B-2 Tables 3-2, 3-3, 3-5)

_N = (1, 2, 3, 4, 5)
"""The indices of PARTICIPANT_n and of every indexed keyword (Table 3-3: max index 5)."""

# keyword → (unit in the file, unit of the value held, scaling): scaling is a power of ten
# applied to the decimal text (int) or "deg" (degrees → radians).
_UNITS: dict[str, tuple[str, str, int | str]] = {
    "ANGLE_1": ("deg", "rad", "deg"),
    "ANGLE_2": ("deg", "rad", "deg"),
    "CARRIER_POWER": ("dBW", "dBW", 0),
    "CLOCK_BIAS": ("s", "s", 0),
    "CLOCK_DRIFT": ("s/s", "s/s", 0),
    "DOPPLER_COUNT": ("1", "1", 0),
    "DOPPLER_INSTANTANEOUS": ("km/s", "m/s", 3),
    "DOPPLER_INTEGRATED": ("km/s", "m/s", 3),
    "DOR": ("s", "s", 0),
    "MAG": ("1", "1", 0),
    "PC_N0": ("dBHz", "dBHz", 0),
    "PR_N0": ("dBHz", "dBHz", 0),
    "PRESSURE": ("hPa", "Pa", 2),
    "RANGE": ("km", "m", 3),  # the default RANGE_UNITS; see _range_unit
    "RCS": ("m**2", "m^2", 0),
    "RECEIVE_FREQ": ("Hz", "Hz", 0),
    "RHUMIDITY": ("%", "1", -2),
    "STEC": ("TECU", "1/m^2", 16),
    "TEMPERATURE": ("K", "K", 0),
    "TROPO_DRY": ("m", "m", 0),
    "TROPO_WET": ("m", "m", 0),
    "VLBI_DELAY": ("s", "s", 0),
}
for _n in _N:
    _UNITS[f"RECEIVE_FREQ_{_n}"] = ("Hz", "Hz", 0)
    _UNITS[f"TRANSMIT_FREQ_{_n}"] = ("Hz", "Hz", 0)
    _UNITS[f"TRANSMIT_FREQ_RATE_{_n}"] = ("Hz/s", "Hz/s", 0)
    _UNITS[f"RECEIVE_PHASE_CT_{_n}"] = ("1", "1", 0)
    _UNITS[f"TRANSMIT_PHASE_CT_{_n}"] = ("1", "1", 0)

DATA_KEYWORDS = frozenset(_UNITS)
"""Every data keyword of 503.0-B-2 Table 3-5 (1.0's are a subset)."""

_RANGE_UNITS = {"KM": ("km", "m", 3), "S": ("s", "s", 0), "RU": ("RU", "RU", 0)}

_CORRECTIONS = (
    "CORRECTION_ANGLE_1",
    "CORRECTION_ANGLE_2",
    "CORRECTION_DOPPLER",
    "CORRECTION_MAG",
    "CORRECTION_RANGE",
    "CORRECTION_RCS",
    "CORRECTION_RECEIVE",
    "CORRECTION_TRANSMIT",
    "CORRECTION_ABERRATION_YEARLY",
    "CORRECTION_ABERRATION_DIURNAL",
)
# the data keyword whose units each correction takes ("Units for the correction shall be the
# same as those for the applicable observable", Table 3-3); aberrations are angles.
_CORRECTION_OF = {
    "CORRECTION_ANGLE_1": "ANGLE_1",
    "CORRECTION_ANGLE_2": "ANGLE_2",
    "CORRECTION_DOPPLER": "DOPPLER_INSTANTANEOUS",
    "CORRECTION_MAG": "MAG",
    "CORRECTION_RANGE": "RANGE",
    "CORRECTION_RCS": "RCS",
    "CORRECTION_RECEIVE": "RECEIVE_FREQ",
    "CORRECTION_TRANSMIT": "TRANSMIT_FREQ_1",
    "CORRECTION_ABERRATION_YEARLY": "ANGLE_1",
    "CORRECTION_ABERRATION_DIURNAL": "ANGLE_1",
}

_ENUMS = {
    "MODE": ("SEQUENTIAL", "SINGLE_DIFF"),
    "TIMETAG_REF": ("TRANSMIT", "RECEIVE"),
    "INTEGRATION_REF": ("START", "MIDDLE", "END"),
    "RANGE_MODE": ("COHERENT", "CONSTANT", "ONE_WAY"),
    "RANGE_UNITS": ("km", "s", "RU"),
    "ANGLE_TYPE": ("AZEL", "RADEC", "XEYN", "XSYE"),
    "DOPPLER_COUNT_ROLLOVER": ("YES", "NO"),
    "DATA_QUALITY": ("RAW", "VALIDATED", "DEGRADED"),
    "CORRECTIONS_APPLIED": ("YES", "NO"),
}

# Table 3-3 in its order (the order the writer uses) → the kind of value.
_META_KINDS: dict[str, str] = {"TRACK_ID": "text", "DATA_TYPES": "data_types"}
_META_KINDS |= {"TIME_SYSTEM": "time_system", "START_TIME": "epoch", "STOP_TIME": "epoch"}
_META_KINDS |= {f"PARTICIPANT_{n}": "text" for n in _N}
_META_KINDS |= {"MODE": "enum", "PATH": "path", "PATH_1": "path", "PATH_2": "path"}
_META_KINDS |= {f"EPHEMERIS_NAME_{n}": "text" for n in _N}
_META_KINDS |= {
    "TRANSMIT_BAND": "text",
    "RECEIVE_BAND": "text",
    "TURNAROUND_NUMERATOR": "int",
    "TURNAROUND_DENOMINATOR": "int",
    "TIMETAG_REF": "enum",
    "INTEGRATION_INTERVAL": "positive",
    "INTEGRATION_REF": "enum",
    "FREQ_OFFSET": "float",
    "RANGE_MODE": "enum",
    "RANGE_MODULUS": "non-negative",
    "RANGE_UNITS": "enum",
    "ANGLE_TYPE": "enum",
    "REFERENCE_FRAME": "text",
    "INTERPOLATION": "text",
    "INTERPOLATION_DEGREE": "positive int",
    "DOPPLER_COUNT_BIAS": "float",
    "DOPPLER_COUNT_SCALE": "positive int",
    "DOPPLER_COUNT_ROLLOVER": "enum",
}
_META_KINDS |= {f"TRANSMIT_DELAY_{n}": "non-negative" for n in _N}
_META_KINDS |= {f"RECEIVE_DELAY_{n}": "non-negative" for n in _N}
_META_KINDS |= {"DATA_QUALITY": "enum"}
_META_KINDS |= {c: "float" for c in _CORRECTIONS}
_META_KINDS |= {"CORRECTIONS_APPLIED": "enum"}

METADATA_KEYWORDS = tuple(_META_KINDS)
"""Every metadata keyword of 503.0-B-2 Table 3-3, in the table's order."""

_HEADER_KEYWORDS = ("CREATION_DATE", "ORIGINATOR", "MESSAGE_ID")
_VERSIONS = ("1.0", "2.0")

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_INTEGER = re.compile(r"[+-]?\d+", re.ASCII)
_PATH = re.compile(r"\d+(?:,\d+)+", re.ASCII)
_EPOCH_RX = r"^\d{4}-(?:\d{2}-\d{2}|\d{3})T(?:[01]\d|2[0-3]):[0-5]\d:[0-5]\d(?:\.\d+)?Z?$"
_EPOCH_FIRST_YEAR = 1972  # UTC before 1972 has no whole-second TAI − UTC (time_systems)
_EPOCH_LAST_YEAR = 2261  # int64 ns since 1970 end in April 2262
_INDEXED_STEMS = (
    "PARTICIPANT_",
    "EPHEMERIS_NAME_",
    "TRANSMIT_DELAY_",
    "RECEIVE_DELAY_",
    "RECEIVE_FREQ_",
    "TRANSMIT_FREQ_RATE_",
    "TRANSMIT_FREQ_",
    "RECEIVE_PHASE_CT_",
    "TRANSMIT_PHASE_CT_",
)


def _err(source: str, line: int | None, keyword: str | None, what: str) -> CcsdsError:
    """:func:`ccsds_error`, remembering the line (the builder raises the earliest defect)."""
    error = ccsds_error(source, line, keyword, what)
    error.tdm_line = line or 0  # type: ignore[attr-defined]
    return error


def _line_of(error: CcsdsError) -> int:
    return getattr(error, "tdm_line", 0)


def data_units(keyword: str, range_units: str | None = None) -> tuple[str, str]:
    """``(unit in the file, unit of the value held)`` of a data keyword: RANGE per
    ``range_units`` (None: the blue book's default km)."""
    if keyword == "RANGE":
        file_unit, si_unit, _ = _range_unit(range_units)
        return file_unit, si_unit
    file_unit, si_unit, _ = _UNITS[keyword]
    return file_unit, si_unit


def _range_unit(range_units: str | None) -> tuple[str, str, int]:
    return _RANGE_UNITS[(range_units or "km").upper()]


def _scaling(keyword: str, range_units: str | None) -> int | str:
    if keyword == "RANGE":
        return _range_unit(range_units)[2]
    return _UNITS[keyword][2]


def _unknown_keyword_text(keyword: str, where: str) -> str:
    for stem in _INDEXED_STEMS:
        if keyword.startswith(stem) and keyword[len(stem) :].isdigit():
            return f"unknown {where} keyword: the blue book's indices n are 1–5 (Table 3-3)"
    return f"unknown {where} keyword (CCSDS 503.0-B-2 Table {_TABLE[where]})"


_TABLE = {"header": "3-2", "metadata": "3-3", "data": "3-5"}

# --------------------------------------------------------------------------------------------
# The objects


@dataclass(frozen=True, eq=False)
class TdmObservations:
    """All the tracking data records of one segment, columnar, in file order."""

    keyword: np.ndarray
    """(K,) str: the data keyword, e.g. ``RANGE``, ``ANGLE_1``, ``RECEIVE_FREQ_2``."""
    epoch_utc_ns: np.ndarray
    """(K,) int64: the timetag converted from the segment's TIME_SYSTEM to UTC calendar ns."""
    value: np.ndarray
    """(K,) float64: the measurement in SI as written (see the module docstring)."""
    unit: np.ndarray
    """(K,) str: the unit of ``value`` (``m``, ``s``, ``RU``, ``rad``, ``m/s``, ``Hz``, ``1``…)."""
    line: np.ndarray
    """(K,) int32: the source line (1-based) of each record (XML: the data element's line)."""

    def __post_init__(self) -> None:
        kw = np.asarray(self.keyword, dtype=np.str_)
        n = kw.shape[0] if kw.ndim == 1 else -1
        columns = {
            "keyword": kw,
            "epoch_utc_ns": np.asarray(self.epoch_utc_ns, dtype=np.int64),
            "value": np.asarray(self.value, dtype=np.float64),
            "unit": np.asarray(self.unit, dtype=np.str_),
            "line": np.asarray(self.line, dtype=np.int32),
        }
        for name, arr in columns.items():
            if arr.ndim != 1 or arr.shape[0] != n:
                raise ValueError(f"TdmObservations.{name}: expected shape ({n},), got {arr.shape}")
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.keyword.shape[0])

    def of(self, keyword: str) -> tuple[np.ndarray, np.ndarray]:
        """``(epoch_utc_ns, value)`` of one keyword, in file order."""
        mask = self.keyword == keyword
        return self.epoch_utc_ns[mask], self.value[mask]

    def equals(self, other: TdmObservations) -> bool:
        """Same keywords, epochs, values (bit for bit) and units; lines are not compared."""
        return (
            len(self) == len(other)
            and bool(np.array_equal(self.keyword, other.keyword))
            and bool(np.array_equal(self.epoch_utc_ns, other.epoch_utc_ns))
            and bool(np.array_equal(self.value, other.value))
            and bool(np.array_equal(self.unit, other.unit))
        )

    @classmethod
    def empty(cls) -> TdmObservations:
        return cls(np.array([], np.str_), [], [], np.array([], np.str_), [])


@dataclass(frozen=True)
class TdmSegment:
    """One metadata section and its data section."""

    metadata: dict[str, str]
    """Every metadata keyword as written (keys upper case, values stripped); no defaults."""
    comments: list[str]
    """The metadata comments, then the data comments."""
    time_system: str
    participants: dict[int, str]
    """PARTICIPANT_n by n."""
    path: tuple[int, ...] | None
    path_1: tuple[int, ...] | None
    path_2: tuple[int, ...] | None
    range_units: str | None
    """``km``, ``s`` or ``RU`` as given, or None (the blue book's default km applies)."""
    range_modulus: float | None
    """In the unit of the RANGE values held (m when km; s; RU); None when not given (the
    blue book's default 0, i.e. not ambiguous)."""
    corrections: dict[str, float]
    """CORRECTION_* in SI like the data they correct (angles rad, Doppler m/s, range as RANGE)."""
    corrections_applied: bool | None
    observations: TdmObservations
    line: int
    """The line of META_START (KVN) or ``<segment>`` (XML)."""


@dataclass(frozen=True)
class Tdm:
    """A Tracking Data Message."""

    source: str
    """The file path, or ``<text>``."""
    encoding: str
    """``KVN`` or ``XML``."""
    version: str
    """CCSDS_TDM_VERS as written."""
    header: dict[str, str]
    """CREATION_DATE, ORIGINATOR, MESSAGE_ID, as written."""
    comments: list[str]
    """The header comments."""
    segments: list[TdmSegment]


# --------------------------------------------------------------------------------------------
# Reading


def read_tdm(path: Path | str) -> Tdm:
    """A TDM file, KVN or XML (told apart from the content)."""
    return parse_tdm(read_message(path), str(path))


def parse_tdm(text: str, source: str = "<text>") -> Tdm:
    """A TDM from its text; ``source`` names it in errors."""
    text = text.removeprefix("\ufeff")
    head = text.lstrip()
    if head.startswith("<"):
        stream = _xml_stream(text, source)
    elif head.startswith("CCSDS_TDM_VERS"):
        stream = _kvn_stream(text, source)
    else:
        first = head.split("\n", 1)[0].strip()
        line = text[: len(text) - len(head)].count("\n") + 1
        what = first.split("=", 1)[0].strip() or None
        raise _err(
            source,
            line,
            what,
            "expected a TDM: 'CCSDS_TDM_VERS = …' (KVN) or an XML <tdm> as the first line",
        )
    return _build(stream, source)


@dataclass
class _RawSegment:
    """One segment of the stream: metadata items and the range of its data records."""

    line: int
    meta: list[tuple[str, str, int]]
    meta_comments: list[str]
    meta_end_line: int
    data_comments: list[str]
    data_end_line: int
    rows: tuple[int, int] = (0, 0)


@dataclass
class _Stream:
    """What a front end hands the builder: the same for KVN and XML."""

    encoding: str
    version: str
    version_line: int
    header: list[tuple[str, str, int]]
    header_comments: list[str]
    header_end_line: int
    segments: list[_RawSegment]
    keyword: pl.Series  # String, null where the record could not be split (KVN)
    timetag: pl.Series  # String
    measurement: pl.Series  # String
    line: np.ndarray  # int32
    raw: pl.Series | None = None  # KVN: the record line, for diagnoses
    pending: CcsdsError | None = None
    """A defect the front end found: the stream holds what precedes it, and the builder
    raises whichever defect comes first in the file."""


# ---- KVN front end


def _normalise_newlines(text: str) -> str:
    if "\r" not in text:
        return text
    # 4.2.11: CR, LF, CR LF or LF CR end a line.
    return text.replace("\r\n", "\n").replace("\n\r", "\n").replace("\r", "\n")


def _is_comment(line: str) -> bool:
    return line == "COMMENT" or (line.startswith("COMMENT") and line[7] in " \t")


def _comment_text(line: str) -> str:
    return line[7:].strip()


def _kv(line: str, lineno: int, source: str, where: str) -> tuple[str, str]:
    key, eq, value = line.partition("=")
    key = key.strip()
    if not eq:
        raise _err(
            source,
            lineno,
            key.split()[0] if key.split() else None,
            f"expected 'KEYWORD = value' in the {where} (got {shown(line)})",
        )
    value = value.strip()
    if not value:
        raise _err(source, lineno, key, "empty value (503.0-B-2 4.3.1)")
    return key, value


def _kvn_stream(text: str, source: str) -> _Stream:
    text = _normalise_newlines(text)
    st = pl.Series("l", [text], dtype=pl.String).str.split("\n").explode().str.strip_chars()
    n = len(st)
    nonblank = (st.str.len_bytes() > 0).to_numpy()
    midx = np.flatnonzero(st.is_in(["META_START", "META_STOP", "DATA_START", "DATA_STOP"]))
    mnames = st.gather(midx).to_list() if len(midx) else []

    # the header: everything before the first META_START
    h_end = int(midx[0]) if len(midx) else n
    header_lines = st.slice(0, h_end).to_list()
    version, version_line = "", 0
    header: list[tuple[str, str, int]] = []
    hcomments: list[str] = []
    for i, ln in enumerate(header_lines):
        if not ln:
            continue
        if not version_line:
            key, value = _kv(ln, i + 1, source, "header")
            if key != "CCSDS_TDM_VERS":
                raise _err(source, i + 1, key, "expected CCSDS_TDM_VERS first (3.2.1)")
            version, version_line = value, i + 1
        elif _is_comment(ln):
            hcomments.append(_comment_text(ln))
        else:
            header.append((*_kv(ln, i + 1, source, "header"), i + 1))

    # the sections: META_START META_STOP DATA_START DATA_STOP, again and again. A defect
    # past the header is kept pending: the segments before it are still checked, and the
    # builder raises whichever defect comes first in the file.
    pending: list = [None]

    def defer(error: CcsdsError) -> None:
        if pending[0] is None or _line_of(error) < _line_of(pending[0]):
            pending[0] = error

    if not len(midx):
        raise _err(source, n, "META_START", "no segment: expected META_START … DATA_STOP")
    order = ("META_START", "META_STOP", "DATA_START", "DATA_STOP")
    complete = len(midx) // 4
    for k, (row, name) in enumerate(zip(midx.tolist(), mnames, strict=True)):
        expected = order[k % 4]
        if name != expected:
            opened = f" (the {order[(k - 1) % 4]} at line {int(midx[k - 1]) + 1} is not closed)"
            defer(_err(source, row + 1, name, f"expected {expected} here{opened if k % 4 else ''}"))
            complete = k // 4
            break
    else:
        if len(midx) % 4:
            last = int(midx[-1])
            missing = order[len(midx) % 4]
            defer(
                _err(
                    source,
                    last + 1,
                    missing,
                    f"missing: the {mnames[-1]} at line {last + 1} is never followed by "
                    f"{missing} (a truncated message?)",
                )
            )
    quads = midx[: 4 * complete].reshape(-1, 4)

    # nothing but blank lines between the sections
    after = int(midx[4 * complete]) if 4 * complete < len(midx) else n
    gaps = [(int(q[1]) + 1, int(q[2])) for q in quads]
    gaps += [(int(quads[i][3]) + 1, int(quads[i + 1][0])) for i in range(len(quads) - 1)]
    gaps.append((int(quads[-1][3]) + 1 if len(quads) else h_end, after))
    for a, b in gaps:
        bad = np.flatnonzero(nonblank[a:b])
        if len(bad):
            row = a + int(bad[0])
            ln = st[row]
            defer(
                _err(
                    source,
                    row + 1,
                    re.split(r"[\s=]", ln, maxsplit=1)[0],
                    "outside any section: between sections only blank lines may appear",
                )
            )

    segments: list[_RawSegment] = []
    for q in quads:
        ms, me, _ds, de = (int(x) for x in q)
        meta: list[tuple[str, str, int]] = []
        mcomments: list[str] = []
        for i, ln in enumerate(st.slice(ms + 1, me - ms - 1).to_list(), start=ms + 2):
            if not ln:
                continue
            if _is_comment(ln):
                mcomments.append(_comment_text(ln))
            else:
                try:
                    meta.append((*_kv(ln, i, source, "metadata"), i))
                except CcsdsError as error:
                    defer(error)
        segments.append(_RawSegment(ms + 1, meta, mcomments, me + 1, [], de + 1))

    # the data records, all segments at once
    step = np.zeros(n + 1, np.int32)
    np.add.at(step, quads[:, 2] + 1, 1)
    np.add.at(step, quads[:, 3], -1)
    rows = np.flatnonzero((np.cumsum(step[:n]) > 0) & nonblank)
    if pending[0] is not None:
        rows = rows[rows + 1 < _line_of(pending[0])]
    data = st.gather(rows)
    candidates = np.flatnonzero(data.str.starts_with("COMMENT").to_numpy())
    comment_rows = [int(c) for c in candidates if _is_comment(data[int(c)])]
    if comment_rows:
        seg_of = np.searchsorted(quads[:, 2], rows[comment_rows], side="right") - 1
        for c, s in zip(comment_rows, seg_of.tolist(), strict=True):
            segments[s].data_comments.append(_comment_text(data[c]))
        keep = np.ones(len(rows), bool)
        keep[comment_rows] = False
        rows = rows[keep]
        data = data.filter(pl.Series(keep))
    bounds = np.searchsorted(rows, quads[:, 2])
    for s, seg in enumerate(segments):
        seg.rows = (int(bounds[s]), int(bounds[s + 1]) if s + 1 < len(segments) else len(rows))

    frame = (
        pl.LazyFrame({"l": data})
        .select(
            (pl.col("l").str.replace_all("\t", " ", literal=True) if "\t" in text else pl.col("l"))
            .str.splitn("=", 2)
            .alias("a")
        )
        .select(
            pl.col("a").struct.field("field_0").str.strip_chars_end().alias("k"),
            pl.col("a")
            .struct.field("field_1")
            .str.strip_chars_start()
            .str.splitn(" ", 2)
            .alias("b"),
        )
        .select(
            "k",
            pl.col("b").struct.field("field_0").alias("e"),
            pl.col("b").struct.field("field_1").str.strip_chars_start().alias("v"),
        )
        .collect()
    )
    keyword = frame["k"]
    bad_split = frame["v"].is_null()
    if bad_split.any():
        keyword = keyword.scatter(np.flatnonzero(bad_split.to_numpy()), None)
    return _Stream(
        "KVN",
        version,
        version_line,
        header,
        hcomments,
        h_end + 1,
        segments,
        keyword,
        frame["e"],
        frame["v"],
        (rows + 1).astype(np.int32),
        data,
        pending[0],
    )


# ---- XML front end


class _XmlRefused(Exception):
    pass


_XML_TRUNCATED = {
    expat.errors.codes[expat.errors.XML_ERROR_NO_ELEMENTS],
    expat.errors.codes[expat.errors.XML_ERROR_UNCLOSED_TOKEN],
    expat.errors.codes[expat.errors.XML_ERROR_PARTIAL_CHAR],
}
_XML_PARENT = {
    "tdm": None,
    "header": "tdm",
    "body": "tdm",
    "segment": "body",
    "metadata": "segment",
    "data": "segment",
}


def _xml_stream(text: str, source: str) -> _Stream:
    """The XML front end: expat, small handlers (the hot path is the observations'), every
    DTD refused. Each leaf element's text and line go into the same stream as KVN's."""
    p = expat.ParserCreate("UTF-8")
    p.buffer_text = True
    p.buffer_size = 1 << 16

    def refuse_dtd(*_args) -> None:
        raise _XmlRefused("a DOCTYPE (DTD): refused, so that no entity is declared or fetched")

    p.StartDoctypeDeclHandler = refuse_dtd
    p.EntityDeclHandler = refuse_dtd
    p.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)

    chunks: list[str] = []
    p.CharacterDataHandler = chunks.append
    ctx: list[str] = []  # the open structural elements
    info = {"version": "", "version_line": 0, "header_end": 0, "header": 0, "body": 0}
    header: list[tuple[str, str, int]] = []
    hcomments: list[str] = []
    segments: list[_RawSegment] = []
    kw: list[str] = []
    ep: list[str] = []
    val: list[str] = []
    lines: list[int] = []
    leaf: str | None = None  # the open text element
    leaf_line = 0
    in_obs = False
    obs_epoch: str | None = None
    obs_key: str | None = None
    obs_value = ""
    obs_line = 0

    def err(keyword: str | None, what: str, line: int = 0) -> CcsdsError:
        return _err(source, line or p.CurrentLineNumber, keyword, what)

    def junk(where: str) -> None:
        t = chunks[0] if len(chunks) == 1 else "".join(chunks)
        chunks.clear()
        if t and not t.isspace():
            raise err(where, f"unexpected text {shown(t.strip())}")

    def structural_start(name: str, attrs: dict, parent: str | None) -> None:
        if name not in _XML_PARENT or _XML_PARENT[name] != parent:
            inside = f"<{parent}>" if parent else "the document"
            raise err(name, f"unexpected element in {inside} (503.0-B-2 section 5)")
        line = p.CurrentLineNumber
        if name == "tdm":
            version = attrs.get("version")
            if version is None:
                raise err("CCSDS_TDM_VERS", "the <tdm> element has no version attribute")
            ident = attrs.get("id", "CCSDS_TDM_VERS")
            if ident != "CCSDS_TDM_VERS":
                raise err("id", f'expected id="CCSDS_TDM_VERS" (got {shown(ident)})')
            info["version"], info["version_line"] = version.strip(), line
        elif name in ("header", "body"):
            if info[name] or (name == "header" and info["body"]):
                raise err(name, "expected one <header>, then one <body>")
            info[name] = line
        elif name == "segment":
            if not info["header_end"]:
                raise err("header", "no <header> before the first <segment>")
            segments.append(_RawSegment(line, [], [], 0, [], 0, (len(kw), len(kw))))
        elif name == "metadata" and segments[-1].meta_end_line:
            raise err(name, "a second <metadata> in one <segment>")
        elif name == "data" and (not segments[-1].meta_end_line or segments[-1].data_end_line):
            raise err(name, "expected one <metadata>, then one <data> in a <segment>")

    def structural_end(name: str) -> None:
        line = p.CurrentLineNumber
        if name == "header":
            info["header_end"] = line
        elif name == "metadata":
            segments[-1].meta_end_line = line
        elif name == "data":
            segments[-1].data_end_line = line
            segments[-1].rows = (segments[-1].rows[0], len(kw))
        elif name == "segment" and not segments[-1].data_end_line:
            raise err("data", "a <segment> without <data>")
        elif name == "body" and not segments:
            raise err("segment", "no <segment> in the <body>")
        elif name == "tdm" and not info["body"]:
            raise err("body", "no <body>")

    def start(name: str, attrs: dict) -> None:
        nonlocal leaf, leaf_line, in_obs, obs_epoch, obs_key
        if ":" in name:
            name = name.rpartition(":")[2]
        if leaf is not None:
            raise err(name, f"an element inside <{leaf}>, which holds only text")
        if chunks:
            junk("observation" if in_obs else (ctx[-1] if ctx else "tdm"))
        if in_obs:  # the hot path: EPOCH, then the measurement
            if name == "EPOCH":
                if obs_epoch is not None or obs_key is not None:
                    raise err("EPOCH", "a second <EPOCH>, or one after the measurement")
            elif obs_epoch is None:
                raise err(name, "no <EPOCH> before it in this <observation> (5.3.8.2)")
            elif obs_key is not None:
                raise err(name, "a second measurement in one <observation> (5.3.8.2)")
            else:
                leaf_line = p.CurrentLineNumber
            leaf = name
            return
        parent = ctx[-1] if ctx else None
        if parent == "data":
            if name == "observation":
                in_obs, obs_epoch, obs_key = True, None, None
                return
            if name != "COMMENT":
                raise err(name, "unexpected element in <data>: COMMENT or observation only")
        if parent in ("header", "metadata", "data"):
            leaf, leaf_line = name, p.CurrentLineNumber
            return
        structural_start(name, attrs, parent)
        ctx.append(name)

    def end(_name: str) -> None:
        nonlocal leaf, in_obs, obs_epoch, obs_key, obs_value, obs_line
        if leaf is not None:
            t = (chunks[0] if len(chunks) == 1 else "".join(chunks)).strip()
            chunks.clear()
            if in_obs:
                if leaf == "EPOCH":
                    obs_epoch = t
                else:
                    obs_key, obs_value, obs_line = leaf, t, leaf_line
            elif leaf == "COMMENT":
                parent = ctx[-1]
                if parent == "header":
                    hcomments.append(t)
                elif parent == "metadata":
                    segments[-1].meta_comments.append(t)
                else:
                    segments[-1].data_comments.append(t)
            elif not t:
                raise err(leaf, "empty value (503.0-B-2 4.3.1)", leaf_line)
            else:
                (header if ctx[-1] == "header" else segments[-1].meta).append((leaf, t, leaf_line))
            leaf = None
            return
        if chunks:
            junk("observation" if in_obs else ctx[-1])
        if in_obs:
            if obs_key is None:
                what = "without a measurement" if obs_epoch is not None else "without <EPOCH>"
                raise err("observation", f"an <observation> {what} (5.3.8.2)")
            kw.append(obs_key)
            ep.append(obs_epoch)  # type: ignore[arg-type]
            val.append(obs_value)
            lines.append(obs_line)
            in_obs = False
            return
        structural_end(ctx.pop())

    p.StartElementHandler = start
    p.EndElementHandler = end
    pending: CcsdsError | None = None
    try:
        p.Parse(text.encode("utf-8"), True)
    except CcsdsError as e:
        pending = e
    except expat.ExpatError as e:
        what = f"malformed XML: {expat.ErrorString(e.code)}"
        open_element = leaf or (ctx[-1] if ctx else None)
        if e.code in _XML_TRUNCATED and open_element:
            what += f" (<{open_element}> is not closed: a truncated message?)"
        pending = _err(source, e.lineno, open_element, what)
    except _XmlRefused as e:
        pending = _err(source, p.CurrentLineNumber, None, f"XML refused: {e}")
    if pending is not None:
        if not info["header_end"]:
            raise pending  # nothing before it to check
        if segments and not segments[-1].data_end_line:  # the records read so far
            segments[-1].rows = (segments[-1].rows[0], len(kw))
    return _Stream(
        "XML",
        info["version"],
        info["version_line"],
        header,
        hcomments,
        info["header_end"],
        segments,
        pl.Series("k", kw, dtype=pl.String),
        pl.Series("e", ep, dtype=pl.String),
        pl.Series("v", val, dtype=pl.String),
        np.asarray(lines, dtype=np.int32),
        pending=pending,
    )


# ---- the builder


def _number(text: str, source: str, line: int, key: str, kind: str = "float") -> float:
    if kind.endswith("int"):
        if not _INTEGER.fullmatch(text):
            raise _err(source, line, key, f"expected an integer (got {shown(text)})")
        value = float(int(text))
        if not -(2**31) <= int(text) < 2**31:
            raise _err(source, line, key, f"{text} is outside the 4-byte integers (4.3.2)")
    else:
        if not _NUMBER.fullmatch(text):
            what = "NaN or Inf is not a TDM value (4.3.5)" if _nan_or_inf(text) else ""
            raise _err(source, line, key, what or f"expected a number (got {shown(text)})")
        value = float(text)
        if not math.isfinite(value):
            raise _err(source, line, key, f"{text} overflows a double (4.3.5)")
    if kind.startswith("positive") and not value > 0:
        raise _err(source, line, key, f"expected a positive value (got {text})")
    if kind == "non-negative" and value < 0:
        raise _err(source, line, key, f"expected a value ≥ 0 (got {text})")
    return value


def _nan_or_inf(text: str) -> bool:
    t = text.strip().lstrip("+-").lower()
    return t in ("nan", "inf", "infinity")


def _scaled(text: str, scaling: int | str) -> float:
    """A decimal text in the file's unit → the value held (powers of ten on the decimal)."""
    if scaling == "deg":
        return float(np.radians(float(text)))
    if scaling == 0:
        return float(text)
    return float(Decimal(text).scaleb(scaling))


def _header(stream: _Stream, source: str) -> dict[str, str]:
    version = stream.version
    try:
        ok = f"{float(version):.1f}" in _VERSIONS and _NUMBER.fullmatch(version)
    except ValueError:
        ok = False
    if not ok:
        raise _err(
            source,
            stream.version_line,
            "CCSDS_TDM_VERS",
            f"expected 1.0 or 2.0 (got {shown(version)})",
        )
    header: dict[str, str] = {}
    lines: dict[str, int] = {}
    for key, value, line in stream.header:
        if key not in _HEADER_KEYWORDS:
            raise _err(source, line, key, _unknown_keyword_text(key, "header"))
        if key in header:
            raise _err(source, line, key, f"given twice (first at line {lines[key]})")
        if key == "CREATION_DATE":
            try:
                parse_epoch(value)
            except ValueError as e:
                raise _err(source, line, key, str(e)) from None
        header[key], lines[key] = value, line
    for key in ("CREATION_DATE", "ORIGINATOR"):
        if key not in header:
            raise _err(
                source, stream.header_end_line, key, "missing from the header (mandatory, 3.2)"
            )
    return header


@dataclass
class _Meta:
    """A segment's metadata, validated: what the builder and the writer need."""

    metadata: dict[str, str]
    lines: dict[str, int]
    time_system: str
    participants: dict[int, str]
    paths: dict[str, tuple[int, ...] | None]
    range_units: str | None
    range_modulus: float | None
    corrections: dict[str, float]
    corrections_applied: bool | None
    data_types: frozenset[str] | None


def _metadata(
    items: Iterable[tuple[str, str, int]], source: str, line: int, end_line: int
) -> _Meta:
    metadata: dict[str, str] = {}
    lines: dict[str, int] = {}
    for key, value, ln in items:
        if key not in _META_KINDS:
            raise _err(source, ln, key, _unknown_keyword_text(key, "metadata"))
        if key in metadata:
            raise _err(source, ln, key, f"given twice (first at line {lines[key]})")
        if not value or "\n" in value or "\r" in value:
            raise _err(source, ln, key, "expected a value on one line (503.0-B-2 4.3.1)")
        metadata[key], lines[key] = value, ln

    def fail(key: str, what: str) -> CcsdsError:
        return _err(source, lines.get(key, end_line), key, what)

    for key, value in metadata.items():
        kind = _META_KINDS[key]
        if kind in ("float", "int", "positive", "non-negative", "positive int"):
            _number(value, source, lines[key], key, kind)
        elif kind == "epoch":
            try:
                parse_epoch(value)
            except ValueError as e:
                raise fail(key, str(e)) from None
        elif kind == "enum":
            allowed = _ENUMS[key]
            if value.upper() not in (a.upper() for a in allowed):
                raise fail(key, f"expected one of {', '.join(allowed)} (got {shown(value)})")
        elif kind == "path" and not _PATH.fullmatch(value):
            raise fail(
                key,
                "expected participant indices separated by commas, with no blanks, e.g. 1,2,1 "
                f"(Table 3-3; got {shown(value)})",
            )
        elif kind == "data_types":
            for item in value.split(","):
                if item.strip() not in DATA_KEYWORDS:
                    raise fail(key, f"{shown(item.strip())} is not a data keyword (Table 3-5)")

    if "TIME_SYSTEM" not in metadata:
        raise fail("TIME_SYSTEM", "missing from the metadata (mandatory, Table 3-3)")
    time_system = metadata["TIME_SYSTEM"].upper()
    if time_system not in TIME_SYSTEMS:
        raise fail(
            "TIME_SYSTEM",
            f"{shown(metadata['TIME_SYSTEM'])} cannot be converted to UTC here: expected one "
            f"of {', '.join(TIME_SYSTEMS)}",
        )
    participants = {n: metadata[f"PARTICIPANT_{n}"] for n in _N if f"PARTICIPANT_{n}" in metadata}
    if not participants:
        raise fail("PARTICIPANT_1", "missing: at least one participant is mandatory (Table 3-3)")
    paths: dict[str, tuple[int, ...] | None] = {}
    for key in ("PATH", "PATH_1", "PATH_2"):
        paths[key] = tuple(int(x) for x in metadata[key].split(",")) if key in metadata else None
        for idx in paths[key] or ():
            if idx not in participants:
                raise fail(key, f"participant {idx} is not defined (no PARTICIPANT_{idx})")
    mode = metadata.get("MODE", "").upper()
    if mode == "SEQUENTIAL" and (paths["PATH_1"] or paths["PATH_2"]):
        raise fail("PATH_1" if paths["PATH_1"] else "PATH_2", "MODE = SEQUENTIAL uses PATH")
    if mode == "SINGLE_DIFF" and paths["PATH"]:
        raise fail("PATH", "MODE = SINGLE_DIFF uses PATH_1 and PATH_2 (Table 3-3)")
    if "INTERPOLATION" in metadata and "INTERPOLATION_DEGREE" not in metadata:
        raise fail("INTERPOLATION_DEGREE", "missing: mandatory with INTERPOLATION (Table 3-3)")
    range_units = None
    if "RANGE_UNITS" in metadata:
        range_units = _range_unit(metadata["RANGE_UNITS"])[0]
    scale_range = _range_unit(range_units)[2]
    range_modulus = None
    if "RANGE_MODULUS" in metadata:
        range_modulus = _scaled(metadata["RANGE_MODULUS"], scale_range)
    corrections = {}
    for key in _CORRECTIONS:
        if key in metadata:
            corrections[key] = _scaled(metadata[key], _scaling(_CORRECTION_OF[key], range_units))
    applied = metadata.get("CORRECTIONS_APPLIED")
    if corrections and applied is None:
        first = min((k for k in corrections), key=lambda k: lines[k])
        raise _err(
            source,
            lines[first],
            "CORRECTIONS_APPLIED",
            f"missing: mandatory when {first} is given (3.4.15.3)",
        )
    data_types = None
    if "DATA_TYPES" in metadata:
        data_types = frozenset(x.strip() for x in metadata["DATA_TYPES"].split(","))
    return _Meta(
        metadata,
        lines,
        time_system,
        participants,
        paths,
        range_units,
        range_modulus,
        corrections,
        None if applied is None else applied.upper() == "YES",
        data_types,
    )


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if len(idx) else None


def _first_failing(convert, values: np.ndarray) -> int:
    """The first index whose conversion raises TimeSystemError (bisection; it must fail)."""
    lo, hi = 0, len(values)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        try:
            convert(values[lo:mid])
        except TimeSystemError:
            hi = mid
        else:
            lo = mid
    return lo


def _build(stream: _Stream, source: str) -> Tdm:
    header = _header(stream, source)
    limit = _line_of(stream.pending) if stream.pending is not None else math.inf
    defects = [stream.pending] if stream.pending is not None else []
    metas: list[_Meta] = []
    for seg in stream.segments:
        if seg.line >= limit or not seg.meta_end_line:
            break
        try:
            meta = _metadata(seg.meta, source, seg.line, seg.meta_end_line)
            if seg.rows[1] == seg.rows[0] and seg.data_end_line:
                raise _err(
                    source,
                    seg.data_end_line,
                    "DATA_STOP" if stream.encoding == "KVN" else "data",
                    "an empty data section: at least one tracking data record (3.1.3)",
                )
        except CcsdsError as e:
            defects.append(e)
            break
        metas.append(meta)
    n_rows = stream.segments[len(metas) - 1].rows[1] if metas else 0
    n_rows = min(n_rows, int(np.searchsorted(stream.line, limit)) if defects else n_rows)
    try:
        columns = _data(stream, metas, n_rows, source)
    except CcsdsError as e:
        defects.append(e)
    if defects:
        raise min(defects, key=_line_of)
    keyword, epoch, value, unit = columns
    segments = []
    for seg, meta in zip(stream.segments, metas, strict=True):
        a, b = seg.rows
        segments.append(
            TdmSegment(
                metadata=meta.metadata,
                comments=seg.meta_comments + seg.data_comments,
                time_system=meta.time_system,
                participants=meta.participants,
                path=meta.paths["PATH"],
                path_1=meta.paths["PATH_1"],
                path_2=meta.paths["PATH_2"],
                range_units=meta.range_units,
                range_modulus=meta.range_modulus,
                corrections=meta.corrections,
                corrections_applied=meta.corrections_applied,
                observations=TdmObservations(
                    keyword[a:b], epoch[a:b], value[a:b], unit[a:b], stream.line[a:b]
                ),
                line=seg.line,
            )
        )
    return Tdm(source, stream.encoding, stream.version, header, stream.header_comments, segments)


def _data(
    stream: _Stream, metas: list[_Meta], n: int, source: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The records of the validated segments (rows [0, n)), parsed in bulk, or the error of
    the first bad one in file order."""
    k = stream.keyword.slice(0, n)
    e = stream.timetag.slice(0, n)
    v = stream.measurement.slice(0, n)
    lines = stream.line[:n]
    nseg = len(metas)
    seg = np.zeros(n, np.int32)
    for j, raw in enumerate(stream.segments[:nseg]):
        seg[raw.rows[0] : raw.rows[1]] = j

    # keywords, timetags and measurements in one polars query (its expressions run in
    # parallel): keyword codes, ASCII time code A or B with years 1972–2261 parsed to calendar
    # ns, measurements parsed as doubles
    cats = sorted(set(k.drop_nulls().unique().to_list()) | {""})
    ez = pl.col("e").str.strip_chars_end("Z")
    cols = pl.DataFrame({"k": k, "e": e, "v": v}).select(
        pl.col("k").fill_null("").cast(pl.Enum(cats)).to_physical().alias("code"),
        (
            pl.col("e").str.contains(_EPOCH_RX).fill_null(False)
            & pl.col("e")
            .str.slice(0, 4)
            .cast(pl.Int32, strict=False)
            .is_between(_EPOCH_FIRST_YEAR, _EPOCH_LAST_YEAR)
            .fill_null(False)
        ).alias("e_ok"),
        (ez.str.slice(7, 1) != "-").fill_null(False).alias("is_b"),
        ez.str.to_datetime("%Y-%m-%dT%H:%M:%S%.f", time_unit="ns", strict=False).alias("a"),
        ez.str.len_bytes().alias("len"),
        pl.col("v").cast(pl.Float64, strict=False).alias("vf"),
    )
    code = cols["code"].to_numpy().astype(np.int32)
    allowed = np.zeros((max(nseg, 1), len(cats)), bool)
    scale = np.zeros((max(nseg, 1), len(cats)), np.int32)
    is_deg = np.zeros(len(cats), bool)
    units = np.empty((max(nseg, 1), len(cats)), object)
    units[:] = ""
    for c, name in enumerate(cats):
        if name not in DATA_KEYWORDS:
            continue
        is_deg[c] = _UNITS[name][2] == "deg"
        for j, meta in enumerate(metas):
            allowed[j, c] = meta.data_types is None or name in meta.data_types
            sc = _scaling(name, meta.range_units)
            scale[j, c] = 0 if sc == "deg" else sc
            units[j, c] = data_units(name, meta.range_units)[1]
    bad_key = ~allowed[seg, code] if n else np.zeros(0, bool)

    is_b = cols["is_b"]
    parsed = cols["a"]
    if is_b.any():
        parsed_b = e.str.strip_chars_end("Z").str.to_datetime(
            "%Y-%jT%H:%M:%S%.f", time_unit="ns", strict=False
        )
        parsed = parsed.zip_with(~is_b, parsed_b)
    e_ok = (cols["e_ok"] & parsed.is_not_null()).to_numpy()
    cal = parsed.to_physical().fill_null(0).to_numpy().astype(np.int64, copy=False)
    long_fraction = np.flatnonzero(
        (cols["len"].to_numpy() > np.where(is_b.to_numpy(), 27, 29)) & e_ok
    )
    if len(long_fraction):  # more than 9 fraction digits: rounded half-even like parse_epoch
        cal = cal.copy()
        texts = e.gather(long_fraction).to_list()
        cal[long_fraction] = [parse_epoch(t) for t in texts]

    vf = cols["vf"]
    v_ok = vf.is_finite().fill_null(False).to_numpy()
    value = vf.fill_null(0.0).to_numpy().astype(np.float64, copy=True)

    bad = bad_key | ~e_ok | ~v_ok
    first = _first(bad)
    limit = n if first is None else first  # later checks only before the first bad record

    # powers of ten on the decimal text, degrees → radians
    sc = scale[seg[:limit], code[:limit]] if limit else np.zeros(0, np.int32)
    rows10 = np.flatnonzero(sc != 0)
    if len(rows10):
        value[rows10] = _scaled_bulk(v.gather(rows10), sc[rows10])
        v_ok10 = np.isfinite(value[rows10])
        if not v_ok10.all():
            limit = int(rows10[np.flatnonzero(~v_ok10)[0]])
            first = limit
    deg = np.flatnonzero(is_deg[code[:limit]])
    value[deg] = np.radians(value[deg])

    # UTC, per time system; the first record that cannot be converted
    utc = np.zeros(limit, np.int64)
    fail_conv: int | None = None
    fail_msg = ""
    for system in sorted({m.time_system for m in metas}):
        js = [j for j, m in enumerate(metas) if m.time_system == system]
        rows = np.flatnonzero(np.isin(seg[:limit], js))
        if not len(rows):
            continue
        try:
            utc[rows] = utc_ns_from(cal[rows], system)
        except TimeSystemError as err:
            i = int(rows[_first_failing(lambda x, s=system: utc_ns_from(x, s), cal[rows])])
            if fail_conv is None or i < fail_conv:
                fail_conv, fail_msg = i, f"{system} timetag: {err}"
    if fail_conv is not None:
        limit = fail_conv

    # chronological order per keyword within each segment (3.4.10, 3.4.11)
    order_bad: int | None = None
    if limit > 1:
        key = seg[:limit].astype(np.int64) * len(cats) + code[:limit]
        order = np.argsort(key, kind="stable")
        ks, ts = key[order], cal[:limit][order]
        same = ks[1:] == ks[:-1]
        late = same & (ts[1:] <= ts[:-1])
        if late.any():
            order_bad = int(order[1:][late].min())

    candidates = [
        (r, w)
        for r, w in ((first, "record"), (fail_conv, "convert"), (order_bad, "order"))
        if r is not None
    ]
    if candidates:
        r, what = min(candidates)
        name = k[r] if k[r] is not None else None
        if what == "record":
            raise _record_error(stream, metas, seg, r, source)
        if what == "convert":
            raise _err(source, int(lines[r]), name, fail_msg)
        key_r = seg[r] * len(cats) + code[r]
        prev = np.flatnonzero((seg[:r] * len(cats) + code[:r] == key_r) & (cal[:r] >= cal[r]))
        same_t = cal[prev[0]] == cal[r]
        raise _err(
            source,
            int(lines[r]),
            name,
            f"timetag {e[r]} {'repeats' if same_t else 'is earlier than'} the {name} record "
            f"at line {int(lines[prev[0]])}: each keyword's records must be in chronological "
            "order, each timetag once (503.0-B-2 3.4.10-11)",
        )

    names = np.asarray(cats, dtype=np.str_)
    unit_tab = units.astype(np.str_)
    return names[code], utc, value, unit_tab[seg, code] if n else np.zeros(0, np.str_)


def _scaled_bulk(texts: pl.Series, powers: np.ndarray) -> np.ndarray:
    """Decimal texts × 10**powers, each the double nearest the exact decimal product: the
    power is added to the text's exponent, and the text parsed once."""
    if not (texts.str.contains("e", literal=True) | texts.str.contains("E", literal=True)).any():
        mantissa, exponent = texts, pl.Series(powers.astype(np.int64))
    else:
        parts = texts.str.to_lowercase().str.splitn("e", 2).struct.unnest()
        mantissa = parts["field_0"]
        exponent = parts["field_1"].cast(pl.Int64, strict=False).fill_null(0) + pl.Series(
            powers.astype(np.int64)
        )
    return (mantissa + "e" + exponent.cast(pl.String)).cast(pl.Float64).to_numpy()


def _record_error(
    stream: _Stream, metas: list[_Meta], seg: np.ndarray, r: int, source: str
) -> CcsdsError:
    line = int(stream.line[r])
    name = stream.keyword[r]
    epoch = stream.timetag[r]
    value = stream.measurement[r]
    if name is None:  # KVN: not 'KEYWORD = timetag measurement'
        raw = stream.raw[r] if stream.raw is not None else ""
        first = re.split(r"[\s=]", raw, maxsplit=1)[0] or None
        if "=" not in raw:
            what = f"expected 'KEYWORD = timetag measurement' (got {shown(raw)})"
        else:
            what = "expected a timetag and a measurement after '=' (3.4.1; got one field)"
        return _err(source, line, first, what)
    meta = metas[int(seg[r])]
    if name not in DATA_KEYWORDS:
        return _err(source, line, name, _unknown_keyword_text(name, "data"))
    if meta.data_types is not None and name not in meta.data_types:
        return _err(
            source,
            line,
            name,
            f"not listed in DATA_TYPES (line {meta.lines['DATA_TYPES']}) of this segment",
        )
    try:
        cal = parse_epoch(epoch or "")
    except ValueError as e:
        return _err(source, line, name, f"timetag: {e}")
    year = int(epoch[:4])
    if year < _EPOCH_FIRST_YEAR:
        return _err(source, line, name, f"timetag {epoch}: before 1972 (no whole-second TAI − UTC)")
    if year > _EPOCH_LAST_YEAR or cal >= 2**63:
        return _err(source, line, name, f"timetag {epoch}: after 2261 (int64 ns)")
    if len(value.split()) > 1:
        return _err(
            source,
            line,
            name,
            f"expected one timetag and one measurement, got {1 + len(value.split())} fields "
            f"(3.4.1; {shown(epoch + ' ' + value)})",
        )
    if _nan_or_inf(value):
        return _err(source, line, name, f"{shown(value)}: NaN or Inf is not a TDM value (4.3.5)")
    if not _NUMBER.fullmatch(value):
        return _err(source, line, name, f"measurement {shown(value)} is not a number")
    scaling = _scaling(name, meta.range_units)
    if not math.isfinite(_scaled(value, scaling)):
        unit = data_units(name, meta.range_units)
        what = f" in {unit[1]}" if scaling and scaling != "deg" else ""
        return _err(source, line, name, f"measurement {value} overflows a double{what} (4.3.5)")
    return _err(source, line, name, f"timetag {shown(epoch)} is not a calendar instant")


# --------------------------------------------------------------------------------------------
# Building segments in code


def make_segment(
    metadata: Mapping[str, str],
    observations: TdmObservations,
    comments: Iterable[str] = (),
    line: int = 0,
) -> TdmSegment:
    """A segment from metadata text and observations, validated like a read one (a
    :class:`CcsdsError` names the keyword otherwise); the typed fields come from ``metadata``.
    The observations' units must be those the metadata implies (:func:`data_units`)."""
    items = [(str(k).upper(), str(v).strip(), 0) for k, v in metadata.items()]
    meta = _metadata(items, "<segment>", 0, 0)
    _check_units(meta, observations, "<segment>")
    return TdmSegment(
        metadata=meta.metadata,
        comments=list(comments),
        time_system=meta.time_system,
        participants=meta.participants,
        path=meta.paths["PATH"],
        path_1=meta.paths["PATH_1"],
        path_2=meta.paths["PATH_2"],
        range_units=meta.range_units,
        range_modulus=meta.range_modulus,
        corrections=meta.corrections,
        corrections_applied=meta.corrections_applied,
        observations=observations,
        line=line,
    )


def _check_units(meta: _Meta, obs: TdmObservations, where: str) -> None:
    for name in np.unique(obs.keyword).tolist():
        if name not in DATA_KEYWORDS:
            raise _err(where, None, name, _unknown_keyword_text(name, "data"))
        if meta.data_types is not None and name not in meta.data_types:
            raise _err(where, None, name, "not listed in the segment's DATA_TYPES")
        expected = data_units(name, meta.range_units)[1]
        got = np.unique(obs.unit[obs.keyword == name]).tolist()
        if got != [expected]:
            raise _err(
                where,
                None,
                name,
                f"values in {', '.join(got)}, but this segment's metadata gives {expected}",
            )


# --------------------------------------------------------------------------------------------
# Writing


def _repr_text(x: float) -> str:
    """The shortest text that reads back as ``x``, in the blue book's notations."""
    if x == 0.0:
        return "0.0"
    s = repr(x)
    if "e" in s:
        mantissa, exponent = s.split("e")
        if "." not in mantissa:
            mantissa += ".0"
        return f"{mantissa}e{exponent}"
    return s


def _decimal_text(d: Decimal) -> str:
    if d.is_zero():
        return "0.0"
    exponent = d.adjusted()
    if -6 <= exponent <= 16:
        s = format(d, "f")
        return s if "." in s else s + ".0"
    mantissa, _, exp = format(d, "E").partition("E")
    return f"{mantissa if '.' in mantissa else mantissa + '.0'}E{exp}"


def _value_texts(values: np.ndarray, scaling: int | str, digits: int | None) -> list[str]:
    if digits is not None:
        if scaling == "deg":
            shown_values = np.degrees(values)
        else:
            shown_values = values / 10.0**scaling if scaling else values
        out = [f"{x:.{digits}f}" for x in shown_values.tolist()]
        return [t[1:] if t.startswith("-") and not float(t) else t for t in out]
    if scaling == "deg":
        deg = np.degrees(values)
        for _ in range(2):  # the neighbouring doubles, where one maps back exactly
            miss = np.radians(deg) != values
            if not miss.any():
                break
            for direction in (np.inf, -np.inf):
                cand = np.nextafter(deg[miss], direction)
                hit = np.radians(cand) == values[miss]
                idx = np.flatnonzero(miss)[hit]
                deg[idx] = cand[hit]
                miss[idx] = False
        return [_repr_text(x) for x in deg.tolist()]
    if scaling == 0:
        return [_repr_text(x) for x in values.tolist()]
    return [_decimal_text(Decimal(repr(x)).scaleb(-scaling)) for x in values.tolist()]


def _calendar_exact(utc_ns: np.ndarray, system: str) -> np.ndarray:
    """Calendar ns in ``system`` that convert back to exactly ``utc_ns`` where one exists."""
    cal = calendar_ns_in(utc_ns, system)
    for _ in range(4):
        d = utc_ns_from(cal, system) - utc_ns
        if not d.any():
            break
        cal = cal - d
    return cal


def _epoch_texts(obs: TdmObservations, system: str, where: str) -> np.ndarray:
    """The timetags as text in ``system``; refused where the reader would refuse them: outside
    1972–2261, or one keyword's records not in strictly increasing time (3.4.10-11)."""
    utc = obs.epoch_utc_ns
    # a day inside the reader's years, so that every time system's reading is inside too
    lo = parse_epoch(f"{_EPOCH_FIRST_YEAR}-01-02T00:00:00")
    hi = parse_epoch(f"{_EPOCH_LAST_YEAR}-12-30T00:00:00")
    out = np.flatnonzero((utc < lo) | (utc > hi))
    if len(out):
        name = str(obs.keyword[out[0]])
        raise _err(where, None, name, f"epoch {int(utc[out[0]])} ns is outside 1972–2261")
    cal = _calendar_exact(utc, system)
    for name in np.unique(obs.keyword).tolist():
        t = cal[obs.keyword == name]
        if len(t) > 1 and not np.all(np.diff(t) > 0):
            raise _err(
                where,
                None,
                name,
                "records not in strictly increasing time: a TDM holds each keyword's records "
                "in chronological order, each timetag once (503.0-B-2 3.4.10-11)",
            )
    return np.datetime_as_string(cal.astype("datetime64[ns]"), unit="ns")


def format_tdm(tdm: Tdm, encoding: str = "KVN", digits: dict[str, int] | None = None) -> str:
    """The message as CCSDS_TDM_VERS = 2.0 text, KVN or XML.

    Values are converted back from SI to the units the metadata states (m → km for RANGE with
    RANGE_UNITS km or none, rad → deg, m/s → km/s, Pa → hPa, 1 → %, 1/m² → TECU). By default
    each is written as the shortest decimal that reads back as the same double (powers of ten
    applied to the decimal text, so m → km loses nothing); ``digits`` gives, per keyword,
    a fixed number of decimal places in the file's unit instead. Timetags are written in the
    segment's TIME_SYSTEM with 9 fraction digits (1 ns), chosen to convert back to the same
    UTC ns. Metadata are written as held, in Table 3-3's order; the comments of a segment all
    go to its metadata section. Pure: returns the text (the caller writes it atomically)."""
    encoding = encoding.upper()
    if encoding not in ("KVN", "XML"):
        raise ValueError(f"encoding: expected KVN or XML (got {encoding!r})")
    digits = dict(digits or {})
    for key, d in digits.items():
        if key not in DATA_KEYWORDS or not isinstance(d, int) or not 0 <= d <= 30:
            raise ValueError(f"digits[{key!r}]: expected a data keyword and 0–30 places")
    where = tdm.source or "<tdm>"
    header = dict(tdm.header)
    for key in ("CREATION_DATE", "ORIGINATOR"):
        if not header.get(key):
            raise _err(where, None, key, "missing from the header: cannot write the TDM")
    for key in header:
        if key not in _HEADER_KEYWORDS:
            raise _err(where, None, key, _unknown_keyword_text(key, "header"))
    if not tdm.segments:
        raise _err(where, None, "META_START", "no segment to write")
    texts = [*header.values(), *tdm.comments] + [c for seg in tdm.segments for c in seg.comments]
    for text in texts:
        if "\n" in text or "\r" in text:
            raise _err(where, None, "COMMENT", f"a line break in {shown(text)}: one line each")

    segments = []
    for s in tdm.segments:
        items = [(str(k).upper(), str(v).strip(), 0) for k, v in s.metadata.items()]
        meta = _metadata(items, where, 0, 0)
        obs = s.observations
        if len(obs) == 0:
            raise _err(where, s.line or None, "DATA_START", "a segment without data")
        _check_units(meta, obs, where)
        bad = np.flatnonzero(~np.isfinite(obs.value))
        if len(bad):
            name = str(obs.keyword[bad[0]])
            raise _err(where, None, name, f"{obs.value[bad[0]]} is not a TDM value")
        epochs = _epoch_texts(obs, meta.time_system, where)
        values = np.empty(len(obs), object)
        for name in np.unique(obs.keyword).tolist():
            mask = obs.keyword == name
            values[mask] = _value_texts(
                obs.value[mask], _scaling(name, meta.range_units), digits.get(name)
            )
        ordered = [(k, meta.metadata[k]) for k in METADATA_KEYWORDS if k in meta.metadata]
        segments.append((ordered, list(s.comments), obs.keyword.tolist(), epochs, values))

    if encoding == "KVN":
        return _kvn_text(tdm, header, segments)
    return _xml_text(tdm, header, segments)


def _kvn_text(tdm: Tdm, header: dict[str, str], segments) -> str:
    out = ["CCSDS_TDM_VERS = 2.0"]
    out += [f"COMMENT {c}" for c in tdm.comments]
    out += [f"{k:<13} = {header[k]}" for k in _HEADER_KEYWORDS if k in header]
    for ordered, comments, keywords, epochs, values in segments:
        out += ["", "META_START"]
        out += [f"COMMENT {c}" for c in comments]
        width = max(len(k) for k, _ in ordered)
        out += [f"{k:<{width}} = {v}" for k, v in ordered]
        out += ["META_STOP", "", "DATA_START"]
        out += [f"{k} = {e} {v}" for k, e, v in zip(keywords, epochs.tolist(), values, strict=True)]
        out.append("DATA_STOP")
    return "\n".join(out) + "\n"


def _xml_text(tdm: Tdm, header: dict[str, str], segments) -> str:
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<tdm xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"',
        "     xsi:noNamespaceSchemaLocation="
        + quoteattr("https://sanaregistry.org/r/ndmxml_unqualified/ndmxml-2.0.0-master-2.0.xsd"),
        '     id="CCSDS_TDM_VERS" version="2.0">',
        "  <header>",
    ]
    out += [f"    <COMMENT>{escape(c)}</COMMENT>" for c in tdm.comments]
    out += [f"    <{k}>{escape(header[k])}</{k}>" for k in _HEADER_KEYWORDS if k in header]
    out += ["  </header>", "  <body>"]
    for ordered, comments, keywords, epochs, values in segments:
        out += ["    <segment>", "      <metadata>"]
        out += [f"        <COMMENT>{escape(c)}</COMMENT>" for c in comments]
        out += [f"        <{k}>{escape(v)}</{k}>" for k, v in ordered]
        out += ["      </metadata>", "      <data>"]
        out += [
            f"        <observation>\n          <EPOCH>{e}</EPOCH>\n          <{k}>{v}</{k}>\n"
            "        </observation>"
            for k, e, v in zip(keywords, epochs.tolist(), values, strict=True)
        ]
        out += ["      </data>", "    </segment>"]
    out += ["  </body>", "</tdm>"]
    return "\n".join(out) + "\n"

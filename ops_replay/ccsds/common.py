"""What every CCSDS message reader and writer shares: bounded reading, the one-line error, the
CCSDS ASCII time codes, and XML parsed without entity expansion.

Time codes (CCSDS 301.0-B-4 §3.5, used by 502.0-B-3 §7.5.10 and 503.0-B-2 §4.3.9):
``YYYY-MM-DDThh:mm:ss[.d…d][Z]`` (ASCII A) and ``YYYY-DDDThh:mm:ss[.d…d][Z]`` (ASCII B, day of
year), any number of fraction digits. They are parsed to integer "calendar nanoseconds" of the
message's time system (see :mod:`ops_replay.core.time_systems`); digits beyond the ninth are
rounded half-even. A second of 60 (a leap second, UTC only) is refused with a clear line: the
product's instants cannot name it.
"""

from __future__ import annotations

import os
import re
import stat
from datetime import date
from pathlib import Path

import numpy as np

from ..errors import UserError, one_line

MAX_MESSAGE_BYTES = 512 * 1024 * 1024
"""The largest message read (512 MiB ≈ 7 million TDM observation lines): a bound on memory, not
a format limit; the error names it."""

NS_PER_S = 1_000_000_000
NS_PER_DAY = 86_400 * NS_PER_S
_EPOCH_ORDINAL = date(1970, 1, 1).toordinal()

_TIME_A = re.compile(r"^(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})(?:\.(\d+))?Z?$", re.ASCII)
_TIME_B = re.compile(r"^(\d{4})-(\d{3})T(\d{2}):(\d{2}):(\d{2})(?:\.(\d+))?Z?$", re.ASCII)


class CcsdsError(UserError):
    """A CCSDS message that cannot be read or written as asked: one line, exit 2."""


def ccsds_error(path: Path | str, line: int | None, keyword: str | None, what: str) -> CcsdsError:
    """``FILE:LINE: KEYWORD: what`` (line and keyword left out where there is none)."""
    where = f"{path}" + (f":{line}" if line else "")
    return CcsdsError(f"{where}: {keyword}: {what}" if keyword else f"{where}: {what}")


def shown(text: str, limit: int = 60) -> str:
    """A value from the input, quoted, escaped and cut for an error line."""
    return repr(one_line(text[:limit])) + ("…" if len(text) > limit else "")


def read_message(path: Path | str, max_bytes: int = MAX_MESSAGE_BYTES) -> str:
    """The text of a message file: a regular file, at most ``max_bytes``, ASCII/UTF-8 text
    without NUL bytes; anything else is one line naming the file."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError as err:
        raise ccsds_error(path, None, None, f"cannot read: {err.strerror or err}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ccsds_error(path, None, None, "not a regular file")
        if st.st_size > max_bytes:
            raise ccsds_error(
                path,
                None,
                None,
                f"{st.st_size} bytes: expected at most {max_bytes} bytes "
                f"({max_bytes // 2**20} MiB) for a message",
            )
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(max_bytes + 1)
    finally:
        os.close(fd)
    if len(data) > max_bytes:  # grew while read
        raise ccsds_error(path, None, None, f"more than {max_bytes} bytes")
    if not data.strip():
        raise ccsds_error(path, None, None, "empty: expected a CCSDS message")
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise ccsds_error(path, line, None, "binary data (a NUL byte): expected a text message")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise ccsds_error(
            path, line, None, f"not UTF-8 text (byte 0x{data[err.start]:02x})"
        ) from None


def _fraction_ns(frac: str | None) -> int:
    if not frac:
        return 0
    if len(frac) <= 9:
        return int(frac.ljust(9, "0"))
    whole, rest = int(frac[:9]), frac[9:]
    # round half-even on the digits beyond the ninth
    tail = int(rest) / 10 ** len(rest)
    if tail > 0.5 or (tail == 0.5 and whole % 2 == 1):
        whole += 1
    return whole


def parse_epoch(text: str) -> int:
    """A CCSDS ASCII time code → calendar ns since 1970 in its own time system. Raises
    ``ValueError`` with what was expected (the caller adds file, line and keyword)."""
    s = text.strip()
    m = _TIME_A.match(s)
    try:
        if m:
            y, mo, d, hh, mi, ss, frac = m.groups()
            day = date(int(y), int(mo), int(d)).toordinal()
        else:
            m = _TIME_B.match(s)
            if not m:
                raise ValueError
            y, doy, hh, mi, ss, frac = m.groups()
            n = int(doy)
            if not 1 <= n <= (366 if _leap_year(int(y)) else 365):
                raise ValueError
            day = date(int(y), 1, 1).toordinal() + n - 1
    except ValueError:
        raise ValueError(
            f"expected a CCSDS time code YYYY-MM-DDThh:mm:ss[.f] or YYYY-DDDThh:mm:ss[.f] "
            f"(got {shown(s)})"
        ) from None
    h, mi_, sec = int(hh), int(mi), int(ss)
    if h > 23 or mi_ > 59 or sec > 59:
        what = "a leap second (second 60)" if sec == 60 and h == 23 and mi_ == 59 else "a time"
        raise ValueError(
            f"expected hh 00–23, mm 00–59, ss 00–59 (got {shown(s)}: {what} the product's "
            "instants cannot hold)"
        )
    return (
        (day - _EPOCH_ORDINAL) * NS_PER_DAY
        + ((h * 60 + mi_) * 60 + sec) * NS_PER_S
        + _fraction_ns(frac)
    )


def _leap_year(y: int) -> bool:
    return y % 4 == 0 and (y % 100 != 0 or y % 400 == 0)


def format_epoch(calendar_ns: int, digits: int = 9) -> str:
    """Calendar ns → ``YYYY-MM-DDThh:mm:ss.fff…`` with ``digits`` fraction digits (0–9),
    rounded to the nearest unit of the last digit."""
    if not 0 <= digits <= 9:
        raise ValueError("digits: expected 0–9")
    unit = 10 ** (9 - digits)
    ns = (int(calendar_ns) + unit // 2) // unit * unit
    days, rem = divmod(ns, NS_PER_DAY)
    d = date.fromordinal(days + _EPOCH_ORDINAL)
    sec, frac = divmod(rem, NS_PER_S)
    h, rest = divmod(sec, 3600)
    mi, s = divmod(rest, 60)
    text = f"{d.isoformat()}T{h:02d}:{mi:02d}:{s:02d}"
    return text + (f".{frac // unit:0{digits}d}" if digits else "")


def format_epochs(calendar_ns: np.ndarray, digits: int = 9) -> list[str]:
    """:func:`format_epoch` over an array."""
    return [format_epoch(int(t), digits) for t in np.asarray(calendar_ns, dtype=np.int64)]


def parse_xml(path: Path | str, text: str):
    """An XML message's root element, parsed without DTDs, entity expansion or external
    references (defusedxml: billion-laughs and external-entity files are refused)."""
    import defusedxml.ElementTree as safe_et
    from defusedxml import DefusedXmlException

    try:
        return safe_et.fromstring(text.encode("utf-8"))
    except DefusedXmlException as err:
        raise ccsds_error(path, None, None, f"XML refused: {type(err).__name__}") from None
    except safe_et.ParseError as err:
        line = getattr(err, "position", (None, None))[0]
        raise ccsds_error(path, line, None, f"malformed XML: {err}") from None

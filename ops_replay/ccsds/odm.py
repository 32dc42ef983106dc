"""Orbit Data Messages of CCSDS 502.0-B-3 (the 2023 blue book): the Orbit Ephemeris Message
(OEM, §5) and the Orbit Parameter Message (OPM, §3), read and written in KVN (§7) and XML (§8).

One parser for both encodings: KVN lines and XML elements both become one stream of tokens —
``(kind, keyword, value, units, line)``, see :class:`_Token` — and one builder per message
turns that stream into the message object, checking what the blue book requires (allowed and
mandatory keywords per section, all-or-none blocks, 7 or 10 fields on an ephemeris line, 21
covariance terms, units as the tables state them, epochs in order). Anything else is a
:class:`~ops_replay.ccsds.common.CcsdsError`: one line ``FILE:LINE: KEYWORD: what`` (exit 2),
never a partial read.

Values inside are SI (m, m/s, m/s², m², rad, kg, s; covariance in m², m²/s, m²/s²: the file's
km-based terms × 10⁶); instants are UTC calendar nanoseconds (``*_utc_ns``, see
:mod:`ops_replay.core.time_systems`), converted from the message's ``TIME_SYSTEM`` (UTC, TAI,
GPS, TT, TCG, TDB; any other is refused since it cannot be converted). Frames are kept as
written: no frame conversion happens here (:mod:`ops_replay.sinks.ccsds_orbits` does that).

Reading choices where the blue book leaves room, matching Orekit (whose tests these files come
with): ``COMMENT`` text is stripped of surrounding blanks; ``CENTER_NAME`` and frame names are
kept as written (compare them case-insensitively); a repeated epoch within an OEM segment is
accepted (Orekit's OEMExample1 ends a segment with one), a decreasing one is refused; an
ephemeris line may carry accelerations while others do not (``a_m_s2`` is then NaN on the lines
without them); keywords may come in any order inside a section (OEMExample5 writes
``USEABLE_STOP_TIME`` after ``STOP_TIME``), but sections must come in the blue book's order.

Writing (:func:`format_oem`, :func:`format_opm`): ``CCSDS_OEM_VERS``/``CCSDS_OPM_VERS = 3.0``;
epochs in the message's time system with 9 fraction digits (1 ns); positions in km with 9
decimals (1 µm), velocities in km/s and accelerations in km/s² with 12 decimals (1e-9 m/s,
1e-9 m/s²), fewer decimals only where a value would need more than the 16 digits §7.5.6
allows; covariance terms, GM, mass and areas with 16 significant digits (``%.15e``), angles in
degrees with 12 decimals. Reading what was written gives back every value to those digits.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from ..core.time_systems import TIME_SYSTEMS, TimeSystemError, calendar_ns_in, utc_ns_from
from .common import MAX_MESSAGE_BYTES, ccsds_error, parse_epoch, read_message, shown

__all__ = [
    "COVARIANCE_KEYS",
    "INERTIAL_FRAMES",
    "LOCAL_ORBITAL_FRAMES",
    "REF_FRAMES",
    "Oem",
    "OemCovariance",
    "OemSegment",
    "Opm",
    "format_oem",
    "format_opm",
    "parse_oem",
    "parse_opm",
    "read_oem",
    "read_opm",
]

# §3.2.3.3 (REF_FRAME values) and the SANA celestial-body reference frames the examples use
# (annex B, subsection B4): J2000 is Orekit's and the 2009 silver book's name of EME2000,
# ITRF1993/ITRF1997 the registry's spelling of ITRF-93/ITRF-97.
ITRF_FRAMES = (
    "ITRF",
    "ITRF-93",
    "ITRF-97",
    "ITRF1993",
    "ITRF1997",
    "ITRF2000",
    "ITRF2005",
    "ITRF2008",
    "ITRF2014",
    "ITRF2020",
)
"""The ITRF realisations REF_FRAME may name (Earth-fixed)."""
REF_FRAMES = frozenset(
    {
        "EME2000",
        "J2000",
        "GCRF",
        "ICRF",
        "MOD",
        "TOD",
        "TEME",
        "GTOD",
        "GRC",
        "TDR",
        "MCI",
        *ITRF_FRAMES,
        "ECLIPJ2000",
        "ICRF3",
    }
)
LOCAL_ORBITAL_FRAMES = frozenset({"RTN", "RSW", "RIC", "TNW", "QSW", "LVLH", "NSW", "VNC"})
"""§3.2.4.11 (MAN_REF_FRAME, COV_REF_FRAME: RSW, RTN, TNW) and the SANA orbit-relative frames."""
INERTIAL_FRAMES = frozenset({"EME2000", "J2000", "GCRF", "ICRF", "ICRF3"})
"""Frames that are the mean equator and equinox of J2000 to within the 23 mas frame bias."""

COVARIANCE_KEYS = (
    "CX_X",
    "CY_X",
    "CY_Y",
    "CZ_X",
    "CZ_Y",
    "CZ_Z",
    "CX_DOT_X",
    "CX_DOT_Y",
    "CX_DOT_Z",
    "CX_DOT_X_DOT",
    "CY_DOT_X",
    "CY_DOT_Y",
    "CY_DOT_Z",
    "CY_DOT_X_DOT",
    "CY_DOT_Y_DOT",
    "CZ_DOT_X",
    "CZ_DOT_Y",
    "CZ_DOT_Z",
    "CZ_DOT_X_DOT",
    "CZ_DOT_Y_DOT",
    "CZ_DOT_Z_DOT",
)
"""The 21 lower-triangular terms, row by row (Table 3-3, §5.2.5.4)."""
_TRIL = np.tril_indices(6)
_COV_UNITS = tuple(
    "km**2" if i < 3 else ("km**2/s" if j < 3 else "km**2/s**2")
    for i, j in zip(*_TRIL, strict=True)
)
_KM2_TO_M2 = 1e6  # km², km²/s and km²/s² → m², m²/s, m²/s² alike

_STATE_KEYS = ("EPOCH", "X", "Y", "Z", "X_DOT", "Y_DOT", "Z_DOT")
_ACC_KEYS = ("X_DDOT", "Y_DDOT", "Z_DDOT")
_STATE_UNITS = (None, "km", "km", "km", "km/s", "km/s", "km/s", "km/s**2", "km/s**2", "km/s**2")

_VERSIONS = ("1.0", "2.0", "3.0")
_NUMBER = re.compile(r"^[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?$", re.ASCII)
_NUM = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_NUMBERS = re.compile(rf"^{_NUM}(?: {_NUM})*$", re.ASCII)
_INTEGER = re.compile(r"^[+-]?\d+$", re.ASCII)
_KEYWORD = re.compile(r"^[A-Z][A-Z0-9_]*$", re.ASCII)
_LINE_BREAK = re.compile(r"\r\n|\n\r|\r|\n")
_SPEC = "CCSDS 502.0-B-3"


# --------------------------------------------------------------------------------------------
# Objects


@dataclass(frozen=True)
class OemCovariance:
    """One covariance matrix of an OEM segment (§5.2.5)."""

    epoch_utc_ns: int
    ref_frame: str | None  # COV_REF_FRAME; None = the segment's REF_FRAME
    matrix: np.ndarray  # (6, 6) symmetric, SI (m², m²/s, m²/s²); the file is km-based
    comments: list[str] = field(default_factory=list)
    line: int = 0


@dataclass(frozen=True)
class OemSegment:
    """One metadata block and its ephemeris (and covariance) data (§5.2.3-5.2.5)."""

    metadata: dict[str, str]  # every metadata keyword as written (upper-case keys)
    comments: list[str]  # the metadata's comments (after META_START)
    object_name: str
    object_id: str
    center_name: str
    ref_frame: str
    time_system: str
    ref_frame_epoch_utc_ns: int | None
    interpolation: str | None
    interpolation_degree: int | None
    useable_start_utc_ns: int | None
    useable_stop_utc_ns: int | None
    start_utc_ns: int
    stop_utc_ns: int
    epoch_utc_ns: np.ndarray  # (N,) int64 UTC calendar ns
    r_m: np.ndarray  # (N, 3) SI, in ref_frame as written
    v_m_s: np.ndarray  # (N, 3)
    a_m_s2: np.ndarray | None  # (N, 3) when the data has accelerations (NaN on lines without)
    covariances: list[OemCovariance]
    line: int  # line of META_START (XML: of <metadata>)
    data_comments: list[str] = field(default_factory=list)  # comments before the first state
    covariance_comments: list[str] = field(default_factory=list)  # after COVARIANCE_START


@dataclass(frozen=True)
class Oem:
    source: str
    encoding: str  # "KVN" | "XML"
    version: str  # CCSDS_OEM_VERS as written
    header: dict[str, str]  # CREATION_DATE, ORIGINATOR, [MESSAGE_ID, CLASSIFICATION]
    comments: list[str]  # the header's comments
    segments: list[OemSegment]


@dataclass(frozen=True)
class Opm:
    source: str
    encoding: str
    version: str
    header: dict[str, str]
    metadata: dict[str, str]
    comments: list[str]  # the header's comments
    object_name: str
    object_id: str
    center_name: str
    ref_frame: str
    time_system: str
    epoch_utc_ns: int
    r_m: np.ndarray  # (3,) SI, in ref_frame
    v_m_s: np.ndarray
    keplerian: dict[str, float] | None  # SI (m, rad, m³/s²): keywords as keys
    spacecraft: dict[str, float]  # MASS kg, SOLAR_RAD_AREA m², SOLAR_RAD_COEFF, DRAG_*
    covariance: np.ndarray | None  # (6, 6) SI
    cov_ref_frame: str | None  # None: REF_FRAME
    maneuvers: list[dict]  # epoch_utc_ns, duration_s, delta_mass_kg, ref_frame, dv_m_s, comments
    user_defined: dict[str, str]  # USER_DEFINED_x = value → {"x": value}
    ref_frame_epoch_utc_ns: int | None = None
    metadata_comments: list[str] = field(default_factory=list)
    data_comments: dict[str, list[str]] = field(default_factory=dict)  # block → comments


# --------------------------------------------------------------------------------------------
# The token stream


@dataclass(frozen=True)
class _Token:
    """One item of a message, whatever its encoding.

    kind: ``kv`` (keyword = value [units]), ``comment`` (value: the text), ``open`` /
    ``close`` (keyword: META, COVARIANCE, MANEUVER), ``fields`` (a KVN line of blank-separated
    values: an OEM ephemeris or covariance line; value: the fields), ``state`` (an XML
    stateVector: value the fields, units per field). ``block`` is the XML block the token was
    in (OPM: stateVector, …), None in KVN."""

    kind: str
    keyword: str | None
    value: object
    units: object
    line: int
    block: str | None = None


def _kvn_tokens(path: str, text: str) -> Iterator[_Token]:
    """KVN lines (§7.3, §7.4) → tokens; blank lines skipped."""
    for n, raw in enumerate(_LINE_BREAK.split(text), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("COMMENT") and (len(line) == 7 or line[7] in " \t"):
            yield _Token("comment", "COMMENT", line[7:].strip(), None, n)
            continue
        if line in ("META_START", "COVARIANCE_START"):
            yield _Token("open", line.removesuffix("_START"), None, None, n)
            continue
        if line in ("META_STOP", "COVARIANCE_STOP"):
            yield _Token("close", line.removesuffix("_STOP"), None, None, n)
            continue
        if "=" in line:
            key, _, value = line.partition("=")
            key, value = key.strip(), value.strip()
            if not _KEYWORD.match(key):
                raise ccsds_error(
                    path,
                    n,
                    None,
                    f"expected KEYWORD = value with an upper-case keyword (got "
                    f"{shown(key)}; {_SPEC} §7.4.4)",
                )
            units = None
            if value.endswith("]") and "[" in value:
                value, _, units = value[:-1].rpartition("[")
                value, units = value.strip(), units.strip()
            yield _Token("kv", key, value, units, n)
            continue
        yield _Token("fields", None, line.split(), None, n)


# XML: a small line-aware tree (ElementTree's C elements carry no line numbers).


@dataclass
class _Node:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[_Node] = field(default_factory=list)
    text: str = ""


def _xml_tree(path: str, text: str) -> _Node:
    """The document as :class:`_Node` s, parsed by defusedxml (no DTD entities, no external
    references: billion-laughs and external-entity files are refused, as in
    :func:`~ops_replay.ccsds.common.parse_xml`), each element with its line."""
    import defusedxml.ElementTree as safe_et
    from defusedxml import DefusedXmlException

    class Builder:
        def __init__(self) -> None:
            self.stack: list[_Node] = []
            self.root: _Node | None = None
            self.parser = None

        def start(self, tag, attrs):
            node = _Node(tag.rpartition("}")[2], dict(attrs), self.parser.parser.CurrentLineNumber)
            if self.stack:
                self.stack[-1].children.append(node)
            else:
                self.root = node
            self.stack.append(node)

        def end(self, tag):
            self.stack.pop()

        def data(self, chunk):
            if self.stack:
                self.stack[-1].text += chunk

        def close(self):
            return self.root

    builder = Builder()
    parser = safe_et.DefusedXMLParser(target=builder)
    builder.parser = parser
    try:
        parser.feed(text.encode("utf-8"))
        root = parser.close()
    except DefusedXmlException as err:
        raise ccsds_error(path, None, None, f"XML refused: {type(err).__name__}") from None
    except safe_et.ParseError as err:
        line = getattr(err, "position", (None, None))[0]
        raise ccsds_error(path, line, None, f"malformed XML: {err}") from None
    if root is None:
        raise ccsds_error(path, None, None, "no XML root element")
    return root


def _leaf(path: str, node: _Node) -> str:
    if node.children:
        raise ccsds_error(
            path, node.line, node.tag, f"expected a value, got the element <{node.children[0].tag}>"
        )
    return node.text.strip()


def _unexpected(path: str, node: _Node, parent: str) -> Exception:
    return ccsds_error(path, node.line, node.tag, f"unexpected element in <{parent}> ({_SPEC} §8)")


def _xml_root(path: str, root: _Node, message: str) -> _Token:
    """The root element ``<oem>``/``<opm>`` with ``id="CCSDS_xxx_VERS" version="…"`` (§8.3)."""
    key = f"CCSDS_{message.upper()}_VERS"
    if root.tag != message:
        raise ccsds_error(path, root.line, root.tag, f"expected the root element <{message}>")
    if root.attrs.get("id") != key:
        raise ccsds_error(path, root.line, root.tag, f'expected the attribute id="{key}"')
    return _Token("kv", key, root.attrs.get("version", ""), None, root.line)


def _xml_header(path: str, node: _Node) -> Iterator[_Token]:
    for child in node.children:
        kind = "comment" if child.tag == "COMMENT" else "kv"
        yield _Token(kind, child.tag, _leaf(path, child), None, child.line, "header")


def _xml_leaves(path: str, node: _Node, block: str) -> Iterator[_Token]:
    for child in node.children:
        value = _leaf(path, child)
        if child.tag == "COMMENT":
            yield _Token("comment", "COMMENT", value, None, child.line, block)
        elif child.tag == "USER_DEFINED":
            name = child.attrs.get("parameter", "")
            yield _Token("kv", f"USER_DEFINED_{name}", value, None, child.line, block)
        else:
            yield _Token("kv", child.tag, value, child.attrs.get("units"), child.line, block)


def _xml_body(path: str, root: _Node) -> Iterator[tuple[str, _Node]]:
    """(name, node) of the header and of each segment's metadata and data, in order."""
    for part in root.children:
        if part.tag == "header":
            yield "header", part
        elif part.tag == "body":
            for seg in part.children:
                if seg.tag != "segment":
                    raise _unexpected(path, seg, "body")
                for sub in seg.children:
                    if sub.tag not in ("metadata", "data"):
                        raise _unexpected(path, sub, "segment")
                    yield sub.tag, sub
        else:
            raise _unexpected(path, part, root.tag)


def _oem_xml_tokens(path: str, text: str) -> Iterator[_Token]:
    root = _xml_tree(path, text)
    yield _xml_root(path, root, "oem")
    for name, node in _xml_body(path, root):
        if name == "header":
            yield from _xml_header(path, node)
        elif name == "metadata":
            yield _Token("open", "META", None, None, node.line)
            yield from _xml_leaves(path, node, "metadata")
            yield _Token("close", "META", None, None, node.line)
        else:
            for child in node.children:
                if child.tag == "COMMENT":
                    yield _Token("comment", "COMMENT", _leaf(path, child), None, child.line)
                elif child.tag == "stateVector":
                    tags = [c.tag for c in child.children]
                    if tags not in (list(_STATE_KEYS), [*_STATE_KEYS, *_ACC_KEYS]):
                        raise ccsds_error(
                            path,
                            child.line,
                            "stateVector",
                            f"expected the elements "
                            f"{', '.join(_STATE_KEYS)}[, {', '.join(_ACC_KEYS)}] in this order "
                            f"(got {', '.join(tags) or 'none'})",
                        )
                    values = [_leaf(path, c) for c in child.children]
                    units = [c.attrs.get("units") for c in child.children]
                    yield _Token("state", None, values, units, child.line)
                elif child.tag == "covarianceMatrix":
                    yield _Token("open", "COVARIANCE", None, None, child.line)
                    yield from _xml_leaves(path, child, "covarianceMatrix")
                    yield _Token("close", "COVARIANCE", None, None, child.line)
                else:
                    raise _unexpected(path, child, "data")


_OPM_BLOCKS = (
    "stateVector",
    "keplerianElements",
    "spacecraftParameters",
    "covarianceMatrix",
    "maneuverParameters",
    "userDefinedParameters",
)


def _opm_xml_tokens(path: str, text: str) -> Iterator[_Token]:
    root = _xml_tree(path, text)
    yield _xml_root(path, root, "opm")
    segments = 0
    for name, node in _xml_body(path, root):
        if name == "header":
            yield from _xml_header(path, node)
        elif name == "metadata":
            segments += 1
            if segments > 1:
                raise ccsds_error(
                    path, node.line, "segment", f"an OPM has one segment ({_SPEC} §8.8.6)"
                )
            yield from _xml_leaves(path, node, "metadata")
        else:
            for child in node.children:
                if child.tag == "COMMENT":  # before the first block: the state vector's
                    yield _Token("comment", "COMMENT", _leaf(path, child), None, child.line)
                elif child.tag in _OPM_BLOCKS:
                    if child.tag == "maneuverParameters":
                        yield _Token("open", "MANEUVER", None, None, child.line, child.tag)
                    yield from _xml_leaves(path, child, child.tag)
                else:
                    raise _unexpected(path, child, "data")


# --------------------------------------------------------------------------------------------
# Value parsing


class _Values:
    """Checks and converts the values of one message (file name for the error lines)."""

    def __init__(self, path: str):
        self.path = path

    def error(self, tok: _Token | int | None, keyword: str | None, what: str) -> Exception:
        line = tok.line if isinstance(tok, _Token) else tok
        return ccsds_error(self.path, line, keyword, what)

    def number(self, tok: _Token, text: str, keyword: str | None = None) -> float:
        keyword = keyword or tok.keyword
        if not _NUMBER.match(text):
            raise self.error(tok, keyword, f"expected a number (got {shown(text)})")
        x = float(text)
        if not math.isfinite(x):
            raise self.error(tok, keyword, f"expected a finite number (got {shown(text)})")
        return x

    def numbers(self, tok: _Token, fields: list[str], keywords) -> list[float]:
        """The values of a data line: one regex for the whole line (fast), each field again
        only to name the bad one."""
        if _NUMBERS.match(" ".join(fields)):
            values = list(map(float, fields))
            if all(map(math.isfinite, values)):
                return values
        return [self.number(tok, f, k) for f, k in zip(fields, keywords, strict=True)]

    def integer(self, tok: _Token) -> int:
        text = str(tok.value)
        if not _INTEGER.match(text) or not -(2**31) <= int(text) < 2**31:
            raise self.error(tok, tok.keyword, f"expected an integer (got {shown(text)})")
        return int(text)

    def epoch(self, tok: _Token, text: str | None = None, keyword: str | None = None) -> int:
        try:
            return parse_epoch(str(tok.value) if text is None else text)
        except ValueError as err:
            raise self.error(tok, keyword or tok.keyword, str(err)) from None

    def units(self, tok: _Token, units: str | None, expected: str | None, keyword: str) -> None:
        """Units, when written, must be the table's exactly (§7.7.1.1, §8.13.6)."""
        if units is None:
            return
        if expected is None:
            raise self.error(
                tok, keyword, f"[{units}]: this keyword takes no units ({_SPEC} §7.7.1.2)"
            )
        if units != expected:
            raise self.error(
                tok,
                keyword,
                f"unit [{units}]: expected [{expected}] ({_SPEC} "
                "§7.7.1.1; no other unit is converted)",
            )

    def text(self, tok: _Token) -> str:
        value = str(tok.value)
        if not value:
            raise self.error(tok, tok.keyword, f"expected a value ({_SPEC} §7.5.1)")
        return value

    def version(self, tok: _Token | None, key: str) -> str:
        if tok is None or tok.kind != "kv" or tok.keyword != key:
            got = "nothing" if tok is None else (tok.keyword or "a data line")
            raise self.error(
                tok,
                tok.keyword if tok else None,
                f"expected {key} first (got {got}; {_SPEC} §7.3.6)",
            )
        if str(tok.value) not in _VERSIONS:
            raise self.error(
                tok, key, f"version {shown(str(tok.value))}: expected one of {', '.join(_VERSIONS)}"
            )
        return str(tok.value)

    def time_system(self, tok: _Token) -> str:
        """The TIME_SYSTEM, upper case (§7.5.3: a normative value is all upper or all lower
        case)."""
        value = self.text(tok)
        if value.islower():
            value = value.upper()
        if value not in TIME_SYSTEMS:
            raise self.error(
                tok,
                "TIME_SYSTEM",
                f"time system {shown(value)} cannot be converted "
                f"(expected one of {', '.join(TIME_SYSTEMS)})",
            )
        return value

    def frame(self, tok: _Token, local_ok: bool = False) -> str:
        value = self.text(tok)
        known = REF_FRAMES | (LOCAL_ORBITAL_FRAMES if local_ok else frozenset())
        if value.upper() not in known:
            raise self.error(
                tok,
                tok.keyword,
                f"unknown reference frame {shown(value)} (expected "
                f"one of {', '.join(sorted(known))}; {_SPEC} §3.2.3.3)",
            )
        return value

    def utc(self, tok: _Token, calendar_ns, system: str, keyword: str | None = None) -> np.ndarray:
        try:
            return utc_ns_from(calendar_ns, system)
        except TimeSystemError as err:
            raise self.error(tok, keyword or tok.keyword, str(err)) from None


def _check_creation_date(v: _Values, header: dict[str, str], toks: dict[str, _Token]) -> None:
    for key in ("CREATION_DATE", "ORIGINATOR"):
        if key not in header:
            raise v.error(
                toks.get("_end"), key, f"missing from the header ({_SPEC} Table 3-1, 5-2)"
            )
    v.epoch(toks["CREATION_DATE"])


_HEADER_KEYS = ("CLASSIFICATION", "CREATION_DATE", "ORIGINATOR", "MESSAGE_ID")


def _tokens(path: str, text: str, message: str) -> tuple[str, list[_Token]]:
    xml = text.lstrip().startswith("<")
    if xml:
        toks = list((_oem_xml_tokens if message == "oem" else _opm_xml_tokens)(path, text))
    else:
        toks = list(_kvn_tokens(path, text))
    return ("XML" if xml else "KVN"), toks


# --------------------------------------------------------------------------------------------
# OEM


_OEM_META_KEYS = frozenset(
    {
        "OBJECT_NAME",
        "OBJECT_ID",
        "CENTER_NAME",
        "REF_FRAME",
        "REF_FRAME_EPOCH",
        "TIME_SYSTEM",
        "START_TIME",
        "USEABLE_START_TIME",
        "USEABLE_STOP_TIME",
        "STOP_TIME",
        "INTERPOLATION",
        "INTERPOLATION_DEGREE",
    }
)
_OEM_META_MANDATORY = (
    "OBJECT_NAME",
    "OBJECT_ID",
    "CENTER_NAME",
    "REF_FRAME",
    "TIME_SYSTEM",
    "START_TIME",
    "STOP_TIME",
)
_INTERPOLATIONS = ("HERMITE", "LAGRANGE", "LINEAR")


class _OemSegmentBuilder:
    def __init__(self, v: _Values, tok: _Token):
        self.v = v
        self.line = tok.line
        self.meta: dict[str, str] = {}
        self.meta_toks: dict[str, _Token] = {}
        self.comments: list[str] = []
        self.data_comments: list[str] = []
        self.cov_comments: list[str] = []
        self.epochs: list[int] = []
        self.states: list[list[float]] = []
        self.acc: list[list[float] | None] = []
        self.covs: list[dict] = []
        self.last_line = tok.line
        self.pending: list[str] = []  # XML: comments waiting for their matrix's EPOCH

    def metadata(self, tok: _Token) -> None:
        key = tok.keyword
        if key not in _OEM_META_KEYS:
            raise self.v.error(tok, key, f"unexpected keyword in OEM metadata ({_SPEC} Table 5-3)")
        if key in self.meta:
            raise self.v.error(
                tok, key, f"given twice in one metadata block (line {self.meta_toks[key].line})"
            )
        self.v.units(tok, tok.units, None, key)
        self.meta[key] = self.v.text(tok)
        self.meta_toks[key] = tok

    def close_metadata(self, tok: _Token) -> None:
        v = self.v
        for key in _OEM_META_MANDATORY:
            if key not in self.meta:
                raise v.error(tok, key, f"missing from the OEM metadata ({_SPEC} Table 5-3)")
        self.time_system = v.time_system(self.meta_toks["TIME_SYSTEM"])
        v.frame(self.meta_toks["REF_FRAME"])
        if "INTERPOLATION" in self.meta:
            if self.meta["INTERPOLATION"].upper() not in _INTERPOLATIONS:
                raise v.error(
                    self.meta_toks["INTERPOLATION"],
                    "INTERPOLATION",
                    f"expected one of "
                    f"{', '.join(_INTERPOLATIONS)} (got "
                    f"{shown(self.meta['INTERPOLATION'])})",
                )
            if "INTERPOLATION_DEGREE" not in self.meta:
                raise v.error(
                    tok,
                    "INTERPOLATION_DEGREE",
                    f"missing: INTERPOLATION is given ({_SPEC} Table 5-3)",
                )
        self.degree = None
        if "INTERPOLATION_DEGREE" in self.meta:
            self.degree = v.integer(self.meta_toks["INTERPOLATION_DEGREE"])
            if self.degree < 0:
                raise v.error(
                    self.meta_toks["INTERPOLATION_DEGREE"],
                    "INTERPOLATION_DEGREE",
                    "expected a degree ≥ 0",
                )
        self.times = {}
        for key in (
            "START_TIME",
            "STOP_TIME",
            "USEABLE_START_TIME",
            "USEABLE_STOP_TIME",
            "REF_FRAME_EPOCH",
        ):
            if key in self.meta:
                self.times[key] = v.epoch(self.meta_toks[key])
        if self.times["STOP_TIME"] < self.times["START_TIME"]:
            raise v.error(self.meta_toks["STOP_TIME"], "STOP_TIME", "before START_TIME")

    def state(self, tok: _Token, fields: list[str], units: list | None) -> None:
        v = self.v
        if len(fields) not in (7, 10):
            raise v.error(
                tok,
                "EPHEMERIS",
                f"expected 7 fields (epoch, X, Y, Z, X_DOT, Y_DOT, "
                f"Z_DOT) or 10 (with X_DDOT, Y_DDOT, Z_DDOT), got {len(fields)} "
                f"({_SPEC} §5.2.4.1)",
            )
        names = (*_STATE_KEYS, *_ACC_KEYS)
        if units is not None:
            for name, unit, expected in zip(names, units, _STATE_UNITS, strict=False):
                v.units(tok, unit, expected, name)
        t = v.epoch(tok, fields[0], "EPOCH")
        if self.epochs and t < self.epochs[-1]:
            raise v.error(
                tok,
                "EPOCH",
                f"epoch out of order: {fields[0]} is before the previous "
                "state's (ephemeris lines are in increasing time)",
            )
        if not self.times["START_TIME"] <= t <= self.times["STOP_TIME"]:
            raise v.error(
                tok,
                "EPOCH",
                f"{fields[0]} is outside START_TIME..STOP_TIME "
                f"({self.meta['START_TIME']} .. {self.meta['STOP_TIME']})",
            )
        values = v.numbers(tok, fields[1:], names[1 : len(fields)])
        self.epochs.append(t)
        self.states.append(values[:6])
        self.acc.append(values[6:] if len(values) == 9 else None)
        self.last_line = tok.line

    def covariance_kv(self, tok: _Token) -> None:
        v = self.v
        key = tok.keyword
        if key == "EPOCH":
            self._finish_cov(tok)
            self.covs.append(
                {
                    "epoch": v.epoch(tok),
                    "tok": tok,
                    "frame": None,
                    "values": [],
                    "comments": self.pending,
                    "by_key": {},
                }
            )
            self.pending = []
            return
        if not self.covs:
            raise v.error(
                tok, key, f"expected EPOCH first in a covariance matrix ({_SPEC} §5.2.5.3)"
            )
        cov = self.covs[-1]
        if key == "COV_REF_FRAME":
            if cov["frame"] is not None or cov["values"] or cov["by_key"]:
                raise v.error(tok, key, "expected right after EPOCH, once")
            cov["frame"] = v.frame(tok, local_ok=True)
        elif key in COVARIANCE_KEYS:  # XML
            if key in cov["by_key"]:
                raise v.error(tok, key, "given twice in one covariance matrix")
            i = COVARIANCE_KEYS.index(key)
            v.units(tok, tok.units, _COV_UNITS[i], key)
            cov["by_key"][key] = v.number(tok, str(tok.value))
        else:
            raise v.error(tok, key, f"unexpected keyword in an OEM covariance ({_SPEC} Table 5-4)")

    def covariance_row(self, tok: _Token, fields: list[str]) -> None:
        v = self.v
        if not self.covs:
            raise v.error(
                tok, "COVARIANCE", f"expected EPOCH before the matrix rows ({_SPEC} §5.2.5.3)"
            )
        cov = self.covs[-1]
        row = cov.get("rows", 0)
        if row >= 6:
            raise v.error(
                tok,
                "COVARIANCE",
                "a 7th row: a covariance matrix has 6 rows (the next one starts with EPOCH)",
            )
        if len(fields) != row + 1:
            raise v.error(
                tok,
                "COVARIANCE",
                f"row {row + 1} of the lower triangle: expected "
                f"{row + 1} values, got {len(fields)} ({_SPEC} §5.2.5.4)",
            )
        cov["values"] += v.numbers(tok, fields, ["COVARIANCE"] * len(fields))
        cov["rows"] = row + 1

    def _finish_cov(self, tok: _Token) -> None:
        if not self.covs:
            return
        cov = self.covs[-1]
        if cov.get("done"):
            return
        cov["done"] = True
        if cov["by_key"]:
            missing = [k for k in COVARIANCE_KEYS if k not in cov["by_key"]]
            if missing or cov["values"]:
                raise self.v.error(
                    tok,
                    missing[0] if missing else "COVARIANCE",
                    f"a covariance matrix needs all 21 terms ({_SPEC} Table 3-3)",
                )
            cov["values"] = [cov["by_key"][k] for k in COVARIANCE_KEYS]
        if len(cov["values"]) != 21:
            raise self.v.error(
                tok,
                "COVARIANCE",
                f"the matrix of EPOCH line {cov['tok'].line} has "
                f"{len(cov['values'])} of its 21 terms",
            )
        if len(self.covs) > 1 and cov["epoch"] < self.covs[-2]["epoch"]:
            raise self.v.error(
                cov["tok"], "EPOCH", f"covariance epochs out of order ({_SPEC} §5.2.5.7)"
            )

    def close_covariance(self, tok: _Token) -> None:
        if not self.covs:
            raise self.v.error(tok, "COVARIANCE_STOP", "a covariance section without a matrix")
        self._finish_cov(tok)

    def build(self, end_tok: _Token) -> OemSegment:
        v = self.v
        if not self.epochs:
            raise v.error(
                end_tok,
                "EPHEMERIS",
                f"the segment of line {self.line} has no ephemeris line (truncated?)",
            )
        ts = self.time_system
        times = {k: int(v.utc(self.meta_toks[k], [t], ts)[0]) for k, t in self.times.items()}
        epochs = v.utc(end_tok, np.array(self.epochs, dtype=np.int64), ts, "EPOCH")
        states = np.array(self.states, dtype=float) * 1e3
        acc = None
        if any(a is not None for a in self.acc):
            acc = np.array([a if a is not None else [np.nan] * 3 for a in self.acc]) * 1e3
        covs = []
        if self.covs:
            mats = np.zeros((len(self.covs), 6, 6))
            mats[:, _TRIL[0], _TRIL[1]] = np.array([c["values"] for c in self.covs]) * _KM2_TO_M2
            mats = mats + np.swapaxes(np.tril(mats, -1), 1, 2)
            utcs = v.utc(self.covs[0]["tok"], [c["epoch"] for c in self.covs], ts, "EPOCH")
            covs = [
                OemCovariance(int(u), c["frame"], m, c["comments"], c["tok"].line)
                for u, c, m in zip(utcs.tolist(), self.covs, mats, strict=True)
            ]
        meta = self.meta
        return OemSegment(
            metadata=dict(meta),
            comments=self.comments,
            object_name=meta["OBJECT_NAME"],
            object_id=meta["OBJECT_ID"],
            center_name=meta["CENTER_NAME"],
            ref_frame=meta["REF_FRAME"],
            time_system=ts,
            ref_frame_epoch_utc_ns=times.get("REF_FRAME_EPOCH"),
            interpolation=meta.get("INTERPOLATION"),
            interpolation_degree=self.degree,
            useable_start_utc_ns=times.get("USEABLE_START_TIME"),
            useable_stop_utc_ns=times.get("USEABLE_STOP_TIME"),
            start_utc_ns=times["START_TIME"],
            stop_utc_ns=times["STOP_TIME"],
            epoch_utc_ns=epochs,
            r_m=states[:, :3],
            v_m_s=states[:, 3:],
            a_m_s2=acc,
            covariances=covs,
            line=self.line,
            data_comments=self.data_comments,
            covariance_comments=self.cov_comments,
        )


def parse_oem(text: str, source: str | Path = "<oem>") -> Oem:
    """An OEM (KVN or XML) from its text; ``source`` names it in errors."""
    path = str(source)
    v = _Values(path)
    encoding, toks = _tokens(path, text, "oem")
    it = iter(toks)
    first = next(it, None)
    version = v.version(first, "CCSDS_OEM_VERS")
    header: dict[str, str] = {}
    header_toks: dict[str, _Token] = {}
    comments: list[str] = []
    segments: list[OemSegment] = []
    seg: _OemSegmentBuilder | None = None
    state = "header"  # header | meta | data | covariance | after_covariance
    last = first
    system = None
    for tok in it:
        last = tok
        kind, key = tok.kind, tok.keyword
        if state == "header":
            if kind == "comment":
                comments.append(str(tok.value))
            elif kind == "kv" and key in _HEADER_KEYS:
                if key in header:
                    raise v.error(tok, key, "given twice in the header")
                if key == "CLASSIFICATION" and version != "3.0":
                    raise v.error(tok, key, "CLASSIFICATION is an OEM 3.0 keyword")
                header[key] = v.text(tok)
                header_toks[key] = tok
            elif kind == "open" and key == "META":
                header_toks["_end"] = tok
                _check_creation_date(v, header, header_toks)
                seg, state = _OemSegmentBuilder(v, tok), "meta"
            else:
                raise _out_of_place(v, tok, "the OEM header", "META_START")
        elif state == "meta":
            if kind == "comment":
                if seg.meta:
                    raise v.error(
                        tok,
                        "COMMENT",
                        f"metadata comments come right after META_START ({_SPEC} §7.8.9)",
                    )
                seg.comments.append(str(tok.value))
            elif kind == "kv":
                seg.metadata(tok)
            elif kind == "close" and key == "META":
                seg.close_metadata(tok)
                if system is not None and seg.time_system != system:
                    raise v.error(
                        seg.meta_toks["TIME_SYSTEM"],
                        "TIME_SYSTEM",
                        f"{seg.time_system}"
                        f" after {system}: the time system is fixed within an OEM "
                        f"({_SPEC} §5.2.4.5)",
                    )
                system = seg.time_system
                state = "data"
            else:
                raise _out_of_place(v, tok, "OEM metadata", "META_STOP")
        elif state == "data":
            if kind == "comment":
                if seg.epochs:
                    raise v.error(
                        tok,
                        "COMMENT",
                        f"comments must not appear within ephemeris lines ({_SPEC} §7.8.9)",
                    )
                seg.data_comments.append(str(tok.value))
            elif kind in ("fields", "state"):
                seg.state(tok, list(tok.value), tok.units if kind == "state" else None)
            elif kind == "open" and key == "COVARIANCE":
                if not seg.epochs:
                    raise v.error(tok, "COVARIANCE_START", "before any ephemeris line")
                state = "covariance"
            elif kind == "open" and key == "META":
                segments.append(seg.build(tok))
                seg, state = _OemSegmentBuilder(v, tok), "meta"
            else:
                raise _out_of_place(v, tok, "OEM ephemeris data", "an ephemeris line")
        elif state == "covariance":
            if kind == "comment":
                if seg.covs and encoding == "KVN":
                    raise v.error(
                        tok,
                        "COMMENT",
                        f"covariance comments come right after COVARIANCE_START ({_SPEC} §7.8.9)",
                    )
                if encoding == "KVN":
                    seg.cov_comments.append(str(tok.value))
                else:
                    seg.pending.append(str(tok.value))
            elif kind == "kv":
                seg.covariance_kv(tok)
            elif kind == "fields":
                seg.covariance_row(tok, list(tok.value))
            elif kind == "close" and key == "COVARIANCE":
                seg.close_covariance(tok)
                # XML: each <covarianceMatrix> is its own block; KVN: one section per segment
                state = "after_covariance" if encoding == "KVN" else "data_after_covariance"
            else:
                raise _out_of_place(v, tok, "an OEM covariance section", "COVARIANCE_STOP")
        elif state in ("after_covariance", "data_after_covariance"):
            if kind == "open" and key == "META":
                segments.append(seg.build(tok))
                seg, state = _OemSegmentBuilder(v, tok), "meta"
            elif state == "data_after_covariance" and kind == "open" and key == "COVARIANCE":
                state = "covariance"
            else:
                raise _out_of_place(v, tok, "after an OEM covariance section", "META_START")
    if state in ("header", "meta", "covariance"):
        what = {
            "header": "in the header (no META_START)",
            "meta": "inside a metadata block (no META_STOP)",
            "covariance": "inside a covariance section (no COVARIANCE_STOP)",
        }
        raise v.error(last, None, f"the message ends {what[state]}: truncated?")
    segments.append(seg.build(last))
    return Oem(path, encoding, version, header, comments, segments)


def _out_of_place(v: _Values, tok: _Token, where: str, expected: str) -> Exception:
    if tok.kind == "kv":
        return v.error(tok, tok.keyword, f"unexpected keyword in {where} ({_SPEC})")
    if tok.kind in ("open", "close"):
        return v.error(
            tok,
            f"{tok.keyword}_{'START' if tok.kind == 'open' else 'STOP'}",
            f"out of place in {where} (expected {expected})",
        )
    if tok.kind == "comment":
        return v.error(tok, "COMMENT", f"out of place in {where} ({_SPEC} §7.8)")
    got = " ".join(tok.value)[:40] if isinstance(tok.value, list) else str(tok.value)
    return v.error(tok, None, f"unexpected line {shown(got)} in {where} (expected {expected})")


def read_oem(path: str | Path, max_bytes: int = MAX_MESSAGE_BYTES) -> Oem:
    """The OEM file at ``path`` (bounded reading: :func:`~.common.read_message`)."""
    return parse_oem(read_message(path, max_bytes), path)


# --------------------------------------------------------------------------------------------
# OPM


_OPM_KEYS: dict[str, tuple[str, str | None]] = {
    # keyword: (block, units)
    "OBJECT_NAME": ("metadata", None),
    "OBJECT_ID": ("metadata", None),
    "CENTER_NAME": ("metadata", None),
    "REF_FRAME": ("metadata", None),
    "REF_FRAME_EPOCH": ("metadata", None),
    "TIME_SYSTEM": ("metadata", None),
    "EPOCH": ("stateVector", None),
    "X": ("stateVector", "km"),
    "Y": ("stateVector", "km"),
    "Z": ("stateVector", "km"),
    "X_DOT": ("stateVector", "km/s"),
    "Y_DOT": ("stateVector", "km/s"),
    "Z_DOT": ("stateVector", "km/s"),
    "SEMI_MAJOR_AXIS": ("keplerianElements", "km"),
    "ECCENTRICITY": ("keplerianElements", None),
    "INCLINATION": ("keplerianElements", "deg"),
    "RA_OF_ASC_NODE": ("keplerianElements", "deg"),
    "ARG_OF_PERICENTER": ("keplerianElements", "deg"),
    "TRUE_ANOMALY": ("keplerianElements", "deg"),
    "MEAN_ANOMALY": ("keplerianElements", "deg"),
    "GM": ("keplerianElements", "km**3/s**2"),
    "MASS": ("spacecraftParameters", "kg"),
    "SOLAR_RAD_AREA": ("spacecraftParameters", "m**2"),
    "SOLAR_RAD_COEFF": ("spacecraftParameters", None),
    "DRAG_AREA": ("spacecraftParameters", "m**2"),
    "DRAG_COEFF": ("spacecraftParameters", None),
    "COV_REF_FRAME": ("covarianceMatrix", None),
    **{k: ("covarianceMatrix", u) for k, u in zip(COVARIANCE_KEYS, _COV_UNITS, strict=True)},
    "MAN_EPOCH_IGNITION": ("maneuverParameters", None),
    "MAN_DURATION": ("maneuverParameters", "s"),
    "MAN_DELTA_MASS": ("maneuverParameters", "kg"),
    "MAN_REF_FRAME": ("maneuverParameters", None),
    "MAN_DV_1": ("maneuverParameters", "km/s"),
    "MAN_DV_2": ("maneuverParameters", "km/s"),
    "MAN_DV_3": ("maneuverParameters", "km/s"),
}
_BLOCK_ORDER = ("header", "metadata", *_OPM_BLOCKS)
_SI = {
    "km": 1e3,
    "km/s": 1e3,
    "deg": math.pi / 180.0,
    "km**3/s**2": 1e9,
    "kg": 1.0,
    "m**2": 1.0,
    "s": 1.0,
    None: 1.0,
}
_KEPLER_KEYS = (
    "SEMI_MAJOR_AXIS",
    "ECCENTRICITY",
    "INCLINATION",
    "RA_OF_ASC_NODE",
    "ARG_OF_PERICENTER",
)
_MAN_KEYS = (
    "MAN_EPOCH_IGNITION",
    "MAN_DURATION",
    "MAN_DELTA_MASS",
    "MAN_REF_FRAME",
    "MAN_DV_1",
    "MAN_DV_2",
    "MAN_DV_3",
)
_SPACECRAFT_KEYS = ("MASS", "SOLAR_RAD_AREA", "SOLAR_RAD_COEFF", "DRAG_AREA", "DRAG_COEFF")


def parse_opm(text: str, source: str | Path = "<opm>") -> Opm:
    """An OPM (KVN or XML) from its text; ``source`` names it in errors."""
    path = str(source)
    v = _Values(path)
    encoding, toks = _tokens(path, text, "opm")
    it = iter(toks)
    first = next(it, None)
    version = v.version(first, "CCSDS_OPM_VERS")
    values: dict[str, dict[str, _Token]] = {b: {} for b in _BLOCK_ORDER}
    comments: dict[str, list[str]] = {b: [] for b in _BLOCK_ORDER}
    maneuvers: list[dict[str, _Token]] = []
    man_comments: list[list[str]] = []
    pending: list[str] = []
    at = 0  # index in _BLOCK_ORDER of the current block
    last = first
    for tok in it:
        last = tok
        if tok.kind == "comment":
            pending.append(str(tok.value))
            continue
        if tok.kind == "open" and tok.keyword == "MANEUVER":  # XML <maneuverParameters>
            maneuvers.append({})
            man_comments.append([])
            continue
        if tok.kind != "kv":
            raise _out_of_place(v, tok, "an OPM", "KEYWORD = value")
        key = tok.keyword
        if key in _HEADER_KEYS:
            block, units = "header", None
        elif key.startswith("USER_DEFINED_") and len(key) > len("USER_DEFINED_"):
            block, units = "userDefinedParameters", None
        elif key in _OPM_KEYS:
            block, units = _OPM_KEYS[key]
        else:
            raise v.error(tok, key, f"unexpected keyword in an OPM ({_SPEC} Tables 3-1 to 3-3)")
        if tok.block is not None and tok.block != block:
            raise v.error(tok, key, f"belongs in <{block}>, not <{tok.block}>")
        k = _BLOCK_ORDER.index(block)
        if k < at:
            raise v.error(
                tok,
                key,
                f"out of order: the {block} block comes before the "
                f"{_BLOCK_ORDER[at]} block ({_SPEC} §7.4.8)",
            )
        at = k
        v.units(tok, tok.units, units, key)
        mid_block = v.error(
            tok,
            "COMMENT",
            f"comments must not appear between the components of a logical block ({_SPEC} §7.8.7)",
        )
        if block == "maneuverParameters":
            if tok.block is None and key == "MAN_EPOCH_IGNITION":  # KVN: a new maneuver
                maneuvers.append({})
                man_comments.append([])
            if not maneuvers:
                raise v.error(tok, key, "expected MAN_EPOCH_IGNITION first in a maneuver")
            man = maneuvers[-1]
            if pending:
                if man:
                    raise mid_block
                man_comments[-1] += pending
                pending = []
            want = _MAN_KEYS[len(man)] if len(man) < len(_MAN_KEYS) else None
            if key != want:
                raise v.error(
                    tok,
                    key,
                    f"expected {want or 'MAN_EPOCH_IGNITION (a new maneuver)'}"
                    f": each maneuver gives all of {', '.join(_MAN_KEYS)} in this order "
                    f"({_SPEC} §3.2.4.8)",
                )
            man[key] = tok
            continue
        if pending:
            if values[block]:
                raise mid_block
            comments[block] += pending
            pending = []
        if key in values[block]:
            raise v.error(tok, key, f"given twice (line {values[block][key].line})")
        values[block][key] = tok
    if pending:
        raise v.error(last, "COMMENT", "comments at the end of the message belong to no block")
    return _build_opm(v, path, encoding, version, values, comments, maneuvers, man_comments, last)


def _need(v: _Values, block: dict[str, _Token], keys, last: _Token, what: str) -> None:
    for key in keys:
        if key not in block:
            raise v.error(last, key, f"missing from the OPM {what} ({_SPEC} Table 3-3)")


def _build_opm(v, path, encoding, version, values, comments, maneuvers, man_comments, last) -> Opm:
    header = {k: v.text(t) for k, t in values["header"].items()}
    _check_creation_date(v, header, {**values["header"], "_end": last})
    meta_t = values["metadata"]
    for key in ("OBJECT_NAME", "OBJECT_ID", "CENTER_NAME", "REF_FRAME", "TIME_SYSTEM"):
        if key not in meta_t:
            raise v.error(last, key, f"missing from the OPM metadata ({_SPEC} Table 3-2)")
    meta = {k: v.text(t) for k, t in meta_t.items()}
    ts = v.time_system(meta_t["TIME_SYSTEM"])
    v.frame(meta_t["REF_FRAME"])

    def utc(tok: _Token) -> int:
        return int(v.utc(tok, [v.epoch(tok)], ts)[0])

    def num(tok: _Token) -> float:
        return v.number(tok, str(tok.value)) * _SI[_OPM_KEYS[tok.keyword][1]]

    sv = values["stateVector"]
    _need(v, sv, _STATE_KEYS, last, "state vector")
    epoch = utc(sv["EPOCH"])
    state = np.array([num(sv[k]) for k in _STATE_KEYS[1:]])
    kep = None
    kt = values["keplerianElements"]
    if kt:
        _need(v, kt, (*_KEPLER_KEYS, "GM"), last, "Keplerian elements (all or none)")
        anomalies = [k for k in ("TRUE_ANOMALY", "MEAN_ANOMALY") if k in kt]
        if len(anomalies) != 1:
            raise v.error(
                kt[anomalies[1]] if anomalies else last,
                "TRUE_ANOMALY",
                "expected exactly one of TRUE_ANOMALY, MEAN_ANOMALY",
            )
        kep = {k: num(t) for k, t in kt.items()}
        if kep["GM"] <= 0.0:
            raise v.error(kt["GM"], "GM", "expected GM > 0")
    spacecraft = {k: num(t) for k, t in values["spacecraftParameters"].items()}
    cov = None
    ct = dict(values["covarianceMatrix"])
    cov_frame = None
    if ct:
        if "COV_REF_FRAME" in ct:
            cov_frame = v.frame(ct.pop("COV_REF_FRAME"), local_ok=True)
        _need(v, ct, COVARIANCE_KEYS, last, "covariance matrix (all 21 terms or none)")
        cov = np.zeros((6, 6))
        cov[_TRIL] = [v.number(ct[k], str(ct[k].value)) * _KM2_TO_M2 for k in COVARIANCE_KEYS]
        cov = cov + np.tril(cov, -1).T
    mans = []
    for man, mc in zip(maneuvers, man_comments, strict=True):
        if len(man) != len(_MAN_KEYS):
            missing = next(k for k in _MAN_KEYS if k not in man)
            raise v.error(last, missing, f"missing from a maneuver ({_SPEC} §3.2.4.8)")
        if "MASS" not in spacecraft:
            raise v.error(
                man["MAN_EPOCH_IGNITION"],
                "MASS",
                f"a maneuver needs the spacecraft MASS ({_SPEC} §3.2.4.9)",
            )
        mans.append(
            {
                "epoch_utc_ns": utc(man["MAN_EPOCH_IGNITION"]),
                "duration_s": num(man["MAN_DURATION"]),
                "delta_mass_kg": num(man["MAN_DELTA_MASS"]),
                "ref_frame": v.frame(man["MAN_REF_FRAME"], local_ok=True),
                "dv_m_s": np.array([num(man[f"MAN_DV_{i}"]) for i in (1, 2, 3)]),
                "comments": mc,
            }
        )
    frame_epoch = utc(meta_t["REF_FRAME_EPOCH"]) if "REF_FRAME_EPOCH" in meta_t else None
    user = {
        k.removeprefix("USER_DEFINED_"): str(t.value)
        for k, t in values["userDefinedParameters"].items()
    }
    return Opm(
        source=path,
        encoding=encoding,
        version=version,
        header=header,
        metadata=meta,
        comments=comments["header"],
        object_name=meta["OBJECT_NAME"],
        object_id=meta["OBJECT_ID"],
        center_name=meta["CENTER_NAME"],
        ref_frame=meta["REF_FRAME"],
        time_system=ts,
        epoch_utc_ns=epoch,
        r_m=state[:3],
        v_m_s=state[3:],
        keplerian=kep,
        spacecraft=spacecraft,
        covariance=cov,
        cov_ref_frame=cov_frame,
        maneuvers=mans,
        user_defined=user,
        ref_frame_epoch_utc_ns=frame_epoch,
        metadata_comments=comments["metadata"],
        data_comments={b: comments[b] for b in _OPM_BLOCKS if comments[b]},
    )


def read_opm(path: str | Path, max_bytes: int = MAX_MESSAGE_BYTES) -> Opm:
    """The OPM file at ``path`` (bounded reading: :func:`~.common.read_message`)."""
    return parse_opm(read_message(path, max_bytes), path)


# --------------------------------------------------------------------------------------------
# Writing

_MAX_DIGITS = 16  # §7.5.6: at most 16 digits in a fixed-point value


def _fixed(x: float, decimals: int) -> str:
    """``x`` with ``decimals`` decimals, fewer if the value would need more than 16 digits."""
    if not math.isfinite(x):
        raise ValueError(f"a non-finite value ({x}) cannot be written in a CCSDS message")
    whole = len(str(int(abs(x)))) if abs(x) >= 1.0 else 1
    return f"{x:.{max(0, min(decimals, _MAX_DIGITS - whole))}f}"


def _sci(x: float) -> str:
    if not math.isfinite(x):
        raise ValueError(f"a non-finite value ({x}) cannot be written in a CCSDS message")
    return f"{x:.15e}"


def _epoch(utc_ns: int, system: str) -> str:
    return _epochs([int(utc_ns)], system)[0]


def _km(x_m: float) -> str:
    return _fixed(x_m / 1e3, 9)


def _km_s(x: float) -> str:
    return _fixed(x / 1e3, 12)


def _oem_meta_items(s: OemSegment) -> list[tuple[str, str]]:
    ts = s.time_system
    items = [
        ("OBJECT_NAME", s.object_name),
        ("OBJECT_ID", s.object_id),
        ("CENTER_NAME", s.center_name),
        ("REF_FRAME", s.ref_frame),
    ]
    if s.ref_frame_epoch_utc_ns is not None:
        items.append(("REF_FRAME_EPOCH", _epoch(s.ref_frame_epoch_utc_ns, ts)))
    items += [("TIME_SYSTEM", ts), ("START_TIME", _epoch(s.start_utc_ns, ts))]
    if s.useable_start_utc_ns is not None:
        items.append(("USEABLE_START_TIME", _epoch(s.useable_start_utc_ns, ts)))
    if s.useable_stop_utc_ns is not None:
        items.append(("USEABLE_STOP_TIME", _epoch(s.useable_stop_utc_ns, ts)))
    items.append(("STOP_TIME", _epoch(s.stop_utc_ns, ts)))
    if s.interpolation is not None:
        items.append(("INTERPOLATION", s.interpolation))
    if s.interpolation_degree is not None:
        items.append(("INTERPOLATION_DEGREE", str(int(s.interpolation_degree))))
    return items


def _header_items(header: dict[str, str]) -> list[tuple[str, str]]:
    return [(k, header[k]) for k in _HEADER_KEYS if k in header]


def _epochs(utc_ns, system: str) -> list[str]:
    """UTC calendar ns → epoch strings in ``system`` with 9 fraction digits (vectorised)."""
    cal = calendar_ns_in(np.asarray(utc_ns, np.int64), system)
    return np.datetime_as_string(cal.astype("datetime64[ns]"), unit="ns").tolist()


def _decimals(values: np.ndarray, decimals: int) -> int:
    """``decimals``, fewer where the largest value would need more than 16 digits (§7.5.6)."""
    if not np.isfinite(values).all():
        raise ValueError("a non-finite value cannot be written in a CCSDS message")
    big = float(np.abs(values).max(initial=0.0))
    whole = len(str(int(big))) if big >= 1.0 else 1
    return max(0, min(decimals, _MAX_DIGITS - whole))


def _state_lines(s: OemSegment) -> list[str]:
    """The ephemeris lines (epoch, km, km/s[, km/s²]), one string each."""
    epochs = _epochs(s.epoch_utc_ns, s.time_system)
    r, v = np.asarray(s.r_m, float) / 1e3, np.asarray(s.v_m_s, float) / 1e3
    fmt = "%s" + f" %.{_decimals(r, 9)}f" * 3 + f" %.{_decimals(v, 12)}f" * 3
    rows = np.hstack([r, v]).tolist()
    if s.a_m_s2 is None:
        return [fmt % (e, *row) for e, row in zip(epochs, rows, strict=True)]
    a = np.asarray(s.a_m_s2, float) / 1e3
    has = np.isfinite(a).all(axis=1)
    fmt_a = fmt + f" %.{_decimals(a[has], 12)}f" * 3
    acc = a.tolist()
    return [
        fmt_a % (e, *row, *ak) if h else fmt % (e, *row)
        for e, row, ak, h in zip(epochs, rows, acc, has.tolist(), strict=True)
    ]


def _cov_terms(matrix: np.ndarray) -> list[str]:
    return [_sci(x / _KM2_TO_M2) for x in np.asarray(matrix)[_TRIL]]


_COV_ROWS = "\n".join(" ".join(["%.15e"] * (n + 1)) for n in range(6))


def _cov_blocks(covs: list[OemCovariance], system: str) -> list[tuple[str, str | None, list]]:
    """(epoch string, COV_REF_FRAME, 21 km-based terms) of each covariance (vectorised)."""
    if not covs:
        return []
    terms = np.array([np.asarray(c.matrix, float)[_TRIL] for c in covs]) / _KM2_TO_M2
    if not np.isfinite(terms).all():
        raise ValueError("a non-finite covariance term cannot be written in a CCSDS message")
    epochs = _epochs([c.epoch_utc_ns for c in covs], system)
    return [(e, c.ref_frame, t) for e, c, t in zip(epochs, covs, terms.tolist(), strict=True)]


def _check_writable(oem: Oem) -> None:
    for s in oem.segments:
        if s.time_system not in TIME_SYSTEMS:
            raise ValueError(f"time system {s.time_system!r}: expected one of {TIME_SYSTEMS}")
        if len(s.epoch_utc_ns) == 0:
            raise ValueError(f"segment of {s.object_name!r}: no state to write")
        if np.any(np.diff(np.asarray(s.epoch_utc_ns)) < 0):
            raise ValueError(f"segment of {s.object_name!r}: epochs out of order")


def format_oem(oem: Oem, encoding: str = "KVN") -> str:
    """The text of ``oem`` as a version-3.0 OEM in KVN or XML (digits: see the module doc)."""
    _check_writable(oem)
    if encoding == "KVN":
        return _oem_kvn(oem)
    if encoding == "XML":
        return _oem_xml(oem)
    raise ValueError(f"encoding {encoding!r}: expected 'KVN' or 'XML'")


def _oem_kvn(oem: Oem) -> str:
    out = ["CCSDS_OEM_VERS = 3.0"]
    out += [f"COMMENT {c}" for c in oem.comments]
    out += [f"{k} = {v}" for k, v in _header_items(oem.header)]
    for s in oem.segments:
        out += ["", "META_START"]
        out += [f"COMMENT {c}" for c in s.comments]
        out += [f"{k} = {v}" for k, v in _oem_meta_items(s)]
        out += ["META_STOP", ""]
        out += [f"COMMENT {c}" for c in s.data_comments]
        out += _state_lines(s)
        if s.covariances:
            out += ["", "COVARIANCE_START"]
            out += [f"COMMENT {c}" for c in s.covariance_comments]
            for epoch, frame, terms in _cov_blocks(s.covariances, s.time_system):
                out.append(f"EPOCH = {epoch}")
                if frame is not None:
                    out.append(f"COV_REF_FRAME = {frame}")
                out.append(_COV_ROWS % tuple(terms))
            out.append("COVARIANCE_STOP")
    return "\n".join(out) + "\n"


_XML_HEAD = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<{root} xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"\n'
    '     xsi:noNamespaceSchemaLocation="https://sanaregistry.org/r/ndmxml_unqualified/'
    'ndmxml-3.0.0-master-3.0.xsd"\n'
    '     id="CCSDS_{ROOT}_VERS" version="3.0">'
)


def _el(indent: int, tag: str, text: str, units: str | None = None) -> str:
    attr = f" units={quoteattr(units)}" if units else ""
    return f"{' ' * indent}<{tag}{attr}>{escape(text)}</{tag}>"


def _xml_header_lines(comments: list[str], header: dict[str, str]) -> list[str]:
    out = ["  <header>"]
    out += [_el(4, "COMMENT", c) for c in comments]
    out += [_el(4, k, v) for k, v in _header_items(header)]
    return [*out, "  </header>"]


def _oem_xml(oem: Oem) -> str:
    out = [_XML_HEAD.format(root="oem", ROOT="OEM"), *_xml_header_lines(oem.comments, oem.header)]
    out.append("  <body>")
    names = (*_STATE_KEYS, *_ACC_KEYS)
    for s in oem.segments:
        out += ["    <segment>", "      <metadata>"]
        out += [_el(8, "COMMENT", c) for c in s.comments]
        out += [_el(8, k, v) for k, v in _oem_meta_items(s)]
        out += ["      </metadata>", "      <data>"]
        out += [_el(8, "COMMENT", c) for c in s.data_comments]
        for line in _state_lines(s):
            out.append("        <stateVector>")
            out += [
                _el(10, n, f, u)
                for n, f, u in zip(names, line.split(" "), _STATE_UNITS, strict=False)
            ]
            out.append("        </stateVector>")
        blocks = _cov_blocks(s.covariances, s.time_system)
        for k, (c, (epoch, frame, terms)) in enumerate(zip(s.covariances, blocks, strict=True)):
            out.append("        <covarianceMatrix>")
            out += [_el(10, "COMMENT", t) for t in (s.covariance_comments if k == 0 else [])]
            out += [_el(10, "COMMENT", t) for t in c.comments]
            out.append(_el(10, "EPOCH", epoch))
            if frame is not None:
                out.append(_el(10, "COV_REF_FRAME", frame))
            out += [
                _el(10, key, f"{term:.15e}", unit)
                for key, term, unit in zip(COVARIANCE_KEYS, terms, _COV_UNITS, strict=True)
            ]
            out.append("        </covarianceMatrix>")
        out += ["      </data>", "    </segment>"]
    out += ["  </body>", "</oem>"]
    return "\n".join(out) + "\n"


def _opm_blocks(opm: Opm) -> list[tuple[str, list[tuple[str, str, str | None]]]]:
    """(block, [(keyword, value, units)]) in the blue book's order (Table 3-3)."""
    ts = opm.time_system
    units = {k: u for k, (_, u) in _OPM_KEYS.items()}
    sv = [("EPOCH", _epoch(opm.epoch_utc_ns, ts), None)]
    sv += [(k, _km(x), "km") for k, x in zip(("X", "Y", "Z"), opm.r_m, strict=True)]
    sv += [
        (k, _km_s(x), "km/s") for k, x in zip(("X_DOT", "Y_DOT", "Z_DOT"), opm.v_m_s, strict=True)
    ]
    blocks = [("stateVector", sv)]
    if opm.keplerian:
        kep = []
        order = (*_KEPLER_KEYS, "TRUE_ANOMALY", "MEAN_ANOMALY", "GM")
        for k in order:
            if k not in opm.keplerian:
                continue
            x = opm.keplerian[k]
            if k == "SEMI_MAJOR_AXIS":
                text = _km(x)
            elif k == "ECCENTRICITY":
                text = _fixed(x, 15)
            elif k == "GM":
                text = _sci(x / 1e9)
            else:
                text = _fixed(math.degrees(x), 12)
            kep.append((k, text, units[k]))
        blocks.append(("keplerianElements", kep))
    if opm.spacecraft:
        blocks.append(
            (
                "spacecraftParameters",
                [
                    (k, _sci(opm.spacecraft[k]), units[k])
                    for k in _SPACECRAFT_KEYS
                    if k in opm.spacecraft
                ],
            )
        )
    if opm.covariance is not None:
        cov = [("COV_REF_FRAME", opm.cov_ref_frame, None)] if opm.cov_ref_frame else []
        cov += list(zip(COVARIANCE_KEYS, _cov_terms(opm.covariance), _COV_UNITS, strict=True))
        blocks.append(("covarianceMatrix", cov))
    for m in opm.maneuvers:
        blocks.append(
            (
                "maneuverParameters",
                [
                    ("MAN_EPOCH_IGNITION", _epoch(m["epoch_utc_ns"], ts), None),
                    ("MAN_DURATION", _fixed(m["duration_s"], 9), "s"),
                    ("MAN_DELTA_MASS", _fixed(m["delta_mass_kg"], 9), "kg"),
                    ("MAN_REF_FRAME", m["ref_frame"], None),
                    *[(f"MAN_DV_{i + 1}", _km_s(x), "km/s") for i, x in enumerate(m["dv_m_s"])],
                ],
            )
        )
    if opm.user_defined:
        blocks.append(
            (
                "userDefinedParameters",
                [(f"USER_DEFINED_{k}", v, None) for k, v in opm.user_defined.items()],
            )
        )
    return blocks


def _opm_meta_items(opm: Opm) -> list[tuple[str, str]]:
    items = [
        ("OBJECT_NAME", opm.object_name),
        ("OBJECT_ID", opm.object_id),
        ("CENTER_NAME", opm.center_name),
        ("REF_FRAME", opm.ref_frame),
    ]
    if opm.ref_frame_epoch_utc_ns is not None:
        items.append(("REF_FRAME_EPOCH", _epoch(opm.ref_frame_epoch_utc_ns, opm.time_system)))
    return [*items, ("TIME_SYSTEM", opm.time_system)]


def format_opm(opm: Opm, encoding: str = "KVN") -> str:
    """The text of ``opm`` as a version-3.0 OPM in KVN or XML (digits: see the module doc)."""
    if opm.time_system not in TIME_SYSTEMS:
        raise ValueError(f"time system {opm.time_system!r}: expected one of {TIME_SYSTEMS}")
    blocks = _opm_blocks(opm)
    if encoding == "KVN":
        out = ["CCSDS_OPM_VERS = 3.0"]
        out += [f"COMMENT {c}" for c in opm.comments]
        out += [f"{k} = {v}" for k, v in _header_items(opm.header)]
        out += [""] + [f"COMMENT {c}" for c in opm.metadata_comments]
        out += [f"{k} = {v}" for k, v in _opm_meta_items(opm)]
        man = 0
        for block, items in blocks:
            out.append("")
            if block == "maneuverParameters":
                out += [f"COMMENT {c}" for c in opm.maneuvers[man].get("comments", [])]
                man += 1
            else:
                out += [f"COMMENT {c}" for c in opm.data_comments.get(block, [])]
            out += [f"{k} = {v}" + (f" [{u}]" if u else "") for k, v, u in items]
        return "\n".join(out) + "\n"
    if encoding != "XML":
        raise ValueError(f"encoding {encoding!r}: expected 'KVN' or 'XML'")
    out = [_XML_HEAD.format(root="opm", ROOT="OPM"), *_xml_header_lines(opm.comments, opm.header)]
    out += ["  <body>", "    <segment>", "      <metadata>"]
    out += [_el(8, "COMMENT", c) for c in opm.metadata_comments]
    out += [_el(8, k, v) for k, v in _opm_meta_items(opm)]
    out += ["      </metadata>", "      <data>"]
    man = 0
    for block, items in blocks:
        out.append(f"        <{block}>")
        if block == "maneuverParameters":
            out += [_el(10, "COMMENT", c) for c in opm.maneuvers[man].get("comments", [])]
            man += 1
        else:
            out += [_el(10, "COMMENT", c) for c in opm.data_comments.get(block, [])]
        for k, value, u in items:
            if k.startswith("USER_DEFINED_"):
                name = quoteattr(k.removeprefix("USER_DEFINED_"))
                out.append(
                    f"          <USER_DEFINED parameter={name}>{escape(value)}</USER_DEFINED>"
                )
            else:
                out.append(_el(10, k, value, u))
        out.append(f"        </{block}>")
    out += ["      </data>", "    </segment>", "  </body>", "</opm>"]
    return "\n".join(out) + "\n"

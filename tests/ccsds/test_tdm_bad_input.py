"""Bad TDMs: each is one line naming the file, the line and the keyword (CcsdsError, exit 2)
— never a traceback, never a partial read.

The fixtures are written by the tests into tmp_path, each named for its defect, from one valid
KVN (and one XML) message modelled on CCSDS 503.0-B-2 Figure E-6. The rules cited are
503.0-B-2's (section and table numbers in the messages).
"""

from __future__ import annotations

import re

import pytest

from ops_replay.ccsds.common import CcsdsError
from ops_replay.ccsds.tdm import parse_tdm, read_tdm

KVN = """\
CCSDS_TDM_VERS = 2.0
COMMENT a valid message, defects are substituted into it
CREATION_DATE = 2013-11-05T12:00:00
ORIGINATOR = ISTRAC
META_START
TIME_SYSTEM = UTC
PARTICIPANT_1 = SHIP_FIJI
PARTICIPANT_2 = PSLV-C25
MODE = SEQUENTIAL
PATH = 1,2,1
RANGE_UNITS = km
ANGLE_TYPE = AZEL
META_STOP
DATA_START
RANGE = 2013-11-05T09:18:00.000 1234.5678
ANGLE_1 = 2013-11-05T09:18:00.000 123.4
ANGLE_2 = 2013-11-05T09:18:00.000 12.3
RANGE = 2013-11-05T09:18:00.100 1234.6789
ANGLE_1 = 2013-11-05T09:18:00.100 123.5
ANGLE_2 = 2013-11-05T09:18:00.100 12.4
DATA_STOP
"""
# line numbers in KVN (21 lines): 6 TIME_SYSTEM, 7 PARTICIPANT_1, 10 PATH, 11 RANGE_UNITS,
# 13 META_STOP, 14 DATA_START, 15-20 the records, 21 DATA_STOP

XML = """\
<?xml version="1.0" encoding="UTF-8"?>
<tdm xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" id="CCSDS_TDM_VERS" version="2.0">
  <header>
    <CREATION_DATE>2013-11-05T12:00:00</CREATION_DATE>
    <ORIGINATOR>ISTRAC</ORIGINATOR>
  </header>
  <body>
    <segment>
      <metadata>
        <TIME_SYSTEM>UTC</TIME_SYSTEM>
        <PARTICIPANT_1>SHIP_FIJI</PARTICIPANT_1>
        <PATH>1,1</PATH>
      </metadata>
      <data>
        <observation>
          <EPOCH>2013-11-05T09:18:00.000</EPOCH>
          <RANGE>1234.5678</RANGE>
        </observation>
        <observation>
          <EPOCH>2013-11-05T09:18:00.100</EPOCH>
          <RANGE>1234.6789</RANGE>
        </observation>
      </data>
    </segment>
  </body>
</tdm>
"""
# XML lines (26): 10 TIME_SYSTEM, 11 PARTICIPANT_1, 14 <data>, 17 the first RANGE, 21 the
# second, 24 </data>


def sub(text: str, old: str, new: str, count: int = 1) -> str:
    assert old in text, old
    return text.replace(old, new, count)


def rejected(tmp_path, name: str, content: str | bytes, line: int | None, keyword: str | None):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    with pytest.raises(CcsdsError) as info:
        read_tdm(path)
    message = str(info.value)
    where = f"{path}:{line}: " if line else f"{path}: "
    assert message.startswith(where + (f"{keyword}: " if keyword else "")), message
    assert "\n" not in message and info.value.exit_code == 2
    return message


def test_the_templates_are_valid():
    kvn = parse_tdm(KVN)
    assert [len(s.observations) for s in kvn.segments] == [6]
    assert kvn.segments[0].observations.line.tolist() == [15, 16, 17, 18, 19, 20]
    xml = parse_tdm(XML)
    assert xml.segments[0].observations.line.tolist() == [17, 21]
    assert xml.segments[0].observations.value.tolist() == [1234567.8, 1234678.9]


KVN_CASES = [
    # (file name, old, new, line, keyword, what the message says)
    ("nan-value.tdm", "1234.6789", "NaN", 18, "RANGE", "NaN or Inf"),
    ("inf-value.tdm", "12.3\n", "-Inf\n", 17, "ANGLE_2", "NaN or Inf"),
    ("overflowing-value.tdm", "1234.6789", "1e999", 18, "RANGE", "overflows"),
    ("overflow-after-km-to-m.tdm", "1234.6789", "1.7e308", 18, "RANGE", "overflows"),
    ("not-a-number.tdm", "123.5", "12O.5", 19, "ANGLE_1", "not a number"),
    ("three-fields.tdm", "123.5", "123.5 deg", 19, "ANGLE_1", "3 fields"),
    ("no-measurement.tdm", " 123.5", "", 19, "ANGLE_1", "one field"),
    ("no-equals.tdm", "ANGLE_1 = 2013-11-05T09:18:00.100", "ANGLE_1 2013-11-05T09:18:00.100",
     19, "ANGLE_1", "KEYWORD = timetag"),
    ("unknown-data-keyword.tdm", "ANGLE_2 = 2013-11-05T09:18:00.100",
     "ANGLE_3 = 2013-11-05T09:18:00.100", 20, "ANGLE_3", "unknown data keyword"),
    ("index-beyond-five.tdm", "ANGLE_1 = 2013-11-05T09:18:00.100",
     "TRANSMIT_FREQ_6 = 2013-11-05T09:18:00.100", 19, "TRANSMIT_FREQ_6", "1–5"),
    ("lower-case-keyword.tdm", "ANGLE_1 = 2013-11-05T09:18:00.100",
     "angle_1 = 2013-11-05T09:18:00.100", 19, "angle_1", "unknown data keyword"),
    ("epoch-out-of-order.tdm", "RANGE = 2013-11-05T09:18:00.100", "RANGE = 2013-11-05T09:17:59.900",
     18, "RANGE", "is earlier than the RANGE record at line 15"),
    ("epoch-repeated.tdm", "ANGLE_2 = 2013-11-05T09:18:00.100", "ANGLE_2 = 2013-11-05T09:18:00.000",
     20, "ANGLE_2", "repeats"),
    ("bad-epoch.tdm", "2013-11-05T09:18:00.100 1234", "2013-11-05 09:18:00.100 1234",
     18, "RANGE", "timetag"),
    ("epoch-no-leading-zeros.tdm", "2013-11-05T09:18:00.100 123.5", "2013-11-5T9:18:00.100 123.5",
     19, "ANGLE_1", "timetag"),
    ("leap-second.tdm", "2013-11-05T09:18:00.100 123.5", "2013-11-05T23:59:60.000 123.5",
     19, "ANGLE_1", "leap second"),
    ("february-30.tdm", "2013-11-05T09:18:00.100 123.5", "2013-02-30T09:18:00.100 123.5",
     19, "ANGLE_1", "timetag"),
    ("day-366-of-2013.tdm", "2013-11-05T09:18:00.100 123.5", "2013-366T09:18:00.100 123.5",
     19, "ANGLE_1", "timetag"),
    ("epoch-before-1972.tdm", "2013-11-05T09:18:00.000 123.4", "1969-07-20T20:17:40.000 123.4",
     16, "ANGLE_1", "before 1972"),
    ("epoch-after-2261.tdm", "2013-11-05T09:18:00.000 123.4", "2300-01-01T00:00:00.000 123.4",
     16, "ANGLE_1", "after 2261"),
    ("unknown-time-system.tdm", "TIME_SYSTEM = UTC", "TIME_SYSTEM = UT1", 6, "TIME_SYSTEM",
     "cannot be converted"),
    ("met-time-system.tdm", "TIME_SYSTEM = UTC", "TIME_SYSTEM = MET", 6, "TIME_SYSTEM",
     "cannot be converted"),
    ("missing-time-system.tdm", "TIME_SYSTEM = UTC\n", "", 12, "TIME_SYSTEM", "missing"),
    ("missing-participants.tdm", "PARTICIPANT_1 = SHIP_FIJI\nPARTICIPANT_2 = PSLV-C25\n", "",
     11, "PARTICIPANT_1", "at least one participant"),
    ("path-to-undefined-participant.tdm", "PATH = 1,2,1", "PATH = 1,3,1", 10, "PATH",
     "participant 3 is not defined"),
    ("path-with-blanks.tdm", "PATH = 1,2,1", "PATH = 1, 2, 1", 10, "PATH", "no blanks"),
    ("unknown-range-unit.tdm", "RANGE_UNITS = km", "RANGE_UNITS = m", 11, "RANGE_UNITS",
     "expected one of km, s, RU"),
    ("unknown-angle-type.tdm", "ANGLE_TYPE = AZEL", "ANGLE_TYPE = HADEC", 12, "ANGLE_TYPE",
     "AZEL, RADEC, XEYN, XSYE"),
    ("unknown-metadata-keyword.tdm", "ANGLE_TYPE = AZEL", "ANGLE_UNITS = deg", 12, "ANGLE_UNITS",
     "unknown metadata keyword"),
    ("participant-6.tdm", "PARTICIPANT_2 = PSLV-C25", "PARTICIPANT_6 = PSLV-C25", 8,
     "PARTICIPANT_6", "1–5"),
    ("metadata-twice.tdm", "ANGLE_TYPE = AZEL", "RANGE_UNITS = s", 12, "RANGE_UNITS",
     "given twice (first at line 11)"),
    ("metadata-nan.tdm", "ANGLE_TYPE = AZEL", "RANGE_MODULUS = nan", 12, "RANGE_MODULUS",
     "NaN or Inf"),
    ("negative-modulus.tdm", "ANGLE_TYPE = AZEL", "RANGE_MODULUS = -1", 12, "RANGE_MODULUS",
     "≥ 0"),
    ("correction-without-applied.tdm", "ANGLE_TYPE = AZEL", "CORRECTION_RANGE = 0.01", 12,
     "CORRECTIONS_APPLIED", "mandatory when CORRECTION_RANGE"),
    ("sequential-with-path-1.tdm", "PATH = 1,2,1", "PATH_1 = 1,2", 10, "PATH_1",
     "MODE = SEQUENTIAL uses PATH"),
    ("unknown-header-keyword.tdm", "ORIGINATOR = ISTRAC", "ORIGINATOR = ISTRAC\nAGENCY = ISRO",
     5, "AGENCY", "unknown header keyword"),
    ("missing-originator.tdm", "ORIGINATOR = ISTRAC\n", "", 4, "ORIGINATOR", "missing"),
    ("bad-creation-date.tdm", "CREATION_DATE = 2013-11-05T12:00:00", "CREATION_DATE = today",
     3, "CREATION_DATE", "time code"),
    ("unsupported-version.tdm", "CCSDS_TDM_VERS = 2.0", "CCSDS_TDM_VERS = 3.0", 1,
     "CCSDS_TDM_VERS", "1.0 or 2.0"),
    ("no-data-stop.tdm", "DATA_STOP\n", "", 14, "DATA_STOP", "truncated"),
    ("no-meta-stop.tdm", "META_STOP\n", "", 13, "DATA_START", "expected META_STOP"),
    ("text-between-sections.tdm", "META_STOP\n", "META_STOP\nRANGE_UNITS = km\n", 14,
     "RANGE_UNITS", "outside any section"),
    ("comment-between-sections.tdm", "META_STOP\n", "META_STOP\nCOMMENT here\n", 14, "COMMENT",
     "outside any section"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "old", "new", "line", "keyword", "what"),
    KVN_CASES,
    ids=[c[0] for c in KVN_CASES],
)
def test_kvn_defect(tmp_path, name, old, new, line, keyword, what):
    message = rejected(tmp_path, name, sub(KVN, old, new), line, keyword)
    assert what in message, message


def test_keyword_not_listed_in_data_types(tmp_path):
    """DATA_TYPES lists RANGE and ANGLE_1: the first ANGLE_2 record (line 17) is refused."""
    text = sub(KVN, "ANGLE_TYPE = AZEL", "DATA_TYPES = RANGE,ANGLE_1")
    message = rejected(tmp_path, "keyword-not-in-data-types.tdm", text, 17, "ANGLE_2")
    assert "not listed in DATA_TYPES (line 12)" in message


def test_empty_data_section(tmp_path):
    """A segment must hold at least one record (3.1.3)."""
    text = KVN.replace("DATA_START\n", "DATA_START\nCOMMENT nothing\nDATA_STOP\n", 1)
    text = text[: text.index("DATA_STOP\n") + len("DATA_STOP\n")]
    message = rejected(tmp_path, "empty-data-section.tdm", text, 16, "DATA_STOP")
    assert "empty data section" in message


def test_truncated_in_the_metadata(tmp_path):
    text = KVN[: KVN.index("MODE")]
    message = rejected(tmp_path, "cut-in-metadata.tdm", text, 5, "META_STOP")
    assert "never followed by META_STOP" in message


def test_truncated_in_the_data(tmp_path):
    """Cut mid-record: no DATA_STOP, named at its DATA_START (never a partial read)."""
    text = KVN[: KVN.index("123.5")]
    message = rejected(tmp_path, "cut-in-data.tdm", text, 14, "DATA_STOP")
    assert "truncated" in message


def test_no_segment(tmp_path):
    rejected(tmp_path, "header-only.tdm", KVN[: KVN.index("META_START")], 5, "META_START")


def test_earliest_defect_is_named(tmp_path):
    """Two defects: the one earlier in the file is the one named (a metadata error in a later
    segment does not hide a bad record of an earlier one)."""
    second = KVN[KVN.index("META_START") :].replace("TIME_SYSTEM = UTC", "TIME_SYSTEM = SCLK")
    text = sub(KVN, "1234.6789", "NaN") + second
    rejected(tmp_path, "two-defects.tdm", text, 18, "RANGE")
    rejected(tmp_path, "later-metadata-defect.tdm", KVN + second, 23, "TIME_SYSTEM")


def test_binary_and_empty_and_other_messages(tmp_path):
    head = KVN.encode()[:200]
    binary = head + b"\x00\x01\x02" + b"x" * 50
    rejected(tmp_path, "binary.tdm", binary, head.count(b"\n") + 1, None)
    rejected(tmp_path, "empty.tdm", "\n\n", None, None)
    rejected(tmp_path, "latin-1.tdm", KVN.replace("ISTRAC", "ISTRÄC").encode("latin-1"), 4, None)
    oem = "CCSDS_OEM_VERS = 2.0\nCREATION_DATE = 2013-11-05T12:00:00\n"
    message = rejected(tmp_path, "an-oem.tdm", oem, 1, "CCSDS_OEM_VERS")
    assert "expected a TDM" in message


def test_line_endings_and_tabs(tmp_path):
    """CR LF, CR, LF CR (4.2.11) and tabs: the same records and the same line numbers."""
    ref = parse_tdm(KVN).segments[0].observations
    for name, text in {
        "crlf.tdm": KVN.replace("\n", "\r\n"),
        "cr.tdm": KVN.replace("\n", "\r"),
        "lfcr.tdm": KVN.replace("\n", "\n\r"),
        "tabs.tdm": KVN.replace(" = ", "\t=\t"),
        "bom.tdm": "\ufeff" + KVN,
    }.items():
        (tmp_path / name).write_bytes(text.encode("utf-8"))
        obs = read_tdm(tmp_path / name).segments[0].observations
        assert obs.equals(ref) and obs.line.tolist() == ref.line.tolist(), name
    message = rejected(
        tmp_path, "crlf-nan.tdm", sub(KVN, "1234.6789", "NaN").replace("\n", "\r\n"), 18, "RANGE"
    )
    assert "NaN" in message


XML_CASES = [
    ("xml-nan.xml", "<RANGE>1234.6789</RANGE>", "<RANGE>NaN</RANGE>", 21, "RANGE", "NaN or Inf"),
    ("xml-inf.xml", "<RANGE>1234.6789</RANGE>", "<RANGE>INF</RANGE>", 21, "RANGE", "NaN or Inf"),
    ("xml-two-values.xml", "<RANGE>1234.6789</RANGE>", "<RANGE>1234.6789 1</RANGE>", 21,
     "RANGE", "3 fields"),
    ("xml-unknown-keyword.xml", "<RANGE>1234.6789</RANGE>", "<RANGES>1234.6789</RANGES>", 21,
     "RANGES", "unknown data keyword"),
    ("xml-epoch-out-of-order.xml", "<EPOCH>2013-11-05T09:18:00.100</EPOCH>",
     "<EPOCH>2013-11-05T09:17:00.100</EPOCH>", 21, "RANGE", "earlier than"),
    ("xml-no-epoch.xml", "<EPOCH>2013-11-05T09:18:00.100</EPOCH>", "", 21, "RANGE",
     "no <EPOCH> before it"),
    ("xml-epoch-after-value.xml",
     "<EPOCH>2013-11-05T09:18:00.100</EPOCH>\n          <RANGE>1234.6789</RANGE>",
     "<RANGE>1234.6789</RANGE>\n          <EPOCH>2013-11-05T09:18:00.100</EPOCH>", 20, "RANGE",
     "no <EPOCH>"),
    ("xml-two-measurements.xml", "<RANGE>1234.6789</RANGE>",
     "<RANGE>1234.6789</RANGE><ANGLE_1>1</ANGLE_1>", 21, "ANGLE_1", "a second measurement"),
    ("xml-no-measurement.xml", "<RANGE>1234.6789</RANGE>", "", 22, "observation",
     "without a measurement"),
    ("xml-unknown-time-system.xml", "<TIME_SYSTEM>UTC</TIME_SYSTEM>",
     "<TIME_SYSTEM>TCB</TIME_SYSTEM>", 10, "TIME_SYSTEM", "cannot be converted"),
    ("xml-missing-time-system.xml", "<TIME_SYSTEM>UTC</TIME_SYSTEM>", "", 13, "TIME_SYSTEM",
     "missing"),
    ("xml-unknown-metadata.xml", "<PATH>1,1</PATH>", "<PATHS>1,1</PATHS>", 12, "PATHS",
     "unknown metadata keyword"),
    ("xml-empty-value.xml", "<PATH>1,1</PATH>", "<PATH></PATH>", 12, "PATH", "empty value"),
    ("xml-element-in-value.xml", "<RANGE>1234.6789</RANGE>", "<RANGE><km>1234.6789</km></RANGE>",
     21, "km", "holds only text"),
    ("xml-text-in-structure.xml", "<observation>\n          <EPOCH>2013-11-05T09:18:00.100",
     "<observation>stray\n          <EPOCH>2013-11-05T09:18:00.100", 20, "observation",
     "unexpected text"),
    ("xml-unknown-element.xml", "<data>", "<data><extra/>", 14, "extra", "COMMENT or observation"),
    ("xml-no-version.xml", ' version="2.0"', "", 2, "CCSDS_TDM_VERS", "no version attribute"),
    ("xml-wrong-root.xml", "<tdm xmlns", "<oem xmlns", 2, "oem", "unexpected element"),
    ("xml-unclosed.xml", "  </body>\n</tdm>\n", "", 25, "body", "not closed: a truncated"),
    ("xml-cut-mid-value.xml", XML[XML.index("234.6789</RANGE>") :], "", 21, "RANGE",
     "truncated"),
    ("xml-unknown-header-keyword.xml", "<ORIGINATOR>", "<AGENCY>ISRO</AGENCY><ORIGINATOR>", 5,
     "AGENCY", "unknown header keyword"),
    ("xml-mismatched-tag.xml", "</RANGE>", "</ANGLE_1>", 17, "RANGE", "mismatched tag"),
    ("xml-doctype.xml", '<?xml version="1.0" encoding="UTF-8"?>\n',
     '<?xml version="1.0" encoding="UTF-8"?>\n<!DOCTYPE tdm [<!ENTITY a "aaaaaaaaaa">]>\n', 2,
     None, "DOCTYPE"),
    ("xml-external-entity.xml", '<?xml version="1.0" encoding="UTF-8"?>\n',
     '<?xml version="1.0" encoding="UTF-8"?>\n<!DOCTYPE tdm SYSTEM "file:///etc/passwd">\n', 2,
     None, "DOCTYPE"),
    ("xml-empty-data.xml", XML[XML.index("        <observation>") : XML.index("      </data>")],
     "", 15, "data", "empty data section"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "old", "new", "line", "keyword", "what"), XML_CASES, ids=[c[0] for c in XML_CASES]
)
def test_xml_defect(tmp_path, name, old, new, line, keyword, what):
    message = rejected(tmp_path, name, sub(XML, old, new), line, keyword)
    assert what in message, message


def test_messages_quote_the_input_safely(tmp_path):
    """An escape sequence in the input reaches the message escaped, on one line."""
    message = rejected(tmp_path, "escape.tdm", sub(KVN, "123.5", "12\x1b[31m3.5"), 19, "ANGLE_1")
    assert "\x1b" not in message and re.search(r"\\x1b", message)


def test_earliest_defect_across_structure_and_records(tmp_path):
    """A bad record before a structural defect (a truncated later segment, text between
    sections, a metadata line without '=', an XML defect further down) is the one named —
    and the structural defect when it comes first."""
    nan = sub(KVN, "1234.6789", "NaN")  # line 18
    second = KVN[KVN.index("META_START") :]  # lines 22-37 when appended
    cases = {
        "nan-then-truncated.tdm": (nan + second[: second.index("DATA_STOP")], 18, "RANGE"),
        "nan-then-stray-text.tdm": (nan + "junk\n" + second, 18, "RANGE"),
        "stray-text-then-nan.tdm": (KVN + "junk\n" + sub(second, "1234.6789", "NaN"), 22, "junk"),
        "nan-then-no-equals.tdm": (nan + sub(second, "PATH = 1,2,1", "PATH 1,2,1"), 18, "RANGE"),
        "no-equals-then-nan.tdm": (sub(nan, "PATH = 1,2,1", "PATH 1,2,1"), 10, "PATH"),
        "nan-then-bad-marker-order.tdm": (nan + second.replace("META_STOP", "DATA_STOP"), 18,
                                          "RANGE"),
    }  # fmt: skip
    for name, (text, line, keyword) in cases.items():
        rejected(tmp_path, name, text, line, keyword)
    xml_nan = sub(XML, "<RANGE>1234.5678</RANGE>", "<RANGE>NaN</RANGE>")  # line 17
    truncated = xml_nan[: xml_nan.index("  </body>")]
    rejected(tmp_path, "xml-nan-then-unclosed.xml", truncated, 17, "RANGE")
    extra = sub(xml_nan, "</data>", "<extra/></data>")
    rejected(tmp_path, "xml-nan-then-unknown-element.xml", extra, 17, "RANGE")
    extra_first = sub(sub(XML, "<data>", "<data><extra/>"), "1234.6789", "NaN")
    rejected(tmp_path, "xml-unknown-element-then-nan.xml", extra_first, 14, "extra")

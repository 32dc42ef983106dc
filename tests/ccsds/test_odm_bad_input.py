"""Hostile and malformed OEM/OPM input: one line naming the file, the line and the keyword
(exit 2) — never a traceback, never a partial read.

Each case damages a reference file of ``../shared/external/ccsds/odm`` (Orekit's OEMExample1,
OPMExample1/3, the blue book's G-2 and G-14) in one place; the authority for what is malformed
is CCSDS 502.0-B-3 (the section each message cites), and the expected line is the damaged one.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ops_replay.ccsds import odm
from ops_replay.ccsds.common import CcsdsError
from tests.external import external

OEM1 = ("orekit", "oem", "OEMExample1.txt")
OPM1 = ("orekit", "opm", "OPMExample1.txt")


def _text(*parts: str) -> str:
    return external("ccsds", "odm", *parts).read_text(encoding="utf-8")


def _line_of(text: str, needle: str) -> int:
    return next(n for n, line in enumerate(text.splitlines(), 1) if needle in line)


def _refused(tmp_path: Path, text: str | bytes, reader=odm.read_oem, name="bad.oem") -> str:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    with pytest.raises(CcsdsError) as err:
        reader(path)
    message = str(err.value)
    assert "\n" not in message and err.value.exit_code == 2
    assert message.startswith(f"{path}:") or message.startswith(f"{path} "), message
    return message.removeprefix(str(path))


def _expect(message: str, line: int | None, keyword: str | None, what: str) -> None:
    head = f":{line}" if line else ""
    head += f": {keyword}: " if keyword else ": "
    assert message.startswith(head), (message, head)
    assert re.search(what, message), message


def test_truncated_inside_metadata(tmp_path: Path) -> None:
    text = _text(*OEM1)
    cut = text[: text.index("\nUSEABLE_STOP_TIME", text.index("META_START", 400)) + 1]
    msg = _refused(tmp_path, cut)
    _expect(msg, cut.count("\n"), None, "ends inside a metadata block.*truncated")
    msg = _refused(tmp_path, cut + "USEABLE_ST")  # and in the middle of a keyword
    _expect(msg, cut.count("\n") + 1, None, "unexpected line 'USEABLE_ST")


def test_truncated_inside_an_ephemeris_line(tmp_path: Path) -> None:
    text = _text(*OEM1)
    i = text.index("1996-12-28T21:59:02.267")
    cut = text[: i + 40]  # the line stops after two numbers
    msg = _refused(tmp_path, cut)
    _expect(msg, _line_of(cut, "1996-12-28T21:59:02.267"), "EPHEMERIS", "expected 7 fields")


def test_truncated_inside_a_covariance(tmp_path: Path) -> None:
    text = _text(*OEM1)
    cut = text[: text.rindex("-3.0302350e-07")]
    msg = _refused(tmp_path, cut)
    _expect(msg, cut.rstrip().count("\n") + 1, None, "inside a covariance section.*truncated")
    # the first section left open: the next META_START is out of place there
    cut = text.replace("COVARIANCE_STOP", "", 1)
    line = _line_of(cut[cut.index("COVARIANCE_START") :], "META_START")
    line += cut[: cut.index("COVARIANCE_START")].count("\n")
    msg = _refused(tmp_path, cut)
    _expect(msg, line, "META_START", "out of place in an OEM covariance section")


def test_covariance_row_with_a_missing_value(tmp_path: Path) -> None:
    text = _text(*OEM1).replace("4.6189273e-04 6.7824216e-04", "4.6189273e-04", 1)
    line = next(n for n, x in enumerate(text.splitlines(), 1) if x.strip() == "4.6189273e-04")
    msg = _refused(tmp_path, text)
    _expect(msg, line, "COVARIANCE", "row 2 of the lower triangle: expected 2 values, got 1")


def test_covariance_with_a_seventh_row(tmp_path: Path) -> None:
    text = _text(*OEM1).replace("COVARIANCE_STOP", "1.0 2.0\nCOVARIANCE_STOP", 1)
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "1.0 2.0"), "COVARIANCE", "a 7th row")


def test_binary_data(tmp_path: Path) -> None:
    data = _text(*OEM1).encode()
    data = data[:300] + b"\x00\x01\x02" + data[300:]
    msg = _refused(tmp_path, data)
    _expect(msg, data[:300].count(b"\n") + 1, None, "binary data")


def test_not_utf8(tmp_path: Path) -> None:
    data = _text(*OEM1).encode().replace(b"MARS", b"M\xe4RS", 1)
    msg = _refused(tmp_path, data)
    assert "not UTF-8" in msg


@pytest.mark.parametrize("bad", ["NaN", "nan", "inf", "-Infinity", "1e999", "1,5", "0x10", ""])
def test_nan_and_non_numbers_in_an_ephemeris_line(tmp_path: Path, bad: str) -> None:
    text = _text(*OEM1).replace("-280.045", bad, 1)
    msg = _refused(tmp_path, text)
    line = _line_of(text, "1996-12-18T12:00:00.331 2789.619")
    if bad == "":
        _expect(msg, line, "EPHEMERIS", "expected 7 fields")
    else:
        _expect(msg, line, "Y", "expected a (finite )?number")


def test_nan_in_xml(tmp_path: Path) -> None:
    text = _text("bluebook_v3", "oem_g14.xml").replace("<Y>-308.1</Y>", "<Y>NaN</Y>")
    msg = _refused(tmp_path, text, name="bad.xml")
    _expect(msg, _line_of(text, "<Y>NaN</Y>") - 3, "Y", "expected a number")


def test_epoch_out_of_order(tmp_path: Path) -> None:
    text = _text(*OEM1).replace("1996-12-18T12:02:00.331", "1996-12-18T11:59:00.331", 1)
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "1996-12-18T11:59:00.331"), "EPOCH", "out of order")


def test_epoch_outside_the_segment(tmp_path: Path) -> None:
    text = _text(*OEM1).replace("1996-12-18T12:02:00.331", "1997-12-18T12:02:00.331", 1)
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "1997-12-18T12:02:00.331"), "EPOCH", "outside START_TIME")


def test_bad_epoch_string(tmp_path: Path) -> None:
    text = _text(*OEM1).replace("1996-12-18T12:02:00.331", "1996-13-18T12:02:00.331", 1)
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "1996-13-18T12:02:00.331"), "EPOCH", "CCSDS time code")


def test_unknown_frame(tmp_path: Path) -> None:
    text = _text(*OEM1).replace("REF_FRAME           = J2000", "REF_FRAME = ZZRF", 1)
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "ZZRF"), "REF_FRAME", "unknown reference frame 'ZZRF'")
    text = _text(*OPM1).replace("ITRF2000", "ZZRF")
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    _expect(msg, _line_of(text, "ZZRF"), "REF_FRAME", "unknown reference frame")


@pytest.mark.parametrize("system", ["UT1", "TCB", "GMST", "MET", "utc", ""])
def test_time_system_that_cannot_be_converted(tmp_path: Path, system: str) -> None:
    text = _text(*OEM1).replace("TIME_SYSTEM         = UTC", f"TIME_SYSTEM = {system}", 1)
    msg = _refused(tmp_path, text)
    what = "expected a value" if not system else "cannot be converted"
    _expect(msg, _line_of(text, f"TIME_SYSTEM = {system}"), "TIME_SYSTEM", what)


def test_time_system_changing_within_an_oem(tmp_path: Path) -> None:
    text = _text(*OEM1)
    i = text.index("TIME_SYSTEM", text.index("META_START", 500))
    text = text[:i] + text[i:].replace("UTC", "TAI", 1)
    msg = _refused(tmp_path, text)
    _expect(msg, text[:i].count("\n") + 1, "TIME_SYSTEM", "TAI after UTC.*fixed within an OEM")


@pytest.mark.parametrize(("old", "new", "key"), [
    ("X =              6503.514000", "X = 6503514.0 [m]", "X"),
    ("X_DOT =            -0.873160", "X_DOT = -0.873160 [km/h]", "X_DOT"),
    ("MASS =           3000.000000", "MASS = 3000.0 [g]", "MASS"),
    ("DRAG_COEFF =        2.500000", "DRAG_COEFF = 2.5 [n/a]", "DRAG_COEFF"),
])  # fmt: skip
def test_unknown_or_wrong_units(tmp_path: Path, old: str, new: str, key: str) -> None:
    text = _text(*OPM1).replace(old, new)
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    _expect(msg, _line_of(text, new), key, r"unit \[|takes no units")


def test_wrong_units_in_xml(tmp_path: Path) -> None:
    text = _text("bluebook_v3", "opm_g5.xml").replace(
        "<X>6503.514000</X>", '<X units="m">6503514</X>'
    )
    msg = _refused(tmp_path, text, odm.read_opm, "bad.xml")
    _expect(msg, _line_of(text, 'units="m"'), "X", r"unit \[m\]: expected \[km\]")


def test_enormous_message_is_bounded(tmp_path: Path) -> None:
    """A sparse 600 MiB file: refused by its size before anything is read."""
    path = tmp_path / "huge.oem"
    with path.open("wb") as f:
        f.write(b"CCSDS_OEM_VERS = 3.0\n")
        f.truncate(600 * 2**20)
    with pytest.raises(CcsdsError, match=r"huge.oem: \d+ bytes: expected at most \d+ bytes"):
        odm.read_oem(path)
    small = tmp_path / "small.oem"
    small.write_text(_text(*OEM1), encoding="utf-8")
    with pytest.raises(CcsdsError, match="expected at most 1000 bytes"):
        odm.read_oem(small, max_bytes=1000)


def test_empty_and_not_a_file(tmp_path: Path) -> None:
    msg = _refused(tmp_path, "\n\n  \n")
    assert "empty" in msg
    with pytest.raises(CcsdsError, match="not a regular file"):
        odm.read_oem(tmp_path)
    with pytest.raises(CcsdsError, match="cannot read"):
        odm.read_oem(tmp_path / "missing.oem")


def test_wrong_message_type(tmp_path: Path) -> None:
    msg = _refused(tmp_path, _text(*OPM1))
    _expect(msg, 1, "CCSDS_OPM_VERS", "expected CCSDS_OEM_VERS first")
    msg = _refused(tmp_path, _text(*OEM1), odm.read_opm, "bad.opm")
    _expect(msg, 1, "CCSDS_OEM_VERS", "expected CCSDS_OPM_VERS first")


def test_unknown_version(tmp_path: Path) -> None:
    msg = _refused(tmp_path, _text(*OEM1).replace("CCSDS_OEM_VERS = 3.0", "CCSDS_OEM_VERS = 4.1"))
    _expect(msg, 1, "CCSDS_OEM_VERS", "version '4.1'")


def test_unexpected_keyword_in_an_opm(tmp_path: Path) -> None:
    text = _text(*OPM1).replace("DRAG_AREA", "DRAG_AERA")
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    _expect(msg, _line_of(text, "DRAG_AERA"), "DRAG_AERA", "unexpected keyword in an OPM")


def test_missing_mandatory_keyword(tmp_path: Path) -> None:
    text = _text(*OPM1).replace("Z_DOT =            -4.191076\n", "")
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    assert ": Z_DOT: missing from the OPM state vector" in msg
    text = _text(*OEM1).replace("OBJECT_ID           = 1996-062A\n", "", 1)
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "META_STOP"), "OBJECT_ID", "missing from the OEM metadata")


def test_opm_blocks_all_or_none(tmp_path: Path) -> None:
    text = _text("bluebook_v3", "opm_g2.kvn").replace("ECCENTRICITY = 0.020842611\n", "")
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    assert "ECCENTRICITY: missing from the OPM Keplerian elements (all or none)" in msg
    text = _text("orekit", "opm", "OPMExample3.txt").replace("CZ_DOT_Y = ", "CZ_DOT_W = ")
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    _expect(msg, _line_of(text, "CZ_DOT_W"), "CZ_DOT_W", "unexpected keyword")
    text = _text("bluebook_v3", "opm_g2.kvn").replace("MAN_DELTA_MASS = -18.418 [kg]\n", "")
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    _expect(msg, _line_of(text, "MAN_REF_FRAME = EME2000"), "MAN_REF_FRAME",
            "expected MAN_DELTA_MASS")  # fmt: skip


def test_comment_inside_a_block(tmp_path: Path) -> None:
    text = _text(*OPM1).replace("Y =              1239.647000", "COMMENT here\nY = 1239.647")
    msg = _refused(tmp_path, text, odm.read_opm, "bad.opm")
    _expect(msg, _line_of(text, "Y = 1239.647"), "COMMENT", "between the components")
    text = _text(*OEM1).replace(
        "1996-12-18T12:01:00.331", "COMMENT inside\n1996-12-18T12:01:00.331", 1
    )
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "COMMENT inside"), "COMMENT", "within ephemeris lines")


def test_duplicate_keyword(tmp_path: Path) -> None:
    twice = "CENTER_NAME = MARS BARYCENTER\nCENTER_NAME = EARTH"
    text = _text(*OEM1).replace("CENTER_NAME         = MARS BARYCENTER", twice, 1)
    msg = _refused(tmp_path, text)
    _expect(msg, _line_of(text, "CENTER_NAME = EARTH"), "CENTER_NAME", "given twice")


def test_malformed_and_hostile_xml(tmp_path: Path) -> None:
    text = _text("bluebook_v3", "oem_g14.xml").replace("</X_DOT>", "</X_DOTT>", 1)
    msg = _refused(tmp_path, text, name="bad.xml")
    assert "malformed XML" in msg and msg.startswith(f":{_line_of(text, '</X_DOTT>')}:")
    laughs = (
        '<?xml version="1.0"?>\n<!DOCTYPE oem [<!ENTITY a "aaaaaaaaaa">'
        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>\n<oem id="CCSDS_OEM_VERS" version="3.0">'
        "<header><COMMENT>&b;</COMMENT></header></oem>\n"
    )
    msg = _refused(tmp_path, laughs, name="laughs.xml")
    assert "XML refused" in msg
    text = _text("bluebook_v3", "oem_g14.xml").replace("<X_DDOT>0.008</X_DDOT>", "<W>1</W>", 1)
    msg = _refused(tmp_path, text, name="bad.xml")
    sv = text[: text.index("<W>1</W>")].rindex("<stateVector>")
    _expect(msg, text[:sv].count("\n") + 1, "stateVector", "expected the elements")
    text = _text("bluebook_v3", "oem_g14.xml").replace("<data>", "<data><FOO/>", 1)
    msg = _refused(tmp_path, text, name="bad.xml")
    _expect(msg, _line_of(text, "<FOO/>"), "FOO", "unexpected element in <data>")


def test_xml_truncated(tmp_path: Path) -> None:
    text = _text("bluebook_v3", "oem_g14.xml")
    cut = text[: len(text) // 2]
    msg = _refused(tmp_path, cut, name="cut.xml")
    assert ("malformed XML" in msg and "no element found" in msg) or "unclosed" in msg


def test_errors_escape_control_characters(tmp_path: Path) -> None:
    text = _text(*OEM1).replace("-280.045", "\x1b[31m", 1)
    msg = _refused(tmp_path, text)
    assert "\x1b" not in msg and "\\x1b" in msg

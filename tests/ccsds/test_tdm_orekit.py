"""The TDM reader against Orekit's own TDM test files and the values Orekit's test class
asserts for them.

Files: ``shared/external/ccsds/tdm/orekit/{kvn,xml}/`` = CS-SI/Orekit
``src/test/resources/ccsds/tdm/`` (commit fe4aee84, Apache-2.0), cut-down examples of the 2007
blue book (503.0-B-1 Annex D) and Orekit's own all-keywords and malformed files. Expected
values: CS-SI/Orekit ``src/test/java/org/orekit/files/ccsds/ndm/tdm/TdmParserTest.java``
(``validateTDMExample4/6/8``, ``validateTDMExample15``, ``validateTDMExampleAllKeywordsCommon``,
``testDataNumberFormatErrorTypeKeyValue``, ``testWrongDataKeywordKeyValue``,
``testInconsistentDataLineKeyValue``, ``testInconsistentDataBlockXml``, ``testIssue963``,
``testInconsistentTimeSystemsKeyValue``): the numbers below are Orekit's literals.

Two deliberate differences from Orekit, both the issue's design: a RANGE in seconds is kept in
seconds (Orekit multiplies by c; the test checks value × c against Orekit's number), and
comments keep their underscores (Orekit turns ``GEOSCX_INP`` into ``GEOSCX INP``, the
"underscore = blank" equivalence of 503.0-B-2 4.3.8).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ops_replay.ccsds.common import CcsdsError, parse_epoch
from ops_replay.ccsds.tdm import read_tdm
from tests.external import external

C = 299_792_458.0  # m/s, Orekit's Constants.SPEED_OF_LIGHT


def orekit(kind: str, name: str):
    return external("ccsds", "tdm", "orekit", kind, name)


def utc_ns(text: str) -> int:
    return parse_epoch(text)


def both(name: str):
    """The KVN and the XML file of one example (the parametrisation of Orekit's tests)."""
    return [orekit("kvn", f"{name}.txt"), orekit("xml", f"{name}.xml")]


def check_records(obs, keywords, epochs, values, rel=0.0):
    assert obs.keyword[: len(keywords)].tolist() == keywords
    np.testing.assert_array_equal(obs.epoch_utc_ns[: len(epochs)], [utc_ns(e) for e in epochs])
    if rel:
        np.testing.assert_allclose(obs.value[: len(values)], values, rtol=rel, atol=0)
    else:
        np.testing.assert_array_equal(obs.value[: len(values)], values)


@pytest.mark.parametrize("path", both("TDMExample4"), ids=["kvn", "xml"])
def test_example4_two_way_ranging_in_range_units(path):
    """Orekit validateTDMExample4 (blue book 2007 Figure D-4, cut to 20 records): RANGE in RU
    with RANGE_MODULUS 2.0e+26, kept as written; CORRECTION_RANGE 46.7741 RU."""
    tdm = read_tdm(path)
    assert tdm.version == "1.0"
    assert parse_epoch(tdm.header["CREATION_DATE"]) == utc_ns("2005-191T23:00:00")
    assert tdm.header["ORIGINATOR"] == "NASA/JPL"
    assert tdm.comments == ["TDM example created by yyyyy-nnnA Nav Team (NASA/JPL)"]
    (seg,) = tdm.segments
    m = seg.metadata
    assert seg.time_system == "UTC"
    assert seg.participants == {1: "DSS-24", 2: "yyyy-nnnA"}
    assert m["MODE"] == "SEQUENTIAL" and seg.path == (1, 2, 1)
    assert m["INTEGRATION_REF"] == "START" and m["RANGE_MODE"] == "COHERENT"
    assert seg.range_units == "RU" and seg.range_modulus == 2.0e26
    assert float(m["TRANSMIT_DELAY_1"]) == 7.7e-5 and float(m["TRANSMIT_DELAY_2"]) == 0.0
    assert float(m["RECEIVE_DELAY_1"]) == 7.7e-5 and float(m["RECEIVE_DELAY_2"]) == 0.0
    assert seg.corrections == {"CORRECTION_RANGE": 46.7741}
    assert seg.corrections_applied is True
    assert seg.comments == [
        "Range correction applied is range calibration to DSS-24.",
        "Estimated RTLT at begin of pass = 950 seconds",
        "Antenna Z-height correction 0.0545 km applied to uplink signal",
        "Antenna Z-height correction 0.0189 km applied to downlink signal",
        "This is a data comment",
    ]
    obs = seg.observations
    assert len(obs) == 20
    group = ["TRANSMIT_FREQ_1", "TRANSMIT_FREQ_RATE_1", "RANGE", "PR_N0"]
    epochs = [
        t
        for t in (
            "2005-191T00:31:51",
            "2005-191T00:34:48",
            "2005-191T00:37:45",
            "2005-191T00:40:42",
        )
        for _ in range(4)
    ]
    values = [
        7180064367.3536, 0.59299, 39242998.5151986, 28.52538,
        7180064472.3146, 0.59305, 61172265.3115234, 28.39347,
        7180064577.2756, 0.59299, 15998108.8168328, 28.16193,
        7180064682.2366, 0.59299, 37938284.4138008, 29.44597,
    ]  # fmt: skip
    check_records(obs, group * 4, epochs, values)
    # Orekit's loop stops at 16; the fifth group as the file writes it (Orekit's literal
    # 7180065327.56141 there is not checked by its loop: the file says …326.56141)
    assert obs.keyword[16:].tolist() == group
    assert obs.value[16:].tolist() == [7180065326.56141, 0.62085, 35478729.4012973, 30.48199]
    assert obs.epoch_utc_ns[17] == utc_ns("2005-191T00:49:33")
    assert obs.unit[:4].tolist() == ["Hz", "Hz/s", "RU", "dBHz"]


@pytest.mark.parametrize("path", both("TDMExample6"), ids=["kvn", "xml"])
def test_example6_four_way_range_km_and_azel(path):
    """Orekit validateTDMExample6 (Figure D-6): RANGE 80452.7542 km = 80452754.2 m (exactly
    the double of that literal), AZEL angles in rad, RANGE_MODULUS 1 km = 1000 m,
    CORRECTION_RANGE 2 km = 2000 m."""
    tdm = read_tdm(path)
    assert tdm.header["ORIGINATOR"] == "JAXA"
    assert tdm.comments == ["TDM example created by yyyyy-nnnA Nav Team (JAXA)"]
    (seg,) = tdm.segments
    assert seg.participants == {1: "NORTH", 2: "F07R07", 3: "E7"}
    assert seg.path == (1, 2, 3, 2, 1)
    assert parse_epoch(seg.metadata["START_TIME"]) == utc_ns("1998-06-10T00:57:37")
    assert parse_epoch(seg.metadata["STOP_TIME"]) == utc_ns("1998-06-10T00:57:44")
    assert float(seg.metadata["INTEGRATION_INTERVAL"]) == 1.0
    assert seg.metadata["INTEGRATION_REF"] == "MIDDLE"
    assert seg.metadata["RANGE_MODE"] == "CONSTANT"
    assert seg.metadata["ANGLE_TYPE"] == "AZEL"
    assert seg.range_units == "km" and seg.range_modulus == 1000.0
    assert seg.corrections == {"CORRECTION_RANGE": 2000.0} and seg.corrections_applied
    keywords = ["RANGE", "ANGLE_1", "ANGLE_2", "TRANSMIT_FREQ_1", "RECEIVE_FREQ"] * 4
    stamps = ["1998-06-10T00:57:37", "1998-06-10T00:57:38", "1998-06-10T00:57:39"]
    epochs = [t for t in [*stamps, "1998-06-10T00:57:44"] for _ in range(5)]
    a1, a2 = math.radians(256.64002393), math.radians(13.38100016)
    values = []
    for r in (80452754.2, 80452736.8, 80452719.7, 80452633.1):
        values += [r, a1, a2, 2106395199.07917, 2287487999.0]
    obs = seg.observations
    assert len(obs) == 20
    check_records(obs, keywords, epochs, values, rel=1e-12)  # Orekit's tolerance
    # and closer than Orekit asks: the ranges are the doubles of Orekit's literals
    assert obs.of("RANGE")[1].tolist() == [80452754.2, 80452736.8, 80452719.7, 80452633.1]
    assert obs.unit[:5].tolist() == ["m", "rad", "rad", "Hz", "Hz"]
    assert seg.comments == ["This is a meta-data comment", "This is a data comment"]


@pytest.mark.parametrize("path", both("TDMExample8"), ids=["kvn", "xml"])
def test_example8_angles_range_doppler_two_segments(path):
    """Orekit validateTDMExample8 (Figure D-8): XSYE then AZEL angles, DOPPLER_INTEGRATED
    km/s → m/s, and a RANGE in seconds (kept in s: value × c = Orekit's metres)."""
    tdm = read_tdm(path)
    assert tdm.header["ORIGINATOR"] == "GSOC"
    assert parse_epoch(tdm.header["CREATION_DATE"]) == utc_ns("2007-08-30T12:01:44.749")
    assert [c.replace("_", " ") for c in tdm.comments] == ["GEOSCX INP"]  # 4.3.8
    s1, s2 = tdm.segments
    assert s1.participants == {1: "HBSTK", 2: "SAT"} and s1.path == (1, 2, 1)
    assert s1.metadata["ANGLE_TYPE"] == "XSYE" and s1.metadata["DATA_QUALITY"] == "RAW"
    assert s1.metadata["INTEGRATION_REF"] == "END"
    e1 = ["2007-08-29T07:00:02.000", "2007-08-29T08:00:02.000", "2007-08-29T14:00:02.000"]
    values1 = [
        -1498.776048, math.radians(67.01312389), math.radians(18.28395556),
        -2201.305217, math.radians(67.01982278), math.radians(21.19609167),
        929.545817, math.radians(-89.35626083), math.radians(2.78791667),
    ]  # fmt: skip
    keywords1 = ["DOPPLER_INTEGRATED", "ANGLE_1", "ANGLE_2"] * 3
    check_records(s1.observations, keywords1, [t for t in e1 for _ in range(3)], values1, 1e-12)
    assert s1.observations.of("DOPPLER_INTEGRATED")[1].tolist() == [
        -1498.776048,
        -2201.305217,
        929.545817,
    ]
    assert s1.comments == ["This is a meta-data comment", "This is a data comment"]

    assert s2.participants == {1: "WHM1", 2: "SAT"}
    assert parse_epoch(s2.metadata["STOP_TIME"]) == utc_ns("2007-08-29T13:00:02.000")
    assert s2.range_units == "s"
    assert s2.range_modulus == 1.0e7  # s; Orekit: 1.0e7 × c m
    assert s2.range_modulus * C == 1.0e7 * C
    assert s2.corrections == {"CORRECTION_RANGE": 2.0} and s2.corrections_applied
    e2 = ["2007-08-29T06:00:02.000", "2007-08-29T07:00:02.000", "2007-08-29T13:00:02.000"]
    keywords2 = ["RANGE", "DOPPLER_INTEGRATED", "ANGLE_1", "ANGLE_2"] * 3
    orekit_values2 = [
        4.00165248953670e04 * C, -885.640091, math.radians(99.53204250), math.radians(1.26724167),
        3.57238793591890e04 * C, -1510.223139, math.radians(103.33061750), math.radians(4.77875278),
        3.48156855860090e04 * C, 1504.082291, math.radians(243.73365222), math.radians(8.78254167),
    ]  # fmt: skip
    obs2 = s2.observations
    si = np.where(obs2.keyword == "RANGE", obs2.value * C, obs2.value)
    assert obs2.keyword.tolist() == keywords2
    np.testing.assert_array_equal(obs2.epoch_utc_ns, [utc_ns(t) for t in e2 for _ in range(4)])
    np.testing.assert_allclose(si, orekit_values2, rtol=1e-12, atol=0)
    assert obs2.of("RANGE")[1].tolist() == [
        4.00165248953670e04,
        3.57238793591890e04,
        3.48156855860090e04,
    ]
    assert set(obs2.unit[obs2.keyword == "RANGE"]) == {"s"}


@pytest.mark.parametrize("path", both("TDMExampleAllKeywordsSequential"), ids=["kvn", "xml"])
def test_all_keywords(path):
    """Orekit validateTDMExampleAllKeywordsCommon: every 2.0 metadata and data keyword; the
    i-th record is the i-th DATA_TYPES entry at 10:53:00 + i s with value i in SI (so STEC
    42.0e-16 TECU = 42 electrons/m², PRESSURE 0.45 hPa = 45 Pa, RHUMIDITY 4600 % = 46,
    ANGLE_1 2062.648… deg = 36 rad)."""
    tdm = read_tdm(path)
    assert tdm.version == "2.0"
    assert tdm.header["MESSAGE_ID"].lower() == "04655f62-1ba0-4ca6-92e9-eb3411db3d44"
    assert tdm.header["ORIGINATOR"] == "CS GROUP"
    assert tdm.comments == [
        "TDM example created by CS GROUP",
        "Testing all TDM known meta-data and data keywords",
    ]
    (seg,) = tdm.segments
    m = seg.metadata
    data_types = [x.strip() for x in m["DATA_TYPES"].split(",")]
    assert len(data_types) == 47
    assert data_types[0] == "CARRIER_POWER" and data_types[-1] == "TEMPERATURE"
    assert m["TRACK_ID"] == "ID_TEST_269"
    assert seg.participants == {1: "DSS-25", 2: "yyyy-nnnA", 3: "P3", 4: "P4", 5: "P5"}
    assert m["MODE"] == "SEQUENTIAL" and seg.path == (2, 1)
    assert [m[f"EPHEMERIS_NAME_{n}"] for n in range(1, 6)] == [f"eph-{n}" for n in range(1, 6)]
    assert (m["TRANSMIT_BAND"], m["RECEIVE_BAND"]) == ("S", "L")
    assert int(m["TURNAROUND_NUMERATOR"]) == 240 and int(m["TURNAROUND_DENOMINATOR"]) == 221
    assert m["TIMETAG_REF"] == "TRANSMIT" and m["INTEGRATION_REF"] == "MIDDLE"
    assert float(m["INTEGRATION_INTERVAL"]) == 1.0
    assert float(m["FREQ_OFFSET"]) == 32021035200.0
    assert m["RANGE_MODE"] == "COHERENT"
    assert seg.range_modulus == 32768.0 and seg.range_units == "RU"
    assert m["ANGLE_TYPE"] == "RADEC" and m["REFERENCE_FRAME"] == "EME2000"
    assert m["INTERPOLATION"] == "HERMITE" and int(m["INTERPOLATION_DEGREE"]) == 5
    assert float(m["DOPPLER_COUNT_BIAS"]) == 120000.0
    assert float(m["DOPPLER_COUNT_SCALE"]) == 1000.0
    assert m["DOPPLER_COUNT_ROLLOVER"] == "NO"
    for n in range(1, 6):
        assert float(m[f"TRANSMIT_DELAY_{n}"]) == 0.000077
        assert float(m[f"RECEIVE_DELAY_{n}"]) == 0.000077
    assert m["DATA_QUALITY"] == "RAW"
    assert seg.corrections == {
        "CORRECTION_ANGLE_1": math.radians(1.0),
        "CORRECTION_ANGLE_2": math.radians(2.0),
        "CORRECTION_DOPPLER": 3000.0,
        "CORRECTION_MAG": 4.0,
        "CORRECTION_RANGE": 5.0,
        "CORRECTION_RCS": 6.0,
        "CORRECTION_RECEIVE": 7.0,
        "CORRECTION_TRANSMIT": 8.0,
        "CORRECTION_ABERRATION_YEARLY": math.radians(9.0),
        "CORRECTION_ABERRATION_DIURNAL": math.radians(10.0),
    }
    assert seg.corrections_applied is True
    assert seg.comments == ["All known meta-data keywords displayed", "Data Related Keywords"]
    obs = seg.observations
    assert obs.keyword.tolist() == data_types
    t0 = utc_ns("2017-06-14T10:53:00.000")
    np.testing.assert_array_equal(obs.epoch_utc_ns, t0 + np.arange(1, 48) * 10**9)
    np.testing.assert_allclose(obs.value, np.arange(1, 48), rtol=0, atol=1e-12)
    units = dict(zip(obs.keyword.tolist(), obs.unit.tolist(), strict=True))
    assert units["STEC"] == "1/m^2" and units["PRESSURE"] == "Pa" and units["RHUMIDITY"] == "1"
    assert units["DOPPLER_COUNT"] == "1" and units["RANGE"] == "RU" and units["RCS"] == "m^2"


def test_segments_in_different_time_systems():
    """Orekit testInconsistentTimeSystemsKeyValue: three segments, UTC / TCG / UTC, all
    read; the clock values are Orekit's validateTDMExample15 arrays (the same data)."""
    tdm = read_tdm(orekit("kvn", "TDM-inconsistent-time-systems.txt"))
    assert [s.time_system for s in tdm.segments] == ["UTC", "TCG", "UTC"]
    expected = [
        [9.56e-7, 6.944e-14, 9.62e-7, -2.083e-13, 9.44e-7, -2.778e-13, 9.20e-7],
        [-7.40e-7, -3.125e-13, -7.67e-7, -1.620e-13, -7.81e-7, -4.745e-13, -8.22e-7],
        [-1.782e-6, 1.736e-13, -1.767e-6, 1.157e-14, -1.766e-6, 8.102e-14, -1.759e-6],
    ]
    for seg, values in zip(tdm.segments, expected, strict=True):
        assert seg.observations.keyword.tolist() == ["CLOCK_BIAS", "CLOCK_DRIFT"] * 3 + [
            "CLOCK_BIAS"
        ]
        assert seg.observations.value.tolist() == values
        assert seg.observations.unit.tolist() == ["s", "s/s"] * 3 + ["s"]
    assert [s.participants[1] for s in tdm.segments] == ["DSS-10", "DSS-40", "DSS-60"]
    utc = tdm.segments[0].observations.epoch_utc_ns
    assert utc[0] == utc_ns("2005-142T12:00:00")
    # the TCG segment's timetags against astropy (an independent TCG → UTC): to the µs
    from astropy.time import Time
    from astropy.utils import iers

    iers.conf.auto_download = False  # TCG → UTC needs only ERFA's leap seconds
    tcg = tdm.segments[1].observations.epoch_utc_ns
    for text, got in zip(("2005-05-22T12:00:00", "2005-05-25T12:00:00"), tcg[[0, 6]], strict=True):
        ref = Time(text, scale="tcg", precision=9).utc.isot
        assert abs(got - utc_ns(ref)) <= 1_000, (ref, got)


ERRORS = [
    # (file, Orekit's line, Orekit's keyword) — Orekit's asserted parts
    ("kvn", "TDM-data-number-format-error.txt", 26, "RECEIVE_FREQ_1"),
    ("kvn", "TDM-data-wrong-keyword.txt", 26, "WRONG_KEYWORD"),
    ("kvn", "TDM-data-inconsistent-line.txt", 25, "RECEIVE_FREQ_1"),
    ("xml", "TDM-data-inconsistent-block.xml", 32, "TRANSMIT_FREQ_2"),
    # testIssue963 asserts a rejection without a line: PATH = "2, 1" (line 13) has a blank,
    # which Table 3-3 forbids ("separated by commas, with no inserted white space")
    ("kvn", "TDM-issue963.txt", 13, "PATH"),
]


@pytest.mark.parametrize(("kind", "name", "line", "keyword"), ERRORS, ids=[e[1] for e in ERRORS])
def test_malformed_files_rejected_at_orekits_line(kind, name, line, keyword):
    """Each of Orekit's malformed files: one line naming the file, the line Orekit's test
    asserts and the keyword; exit code 2."""
    path = orekit(kind, name)
    with pytest.raises(CcsdsError) as info:
        read_tdm(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}: {keyword}: "), message
    assert "\n" not in message
    assert info.value.exit_code == 2

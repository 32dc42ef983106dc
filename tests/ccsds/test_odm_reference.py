"""Every OEM and OPM of ``../shared/external/ccsds/odm`` read to the values their sources assert.

Authorities (file origins: ``shared/external/README.md``):

- Orekit's ``OemParserTest`` and ``OpmParserTest`` (CS-SI/Orekit,
  src/test/java/org/orekit/files/ccsds/ndm/odm/{oem,opm}/): the counts, states, covariance
  entries (SI), epochs, frames, comments and — for OEM-wrong-keyword.txt — the error line (19)
  that Orekit asserts for the same files in ``orekit/oem`` and ``orekit/opm``. Orekit states
  SI values, the files km-based ones: both are checked where Orekit asserts them.
- The 2023 blue book (CCSDS 502.0-B-3, Annex G) for its own examples in ``bluebook_v3``: G-2 is
  Orekit's OPMExample2 (GSOC's EUTELSAT W4) with 2021 dates, so Orekit's ``testParseOPM2``
  values apply; G-3/G-4 carry OPMExample3/6's covariance; G-12 (KVN) and G-14 (XML) are the same
  accelerations example.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime

import numpy as np
import pytest

from ops_replay.ccsds import odm
from ops_replay.ccsds.common import CcsdsError
from tests.external import external

MARS_GS = "MARS GLOBAL SURVEYOR"


def utc_ns(*args: float) -> int:
    """Calendar UTC → ns (seconds may carry a fraction, given to the µs or as ns below)."""
    y, mo, d, h, mi, s = args
    whole = math.floor(s)
    ns = round((s - whole) * 1e9)
    dt = datetime(y, mo, d, h, mi, whole, tzinfo=UTC) - datetime(1970, 1, 1, tzinfo=UTC)
    return (dt.days * 86400 + dt.seconds) * 1_000_000_000 + ns


def orekit(kind: str, name: str):
    path = external("ccsds", "odm", "orekit", kind, name)
    return odm.read_oem(path) if kind == "oem" else odm.read_opm(path)


def bluebook(name: str):
    path = external("ccsds", "odm", "bluebook_v3", name)
    return odm.read_oem(path) if name.startswith("oem") else odm.read_opm(path)


# Orekit testParseOEM1: the covariance of segment 3, column by column (km-based; × 1e6 in SI).
OEM1_COV_KM = (
    np.array(
        """
    3.3313494e-04 4.6189273e-04 -3.0700078e-04 -3.3493650e-07 -2.2118325e-07 -3.0413460e-07
    4.6189273e-04 6.7824216e-04 -4.2212341e-04 -4.6860842e-07 -2.8641868e-07 -4.9894969e-07
    -3.0700078e-04 -4.2212341e-04 3.2319319e-04 2.4849495e-07 1.7980986e-07 3.5403109e-07
    -3.3493650e-07 -4.6860842e-07 2.4849495e-07 4.29602280e-10 2.6088992e-10 1.86926319e-10
    -2.2118325e-07 -2.8641868e-07 1.7980986e-07 2.6088992e-10 1.7675147e-10 1.0088625e-10
    -3.0413460e-07 -4.9894969e-07 3.5403109e-07 1.8692631e-10 1.0088625e-10 6.2244443e-10
    """.split(),
        dtype=float,
    )
    .reshape(6, 6)
    .T
)

# Orekit testParseOPM3KVN / validate6: OPMExample3's covariance in m², m²/s, m²/s² (columns).
OPM3_COV_SI = np.array(
    [
        [333.1349476038534, 461.8927349220216, -307.0007847730449, -0.3349365033922630,
         -0.2211832501084875, -0.3041346050686871],
        [461.8927349220216, 678.2421679971363, -422.1234189514228, -0.4686084221046758,
         -0.2864186892102733, -0.4989496988610662],
        [-307.0007847730449, -422.1234189514228, 323.1931992380369, 0.2484949578400095,
         0.1798098699846038, 0.3540310904497689],
        [-0.3349365033922630, -0.4686084221046758, 0.2484949578400095, 0.0004296022805587290,
         0.0002608899201686016, 0.0001869263192954590],
        [-0.2211832501084875, -0.2864186892102733, 0.1798098699846038, 0.0002608899201686016,
         0.0001767514756338532, 0.0001008862586240695],
        [-0.3041346050686871, -0.4989496988610662, 0.3540310904497689, 0.0001869263192954590,
         0.0001008862586240695, 0.0006224444338635500],
    ]
).T  # fmt: skip

# Orekit validateOPM3XML and testParseOEM3XML: the XML examples' made-up covariance (SI), columns.
XML_COV_SI = np.array(
    [
        [316000.0, 722000.0, 202000.0, 912000.0, 562000.0, 245000.0],
        [722000.0, 518000.0, 715000.0, 306000.0, 899000.0, 965000.0],
        [202000.0, 715000.0, 2000.0, 276000.0, 22000.0, 950000.0],
        [912000.0, 306000.0, 276000.0, 797000.0, 79000.0, 435000.0],
        [562000.0, 899000.0, 22000.0, 79000.0, 415000.0, 621000.0],
        [245000.0, 965000.0, 950000.0, 435000.0, 621000.0, 991000.0],
    ]
).T

# Orekit testIssue788: the Earth's GM of Orekit's default data (DE-405), m³/s², with which
# testParseOPM3KVN/XML assert the osculating a and e of OPMExample3's state.
OREKIT_EARTH_GM = 3.986004328969392e14


# ------------------------------------------------------------------------------------ OEM


def test_oem_example1() -> None:
    """Orekit ``testParseOEM1``."""
    oem = orekit("oem", "OEMExample1.txt")
    assert (oem.encoding, oem.version) == ("KVN", "3.0")
    assert oem.header["CLASSIFICATION"] == "public, test-data"
    assert len(oem.segments) == 3
    s0 = oem.segments[0]
    assert (s0.time_system, s0.object_name, s0.object_id) == ("UTC", MARS_GS, "1996-062A")
    assert (s0.center_name, s0.ref_frame) == ("MARS BARYCENTER", "J2000")
    assert s0.start_utc_ns == utc_ns(1996, 12, 18, 12, 0, 0.331)
    assert s0.stop_utc_ns == utc_ns(1996, 12, 28, 21, 28, 0.331)
    assert s0.useable_start_utc_ns == utc_ns(1996, 12, 18, 12, 10, 0.331)
    assert s0.useable_stop_utc_ns == utc_ns(1996, 12, 28, 21, 23, 0.331)
    assert (s0.interpolation, s0.interpolation_degree) == ("HERMITE", 7)
    assert s0.data_comments == [
        "This file was produced by M.R. Somebody, MSOO NAV/JPL, 1996NOV 04. It is",
        "to be used for DSN scheduling purposes only.",
    ]
    np.testing.assert_allclose(s0.r_m[0], [2789.619e3, -280.045e3, -1746.755e3], rtol=0, atol=1e-10)
    np.testing.assert_allclose(s0.v_m_s[0], [4.73372e3, -2.49586e3, -1.04195e3], rtol=0, atol=1e-10)
    assert s0.epoch_utc_ns[0] == utc_ns(1996, 12, 18, 12, 0, 0.331)
    assert oem.segments[1].a_m_s2 is None  # Orekit: acceleration Vector3D.ZERO (none given)
    s2 = oem.segments[2]
    assert s2.comments == ["comment"]
    np.testing.assert_allclose(s2.covariances[0].matrix, OEM1_COV_KM * 1e6, rtol=0, atol=1e-10)
    assert s2.covariances[0].epoch_utc_ns == utc_ns(1996, 12, 28, 21, 29, 7.267)
    assert s2.covariances[0].ref_frame == "RTN"  # Orekit: QSW_INERTIAL, an orbit-relative frame
    assert s2.covariances[1].ref_frame == "EME2000"
    # the segment ends with a repeated line (a repeated epoch, accepted as Orekit does)
    assert len(s2.epoch_utc_ns) == 5 and s2.epoch_utc_ns[3] == s2.epoch_utc_ns[4]


def test_oem_example3_kvn() -> None:
    """Orekit ``testParseOEM3KVN``."""
    oem = orekit("oem", "OEMExample3.txt")
    assert oem.comments[0] == "Copy of OEMExample.txt with changes so that interpolation will work."
    assert oem.header["CREATION_DATE"] == "1996-11-04T17:22:31"
    assert (oem.header["ORIGINATOR"], oem.header["MESSAGE_ID"]) == ("NASA/JPL", "OEM 201113719185")
    s0 = oem.segments[0]
    assert (s0.time_system, s0.object_name, s0.object_id) == ("UTC", MARS_GS, "1996-062A")
    assert s0.start_utc_ns == utc_ns(1996, 12, 18, 12, 0, 0.331)
    assert (s0.ref_frame, s0.center_name) == ("EME2000", "MARS BARYCENTER")
    assert (s0.interpolation, s0.interpolation_degree) == ("HERMITE", 2)
    assert s0.a_m_s2 is None  # Orekit: USE_PV
    assert len(oem.segments) == 3
    s2 = oem.segments[2]
    assert len(s2.epoch_utc_ns) == 3
    expected = [
        ((1996, 12, 28, 21, 29, 7.267), [-2432166.0, -63042.0, 1742754.0],
         [7337.02, -3495.867, -1041.945]),
        ((1996, 12, 28, 21, 59, 2.267), [-2445234.0, -878141.0, 1873073.0],
         [1860.43, -3421.256, -996.366]),
        ((1996, 12, 28, 22, 0, 2.267), [-2458079.0, -683858.0, 2007684.0],
         [6367.86, -3339.563, -946.654]),
    ]  # fmt: skip
    for k, (when, r, v) in enumerate(expected):
        assert s2.epoch_utc_ns[k] == utc_ns(*when)
        np.testing.assert_allclose(s2.r_m[k], r, rtol=0, atol=1e-10)
        np.testing.assert_allclose(s2.v_m_s[k], v, rtol=0, atol=1e-10)
    assert len(s2.covariances) == 2
    c20, c21 = s2.covariances
    assert c20.epoch_utc_ns == utc_ns(1996, 12, 28, 21, 29, 7.267) and c20.ref_frame == "RTN"
    lower = {
        (0, 0): 333.13494, (1, 0): 461.89273, (1, 1): 678.24216, (2, 0): -307.00078,
        (2, 1): -422.12341, (2, 2): 323.19319,
    }  # fmt: skip
    for (i, j), x in lower.items():
        assert c20.matrix[i, j] == pytest.approx(x, abs=1e-5)
    lower_v = {
        (3, 0): -0.33493650, (3, 1): -0.46860842, (3, 2): 0.24849495, (4, 0): -0.22118325,
        (4, 1): -0.28641868, (4, 2): 0.17980986, (5, 0): -0.30413460, (5, 1): -0.49894969,
        (5, 2): 0.35403109,
    }  # fmt: skip
    for (i, j), x in lower_v.items():
        assert c20.matrix[i, j] == pytest.approx(x, abs=1e-8)
    vv = {
        (3, 3): 0.00042960228, (4, 3): 0.00026088992, (4, 4): 0.00017675147,
        (5, 3): 0.00018692631, (5, 4): 0.00010088625, (5, 5): 0.00062244443,
    }  # fmt: skip
    for (i, j), x in vv.items():
        assert c20.matrix[i, j] == pytest.approx(x, abs=1e-11)
    np.testing.assert_array_equal(c20.matrix, c20.matrix.T)
    assert c21.epoch_utc_ns == utc_ns(1996, 12, 29, 21, 0, 0) and c21.ref_frame == "EME2000"
    assert c21.matrix[0, 0] == pytest.approx(344.24505, abs=1e-5)
    assert c21.matrix[1, 0] == pytest.approx(450.78162, abs=1e-5)
    assert c21.matrix[1, 1] == pytest.approx(689.35327, abs=1e-5)
    np.testing.assert_array_equal(c21.matrix, c21.matrix.T)
    # the second segment's first line has accelerations, its others do not (NaN there)
    a = oem.segments[1].a_m_s2
    assert a is not None and np.array_equal(a[0], [0.0, 0.0, 0.0]) and np.isnan(a[1:]).all()


def test_oem_example3_xml() -> None:
    """Orekit ``testParseOEM3XML``."""
    oem = orekit("oem", "OEMExample3.xml")
    assert oem.encoding == "XML" and oem.header["MESSAGE_ID"] == "OEM 201113719185"
    assert oem.comments == ["OEM WITH OPTIONAL ACCELERATIONS"]
    assert len(oem.segments) == 1
    s = oem.segments[0]
    assert (s.time_system, s.object_name, s.object_id) == ("UTC", MARS_GS, "2000-028A")
    assert s.start_utc_ns == utc_ns(1996, 12, 18, 12, 0, 0.331)
    assert (s.ref_frame, s.center_name) == ("J2000", "MARS BARYCENTER")
    assert (s.interpolation, s.interpolation_degree) == ("HERMITE", 7)
    assert s.data_comments == [
        "Produced by M.R. Sombedody, MSOO NAV/JPL, 1996 OCT 11.  It is",
        "to be used for DSN scheduling purposes only.",
    ]
    assert len(s.epoch_utc_ns) == 4
    expected = [
        ((1996, 12, 18, 12, 0, 0.331), [2789600.0, -280000.0, -1746800.0],
         [4730.0, -2500.0, -1040.0], [8.0, 1.0, -159.0]),
        ((1996, 12, 18, 12, 1, 0.331), [2783400.0, -308100.0, -1877100.0],
         [5190.0, -2420.0, -2000.0], [8.0, 1.0, 1.0]),
        ((1996, 12, 18, 12, 2, 0.331), [2776000.0, -336900.0, -2008700.0],
         [5640.0, -2340.0, -1950.0], [8.0, 1.0, 159.0]),
        ((1996, 12, 28, 21, 28, 0.331), [-3881000.0, 564000.0, -682800.0],
         [-3290.0, -3670.0, 1640.0], [-3.0, 0.0, 0.0]),
    ]  # fmt: skip
    for k, (when, r, v, a) in enumerate(expected):
        assert s.epoch_utc_ns[k] == utc_ns(*when)
        np.testing.assert_allclose(s.r_m[k], r, rtol=0, atol=1e-10)
        np.testing.assert_allclose(s.v_m_s[k], v, rtol=0, atol=1e-10)
        np.testing.assert_allclose(s.a_m_s2[k], a, rtol=0, atol=1e-10)
    assert len(s.covariances) == 1
    c = s.covariances[0]
    assert c.epoch_utc_ns == utc_ns(1996, 12, 28, 22, 28, 0.331) and c.ref_frame == "ITRF1997"
    np.testing.assert_allclose(c.matrix, XML_COV_SI, rtol=0, atol=1e-10)


def test_oem_iss_empty_comments() -> None:
    """Orekit ``testEmptyComments`` (a real NASA/JSC ephemeris, resampled)."""
    oem = orekit("oem", "ISS.resampled.truncated.txt")
    s = oem.segments[0]
    assert s.object_id == "1998-067-A" and s.center_name == "Earth"
    assert len(s.data_comments) == 23
    assert s.data_comments[13] == "" and s.data_comments[20] == ""
    assert len(s.epoch_utc_ns) == 25
    assert oem.version == "2.0" and s.ref_frame == "EME2000"


def test_oem_example5_gcrf() -> None:
    """OEMExample5 (ISS from a TLE, GCRF, version 2.0, 12-digit fractions of a second):
    49 states (as brahe's and ephemerista's tests of this file count), the first and last
    states as printed."""
    oem = orekit("oem", "OEMExample5.txt")
    s = oem.segments[0]
    assert (oem.version, s.ref_frame) == ("2.0", "GCRF")
    assert (s.object_name, s.object_id) == ("ISS", "1998-067A")
    assert len(s.epoch_utc_ns) == 49
    assert s.epoch_utc_ns[0] == utc_ns(2017, 4, 11, 22, 31, 43) + 121_856_000
    r0 = [2906275.2178573, 4076358.0691129, 4561363.6609099]
    np.testing.assert_allclose(s.r_m[0], r0, rtol=1e-15)
    v_last = [7522.2575948, -574.7199952, -1287.0157271]
    np.testing.assert_allclose(s.v_m_s[-1], v_last, rtol=1e-15)
    assert np.all(np.diff(s.epoch_utc_ns) == 1800 * 10**9)
    assert (s.interpolation, s.interpolation_degree) == ("HERMITE", 1)


def test_oem_wrong_keyword_rejected_at_line_19() -> None:
    """Orekit ``testWrongKeyword``: CCSDS_UNEXPECTED_KEYWORD at line 19, WRONG_KEYWORD."""
    path = external("ccsds", "odm", "orekit", "oem", "OEM-wrong-keyword.txt")
    with pytest.raises(CcsdsError) as err:
        odm.read_oem(path)
    message = str(err.value)
    assert message.startswith(f"{path}:19: WRONG_KEYWORD: unexpected keyword in OEM metadata")
    assert "\n" not in message and err.value.exit_code == 2


# ------------------------------------------------------------------------------------ OPM


def test_opm_example1() -> None:
    """Orekit ``testParseOPM1KVN``."""
    opm = orekit("opm", "OPMExample1.txt")
    assert opm.version == "3.0" and opm.header["CREATION_DATE"] == "1998-11-06T09:23:57"
    assert opm.header["ORIGINATOR"] == "JAXA"
    assert (opm.object_name, opm.object_id, opm.center_name) == ("GODZILLA 5", "1998-999A", "EARTH")
    assert (opm.ref_frame, opm.time_system) == ("ITRF2000", "UTC")
    assert opm.covariance is None
    assert opm.epoch_utc_ns == utc_ns(1998, 12, 18, 14, 28, 15.1172)
    np.testing.assert_allclose(opm.r_m, [6503514.000, 1239647.000, -717490.000], rtol=0, atol=1e-12)
    np.testing.assert_allclose(opm.v_m_s, [-873.160, 8740.420, -4191.076], rtol=0, atol=1e-12)
    assert opm.spacecraft == {
        "MASS": 3000.0, "SOLAR_RAD_AREA": 18.77, "SOLAR_RAD_COEFF": 1.0, "DRAG_AREA": 18.77,
        "DRAG_COEFF": 2.5,
    }  # fmt: skip


def _check_opm3_orbit(opm) -> None:
    from ops_replay.core.kepler import elements_from_state

    assert opm.header["MESSAGE_ID"] == "OPM 201113719185"
    assert opm.ref_frame == "TOD"
    assert opm.ref_frame_epoch_utc_ns == utc_ns(1998, 12, 18, 14, 28, 15.1172)
    assert opm.metadata_comments == ["GEOCENTRIC, CARTESIAN, EARTH FIXED"]
    el = elements_from_state(opm.r_m, opm.v_m_s, OREKIT_EARTH_GM)
    assert el.a_m == pytest.approx(15951238.3495, abs=0.001)
    assert el.e == pytest.approx(0.5914452565, abs=1e-10)


def test_opm_example3_kvn() -> None:
    """Orekit ``testParseOPM3KVN``: covariance in the state's frame (no COV_REF_FRAME)."""
    opm = orekit("opm", "OPMExample3.txt")
    _check_opm3_orbit(opm)
    assert opm.cov_ref_frame is None
    np.testing.assert_allclose(opm.covariance, OPM3_COV_SI, rtol=0, atol=1e-15)


def test_opm_example3_xml() -> None:
    """Orekit ``testParseOPM3XML`` (validateOPM3XML)."""
    opm = orekit("opm", "OPMExample3.xml")
    assert opm.encoding == "XML"
    _check_opm3_orbit(opm)
    assert opm.cov_ref_frame == "ITRF1997"
    np.testing.assert_allclose(opm.covariance, XML_COV_SI, rtol=0, atol=1e-15)


def test_bluebook_opm_g2_maneuvers() -> None:
    """Annex G-2, Orekit ``testParseOPM2`` values (its OPMExample2 is G-2 with 2000/2006
    dates): Keplerian elements, spacecraft, two maneuvers with their comments."""
    opm = bluebook("opm_g2.kvn")
    assert opm.comments == [
        "Generated by GSOC, R. Kiehling",
        "Current intermediate orbit IO2 and maneuver planning data",
    ]
    assert (opm.object_name, opm.object_id, opm.ref_frame) == ("EUTELSAT W4", "2021-028A", "TOD")
    assert opm.metadata_comments == [] and opm.data_comments["stateVector"] == ["State Vector"]
    assert opm.epoch_utc_ns == utc_ns(2021, 6, 3, 0, 0, 0)
    np.testing.assert_allclose(opm.r_m, [6655994.2, -40218575.1, -82917.7], rtol=0, atol=1e-12)
    np.testing.assert_allclose(opm.v_m_s, [3115.48208, 470.42605, -1.01495], rtol=0, atol=1e-12)
    k = opm.keplerian
    assert opm.data_comments["keplerianElements"] == ["Keplerian elements"]
    assert k["SEMI_MAJOR_AXIS"] == pytest.approx(41399512.3, abs=1e-6)
    assert k["ECCENTRICITY"] == pytest.approx(0.020842611, abs=1e-10)
    assert k["INCLINATION"] == pytest.approx(math.radians(0.117746), abs=1e-10)
    assert k["RA_OF_ASC_NODE"] == pytest.approx(math.radians(17.604721), abs=1e-10)
    assert k["ARG_OF_PERICENTER"] == pytest.approx(math.radians(218.242943), abs=1e-10)
    assert k["TRUE_ANOMALY"] == pytest.approx(math.radians(41.922339), abs=1e-10)
    assert k["GM"] == pytest.approx(398600.4415e9, abs=1e-10)
    assert opm.data_comments["spacecraftParameters"] == ["Spacecraft parameters"]
    assert opm.spacecraft == pytest.approx(
        {"MASS": 1913.0, "SOLAR_RAD_AREA": 10.0, "SOLAR_RAD_COEFF": 1.3, "DRAG_AREA": 10.0,
         "DRAG_COEFF": 2.3}, abs=1e-10
    )  # fmt: skip
    assert opm.covariance is None and len(opm.maneuvers) == 2
    m0, m1 = opm.maneuvers
    assert m0["comments"] == [
        "2 planned maneuvers",
        "First maneuver: AMF-3",
        "Non-impulsive, thrust direction fixed in inertial frame",
    ]
    assert m0["epoch_utc_ns"] == utc_ns(2021, 6, 3, 9, 0, 34.1)
    assert m0["duration_s"] == pytest.approx(132.6, abs=1e-10)
    assert m0["delta_mass_kg"] == pytest.approx(-18.418, abs=1e-10)
    assert m0["ref_frame"] == "EME2000"
    assert np.linalg.norm(m0["dv_m_s"] - [-23.25700, 16.83160, -8.93444]) < 1e-10
    assert m1["comments"] == [
        "Second maneuver: first station acquisition maneuver",
        "impulsive, thrust direction fixed in RTN frame",
    ]
    assert m1["epoch_utc_ns"] == utc_ns(2021, 6, 5, 18, 59, 21)
    assert (m1["duration_s"], m1["ref_frame"]) == (0.0, "RTN")
    assert m1["delta_mass_kg"] == pytest.approx(-1.469, abs=1e-10)
    assert np.linalg.norm(m1["dv_m_s"] - [1.015, -1.873, 0.0]) < 1e-10
    assert opm.user_defined == {}


def test_bluebook_opm_g3_g4_covariance_and_user_defined() -> None:
    """G-3 (ITRF1997) and G-4 (TOD, units in brackets, covariance in RTN, a user-defined
    parameter — Orekit's validate6 asserts ``{EARTH_MODEL: WGS-84}`` for its OPMExample6) carry
    OPMExample3's covariance."""
    g3, g4 = bluebook("opm_g3.kvn"), bluebook("opm_g4.kvn")
    np.testing.assert_allclose(g3.covariance, OPM3_COV_SI, rtol=0, atol=1e-15)
    np.testing.assert_allclose(g4.covariance, OPM3_COV_SI, rtol=0, atol=1e-15)
    assert (g3.ref_frame, g3.cov_ref_frame) == ("ITRF1997", None)
    assert (g4.ref_frame, g4.cov_ref_frame) == ("TOD", "RTN")
    assert g4.user_defined == {"EARTH_MODEL": "WGS-84"}
    assert g4.keplerian["GM"] == pytest.approx(398600.4415e9, rel=1e-15)


def test_bluebook_oem_g11_g13() -> None:
    """G-11 (two segments, no covariance) and G-13 (one segment, two covariances: the numbers
    of Orekit's OEMExample1)."""
    g11, g13 = bluebook("oem_g11.kvn"), bluebook("oem_g13.kvn")
    assert [len(s.epoch_utc_ns) for s in g11.segments] == [4, 4]
    assert all(not s.covariances for s in g11.segments)
    tcm3 = "This block begins after trajectory correction maneuver TCM-3."
    assert g11.segments[1].data_comments == [tcm3]
    (s,) = g13.segments
    assert [c.ref_frame for c in s.covariances] == ["EME2000", "EME2000"]
    np.testing.assert_allclose(s.covariances[0].matrix, OEM1_COV_KM * 1e6, rtol=0, atol=1e-10)
    assert s.covariances[1].epoch_utc_ns == utc_ns(2019, 12, 29, 21, 0, 0)


def test_kvn_and_xml_of_the_same_example_read_the_same() -> None:
    """G-12 (KVN) and G-14 (XML) are one example — the same states and accelerations, header
    comment and metadata but the OBJECT_ID (1996-028A / 2021-028A) — and G-3 (KVN) / G-5 (XML)
    the same OPM state, metadata comment and spacecraft (their covariances differ in the blue
    book itself)."""
    kvn, xml = bluebook("oem_g12.kvn"), bluebook("oem_g14.xml")
    assert (kvn.encoding, xml.encoding) == ("KVN", "XML")
    assert kvn.comments == xml.comments == ["OEM WITH OPTIONAL ACCELERATIONS"]
    (a,), (b,) = kvn.segments, xml.segments
    for key in ("epoch_utc_ns", "r_m", "v_m_s", "a_m_s2"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    for key in ("object_name", "center_name", "ref_frame", "time_system", "start_utc_ns",
                "stop_utc_ns", "useable_start_utc_ns", "useable_stop_utc_ns", "interpolation",
                "interpolation_degree"):  # fmt: skip
        assert getattr(a, key) == getattr(b, key), key
    opm_k, opm_x = bluebook("opm_g3.kvn"), bluebook("opm_g5.xml")
    for key in ("object_name", "object_id", "center_name", "ref_frame", "time_system",
                "epoch_utc_ns", "spacecraft", "metadata_comments"):  # fmt: skip
        assert getattr(opm_k, key) == getattr(opm_x, key), key
    np.testing.assert_array_equal(opm_k.r_m, opm_x.r_m)
    np.testing.assert_array_equal(opm_k.v_m_s, opm_x.v_m_s)
    assert opm_k.header["MESSAGE_ID"] == opm_x.header["MESSAGE_ID"]

"""The TDM reader against the 2020 blue book's Annex E examples, to the printed digits.

Files: ``shared/external/ccsds/tdm/bluebook_v2/`` = JochimMaene/ccsds-ndm ``data/kvn``,
``data/xml`` (commit 1bf9842a, MPL-2.0): transcriptions of CCSDS 503.0-B-2 Annex E figures
E-4, E-6, E-8, E-9, E-12, E-19, E-20 (KVN) and E-21, E-23 (XML). The expected numbers are the
figures' own (each literal below is the value printed in the figure, converted to SI where the
unit is not: km × 1000 as an exact decimal shift, deg → rad), and the units and defaults are
those of 503.0-B-2 Tables 3-3 and 3-5.
"""

from __future__ import annotations

import math

import numpy as np

from ops_replay.ccsds.common import parse_epoch
from ops_replay.ccsds.tdm import read_tdm
from tests.external import external


def bluebook(name: str):
    return read_tdm(external("ccsds", "tdm", "bluebook_v2", name))


def test_e4_two_way_range_units_with_modulus():
    """Figure E-4: two-way (PATH 1,2,1) range in RU, RANGE_MODULUS 2.0e+26, kept as written."""
    (seg,) = bluebook("tdm_e4.kvn").segments
    obs = seg.observations
    assert len(obs) == 43
    assert seg.path == (1, 2, 1) and seg.range_units == "RU" and seg.range_modulus == 2.0e26
    t, r = obs.of("RANGE")
    assert len(r) == 11 and set(obs.unit[obs.keyword == "RANGE"]) == {"RU"}
    assert r[0] == 39242998.5151986 and r[-1] == 57458219.0681689
    assert t[-1] == parse_epoch("2005-191T01:01:21")
    assert obs.of("TRANSMIT_FREQ_RATE_1")[1].tolist()[-1] == 0.62085  # none at 01:01:21
    assert seg.corrections == {"CORRECTION_RANGE": 46.7741} and seg.corrections_applied
    assert "START_TIME" not in seg.metadata  # optional, and no default is inserted


def test_e6_range_km_modulus_zero():
    """Figure E-6: RANGE in km (80452.7542 km = 80452754.2 m), RANGE_MODULUS 0 (not
    ambiguous), AZEL angles, a receive frequency every second."""
    (seg,) = bluebook("tdm_e6.kvn").segments
    obs = seg.observations
    assert len(obs) == 40
    assert seg.range_units == "km" and seg.range_modulus == 0.0
    ranges = obs.of("RANGE")[1]
    assert ranges.tolist() == [
        80452754.2, 80452736.8, 80452719.7, 80452702.5,
        80452685.4, 80452668.0, 80452650.3, 80452633.1,
    ]  # fmt: skip
    assert set(obs.of("ANGLE_1")[1]) == {math.radians(256.64002393)}
    assert set(obs.of("RECEIVE_FREQ")[1]) == {2287487999.0}
    assert np.all(np.diff(obs.of("RANGE")[0]) == 1_000_000_000)


def test_e8_two_segments_default_range_units():
    """Figure E-8: XSYE angles in one segment, AZEL with range in another; the second has no
    RANGE_UNITS, so the default km applies (4.00165248953670E+04 km = 40016524.895367 m) and
    RANGE_MODULUS 1.000000E+07 km = 1e10 m."""
    s1, s2 = bluebook("tdm_e8.kvn").segments
    assert s1.metadata["ANGLE_TYPE"] == "XSYE" and s2.metadata["ANGLE_TYPE"] == "AZEL"
    assert len(s1.observations) == 15 and len(s2.observations) == 16
    assert s1.observations.of("DOPPLER_INTEGRATED")[1].tolist() == [
        -1498.776048,
        -2201.305217,
        2248.620597,
        1547.592295,
        929.545817,
    ]
    assert s2.range_units is None and "RANGE_UNITS" not in s2.metadata
    assert s2.range_modulus == 1.0e10
    assert s2.observations.of("RANGE")[1].tolist() == [
        40016524.895367,
        35723879.359189,
        29027019.704721,
        28143900.633498,
    ]
    assert set(s2.observations.unit[s2.observations.keyword == "RANGE"]) == {"m"}
    assert s2.observations.of("ANGLE_1")[1][-1] == math.radians(240.89006194)


def test_e9_range_timetagged_at_transmit():
    """Figure E-9: TIMETAG_REF = TRANSMIT, PATH 2,1,2, 41 ranges in km every 2 s, timetags
    with six fraction digits."""
    (seg,) = bluebook("tdm_e9.kvn").segments
    assert seg.metadata["TIMETAG_REF"] == "TRANSMIT" and seg.path == (2, 1, 2)
    t, r = seg.observations.of("RANGE")
    assert len(r) == 41 and r[0] == 3198036.79519614 and r[-1] == 3270464.40460551
    assert t[0] == parse_epoch("2005-09-17T00:41:38") and np.all(np.diff(t) == 2 * 10**9)
    assert seg.range_modulus == 1.0e10 and seg.corrections == {"CORRECTION_RANGE": 0.0}


def test_e12_xsye_angles_with_corrections_not_applied():
    """Figure E-12: X-Y (XSYE) angles; CORRECTION_ANGLE_1/2 in deg → rad, not applied."""
    (seg,) = bluebook("tdm_e12.kvn").segments
    assert seg.path == (2, 1)
    assert seg.corrections == {
        "CORRECTION_ANGLE_1": math.radians(-0.09),
        "CORRECTION_ANGLE_2": math.radians(0.18),
    }
    assert seg.corrections_applied is False
    a1 = seg.observations.of("ANGLE_1")[1]
    assert len(a1) == 7 and a1[0] == math.radians(-23.62012)
    assert seg.observations.of("ANGLE_2")[1][-1] == math.radians(-71.93750)


def test_e19_sequential_range_in_range_units():
    """Figure E-19: DSN sequential range in RU, modulus 262144 RU, correction 4999.392714 RU,
    turnaround 880/749, validated data."""
    (seg,) = bluebook("tdm_e19.kvn").segments
    assert seg.range_units == "RU" and seg.range_modulus == 262144.0
    assert seg.corrections == {"CORRECTION_RANGE": 4999.392714}
    assert (seg.metadata["TURNAROUND_NUMERATOR"], seg.metadata["TURNAROUND_DENOMINATOR"]) == (
        "880",
        "749",
    )
    r = seg.observations.of("RANGE")[1]
    assert len(r) == 8 and r[3] == 113059.469322535 and r.max() < seg.range_modulus
    assert seg.observations.of("PR_N0")[1][0] == 30.2351


def test_e20_receive_frequency_with_offset_kept_as_written():
    """Figure E-20: RECEIVE_FREQ_1 as Doppler after FREQ_OFFSET 8427221784.667 Hz; the offset
    stays in the metadata (not added: values as written), INTEGRATION_INTERVAL 60 s."""
    (seg,) = bluebook("tdm_e20.kvn").segments
    assert float(seg.metadata["FREQ_OFFSET"]) == 8427221784.667
    assert float(seg.metadata["INTEGRATION_INTERVAL"]) == 60.0
    f = seg.observations.of("RECEIVE_FREQ_1")[1]
    assert len(f) == 16 and f[0] == 60255.16982 and f[-1] == 60527.50426


def test_e21_xml_transmit_frequencies():
    """Figure E-21 (XML): DATA_TYPES with blanks after the commas, day-of-year timetags, a
    participant name kept exactly as written (curly quotes included)."""
    tdm = read_tdm(external("ccsds", "tdm", "bluebook_v2", "tdm_e21.xml"))
    assert tdm.encoding == "XML" and tdm.version == "2.0"
    (seg,) = tdm.segments
    assert seg.participants[1] == "‘DSS-25’" and seg.path == (1, 2)
    obs = seg.observations
    assert obs.keyword.tolist() == ["TRANSMIT_FREQ_1", "TRANSMIT_FREQ_RATE_1"] * 4
    assert set(obs.of("TRANSMIT_FREQ_1")[1]) == {7167941264.0}
    assert obs.epoch_utc_ns[-1] == parse_epoch("2007-069T15:34:36.000")
    assert obs.line[:2].tolist() == [25, 29]  # the measurement elements' lines


def test_e23_xml_doppler_counts():
    """Figure E-23 (XML): TDRS four-way Doppler counts, PATH 1,2,3,4,5, count bias 2.4E8."""
    (seg,) = read_tdm(external("ccsds", "tdm", "bluebook_v2", "tdm_e23.xml")).segments
    assert seg.path == (1, 2, 3, 4, 5) and len(seg.participants) == 5
    assert float(seg.metadata["DOPPLER_COUNT_BIAS"]) == 2.4e8
    assert seg.observations.of("DOPPLER_COUNT")[1].tolist() == [0.0] * 6
    assert seg.observations.unit.tolist() == ["1"] * 6

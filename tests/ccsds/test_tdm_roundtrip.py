"""KVN and XML of the same example give identical observations; write → read gives back
what was read, for every valid example in shared/external and for random segments.

Files: Orekit's ``src/test/resources/ccsds/tdm/{kvn,xml}/`` (CS-SI/Orekit fe4aee84) and the
2020 blue book's Annex E transcriptions (JochimMaene/ccsds-ndm 1bf9842a), under
``shared/external/ccsds/tdm/``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ops_replay.ccsds.common import parse_epoch
from ops_replay.ccsds.tdm import (
    DATA_KEYWORDS,
    Tdm,
    TdmObservations,
    data_units,
    format_tdm,
    make_segment,
    parse_tdm,
    read_tdm,
)
from ops_replay.core.time_systems import TIME_SYSTEMS
from tests.external import external

PAIRS = ["TDMExample4", "TDMExample6", "TDMExample8", "TDMExampleAllKeywordsSequential"]
KVN_FILES = [f"{name}.txt" for name in [*PAIRS, "TDM-inconsistent-time-systems"]]
VALID = [("orekit", "kvn", name) for name in KVN_FILES]
VALID += [("orekit", "xml", f"{name}.xml") for name in PAIRS]
VALID += [
    ("bluebook_v2", name)
    for name in (
        "tdm_e4.kvn",
        "tdm_e6.kvn",
        "tdm_e8.kvn",
        "tdm_e9.kvn",
        "tdm_e12.kvn",
        "tdm_e19.kvn",
        "tdm_e20.kvn",
        "tdm_e21.xml",
        "tdm_e23.xml",
    )
]


def same_segments(a: Tdm, b: Tdm, angle_ulps: int = 0) -> None:
    assert len(a.segments) == len(b.segments)
    for x, y in zip(a.segments, b.segments, strict=True):
        ox, oy = x.observations, y.observations
        assert ox.keyword.tolist() == oy.keyword.tolist()
        assert ox.unit.tolist() == oy.unit.tolist()
        np.testing.assert_array_equal(ox.epoch_utc_ns, oy.epoch_utc_ns)
        ulps = np.abs(ox.value - oy.value) / np.spacing(np.abs(ox.value))
        assert not ulps[ox.unit != "rad"].any(), ox.keyword[ulps > 0]
        assert ulps.max(initial=0) <= angle_ulps
        for name in ("time_system", "participants", "path", "path_1", "path_2"):
            assert getattr(x, name) == getattr(y, name), name
        for name in ("range_units", "range_modulus", "corrections", "corrections_applied"):
            assert getattr(x, name) == getattr(y, name), name


@pytest.mark.parametrize("name", PAIRS)
def test_kvn_and_xml_give_identical_observations(name):
    """The KVN and XML versions of Orekit's Examples 4, 6, 8 and all-keywords: the same
    keywords, UTC ns, values bit for bit, units, and the same typed metadata."""
    kvn = read_tdm(external("ccsds", "tdm", "orekit", "kvn", f"{name}.txt"))
    xml = read_tdm(external("ccsds", "tdm", "orekit", "xml", f"{name}.xml"))
    assert (kvn.encoding, xml.encoding) == ("KVN", "XML")
    same_segments(kvn, xml)
    for a, b in zip(kvn.segments, xml.segments, strict=True):
        assert a.observations.equals(b.observations)
        assert a.comments == b.comments
        for key in set(a.metadata) | set(b.metadata):  # written differently, same values
            va, vb = a.metadata[key], b.metadata[key]
            if key.endswith("_TIME"):
                assert parse_epoch(va) == parse_epoch(vb)
            elif va != vb:
                assert float(va) == float(vb), key
    assert kvn.comments == xml.comments
    assert parse_epoch(kvn.header["CREATION_DATE"]) == parse_epoch(xml.header["CREATION_DATE"])


@pytest.mark.parametrize("parts", VALID, ids=["/".join(p[1:]) for p in VALID])
@pytest.mark.parametrize("encoding", ["KVN", "XML"])
def test_every_valid_example_round_trips(parts, encoding):
    """read → format_tdm (KVN and XML, 2.0) → parse_tdm: the same observations bit for bit
    (epochs in TCG too), metadata, comments and header."""
    tdm = read_tdm(external("ccsds", "tdm", *parts))
    text = format_tdm(tdm, encoding)
    back = parse_tdm(text, f"<{encoding}>")
    assert back.encoding == encoding and back.version == "2.0"
    same_segments(tdm, back)
    for a, b in zip(tdm.segments, back.segments, strict=True):
        assert a.observations.equals(b.observations)
        assert a.metadata == b.metadata and a.comments == b.comments
    assert back.header == tdm.header and back.comments == tdm.comments
    assert format_tdm(back, encoding) == text  # a fixed point


def test_format_writes_the_file_units_and_nine_digit_timetags():
    """RANGE back in km (80452754.2 m → 80452.7542), angles in deg, Doppler in km/s, the
    timetags in the segment's time system with 9 fraction digits."""
    tdm = read_tdm(external("ccsds", "tdm", "orekit", "kvn", "TDMExample6.txt"))
    text = format_tdm(tdm)
    assert "CCSDS_TDM_VERS = 2.0" in text.splitlines()[0]
    assert "RANGE = 1998-06-10T00:57:37.000000000 80452.7542" in text
    assert "ANGLE_1 = 1998-06-10T00:57:37.000000000 256.64002393" in text
    assert "RANGE_UNITS          = km" in text
    tcg = read_tdm(external("ccsds", "tdm", "orekit", "kvn", "TDM-inconsistent-time-systems.txt"))
    assert "CLOCK_BIAS = 2005-05-22T12:00:00.000000000 -7.4e-07" in format_tdm(tcg)
    xml = format_tdm(tdm, "XML")
    assert "<RANGE>80452.7542</RANGE>" in xml and 'version="2.0"' in xml


def test_digits_fix_the_decimal_places():
    """``digits``: decimal places per keyword in the file's unit (here RANGE to the metre,
    3 decimals of km); the other keywords keep the exact default."""
    tdm = read_tdm(external("ccsds", "tdm", "orekit", "kvn", "TDMExample6.txt"))
    text = format_tdm(tdm, digits={"RANGE": 3, "ANGLE_1": 4})
    assert "RANGE = 1998-06-10T00:57:37.000000000 80452.754" in text
    assert "ANGLE_1 = 1998-06-10T00:57:37.000000000 256.6400" in text
    back = parse_tdm(text)
    r0, r1 = (
        tdm.segments[0].observations.of("RANGE")[1],
        back.segments[0].observations.of("RANGE")[1],
    )
    assert np.max(np.abs(r0 - r1)) <= 0.5
    f0 = tdm.segments[0].observations.of("RECEIVE_FREQ")[1]
    assert np.array_equal(f0, back.segments[0].observations.of("RECEIVE_FREQ")[1])


# --- random segments


KEYWORDS = sorted(DATA_KEYWORDS)
T_1980 = 315_532_800 * 10**9
T_2100 = 4_102_444_800 * 10**9


@st.composite
def segments(draw):
    system = draw(st.sampled_from(TIME_SYSTEMS))
    range_units = draw(st.sampled_from([None, "km", "s", "RU"]))
    names = draw(st.lists(st.sampled_from(KEYWORDS), min_size=1, max_size=6, unique=True))
    kw, t, v = [], [], []
    floats = st.one_of(
        st.floats(-1e12, 1e12, allow_nan=False, allow_infinity=False),
        st.floats(-1e-3, 1e-3, allow_nan=False, allow_infinity=False),
        st.floats(1e200, 1e300),
    )
    for name in names:
        n = draw(st.integers(1, 8))
        epochs = draw(st.lists(st.integers(T_1980, T_2100), min_size=n, max_size=n, unique=True))
        kw += [name] * n
        t += sorted(epochs)
        v += draw(st.lists(floats, min_size=n, max_size=n))
    order = draw(st.permutations(range(len(kw))))  # records interleaved; per keyword in order
    per_keyword = {name: iter(sorted(i for i in order if kw[i] == name)) for name in names}
    rows = [next(per_keyword[kw[i]]) for i in order]
    kw = [kw[i] for i in rows]
    t = [t[i] for i in rows]
    v = [v[i] for i in rows]
    unit = [data_units(name, range_units)[1] for name in kw]
    meta = {"TIME_SYSTEM": system, "PARTICIPANT_1": "STATION", "PARTICIPANT_2": "VEHICLE"}
    if range_units:
        meta["RANGE_UNITS"] = range_units
    return make_segment(meta, TdmObservations(kw, t, v, unit, np.zeros(len(kw), np.int32)))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(segments(), min_size=1, max_size=3), st.sampled_from(["KVN", "XML"]))
def test_random_segments_round_trip(segs, encoding):
    """Any keywords, epochs 1980–2100 in any of the six time systems, values from 1e-300 to
    1e300 in any sign: KVN and XML round trips give the same epochs (ns) and values, bit for
    bit except angles (≤ 1 ulp: not every double in rad is the image of a double in deg)."""
    header = {"CREATION_DATE": "2026-01-01T00:00:00", "ORIGINATOR": "TEST"}
    tdm = Tdm("<random>", "KVN", "2.0", header, ["random"], segs)
    back = parse_tdm(format_tdm(tdm, encoding))
    same_segments(tdm, back, angle_ulps=1)


def _obs(keyword, epoch_utc_ns, value, unit):
    n = len(keyword)
    return TdmObservations(keyword, epoch_utc_ns, value, unit, np.zeros(n, np.int32))


def _write(segment, **kw):
    header = {"CREATION_DATE": "2026-01-01T00:00:00", "ORIGINATOR": "TEST"}
    return format_tdm(Tdm("<mine>", "KVN", "2.0", header, [], [segment]), **kw)


META = {"TIME_SYSTEM": "UTC", "PARTICIPANT_1": "STATION", "PARTICIPANT_2": "VEHICLE"}
T = 1_383_642_480_000_000_000  # 2013-11-05T09:08:00 UTC


@pytest.mark.parametrize(
    ("defect", "obs", "what"),
    [
        ("nan", _obs(["RANGE"], [T], [np.nan], ["m"]), "RANGE: nan is not a TDM value"),
        ("inf", _obs(["RANGE"], [T], [np.inf], ["m"]), "RANGE: inf is not a TDM value"),
        ("unit", _obs(["RANGE"], [T], [1.0], ["s"]), "RANGE: values in s, but"),
        ("order", _obs(["RANGE"] * 2, [T + 1, T], [1.0, 2.0], ["m"] * 2), "RANGE: records not"),
        ("repeat", _obs(["RANGE"] * 2, [T, T], [1.0, 2.0], ["m"] * 2), "RANGE: records not"),
        ("1960", _obs(["RANGE"], [-(10**17)], [1.0], ["m"]), "RANGE: epoch"),
        ("keyword", _obs(["RANGES"], [T], [1.0], ["m"]), "RANGES: unknown data keyword"),
        ("empty", _obs([], [], [], []), "DATA_START: a segment without data"),
    ],
)
def test_format_refuses_what_the_reader_would_refuse(defect, obs, what):
    """The writer never writes a TDM the reader would reject: NaN/Inf, a unit the metadata
    does not give, records out of time order or repeated, epochs before 1972, unknown
    keywords, empty segments — one CcsdsError line naming the keyword."""
    from ops_replay.ccsds.common import CcsdsError

    segment = make_segment(META, obs) if defect not in ("unit", "keyword") else None
    with pytest.raises(CcsdsError, match=re.escape(what)):
        if segment is None:
            segment = make_segment(META, obs)
        _write(segment)


def test_make_segment_validates_metadata():
    from ops_replay.ccsds.common import CcsdsError

    obs = _obs(["RANGE"], [T], [1.0], ["m"])
    with pytest.raises(CcsdsError, match="TIME_SYSTEM: 'UT1' cannot be converted"):
        make_segment({**META, "TIME_SYSTEM": "UT1"}, obs)
    seg = make_segment({**META, "RANGE_UNITS": "km", "RANGE_MODULUS": "1.5"}, obs)
    assert seg.range_units == "km" and seg.range_modulus == 1500.0 and seg.path is None
    assert "RANGE = 2013-11-05T09:08:00.000000000 0.001" in _write(seg)


def test_format_refuses_line_breaks_and_empty_values():
    from ops_replay.ccsds.common import CcsdsError

    obs = _obs(["RANGE"], [T], [1.0], ["m"])
    with pytest.raises(CcsdsError, match="PARTICIPANT_2: expected a value on one line"):
        make_segment({**META, "PARTICIPANT_2": ""}, obs)
    with pytest.raises(CcsdsError, match="COMMENT: a line break"):
        _write(make_segment(META, obs, comments=["two\nlines"]))

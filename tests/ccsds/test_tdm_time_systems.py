"""Timetags in each TIME_SYSTEM the reader converts (UTC, TAI, GPS, TT, TCG, TDB) become the
right UTC ns: the constant offsets exactly (TAI − UTC = 35 s from 2012-07-01, IERS Bulletin C;
GPS = TAI − 19 s; TT = TAI + 32.184 s), TCG and TDB against astropy (an independent
implementation of IAU 2000 B1.9 and of the TDB series) to the µs. Also the qualified XML
namespace form of 503.0-B-2 5.3.3.3 (``xmlns:ndm``, ``ndm:`` on every tag).
"""

from __future__ import annotations

import pytest
from astropy.time import Time
from astropy.utils import iers

from ops_replay.ccsds.common import parse_epoch
from ops_replay.ccsds.tdm import format_tdm, parse_tdm
from tests.ccsds.test_tdm_bad_input import KVN, XML

iers.conf.auto_download = False  # no IERS table is needed for these scales

EPOCH = "2013-11-05T09:18:00.000"  # the template's first timetag
UTC_NS = parse_epoch(EPOCH)


@pytest.mark.parametrize(
    ("system", "utc_minus_reading_ns"),
    [("UTC", 0), ("TAI", -35 * 10**9), ("GPS", -16 * 10**9), ("TT", -67_184_000_000)],
)
def test_constant_offsets_exactly(system, utc_minus_reading_ns):
    tdm = parse_tdm(KVN.replace("TIME_SYSTEM = UTC", f"TIME_SYSTEM = {system}"))
    (seg,) = tdm.segments
    assert seg.time_system == system
    assert seg.observations.epoch_utc_ns[0] == UTC_NS + utc_minus_reading_ns
    assert seg.observations.epoch_utc_ns[3] - seg.observations.epoch_utc_ns[0] == 100_000_000


@pytest.mark.parametrize("system", ["TCG", "TDB", "tdb"])
def test_tcg_and_tdb_against_astropy(system):
    """TCG exactly as IAU 2000 B1.9 (≤ 1 µs from astropy); TDB by the 2-term series (the
    module's stated ≈ 30 µs; astropy uses the full series)."""
    tdm = parse_tdm(KVN.replace("TIME_SYSTEM = UTC", f"TIME_SYSTEM = {system}"))
    got = int(tdm.segments[0].observations.epoch_utc_ns[0])
    ref = parse_epoch(Time(EPOCH, scale=system.lower(), precision=9).utc.isot)
    assert abs(got - ref) <= (1_000 if system == "TCG" else 50_000), (got, ref)
    # and written back in the same system to the same UTC ns
    back = parse_tdm(format_tdm(tdm))
    assert back.segments[0].observations.equals(tdm.segments[0].observations)
    assert f"RANGE = {EPOCH}000000 1234.5678" in format_tdm(tdm)  # the same reading


def test_namespace_qualified_xml():
    """Elements qualified with the NDM/XML namespace read as the unqualified ones."""
    qualified = (
        XML.replace("<tdm ", '<ndm:tdm xmlns:ndm="urn:ccsds:schema:ndmxml" ')
        .replace("</tdm>", "</ndm:tdm>")
        .replace("<", "<ndm:")
        .replace("<ndm:/", "</ndm:")
        .replace("<ndm:?xml", "<?xml")
        .replace("<ndm:ndm:", "<ndm:")
        .replace("</ndm:ndm:", "</ndm:")
    )
    assert "<ndm:EPOCH>" in qualified and "</ndm:segment>" in qualified
    a = parse_tdm(XML).segments[0].observations
    b = parse_tdm(qualified).segments[0].observations
    assert a.equals(b) and b.line.tolist() == a.line.tolist()

"""OEM/OPM export → import gives back the same values to the printed digits.

The digits written (``ops_replay.ccsds.odm`` module doc, README "Orbit products"): epochs to
1 ns; positions in km with 9 decimals (half a unit: 0.5 µm), velocities and accelerations in
km/s(²) with 12 decimals (0.5e-9 m/s), covariance terms with 16 significant digits (half a
unit: 5e-16 relative). The bounds below are those half units plus the float64 rounding of the
km ↔ m scaling (≤ 1 ulp of the value: < 2e-9 m at 10⁷ m).
"""

from __future__ import annotations

import glob
from pathlib import Path

import numpy as np
import pytest

from ops_replay.ccsds import odm
from tests.external import external

HALF_UM = 0.5e-6 + 2e-9  # m
HALF_NM_S = 0.5e-9 + 1e-12  # m/s
COV_REL = 5e-16 + 2.3e-16  # half the 16th digit, plus an ulp


def _files(kind: str) -> list[str]:
    root = external("ccsds", "odm")
    return sorted(
        f
        for f in glob.glob(str(root / "**" / "*"), recursive=True)
        if (kind in f.rsplit("/", 1)[-1].lower() or f"/{kind}/" in f)
        and "wrong" not in f
        and Path(f).is_file()
    )


def assert_oem_equal(a: odm.Oem, b: odm.Oem) -> None:
    assert a.header == b.header and a.comments == b.comments
    assert len(a.segments) == len(b.segments)
    for s, t in zip(a.segments, b.segments, strict=True):
        for key in ("object_name", "object_id", "center_name", "ref_frame", "time_system",
                    "ref_frame_epoch_utc_ns", "interpolation", "interpolation_degree",
                    "useable_start_utc_ns", "useable_stop_utc_ns", "start_utc_ns",
                    "stop_utc_ns", "comments", "data_comments", "covariance_comments"):  # fmt: skip
            assert getattr(s, key) == getattr(t, key), key
        np.testing.assert_array_equal(s.epoch_utc_ns, t.epoch_utc_ns)
        assert np.abs(s.r_m - t.r_m).max() <= HALF_UM
        assert np.abs(s.v_m_s - t.v_m_s).max() <= HALF_NM_S
        assert (s.a_m_s2 is None) == (t.a_m_s2 is None)
        if s.a_m_s2 is not None:
            np.testing.assert_array_equal(np.isnan(s.a_m_s2), np.isnan(t.a_m_s2))
            assert np.nanmax(np.abs(s.a_m_s2 - t.a_m_s2)) <= HALF_NM_S
        assert len(s.covariances) == len(t.covariances)
        for c, d in zip(s.covariances, t.covariances, strict=True):
            assert (c.epoch_utc_ns, c.ref_frame, c.comments) == (d.epoch_utc_ns, d.ref_frame,
                                                                 d.comments)  # fmt: skip
            np.testing.assert_allclose(d.matrix, c.matrix, rtol=COV_REL, atol=0)


@pytest.mark.parametrize("encoding", ["KVN", "XML"])
@pytest.mark.parametrize("path", _files("oem"), ids=lambda p: p.rsplit("/", 1)[-1])
def test_every_reference_oem_round_trips(path: str, encoding: str) -> None:
    oem = odm.read_oem(path)
    back = odm.parse_oem(odm.format_oem(oem, encoding), "written")
    assert back.encoding == encoding and back.version == "3.0"
    assert_oem_equal(oem, back)


@pytest.mark.parametrize("encoding", ["KVN", "XML"])
@pytest.mark.parametrize("path", _files("opm"), ids=lambda p: p.rsplit("/", 1)[-1])
def test_every_reference_opm_round_trips(path: str, encoding: str) -> None:
    opm = odm.read_opm(path)
    back = odm.parse_opm(odm.format_opm(opm, encoding), "written")
    for key in ("header", "comments", "metadata_comments", "data_comments", "object_name",
                "object_id", "center_name", "ref_frame", "time_system", "epoch_utc_ns",
                "cov_ref_frame", "user_defined", "ref_frame_epoch_utc_ns"):  # fmt: skip
        assert getattr(opm, key) == getattr(back, key), key
    assert np.abs(opm.r_m - back.r_m).max() <= HALF_UM
    assert np.abs(opm.v_m_s - back.v_m_s).max() <= HALF_NM_S
    assert (opm.covariance is None) == (back.covariance is None)
    if opm.covariance is not None:
        np.testing.assert_allclose(back.covariance, opm.covariance, rtol=COV_REL, atol=0)
    assert back.spacecraft == pytest.approx(opm.spacecraft, rel=COV_REL)
    if opm.keplerian:
        # a in km (9 decimals), e with 15, angles in degrees with 12 decimals (≤ 1e-14 rad)
        assert back.keplerian["SEMI_MAJOR_AXIS"] == pytest.approx(
            opm.keplerian["SEMI_MAJOR_AXIS"], abs=HALF_UM
        )
        for key in set(opm.keplerian) - {"SEMI_MAJOR_AXIS", "GM"}:
            assert back.keplerian[key] == pytest.approx(opm.keplerian[key], abs=1e-14), key
        assert back.keplerian["GM"] == pytest.approx(opm.keplerian["GM"], rel=COV_REL)
    assert len(back.maneuvers) == len(opm.maneuvers)
    for m, n in zip(opm.maneuvers, back.maneuvers, strict=True):
        assert (m["epoch_utc_ns"], m["ref_frame"], m["comments"]) == (
            n["epoch_utc_ns"], n["ref_frame"], n["comments"]
        )  # fmt: skip
        assert np.abs(m["dv_m_s"] - n["dv_m_s"]).max() <= HALF_NM_S


def _synthetic_oem(rng: np.random.Generator, system: str) -> odm.Oem:
    """A LEO-to-GEO-sized ephemeris with full float64 digits, ns epochs and covariances."""
    n = 50
    t0 = 1_383_642_480_000_000_000 + int(rng.integers(0, 10**9))
    epochs = t0 + np.cumsum(rng.integers(1, 10**9, size=n))
    r = rng.uniform(-4.2e7, 4.2e7, size=(n, 3))
    v = rng.uniform(-1.1e4, 1.1e4, size=(n, 3))
    a = rng.uniform(-10.0, 10.0, size=(n, 3))
    covs = []
    for k in (0, n // 2, n - 1):
        g = rng.normal(size=(6, 6)) * np.array([100.0] * 3 + [0.1] * 3)
        covs.append(odm.OemCovariance(int(epochs[k]), None, g @ g.T))
    seg = odm.OemSegment(
        metadata={}, comments=["synthetic"], object_name="TEST", object_id="2013-066A",
        center_name="EARTH", ref_frame="EME2000", time_system=system,
        ref_frame_epoch_utc_ns=None, interpolation="LAGRANGE", interpolation_degree=7,
        useable_start_utc_ns=int(epochs[0]), useable_stop_utc_ns=int(epochs[-1]),
        start_utc_ns=int(epochs[0]), stop_utc_ns=int(epochs[-1]), epoch_utc_ns=epochs, r_m=r,
        v_m_s=v, a_m_s2=a, covariances=covs, line=0,
    )  # fmt: skip
    header = {"CREATION_DATE": "2026-01-01T00:00:00", "ORIGINATOR": "ops-replay"}
    return odm.Oem("synthetic", "KVN", "3.0", header, [], [seg])


@pytest.mark.parametrize("system", ["UTC", "TAI", "GPS", "TT", "TCG", "TDB"])
@pytest.mark.parametrize("encoding", ["KVN", "XML"])
def test_full_precision_states_round_trip_to_the_printed_digits(system: str, encoding: str):
    """States with every float64 digit come back within half a unit of the printed digit, and
    the epochs (converted to the time system and back) to the nanosecond."""
    oem = _synthetic_oem(np.random.default_rng(13), system)
    back = odm.parse_oem(odm.format_oem(oem, encoding), "written")
    s, t = oem.segments[0], back.segments[0]
    np.testing.assert_array_equal(s.epoch_utc_ns, t.epoch_utc_ns)
    assert np.abs(s.r_m - t.r_m).max() <= HALF_UM
    assert np.abs(s.v_m_s - t.v_m_s).max() <= HALF_NM_S
    assert np.abs(s.a_m_s2 - t.a_m_s2).max() <= HALF_NM_S
    for c, d in zip(s.covariances, t.covariances, strict=True):
        np.testing.assert_allclose(d.matrix, c.matrix, rtol=COV_REL, atol=0)
        np.testing.assert_array_equal(d.matrix, d.matrix.T)
    # and a re-export of the re-import is the same text (the digits are a fixed point)
    assert odm.format_oem(odm.parse_oem(odm.format_oem(back, encoding)), encoding) == (
        odm.format_oem(back, encoding)
    )


def test_written_kvn_and_xml_read_identically() -> None:
    """The same object written as KVN and as XML reads back to identical values."""
    oem = _synthetic_oem(np.random.default_rng(5), "UTC")
    k = odm.parse_oem(odm.format_oem(oem, "KVN"))
    x = odm.parse_oem(odm.format_oem(oem, "XML"))
    for key in ("epoch_utc_ns", "r_m", "v_m_s", "a_m_s2"):
        np.testing.assert_array_equal(getattr(k.segments[0], key), getattr(x.segments[0], key))
    for c, d in zip(k.segments[0].covariances, x.segments[0].covariances, strict=True):
        np.testing.assert_array_equal(c.matrix, d.matrix)
    for path in _files("opm"):
        opm = odm.read_opm(path)
        a, b = odm.parse_opm(odm.format_opm(opm, "KVN")), odm.parse_opm(odm.format_opm(opm, "XML"))
        np.testing.assert_array_equal(a.r_m, b.r_m)
        np.testing.assert_array_equal(a.v_m_s, b.v_m_s)
        assert a.keplerian == b.keplerian and a.spacecraft == b.spacecraft, path

"""``export-tdm`` and ``replay FILE.tdm`` (issue #13 §3), fast tier: a simulated capture's radar
streams through the TDM writer (KVN and XML) and back give the same radar streams to the
printed precision, telemetry through the OEM writer gives the same states, and bad
combinations of options are one line, exit 2.

The authority is the capture itself (simulated, independently of the CCSDS code): what comes
back must equal what went in, within the digits written (tdm_replay.TDM_DIGITS)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ops_replay.cli import main

COAST = Path(__file__).resolve().parents[2] / "scenarios" / "pslv_c25_coast.toml"
KM_DIGIT_M = 1e-9 * 1e3  # RANGE printed to 1e-9 km
DEG_DIGIT_RAD = np.radians(1e-10)  # angles printed to 1e-10°


@pytest.fixture(scope="module")
def simulated():
    from ops_replay.pipeline.simulate import simulate_capture
    from ops_replay.scenario import load_scenario

    sc = load_scenario(COAST)
    return sc, simulate_capture(sc)


@pytest.mark.parametrize("encoding", ["KVN", "XML"])
def test_radar_streams_round_trip_through_a_tdm(simulated, encoding) -> None:
    from ops_replay.ccsds.tdm import format_tdm, parse_tdm
    from ops_replay.pipeline.tdm_replay import TDM_DIGITS, capture_from_tdm, tdm_of_capture

    sc, cap = simulated
    tdm, invalid = tdm_of_capture(sc, cap, "PSLV_C25")
    text = format_tdm(tdm, encoding=encoding, digits=TDM_DIGITS)
    back = capture_from_tdm(sc, parse_tdm(text, "x.tdm"), Path("x.tdm"), lambda s, t: t * 0)
    assert not back.capture.damage.damaged
    by_station = {rs.station: rs for rs in back.capture.radars}
    assert by_station.keys() == {rs.station for rs in cap.radars}
    for rs in cap.radars:
        got, keep = by_station[rs.station], rs.quality < 2
        assert invalid[rs.station] == int((~keep).sum())
        assert np.max(np.abs(got.t_s - rs.t_s[keep])) < 1e-9  # epochs to 1 ns
        assert np.max(np.abs(got.range_m - rs.range_m[keep])) <= KM_DIGIT_M / 2 * (1 + 1e-6)
        assert np.max(np.abs(got.az_rad - rs.az_rad[keep])) <= DEG_DIGIT_RAD / 2 * (1 + 1e-6)
        assert np.max(np.abs(got.el_rad - rs.el_rad[keep])) <= DEG_DIGIT_RAD / 2 * (1 + 1e-6)
        assert np.array_equal(got.quality, rs.quality[keep])


def test_telemetry_round_trips_through_an_oem(simulated, tmp_path) -> None:
    from ops_replay.ccsds.odm import format_oem
    from ops_replay.pipeline.tdm_replay import nav_from_oem, nav_oem

    sc, cap = simulated
    for nav in cap.nav:
        path = tmp_path / f"{nav.chain}.oem"
        path.write_text(format_oem(nav_oem(sc, cap, nav)))
        back = nav_from_oem(sc, nav.chain, path)
        assert np.max(np.abs(back.t_s - nav.t_s)) < 1e-9
        # OEM digits: 1e-9 km and 1e-12 km/s; the EME2000 rotation and back adds ≤ 1e-15
        # relative of 7e6 m (≈ 1e-8 m)
        assert np.max(np.abs(back.r_ecef_m - nav.r_ecef_m)) < 1e-6
        assert np.max(np.abs(back.v_ecef_m_s - nav.v_ecef_m_s)) < 1e-8


def _one_line_exit_2(capsys, argv, *words) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err


def test_tdm_replay_needs_a_scenario(tmp_path, capsys) -> None:
    tdm = tmp_path / "a.tdm"
    tdm.write_text("CCSDS_TDM_VERS = 2.0\n")
    _one_line_exit_2(capsys, ["replay", str(tdm), "--out", str(tmp_path)], "--scenario")


def test_nav_is_for_a_tdm_and_well_formed(tmp_path, capsys) -> None:
    cap = tmp_path / "c.mcap"
    cap.write_bytes(b"\x89MCAP0\r\n")
    _one_line_exit_2(capsys, ["replay", str(cap), "--nav", "insfile"], "--nav", "CHAIN=FILE")
    _one_line_exit_2(capsys, ["replay", str(cap), "--nav", "a=x", "--nav", "a=y"], "--nav", "twice")


def test_export_tdm_of_a_missing_capture(tmp_path, capsys) -> None:
    _one_line_exit_2(
        capsys,
        ["export-tdm", str(tmp_path / "none.mcap"), "--out", str(tmp_path / "x.tdm")],
        "none.mcap",
    )
    assert not (tmp_path / "x.tdm").exists()

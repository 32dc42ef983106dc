"""How a TDM's observations become radar streams (issue #13 §1, §3): the modulus resolution,
the scenario's ``[tdm]`` settings, and the light-time statement.

Authorities: ``numpy.unwrap`` (an independent implementation of continuity unwrapping with a
period) for the modulus; the definition τ = ρ/c and the first-order light-time terms
|ρ̇|τ, ω τ computed here by hand from the look angles for the light time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ops_replay.cli import main
from ops_replay.core.constants import C_M_S
from ops_replay.pipeline.tdm_replay import resolve_modulus

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
COAST = SCENARIOS / "pslv_c25_coast.toml"


def _ramp():
    """A coast-like slant range: 2,600 km falling to 900 km and rising to 3,100 km, 10 Hz."""
    t = np.arange(0.0, 600.0, 0.1)
    rho = 900e3 + np.hypot(6.5e3 * (t - 260.0), 400e3) + 100e3
    return t, rho


@pytest.mark.parametrize("modulus_m", [2.0**20, 1.0e6, 333_333.3])
def test_continuity_unwraps_like_numpy(modulus_m) -> None:
    _, rho = _ramp()
    wrapped = np.mod(rho, modulus_m)
    predicted = rho + 0.3 * modulus_m  # a prediction off by 0.3 M (it sets only the first n)
    got = resolve_modulus(wrapped, modulus_m, predicted, "continuity")
    by_numpy = np.unwrap(wrapped, period=modulus_m)
    by_numpy += np.rint((rho[0] - by_numpy[0]) / modulus_m) * modulus_m
    # float rounding of ρ mod M and of n·M: ≤ 1e-9 m at these magnitudes (ulp of 3e6 m = 5e-10)
    assert np.max(np.abs(got - rho)) < 1e-8
    assert np.max(np.abs(got - by_numpy)) < 1e-8
    # the wraps are there, and none shows as a jump
    assert np.sum(np.abs(np.diff(wrapped)) > modulus_m / 2) >= 2
    assert np.max(np.abs(np.diff(got))) < 1e3  # 6.5 km/s × 0.1 s = 650 m per sample


def test_prediction_resolves_each_value_alone() -> None:
    t, rho = _ramp()
    m = 1.0e6
    wrapped = np.mod(rho, m)
    predicted = rho + 0.45 * m * np.sin(t / 30.0)  # wanders, but inside ±M/2
    assert np.max(np.abs(resolve_modulus(wrapped, m, predicted, "prediction") - rho)) < 1e-8
    # a prediction off by more than M/2 picks the wrong ambiguity: "prediction" follows it,
    # "continuity" only takes its first value
    off = rho + 0.6 * m
    assert np.allclose(resolve_modulus(wrapped, m, off, "prediction") - rho, m)
    fixed_start = off.copy()
    fixed_start[0] = rho[0]
    assert np.max(np.abs(resolve_modulus(wrapped, m, fixed_start, "continuity") - rho)) < 1e-8


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = COAST.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "v.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def test_tdm_settings_reject_an_unknown_convention(tmp_path, capsys) -> None:
    path = _variant(tmp_path, 'range_is = "one_way"', 'range_is = "half"')
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "tdm" in err and "range_is" in err, err


def test_tdm_station_must_be_a_radar(tmp_path, capsys) -> None:
    path = _variant(
        tmp_path,
        'modulus = "continuity"',
        'modulus = "continuity"\n[tdm.stations.SHAR]\nparticipant = "SDSC"',
    )
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "tdm" in err and "SHAR" in err and "tracking.radars" in err, err


def test_tdm_station_settings_override_the_defaults(tmp_path) -> None:
    from ops_replay.scenario import load_scenario

    path = _variant(
        tmp_path,
        'modulus = "continuity"',
        'modulus = "continuity"\n[tdm.stations.OP1]\nparticipant = "OCEAN-1"\n'
        'range_is = "round_trip"\nmodulus = "prediction"',
    )
    sc = load_scenario(path)
    assert sc.tdm.of("OP1") == {
        "participant": "OCEAN-1",
        "range_is": "round_trip",
        "modulus": "prediction",
    }
    assert sc.tdm.of("SHIP_FIJI") == {
        "participant": "SHIP_FIJI",
        "range_is": "one_way",
        "modulus": "continuity",
    }


def test_light_time_effects_from_the_look_angles() -> None:
    from ops_replay.pipeline.coast import light_time_effects
    from ops_replay.scenario import load_scenario
    from tests.factories import make_coast_products

    sc = load_scenario(COAST)
    looks = make_coast_products(tracking=True).look_angles
    looks = [
        lk.__class__(**{**vars(lk), "station": sid})
        for lk, sid in zip(looks, ("SHIP_FIJI", "OP1", "SHAR"), strict=False)
    ]
    got = light_time_effects(sc, looks)
    assert set(got) == {"SHIP_FIJI", "OP1"}  # SHAR has no radar
    lk = looks[0]
    v = lk.visible
    tau = lk.range_m[v] / C_M_S
    assert got["SHIP_FIJI"]["max_one_way_s"] == pytest.approx(tau.max(), rel=1e-12)
    rr = np.abs(lk.range_rate_m_s[v]) * tau
    assert got["SHIP_FIJI"]["max_range_effect_m"] == pytest.approx(rr.max(), rel=1e-12)
    w = np.sqrt((lk.az_rate_rad_s[v] * np.cos(lk.el_rad[v])) ** 2 + lk.el_rate_rad_s[v] ** 2)
    assert got["SHIP_FIJI"]["max_angle_effect_mrad"] == pytest.approx(
        1e3 * (w * tau).max(), rel=1e-12
    )


# --- observations → radar streams (capture_from_tdm) ----------------------------------------


def _scenario(tmp_path: Path | None = None, old: str | None = None, new: str | None = None):
    from ops_replay.scenario import load_scenario

    if old is None:
        return load_scenario(COAST)
    return load_scenario(_variant(tmp_path, old, new))


def _tdm(sc, segments_spec):
    """A Tdm of segments given as (metadata overrides, [(t_s, keyword, value_si, unit)])."""
    from ops_replay.ccsds.tdm import Tdm, TdmObservations, make_segment

    segs = []
    for i, (meta, rows) in enumerate(segments_spec):
        md = {
            "TIME_SYSTEM": "UTC",
            "PARTICIPANT_1": "SHIP_FIJI",
            "PARTICIPANT_2": "PSLV",
            "MODE": "SEQUENTIAL",
            "PATH": "1,2,1",
            "ANGLE_TYPE": "AZEL",
            **meta,
        }
        md = {k: v for k, v in md.items() if v is not None}
        t = np.array([r[0] for r in rows])
        obs = TdmObservations(
            keyword=np.array([r[1] for r in rows]),
            epoch_utc_ns=sc.epoch.liftoff_utc_ns + np.rint(t * 1e9).astype(np.int64),
            value=np.array([r[2] for r in rows], dtype=float),
            unit=np.array([r[3] for r in rows]),
            line=np.arange(len(rows), dtype=np.int32) + 10,
        )
        segs.append(make_segment(md, obs, line=5 + 100 * i))
    return Tdm("<test>", "KVN", "2.0", {}, [], segs)


def _rows(t0: float, n: int, rng_m: float = 1.0e6, az: float = 1.0, el: float = 0.3, unit="m"):
    out = []
    for k in range(n):
        t = round(t0 + 0.1 * k, 1)
        out += [(t, "RANGE", rng_m + 10.0 * k, unit), (t, "ANGLE_1", az, "rad")]
        out += [(t, "ANGLE_2", el, "rad")]
    return out


def _intake(sc, spec, predict=None):
    from ops_replay.pipeline.tdm_replay import capture_from_tdm

    return capture_from_tdm(
        sc, _tdm(sc, spec), Path("x.tdm"), predict or (lambda st, t: np.full(t.size, 1.0e6))
    )


def _one_line(err) -> str:
    text = str(err.value)
    assert "\n" not in text
    return text


def test_radar_samples_from_a_two_way_tdm() -> None:
    sc = _scenario()
    got = _intake(sc, [({}, _rows(1500.0, 5))])
    (rs,) = got.capture.radars
    assert rs.station == "SHIP_FIJI"
    assert np.allclose(rs.t_s, [1500.0, 1500.1, 1500.2, 1500.3, 1500.4], atol=1e-9)
    assert np.array_equal(rs.range_m, 1.0e6 + 10.0 * np.arange(5))  # one_way: as written
    assert np.all(rs.az_rad == 1.0) and np.all(rs.el_rad == 0.3)
    assert np.all(rs.sigma_range_m == 10.0) and np.allclose(rs.sigma_az_rad, 1e-3)
    assert not got.capture.damage.damaged
    assert got.summary["samples_used"] == {"SHIP_FIJI": 5}


def test_round_trip_ranges_are_halved_and_light_seconds_scaled(tmp_path) -> None:
    sc = _scenario(tmp_path, 'range_is = "one_way"', 'range_is = "round_trip"')
    (rs,) = _intake(sc, [({}, _rows(1500.0, 2))]).capture.radars
    assert np.array_equal(rs.range_m, [0.5e6, 0.5e6 + 5.0])
    sec = [(1500.0, "RANGE", 2.0e6 / C_M_S, "s"), (1500.0, "ANGLE_1", 1.0, "rad")]
    sec += [(1500.0, "ANGLE_2", 0.3, "rad")]
    (rs,) = _intake(sc, [({"RANGE_UNITS": "s"}, sec)]).capture.radars
    assert rs.range_m[0] == pytest.approx(1.0e6, abs=1e-9)  # s × c, then half the round trip


def test_two_way_range_needs_the_scenarios_convention(tmp_path) -> None:
    from ops_replay.errors import ScenarioError

    sc = _scenario(tmp_path, 'range_is = "one_way"', "# range_is not stated")
    with pytest.raises(ScenarioError) as err:
        _intake(sc, [({}, _rows(1500.0, 2))])
    assert "tdm.range_is" in _one_line(err) and "SHIP_FIJI" in str(err.value)


@pytest.mark.parametrize(
    ("meta", "words"),
    [
        ({"PARTICIPANT_1": "GHOST"}, ("x.tdm:5", "PARTICIPANT_1", "GHOST", "OP1, SHIP_FIJI")),
        ({"ANGLE_TYPE": "RADEC"}, ("x.tdm:5", "ANGLE_TYPE", "AZEL", "RADEC")),
        ({"RANGE_UNITS": "RU"}, ("x.tdm:5", "RANGE_UNITS", "RU")),
        ({"PATH": "1,2,3", "PARTICIPANT_3": "OP1"}, ("x.tdm:5", "PATH", "1,2,3")),
    ],
)
def test_refused_segments_name_file_line_and_keyword(meta, words) -> None:
    from ops_replay.errors import UserError

    sc = _scenario()
    rows = _rows(1500.0, 2, unit="RU" if meta.get("RANGE_UNITS") == "RU" else "m")
    with pytest.raises(UserError) as err:
        _intake(sc, [(meta, rows)])
    line = _one_line(err)
    for w in words:
        assert w in line, line


def test_incomplete_epochs_are_lost_and_named() -> None:
    sc = _scenario()
    rows = _rows(1500.0, 4)
    rows = [r for r in rows if not (r[0] == 1500.2 and r[1] == "ANGLE_2")]
    got = _intake(sc, [({}, rows)])
    (rs,) = got.capture.radars
    assert rs.t_s.size == 3
    (lost,) = got.capture.damage.lost
    assert (lost.channel, lost.reason, lost.count) == (
        "/radar/SHIP_FIJI/measurement",
        "incomplete",
        1,
    )
    assert lost.t_first_s == pytest.approx(1500.2)
    assert got.capture.damage.damaged  # a replay of it exits 3, the loss named


def test_a_second_value_at_one_epoch_is_refused() -> None:
    from ops_replay.errors import UserError

    sc = _scenario()
    rows = [*_rows(1500.0, 2), (1500.1, "RANGE", 2.0e6, "m")]
    with pytest.raises(UserError) as err:
        _intake(sc, [({}, rows)])
    assert "two RANGE values at one epoch" in _one_line(err)


def test_degraded_segments_corrections_and_unused_keywords() -> None:
    sc = _scenario()
    extra = [(1500.0, "DOPPLER_INSTANTANEOUS", 10.0, "m/s")]
    spec = [
        (
            {
                "DATA_QUALITY": "DEGRADED",
                "CORRECTION_RANGE": "0.5",  # km, like RANGE: +500 m
                "CORRECTION_ANGLE_1": "0.001",  # deg
                "CORRECTIONS_APPLIED": "NO",
            },
            _rows(1500.0, 2) + extra,
        )
    ]
    got = _intake(sc, spec)
    (rs,) = got.capture.radars
    assert np.all(rs.quality == 1)
    assert rs.range_m[0] == pytest.approx(1.0e6 + 500.0, abs=1e-9)
    assert rs.az_rad[0] == pytest.approx(1.0 + np.radians(0.001), abs=1e-15)
    assert got.summary["kept_not_used"] == {"DOPPLER_INSTANTANEOUS": 1}
    assert any("CORRECTION_RANGE" in n and "added" in n for n in got.summary["notes"])


def test_modulus_resolved_against_the_prediction() -> None:
    sc = _scenario()
    true = 1.0e6 + 10.0 * np.arange(5)
    m_km = 300.0
    rows = [
        (r[0], r[1], (r[2] % (m_km * 1e3)) if r[1] == "RANGE" else r[2], r[3])
        for r in _rows(1500.0, 5)
    ]
    got = _intake(
        sc,
        [({"RANGE_MODULUS": f"{m_km}", "RANGE_MODE": "CONSTANT"}, rows)],
        predict=lambda st, t: np.full(t.size, 1.05e6),
    )
    (rs,) = got.capture.radars
    assert np.allclose(rs.range_m, true, atol=1e-9)


def test_a_tdm_is_told_from_an_mcap(tmp_path) -> None:
    from ops_replay.pipeline.tdm_replay import is_tdm

    (tmp_path / "a.tdm").write_text("\n  CCSDS_TDM_VERS = 2.0\n")
    (tmp_path / "b.xml").write_text('<?xml version="1.0"?>\n<tdm id="CCSDS_TDM_VERS">')
    (tmp_path / "c.mcap").write_bytes(b"\x89MCAP0\r\n")
    assert is_tdm(tmp_path / "a.tdm") and is_tdm(tmp_path / "b.xml")
    assert not is_tdm(tmp_path / "c.mcap") and not is_tdm(tmp_path / "missing")

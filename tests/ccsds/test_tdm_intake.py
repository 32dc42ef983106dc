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

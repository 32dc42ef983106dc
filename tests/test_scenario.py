"""The scenario layer: the default loads exactly, and every defect is one clear line."""

from __future__ import annotations

import hashlib
import tomllib
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pydantic
import pytest

from ops_replay.errors import ScenarioError
from ops_replay.scenario import DEFAULT_SCENARIO_PATH, Scenario, load_scenario
from ops_replay.scenario.loading import read_scenario_table

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
BAD_DIR = SCENARIOS / "bad"

# Bad fixture (file stem) -> (the scenario it extends, the one place where its merged table
# differs from that scenario's, its error message after "<file>: "). The messages are pinned:
# they are the user interface of `ops-replay validate`.
BAD = {
    "unknown_key": (
        "pslv_c25_coast",
        "dynamics.drag_model",
        "dynamics.drag_model: unknown key; expected one of j2, drag, atmosphere, "
        "ballistic_coefficient_m2_kg, rtol, atol_m",
    ),
    "wrong_type": (
        "pslv_c25_coast",
        "coast.end_s",
        "coast.end_s: expected a number (got '2005')",
    ),
    "negative_sigma": (
        "pslv_c25_coast",
        "navigation.ins.position_sigma_m",
        "navigation.ins.position_sigma_m: expected a number >= 0 (got -200.0)",
    ),
    "latitude_out_of_range": (
        "pslv_c25_coast",
        "stations[2].lat_deg",
        "stations[2].lat_deg: expected a latitude in [-90, 90] degrees (got 95.0)",
    ),
    "unknown_station_in_list": (
        "pslv_c25_coast",
        "pointing.stations[1]",
        "pointing.stations[1]: expected one of the scenario's station ids SHAR, PORT_BLAIR, "
        "BRUNEI, BIAK, CUIABA, ALCANTARA, SHIP_FIJI, OP1, OP2 (got 'NOWHERE')",
    ),
    "end_before_start": (
        "pslv_c25_coast",
        "coast.end_s",
        "coast.end_s: expected a flight time after coast.start_s = 405.0 s (got 300.0)",
    ),
    "not_toml": (
        "pslv_c25_coast",
        None,  # the defect is in the syntax: see test_not_toml_is_the_default_but_a_bracket
        "not valid TOML: Expected ']' at the end of a table declaration (at line 6, column 10)",
    ),
    "duplicate_station_id": (
        "pslv_c25_coast",
        "stations[8].id",
        "stations[8].id: expected a station id not already used by stations[7] (got 'OP1')",
    ),
    "expect_key_typo": (
        "pslv_c25_coast",
        "expect.filters.SHIP_FIJI.ekf.pos_rms_mm",
        "expect.filters.SHIP_FIJI.ekf.pos_rms_mm: expected a figure of the summary "
        "(no key 'pos_rms_mm' there)",
    ),
    "missing_field": (
        "pslv_c25_coast",
        "seed",
        "seed: expected an integer >= 0 (the key is missing)",
    ),
    "wrong_schema_version": (
        "pslv_c25_coast",
        "schema_version",
        "schema_version: expected 1, the only schema version this ops-replay supports (got 99)",
    ),
    "bad_liftoff_time": (
        "pslv_c25_coast",
        "epoch.liftoff_utc",
        "epoch.liftoff_utc: expected an ISO 8601 UTC time like 2013-11-05T09:08:00Z "
        "(got '5 Nov 2013')",
    ),
    "vector_wrong_length": (
        "pslv_c25_coast",
        "burnout_state.r_m",
        "burnout_state.r_m: expected a vector of exactly 3 numbers [x, y, z] "
        "(got [-1045199.773, 6431659.484])",
    ),
    "unknown_chain": (
        "pslv_c25_coast",
        "extrapolation.chains",
        "extrapolation.chains[3]: expected one of the scenario's navigation chains ins, gains, "
        "truth_start (got 'gps')",
    ),
    "kalpana_two_injection_forms": (
        "kalpana1_launch_window",
        "injection.elements",
        "injection: expected exactly one of [injection.earth_fixed], [injection.elements], "
        "[injection.state] (got ['earth_fixed', 'elements'])",
    ),
    "kalpana_unknown_constraint_in_window": (
        "kalpana1_launch_window",
        "alternative_windows[0].constraints[3]",
        "alternative_windows[0].constraints[3]: expected one of the scenario's constraints "
        "min_es_data, max_eclipse, min_alt_at_es_start, es_start_after_injection, "
        "open_es_start_by_140, close_es_start_from_105, es_data_100_to_135, chord_18_6_to_22_8 "
        "(got 'no_such_rule')",
    ),
    "kalpana_case_without_time": (
        "kalpana1_launch_window",
        "cases[0].injection_utc",
        "cases[0].injection_utc: expected either injection_utc, or launch_date and edge (got None)",
    ),
    "pslv_window_span_and_days": (
        "pslv_c25_window",
        "days",
        "window: expected exactly one of [window] and [[days]] (got ['window', 'days'])",
    ),
    "pslv_window_unknown_event": (
        "pslv_c25_window",
        "ships.terminals[1].events[0]",
        "ships.terminals[1].events[0]: expected one of 'ignition', 'separation' (got 'apogee')",
    ),
    "pslv_window_negative_apogee": (
        "pslv_c25_window",
        "burn.target_apogee_height_km",
        "burn.target_apogee_height_km: expected a number > 0 (got -23500.0)",
    ),
}
BAD_FIXTURES = sorted(BAD_DIR.glob("*.toml"))

STATION_IDS = [
    "SHAR",
    "PORT_BLAIR",
    "BRUNEI",
    "BIAK",
    "CUIABA",
    "ALCANTARA",
    "SHIP_FIJI",
    "OP1",
    "OP2",
]


def _variant(tmp_path: Path, scenario_path: Path, old: str, new: str) -> Path:
    """A copy of the default scenario with one text replacement."""
    text = scenario_path.read_text(encoding="utf-8")
    assert old in text, old
    path = tmp_path / "variant.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def _error(path: Path | str) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    return message


# --- the default -------------------------------------------------------------------------------


def test_default_path_is_the_bundled_file(scenario_path: Path) -> None:
    assert DEFAULT_SCENARIO_PATH == scenario_path.resolve()
    assert DEFAULT_SCENARIO_PATH.is_file()


def test_default_loads_with_the_toml_values(scenario_path: Path) -> None:
    sc = load_scenario(scenario_path)
    assert isinstance(sc, Scenario)
    assert sc.path == scenario_path
    assert sc.schema_version == 1
    assert sc.study == "pslv_coast"
    assert sc.name == "pslv_c25_coast"
    assert sc.description.startswith("PSLV-C25 / MOM long coast")
    assert sc.seed == 20131105

    assert sc.epoch.liftoff_utc == datetime(2013, 11, 5, 9, 8, tzinfo=UTC)
    assert sc.epoch.liftoff_utc.utcoffset().total_seconds() == 0
    assert sc.epoch.liftoff_utc_ns == 1383642480 * 10**9
    assert sc.epoch.sidereal_angle == "gmst"

    assert sc.constants.mu_m3_s2 == 3.986004418e14
    assert sc.constants.equatorial_radius_m == 6378137.0
    assert sc.constants.inverse_flattening == 298.257223563
    assert sc.constants.j2 == 1.08262668e-3
    assert sc.constants.earth_rate_rad_s == 7.292115e-5

    assert (sc.coast.start_s, sc.coast.end_s, sc.coast.sample_rate_hz) == (405.0, 2005.0, 10.0)
    assert sc.burnout_state.frame == "ecef"
    assert sc.burnout_state.r_m == (-1045199.773, 6431659.484, 901776.085)
    assert sc.burnout_state.v_m_s == (-6912.973497, -796.564915, -2331.181843)

    assert sc.dynamics.j2 is True and sc.dynamics.drag is True
    assert sc.dynamics.atmosphere == "vallado_exponential"
    assert sc.dynamics.ballistic_coefficient_m2_kg == 2.3118644e-3
    assert (sc.dynamics.rtol, sc.dynamics.atol_m) == (1e-12, 1e-6)

    assert list(sc.navigation) == ["ins", "gains"]
    assert sc.navigation["ins"].position_sigma_m == 200.0
    assert sc.navigation["gains"].velocity_sigma_m_s == 0.05

    assert sc.extrapolation.step_s == 0.1
    assert sc.extrapolation.chains == ["ins", "gains", "truth_start"]
    assert sc.extrapolation.models == ["two_body", "j2"]
    assert (sc.visibility.mask_deg, sc.visibility.refraction) == (0.0, "none")
    assert sc.visibility.edge_tolerance_s == 0.01
    assert sc.pointing.stations == ["SHIP_FIJI", "OP1"]
    assert (sc.pointing.dish_diameter_m, sc.pointing.frequency_mhz) == (4.6, 2250.0)

    assert [(e.code, e.t_s, e.critical) for e in sc.events] == [
        ("PS3_BURNOUT", 405.0, False),
        ("PS4_IGNITION", 2005.0, True),
    ]
    assert len(sc.stations) == 9
    assert [s.id for s in sc.stations] == STATION_IDS
    fiji = sc.station("SHIP_FIJI")
    assert (fiji.kind, fiji.lat_deg, fiji.lon_deg, fiji.height_m) == ("ship", -18.5, 179.0, 20.0)
    assert fiji.mask_deg is None and fiji.track is None
    assert sc.station("CUIABA").name == "Cuiabá (standby, stored data)"
    assert sc.station("OP1").lon_deg == -157.0


def test_sha256_is_of_the_file_bytes(scenario_path: Path) -> None:
    sc = load_scenario(str(scenario_path))
    assert sc.sha256 == hashlib.sha256(scenario_path.read_bytes()).hexdigest()
    assert sc.path == scenario_path


def test_models_are_frozen(scenario_path: Path) -> None:
    sc = load_scenario(scenario_path)
    with pytest.raises(pydantic.ValidationError):
        sc.seed = 1  # type: ignore[misc]
    with pytest.raises(pydantic.ValidationError):
        sc.coast.end_s = 1.0  # type: ignore[misc]


def test_with_seed(scenario_path: Path) -> None:
    sc = load_scenario(scenario_path)
    other = sc.with_seed(7)
    assert other.seed == 7 and sc.seed == 20131105
    assert other.path == sc.path and other.sha256 == sc.sha256
    assert other.model_dump(exclude={"seed"}) == sc.model_dump(exclude={"seed"})
    assert sc.with_seed(0).seed == 0
    for bad in (-1, True, 1.5, "3"):
        with pytest.raises(ScenarioError, match=r"seed: expected an integer >= 0"):
            sc.with_seed(bad)  # type: ignore[arg-type]


def test_unknown_station_lookup_is_a_scenario_error(scenario_path: Path) -> None:
    sc = load_scenario(scenario_path)
    with pytest.raises(ScenarioError, match=r"NOWHERE.*expected one of SHAR, PORT_BLAIR"):
        sc.station("NOWHERE")


# --- accepted variants ---------------------------------------------------------------------------

SHIP_WITH_TRACK = """height_m = 20.0
mask_deg = 5

[[stations.track]]
t_s = 0
lat_deg = -18.5
lon_deg = 350.0

[[stations.track]]
t_s = 3600.0
lat_deg = -18.4
lon_deg = 179.5
height_m = 15

[[stations]]
id = "OP1\""""


def test_moving_ship_track_validates(tmp_path: Path, scenario_path: Path) -> None:
    path = _variant(
        tmp_path, scenario_path, 'height_m = 20.0\n\n[[stations]]\nid = "OP1"', (SHIP_WITH_TRACK)
    )
    fiji = load_scenario(path).station("SHIP_FIJI")
    assert fiji.mask_deg == 5.0
    assert fiji.track is not None and len(fiji.track) == 2
    first, second = fiji.track
    assert (first.t_s, first.lat_deg, first.lon_deg, first.height_m) == (0.0, -18.5, -10.0, None)
    assert (second.t_s, second.lon_deg, second.height_m) == (3600.0, 179.5, 15.0)


def test_track_must_increase_and_have_two_points(tmp_path: Path, scenario_path: Path) -> None:
    old = 'height_m = 20.0\n\n[[stations]]\nid = "OP1"'
    path = _variant(tmp_path, scenario_path, old, SHIP_WITH_TRACK.replace("3600.0", "-1.0"))
    message = _error(path)
    assert "stations[6].track[1].t_s: expected a time after track[0].t_s = 0.0 s" in message
    one_point = SHIP_WITH_TRACK.split("[[stations.track]]\nt_s = 3600.0")[0] + (
        '[[stations]]\nid = "OP1"'
    )
    assert "stations[6].track: expected a list of at least 2" in _error(
        _variant(tmp_path, scenario_path, old, one_point)
    )


def test_ground_station_cannot_have_a_track(tmp_path: Path, scenario_path: Path) -> None:
    track = "track = [{t_s = 0, lat_deg = 0, lon_deg = 0}, {t_s = 1, lat_deg = 0, lon_deg = 0}]"
    path = _variant(tmp_path, scenario_path, "lat_deg = 13.720", track + "\nlat_deg = 13.720")
    assert "stations[0].kind: expected 'ship' for a station with a track" in _error(path)


def test_longitude_is_normalised_and_ints_are_floats(tmp_path: Path, scenario_path: Path) -> None:
    text = 'lat_deg = -17.50\nlon_deg = 203\nheight_m = 20\n\n[[stations]]\nid = "OP2"'
    old = 'lat_deg = -17.50\nlon_deg = -157.00\nheight_m = 20.0\n\n[[stations]]\nid = "OP2"'
    op1 = load_scenario(_variant(tmp_path, scenario_path, old, text)).station("OP1")
    assert op1.lon_deg == -157.0 and isinstance(op1.lon_deg, float)
    assert op1.height_m == 20.0 and isinstance(op1.height_m, float)


@pytest.mark.parametrize(
    "value",
    ['"2013-11-05T09:08:00+00:00"', "2013-11-05T09:08:00Z", '"2013-11-05T09:08:00.000Z"'],
)
def test_liftoff_accepts_utc_forms(tmp_path: Path, scenario_path: Path, value: str) -> None:
    old = 'liftoff_utc = "2013-11-05T09:08:00Z"'
    sc = load_scenario(_variant(tmp_path, scenario_path, old, f"liftoff_utc = {value}"))
    assert sc.epoch.liftoff_utc_ns == 1383642480 * 10**9
    assert sc.epoch.liftoff_utc.tzinfo is UTC


@pytest.mark.parametrize(
    "value", ['"2013-11-05T09:08:00"', '"2013-11-05T14:38:00+05:30"', "2013-11-05", "1383642480"]
)
def test_liftoff_rejects_non_utc(tmp_path: Path, scenario_path: Path, value: str) -> None:
    old = 'liftoff_utc = "2013-11-05T09:08:00Z"'
    message = _error(_variant(tmp_path, scenario_path, old, f"liftoff_utc = {value}"))
    assert ": epoch.liftoff_utc: expected an ISO 8601 UTC time" in message


# --- rejected files ------------------------------------------------------------------------------


def test_every_bad_fixture_has_an_expectation() -> None:
    assert {p.stem for p in BAD_FIXTURES} == set(BAD)


@pytest.mark.parametrize("path", BAD_FIXTURES, ids=lambda p: p.stem)
def test_bad_fixture_is_one_clear_line(path: Path) -> None:
    shown = str(path)
    assert _error(shown) == f"{shown}: {BAD[path.stem][2]}"


def _differences(a: Any, b: Any, at: str = "") -> list[str]:
    """Where two TOML values differ: dotted keys, ``[i]`` for array items; an array of another
    length, a key on one side only or a value of another type or value differs as a whole."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(a.keys() | b.keys()):
            where = f"{at}.{key}" if at else key
            out += _differences(a[key], b[key], where) if key in a and key in b else [where]
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in _differences(x, y, f"{at}[{i}]")
        ]
    return [] if type(a) is type(b) and a == b else [at]


def test_differences_finds_each_kind_of_change() -> None:
    base = {"a": 1.0, "t": {"x": [1, 2], "y": "s"}, "l": [{"k": 1}, {"k": 2}]}
    assert _differences(base, base) == []
    assert _differences(base, {**base, "a": 1}) == ["a"]  # int is not float
    assert _differences(base, {**base, "t": {"x": [1, 2]}}) == ["t.y"]
    assert _differences(base, {**base, "t": {"x": [1], "y": "s"}}) == ["t.x"]
    assert _differences(base, {**base, "l": [{"k": 1}, {"k": 3}]}) == ["l[1].k"]
    assert _differences(base, {**base, "new": 0}) == ["new"]


GOOD_FIXTURES = [p for p in BAD_FIXTURES if BAD[p.stem][1] is not None]


@pytest.mark.parametrize("path", GOOD_FIXTURES, ids=lambda p: p.stem)
def test_bad_fixture_is_its_base_with_one_defect(path: Path) -> None:
    """What the schema sees (the fixture merged over the scenario it extends) differs from that
    valid scenario in exactly the place the fixture is named for."""
    base_stem, defect, _ = BAD[path.stem]
    base = SCENARIOS / f"{base_stem}.toml"
    assert tomllib.loads(path.read_text(encoding="utf-8"))["extends"] == f"../{base.name}"
    load_scenario(base)  # valid: whatever fails is the fixture's own
    fixture_table, _ = read_scenario_table(path)
    base_table, _ = read_scenario_table(base)
    assert _differences(base_table, fixture_table) == [defect]


def test_not_toml_is_the_default_but_a_bracket(tmp_path: Path, scenario_path: Path) -> None:
    """The one fixture that cannot be merged: with its header's bracket closed it is the default
    scenario exactly (its extends made absolute, as it is read from elsewhere)."""
    (path,) = [p for p in BAD_FIXTURES if BAD[p.stem][1] is None]
    text = path.read_text(encoding="utf-8")
    assert text.count("[dynamics\n") == 1
    repaired = tmp_path / "repaired.toml"
    repaired.write_text(
        text.replace("[dynamics\n", "[dynamics]\n").replace(
            '"../pslv_c25_coast.toml"', f'"{scenario_path.resolve()}"'
        ),
        encoding="utf-8",
    )
    assert (
        _differences(read_scenario_table(scenario_path)[0], read_scenario_table(repaired)[0]) == []
    )


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            "rtol = 1e-12",
            "rtol = 1e-2",
            "dynamics.rtol: expected a number > 0 and < 0.001 (got 0.01)",
        ),
        ("j2 = true", 'j2 = "yes"', "dynamics.j2: expected true or false (got 'yes')"),
        ('frame = "ecef"', 'frame = "ecl"', "burnout_state.frame: expected one of 'ecef', 'eci'"),
        (
            'study = "pslv_coast"',
            'study = "x"',
            "study: expected one of 'pslv_coast', 'kalpana1_window', 'pslv_window', "
            "'orbit_tracking' (got 'x')",
        ),
        ("seed = 20131105", "seed = 1.0", "seed: expected an integer >= 0 (got 1.0)"),
        ("mask_deg = 0.0", "mask_deg = 91", "visibility.mask_deg: expected an elevation mask in"),
        ("mu_m3_s2 = 3.986004418e14", "mu_m3_s2 = inf", "constants.mu_m3_s2: expected a finite"),
        (
            'models = ["two_body", "j2"]',
            "models = []",
            "extrapolation.models: expected a non-empty",
        ),
        ('chains = ["ins", "gains", "truth_start"]', 'chains = ["ins", "ins"]', "chains[1]:"),
        ('id = "OP2"', 'id = "op2"', "stations[8].id: expected a station id"),
        ("seed = 20131105", "seed = 1\n[foo]", "foo: unknown key; expected one of schema_version,"),
    ],
)
def test_messages(tmp_path: Path, scenario_path: Path, old: str, new: str, expected: str) -> None:
    assert expected in _error(_variant(tmp_path, scenario_path, old, new))


def test_several_errors_report_the_first_and_a_count(tmp_path: Path, scenario_path: Path) -> None:
    path = _variant(tmp_path, scenario_path, "seed = 20131105", "seed = -1\nfoo = 1")
    message = _error(path)
    assert ": seed: expected an integer >= 0 (got -1) (+" in message
    assert message.endswith("more error)") or message.endswith("more errors)")


def test_long_values_are_shortened(tmp_path: Path, scenario_path: Path) -> None:
    path = _variant(tmp_path, scenario_path, "end_s = 2005.0", f'end_s = "{"9" * 500}"')
    message = _error(path)
    assert "coast.end_s: expected a number (got '999" in message
    assert "..." in message and len(message) < 200


def test_nonexistent_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    assert _error(path) == f"{path}: cannot read scenario: No such file or directory"


def test_directory(tmp_path: Path) -> None:
    message = _error(tmp_path)
    assert message.startswith(f"{tmp_path}: cannot read scenario: ")


def test_invalid_utf8(tmp_path: Path, scenario_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(scenario_path.read_bytes().replace(b"Cuiab\xc3\xa1", b"Cuiab\xe1"))
    assert _error(path).startswith(f"{path}: cannot read scenario: not UTF-8 text (byte 0xe1")

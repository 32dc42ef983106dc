"""Issue #12: hostile scenario input and replay options give one line and exit 2, before any
work: each case the fuzzing session found is a named test here, and each new bound has a value
just inside (accepted) and one just outside (refused)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ops_replay.cli import main
from ops_replay.errors import MAX_MESSAGE_CHARS, UserError
from ops_replay.products.summary import non_finite_keys

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
COAST = SCENARIOS / "pslv_c25_coast.toml"
WINDOW = SCENARIOS / "pslv_c25_window.toml"
KALPANA = SCENARIOS / "kalpana1_launch_window.toml"


def _variant(tmp_path: Path, base: Path, old: str, new: str, name: str = "variant") -> Path:
    text = base.read_text(encoding="utf-8")
    assert text.count(old) >= 1, old
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], *parts: str) -> str:
    """``argv`` exits 2 with exactly one stderr line containing every part, no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


def _valid(capsys: pytest.CaptureFixture[str], path: Path) -> None:
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err
    capsys.readouterr()


# --- files and extends ---------------------------------------------------------------------


def test_extends_with_a_nul_byte(tmp_path, capsys) -> None:
    path = tmp_path / "nul.toml"
    path.write_text('extends = "a\\u0000b.toml"\n')
    _refused(capsys, ["validate", str(path)], str(path), "extends", "NUL")


def test_extends_dev_zero_is_refused_before_reading(tmp_path, capsys) -> None:
    path = tmp_path / "zero.toml"
    path.write_text('extends = "/dev/zero"\n')
    _refused(capsys, ["validate", str(path)], str(path), "extends: expected a file inside")


def test_validate_dev_zero_is_not_a_regular_file(capsys) -> None:
    _refused(capsys, ["validate", "/dev/zero"], "/dev/zero", "expected a regular file")


def test_a_file_over_1_mib_is_refused(tmp_path, capsys) -> None:
    path = tmp_path / "big.toml"
    path.write_bytes(b"# " + b"x" * (1024 * 1024) + b"\n")
    _refused(capsys, ["validate", str(path)], str(path), "at most 1048576 bytes")


def test_a_file_of_1_mib_is_read(tmp_path, capsys) -> None:
    text = COAST.read_bytes()
    path = tmp_path / "padded.toml"
    path.write_bytes(text + b"#" * (1024 * 1024 - len(text) - 1) + b"\n")
    assert path.stat().st_size == 1024 * 1024
    _valid(capsys, path)


def test_extends_escaping_the_scenario_folder(tmp_path, capsys) -> None:
    inner = tmp_path / "inner"
    inner.mkdir()
    (tmp_path / "outside.toml").write_text(COAST.read_text())
    path = inner / "v.toml"
    path.write_text('extends = "../outside.toml"\n')
    _refused(capsys, ["validate", str(path)], str(path), "extends: expected a file inside")


def test_extends_an_absolute_path_outside(tmp_path, capsys) -> None:
    path = tmp_path / "v.toml"
    path.write_text('extends = "/etc/hostname"\n')
    _refused(capsys, ["validate", str(path)], str(path), "extends: expected a file inside")


def test_extends_inside_the_folder_and_the_bundled_tree(tmp_path, capsys) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.toml").write_text(f'extends = "{COAST}"\n')
    path = tmp_path / "v.toml"
    path.write_text('extends = "sub/base.toml"\nname = "v"\n')
    _valid(capsys, path)
    for training in sorted((SCENARIOS / "training").glob("*.toml")):
        _valid(capsys, training)  # ../pslv_c25_coast.toml: inside scenarios/


def test_an_extends_cycle_is_named(tmp_path, capsys) -> None:
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    _refused(capsys, ["validate", str(tmp_path / "a.toml")], "b.toml", "cycle", "a.toml -> b.toml")


# --- sizes ------------------------------------------------------------------------------------


def test_window_last_date_9999_is_refused(tmp_path, capsys) -> None:
    path = _variant(tmp_path, WINDOW, 'last_date = "2013-11-19"', 'last_date = "9999-12-31"')
    _refused(capsys, ["validate", str(path)], str(path), "window.last_date", "2200-12-31")


def test_window_30_days_inside_31_outside(tmp_path, capsys) -> None:
    # 2013-10-28 + 29 days = 2013-11-26: 30 days (x 32,630 cells = 978,900 cells x days).
    # (366 days had been accepted, and a run of them took over 4 minutes.)
    _valid(
        capsys, _variant(tmp_path, WINDOW, 'last_date = "2013-11-19"', 'last_date = "2013-11-26"')
    )
    outside = _variant(tmp_path, WINDOW, 'last_date = "2013-11-19"', 'last_date = "2013-11-27"')
    _refused(capsys, ["validate", str(outside)], "window.last_date", "at most 30 launch days")


def test_window_cells_times_days_inside_and_outside(tmp_path, capsys) -> None:
    # 23 days x the cells of both boxes <= 1,000,000 (bundled, 0.15 deg: 750,490): 0.1301 deg
    # gives 998,829, 0.13 deg 1,000,355. (1,500,000 had been an untimed estimate.)
    _valid(capsys, _variant(tmp_path, WINDOW, "grid_step_deg = 0.15", "grid_step_deg = 0.1301"))
    path = _variant(tmp_path, WINDOW, "grid_step_deg = 0.15", "grid_step_deg = 0.13 ")
    _refused(capsys, ["validate", str(path)], "ships.grid_step_deg", "1,000,000 grid cells x")


def test_window_trajectory_samples_count_from_burn_out(tmp_path, capsys) -> None:
    """The trajectory is sampled from burn-out (405 s), not from the ignition search (1700 s):
    23 days x (2625 + 900 - 405) s / step <= 1,000,000 samples. A 0.009125 s step had passed a
    per-day count from 1700 s (200,000) and made 342,000 samples a day."""
    _valid(capsys, _variant(tmp_path, WINDOW, "sample_step_s = 1.0 ", "sample_step_s = 0.0718 "))
    path = _variant(tmp_path, WINDOW, "sample_step_s = 1.0 ", "sample_step_s = 0.0717 ")
    _refused(capsys, ["validate", str(path)], "burn.sample_step_s", "trajectory samples")
    path = _variant(tmp_path, WINDOW, "sample_step_s = 1.0 ", "sample_step_s = 0.009125 ")
    _refused(capsys, ["validate", str(path)], "burn.sample_step_s", "1,000,000")


def test_window_event_samples_inside_and_outside(tmp_path, capsys) -> None:
    """±900 s around each event at 0.01 s (the step's old floor) had needed 1.9 GB."""
    _valid(capsys, _variant(tmp_path, WINDOW, "sample_step_s = 4.0", "sample_step_s = 2.0"))
    path = _variant(tmp_path, WINDOW, "sample_step_s = 4.0", "sample_step_s = 1.99")
    _refused(capsys, ["validate", str(path)], "ships.sample_step_s", "at most 901 samples")
    path = _variant(tmp_path, WINDOW, "sample_step_s = 4.0", "sample_step_s = 0.01")
    _refused(capsys, ["validate", str(path)], "ships.sample_step_s", "at most 901 samples")


def test_extrapolation_step_1e_9_s(tmp_path, capsys) -> None:
    path = _variant(tmp_path, COAST, "step_s = 0.1", "step_s = 1e-9")
    _refused(capsys, ["validate", str(path)], str(path), "extrapolation.step_s", "100,000")


def test_extrapolation_step_just_inside_and_outside(tmp_path, capsys) -> None:
    # the coast spans 1600 s: 100,000 steps at 1.6e-2 s
    _valid(capsys, _variant(tmp_path, COAST, "step_s = 0.1", "step_s = 1.6e-2"))
    path = _variant(tmp_path, COAST, "step_s = 0.1", "step_s = 1.599e-2")
    _refused(capsys, ["validate", str(path)], "extrapolation.step_s")


def test_sample_rate_1000_hz(tmp_path, capsys) -> None:
    """1000 Hz on the fuzz suite's 200 s coast ran 37 s (100 Hz: 8 s); 1e6 Hz ran out of
    memory before the bounds."""
    for rate in ("1e6", "1000.0"):
        path = _variant(tmp_path, COAST, "sample_rate_hz = 10.0", f"sample_rate_hz = {rate}")
        _refused(capsys, ["validate", str(path)], str(path), "coast.sample_rate_hz", "100 Hz")


def test_sample_rate_18_75_hz_inside_18_8_outside(tmp_path, capsys) -> None:
    # 1600 s x 18.75 Hz = 30,000 samples
    _valid(capsys, _variant(tmp_path, COAST, "sample_rate_hz = 10.0", "sample_rate_hz = 18.75"))
    path = _variant(tmp_path, COAST, "sample_rate_hz = 10.0", "sample_rate_hz = 18.8")
    _refused(capsys, ["validate", str(path)], "coast.sample_rate_hz", "30,000 samples")


def test_a_one_day_coast_is_refused(tmp_path, capsys) -> None:
    """end_s = 86400 s (a flight time inside its bound) is 860,000 samples at 10 Hz: the run
    had not ended in 4 minutes."""
    path = _variant(tmp_path, COAST, "end_s = 2005.0", "end_s = 86400.0")
    _refused(capsys, ["validate", str(path)], "coast.sample_rate_hz", "30,000 samples")


def test_kalpana_candidate_step_1e_6_min(tmp_path, capsys) -> None:
    path = _variant(tmp_path, KALPANA, "candidate_step_min = 4.0", "candidate_step_min = 1e-6")
    _refused(capsys, ["validate", str(path)], str(path), "year_scan.candidate_step_min", "100,000")


def test_kalpana_candidates_just_inside_and_outside(tmp_path, capsys) -> None:
    # 365 days x (360 / step + 1) <= 100,000: step 1.32 min inside (then the sensor samples
    # blame the sensor step), 1.31 outside
    path = _variant(tmp_path, KALPANA, "candidate_step_min = 4.0", "candidate_step_min = 1.32")
    _refused(capsys, ["validate", str(path)], "sensor.step_s", "Earth-sensor samples")
    path = _variant(tmp_path, KALPANA, "candidate_step_min = 4.0", "candidate_step_min = 1.31")
    _refused(capsys, ["validate", str(path)], "year_scan.candidate_step_min", "100,000")


def test_kalpana_sensor_samples_inside_and_outside(tmp_path, capsys) -> None:
    """33,215 candidates x (period 37,924.6 s + 2 x 105 min) / step <= 40,000,000: step
    41.96 s inside, 41.9 s outside; a 1 s step had run 23 CPU-s in 955 MB on 31 days."""
    _valid(capsys, _variant(tmp_path, KALPANA, "step_s = 60.0 ", "step_s = 41.96 "))
    for step in ("41.9", "1.0"):
        path = _variant(tmp_path, KALPANA, "step_s = 60.0 ", f"step_s = {step} ")
        _refused(capsys, ["validate", str(path)], "sensor.step_s", "40,000,000 Earth-sensor")


def test_kalpana_apogee_beyond_100000_km(tmp_path, capsys) -> None:
    """1,000,000 km had been accepted; its year scan needed 1.5 GB. At 100,000 km (inside) the
    year scan's samples then blame the sensor step (a 34 h period)."""
    old = "apogee_radius_km = 42164.0"
    path = _variant(tmp_path, KALPANA, old, "apogee_radius_km = 100000.0")
    _refused(capsys, ["validate", str(path)], "sensor.step_s", "orbital period 34.0 h")
    path = _variant(tmp_path, KALPANA, old, "apogee_radius_km = 100000.1")
    _refused(capsys, ["validate", str(path)], "apogee_radius_km", "100000 km")


def test_window_lon_max_90_deg(tmp_path, capsys) -> None:
    path = _variant(tmp_path, WINDOW, "lon_max_deg = -150.0", "lon_max_deg = 90.0")
    _refused(
        capsys, ["validate", str(path)], str(path), "ships.terminals[0].lon_max_deg", "grid cells"
    )


def test_a_list_of_100000_items_is_refused_in_a_short_line(tmp_path, capsys) -> None:
    items = ", ".join(['"SHAR"'] * 100_000)
    path = _variant(tmp_path, COAST, 'stations = ["SHIP_FIJI", "OP1"]', f"stations = [{items}]")
    line = _refused(capsys, ["validate", str(path)], "pointing.stations")
    assert len(line) <= MAX_MESSAGE_CHARS + 60


# --- physics ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("base", "old", "new", "field"),
    [
        (
            COAST,
            "ballistic_coefficient_m2_kg = 2.3118644e-3",
            "ballistic_coefficient_m2_kg = 1e308",
            "dynamics.ballistic_coefficient_m2_kg",
        ),
        (
            COAST,
            "v_m_s = [-6912.973497, -796.564915, -2331.181843]",
            "v_m_s = [0, 0, 0]",
            "burnout_state.v_m_s",
        ),
        (WINDOW, "mu_m3_s2 = 3.986004418e14", "mu_m3_s2 = 1e308", "constants.mu_m3_s2"),
        (COAST, "sigma_range_m = ", "sigma_range_m = 1e-300 #", "tracking.sigma_range_m"),
        (COAST, "sigma_az_mrad = ", "sigma_az_mrad = 1e-300 #", "tracking.sigma_az_mrad"),
        (
            COAST,
            "init_velocity_sigma_m_s = ",
            "init_velocity_sigma_m_s = 1e-300 #",
            "tracking.init_velocity_sigma_m_s",
        ),
        (KALPANA, "mu_m3_s2 = 3.986004418e14", "mu_m3_s2 = 1e-300", "constants.mu_m3_s2"),
        (KALPANA, 'start_date = "2002-01-01"', 'start_date = "2262-04-12"', "year_scan.start_date"),
        (
            COAST,
            'liftoff_utc = "2013-11-05T09:08:00Z"',
            'liftoff_utc = "2262-04-12T00:00:00Z"',
            "epoch.liftoff_utc",
        ),
    ],
    ids=[
        "ballistic_coefficient_1e308",
        "v_zero",
        "window_mu_1e308",
        "sigma_range_1e-300_m",
        "sigma_az_1e-300_mrad",
        "init_velocity_sigma_1e-300_m_s",
        "kalpana_mu_1e-300",
        "kalpana_date_2262",
        "coast_liftoff_2262",
    ],
)
def test_physics_that_cannot_run_is_refused_by_validate(
    tmp_path, capsys, base: Path, old: str, new: str, field: str
) -> None:
    path = _variant(tmp_path, base, old, new)
    _refused(capsys, ["validate", str(path)], str(path), field, "expected")


@pytest.mark.parametrize(
    ("old", "inside", "outside", "field"),
    [
        (
            "sigma_range_m = ",
            "sigma_range_m = 1e-6 #",
            "sigma_range_m = 0.99e-6 #",
            "tracking.sigma_range_m",
        ),
        (
            "ballistic_coefficient_m2_kg = 2.3118644e-3",
            "ballistic_coefficient_m2_kg = 1.0",
            "ballistic_coefficient_m2_kg = 1.0001",
            "dynamics.ballistic_coefficient_m2_kg",
        ),
        (
            "mu_m3_s2 = 3.986004418e14",
            "mu_m3_s2 = 3.9e14",
            "mu_m3_s2 = 3.89e14",
            "constants.mu_m3_s2",
        ),
        ("j2 = 1.08262668e-3", "j2 = 2e-3", "j2 = 2.01e-3", "constants.j2"),
        (
            "v_m_s = [-6912.973497, -796.564915, -2331.181843]",
            "v_m_s = [100.0, 0, 0]",
            "v_m_s = [99.9, 0, 0]",
            "burnout_state.v_m_s",
        ),
        (
            "v_m_s = [-6912.973497, -796.564915, -2331.181843]",
            "v_m_s = [20000.0, 0, 0]",
            "v_m_s = [20000.1, 0, 0]",
            "burnout_state.v_m_s",
        ),
        (
            "r_m = [-1045199.773, 6431659.484, 901776.085]",
            "r_m = [0, 0, 6356752.0]",
            "r_m = [0, 0, 6356751.0]",
            "burnout_state.r_m",
        ),
        (
            'liftoff_utc = "2013-11-05T09:08:00Z"',
            'liftoff_utc = "2200-12-31T23:59:59Z"',
            'liftoff_utc = "2201-01-01T00:00:00Z"',
            "epoch.liftoff_utc",
        ),
        (
            'liftoff_utc = "2013-11-05T09:08:00Z"',
            'liftoff_utc = "1900-01-01T00:00:00Z"',
            'liftoff_utc = "1899-12-31T23:59:59Z"',
            "epoch.liftoff_utc",
        ),
    ],
    ids=[
        "sigma_floor_1e-6_m",
        "ballistic_1_m2_kg",
        "mu_3.9e14_m3_s2",
        "j2_2e-3",
        "speed_100_m_s",
        "speed_20_km_s",
        "radius_polar_m",
        "year_2200",
        "year_1900",
    ],
)
def test_a_bound_just_inside_and_just_outside(
    tmp_path, capsys, old: str, inside: str, outside: str, field: str
) -> None:
    _valid(capsys, _variant(tmp_path, COAST, old, inside, "inside"))
    path = _variant(tmp_path, COAST, old, outside, "outside")
    _refused(capsys, ["validate", str(path)], str(path), field)


def test_fault_size_sigma_1e308(tmp_path, capsys) -> None:
    path = tmp_path / "f.toml"
    path.write_text(
        f'extends = "{COAST}"\n[[faults]]\nkind = "outlier_burst"\nstart_s = 1000.0\n'
        'station = "OP1"\nfraction = 0.5\nsize_sigma = 1e308\n'
    )
    _refused(capsys, ["validate", str(path)], "faults[0].size_sigma", "1000")


def test_the_seed_is_an_int64(tmp_path, capsys) -> None:
    _refused(capsys, ["run", "--seed", str(2**64), "--out", str(tmp_path)], "seed", "2**63 - 1")
    inside = _variant(tmp_path, COAST, "seed = 20131105", f"seed = {2**63 - 1}", "inside")
    _valid(capsys, inside)


# --- run-time numeric failures and the summary ------------------------------------------------


def test_a_numeric_failure_in_the_build_is_one_line(tmp_path, capsys, monkeypatch) -> None:
    import numpy as np

    from ops_replay import studies

    def build(sc, progress=None):
        raise np.linalg.LinAlgError("Singular matrix")

    study = studies.STUDIES["pslv_coast"]
    real = study.load
    monkeypatch.setattr(
        type(study), "load", lambda self, part: build if part == "build" else real(part)
    )
    _refused(capsys, ["run", str(COAST), "--out", str(tmp_path), "--quiet"], str(COAST), "inverted")
    assert not (tmp_path / "pslv_c25_coast.rrd").exists()


SHORT_WINDOW = (  # tests/fuzz/short_window.toml: three days, a 0.5° grid
    f'extends = "{WINDOW}"\nname = "short_window"\n[window]\nfirst_date = "2013-11-04"\n'
    'reference_date = "2013-11-05"\nlast_date = "2013-11-06"\n[ships]\ngrid_step_deg = 0.5\n'
)


@pytest.mark.parametrize(
    "burn",
    ["thrust_n = 1e-9", "isp_s = 1e-9", "target_apogee_height_km = 1e-9"],
    ids=["thrust_1e-9", "isp_1e-9", "apogee_1e-9"],
)
def test_a_window_burn_that_cannot_be_flown_is_one_line(tmp_path, capsys, burn) -> None:
    """Found by running scenarios at their bounds (tests/fuzz/test_fuzz_bounds.py): values
    inside every bound whose burn misses its target (or starts past it) had been a traceback
    (ValueError from the burn's integration) in `run`."""
    path = tmp_path / "burn.toml"
    path.write_text(SHORT_WINDOW + f"[burn]\n{burn}\n")
    _valid(capsys, path)
    line = _refused(capsys, ["run", str(path), "--out", str(tmp_path / "o"), "--quiet"], str(path))
    assert "burn: 2013-11-04: " in line and "expected a burn" in line, line
    assert not (tmp_path / "o" / "short_window.rrd").exists()


def test_a_gyro_margin_past_the_first_apogee_is_one_line(tmp_path, capsys) -> None:
    """Found by running at the bounds: 1440 min (its bound) before a first apogee 314 min after
    injection left nothing to scan, and numpy's argmax of an empty sequence was a traceback."""
    path = _variant(
        tmp_path,
        KALPANA,
        "gyro_calibration_margin_before_apogee_min = 75.0",
        "gyro_calibration_margin_before_apogee_min = 1440.0",
    )
    _refused(
        capsys,
        ["run", str(path), "--out", str(tmp_path / "o"), "--quiet"],
        str(path),
        "sensor: gyro_calibration_margin_before_apogee_min: expected less than",
        "313.8 min",
    )


def test_non_finite_summary_numbers_are_found() -> None:
    from ops_replay.products.summary import CoastSummary
    from tests.products import samples

    summary = samples.coast_summary()
    assert non_finite_keys(CoastSummary.model_validate(summary)) == []
    summary["filters"]["SHIP_FIJI"]["ekf"]["pos_rms_m"] = math.nan
    assert non_finite_keys(CoastSummary.model_validate(summary)) == [
        "filters.SHIP_FIJI.ekf.pos_rms_m"
    ]


# --- messages ---------------------------------------------------------------------------------


def test_messages_are_capped_and_control_characters_escaped() -> None:
    text = str(UserError("bad \x1b[31mred\x00 " + "x" * 10_000))
    assert "\x1b" not in text and "\\x1b[31mred\\x00" in text
    assert len(text) <= MAX_MESSAGE_CHARS + 40 and text.endswith("more characters cut)")


# --- replay options ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "part"),
    [
        (["--from-s", "nan"], "--from-s"),
        (["--from-s", "1e300"], "--from-s"),
        (["--from-s=-86400.1"], "--from-s"),
        (["--to-s", "86400.1"], "--to-s"),
        (["--speed", "inf"], "--speed"),
        (["--speed", "nan"], "--speed"),
        (["--from-s", "500", "--to-s", "400"], "--to-s: expected a flight time after"),
        (["--from-s", "500", "--to-s", "500"], "--to-s: expected a flight time after"),
    ],
    ids=[
        "from_nan",
        "from_1e300",
        "from_just_below_-1_day",
        "to_just_above_1_day",
        "speed_inf",
        "speed_nan",
        "to_before_from",
        "to_equal_from",
    ],
)
def test_replay_options_are_checked_before_any_work(tmp_path, capsys, argv, part) -> None:
    missing = tmp_path / "missing.mcap"  # never opened: the options fail first
    _refused(capsys, ["replay", str(missing), "--out", str(tmp_path), *argv], part)
    assert list(tmp_path.iterdir()) == []


def test_replay_options_just_inside_reach_the_capture(tmp_path, capsys) -> None:
    missing = tmp_path / "missing.mcap"
    argv = ["--from-s=-86400", "--to-s", "86400", "--speed", "1e6"]
    line = _refused(capsys, ["replay", str(missing), "--out", str(tmp_path), *argv], "missing.mcap")
    assert "--" not in line.split("missing.mcap")[0]

"""Issue #6 part 1: the flight through the PS4 burn to separation in the main run
(``scenarios/pslv_c25_to_separation.toml``): truth, visibility, radar and filters continue
through the burn."""

from __future__ import annotations

import json

import pytest

from ops_replay.cli import main
from ops_replay.scenario import DEFAULT_SCENARIO_PATH
from tests.acceptance.conftest import expectation_failures

FLIGHT = DEFAULT_SCENARIO_PATH.parent / "pslv_c25_to_separation.toml"


@pytest.fixture(scope="module")
def summary(bundled):
    """The flight's ``run`` (CI's scenario loop's, or run once for the session)."""
    return bundled.summary("to_separation")


def test_check_passes(summary):
    """The flight's [expect] bounds hold on its summary (what ``run --check`` checks)."""
    assert expectation_failures(summary, "scenarios/pslv_c25_to_separation.toml") == []


def test_cutoff_orbit(summary):
    b = summary["burn"]
    assert abs(b["t_cutoff_s"] - 2512.8) <= 2.0
    c = b["cutoff"]
    assert abs(c["perigee_height_km"] - 250.0) <= 0.5
    assert abs(c["apogee_height_km"] - 23_500.0) <= 20.0
    assert abs(c["inclination_deg"] - 19.20) <= 0.01
    assert abs(c["argp_deg"] - 282.55) <= 0.05
    assert b["t_separation_s"] == 2625.0


def test_ship_windows_through_the_burn(summary):
    w = summary["visibility"]["by_station"]
    op2, op1 = w["OP2"], w["OP1"]
    assert abs(op2["aos_s"] - 2222.0) <= 5.0
    assert abs(op2["max_el_deg"] - 61.0) <= 0.5 and abs(op2["t_max_el_s"] - 2424.0) <= 2.0
    assert op2["los_truncated"]  # still in view at separation
    assert abs(op1["max_el_deg"] - 44.0) <= 0.5 and abs(op1["t_max_el_s"] - 2056.0) <= 2.0
    assert abs(op1["los_s"] - 2276.0) <= 5.0
    ign, sep = summary["critical_events"]
    assert [s["station"] for s in ign["visible_from"]] == ["OP1"]
    assert abs(ign["visible_from"][0]["el_deg"] - 24.0) < 0.5
    assert "OP2" in [s["station"] for s in sep["visible_from"]]


def test_coast_figures_unchanged_by_the_burn(summary):
    """The coast part is the default scenario's: model sensitivity is still taken at ignition."""
    sens = summary["truth"]["model_sensitivity_at_end_m"]
    assert abs(sens["two_body_vs_truth_m"] - 21.6e3) <= 0.3e3


def test_filters_stay_consistent_through_the_burn(tmp_path):
    assert (
        main(
            [
                "montecarlo",
                str(FLIGHT),
                "--runs",
                "100",
                "--quiet",
                "--check",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    mc = json.loads((tmp_path / "pslv_c25_to_separation" / "montecarlo.json").read_text())
    ekf = mc["filters"]["OP1"]["ekf"]
    for c in ("range", "az", "el"):
        assert ekf["inside_3sigma"][c] >= 0.99
        assert ekf["after_ignition"]["inside_3sigma"][c] >= 0.99
    # lkf_ca has no thrust in its model: its model compensation must cope with the burn, and
    # it does — consistent after ignition by the same χ² criteria as the EKF (the mean NIS and
    # position NEES of a consistent filter are the dimension, 3: Bar-Shalom, Li & Kirubarajan,
    # Estimation with Applications to Tracking and Navigation, 2001, §5.4), with the bands this
    # suite uses for 100-run means (tests/acceptance/test_tracking.py).
    lkf = mc["filters"]["OP1"]["lkf_ca"]["after_ignition"]
    for c in ("range", "az", "el"):
        assert lkf["inside_3sigma"][c] >= 0.99, c
    assert 2.8 <= lkf["nis_mean"] <= 3.2
    assert 2.3 <= lkf["nees_pos_mean"] <= 3.7


def _dispersed_run(tmp_path, thrust_error: float, q_burn: float | None = None) -> dict:
    """The flight with the truth's PS4 thrust off by ``thrust_error`` (the filters keep the
    nominal), EKF only."""
    q = "" if q_burn is None else f"ekf_q_accel_burn_m2_s3 = {q_burn!r}\n"
    path = tmp_path / "dispersed.toml"
    path.write_text(
        f'extends = "{FLIGHT.as_posix()}"\nname = "dispersed"\ndescription = "PS4 thrust off"\n'
        f"[burn]\ntruth_thrust_error_fraction = {thrust_error!r}\n"
        f'[tracking]\nfilters = ["ekf"]\n{q}'
    )
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path)]) == 0
    return json.loads((tmp_path / "dispersed" / "summary.json").read_text())


@pytest.mark.parametrize("thrust_error", [0.01, -0.01])
def test_ekf_covers_a_one_percent_thrust_error(tmp_path, thrust_error):
    """The EKF models the nominal thrust; the truth flies ±1 % off it (a 3σ thrust dispersion):
    the burn's process noise must keep it consistent through the burn."""
    s = _dispersed_run(tmp_path, thrust_error)
    assert s["burn"]["truth_thrust_error_fraction"] == thrust_error
    after = s["filters"]["OP1"]["ekf"]["after_ignition"]
    for c in ("range", "az", "el"):
        assert after["inside_3sigma"][c] >= 0.99
    assert 1.5 <= after["nees_pos_mean"] <= 4.0
    assert 2.6 <= after["nis_mean"] <= 3.4


def test_a_thrust_error_is_felt_with_too_little_burn_noise(tmp_path):
    """The same +1 % with q_burn = 1e-4 m²/s³: the EKF is overconfident (the test above can
    fail, and the dispersion reaches the filter)."""
    after = _dispersed_run(tmp_path, 0.01, q_burn=1e-4)["filters"]["OP1"]["ekf"]["after_ignition"]
    # Outside the consistency bands the test above holds the EKF to (≥ 0.99 inside 3σ; mean
    # position NEES ≤ 4 for 3 dof): the code gave 0.19 and 215 at commit 50deced. The
    # thresholds are chosen, not an authority's: they only need to fail a consistent filter.
    assert after["inside_3sigma"]["range"] < 0.9
    assert after["nees_pos_mean"] > 6.0


def test_extrapolation_errors_are_drawn_over_the_coast_only(summary, bundled):
    """After PS4 ignition the coasting extrapolation is hundreds of km from the powered truth:
    the extrapolation-error views end at ignition and draw nothing after it (their visible
    time range), so the coast's metres stay readable."""
    from ops_replay.sinks.rerun import read as rrd_read

    rrd = bundled("to_separation") / "pslv_c25_to_separation.rrd"
    views = [
        v for v in rrd_read.blueprint_views(rrd) if v["origin"] == "/series/extrapolation_error_m"
    ]
    assert len(views) == 2, views  # two-body and J2
    for v in views:
        assert v["view_range"] == (405.0, summary["burn"]["t_ignition_s"]), v
        assert "to PS4 ignition" in v["name"]

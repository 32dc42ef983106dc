"""Issue #13 §3 acceptance: the default capture's radar streams exported to a CCSDS TDM (and its
telemetry to OEMs), replayed through the same processing, give the filter figures of the MCAP
capture's replay — to the precision the TDM and OEMs are printed with — and a TDM replayed bare
(tracking data alone, no telemetry, no reference) still gives residual and consistency figures.

The authority is the MCAP replay of the same capture (the existing, independently tested path):
the TDM path shares nothing with it before the radar streams but the capture reader."""

from __future__ import annotations

import math

import pytest

# Printed precision (ops_replay.pipeline.tdm_replay.TDM_DIGITS and the OEM writer's digits):
# ranges 1e-9 km = 1 µm, angles 1e-10° = 1.7e-12 rad, the OEM states 1e-9 km = 1 µm and
# 1e-12 km/s = 1e-9 m/s, epochs 1 ns. A filter's figures move by about the input's rounding
# (measured: ≤ 1.4e-7 m in position figures, ≤ 4e-8 relative in the NEES means): the bounds are
# ten times the printed digit, in the figures' own units.
POSITION_M = 1e-5  # 10 µm
VELOCITY_M_S = 1e-6  # ten times the OEM's 1e-9 m/s is below the filters' own rounding: 1 µm/s
RELATIVE = 1e-6  # NIS / NEES means (dimensionless, ≈ 3)

COUNTS = ("samples", "t_first_s", "t_last_s", "rejected", "nees_dof")


def _close(key: str, a, b) -> bool:
    if a is None or b is None:
        return a is b
    if key.endswith("_m"):
        return abs(a - b) <= POSITION_M
    if key.endswith("_m_s"):
        return abs(a - b) <= VELOCITY_M_S
    return math.isclose(a, b, rel_tol=RELATIVE, abs_tol=1e-9)


def test_tdm_replay_gives_the_filter_figures_of_the_mcap_replay(bundled) -> None:
    mcap = bundled.summary("replay")
    tdm = bundled.summary("tdm_replay")
    assert tdm["tdm"]["samples_used"] == {
        st: f["ekf"]["samples"] for st, f in mcap["filters"].items()
    }
    assert tdm["capture"]["has_truth"] and mcap["capture"]["has_truth"]
    assert tdm["filters"].keys() == mcap["filters"].keys()
    compared = 0
    for station, by_filter in mcap["filters"].items():
        for name, fig in by_filter.items():
            got = tdm["filters"][station][name]
            for key in COUNTS:
                assert got[key] == fig[key], (station, name, key)
            assert got["inside_3sigma"] == fig["inside_3sigma"], (station, name)
            for key, value in fig.items():
                if key in COUNTS or key == "inside_3sigma" or isinstance(value, dict):
                    continue
                assert _close(key, got[key], value), (station, name, key, got[key], value)
                compared += 1
    assert compared >= 60  # 2 stations × 3 filters × ≥ 10 figures


def test_tdm_replay_extrapolates_the_exported_telemetry(bundled) -> None:
    mcap = bundled.summary("replay")
    tdm = bundled.summary("tdm_replay")
    ends = {(r["chain"], r["model"]): r for r in mcap["extrapolation"]}
    for row in tdm["extrapolation"]:
        ref = ends[(row["chain"], row["model"])]
        for key in ("start_position_error_m", "err_at_end_m", "max_err_m"):
            assert row[key] == pytest.approx(ref[key], abs=POSITION_M), (row, key)


def test_a_bare_tdm_replay_shows_residuals_and_consistency(bundled) -> None:
    """Tracking data alone: no truth (no error figures, never NaN), the chains extrapolated from
    the nominal burn-out state, and the filters initialised from it rather than from the
    telemetry. Their consistency is the MCAP replay's: after the first seconds the
    initialisation is forgotten, so the pooled NIS means (taken from 30 s after the first
    update) agree to 1 % (measured: to 1e-3 or better). The ungated polar filter's SHIP_FIJI
    NIS of ≈ 14 is the degradation at closest approach the scenario documents, in both."""
    s = bundled.summary("tdm_replay_bare")
    mcap = bundled.summary("replay")
    assert not s["capture"]["has_truth"]
    assert any(n.startswith("nominal:") for n in s["capture"]["chains_missing"])
    assert s["tdm"]["range_is"] == {"SHIP_FIJI": "one_way", "OP1": "one_way"}
    assert s["filters"].keys() == mcap["filters"].keys()
    for station, by_filter in s["filters"].items():
        for name, fig in by_filter.items():
            ref = mcap["filters"][station][name]
            assert fig["samples"] == ref["samples"], (station, name)
            assert fig["pos_rms_m"] is None  # no truth: no error figures, never NaN
            assert fig["nis_mean"] == pytest.approx(ref["nis_mean"], rel=0.01), (station, name)
    assert s["light_time"]["SHIP_FIJI"]["max_range_effect_m"] > 10.0  # stated: ≈ 38 m

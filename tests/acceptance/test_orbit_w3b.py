"""Issue #14 acceptance: the real Eutelsat W3B arc (Orekit's W3B.aer + od_test_W3.in),
converted to a TDM and a scenario at test time and replayed with ``replay FILE.tdm
--scenario S``, against the issue's bounds and Orekit's least-squares solution.

``.ci/run`` converts and replays into ``$OPS_REPLAY_TEST_OUTPUTS/w3b`` (its W3B stage); these
tests read that when it is there (the scenario converted again here must hash the same, or the
outputs are stale), else they convert and replay into a temporary folder once per session.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT
from tests.external import external

OREKIT_LS_BIAS_M = {
    "CastleRock": 11274.4,
    "Fucino": 13467.8,
    "Kumsan": 13512.5,
    "Pretoria": 13594.2,
    "Uralla": 13450.2,
}
OREKIT_LS_R0_M = (-40541446.2, -9905357.9, 206777.1)


def _convert(out: Path) -> tuple[Path, Path]:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "w3b_to_tdm", REPO_ROOT / "tools" / "w3b_to_tdm.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.convert(external("tracking", "orekit_W3B", "W3B.aer").parent, out)


@pytest.fixture(scope="session")
def w3b(tmp_path_factory) -> dict:
    here = tmp_path_factory.mktemp("w3b")
    tdm, toml = _convert(here)
    sha = hashlib.sha256(toml.read_bytes()).hexdigest()
    shared = os.environ.get("OPS_REPLAY_TEST_OUTPUTS")
    if shared:
        made = Path(shared) / "w3b" / "w3b" / "summary.json"
        if not made.is_file():
            pytest.fail(f"{made}: missing — .ci/run's W3B stage did not run")
        summary = json.loads(made.read_text(encoding="utf-8"))
        if summary["scenario_sha256"] != sha:
            pytest.fail(f"{made}: made from another conversion of W3B (stale)")
        return summary
    from ops_replay.cli import main

    out = here / "out"
    code = main(["replay", str(tdm), "--scenario", str(toml), "--out", str(out), "--quiet"])
    assert code == 0
    return json.loads((out / "w3b" / "summary.json").read_text(encoding="utf-8"))


def _row(summary, station, kind):
    (r,) = [r for r in summary["residuals"] if r["station"] == station and r["kind"] == kind]
    return r


def test_all_521_measurements_used(w3b):
    m = w3b["measurements"]
    assert (m["total"], m["range"], m["azel"]) == (521, 182, 339)
    per = {c["station"]: (c["range"], c["azel"]) for c in m["per_station"]}
    assert per == {
        "Fucino": (28, 76),
        "Kumsan": (33, 76),
        "Uralla": (37, 68),
        "Pretoria": (30, 64),
        "CastleRock": (54, 55),
    }


def test_post_update_residual_std(w3b):
    assert _row(w3b, "all", "range")["post_std"] <= 6.5
    assert _row(w3b, "all", "az")["post_std"] <= 0.015
    assert _row(w3b, "all", "el")["post_std"] <= 0.018


def test_prefit_rms_from_10h(w3b):
    pf = w3b["prefit_from"]
    assert pf["from_utc"].startswith("2010-11-02T10:00:00")
    assert pf["range_rms_m"] <= 75.0
    assert pf["az_rms_deg"] <= 0.025
    assert pf["el_rms_deg"] <= 0.025


def test_range_biases_within_300_m_of_orekit(w3b):
    got = {b["station"]: b["range_bias_m"] for b in w3b["biases"]}
    for station, ls in OREKIT_LS_BIAS_M.items():
        assert abs(got[station] - ls) <= 300.0, (station, got[station], ls)


def test_final_state_back_at_epoch_within_2_km_of_orekit(w3b):
    import math

    b = w3b["initial_epoch_state"]
    assert b["epoch_utc"].startswith("2010-11-02T02:56:15.690")
    assert math.dist(b["r_eme2000_m"], OREKIT_LS_R0_M) <= 2000.0


def test_term_table_has_every_term(w3b):
    terms = [t["term"] for t in w3b["term_table"]]
    assert terms == [
        "none",
        "j2",
        "field",
        "sun_moon",
        "empirical",
        "light_time",
        "refraction",
        "troposphere",
    ]
    full = w3b["term_table"][0]
    # switching the refraction off must show in the elevation residuals (≈0.04° at 20°)
    refr = next(t for t in w3b["term_table"] if t["term"] == "refraction")
    assert refr["prefit_rms_el_deg"] > full["prefit_rms_el_deg"]
    # the field beyond J2 (EGM2008 20×20) is what carries the state through the 210 km perigee:
    # without it the back-propagated state lands kilometres further from Orekit's, and the
    # range biases further from Orekit's (measured: 8.2 km against 0.19 km; 125 m against 34 m)
    fld = next(t for t in w3b["term_table"] if t["term"] == "field")
    assert fld["initial_position_difference_m"] > full["initial_position_difference_m"] + 3000.0
    assert fld["max_range_bias_difference_m"] > full["max_range_bias_difference_m"] + 50.0


def test_recording_summary_leads_with_the_reference_figures(w3b):
    """The Summary tab a reviewer lands on states the back-propagated distance from Orekit's
    state, its 3σ and the worst range-bias difference above the tables."""
    from types import SimpleNamespace

    from ops_replay.products.summary.orbit import OrbitSummary
    from ops_replay.sinks.rerun.orbit import summary_markdown

    md = summary_markdown(SimpleNamespace(summary=OrbitSummary.model_validate(w3b)))
    ref = w3b["reference"]
    head = md[: md.index("**Residuals**")]
    assert ref["source"].startswith("Orekit batch least squares")
    assert f"**{ref['initial_position_difference_m']:,.0f} m** from it" in head
    worst = max(abs(v) for v in ref["range_bias_difference_m"].values())
    assert f"range biases within {worst:,.0f} m" in head
    assert "**Pre-fit RMS from 2010-11-02T10:00:00" in head
